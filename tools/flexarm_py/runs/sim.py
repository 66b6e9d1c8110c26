"""The in-process run engine: flexarm_sim (the flight cycle and the plant in one process, no
transport) into a run directory, and the metrics of an in-process run (flexarm_sim's log, or
flexarm_native's payloads: runs/native_sim.py). `flexarm sim` and `compare` (commands/) and
campaigns (campaign/) call it.

Top level: standard library only (the front door imports every command module for --help)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ..logs.lcmlog import RunLog
    from .config import RunConfig


def sim_program(build: Path) -> Path:
    return build / "plant_sil" / "flexarm_sim"


def simulate(build: Path, out: Path, controller: str | None, switching: str | None, avsc: str | None,
             duration: float, config: Path | None, quiet: bool = False,
             run_config: "RunConfig | None" = None) -> dict[str, Any]:
    """Runs flexarm_sim into out/ and returns the metrics (also written to out/metrics.json);
    out/status.json follows the run from start to end. run_config: the resolved configuration
    (flexarm_py/runs/config.py; default: `config` alone), checked before out is created."""
    from .config import check, materialize, resolve
    from .directory import RunStatus
    from .options import law_argv

    rc = run_config or resolve(build, config)
    check(rc, [([str(sim_program(build)), *law_argv(controller, switching, avsc)], True)])
    out.mkdir(parents=True, exist_ok=True)
    materialize(rc, out)
    with RunStatus(out) as status:
        return status.judge(_simulate(build, out, status, controller, switching, avsc, duration, rc, quiet))


def _simulate(build: Path, out: Path, status: Any, controller: str | None, switching: str | None,
              avsc: str | None, duration: float, cfg: "RunConfig", quiet: bool) -> dict[str, Any]:
    from .. import exit_codes
    from ..errors import FlexarmError
    from ..logs.lcmlog import read_log
    from ..progress import run_with_progress
    from .provenance import git_commit, tool_versions
    from ..out_path import write_json_atomic
    from .options import law_argv

    commit = git_commit()
    argv: list[str] = [str(sim_program(build)), "--out", str(out), "--duration", repr(duration),
                       "--git-commit", commit, "--tool-versions", tool_versions()]
    argv += law_argv(controller, switching, avsc) + cfg.config_argv() + cfg.gain_argv()
    rc = run_with_progress(argv, "sim", duration, quiet)
    status.set_exit_codes({"sim": rc})
    if rc != 0:
        code = exit_codes.CRASHED if rc < 0 else rc if rc in exit_codes.CODES.values() else exit_codes.TOOL_ERROR
        raise FlexarmError(f"flexarm_sim failed: {exit_codes.meaning(rc)} (exit {rc}); see its message above", code)
    log = read_log(out / "sim.lcmlog", build)
    info = json.loads((out / "sim_info.json").read_text())
    metrics = sim_metrics(log, cfg, cfg.path, duration, commit, info["realtime_factor"], info["safety"])
    write_json_atomic(out / "metrics.json", metrics)
    return metrics


def sim_metrics(log: "RunLog", cfg: "RunConfig", config: Path | None, duration: float, commit: str,
                realtime_factor: float, safety: dict[str, Any]) -> dict[str, Any]:
    """metrics.json of an in-process run (flexarm_sim's log, or flexarm_native's payloads:
    runs/native_sim.py): the metrics, the flight cycle's `modes` (safety: its counters, sim_info.json's
    "safety"), the requirements' verdicts and the configuration block (config: the file the run
    read, None for the built-in defaults)."""
    from ..analysis.metrics import compute_metrics, sim_modes
    from .provenance import law_configuration, role_of
    from ..analysis.requirements import apply as apply_requirements

    metrics = compute_metrics(log)
    metrics["modes"] = sim_modes(log, safety)
    metrics["realtime_factor"] = realtime_factor
    apply_requirements(metrics, cfg.requirements(), log)
    metrics["configuration"] = {"mode": "sim", **law_configuration(log, role_of(log), duration, config, commit),
                                **cfg.info()}
    return metrics
