"""Batch specifications: which demo logs, and which sweep of pipeline settings over them.

A spec is a TOML file::

    inputs = "logs/*.h5"            # glob(s), relative to the spec's folder; or a list of globs
    seed = 0                        # passed to every item (deterministic pipelines)

    [sweep]                         # lists; the cross product with the inputs gives the items
    robot = ["allegro_right", "trifinger"]
    method = ["cfi"]
    k = [2, 3]

    [sweep.controller]              # controller parameters (ControllerParams fields), also swept as lists
    kp = [0.3, 0.5]

or, instead of (or besides) ``[sweep]``, an explicit list::

    [[items]]
    input = "logs/s1.h5"            # optional: without it, the item runs over every input
    robot = "trifinger"
    k = 2

With the pipeline runner (the default), every value is checked when the spec is loaded, before
any item runs: a controller key that is not a field of :class:`pbd.control.params.ControllerParams`
is refused with the list of valid ones, a bad value with the field and the item.

Every item gets a stable id (input stem + its parameters), so the same spec always names the
same result folders: that is what makes a rerun resume.
"""

from __future__ import annotations

import glob
import hashlib
import itertools
import json
import os
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pbd.errors import ConfigError, shorten, unknown_choice

__all__ = ["PIPELINE_KEYS", "BatchItem", "BatchSpec", "load_spec"]

PIPELINE_KEYS = ("robot", "method", "k", "model", "video")
"""Sweepable keys passed to :func:`pbd.pipeline.run_pipeline` as keywords (besides ``controller``)."""
_TOP_KEYS = {"inputs", "seed", "sweep", "items", "runner"}


@dataclass(frozen=True)
class BatchItem:
    """One pipeline run: an input log and its parameters.

    Attributes
    ----------
    item : str
        Stable id, also the name of the item's result folder.
    input : str
        Path of the demo log.
    params : dict
        Keywords of the pipeline (robot, method, k, model, video) and ``controller`` (a dict).
    seed : int
    """

    item: str
    input: str
    params: dict[str, Any]
    seed: int = 0

    def flat_params(self) -> dict[str, Any]:
        """Parameters as flat columns: controller parameters become ``controller.<name>``."""
        out = {k: v for k, v in self.params.items() if k != "controller"}
        for k, v in (self.params.get("controller") or {}).items():
            out[f"controller.{k}"] = v
        return out


@dataclass
class BatchSpec:
    """A parsed batch spec; ``items`` is the full, ordered list of runs."""

    path: Path | None
    inputs: list[str]
    items: list[BatchItem]
    seed: int = 0
    runner: str = "pbd.pipeline:run_pipeline"
    raw: dict[str, Any] = field(default_factory=dict)

    @property
    def param_columns(self) -> list[str]:
        """Columns of the items' parameters, in order of first appearance (``controller.<name>`` flattened)."""
        cols: dict[str, None] = {}
        for it in self.items:
            for k in it.flat_params():
                cols.setdefault(k, None)
        return list(cols)


def _slug(value: Any) -> str:
    text = json.dumps(value, sort_keys=True) if isinstance(value, dict | list) else str(value)
    return re.sub(r"[^A-Za-z0-9.+-]+", "-", text).strip("-") or "x"


def _item_id(input_path: str, params: dict[str, Any], base: Path) -> str:
    """``<input stem>__<key>=<value>...__<hash>``; the hash covers the input path relative to the spec."""
    stem = Path(input_path).stem
    parts = [stem] + [f"{k}={_slug(v)}" for k, v in sorted(BatchItem("", "", params).flat_params().items())]
    name = "__".join(parts)
    rel = os.path.relpath(input_path, base)
    digest = hashlib.sha1(json.dumps([rel, params], sort_keys=True, default=str).encode()).hexdigest()[:8]
    if len(name) > 120:
        name = name[:110]
    return f"{name}__{digest}"


