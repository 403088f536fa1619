"""Inputs never outputs, all-or-nothing outputs: the one guard every ``pbd`` command goes through.

Each command declares, next to its parser, which of its arguments are input files, which are
output files and which are output folders (with the files it writes there)::

    p.set_defaults(func=command_io(_execute, inputs=("primitives", "targets", ROBOT), outputs=("output", "video")))

(``ROBOT``, :data:`pbd._robot_input.ROBOT`: a robot name stands for its TOML and URDF.)

Before the command does any work, :func:`check_io` compares every output (and every file an
output folder will receive) with every input, resolved (symlinks, ``..``, relative paths) and
by identity (``st_dev``/``st_ino``: hard links), and with every other output; a clash is an
:class:`~pbd.errors.OutputExistsError` whether or not ``--force`` is given. While the command
runs, every output file that already existed is kept as a backup copy; if the command
fails (any exception), the outputs it created are removed and the backups put back, so a failing
command leaves the file system as it found it.
"""

from __future__ import annotations

import argparse
import fnmatch
import functools
import os
import shutil
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pbd.errors import OutputExistsError

__all__ = ["Arg", "OutDir", "check_io", "check_writable", "command_io", "same_file"]


@dataclass(frozen=True)
class Arg:
    """An argument holding path(s); ``resolve(value, args)`` maps it to the files it names.

    The default takes the value (a string, or a list of strings) as paths; a resolver may map a
    name to the shipped file it stands for (a robot name -> its TOML and URDF).
    """

    name: str
    resolve: Callable[[Any, argparse.Namespace], list[Path]] | None = None

    def paths(self, args: argparse.Namespace) -> list[Path]:
        value = getattr(args, self.name, None)
        if self.resolve is not None:
            return [Path(p) for p in self.resolve(value, args)]
        if value is None or value is False or value is True:
            return []
        if isinstance(value, list | tuple):
            return [Path(v) for v in value if v is not None]
        return [Path(value)]


@dataclass(frozen=True)
class OutDir:
    """An output folder argument and the files (relative names or glob patterns) it writes there.

    ``default`` is the folder used when the argument is not given.
    """

    name: str
    files: tuple[str, ...]
    default: str | None = None
    extra: Callable[[argparse.Namespace], Sequence[str]] | None = field(default=None)

    def folder(self, args: argparse.Namespace) -> Path | None:
        value = getattr(args, self.name, None) or self.default
        return Path(value) if value else None

    def patterns(self, args: argparse.Namespace) -> tuple[str, ...]:
        return self.files + tuple(self.extra(args) if self.extra else ())


def same_file(a: Path, b: Path) -> bool:
    """Whether ``a`` and ``b`` name the same file: equal resolved paths, or the same inode (hard link)."""
    try:
        if a.resolve() == b.resolve():
            return True
    except (OSError, RuntimeError):  # a symlink loop: compare what we can
        if os.path.abspath(a) == os.path.abspath(b):
            return True
    try:
        sa, sb = a.stat(), b.stat()
    except (OSError, ValueError):
        return False
    return (sa.st_dev, sa.st_ino) == (sb.st_dev, sb.st_ino)


def _inside(path: Path, folder: Path) -> str | None:
    """``path`` relative to ``folder`` (POSIX text) if it lies inside it, else None."""
    try:
        rel = path.resolve().relative_to(folder.resolve())
    except (ValueError, OSError, RuntimeError):
        return None
    return rel.as_posix()


def check_io(
    inputs: Iterable[tuple[str, Path]],
    outputs: Iterable[tuple[str, Path]],
    out_dirs: Iterable[tuple[str, Path, tuple[str, ...]]] = (),
) -> None:
    """Refuse any output that is an input, or another output.

    Parameters
    ----------
    inputs, outputs : iterables of (option, path)
        ``option`` is how the user gave it (``"--targets"``, ``"PRIMITIVES"``), for the message.
    out_dirs : iterable of (option, folder, patterns)
        Output folders and the relative names / glob patterns of the files written there.

    Raises
    ------
    OutputExistsError
        Naming both options and the path.
    """
    ins = [(opt, p) for opt, p in inputs if str(p)]
    outs = [(opt, p) for opt, p in outputs if str(p)]
    for opt_o, out in outs:
        for opt_i, src in ins:
            if same_file(out, src):
                raise OutputExistsError(
                    f"{opt_o} {out}: is the input {opt_i} {src}; an input is never overwritten (--force or not), "
                    "choose another output path"
                )
    for i, (opt_a, a) in enumerate(outs):
        for opt_b, b in outs[i + 1 :]:
            if same_file(a, b):
                raise OutputExistsError(f"{opt_a} and {opt_b} are the same file {a}; give each output its own path")
    for opt_d, folder, patterns in out_dirs:
        for opt_i, src in ins:
            if same_file(folder, src):
                raise OutputExistsError(f"{opt_d} {folder}: is the input {opt_i}; choose another output folder")
            rel = _inside(src, folder)
            if rel is not None and any(fnmatch.fnmatchcase(rel, pat) for pat in patterns):
                raise OutputExistsError(
                    f"{opt_d} {folder}: would overwrite the input {opt_i} {src} (the command writes {rel} there); "
                    "an input is never overwritten (--force or not), choose another output folder"
                )
        for opt_o, out in outs:
            rel = _inside(out, folder)
            if rel is not None and any(fnmatch.fnmatchcase(rel, pat) for pat in patterns):
                raise OutputExistsError(
                    f"{opt_o} {out}: is one of the files {opt_d} {folder} receives; give it another path"
                )


