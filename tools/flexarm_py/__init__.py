"""Implementation of tools/flexarm. Importable with the standard library only.

The packages, by domain (each one's __init__.py says more):
  commands/    one module per subcommand of tools/flexarm (commands/run.py is `flexarm run`)
  supervisor/  the SIL process supervisor: plant and firmware processes, flooders, network defaults
  runs/        the run engines (runs/sil.py, runs/sim.py) and what they share: configuration,
               options, run directory, provenance
  logs/        LCM event logs as numpy arrays and tables, their MCAP / CSV exports, the stats files
  analysis/    figures of merit, requirements, the comparison cases, the AVSC gain design
  can/         the arm's CAN bus on the Python side: the DBC files, a run's frames as BLF / ASC
  target/      the Cortex-M7 image: PIL replay, the image as flight computer, its stack
  campaign/    Monte Carlo campaigns on Dask
  report/      the run and comparison reports and their plots
  dev/         the development machinery: bootstrap, build trees, README's generated sections
The modules at the top are the front door's own and the base every package stands on: cli, api,
errors, exit_codes, out_path, paths, proc, progress, version, sample_layout, lcm_gen. The
packages are layered (tests/py/test_layers.py): base < supervisor, dev < can < logs < analysis
< report < runs, target < campaign < commands < cli, api.

Public helpers for subcommands:
  flexarm_py.paths.REPO, venv_python()              where things are
  flexarm_py.dev.build.ensure_built(tree) -> Path   bootstrap + configure + build a tree
  flexarm_py.dev.bootstrap.ensure_venv()            create/update .venv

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