def _as_list(value: Any, where: str) -> list[Any]:
    if isinstance(value, list):
        if not value:
            raise ConfigError(f"{where}: an empty list sweeps nothing; give at least one value")
        return value
    return [value]


def _expand_inputs(patterns: list[str], base: Path, where: str) -> list[str]:
    found: list[str] = []
    for pat in patterns:
        full = pat if os.path.isabs(pat) else str(base / pat)
        hits = sorted(glob.glob(full, recursive=True))
        if not hits:
            raise ConfigError(f"{where}: inputs pattern {shorten(pat)} matches no file (looked in {base})")
        found.extend(h for h in hits if h not in found)
    return found


def _check_params(params: dict[str, Any], where: str) -> dict[str, Any]:
    unknown = set(params) - set(PIPELINE_KEYS) - {"controller", "input"}
    if unknown:
        raise ConfigError(
            unknown_choice("parameter", sorted(unknown), [*PIPELINE_KEYS, "controller", "input"], where=where)
        )
    if "controller" in params and not isinstance(params["controller"], dict):
        raise ConfigError(f"{where}: 'controller' must be a table of controller parameters")
    return params


def _check_pipeline_values(params: dict[str, Any], where: str) -> None:
    """Refuse values the pipeline would reject, before any item runs (a typo fails the spec, not N items)."""
    k = params.get("k", 2)
    if not (k == "auto" or (isinstance(k, int) and not isinstance(k, bool) and k >= 1)):
        raise ConfigError(f'{where}: k must be a positive integer or "auto", got {shorten(k)}')
    method = params.get("method", "cfi")
    if method not in ("cfi", "raw", "tactile"):
        raise ConfigError(unknown_choice("method", method, ("cfi", "raw", "tactile"), where=where))
    robot = params.get("robot")
    if robot is not None:
        if not isinstance(robot, str):
            raise ConfigError(f"{where}: robot must be a robot name or a .toml path, got {shorten(robot)}")
        if not robot.endswith(".toml") and "/" not in robot:
            from pbd.robot.config import known_robots

            names = known_robots()
            if names and robot not in names:
                raise ConfigError(f"{unknown_choice('robot', robot, names, where=where)} (or a .toml path)")


def _check_controller_keys(raw: dict[str, Any], where: str) -> None:
    """Refuse a ``[sweep.controller]`` or ``[[items]] controller`` key that is no controller parameter."""
    from pbd.control.params import ControllerParams

    sweep = raw.get("sweep")
    if isinstance(sweep, dict) and isinstance(sweep.get("controller"), dict):
        ControllerParams.check_keys(list(sweep["controller"]), where=f"{where}: [sweep.controller]")
    for i, entry in enumerate(raw.get("items") or []):
        if isinstance(entry, dict) and isinstance(entry.get("controller"), dict):
            ControllerParams.check_keys(list(entry["controller"]), where=f"{where}: items[{i}].controller")


def _check_controller_values(params: dict[str, Any], where: str) -> None:
    """Refuse an item's controller values that :class:`ControllerParams` rejects (message names field and item)."""
    from pbd.control.params import ControllerParams

    if not params.get("controller"):
        return
    try:
        ControllerParams.from_mapping(params["controller"], where=where)
    except ConfigError as exc:
        text = str(exc)
        raise ConfigError(text if text.startswith(where) else f"{where}: {text}") from None


