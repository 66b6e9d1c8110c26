"""The figures of one run's report: the paper's figures 5-13 for that run's controller, the
joint torques, the payload's x-y path, and for SIL runs the timing panel and (over CAN) the bus
load. Each writes one PNG and returns a Plot whose note states, from the data, what to look at.
A maneuver's segment starts are marked on every time axis (plotting.segment_lines).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..analysis.metrics import rms, settle_time
from .markdown import Plot, fmt, get
from .plotting import SEGMENT_GID, finish, log_limits, new_figure, plot, plot_path, positive, segment_lines
from .series import GRASP_BAND_N, GRASP_TARGET_N, TRACK_BOUND_MM, Run, window, zoom_window


PATH_MIN_SPAN_M = 0.02   # the path plot spans at least this much (a hold is a point)
SAME_PLACE_M = 1e-3      # segment starts closer than this share one label on the path


def starts(r: Run) -> list[tuple[float, str]]:
    """(start time, kind) of each segment of the run's maneuver ([] for the paper's circle)."""
    return [(g.start_s, g.kind) for g in r.segments]


def fig_base(r: Run, fig_no: str, label: str, path: Path) -> Plot:
    title = f"Paper Fig. {fig_no}: base position ({label})"
    fig, ax = new_figure(3)
    plot(ax[0], r.t, r.q[:, 0], color="C0")
    plot(ax[1], r.t, r.q[:, 1], color="C1")
    plot(ax[2], r.t, 1e3 * r.q[:, 2], color="C2")
    ax[0].set_ylabel("$x_b$ [m]")
    ax[1].set_ylabel("$y_b$ [m]")
    ax[2].set_ylabel(r"$\theta_b$ [mrad]")
    ax[2].set_xlabel("t [s]")
    d = r.q[:, :3] - r.q[0, :3]
    i = np.argmax(np.abs(d), axis=0)
    segment_lines(ax, starts(r))
    note = (f"The base floats in reaction to the arm: look at the drift from the start pose, largest "
            f"|dxb| = {fmt(1e3 * abs(d[i[0], 0]))} mm, |dyb| = {fmt(1e3 * abs(d[i[1], 1]))} mm, "
            f"|dthb| = {fmt(1e3 * abs(d[i[2], 2]))} mrad.")
    return finish(fig, title, path, note)


def fig_tracking(r: Run, fig_no: str, label: str, path: Path, metrics: dict[str, Any]) -> Plot:
    title = f"Paper Fig. {fig_no}: payload pose tracking ({label})"
    fig, ax = new_figure(3)
    names = ("$x_c$ [m]", "$y_c$ [m]", r"$\theta_c$ [rad]")
    for k in range(3):
        plot(ax[k], r.t, r.pose[:, k], color=f"C{k}", lw=2.6, alpha=0.8, label="actual")
        plot(ax[k], r.t, r.des[:, k], color="k", ls="--", lw=0.9, label="desired")
        ax[k].set_ylabel(names[k])
    fig.legend(handles=[ax[0].lines[0], ax[0].lines[1]], loc="outside lower center", ncol=2)
    ax[2].set_xlabel("t [s]")
    segment_lines(ax, starts(r))
    ts = get(metrics, "tracking.t_settle_1mm_s")
    if ts is None:
        ts = settle_time(r.t, r.pos_err_mm, TRACK_BOUND_MM)
    stays = (f"stays below {fmt(TRACK_BOUND_MM)} mm from t = {fmt(ts)} s on" if math.isfinite(ts)
             else f"is not below {fmt(TRACK_BOUND_MM)} mm for good within the run (not settled)")
    note = (f"Look at how fast the actual pose (coloured) lands on the desired one (dashed): the x-y "
            f"error {stays}.")
    return finish(fig, title, path, note)


def fig_error(r: Run, fig_no: str, label: str, path: Path) -> Plot:
    title = f"Paper Fig. {fig_no}: payload tracking error ({label})"
    fig, ax = new_figure(4, height_per_row=1.7)
    e = r.err
    plot(ax[0], r.t, 1e3 * e[:, 0], color="C0")
    plot(ax[1], r.t, 1e3 * e[:, 1], color="C1")
    plot(ax[2], r.t, 1e3 * e[:, 2], color="C2")
    ax[0].set_ylabel("$e_x$ [mm]")
    ax[1].set_ylabel("$e_y$ [mm]")
    ax[2].set_ylabel(r"$e_\theta$ [mrad]")
    norm = positive(r.pos_err_mm)
    plot(ax[3], r.t, norm, color="k", lw=0.9, label=r"$\|(e_x, e_y)\|$")
    log_limits(ax[3], [norm, np.array([TRACK_BOUND_MM])])
    ax[3].axhline(TRACK_BOUND_MM, color="C3", ls="--", lw=1.0, label=f"{fmt(TRACK_BOUND_MM)} mm")
    ts = settle_time(r.t, r.pos_err_mm, TRACK_BOUND_MM)
    if math.isfinite(ts) and ts > r.t[0]:
        ax[3].axvline(ts, color="C3", ls=":", lw=1.0, label=f"settled {fmt(ts)} s")
    ax[3].set_yscale("log")
    ax[3].set_ylabel("x-y error norm [mm]")
    ax[3].legend(loc="lower left", ncol=3)
    ax[3].set_xlabel("t [s]")
    segment_lines(ax, starts(r))
    w = window(r.t, r.window_start)
    crosses = (f"crosses the {fmt(TRACK_BOUND_MM)} mm line for good at t = {fmt(ts)} s" if math.isfinite(ts)
               else f"does not settle below the {fmt(TRACK_BOUND_MM)} mm line within the run (not settled)")
    note = (f"Look at the log panel: the x-y error norm {crosses}; over [{fmt(r.window_start)} s, T] it peaks at "
            f"{fmt(float(r.pos_err_mm[w].max()))} mm.")
    return finish(fig, title, path, note)


def _boundary_labels(r: Run) -> list[tuple[np.ndarray, str]]:
    """(x-y point, label) of the segment starts within the run on the desired path; consecutive
    starts at one place (a hold, then the move from its pose) share a label."""
    out: list[tuple[np.ndarray, str]] = []
    for g in (g for g in r.segments if g.start_s <= r.t[-1]):
        xy, name = g.start_pose()[:2], f"{g.index} {g.kind}"
        if out and float(np.hypot(*(out[-1][0] - xy))) < SAME_PLACE_M:
            out[-1] = (out[-1][0], f"{out[-1][1]}, {name}")
        else:
            out.append((xy, name))
    return out


def _equal_span(ax: Any, xy: np.ndarray) -> float:
    """Equal axes, one span in x and y (at least PATH_MIN_SPAN_M) around the path's centre; returns
    the centre's x."""
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    half = max(PATH_MIN_SPAN_M, float((hi - lo).max())) * 0.55
    c = 0.5 * (lo + hi)
    ax.set_xlim(c[0] - half, c[0] + half)
    ax.set_ylim(c[1] - half, c[1] + half)
    ax.set_aspect("equal", adjustable="box")
    return float(c[0])


