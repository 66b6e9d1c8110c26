"""Implementation of tools/flexarm. Importable with the standard library only.

Public helpers for subcommands:
  flexarm_py.paths.REPO, venv_python()          where things are
  flexarm_py.build.ensure_built(tree) -> Path   bootstrap + configure + build a tree
  flexarm_py.bootstrap.ensure_venv()            create/update .venv

The notebook API (flexarm_py/api.py; numpy, imported on first use):
  flexarm_py.load_run(dir) -> Run               a run directory's channels, metrics, status, run info
  flexarm_py.simulate(config, duration, ...)    the in-process closed loop, as a Run
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .api import Run, load_run, simulate

__all__ = ["Run", "load_run", "simulate"]


def __getattr__(name: str) -> Any:
    """The API's names, imported from flexarm_py.api when first used (it needs numpy)."""
    if name in __all__:
        from . import api
        return getattr(api, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