def spec_from_dict(raw: dict[str, Any], *, base: Path, where: str = "batch spec") -> BatchSpec:
    """Expand a spec mapping (as read from TOML) into items."""
    unknown = set(raw) - _TOP_KEYS
    if unknown:
        raise ConfigError(unknown_choice("key", sorted(unknown), sorted(_TOP_KEYS), where=where))
    if "inputs" not in raw:
        raise ConfigError(f"{where}: missing 'inputs' (a glob of demo logs, e.g. inputs = \"logs/*.h5\")")
    patterns = raw["inputs"] if isinstance(raw["inputs"], list) else [raw["inputs"]]
    if not all(isinstance(p, str) for p in patterns):
        raise ConfigError(f"{where}: 'inputs' must be a glob string or a list of them")
    inputs = _expand_inputs(patterns, base, where)
    seed = raw.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or not 0 <= seed < 2**32:
        raise ConfigError(f"{where}: seed must be an integer in [0, 2**32 - 1], got {shorten(seed)}")

    combos: list[dict[str, Any]] = []
    sweep = raw.get("sweep")
    if sweep is not None:
        if not isinstance(sweep, dict):
            raise ConfigError(f"{where}: [sweep] must be a table of lists")
        _check_params(sweep, f"{where}: [sweep]")
        keys = [k for k in sweep if k != "controller"]
        lists = [_as_list(sweep[k], f"{where}: sweep.{k}") for k in keys]
        ctrl = sweep.get("controller") or {}
        ckeys = list(ctrl)
        clists = [_as_list(ctrl[k], f"{where}: sweep.controller.{k}") for k in ckeys]
        for values in itertools.product(*lists):
            for cvalues in itertools.product(*clists):
                p = dict(zip(keys, values, strict=True))
                if ckeys:
                    p["controller"] = dict(zip(ckeys, cvalues, strict=True))
                combos.append(p)
    explicit = raw.get("items") or []
    if not isinstance(explicit, list):
        raise ConfigError(f"{where}: [[items]] must be an array of tables")
    if sweep is None and not explicit:
        combos.append({})

    items: list[BatchItem] = []
    seen: set[str] = set()

    def add(inp: str, params: dict[str, Any]) -> None:
        iid = _item_id(inp, params, base)
        if iid in seen:
            return
        seen.add(iid)
        items.append(BatchItem(iid, inp, params, seed))

    for inp in inputs:
        for p in combos:
            add(inp, p)
    for i, entry in enumerate(explicit):
        if not isinstance(entry, dict):
            raise ConfigError(f"{where}: items[{i}] must be a table")
        params = dict(_check_params(dict(entry), f"{where}: items[{i}]"))
        targets = inputs
        if "input" in params:
            inp = params.pop("input")
            full = inp if os.path.isabs(inp) else str(base / inp)
            if not os.path.exists(full):
                raise ConfigError(f"{where}: items[{i}]: input {shorten(inp)} does not exist (looked in {base})")
            targets = [full]
        for inp in targets:
            add(inp, params)
    for it in items:  # paths inside the spec are relative to the spec's folder, never to the working directory
        for key in ("robot", "model"):
            value = it.params.get(key)
            if isinstance(value, str) and (key == "model" or value.endswith(".toml") or "/" in value):
                full = value if os.path.isabs(value) else str(base / value)
                if not os.path.isfile(full):
                    raise ConfigError(
                        f"{where}: item {it.item}: {key} {shorten(value)} is not a file (looked in {base})"
                    )
                it.params[key] = full
    from pbd.batch.runners import DEFAULT_RUNNER, known_runners, runner_target

    runner = runner_target(raw.get("runner", DEFAULT_RUNNER), f"{where}: key 'runner'")
    if runner == known_runners()[DEFAULT_RUNNER]:
        _check_controller_keys(raw, where)
        for it in items:
            _check_pipeline_values(it.params, f"{where}: item {it.item}")
            _check_controller_values(it.params, f"{where}: item {it.item}: controller")
    return BatchSpec(path=None, inputs=inputs, items=items, seed=seed, runner=runner, raw=raw)


def load_spec(path: str | os.PathLike[str]) -> BatchSpec:
    """Read and expand a batch spec TOML file (relative paths are relative to its folder)."""
    p = Path(path)
    try:
        raw = tomllib.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read batch spec ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{p}: not a UTF-8 text file; expected a batch spec (TOML, see docs/batch.md)") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: not valid TOML ({exc})") from None
    spec = spec_from_dict(raw, base=p.resolve().parent, where=str(p))
    spec.path = p
    return spec
