"""Build hook: ship the top-level ``robots/`` and ``demos/`` folders inside the wheel.

The repository keeps them next to the ``pbd`` package (where a reader looks for them); a wheel has
no repository, so ``build_py`` copies them to ``pbd/_resources/robots`` and ``pbd/_resources/demos``
in the build tree, where :mod:`pbd.resources` finds them through :mod:`importlib.resources`. An
editable install (``pip install -e .``) needs no copy: it runs from the source tree, which has them.
Everything else about the package is declared in ``pyproject.toml``.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent
RESOURCES = ("robots", "demos")
_SKIP = shutil.ignore_patterns("__pycache__", "*.pyc", ".*")


class BuildPyWithResources(build_py):
    """``build_py`` that also copies ``robots/`` and ``demos/`` under ``pbd/_resources/``."""

    def _resource_target(self) -> Path:
        return Path(self.build_lib) / "pbd" / "_resources"

    def run(self) -> None:
        super().run()
        if getattr(self, "editable_mode", False):
            return
        target = self._resource_target()
        for name in RESOURCES:
            source = ROOT / name
            if not source.is_dir():
                raise SystemExit(f"pbd build: {source} is missing; it is shipped in the wheel")
            shutil.rmtree(target / name, ignore_errors=True)
            shutil.copytree(source, target / name, ignore=_SKIP)

    def get_outputs(self, include_bytecode: bool = True) -> list[str]:
        outputs = list(super().get_outputs(include_bytecode))
        if not getattr(self, "editable_mode", False):
            target = self._resource_target()
            outputs += [str(p) for name in RESOURCES if (target / name).is_dir() for p in (target / name).rglob("*")]
        return outputs


setup(cmdclass={"build_py": BuildPyWithResources})