def fig_path(r: Run, label: str, path: Path) -> Plot:
    """The payload's x-y path against the desired one on equal axes: the shape the scenario asks
    for, which the time plots show only coordinate by coordinate; a maneuver's segment starts
    marked on the desired path."""
    title = f"Payload path in the x-y plane ({label})"
    fig, ax = new_figure(1, height_per_row=5.2, width=6.4)
    a = ax[0]
    plot_path(a, r.pose[:, 0], r.pose[:, 1], color="C0", lw=2.6, alpha=0.6, label="actual")
    plot_path(a, r.des[:, 0], r.des[:, 1], color="k", ls="--", lw=0.9, label="desired")
    a.plot(*r.des[0, :2], "o", color="C2", ms=6, label=f"start (t = {fmt(float(r.t[0]))} s)")
    a.plot(*r.des[-1, :2], "s", color="C3", ms=6, mfc="none", label=f"end, desired (t = {fmt(float(r.t[-1]))} s)")
    a.plot(*r.pose[-1, :2], "x", color="C3", ms=7, label="end, actual")
    centre = _equal_span(a, np.vstack([r.pose[:, :2], r.des[:, :2]]))
    marks = _boundary_labels(r)
    for xy, text in marks:
        left = bool(xy[0] > centre)  # the label towards the middle: never off the axes
        a.plot(*xy, "D", color="C1", ms=4, gid=SEGMENT_GID)
        a.annotate(text, xy, xytext=(-5 if left else 5, 5), textcoords="offset points", fontsize=7, color="C1",
                   ha="right" if left else "left")
    if marks:
        a.plot([], [], "D", color="C1", ms=4, label="segment start (index kind)")
    a.set_xlabel("$x_c$ [m]")
    a.set_ylabel("$y_c$ [m]")
    a.legend(loc="best", fontsize=7)
    length = float(np.hypot(*np.diff(r.des[:, :2], axis=0).T).sum())
    i = int(np.argmax(r.pos_err_mm))
    note = (f"Look at the shape: the desired path is {fmt(length)} m long; at this scale the actual one lies on it "
            f"within the x-y error, at most {fmt(float(r.pos_err_mm[i]))} mm (t = {fmt(float(r.t[i]))} s; the error "
            f"plot shows it)")
    flown = sum(1 for g in r.segments if g.start_s <= r.t[-1])
    if r.segments:
        note += f"; the diamonds are the starts of the {flown} of {len(r.segments)} segments that begin within the run"
    return finish(fig, title, path, note + ".")


