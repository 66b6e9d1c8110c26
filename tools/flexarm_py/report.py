"""Markdown + PNG reports of closed-loop runs (the paper's figures 5-13) and of comparisons.

`write_run_report` reproduces, for one run, the paper's section-5 figures for that run's
controller (figs. 5-7 for SMC, 8-10 for NTSMC, 11-13 for both) plus joint torques and, for a
SIL run whose log holds FLEXARM_TIMING, a timing panel. `write_compare_report` overlays a set
of runs (SMC / NTSMC x AVSC on / off, ...) and states the conclusions measured from their
metrics. Both take a decoded log (lcmlog.RunLog) and its metrics dict (metrics.py, plus
`configuration` and `realtime_factor` from the commands). A missing channel or field raises
FlexarmError.

Library module with third-party imports (numpy, matplotlib through its Agg canvas, no
pyplot); import it only inside a subcommand's run().
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Optional, Sequence

import numpy as np

from .errors import FlexarmError
from .lcmlog import CAN, COMMAND, TELEMETRY, TRUTH, RunLog

TIMING = "FLEXARM_TIMING"
DPI = 110
WINDOW_START_S = 2.0        # windowed figures over [2 s, T] (as metrics.py)
GRASP_TARGET_N = 10.0       # F_d (plant-model.md section 4)
GRASP_BAND_N = 0.2          # the paper scenario's grasp-force bound
TRACK_BOUND_MM = 1.0
ZOOM_START_S = 5.0          # chattering zoom window [5, 5.2] s (moved inside shorter runs)
ZOOM_LEN_S = 0.2
MAX_PLOT_POINTS = 40_000    # longer series are thinned to a min/max envelope for plotting

RUN_PLOTS = ("base_pose", "payload_tracking", "tracking_error", "modal_force", "modal_coords",
             "grasp_force", "joint_torques", "timing", "can_bus")
COMPARE_PLOTS = ("compare_error_norm", "compare_eta1", "compare_tau2_zoom", "compare_tau_tv",
                 "compare_eta1_envelope")

_STYLE = {
    "font.size": 9, "axes.titlesize": 10, "axes.labelsize": 9, "legend.fontsize": 8,
    "xtick.labelsize": 8, "ytick.labelsize": 8, "figure.titlesize": 11,
    "axes.grid": True, "grid.alpha": 0.3, "lines.linewidth": 1.1,
    "axes.formatter.useoffset": False, "axes.formatter.limits": (-4, 5),
}
# Channel -> fields each report needs.
_NEEDED: dict[str, tuple[str, ...]] = {
    TRUTH: ("tick", "t_s", "q", "payload_pose", "contact_force_N"),
    TELEMETRY: ("tick", "t_s", "xc_des", "fm_unsat"),
    COMMAND: ("tick", "t_s", "tau_Nm", "fm_N"),
}
_NEEDED_TIMING = ("exec_us", "wake_latency_us")


# --- formatting ---------------------------------------------------------------------------

def fmt(v: Any) -> str:
    """A metric or configuration value for a table: floats to 4 significant digits."""
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        f = float(v)
        if math.isnan(f):
            return "n/a"
        if math.isinf(f):
            return "inf" if f > 0 else "-inf"
        return f"{f:.4g}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(fmt(x) for x in v) + "]"
    if v is None:
        return "n/a"
    return str(v)


def _cell(v: Any) -> str:
    return fmt(v).replace("|", "\\|").replace("\n", " ")


def _unit(key: str) -> str:
    key = re.sub(r"_(p\d+|max|min|mean|median|std)$", "", key)   # exec_us_p99 -> exec_us
    for suffix, unit in (("_Nm_per_s", "N m/s"), ("_mrad", "mrad"), ("_mm", "mm"), ("_Nm", "N m"),
                         ("_us", "µs"), ("_N", "N"), ("_J", "J"), ("_ticks", "ticks"), ("_s", "s")):
        if key.endswith(suffix):
            return unit
    return {"linear": "kg m/s", "angular": "kg m²/s", "realtime_factor": "x"}.get(key, "")


def _table(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(_cell(c) for c in r) + " |" for r in rows]
    return out


def _get(metrics: dict[str, Any], path: str) -> Optional[float]:
    """metrics["a"]["b"] for path "a.b" as a finite-or-nan float, None if absent."""
    node: Any = metrics
    for part in path.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    if isinstance(node, bool) or not isinstance(node, (int, float)):
        return None
    return float(node)


# --- log access ---------------------------------------------------------------------------

def _channel(log: RunLog, name: str, fields: Sequence[str], what: str) -> dict[str, np.ndarray]:
    ch = log.channels.get(name)
    if ch is None:
        have = ", ".join(sorted(log.channels)) or "none"
        raise FlexarmError(f"{what}: the log has no {name} channel (channels: {have})")
    missing = [f for f in fields if f not in ch]
    if missing:
        raise FlexarmError(f"{what}: channel {name} lacks field(s) {', '.join(missing)}")
    n = {f: len(ch[f]) for f in fields}
    if min(n.values()) < 2:
        raise FlexarmError(f"{what}: channel {name} holds fewer than 2 messages")
    if len(set(n.values())) != 1:
        raise FlexarmError(f"{what}: channel {name} has fields of different lengths {n}")
    return {f: np.asarray(ch[f]) for f in fields}


def _cols(a: np.ndarray, width: int, name: str, what: str) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    if a.ndim != 2 or a.shape[1] < width:
        raise FlexarmError(f"{what}: field {name} has shape {a.shape}, want (n, >= {width})")
    return a


@dataclass
class _Run:
    """The series a report plots, each on its own channel's time base."""
    t: np.ndarray          # truth time [s]
    q: np.ndarray          # truth q (n, 9)
    fc: np.ndarray         # contact force [N]
    te: np.ndarray         # time of the tracking error (truth and telemetry ticks in common)
    pose: np.ndarray       # payload pose at te (n, 3)
    des: np.ndarray        # desired pose at te (n, 3)
    tc: np.ndarray         # command time [s]
    tau: np.ndarray        # (n, 3) [N m]
    fm: np.ndarray         # (n, 2) [N]
    tt: np.ndarray         # telemetry time [s]
    fm_unsat: np.ndarray   # (n, 2) [N]
    timing: Optional[dict[str, np.ndarray]]

    @property
    def err(self) -> np.ndarray:
        e: np.ndarray = self.pose - self.des
        return e

    @property
    def pos_err_mm(self) -> np.ndarray:
        e = self.err
        norm: np.ndarray = 1e3 * np.hypot(e[:, 0], e[:, 1])
        return norm

    @property
    def t_end(self) -> float:
        return float(self.t[-1])