def check_writable(option: str, path: Path) -> None:
    """Refuse an output whose folder cannot be created or written, before any work.

    The nearest existing folder on the way to ``path`` must be a folder where a file can be
    created (probed with a temporary file, removed at once: permissions, read-only or pseudo file
    systems such as /proc all say no the same way).
    """
    import tempfile

    from pbd.errors import ConfigError

    probe = path.parent if not path.is_dir() else path
    while not os.path.lexists(probe) and probe != probe.parent:
        probe = probe.parent
    if not probe.is_dir():
        raise ConfigError(f"{option} {path}: {probe} is a file, not a folder; choose an output path in a folder")
    try:
        fd, name = tempfile.mkstemp(prefix=".pbd-probe-", dir=probe)
    except OSError as exc:
        raise ConfigError(
            f"{option} {path}: cannot write in {probe} ({exc.strerror}); choose an output path in a writable folder"
        ) from None
    os.close(fd)
    os.unlink(name)


class _Rollback:
    """Backups of existing outputs and a record of new ones, to undo a failed command."""

    def __init__(self, files: list[Path], folders: list[Path]) -> None:
        self.created: list[Path] = [p for p in files if not os.path.lexists(p)]
        self.backups: list[tuple[Path, Path]] = []
        self.new_dirs: list[Path] = []
        self.dir_snapshots: dict[Path, set[str]] = {}
        for d in {p.parent for p in files} | set(folders):
            if not d.exists():
                top = d
                while not top.parent.exists() and top.parent != top:
                    top = top.parent
                if top not in self.new_dirs:
                    self.new_dirs.append(top)
        for p in files:
            if p.is_file() and not p.is_symlink():
                bak = p.with_name(f".{p.name}.pbd-backup-{os.getpid()}")
                try:
                    if os.path.lexists(bak):
                        bak.unlink()
                    shutil.copy2(p, bak)  # a copy, not a hard link: an in-place write must not reach it
                    self.backups.append((p, bak))
                except OSError:
                    pass  # cannot back up here: the file is at least never replaced half-written
        for d in folders:
            if d.is_dir():
                self.dir_snapshots[d] = _tree(d)

    def undo(self) -> None:
        for p in self.created:
            if os.path.lexists(p) and not p.is_dir():
                p.unlink()
        for p, bak in self.backups:
            os.replace(bak, p)
        for d, before in self.dir_snapshots.items():
            for rel in sorted(_tree(d) - before, key=len, reverse=True):
                q = d / rel
                if q.is_dir():
                    _rmdir_empty(q)
                elif os.path.lexists(q):
                    q.unlink()
        for top in self.new_dirs:
            _rmtree(top)

    def commit(self) -> None:
        for _, bak in self.backups:
            if os.path.lexists(bak):
                bak.unlink()


def _tree(d: Path) -> set[str]:
    out: set[str] = set()
    for root, dirs, files in os.walk(d):
        for name in dirs + files:
            out.add(os.path.relpath(os.path.join(root, name), d))
    return out


def _rmdir_empty(d: Path) -> None:
    try:
        d.rmdir()
    except OSError:
        pass


def _rmtree(d: Path) -> None:
    if d.is_dir():
        shutil.rmtree(d, ignore_errors=True)


def _label(arg: Arg | OutDir, positional: set[str]) -> str:
    return arg.name.upper() if arg.name in positional else "--" + arg.name.replace("_", "-")


def command_io(
    func: Callable[[argparse.Namespace], int],
    *,
    inputs: Sequence[str | Arg] = (),
    outputs: Sequence[str | Arg] = (),
    out_dirs: Sequence[OutDir] = (),
    positional: Sequence[str] = (),
    rollback: bool = True,
) -> Callable[[argparse.Namespace], int]:
    """Wrap a command handler with :func:`check_io` (before any work) and the rollback of its outputs.

    ``inputs`` / ``outputs`` name attributes of the parsed arguments (or :class:`Arg`); ``positional``
    lists the ones given without an option (for the message). ``rollback=False`` keeps what a failed
    command wrote (``pbd batch``: finished items are its resume state).
    """
    ins = [a if isinstance(a, Arg) else Arg(a) for a in inputs]
    outs = [a if isinstance(a, Arg) else Arg(a) for a in outputs]
    pos = set(positional)

    @functools.wraps(func)
    def wrapper(args: argparse.Namespace) -> int:
        in_paths = [(_label(a, pos), p) for a in ins for p in a.paths(args)]
        out_paths = [(_label(a, pos), p) for a in outs for p in a.paths(args)]
        dirs = [(_label(d, pos), d.folder(args), d.patterns(args)) for d in out_dirs if d.folder(args) is not None]
        check_io(in_paths, out_paths, [(o, f, pat) for o, f, pat in dirs if f is not None])
        for opt, path in out_paths + [(o, f) for o, f, _ in dirs if f is not None]:
            check_writable(opt, path)
        if not rollback:
            return func(args)
        files = [p for _, p in out_paths]
        for _, folder, pats in dirs:
            assert folder is not None
            files.extend(folder / pat for pat in pats if not any(c in pat for c in "*?["))
        guard = _Rollback(files, [f for _, f, _ in dirs if f is not None])
        try:
            code = func(args)
        except BaseException:
            guard.undo()
            raise
        guard.commit()
        return code

    return wrapper