def fig_modal_force(r: Run, label: str, path: Path) -> Plot:
    title = f"Paper Fig. 11: modal force $F_m$ ({label})"
    fig, ax = new_figure(2)
    for k in range(2):
        plot(ax[k], r.tt, r.fm_unsat[:, k], color="0.6", lw=1.6, label="before saturation")
        plot(ax[k], r.tc, r.fm[:, k], color=f"C{k}", lw=1.0, label="commanded")
        ax[k].set_ylabel(f"$F_{{m{k + 1}}}$ [N]")
    fig.legend(handles=[ax[0].lines[0], ax[0].lines[1]], loc="outside lower center", ncol=2)
    ax[1].set_xlabel("t [s]")
    segment_lines(ax, starts(r))
    if not np.any(r.fm):
        note = "F_m is identically zero (AVSC off): the flexible mode is left to itself."
    else:
        w = window(r.tc, r.window_start)
        peak = np.abs(r.fm).max(axis=0)
        level = [rms(r.fm[w, k]) for k in range(2)]
        n = min(r.fm.shape[0], r.fm_unsat.shape[0])
        sat = int(np.count_nonzero(np.any(np.abs(r.fm[:n] - r.fm_unsat[:n]) > 1e-9, axis=1)))
        note = (f"Look at the start-up transient (peaks {fmt(peak[0])} N, {fmt(peak[1])} N) and the small "
                f"steady level after it (RMS over [{fmt(r.window_start)} s, T] {fmt(level[0])} N, {fmt(level[1])} N); "
                f"saturated in {sat} ticks.")
    return finish(fig, title, path, note)


def fig_modal_coords(r: Run, label: str, path: Path) -> Plot:
    title = f"Paper Fig. 12: flexible-link modal coordinates ({label})"
    fig, ax = new_figure(2)
    plot(ax[0], r.t, 1e3 * r.q[:, 6], color="C0")
    plot(ax[1], r.t, 1e3 * r.q[:, 7], color="C1")
    ax[0].set_ylabel(r"$\eta_1$ [mm]")
    ax[1].set_ylabel(r"$\eta_2$ [mm]")
    ax[1].set_xlabel("t [s]")
    segment_lines(ax, starts(r))
    w = window(r.t, r.window_start)
    e1 = 1e3 * np.abs(r.q[w, 6]).max()
    e2 = 1e3 * np.abs(r.q[w, 7]).max()
    note = (f"Look at the amplitude left after the transient: max |eta1| over [{fmt(r.window_start)} s, T] is {fmt(e1)} mm, "
            f"max |eta2| {fmt(e2)} mm (the second mode is much stiffer).")
    return finish(fig, title, path, note)