def _extract(log: RunLog, what: str) -> _Run:
    tr = _channel(log, TRUTH, _NEEDED[TRUTH], what)
    tm = _channel(log, TELEMETRY, _NEEDED[TELEMETRY], what)
    cm = _channel(log, COMMAND, _NEEDED[COMMAND], what)
    q = _cols(tr["q"], 8, "q", what)
    pose = _cols(tr["payload_pose"], 3, "payload_pose", what)
    des = _cols(tm["xc_des"], 3, "xc_des", what)
    # Tracking error: truth minus desired at the ticks both channels hold (first occurrence).
    _, i_tr = np.unique(tr["tick"], return_index=True)
    _, i_tm = np.unique(tm["tick"], return_index=True)
    common, a, b = np.intersect1d(tr["tick"][i_tr], tm["tick"][i_tm], assume_unique=True,
                                  return_indices=True)
    if common.size < 2:
        raise FlexarmError(f"{what}: {TRUTH} and {TELEMETRY} share fewer than 2 ticks")
    ia, ib = i_tr[a], i_tm[b]
    t = np.asarray(tr["t_s"], dtype=float)
    if not np.all(np.isfinite(t)) or t[-1] <= t[0]:
        raise FlexarmError(f"{what}: {TRUTH} time stamps are not increasing")
    timing: Optional[dict[str, np.ndarray]] = None
    tch = log.channels.get(TIMING)
    if tch:   # a SIL run; the panel needs at least 2 cycles
        missing = [f for f in _NEEDED_TIMING if f not in tch]
        if missing:
            raise FlexarmError(f"{what}: channel {TIMING} lacks field(s) {', '.join(missing)}")
        if len(tch["exec_us"]) >= 2:
            timing = _channel(log, TIMING, _NEEDED_TIMING + tuple(f for f in ("period_us",) if f in tch), what)
    return _Run(t=t, q=q, fc=np.asarray(tr["contact_force_N"], dtype=float),
                te=t[ia], pose=pose[ia], des=des[ib],
                tc=np.asarray(cm["t_s"], dtype=float), tau=_cols(cm["tau_Nm"], 3, "tau_Nm", what),
                fm=_cols(cm["fm_N"], 2, "fm_N", what),
                tt=np.asarray(tm["t_s"], dtype=float), fm_unsat=_cols(tm["fm_unsat"], 2, "fm_unsat", what),
                timing=timing)


def _window(t: np.ndarray) -> np.ndarray:
    """Mask of [2 s, T] (the whole run if that is empty)."""
    w = t >= WINDOW_START_S
    return w if w.any() else np.ones_like(t, dtype=bool)


def _zoom_window(t_end: float, t_start: float = 0.0) -> tuple[float, float]:
    if t_end >= ZOOM_START_S + ZOOM_LEN_S:
        a = ZOOM_START_S
    else:
        a = max(t_start, math.floor(10.0 * (t_end - ZOOM_LEN_S)) / 10.0)
    return a, a + ZOOM_LEN_S


