"""The overlay figures of a comparison report: error norms, eta1 per tracking law, the tau_2
chattering zoom, torque total variation per case, and the first-mode envelope. Each writes
one PNG and returns a Plot whose note states, from the data, what to look at.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..analysis.metrics import settle_time, total_variation_rate
from .cases import Case
from .markdown import Plot, fmt, get
from .plotting import finish, log_limits, new_figure, plot, positive
from .series import TRACK_BOUND_MM, window, zoom_window


def _envelope(y: np.ndarray, size: int) -> np.ndarray:
    """Running max of |y| over `size` samples."""
    from scipy.ndimage import maximum_filter1d
    return np.asarray(maximum_filter1d(np.abs(y), size=max(1, size), mode="nearest"))


def _mode_period_s(cases: list[Case]) -> float:
    """First-mode period from zero crossings of the most oscillating case (clamped)."""
    best = max(cases, key=lambda c: float(np.std(c.run.q[window(c.run.t, c.run.window_start), 6])))
    w = window(best.run.t, best.run.window_start)
    t, e = best.run.t[w], best.run.q[w, 6]
    e = e - e.mean()
    zc = np.nonzero(np.diff(np.signbit(e)))[0]
    period = 2.0 * float(np.mean(np.diff(t[zc]))) if zc.size >= 3 else 0.3
    return min(max(period, 0.02), 1.0)


def fig_cmp_error(cases: list[Case], path: Path) -> Plot:
    title = "Payload position error norm, all cases (cf. paper Figs. 7 and 10: SMC vs NTSMC convergence)"
    fig, (ax,) = new_figure(1, height_per_row=3.6)
    for c in cases:
        plot(ax, c.run.t, positive(c.run.pos_err_mm), color=c.color, ls=c.style, lw=0.9, label=c.label)
        ts = settle_time(c.run.t, c.run.pos_err_mm, TRACK_BOUND_MM)
        if math.isfinite(ts) and ts > c.run.t[0]:
            ax.axvline(ts, color=c.color, ls=":", lw=0.9)
    ax.axhline(TRACK_BOUND_MM, color="k", ls="--", lw=1.0, label=f"{fmt(TRACK_BOUND_MM)} mm")
    ax.set_yscale("log")
    log_limits(ax, [c.run.pos_err_mm for c in cases] + [np.array([TRACK_BOUND_MM])])
    ax.set_xlabel("t [s]")
    ax.set_ylabel("x-y position error norm [mm]")
    fig.legend(loc="outside lower center", ncol=min(3, len(cases) + 1))
    ax.set_title("dotted verticals: time each case settles below 1 mm for good", fontsize=8)
    st = ", ".join(f"{c.label} {fmt(settle_time(c.run.t, c.run.pos_err_mm, TRACK_BOUND_MM))} s" for c in cases)
    return finish(fig, title, path, f"Look at where each curve last crosses the 1 mm line ({st}).")


def fig_cmp_eta1(cases: list[Case], path: Path) -> Plot:
    title = "First modal coordinate eta1, AVSC on vs off (cf. paper Fig. 12)"
    fams: dict[tuple[str, str, bool], list[Case]] = {}
    for c in cases:
        fams.setdefault(c.family, []).append(c)
    fig, ax = new_figure(len(fams), height_per_row=2.2)
    for a, fam in zip(ax, fams.values()):
        for c in fam:
            plot(a, c.run.t, 1e3 * c.run.q[:, 6], color=c.color, ls=c.style, lw=0.9, label=c.label)
        a.set_ylabel(r"$\eta_1$ [mm]")
        a.set_title(fam[0].family_name)
        a.legend(loc="upper right")
    ax[-1].set_xlabel("t [s]")
    return finish(fig, title, path,
                  "Look at the dashed (AVSC off) curves ringing at the first-mode frequency while the "
                  "solid (AVSC on) ones stay near zero after the transient.")


def fig_cmp_tau2(cases: list[Case], path: Path) -> Plot:
    t_end = min(float(c.run.tc[-1]) for c in cases)
    t0 = max(float(c.run.tc[0]) for c in cases)
    a, b = zoom_window(t_end, t0)
    title = f"Chattering view: $\\tau_2$ over t in [{fmt(a)}, {fmt(b)}] s, per case"
    fig, ax = new_figure(len(cases), height_per_row=1.35)
    tv_win: list[tuple[str, float]] = []
    for x, c in zip(ax, cases):
        m = (c.run.tc >= a) & (c.run.tc <= b)
        y = c.run.tau[m, 1]
        x.plot(c.run.tc[m], y, color=c.color, ls="-", lw=0.9)
        tv = total_variation_rate(c.run.tc[m], y) if y.size >= 2 else float("nan")
        tv_win.append((c.label, tv))
        x.set_ylabel(r"$\tau_2$ [N m]")
        x.set_title(f"{c.label}  (TV of tau_2 in window {fmt(tv)} N m/s)", fontsize=8, loc="left")
    ax[-1].set_xlabel("t [s]")
    ax[-1].set_xlim(a, b)
    note = ("Look at high-frequency switching in each panel (each has its own y scale): " +
            ", ".join(f"{lbl} {fmt(v)} N m/s" for lbl, v in tv_win) + " (tau_2 total variation in the window).")
    return finish(fig, title, path, note)


def fig_cmp_tv(cases: list[Case], path: Path) -> Plot:
    title = f"Joint-torque total variation over [{fmt(cases[0].run.window_start)} s, T] per case (chattering measure)"
    vals = [get(c.metrics, "effort.tau_tv_Nm_per_s") for c in cases]
    fig, (ax,) = new_figure(1, height_per_row=0.45 * len(cases) + 0.8, sharex=False)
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
    return finish(fig, title, path,
                  "Look at the bar lengths: a longer bar means more torque variation per second "
                  "(hatched: AVSC off); values are metrics.effort.tau_tv_Nm_per_s.")


def fig_cmp_envelope(cases: list[Case], path: Path) -> Plot:
    period = _mode_period_s(cases)
    title = "First-mode amplitude envelope |eta1|, AVSC on vs off (log scale)"
    fig, (ax,) = new_figure(1, height_per_row=3.4)
    envs: list[np.ndarray] = []
    for c in cases:
        dt = float(np.median(np.diff(c.run.t))) if c.run.t.size > 1 else 1e-3
        env = _envelope(1e3 * c.run.q[:, 6], int(round(period / max(dt, 1e-9))))
        envs.append(env)
        plot(ax, c.run.t, positive(env), color=c.color, ls=c.style, lw=1.1, label=c.label)
    ax.set_yscale("log")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(r"envelope of $|\eta_1|$ [mm]")
    ax.set_title(f"running max of |eta1| over one first-mode period ({fmt(period)} s, from zero crossings)",
                 fontsize=8)
    log_limits(ax, envs)
    fig.legend(loc="outside lower center", ncol=min(3, len(cases)))
    return finish(fig, title, path,
                  "Look at the vertical gap between solid (AVSC on) and dashed (AVSC off) curves of the same "
                  "controller: on a log axis it is the vibration reduction factor.")