def fig_grasp(r: Run, label: str, path: Path) -> Plot:
    title = f"Paper Fig. 13: grasp force between end-effector and payload ({label})"
    fig, ax = new_figure(2, sharex=False)
    lo, hi = GRASP_TARGET_N - GRASP_BAND_N, GRASP_TARGET_N + GRASP_BAND_N
    band = f"{fmt(GRASP_TARGET_N)} ± {fmt(GRASP_BAND_N)} N"
    for a in ax:
        a.axhspan(lo, hi, color="C2", alpha=0.15, lw=0, label=band)
        a.axhline(GRASP_TARGET_N, color="C2", ls="--", lw=1.0, label=f"target {fmt(GRASP_TARGET_N)} N")
    plot(ax[0], r.t, r.fc, color="C0", label="$F_c$")
    ax[0].set_ylabel("$F_c$ [N]")
    ax[0].set_title("whole run")
    ax[0].legend(loc="lower right", ncol=3)
    z = r.t >= min(1.0, r.t[-1] / 2)
    plot(ax[1], r.t[z], r.fc[z], color="C0")
    fz = r.fc[z]
    pad = 0.05
    ax[1].set_ylim(min(lo, float(fz.min())) - pad, max(hi, float(fz.max())) + pad)
    ax[1].set_title(f"zoom, t ≥ {fmt(float(r.t[z][0]))} s")
    ax[1].set_ylabel("$F_c$ [N]")
    ax[1].set_xlabel("t [s]")
    ax[0].set_xlabel("t [s]")
    segment_lines(ax, starts(r))
    inside = bool(np.all((fz >= lo) & (fz <= hi)))
    note = (f"Look at the zoom: after t = {fmt(float(r.t[z][0]))} s the force ranges over "
            f"[{fmt(float(fz.min()))}, {fmt(float(fz.max()))}] N, "
            f"{'inside' if inside else 'NOT inside'} the {band} band.")
    return finish(fig, title, path, note)


def fig_torques(r: Run, label: str, path: Path) -> Plot:
    title = f"Joint torques $\\tau$ ({label})"
    fig, ax = new_figure(3)
    for k in range(3):
        plot(ax[k], r.tc, r.tau[:, k], color=f"C{k}")
        ax[k].set_ylabel(f"$\\tau_{k + 1}$ [N m]")
    ax[2].set_xlabel("t [s]")
    a, b = zoom_window(float(r.tc[-1]), float(r.tc[0]))
    ins = ax[1].inset_axes((0.6, 0.45, 0.38, 0.5))
    m = (r.tc >= a) & (r.tc <= b)
    ins.plot(r.tc[m], r.tau[m, 1], color="C1", lw=0.8)
    ins.text(0.02, 0.95, f"zoom t in [{fmt(a)}, {fmt(b)}] s", transform=ins.transAxes, fontsize=7,
             va="top", ha="left")
    ins.tick_params(labelsize=6)
    segment_lines(ax, starts(r))
    peak = np.abs(r.tau).max(axis=0)
    note = (f"Look at the start-up peaks ({', '.join(fmt(p) for p in peak)} N m) and, in the inset, "
            f"whether tau_2 chatters once the sliding surface is reached.")
    return finish(fig, title, path, note)