def _thin(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """At most MAX_PLOT_POINTS points keeping each bucket's min and max (peaks stay visible)."""
    n = t.size
    if n <= MAX_PLOT_POINTS:
        return t, y
    b = int(math.ceil(n / (MAX_PLOT_POINTS // 2)))
    m = (n // b) * b
    tb = t[:m].reshape(-1, b)
    yb = y[:m].reshape(-1, b)
    tt = np.column_stack([tb[:, 0], tb[:, b // 2]]).ravel()
    yy = np.column_stack([yb.min(axis=1), yb.max(axis=1)]).ravel()
    return np.concatenate([tt, t[m:]]), np.concatenate([yy, y[m:]])


# --- figures ------------------------------------------------------------------------------

def _new_figure(rows: int, cols: int = 1, height_per_row: float = 1.9, width: float = 8.0,
                sharex: bool = True, **gridspec: Any) -> tuple[Any, list[Any]]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, 0.9 + height_per_row * rows), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, sharex=sharex, squeeze=False, gridspec_kw=gridspec or None)
    return fig, [ax for row in axes for ax in row]


def _save(fig: Any, path: Path) -> Path:
    fig.savefig(path, dpi=DPI, format="png")
    return path


def _plot(ax: Any, t: np.ndarray, y: np.ndarray, *args: Any, **kw: Any) -> None:
    tt, yy = _thin(t, y)
    ax.plot(tt, yy, *args, **kw)


def _log_limits(ax: Any, values: Iterable[np.ndarray]) -> None:
    """Log-axis limits from the data: the first samples of a run (error 0 at t = 0) do not
    stretch the axis down to the floor."""
    v = np.concatenate([np.asarray(x, dtype=float).ravel() for x in values])
    v = v[np.isfinite(v) & (v > 0)]
    if v.size:
        ax.set_ylim(float(np.percentile(v, 1)) / 2, float(v.max()) * 2)


def _positive(y: np.ndarray) -> np.ndarray:
    return np.where(y > 0, y, np.nan)


def _plain(title: str) -> str:
    """A matplotlib title without mathtext, for markdown."""
    s = re.sub(r"\\([A-Za-z]+)", r"\1", title.replace("$", ""))
    return s.replace("{", "").replace("}", "")


def _style() -> Any:
    import matplotlib
    style: Any = _STYLE  # matplotlib types rc keys as a Literal union; ours are plain strings
    return matplotlib.rc_context(style)


@dataclass
class _Plot:
    name: str
    title: str
    note: str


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


def _fig_base(r: _Run, fig_no: str, label: str, path: Path) -> _Plot:
    title = f"Paper Fig. {fig_no}: base position ({label})"
    fig, ax = _new_figure(3)
    _plot(ax[0], r.t, r.q[:, 0], color="C0")
    _plot(ax[1], r.t, r.q[:, 1], color="C1")
    _plot(ax[2], r.t, 1e3 * r.q[:, 2], color="C2")
    ax[0].set_ylabel("$x_b$ [m]")
    ax[1].set_ylabel("$y_b$ [m]")
    ax[2].set_ylabel(r"$\theta_b$ [mrad]")
    ax[2].set_xlabel("t [s]")
    fig.suptitle(title)
    _save(fig, path)
    d = r.q[:, :3] - r.q[0, :3]
    i = np.argmax(np.abs(d), axis=0)
    note = (f"The base floats in reaction to the arm: look at the drift from the start pose, largest "
            f"|dxb| = {fmt(1e3 * abs(d[i[0], 0]))} mm, |dyb| = {fmt(1e3 * abs(d[i[1], 1]))} mm, "
            f"|dthb| = {fmt(1e3 * abs(d[i[2], 2]))} mrad.")
    return _Plot(path.stem, title, note)


def _fig_tracking(r: _Run, fig_no: str, label: str, path: Path, metrics: dict[str, Any]) -> _Plot:
    title = f"Paper Fig. {fig_no}: payload pose tracking ({label})"
    fig, ax = _new_figure(3)
    names = ("$x_c$ [m]", "$y_c$ [m]", r"$\theta_c$ [rad]")
    for k in range(3):
        _plot(ax[k], r.te, r.pose[:, k], color=f"C{k}", lw=2.6, alpha=0.8, label="actual")
        _plot(ax[k], r.te, r.des[:, k], color="k", ls="--", lw=0.9, label="desired")
        ax[k].set_ylabel(names[k])
    fig.legend(handles=[ax[0].lines[0], ax[0].lines[1]], loc="outside lower center", ncol=2)
    ax[2].set_xlabel("t [s]")
    fig.suptitle(title)
    _save(fig, path)
    ts = _get(metrics, "tracking.t_settle_1mm_s")
    ts_txt = fmt(ts) if ts is not None else fmt(_settle(r.te, r.pos_err_mm, TRACK_BOUND_MM))
    note = (f"Look at how fast the actual pose (coloured) lands on the desired one (dashed): the x-y "
            f"error stays below {fmt(TRACK_BOUND_MM)} mm from t = {ts_txt} s on.")
    return _Plot(path.stem, title, note)


def _settle(t: np.ndarray, err: np.ndarray, bound: float) -> float:
    above = np.nonzero(err >= bound)[0]
    if above.size == 0:
        return float(t[0])
    return float("nan") if above[-1] + 1 >= t.size else float(t[above[-1] + 1])


def _fig_error(r: _Run, fig_no: str, label: str, path: Path) -> _Plot:
    title = f"Paper Fig. {fig_no}: payload tracking error ({label})"
    fig, ax = _new_figure(4, height_per_row=1.7)
    e = r.err
    _plot(ax[0], r.te, 1e3 * e[:, 0], color="C0")
    _plot(ax[1], r.te, 1e3 * e[:, 1], color="C1")
    _plot(ax[2], r.te, 1e3 * e[:, 2], color="C2")
    ax[0].set_ylabel("$e_x$ [mm]")
    ax[1].set_ylabel("$e_y$ [mm]")
    ax[2].set_ylabel(r"$e_\theta$ [mrad]")
    norm = _positive(r.pos_err_mm)
    _plot(ax[3], r.te, norm, color="k", lw=0.9, label=r"$\|(e_x, e_y)\|$")
    _log_limits(ax[3], [norm, np.array([TRACK_BOUND_MM])])
    ax[3].axhline(TRACK_BOUND_MM, color="C3", ls="--", lw=1.0, label=f"{fmt(TRACK_BOUND_MM)} mm")
    ts = _settle(r.te, r.pos_err_mm, TRACK_BOUND_MM)
    if math.isfinite(ts) and ts > r.te[0]:
        ax[3].axvline(ts, color="C3", ls=":", lw=1.0, label=f"settled {fmt(ts)} s")
    ax[3].set_yscale("log")
    ax[3].set_ylabel("x-y error norm [mm]")
    ax[3].legend(loc="lower left", ncol=3)
    ax[3].set_xlabel("t [s]")
    fig.suptitle(title)
    _save(fig, path)
    w = _window(r.te)
    note = (f"Look at the log panel: the x-y error norm crosses the {fmt(TRACK_BOUND_MM)} mm line "
            f"for good at t = {fmt(ts)} s; over [2 s, T] it peaks at {fmt(float(r.pos_err_mm[w].max()))} mm.")
    return _Plot(path.stem, title, note)


def _fig_modal_force(r: _Run, label: str, path: Path) -> _Plot:
    title = f"Paper Fig. 11: modal force $F_m$ ({label})"
    fig, ax = _new_figure(2)
    for k in range(2):
        _plot(ax[k], r.tt, r.fm_unsat[:, k], color="0.6", lw=1.6, label="before saturation")
        _plot(ax[k], r.tc, r.fm[:, k], color=f"C{k}", lw=1.0, label="commanded")
        ax[k].set_ylabel(f"$F_{{m{k + 1}}}$ [N]")
    fig.legend(handles=[ax[0].lines[0], ax[0].lines[1]], loc="outside lower center", ncol=2)
    ax[1].set_xlabel("t [s]")
    fig.suptitle(title)
    _save(fig, path)
    if not np.any(r.fm):
        note = "F_m is identically zero (AVSC off): the flexible mode is left to itself."
    else:
        w = _window(r.tc)
        peak = np.abs(r.fm).max(axis=0)
        rms = np.sqrt(np.mean(np.square(r.fm[w]), axis=0))
        n = min(r.fm.shape[0], r.fm_unsat.shape[0])
        sat = int(np.count_nonzero(np.any(np.abs(r.fm[:n] - r.fm_unsat[:n]) > 1e-9, axis=1)))
        note = (f"Look at the start-up transient (peaks {fmt(peak[0])} N, {fmt(peak[1])} N) and the small "
                f"steady level after it (RMS over [2 s, T] {fmt(rms[0])} N, {fmt(rms[1])} N); "
                f"saturated in {sat} ticks.")
    return _Plot(path.stem, title, note)


def _fig_modal_coords(r: _Run, label: str, path: Path) -> _Plot:
    title = f"Paper Fig. 12: flexible-link modal coordinates ({label})"
    fig, ax = _new_figure(2)
    _plot(ax[0], r.t, 1e3 * r.q[:, 6], color="C0")
    _plot(ax[1], r.t, 1e3 * r.q[:, 7], color="C1")
    ax[0].set_ylabel(r"$\eta_1$ [mm]")
    ax[1].set_ylabel(r"$\eta_2$ [mm]")
    ax[1].set_xlabel("t [s]")
    fig.suptitle(title)
    _save(fig, path)
    w = _window(r.t)
    e1 = 1e3 * np.abs(r.q[w, 6]).max()
    e2 = 1e3 * np.abs(r.q[w, 7]).max()
    note = (f"Look at the amplitude left after the transient: max |eta1| over [2 s, T] is {fmt(e1)} mm, "
            f"max |eta2| {fmt(e2)} mm (the second mode is much stiffer).")
    return _Plot(path.stem, title, note)


def _fig_grasp(r: _Run, label: str, path: Path) -> _Plot:
    title = f"Paper Fig. 13: grasp force between end-effector and payload ({label})"
    fig, ax = _new_figure(2, sharex=False)
    lo, hi = GRASP_TARGET_N - GRASP_BAND_N, GRASP_TARGET_N + GRASP_BAND_N
    band = f"{fmt(GRASP_TARGET_N)} ± {fmt(GRASP_BAND_N)} N"
    for a in ax:
        a.axhspan(lo, hi, color="C2", alpha=0.15, lw=0, label=band)
        a.axhline(GRASP_TARGET_N, color="C2", ls="--", lw=1.0, label=f"target {fmt(GRASP_TARGET_N)} N")
    _plot(ax[0], r.t, r.fc, color="C0", label="$F_c$")
    ax[0].set_ylabel("$F_c$ [N]")
    ax[0].set_title("whole run")
    ax[0].legend(loc="lower right", ncol=3)
    z = r.t >= min(1.0, r.t[-1] / 2)
    _plot(ax[1], r.t[z], r.fc[z], color="C0")
    fz = r.fc[z]
    pad = 0.05
    ax[1].set_ylim(min(lo, float(fz.min())) - pad, max(hi, float(fz.max())) + pad)
    ax[1].set_title(f"zoom, t ≥ {fmt(float(r.t[z][0]))} s")
    ax[1].set_ylabel("$F_c$ [N]")
    ax[1].set_xlabel("t [s]")
    ax[0].set_xlabel("t [s]")
    fig.suptitle(title)
    _save(fig, path)
    inside = bool(np.all((fz >= lo) & (fz <= hi)))
    note = (f"Look at the zoom: after t = {fmt(float(r.t[z][0]))} s the force ranges over "
            f"[{fmt(float(fz.min()))}, {fmt(float(fz.max()))}] N, "
            f"{'inside' if inside else 'NOT inside'} the {band} band.")
    return _Plot(path.stem, title, note)


def _fig_torques(r: _Run, label: str, path: Path) -> _Plot:
    title = f"Joint torques $\\tau$ ({label})"
    fig, ax = _new_figure(3)
    for k in range(3):
        _plot(ax[k], r.tc, r.tau[:, k], color=f"C{k}")
        ax[k].set_ylabel(f"$\\tau_{k + 1}$ [N m]")
    ax[2].set_xlabel("t [s]")
    a, b = _zoom_window(float(r.tc[-1]), float(r.tc[0]))
    ins = ax[1].inset_axes((0.6, 0.45, 0.38, 0.5))
    m = (r.tc >= a) & (r.tc <= b)
    ins.plot(r.tc[m], r.tau[m, 1], color="C1", lw=0.8)
    ins.text(0.02, 0.95, f"zoom t in [{fmt(a)}, {fmt(b)}] s", transform=ins.transAxes, fontsize=7,
             va="top", ha="left")
    ins.tick_params(labelsize=6)
    fig.suptitle(title)
    _save(fig, path)
    peak = np.abs(r.tau).max(axis=0)
    note = (f"Look at the start-up peaks ({', '.join(fmt(p) for p in peak)} N m) and, in the inset, "
            f"whether tau_2 chatters once the sliding surface is reached.")
    return _Plot(path.stem, title, note)


def _fig_timing(timing: dict[str, np.ndarray], path: Path) -> _Plot:
    title = "Controller timing (FLEXARM_TIMING): execution time and wake-up latency"
    ex = np.asarray(timing["exec_us"], dtype=float)
    lat = np.asarray(timing["wake_latency_us"], dtype=float)
    per = np.asarray(timing.get("period_us", np.empty(0)), dtype=float)
    if per.size == ex.size and np.all(np.isfinite(per)) and np.all(per >= 0) and per.sum() > 0:
        tx = 1e-6 * (np.cumsum(per) - per[0])
        xl = "time since first cycle [s]"
    else:
        tx = np.arange(ex.size, dtype=float)
        xl = "cycle"
    fig, ax = _new_figure(3, sharex=False, height_per_row=1.9)
    fin = ex[np.isfinite(ex)]
    ax[0].hist(fin, bins=100, color="C0", log=True)
    for p, ls in ((50, "--"), (99, "-."), (99.9, ":")):
        ax[0].axvline(float(np.percentile(fin, p)), color="C3", ls=ls, lw=1.0,
                      label=f"p{fmt(p)} {fmt(float(np.percentile(fin, p)))} µs")
    ax[0].set_xlabel("execution time [µs]")
    ax[0].set_ylabel("cycles")
    ax[0].legend(loc="upper right")
    _plot(ax[1], tx, ex, color="C0", lw=0.7)
    ax[1].set_ylabel("exec [µs]")
    _plot(ax[2], tx, lat, color="C1", lw=0.7)
    ax[2].set_ylabel("wake latency [µs]")
    ax[2].set_xlabel(xl)
    ax[2].sharex(ax[1])
    fig.suptitle(title)
    _save(fig, path)
    note = (f"Look at the histogram's tail (max {fmt(float(fin.max()))} µs, p99 "
            f"{fmt(float(np.percentile(fin, 99)))} µs) and at latency spikes in the time series "
            f"(max {fmt(float(np.nanmax(lat)))} µs).")
    return _Plot(path.stem, title, note)


def _fig_can_bus(frames: dict[str, np.ndarray], mode: np.ndarray, tc: np.ndarray, rate_hz: float,
                 path: Path) -> _Plot:
    """CAN runs: the bus time of every SYNC period (each frame's worst-case bit time, as the
    plant metered it) against the 60 % budget, frames per period, and the safe-state ticks."""
    title = "CAN bus: measured load per SYNC period, frames, safe state"
    tick = frames["tick"]
    ok = tick >= 0
    tick, busy, dirn = tick[ok], frames["frame_time_ns"][ok].astype(float), frames["direction"][ok]
    first = int(tick.min()) if tick.size else 0
    n = int(tick.max()) - first + 1 if tick.size else 0
    load = 100.0 * np.bincount(tick - first, weights=busy, minlength=n) * 1e-9 * rate_hz
    t = (first + np.arange(n)) / rate_hz
    fig, ax = _new_figure(3, height_per_row=1.9)
    _plot(ax[0], t, load, color="C0", lw=0.7)
    ax[0].axhline(60.0, color="C3", ls="--", lw=1.0, label="budget 60 %")
    ax[0].set_ylabel("bus load [%]")
    ax[0].legend(loc="lower right")
    for d, name, c in ((1, "sent by the arm's nodes", "C0"), (0, "sent by the flight computer", "C1")):
        _plot(ax[1], t, np.bincount(tick[dirn == d] - first, minlength=n), color=c, lw=0.7, label=name)
    ax[1].set_ylabel("frames / period")
    ax[1].legend(loc="lower right")
    _plot(ax[2], tc, (mode == 1).astype(float), color="C3", lw=0.8)
    ax[2].set_ylabel("SAFE applied")
    ax[2].set_xlabel("t [s]")
    fig.suptitle(title)
    _save(fig, path)
    note = (f"Worst period {fmt(float(load.max()) if n else 0.0)} %, mean {fmt(float(load.mean()) if n else 0.0)} % "
            f"(the periodic schedule's worst tick is 57.6 % in the FD profile, docs/can.md); "
            f"{int((mode == 1).sum())} ticks in the safe state.")
    return _Plot(path.stem, title, note)


# --- markdown -----------------------------------------------------------------------------

_GROUPS = ("tracking", "vibration", "grasp", "effort", "momentum_drift", "timing", "transport")


def _metrics_rows(metrics: dict[str, Any]) -> list[tuple[str, str, str, str]]:
    rows: list[tuple[str, str, str, str]] = []
    groups = list(_GROUPS) + [k for k, v in metrics.items()
                              if isinstance(v, dict) and k not in _GROUPS and k != "configuration"]
    for g in groups:
        sub = metrics.get(g)
        if not isinstance(sub, dict):
            continue
        for k, v in sub.items():
            if isinstance(v, dict):  # e.g. transport.e2e: one row per entry
                rows += [(g, f"{k}.{kk}", fmt(vv), _unit(kk)) for kk, vv in v.items()]
            else:
                rows.append((g, k, fmt(v), _unit(k)))
    for k, v in metrics.items():
        if isinstance(v, dict):
            continue
        val = f"`{v}`" if k == "log_digest" else fmt(v)
        rows.append(("run", k, val, _unit(k)))
    return rows


def _write_md(path: Path, lines: list[str]) -> Path:
    path.write_text("\n".join(lines).rstrip() + "\n", encoding="utf-8")
    return path


def _clear_stale(plots: Path, names: Iterable[str], keep: Iterable[str]) -> None:
    """Removes this module's own plots of a previous report that this one does not write."""
    kept = set(keep)
    for n in names:
        p = plots / f"{n}.png"
        if n not in kept and p.is_file():
            p.unlink()


def _embed(lines: list[str], plots: list[_Plot]) -> None:
    for p in plots:
        t = _plain(p.title)
        lines += [f"### {t}", "", f"![{t}](plots/{p.name}.png)", "", p.note, ""]


def _mkdirs(d: Path) -> Path:
    try:
        (d / "plots").mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise FlexarmError(f"{d}: cannot create the report directory: {e}") from e
    return d / "plots"


def write_run_report(run_dir: Path, log: RunLog, metrics: dict[str, Any], title: str) -> Path:
    """run_dir/report.md + run_dir/plots/*.png for one run; returns the report's path."""
    r = _extract(log, f"report {run_dir}")
    plots_dir = _mkdirs(run_dir)
    config = metrics.get("configuration") if isinstance(metrics.get("configuration"), dict) else {}
    assert isinstance(config, dict)
    f_base, f_track, f_err = _controller_names(config)
    label = _run_label(config)
    makers: list[tuple[str, Callable[[Path], _Plot]]] = [
        ("base_pose", lambda p: _fig_base(r, f_base, label, p)),
        ("payload_tracking", lambda p: _fig_tracking(r, f_track, label, p, metrics)),
        ("tracking_error", lambda p: _fig_error(r, f_err, label, p)),
        ("modal_force", lambda p: _fig_modal_force(r, label, p)),
        ("modal_coords", lambda p: _fig_modal_coords(r, label, p)),
        ("grasp_force", lambda p: _fig_grasp(r, label, p)),
        ("joint_torques", lambda p: _fig_torques(r, label, p)),
    ]
    timing = r.timing
    if timing is not None:
        makers.append(("timing", lambda p: _fig_timing(timing, p)))
    frames = log.channels.get(CAN)
    if frames is not None and frames["tick"].size:
        rate = float(round(1.0 / float(np.median(np.diff(r.tc))))) if r.tc.size > 1 else 1000.0  # the control rate
        mode = np.asarray(log.channels[COMMAND]["mode"])
        makers.append(("can_bus", lambda p: _fig_can_bus(frames, mode, r.tc, rate, p)))
    _clear_stale(plots_dir, RUN_PLOTS, (n for n, _ in makers))
    with _style():
        plots = [make(plots_dir / f"{name}.png") for name, make in makers]

    lines = [f"# {title}", "",
             f"Run of {fmt(r.t_end - float(r.t[0]))} s ({r.t.size} truth samples), controller: {label}. "
             f"Windowed figures are over [{fmt(WINDOW_START_S)} s, T].", "",
             "## Configuration", ""]
    lines += _table(("key", "value"), config.items()) if config else ["(no configuration in the metrics)"]
    lines += ["", "## Metrics", ""]
    lines += _table(("group", "metric", "value", "unit"), _metrics_rows(metrics))
    lines += ["", "## Plots", ""]
    _embed(lines, plots)
    return _write_md(run_dir / "report.md", lines)


# --- comparison ---------------------------------------------------------------------------

@dataclass
class _Case:
    label: str
    run: _Run
    metrics: dict[str, Any]
    controller: str    # "ntsmc" / "smc" / ""
    switching: str
    avsc: str          # "on" / "off" / ""
    regularized: bool
    color: str
    style: str

    @property
    def family(self) -> tuple[str, str, bool]:
        return self.controller, self.switching, self.regularized

    @property
    def family_name(self) -> str:
        s = f"{self.controller.upper() or '?'} {self.switching}".strip()
        return s if self.regularized else s + " (unregularized)"


def _case(i: int, label: str, log: RunLog, metrics: dict[str, Any]) -> _Case:
    if not isinstance(metrics, dict):
        raise FlexarmError(f"case {label!r}: metrics is not a dict")
    cfg = metrics.get("configuration") if isinstance(metrics.get("configuration"), dict) else {}
    assert isinstance(cfg, dict)
    low = label.lower()
    ctrl = str(cfg.get("controller") or ("ntsmc" if "ntsmc" in low else "smc" if "smc" in low else ""))
    sw = str(cfg.get("switching") or next((s for s in ("fuzzy", "sat", "sgn") if s in low), ""))
    avsc = str(cfg.get("avsc") or ("off" if re.search(r"avsc\W*off", low) else "on" if "avsc" in low else ""))
    reg = cfg.get("ntsmc_regularized")
    regularized = bool(reg) if isinstance(reg, bool) else "unregularized" not in low
    if ctrl != "ntsmc":
        regularized = True
    return _Case(label, _extract(log, f"case {label!r}"), metrics, ctrl, sw, avsc, regularized,
                 color=f"C{i % 10}", style="--" if avsc == "off" else "-")


def _ratio(a: Optional[float], b: Optional[float]) -> Optional[float]:
    if a is None or b is None or not (math.isfinite(a) and math.isfinite(b)) or b == 0:
        return None
    return a / b


def _times(x: Optional[float]) -> str:
    return "n/a" if x is None else f"{fmt(x)}x"


def _conclusions(cases: list[_Case]) -> list[str]:
    out: list[str] = []
    families: dict[tuple[str, str, bool], list[_Case]] = {}
    for c in cases:
        families.setdefault(c.family, []).append(c)
    # AVSC on vs off, same tracking law.
    for fam in families.values():
        on = next((c for c in fam if c.avsc == "on"), None)
        off = next((c for c in fam if c.avsc == "off"), None)
        if on is None or off is None:
            continue
        rms = _ratio(_get(off.metrics, "vibration.eta1_rms_mm"), _get(on.metrics, "vibration.eta1_rms_mm"))
        mx = _ratio(_get(off.metrics, "vibration.eta1_max_mm"), _get(on.metrics, "vibration.eta1_max_mm"))
        tv = _ratio(_get(off.metrics, "effort.tau_tv_Nm_per_s"), _get(on.metrics, "effort.tau_tv_Nm_per_s"))
        if rms is None:
            continue
        verb = "reduces" if rms >= 1 else "INCREASES"
        factor = rms if rms >= 1 else 1 / rms
        out.append(f"{on.family_name}: AVSC on {verb} eta1 RMS over [2 s, T] by {_times(factor)} "
                   f"({fmt(_get(off.metrics, 'vibration.eta1_rms_mm'))} mm off -> "
                   f"{fmt(_get(on.metrics, 'vibration.eta1_rms_mm'))} mm on) and eta1 max by {_times(mx)}; "
                   f"torque TV off / on = {_times(tv)}; payload position RMS "
                   f"{fmt(_get(off.metrics, 'tracking.pos_rms_mm'))} mm off vs "
                   f"{fmt(_get(on.metrics, 'tracking.pos_rms_mm'))} mm on.")
    # NTSMC vs SMC, same AVSC setting (regularized NTSMC only).
    for avsc in sorted({c.avsc for c in cases}):
        nt = [c for c in cases if c.controller == "ntsmc" and c.regularized and c.avsc == avsc]
        sm = [c for c in cases if c.controller == "smc" and c.avsc == avsc]
        for a in nt:
            for b in sm:
                ta, tb = _get(a.metrics, "tracking.t_settle_1mm_s"), _get(b.metrics, "tracking.t_settle_1mm_s")
                sp = _ratio(tb, ta)
                if sp is None:
                    continue
                faster = "faster" if sp >= 1 else "slower"
                out.append(
                    f"AVSC {avsc or '?'}: {a.family_name} reaches the {fmt(TRACK_BOUND_MM)} mm bound after "
                    f"{fmt(ta)} s against {fmt(tb)} s for {b.family_name} "
                    f"({_times(sp if sp >= 1 else 1 / sp)} {faster}); steady position error RMS "
                    f"{fmt(_get(a.metrics, 'tracking.pos_rms_mm'))} mm vs "
                    f"{fmt(_get(b.metrics, 'tracking.pos_rms_mm'))} mm; torque TV ratio "
                    f"{a.family_name} / {b.family_name} = "
                    f"{fmt(_ratio(_get(a.metrics, 'effort.tau_tv_Nm_per_s'), _get(b.metrics, 'effort.tau_tv_Nm_per_s')))}.")
    # Regularized vs as-written NTSMC.
    for a in cases:
        if a.controller == "ntsmc" and not a.regularized:
            ref = next((c for c in cases if c.controller == "ntsmc" and c.regularized
                        and c.switching == a.switching and c.avsc == a.avsc), None)
            if ref is not None:
                out.append(
                    f"{a.label}: settles in {fmt(_get(a.metrics, 'tracking.t_settle_1mm_s'))} s vs "
                    f"{fmt(_get(ref.metrics, 'tracking.t_settle_1mm_s'))} s regularized, torque TV "
                    f"{fmt(_get(a.metrics, 'effort.tau_tv_Nm_per_s'))} vs "
                    f"{fmt(_get(ref.metrics, 'effort.tau_tv_Nm_per_s'))} N m/s, tau max "
                    f"{fmt(a.metrics.get('effort', {}).get('tau_max_Nm'))} vs "
                    f"{fmt(ref.metrics.get('effort', {}).get('tau_max_Nm'))} N m.")
    # Chattering and grasp over all cases.
    tvs = [(c, _get(c.metrics, "effort.tau_tv_Nm_per_s")) for c in cases]
    tvs_ok = [(c, v) for c, v in tvs if v is not None and math.isfinite(v)]
    if len(tvs_ok) >= 2:
        lo = min(tvs_ok, key=lambda x: x[1])
        hi = max(tvs_ok, key=lambda x: x[1])
        out.append(f"Torque total variation: lowest {fmt(lo[1])} N m/s ({lo[0].label}), highest "
                   f"{fmt(hi[1])} N m/s ({hi[0].label}), {_times(_ratio(hi[1], lo[1]))} apart.")
    dev = [(c, _get(c.metrics, "grasp.fg_mean_N"), _get(c.metrics, "grasp.fg_min_after_1s_N"),
            _get(c.metrics, "grasp.fg_max_after_1s_N")) for c in cases]
    dev_ok = [d for d in dev if d[1] is not None]
    if dev_ok:
        worst = max(abs(d[1] - GRASP_TARGET_N) for d in dev_ok if d[1] is not None)
        which = "every case" if len(dev_ok) == len(cases) else f"each of the {len(dev_ok)} cases with grasp metrics"
        bounds = [(d[2], d[3]) for d in dev_ok if d[2] is not None and d[3] is not None]
        inside = all(GRASP_TARGET_N - GRASP_BAND_N <= lo_ and hi_ <= GRASP_TARGET_N + GRASP_BAND_N
                     for lo_, hi_ in bounds)
        band = (f"; after 1 s the force stays {'inside' if inside else 'OUTSIDE'} the "
                f"{fmt(GRASP_TARGET_N)} ± {fmt(GRASP_BAND_N)} N band" +
                ("" if len(bounds) == len(dev_ok) else f" in the {len(bounds)} cases that report it")
                if bounds else "")
        out.append(f"Grasp force: mean within {fmt(worst)} N of {fmt(GRASP_TARGET_N)} N in {which}{band}.")
    return out


def _envelope(y: np.ndarray, window: int) -> np.ndarray:
    from scipy.ndimage import maximum_filter1d
    return np.asarray(maximum_filter1d(np.abs(y), size=max(1, window), mode="nearest"))


def _mode_period_s(cases: list[_Case]) -> float:
    """First-mode period from zero crossings of the most oscillating case (clamped)."""
    best = max(cases, key=lambda c: float(np.std(c.run.q[_window(c.run.t), 6])))
    w = _window(best.run.t)
    t, e = best.run.t[w], best.run.q[w, 6]
    e = e - e.mean()
    zc = np.nonzero(np.diff(np.signbit(e)))[0]
    period = 2.0 * float(np.mean(np.diff(t[zc]))) if zc.size >= 3 else 0.3
    return min(max(period, 0.02), 1.0)


def _fig_cmp_error(cases: list[_Case], path: Path) -> _Plot:
    title = "Payload position error norm, all cases (cf. paper Figs. 7 and 10: SMC vs NTSMC convergence)"
    fig, (ax,) = _new_figure(1, height_per_row=3.6)
    for c in cases:
        _plot(ax, c.run.te, _positive(c.run.pos_err_mm), color=c.color, ls=c.style, lw=0.9, label=c.label)
        ts = _settle(c.run.te, c.run.pos_err_mm, TRACK_BOUND_MM)
        if math.isfinite(ts) and ts > c.run.te[0]:
            ax.axvline(ts, color=c.color, ls=":", lw=0.9)
    ax.axhline(TRACK_BOUND_MM, color="k", ls="--", lw=1.0, label=f"{fmt(TRACK_BOUND_MM)} mm")
    ax.set_yscale("log")
    _log_limits(ax, [c.run.pos_err_mm for c in cases] + [np.array([TRACK_BOUND_MM])])
    ax.set_xlabel("t [s]")
    ax.set_ylabel("x-y position error norm [mm]")
    fig.legend(loc="outside lower center", ncol=min(3, len(cases) + 1))
    ax.set_title("dotted verticals: time each case settles below 1 mm for good", fontsize=8)
    fig.suptitle(title)
    _save(fig, path)
    st = ", ".join(f"{c.label} {fmt(_settle(c.run.te, c.run.pos_err_mm, TRACK_BOUND_MM))} s" for c in cases)
    return _Plot(path.stem, title, f"Look at where each curve last crosses the 1 mm line ({st}).")


def _fig_cmp_eta1(cases: list[_Case], path: Path) -> _Plot:
    title = "First modal coordinate eta1, AVSC on vs off (cf. paper Fig. 12)"
    fams: dict[tuple[str, str, bool], list[_Case]] = {}
    for c in cases:
        fams.setdefault(c.family, []).append(c)
    fig, ax = _new_figure(len(fams), height_per_row=2.2)
    for a, fam in zip(ax, fams.values()):
        for c in fam:
            _plot(a, c.run.t, 1e3 * c.run.q[:, 6], color=c.color, ls=c.style, lw=0.9, label=c.label)
        a.set_ylabel(r"$\eta_1$ [mm]")
        a.set_title(fam[0].family_name)
        a.legend(loc="upper right")
    ax[-1].set_xlabel("t [s]")
    fig.suptitle(title)
    _save(fig, path)
    return _Plot(path.stem, title,
                 "Look at the dashed (AVSC off) curves ringing at the first-mode frequency while the "
                 "solid (AVSC on) ones stay near zero after the transient.")


def _fig_cmp_tau2(cases: list[_Case], path: Path) -> tuple[_Plot, list[tuple[str, float]]]:
    t_end = min(float(c.run.tc[-1]) for c in cases)
    t0 = max(float(c.run.tc[0]) for c in cases)
    a, b = _zoom_window(t_end, t0)
    title = f"Chattering view: $\\tau_2$ over t in [{fmt(a)}, {fmt(b)}] s, per case"
    fig, ax = _new_figure(len(cases), height_per_row=1.35)
    tv_win: list[tuple[str, float]] = []
    for x, c in zip(ax, cases):
        m = (c.run.tc >= a) & (c.run.tc <= b)
        y = c.run.tau[m, 1]
        x.plot(c.run.tc[m], y, color=c.color, ls="-", lw=0.9)
        tv = float(np.abs(np.diff(y)).sum() / max(b - a, 1e-12)) if y.size >= 2 else float("nan")
        tv_win.append((c.label, tv))
        x.set_ylabel(r"$\tau_2$ [N m]")
        x.set_title(f"{c.label}  (TV of tau_2 in window {fmt(tv)} N m/s)", fontsize=8, loc="left")
    ax[-1].set_xlabel("t [s]")
    ax[-1].set_xlim(a, b)
    fig.suptitle(title)
    _save(fig, path)
    note = ("Look at high-frequency switching in each panel (each has its own y scale): " +
            ", ".join(f"{lbl} {fmt(v)} N m/s" for lbl, v in tv_win) + " (tau_2 total variation in the window).")
    return _Plot(path.stem, title, note), tv_win


def _fig_cmp_tv(cases: list[_Case], path: Path) -> _Plot:
    title = "Joint-torque total variation over [2 s, T] per case (chattering measure)"
    vals = [_get(c.metrics, "effort.tau_tv_Nm_per_s") for c in cases]
    fig, (ax,) = _new_figure(1, height_per_row=0.45 * len(cases) + 0.8, sharex=False)
    y = np.arange(len(cases))
    v = np.array([np.nan if x is None else x for x in vals], dtype=float)
    ax.barh(y, np.nan_to_num(v), color=[c.color for c in cases], edgecolor="k", lw=0.5)
    for i, (c, x) in enumerate(zip(cases, v)):
        if c.avsc == "off":
            ax.patches[i].set_hatch("//")
        ax.text(0 if math.isnan(x) else x, i, f"  {fmt(x)}", va="center", fontsize=8)
    ax.set_yticks(y, [c.label for c in cases])
    ax.invert_yaxis()
    ax.set_xlabel(r"$\sum_k |\Delta\tau_k|$ / duration [N m/s]")
    pos = v[np.isfinite(v) & (v > 0)]
    if pos.size and pos.max() > 30 * pos.min():   # e.g. an unregularized NTSMC next to the others
        ax.set_xscale("log")
        ax.set_xlim(pos.min() / 2, pos.max() * 4)
        ax.set_xlabel(r"$\sum_k |\Delta\tau_k|$ / duration [N m/s] (log axis)")
    else:
        ax.set_xlim(0, 1.18 * float(pos.max()) if pos.size else 1.0)
    ax.grid(axis="y", visible=False)
    fig.suptitle(title)
    _save(fig, path)
    return _Plot(path.stem, title,
                 "Look at the bar lengths: a longer bar means more torque variation per second "
                 "(hatched: AVSC off); values are metrics.effort.tau_tv_Nm_per_s.")


def _fig_cmp_envelope(cases: list[_Case], path: Path) -> _Plot:
    period = _mode_period_s(cases)
    title = "First-mode amplitude envelope |eta1|, AVSC on vs off (log scale)"
    fig, (ax,) = _new_figure(1, height_per_row=3.4)
    envs: list[np.ndarray] = []
    for c in cases:
        dt = float(np.median(np.diff(c.run.t))) if c.run.t.size > 1 else 1e-3
        env = _envelope(1e3 * c.run.q[:, 6], int(round(period / max(dt, 1e-9))))
        envs.append(env)
        _plot(ax, c.run.t, _positive(env), color=c.color, ls=c.style, lw=1.1, label=c.label)
    ax.set_yscale("log")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(r"envelope of $|\eta_1|$ [mm]")
    ax.set_title(f"running max of |eta1| over one first-mode period ({fmt(period)} s, from zero crossings)",
                 fontsize=8)
    _log_limits(ax, envs)
    fig.legend(loc="outside lower center", ncol=min(3, len(cases)))
    fig.suptitle(title)
    _save(fig, path)
    return _Plot(path.stem, title,
                 "Look at the vertical gap between solid (AVSC on) and dashed (AVSC off) curves of the same "
                 "controller: on a log axis it is the vibration reduction factor.")


_CMP_COLUMNS: tuple[tuple[str, str], ...] = (
    ("t_settle [s]", "tracking.t_settle_1mm_s"),
    ("pos_rms [mm]", "tracking.pos_rms_mm"),
    ("pos_max [mm]", "tracking.pos_max_mm"),
    ("att_rms [mrad]", "tracking.att_rms_mrad"),
    ("eta1_rms [mm]", "vibration.eta1_rms_mm"),
    ("eta1_max [mm]", "vibration.eta1_max_mm"),
    ("fg_mean [N]", "grasp.fg_mean_N"),
    ("fg_std [N]", "grasp.fg_std_N"),
    ("tau_TV [N m/s]", "effort.tau_tv_Nm_per_s"),
    ("RTF", "realtime_factor"),
)


def write_compare_report(out_dir: Path, cases: list[tuple[str, RunLog, dict[str, Any]]], title: str) -> Path:
    """out_dir/report.md + out_dir/plots/*.png comparing runs (label, log, metrics); returns the path."""
    if not cases:
        raise FlexarmError("compare report: no cases")
    cs = [_case(i, label, log, m) for i, (label, log, m) in enumerate(cases)]
    plots_dir = _mkdirs(out_dir)
    with _style():
        plots = [_fig_cmp_error(cs, plots_dir / "compare_error_norm.png"),
                 _fig_cmp_eta1(cs, plots_dir / "compare_eta1.png")]
        p_zoom, _ = _fig_cmp_tau2(cs, plots_dir / "compare_tau2_zoom.png")
        plots += [p_zoom, _fig_cmp_tv(cs, plots_dir / "compare_tau_tv.png"),
                  _fig_cmp_envelope(cs, plots_dir / "compare_eta1_envelope.png")]
    _clear_stale(plots_dir, COMPARE_PLOTS, (p.name for p in plots))

    lines = [f"# {title}", "",
             f"{len(cs)} runs. Windowed figures are over [{fmt(WINDOW_START_S)} s, T]; t_settle is the time "
             f"after which the payload x-y error stays below {fmt(TRACK_BOUND_MM)} mm.", "",
             "## Metrics", ""]
    lines += _table(["case"] + [h for h, _ in _CMP_COLUMNS],
                    [[c.label] + [_get(c.metrics, p) for _, p in _CMP_COLUMNS] for c in cs])
    lines += ["", "## Configurations", ""]
    cfg_keys = ("controller", "switching", "avsc", "ntsmc_regularized", "duration_s", "config", "gain_hash")
    lines += _table(["case"] + list(cfg_keys),
                    [[c.label] + [(c.metrics.get("configuration") or {}).get(k) for k in cfg_keys] for c in cs])
    lines += ["", "## Conclusions (computed from the metrics above)", ""]
    concl = _conclusions(cs)
    lines += [f"- {s}" for s in concl] if concl else ["- (no comparable pairs of cases)"]
    lines += ["", "## Plots", ""]
    _embed(lines, plots)
    return _write_md(out_dir / "report.md", lines)
