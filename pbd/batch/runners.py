"""Item runners a batch spec may name: a registry, so that a spec file never imports code.

A spec's ``runner = "NAME"`` picks one of :func:`known_runners` (default ``"pipeline"``,
:func:`pbd.pipeline.run_pipeline`). A spec never names a module to import: a runner of your own
is registered by the person running the batch, not by the file: from Python with
:func:`register_runner`, or in the environment with
``PBD_BATCH_RUNNERS="name=module:function[,name2=module2:function2]"``.
"""

from __future__ import annotations

import os
import re

from pbd.errors import ConfigError, unknown_choice

__all__ = ["DEFAULT_RUNNER", "known_runners", "register_runner", "runner_target"]

DEFAULT_RUNNER = "pipeline"
_BUILTIN = {DEFAULT_RUNNER: "pbd.pipeline:run_pipeline"}
_REGISTERED: dict[str, str] = {}
_TARGET = re.compile(r"^[A-Za-z_][\w.]*:[A-Za-z_]\w*$")
ENV = "PBD_BATCH_RUNNERS"


def _from_env() -> dict[str, str]:
    out: dict[str, str] = {}
    text = os.environ.get(ENV, "").strip()
    for part in filter(None, (p.strip() for p in text.split(","))):
        name, sep, target = part.partition("=")
        if not sep or not name.strip() or not _TARGET.match(target.strip()):
            raise ConfigError(f"{ENV}: entry {part!r} is not name=module:function")
        out[name.strip()] = target.strip()
    return out


def known_runners() -> dict[str, str]:
    """Runner name -> ``module:function`` it stands for (built-in, registered, then from the environment)."""
    return {**_BUILTIN, **_REGISTERED, **_from_env()}


def register_runner(name: str, target: str) -> None:
    """Let batch specs name ``name`` for the callable ``target`` (``"module:function"``).

    The callable takes the pipeline's signature: ``fn(input_path, *, out_dir, seed, progress, **params)``
    and returns a summary dict. Registration lasts for this process (and the workers it starts).
    """
    if not _TARGET.match(target):
        raise ConfigError(f"runner target must be 'module:function', got {target!r}")
    _REGISTERED[name] = target
    os.environ[ENV] = ",".join(f"{k}={v}" for k, v in {**_from_env(), name: target}.items())


def runner_target(value: object, where: str) -> str:
    """The ``module:function`` of a spec's ``runner`` value; a name (or target) not registered is refused."""
    runners = known_runners()
    if isinstance(value, str):
        if value in runners:
            return runners[value]
        if value in runners.values():  # the target string of a registered runner
            return value
    raise ConfigError(
        f"{unknown_choice('runner', value, sorted(runners), where=where)} (a spec never imports code: "
        f"register your own with pbd.batch.register_runner or {ENV}=name=module:function)"
    )