def fig_timing(timing: dict[str, np.ndarray], path: Path, lockstep: bool,
               marks: Sequence[tuple[float, str]] = ()) -> Plot:
    """Execution time (histogram, time series) and, in real time, the wake-up latency; in lockstep
    no timer wakes the firmware (the sample does), so there is no latency panel. marks: the
    segment starts (starts()), drawn in real time only: there the time since the first cycle is
    the run's time; in lockstep it is the wall clock's (the run goes faster)."""
    title = ("Controller timing (FLEXARM_TIMING): execution time" + ("" if lockstep else " and wake-up latency"))
    ex = np.asarray(timing["exec_us"], dtype=float)
    lat = np.asarray(timing["wake_latency_us"], dtype=float)
    per = np.asarray(timing.get("period_us", np.empty(0)), dtype=float)
    if per.size == ex.size and np.all(np.isfinite(per)) and np.all(per >= 0) and per.sum() > 0:
        tx = 1e-6 * (np.cumsum(per) - per[0])
        xl = "time since first cycle [s]"
    else:
        tx = np.arange(ex.size, dtype=float)
        xl = "cycle"
    fig, ax = new_figure(2 if lockstep else 3, sharex=False, height_per_row=1.9)
    fin = ex[np.isfinite(ex)]
    ax[0].hist(fin, bins=100, color="C0", log=True)
    for p, ls in ((50, "--"), (99, "-."), (99.9, ":")):
        ax[0].axvline(float(np.percentile(fin, p)), color="C3", ls=ls, lw=1.0,
                      label=f"p{fmt(p)} {fmt(float(np.percentile(fin, p)))} µs")
    ax[0].set_xlabel("execution time [µs]")
    ax[0].set_ylabel("cycles")
    ax[0].legend(loc="upper right")
    plot(ax[1], tx, ex, color="C0", lw=0.7)
    ax[1].set_ylabel("exec [µs]")
    tail = f"Look at the histogram's tail (max {fmt(float(fin.max()))} µs, p99 {fmt(float(np.percentile(fin, 99)))} µs)"
    if xl != "cycle" and not lockstep:
        segment_lines(ax[1:], marks)
    if lockstep:
        ax[1].set_xlabel(xl)
        return finish(fig, title, path, f"{tail}. Wake-up latency: n/a in lockstep (the sample starts each cycle, "
                                        "no timer).")
    plot(ax[2], tx, lat, color="C1", lw=0.7)
    ax[2].set_ylabel("wake latency [µs]")
    ax[2].set_xlabel(xl)
    ax[2].sharex(ax[1])
    note = f"{tail} and at latency spikes in the time series (max {fmt(float(np.nanmax(lat)))} µs)."
    return finish(fig, title, path, note)


def fig_can_bus(frames: dict[str, np.ndarray], mode: np.ndarray, tc: np.ndarray, rate_hz: float,
                 path: Path, marks: Sequence[tuple[float, str]] = ()) -> Plot:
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
    fig, ax = new_figure(3, height_per_row=1.9)
    plot(ax[0], t, load, color="C0", lw=0.7)
    ax[0].axhline(60.0, color="C3", ls="--", lw=1.0, label="budget 60 %")
    ax[0].set_ylabel("bus load [%]")
    ax[0].legend(loc="lower right")
    for d, name, c in ((1, "sent by the arm's nodes", "C0"), (0, "sent by the flight computer", "C1")):
        plot(ax[1], t, np.bincount(tick[dirn == d] - first, minlength=n), color=c, lw=0.7, label=name)
    ax[1].set_ylabel("frames / period")
    ax[1].legend(loc="lower right")
    plot(ax[2], tc, (mode == 1).astype(float), color="C3", lw=0.8)
    ax[2].set_ylabel("SAFE applied")
    ax[2].set_xlabel("t [s]")
    segment_lines(ax, marks)
    note = (f"Worst period {fmt(float(load.max()) if n else 0.0)} %, mean {fmt(float(load.mean()) if n else 0.0)} % "
            f"(the periodic schedule's worst tick is 57.6 % in the FD profile, docs/can.md); "
            f"{int((mode == 1).sum())} ticks in the safe state.")
    return finish(fig, title, path, note)

