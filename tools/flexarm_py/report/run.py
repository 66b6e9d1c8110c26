"""The report of one run: run_dir/report.md with its configuration, every metric of its
metrics.json (grouped, with units; a maneuver's per-segment figures in their own section) and the
run's figures (run_plots.py) under run_dir/plots/.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..logs.lcmlog import CAN, COMMAND, RunLog
from ..analysis.metrics import run_length, window_label
from ..analysis.requirements import report_lines
from . import faults as rf
from . import maneuver as rm
from . import run_plots as rp
from .markdown import Plot, clear_stale, embed, fmt, fmt_metric, make_dirs, table, unit, write_md
from .plotting import style
from .series import extract

RUN_PLOTS = ("base_pose", "payload_tracking", "payload_path", "tracking_error", "modal_force", "modal_coords",
             "grasp_force", "joint_torques", "timing", "can_bus", "filmstrip")
_GROUPS = ("tracking", "vibration", "grasp", "effort", "momentum_drift", "timing", "transport", "modes", "faults")


def _controller_names(config: dict[str, Any]) -> tuple[str, str, str]:
    """(figure numbers for base, tracking, error; e.g. '8', '9', '10') from the controller."""
    c = str(config.get("controller", "")).lower()
    if c == "smc":
        return "5", "6", "7"
    if c == "ntsmc":
        return "8", "9", "10"
    return "5/8", "6/9", "7/10"


def _run_label(config: dict[str, Any]) -> str:
    c = str(config.get("controller", "")).upper() or "controller ?"
    sw = str(config.get("switching", ""))
    avsc = str(config.get("avsc", ""))
    parts = [c + (f" {sw}" if sw else "")]
    if avsc:
        parts.append(f"AVSC {avsc}")
    if config.get("ntsmc_regularized") is False and c == "NTSMC":
        parts.append("unregularized")
    return ", ".join(parts)


def _metrics_rows(metrics: dict[str, Any]) -> list[tuple[str, str, str, str]]:
    rows: list[tuple[str, str, str, str]] = []
    groups = list(_GROUPS) + [k for k, v in metrics.items()
                              if isinstance(v, dict) and k not in _GROUPS and k != "configuration"]
    for g in groups:
        sub = metrics.get(g)
        if not isinstance(sub, dict):
            continue
        if g == "maneuver":  # a table of its own (report/maneuver.py)
            rows.append((g, "segments", f"{len(rm.segment_rows(metrics))} (section Maneuver)", ""))
            continue
        for k, v in sub.items():
            if isinstance(v, dict):  # e.g. transport.e2e: one row per entry
                rows += [(g, f"{k}.{kk}", fmt(vv), unit(kk)) for kk, vv in v.items()]
            else:
                rows.append((g, k, fmt_metric(k, v), unit(k)))
    for k, v in metrics.items():
        if isinstance(v, dict):
            continue
        val = f"`{v}`" if k == "log_digest" else fmt(v)
        rows.append(("run", k, val, unit(k)))
    return rows


def _animate(run_dir: Path, log: RunLog, r: Any, plots_dir: Path) -> Plot:
    """run_dir/arm.gif and plots/filmstrip.png (report/animation.py); the filmstrip as a Plot."""
    from ..analysis.arm_geometry import ArmDimensions
    from ..logs.lcmlog import config_toml_of
    from . import animation as an

    dims = ArmDimensions.of_config(config_toml_of(log))
    mode = np.asarray(log.channels[COMMAND]["mode"])
    s = an.scene(r.t, r.q, r.pose, r.des, r.tc, mode, dims, r.segments)
    done = an.render(run_dir, s, dims, plots_dir)
    moments = ", ".join(f"{t:.2f}" for t in done.moments)
    return Plot(an.FILMSTRIP, "The arm at key moments",
                f"The arm drawn from the truth channel at t = {moments} s (the start, the end, the largest "
                f"link-3 deflection, changes of mode, segment starts); link 3's deflection is drawn times "
                f"{s.arm.exaggeration:g}, the mode is the flight software's. The whole run: [{an.ANIMATION}]"
                f"({an.ANIMATION}), {done.frames} frames at {done.fps} per simulated second, "
                f"{done.size[0]} x {done.size[1]} px, rendered in {done.render_s:.1f} s.")


def write_animation(run_dir: Path, log_path: Path, build: Path) -> Plot:
    """arm.gif and plots/filmstrip.png of a run directory without its report (`sim`, a campaign's
    `rerun`): what write_run_report draws first."""
    from ..logs.lcmlog import read_log

    log = read_log(log_path, build)
    return _animate(run_dir, log, extract(log, f"animation {run_dir}"), make_dirs(run_dir))


def write_run_report(run_dir: Path, log: RunLog, metrics: dict[str, Any], title: str) -> Path:
    """run_dir/report.md + run_dir/plots/*.png for one run; returns the report's path."""
    r = extract(log, f"report {run_dir}")
    plots_dir = make_dirs(run_dir)
    config = metrics.get("configuration") if isinstance(metrics.get("configuration"), dict) else {}
    assert isinstance(config, dict)
    f_base, f_track, f_err = _controller_names(config)
    label = _run_label(config)
    makers: list[tuple[str, Callable[[Path], Plot]]] = [
        ("base_pose", lambda p: rp.fig_base(r, f_base, label, p)),
        ("payload_tracking", lambda p: rp.fig_tracking(r, f_track, label, p, metrics)),
        ("payload_path", lambda p: rp.fig_path(r, label, p)),
        ("tracking_error", lambda p: rp.fig_error(r, f_err, label, p)),
        ("modal_force", lambda p: rp.fig_modal_force(r, label, p)),
        ("modal_coords", lambda p: rp.fig_modal_coords(r, label, p)),
        ("grasp_force", lambda p: rp.fig_grasp(r, label, p)),
        ("joint_torques", lambda p: rp.fig_torques(r, label, p)),
    ]
    timing = r.timing
    if timing is not None:
        lockstep = config.get("clock") == "lockstep"
        makers.append(("timing", lambda p: rp.fig_timing(timing, p, lockstep, rp.starts(r))))
    frames = log.channels.get(CAN)
    if frames is not None and frames["tick"].size:
        rate = float(round(1.0 / float(np.median(np.diff(r.tc))))) if r.tc.size > 1 else 1000.0  # the control rate
        mode = np.asarray(log.channels[COMMAND]["mode"])
        makers.append(("can_bus", lambda p: rp.fig_can_bus(frames, mode, r.tc, rate, p, rp.starts(r))))
    clear_stale(plots_dir, RUN_PLOTS, [*(n for n, _ in makers), "filmstrip"])
    with style():
        plots = [make(plots_dir / f"{name}.png") for name, make in makers]
    film = _animate(run_dir, log, r, plots_dir)

    lines = [f"# {title}", "",
             f"Run of {fmt(run_length(r.t))} s ({r.t.size} truth samples), controller: {label}. "
             f"Windowed figures are over {window_label(metrics)}.", ""]
    embed(lines, [film])
    lines += ["## Configuration", ""]
    lines += table(("key", "value"), config.items()) if config else ["(no configuration in the metrics)"]
    lines += ["", "## Metrics", ""]
    lines += table(("group", "metric", "value", "unit"), _metrics_rows(metrics))
    rate = float(round(1.0 / float(np.median(np.diff(r.tc))))) if r.tc.size > 1 else 1000.0  # the control rate
    lines += rf.section(log, metrics, rate)
    req = metrics.get("requirements")
    lines += report_lines(req if isinstance(req, dict) else None)
    path_plot = next(p for p in plots if p.name == "payload_path")
    maneuver = rm.section(metrics, path_plot)
    lines += maneuver
    lines += ["", "## Plots", ""]
    embed(lines, [p for p in plots if not (maneuver and p is path_plot)])  # a maneuver's path: in its section
    return write_md(run_dir / "report.md", lines)

