"""In-process runs without a process or a log file, for campaigns of many runs: the Python
module flexarm_native (plant_sil/native_module.cpp, built into build/release/python) runs the
code of flexarm_sim (plant_sil/sim_run.hpp) and hands back each channel's encoded messages,
which decode here as flexarm_sim's log does in lcmlog.read_log: the same channels, run info,
log_digest and metrics.json (runs/sim.py sim_metrics).

    from flexarm_py.runs.config import resolve
    metrics, log = simulate_metrics(resolve(build, None, sets=["plant.modal_damping_ratio=0.004"]), 10.0)

The run computes without the GIL: threads run in parallel.
"""

from __future__ import annotations

import json
import functools
import importlib
import sys
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any, Optional

from ..errors import FlexarmError

if TYPE_CHECKING:
    from ..logs.lcmlog import RunLog
    from .config import RunConfig


def native_module(build: Path) -> ModuleType:
    """flexarm_native of the build tree; ImportError saying how to build it when it is not there."""
    path = str(build / "python")
    if path not in sys.path:
        sys.path.insert(0, path)
    try:
        return importlib.import_module("flexarm_native")
    except ImportError as e:
        raise ImportError(f"the Python module flexarm_native is not built in {path} ({e}): it needs the "
                          "Debian packages pybind11-dev and python3-dev (tools/flexarm test installs them), "
                          "then `tools/flexarm sim` or `cmake --build build/release` builds it") from e


@functools.lru_cache(maxsize=1)
def _provenance() -> tuple[str, str]:
    """git commit and tool versions, once per process (a campaign's runs share them)."""
    from .provenance import git_commit, tool_versions
    return git_commit(), tool_versions()


def run_native(build: Path, run_config: "RunConfig", duration: float, controller: Optional[str] = None,
               switching: Optional[str] = None, avsc: Optional[str] = None) -> dict[str, Any]:
    """flexarm_native.simulate of the configuration: exit_code, status, ticks, wall_s, run_info,
    channels (module docstring). A refused configuration: FlexarmError, exit code 2."""
    import json

    from ..exit_codes import BAD_CONFIGURATION
    from .config import config_text, label

    native = native_module(build)
    commit, versions = _provenance()
    gain = json.dumps(run_config.gain_table) if run_config.gain_table is not None else None
    try:
        result: dict[str, Any] = native.simulate(config_text(run_config), gain, duration, controller, switching,
                                                 avsc, config_name=label(run_config), git_commit=commit,
                                                 tool_versions=versions)
    except native.ConfigurationError as e:
        raise FlexarmError(f"the configuration is refused:\n{e}", BAD_CONFIGURATION) from e
    return result


def run_log(build: Path, result: dict[str, Any]) -> "RunLog":
    """The RunLog of a run_native result: what read_log gives for flexarm_sim's log of the run."""
    import numpy as np

    from ..logs.lcm_arrays import decode, fixed_dtype
    from ..lcm_gen import lcm_types
    from ..logs.lcmlog import (COMMAND, MODE, RUN_INFO, SAMPLE, TELEMETRY, TRUTH, TYPE_OF, RunLog, channel_columns,
                               log_digest, run_info_of)

    types = lcm_types(build)
    # read_log's order; the mode events only when there are some (read_log has no empty channel)
    logged = (SAMPLE, COMMAND, TELEMETRY, TRUTH) + ((MODE,) if result["channels"][MODE] else ())
    messages = {ch: decode(getattr(types, TYPE_OF[ch]), result["channels"][ch]) for ch in logged}
    rows = {ch: np.frombuffer(result["channels"][ch], np.uint8).reshape(
        len(messages[ch]), fixed_dtype(getattr(types, TYPE_OF[ch])).itemsize) for ch in (SAMPLE, COMMAND)}
    out = RunLog(channels={ch: channel_columns(ch, m) for ch, m in messages.items()},
                 run_info=[run_info_of(types, result["run_info"])],
                 counts={RUN_INFO: 1, **{ch: len(messages[ch]) for ch in logged}})
    order = np.tile(np.arange(2, dtype=np.int64), len(messages[SAMPLE]))  # per tick: sample, then command
    out.digest = log_digest([(SAMPLE, rows[SAMPLE]), (COMMAND, rows[COMMAND])], order)
    return out


def simulate_metrics(run_config: "RunConfig", duration: float, controller: Optional[str] = None,
                     switching: Optional[str] = None, avsc: Optional[str] = None,
                     build: Optional[Path] = None) -> tuple[dict[str, Any], "RunLog"]:
    """metrics.json of `tools/flexarm sim` of the configuration (realtime_factor: of this run) and
    the run's RunLog, in process. A plant that diverged: FlexarmError with flexarm_sim's exit code."""
    from .sim import sim_metrics
    from ..exit_codes import meaning
    from ..paths import build_dir

    build = build or build_dir("release")
    result = run_native(build, run_config, duration, controller, switching, avsc)
    if result["exit_code"] != 0:
        raise FlexarmError(f"the in-process run failed: {meaning(result['exit_code'])}: {result['status']}",
                           result["exit_code"])
    log = run_log(build, result)
    metrics = sim_metrics(log, run_config, run_config.path or run_config.base, duration, _provenance()[0],
                          duration / result["wall_s"], json.loads(result["safety"]))
    return metrics, log
