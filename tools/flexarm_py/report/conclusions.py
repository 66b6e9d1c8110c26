"""The comparison report's conclusions: sentences computed from the cases' metrics (AVSC on
vs off per tracking law, NTSMC vs SMC per AVSC setting, NTSMC as written vs regularized,
chattering and grasp over all cases). Pairs that are missing are left out.
"""

from __future__ import annotations

import math

from ..analysis.metrics import window_label
from .cases import Case
from ..analysis.summary import NOT_SETTLED
from .markdown import fmt, get, ratio, times
from .series import GRASP_BAND_N, GRASP_TARGET_N, TRACK_BOUND_MM


def conclusions(cases: list[Case]) -> list[str]:
    """The sentences, in this order: AVSC, tracking laws, NTSMC as written, chattering, grasp."""
    return (_avsc(cases) + _laws(cases) + _as_written(cases) + _chattering(cases) + _grasp(cases))


def _avsc(cases: list[Case]) -> list[str]:
    """AVSC on vs off, same tracking law."""
    out: list[str] = []
    families: dict[tuple[str, str, bool], list[Case]] = {}
    for c in cases:
        families.setdefault(c.family, []).append(c)
    for fam in families.values():
        on = next((c for c in fam if c.avsc == "on"), None)
        off = next((c for c in fam if c.avsc == "off"), None)
        if on is None or off is None:
            continue
        rms = ratio(get(off.metrics, "vibration.eta1_rms_mm"), get(on.metrics, "vibration.eta1_rms_mm"))
        mx = ratio(get(off.metrics, "vibration.eta1_max_mm"), get(on.metrics, "vibration.eta1_max_mm"))
        tv = ratio(get(off.metrics, "effort.tau_tv_Nm_per_s"), get(on.metrics, "effort.tau_tv_Nm_per_s"))
        if rms is None:
            continue
        verb = "reduces" if rms >= 1 else "INCREASES"
        factor = rms if rms >= 1 else 1 / rms
        out.append(f"{on.family_name}: AVSC on {verb} eta1 RMS over {window_label(on.metrics)} by {times(factor)} "
                   f"({fmt(get(off.metrics, 'vibration.eta1_rms_mm'))} mm off -> "
                   f"{fmt(get(on.metrics, 'vibration.eta1_rms_mm'))} mm on) and eta1 max by {times(mx)}; "
                   f"torque TV off / on = {times(tv)}; payload position RMS "
                   f"{fmt(get(off.metrics, 'tracking.pos_rms_mm'))} mm off vs "
                   f"{fmt(get(on.metrics, 'tracking.pos_rms_mm'))} mm on.")
    return out


def _laws(cases: list[Case]) -> list[str]:
    """NTSMC vs SMC, same AVSC setting (regularized NTSMC only)."""
    out: list[str] = []
    for avsc in sorted({c.avsc for c in cases}):
        nt = [c for c in cases if c.controller == "ntsmc" and c.regularized and c.avsc == avsc]
        sm = [c for c in cases if c.controller == "smc" and c.avsc == avsc]
        for a in nt:
            for b in sm:
                ta, tb = get(a.metrics, "tracking.t_settle_1mm_s"), get(b.metrics, "tracking.t_settle_1mm_s")
                sp = ratio(tb, ta)
                if sp is None:
                    continue
                faster = "faster" if sp >= 1 else "slower"
                tv = ratio(get(a.metrics, "effort.tau_tv_Nm_per_s"), get(b.metrics, "effort.tau_tv_Nm_per_s"))
                out.append(
                    f"AVSC {avsc or '?'}: {a.family_name} reaches the {fmt(TRACK_BOUND_MM)} mm bound after "
                    f"{fmt(ta)} s against {fmt(tb)} s for {b.family_name} "
                    f"({times(sp if sp >= 1 else 1 / sp)} {faster}); steady position error RMS "
                    f"{fmt(get(a.metrics, 'tracking.pos_rms_mm'))} mm vs "
                    f"{fmt(get(b.metrics, 'tracking.pos_rms_mm'))} mm; torque TV ratio "
                    f"{a.family_name} / {b.family_name} = {fmt(tv)}.")
    return out


def _settle(c: Case) -> str:
    t = get(c.metrics, "tracking.t_settle_1mm_s")
    return NOT_SETTLED if t is None or math.isnan(t) else f"{fmt(t)} s"


def _as_written(cases: list[Case]) -> list[str]:
    """Regularized vs as-written NTSMC, same switching and AVSC."""
    out: list[str] = []
    for a in cases:
        if a.controller == "ntsmc" and not a.regularized:
            ref = next((c for c in cases if c.controller == "ntsmc" and c.regularized
                        and c.switching == a.switching and c.avsc == a.avsc), None)
            if ref is not None:
                out.append(
                    f"{a.label}: 1 mm settle time {_settle(a)} vs {_settle(ref)} regularized, torque TV "
                    f"{fmt(get(a.metrics, 'effort.tau_tv_Nm_per_s'))} vs "
                    f"{fmt(get(ref.metrics, 'effort.tau_tv_Nm_per_s'))} N m/s, tau max "
                    f"{fmt(a.metrics.get('effort', {}).get('tau_max_Nm'))} vs "
                    f"{fmt(ref.metrics.get('effort', {}).get('tau_max_Nm'))} N m.")
    return out


def _chattering(cases: list[Case]) -> list[str]:
    """Lowest and highest torque total variation over all cases."""
    tvs = [(c, get(c.metrics, "effort.tau_tv_Nm_per_s")) for c in cases]
    tvs_ok = [(c, v) for c, v in tvs if v is not None and math.isfinite(v)]
    if len(tvs_ok) < 2:
        return []
    lo = min(tvs_ok, key=lambda x: x[1])
    hi = max(tvs_ok, key=lambda x: x[1])
    return [f"Torque total variation: lowest {fmt(lo[1])} N m/s ({lo[0].label}), highest "
            f"{fmt(hi[1])} N m/s ({hi[0].label}), {times(ratio(hi[1], lo[1]))} apart."]


def _grasp(cases: list[Case]) -> list[str]:
    """The grasp force's mean and band over all cases."""
    dev = [(get(c.metrics, "grasp.fg_mean_N"), get(c.metrics, "grasp.fg_min_after_1s_N"),
            get(c.metrics, "grasp.fg_max_after_1s_N")) for c in cases]
    means = [d[0] for d in dev if d[0] is not None]
    if not means:
        return []
    worst = max(abs(m - GRASP_TARGET_N) for m in means)
    which = "every case" if len(means) == len(cases) else f"each of the {len(means)} cases with grasp metrics"
    bounds = [(lo, hi) for m, lo, hi in dev if m is not None and lo is not None and hi is not None]
    inside = all(GRASP_TARGET_N - GRASP_BAND_N <= lo and hi <= GRASP_TARGET_N + GRASP_BAND_N for lo, hi in bounds)
    band = (f"; after 1 s the force stays {'inside' if inside else 'OUTSIDE'} the "
            f"{fmt(GRASP_TARGET_N)} ± {fmt(GRASP_BAND_N)} N band" +
            ("" if len(bounds) == len(means) else f" in the {len(bounds)} cases that report it")
            if bounds else "")
    return [f"Grasp force: mean within {fmt(worst)} N of {fmt(GRASP_TARGET_N)} N in {which}{band}."]
