"""The Python API for notebooks: a run directory as numpy arrays, and the in-process simulation.

    import flexarm_py
    r = flexarm_py.simulate(duration=3, controller="smc")   # or flexarm_py.load_run("runs/<dir>")
    r = flexarm_py.simulate(duration=8, scenario="stowage") # a maneuver of config/scenarios/
    r.channels["FLEXARM_SAMPLE"]["joint_angle"]             # (ticks, 3) float64
    r.channels["FLEXARM_SAMPLE"]["tick_time_s"]             # tick / rate [s]
    r.metrics["tracking"]["pos_rms_mm"]                      # metrics.json
    r.dataframe("FLEXARM_TELEMETRY")                         # pandas; arrays as xc[0], xc[1], ...

`channels` maps each channel of the run's log (FLEXARM_SAMPLE, FLEXARM_COMMAND, FLEXARM_TRUTH,
FLEXARM_TELEMETRY, ...; CAN runs also FLEXARM_CAN and FLEXARM_CAN/<FRAME>) to a dict of numpy
arrays, one per field of its LCM type and one row per message (per control cycle for the telemetry
and timing batches), plus log_time_us and tick_time_s: the tables of flexarm_py/logs/tables.py,
which `tools/flexarm export --csv` writes too. Runs need the build tree's generated LCM types
(`build/release`, or `build=`); `simulate` builds it when needed.
"""

from __future__ import annotations

import json
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional, Union

import numpy as np

if TYPE_CHECKING:
    import pandas


@dataclass
class Run:
    dir: Path
    log: Path                                     # the LCM log the channels come from
    channels: dict[str, dict[str, np.ndarray]]
    metrics: dict[str, Any]                       # metrics.json ({} when the run did not complete)
    status: dict[str, Any]                        # status.json ({} when absent)
    info: list[dict[str, str]] = field(default_factory=list)  # the run info of each process, log order
    rate_hz: float = 1000.0

    def dataframe(self, channel: str) -> "pandas.DataFrame":
        """The channel as a pandas DataFrame, one column per field (arrays spread as name[i])."""
        try:
            import pandas
        except ImportError as e:
            raise ImportError("Run.dataframe needs pandas (pip install pandas, or use Run.channels: "
                              "numpy arrays, no pandas needed)") from e
        from .logs.tables import flat_columns

        if channel not in self.channels:
            raise KeyError(f"no channel {channel!r} in {self.log} (channels: {', '.join(self.channels)})")
        return pandas.DataFrame(dict(flat_columns(self.channels[channel])))


def _json(path: Path) -> dict[str, Any]:
    try:
        value: dict[str, Any] = json.loads(path.read_text())
        return value
    except FileNotFoundError:
        return {}


def load_run(dir: Union[str, Path], build: Optional[Union[str, Path]] = None) -> Run:
    """The run directory `dir` (written by `tools/flexarm run`, `sim` or simulate()); `build`: the
    build tree whose generated LCM types decode the log (default build/release)."""
    from .logs.lcmlog import RUN_INFO
    from .logs.tables import read_tables, run_log
    from .paths import build_dir

    d = Path(dir)
    tables = read_tables(run_log(d), Path(build) if build else build_dir("release"))
    info_cols = tables.tables[RUN_INFO].columns if RUN_INFO in tables.tables else {}
    keys = ("role", "config_toml", "gain_hash", "git_commit", "tool_versions")
    info = [dict(zip(keys, row)) for row in zip(*(info_cols[k].tolist() for k in keys))] if info_cols else []
    return Run(d, tables.log, {t: tab.columns for t, tab in tables.tables.items()}, _json(d / "metrics.json"),
               _json(d / "status.json"), info, tables.rate_hz)


def simulate(config: Union[str, Path, dict[str, Any], None] = None, duration: float = 10.0, *,
             controller: Optional[str] = None, switching: Optional[str] = None, avsc: Optional[str] = None,
             scenario: Optional[str] = None, out: Union[str, Path, None] = None,
             build: Optional[Union[str, Path]] = None) -> Run:
    """Runs the in-process closed loop (`tools/flexarm sim`: flexarm_sim) and returns load_run of it.

    config: a TOML file, or a dict written as DIR/config.toml (None: the built-in `paper` scenario);
    controller "ntsmc" | "smc", switching "fuzzy" | "sat" | "sgn", avsc "on" | "off" (None: the
    configuration's); scenario: a name of the mission library (config/scenarios/) or a file
    holding [scenario], as `--scenario` (docs/model.md §9); out: the run directory, new or empty (None: a new temporary directory, kept);
    build: the build tree (None: build/release, built first when needed)."""
    from .dev.build import ensure_built
    from .runs.sim import simulate as run_sim
    from .runs.config import resolve
    from .runs.options import check_config, check_duration, check_out, scenario_fragment

    check_duration(duration)
    d = Path(out) if out is not None else Path(tempfile.mkdtemp(prefix="flexarm-sim-"))
    check_out(d)
    d.mkdir(parents=True, exist_ok=True)
    path = Path(config) if isinstance(config, (str, Path)) else None
    if isinstance(config, dict):
        import tomli_w

        path = d / "config.toml"  # kept with the run, as metrics.json's configuration names it
        path.write_text(tomli_w.dumps(config))
    check_config(path)
    tree = Path(build) if build else ensure_built("release")
    rc = resolve(tree, path, [], [scenario_fragment(scenario)]) if scenario else None
    run_sim(tree, d, controller, switching, avsc, duration, path, quiet=True, run_config=rc)
    return load_run(d, tree)
