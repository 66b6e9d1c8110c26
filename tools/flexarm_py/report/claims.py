"""The paper's claims (its abstract, section 5 and conclusions), one by one, each beside the
figure flexarm measures for it in a comparison's cases and a verdict decided from those
numbers by the rule stated with the claim:

- reproduced: the paper's method as it writes it passes the test;
- corrected: only with a correction of the paper does it pass: flexarm's regularized NTSMC
  passes where the NTSMC as written fails (or was not run), or the claim rests on a part the
  paper gets wrong and flexarm corrects (the correction is stated with the claim);
- refuted: the test fails;
- not testable: the comparison has no case that measures it.

Cases are (label, metrics) pairs as `tools/flexarm compare` makes them (SMC / NTSMC x AVSC
on / off and the NTSMC as written); a claim whose cases are missing is not testable. Pure
Python over the metrics dicts (cases.kind_of tells what each case runs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Optional

from .cases import Kind, kind_of
from .markdown import fmt, get, ratio, table, times
from .series import GRASP_BAND_N, GRASP_TARGET_N, TRACK_BOUND_MM

REPRODUCED, CORRECTED, REFUTED, NOT_TESTABLE = "reproduced", "corrected", "refuted", "not testable"

CHATTER_FACTOR = 3.0      # a law chatters when its torque TV exceeds 3x the boundary-layer SMC's
REDUCED_BELOW = 0.95      # "reduces" needs at least 5 % less than the reference
VIBRATION_FACTOR = 10.0   # suppression: first-mode RMS down by an order of magnitude
BLOW_UP_FACTOR = 10.0     # a singular input would dwarf the SMC's peak torque; 10x bounds "finite"

_SETTLE, _TV, _ETA1 = "tracking.t_settle_1mm_s", "effort.tau_tv_Nm_per_s", "vibration.eta1_rms_mm"
Metrics = dict[str, Any]


@dataclass(frozen=True)
class Finding:
    verdict: str
    measured: str


class Cases:
    """The comparison's cases by what they run."""

    def __init__(self, cases: list[tuple[str, Metrics]]) -> None:
        self.items: list[tuple[Kind, Metrics]] = [(kind_of(label, m), m) for label, m in cases]

    def find(self, controller: str, avsc: str, regularized: bool = True,
             switching: Optional[str] = None) -> Optional[Metrics]:
        return next((m for k, m in self.items if k.controller == controller and k.avsc == avsc
                     and k.regularized == regularized and switching in (None, k.switching)), None)

    @property
    def all(self) -> list[Metrics]:
        return [m for _, m in self.items]


def _paper_or_corrected(as_written: Optional[bool], regularized: Optional[bool]) -> str:
    """The verdict from the NTSMC as written and flexarm's regularized NTSMC (None: not run)."""
    if as_written:
        return REPRODUCED
    if regularized:
        return CORRECTED
    return NOT_TESTABLE if as_written is None and regularized is None else REFUTED


def _with_correction(ok: Optional[bool]) -> str:
    """The verdict of a claim that rests on a part flexarm corrects."""
    return NOT_TESTABLE if ok is None else CORRECTED if ok else REFUTED


def _ntsmc_vs_smc(cs: Cases, avsc: str, test: Callable[[Metrics, Metrics], Optional[float]],
                  passes: Callable[[float], bool]) -> tuple[str, list[str]]:
    """Applies test(ntsmc, smc) -> figure to the NTSMC as written and the regularized one
    against the SMC with the same AVSC; the verdict and one 'name figure' per NTSMC run."""
    smc = cs.find("smc", avsc)
    results: dict[bool, Optional[bool]] = {True: None, False: None}
    parts: list[str] = []
    for reg, name in ((True, "regularized"), (False, "as written")):
        nt = cs.find("ntsmc", avsc, regularized=reg)
        if smc is None or nt is None:
            continue
        x = test(nt, smc)
        results[reg] = x is not None and passes(x)
        parts.append(f"{name} {times(x)}")
    return _paper_or_corrected(results[False], results[True]), parts


def _convergence(cs: Cases) -> Finding:
    verdict, parts = _ntsmc_vs_smc(cs, "on", lambda nt, smc: ratio(get(smc, _SETTLE), get(nt, _SETTLE)),
                                   lambda x: x > 1.0)
    if verdict == NOT_TESTABLE:
        return Finding(verdict, "no NTSMC and SMC cases with AVSC on")
    nt, smc = cs.find("ntsmc", "on"), cs.find("smc", "on")
    detail = (f"; 1 mm settle {fmt(get(nt, _SETTLE))} s vs {fmt(get(smc, _SETTLE))} s, steady RMS "
              f"{fmt(get(nt, 'tracking.pos_rms_mm'))} vs {fmt(get(smc, 'tracking.pos_rms_mm'))} mm"
              if nt is not None and smc is not None else "")
    return Finding(verdict, "NTSMC settles faster than SMC by: " + ", ".join(parts) + detail)


def _accuracy(cs: Cases) -> Finding:
    ok: dict[bool, Optional[bool]] = {}
    parts = []
    for reg, name in ((True, "regularized"), (False, "as written")):
        m = cs.find("ntsmc", "on", regularized=reg)
        mx = get(m, "tracking.pos_max_mm") if m is not None else None
        ok[reg] = None if m is None else mx is not None and mx < TRACK_BOUND_MM
        if m is not None:
            parts.append(f"{name} {fmt(mx)} mm")
    return Finding(_paper_or_corrected(ok[False], ok[True]),
                   "max x-y error over [2 s, T], NTSMC + AVSC: " + (", ".join(parts) or "no case")
                   + f" (bound {fmt(TRACK_BOUND_MM)} mm)")


def _chattering_inhibited(cs: Cases) -> Finding:
    verdict, parts = _ntsmc_vs_smc(cs, "on", lambda nt, smc: ratio(get(nt, _TV), get(smc, _TV)),
                                   lambda x: x <= CHATTER_FACTOR)
    return Finding(verdict, "torque TV NTSMC / SMC (AVSC on): " + (", ".join(parts) or "no cases"))


def _chattering_reduced(cs: Cases) -> Finding:
    verdicts, parts = [], []
    for avsc in ("on", "off"):
        v, p = _ntsmc_vs_smc(cs, avsc, lambda nt, smc: ratio(get(nt, _TV), get(smc, _TV)),
                             lambda x: x < REDUCED_BELOW)
        if v != NOT_TESTABLE:
            verdicts.append(v)
            parts.append(f"AVSC {avsc}: " + ", ".join(p))
    order = (REFUTED, CORRECTED, REPRODUCED)   # the claim is as good as its worst setting
    verdict = next((v for v in order if v in verdicts), NOT_TESTABLE)
    return Finding(verdict, "torque TV NTSMC / SMC: " + ("; ".join(parts) or "no cases"))


def _fuzzy_vs_sgn(cs: Cases) -> Finding:
    for controller in ("ntsmc", "smc"):
        for avsc in ("on", "off"):
            fz = cs.find(controller, avsc, switching="fuzzy")
            sg = cs.find(controller, avsc, switching="sgn")
            if fz is not None and sg is not None:
                r = ratio(get(fz, _TV), get(sg, _TV))
                return Finding(REPRODUCED if r is not None and r < REDUCED_BELOW else REFUTED,
                               f"torque TV fuzzy / sgn ({controller.upper()}, AVSC {avsc}): {times(r)}")
    return Finding(NOT_TESTABLE, "no pair of cases differing only in fuzzy vs sgn switching")


def _peak_torque(m: Metrics) -> Optional[float]:
    peaks = m.get("effort", {}).get("tau_max_Nm")
    return max(float(p) for p in peaks) if isinstance(peaks, list) and peaks else None


def _non_singular(cs: Cases) -> Finding:
    verdict, parts = _ntsmc_vs_smc(
        cs, "on", lambda nt, smc: ratio(_peak_torque(nt), _peak_torque(smc)),
        lambda x: math.isfinite(x) and x <= BLOW_UP_FACTOR)
    return Finding(verdict, "peak joint torque NTSMC / SMC (AVSC on): " + (", ".join(parts) or "no cases"))


def _vibration(cs: Cases) -> Finding:
    results, parts = [], []
    for controller, name in (("ntsmc", "NTSMC"), ("smc", "SMC")):
        on, off = cs.find(controller, "on"), cs.find(controller, "off")
        if on is None or off is None:
            continue
        r = ratio(get(off, _ETA1), get(on, _ETA1))
        results.append(r is not None and r >= VIBRATION_FACTOR)
        parts.append(f"{name} {times(r)}")
    return Finding(_with_correction(all(results) if results else None),
                   "eta1 RMS AVSC off / on: " + (", ".join(parts) or "no on/off pair"))


def _grasp(cs: Cases) -> Finding:
    lo = [get(m, "grasp.fg_min_after_1s_N") for m in cs.all]
    hi = [get(m, "grasp.fg_max_after_1s_N") for m in cs.all]
    lows = [x for x in lo if x is not None]
    highs = [x for x in hi if x is not None]
    if not lows or not highs:
        return Finding(NOT_TESTABLE, "no grasp metrics")
    ok = min(lows) >= GRASP_TARGET_N - GRASP_BAND_N and max(highs) <= GRASP_TARGET_N + GRASP_BAND_N
    return Finding(_with_correction(ok), f"contact force after 1 s in [{fmt(min(lows))}, {fmt(max(highs))}] N over "
                                         f"{len(lows)} cases (band {fmt(GRASP_TARGET_N)} ± {fmt(GRASP_BAND_N)} N)")


@dataclass(frozen=True)
class Claim:
    text: str                             # the paper's claim, quoted or paraphrased
    where: str                            # its place in the paper
    rule: str                             # how flexarm tests it
    judge: Callable[[Cases], Finding]


CLAIMS: tuple[Claim, ...] = (
    Claim("the tracking error of the NTSMC converges to zero faster than the SMC's; the states reach the "
          "terminal sliding surface faster", "section 5 (figs. 7, 10); conclusions",
          "1 mm settle time of SMC / NTSMC > 1 (AVSC on)", _convergence),
    Claim("the composite scheme tracks the expected trajectory accurately despite the model uncertainty",
          "section 5", f"max x-y error over [2 s, T] below {fmt(TRACK_BOUND_MM)} mm with f1_hat = 0.8 f1 and the "
          "disturbances on (NTSMC + AVSC)", _accuracy),
    Claim("the fuzzy output in place of the sign term smooths the control signal, so the chattering is "
          "inhibited", "abstract; conclusions",
          f"torque total variation of NTSMC fuzzy at most {fmt(CHATTER_FACTOR)}x the boundary-layer SMC's "
          "(AVSC on)", _chattering_inhibited),
    Claim("compared with common SMC, the approach reduces the chattering", "abstract",
          f"torque total variation NTSMC / SMC below {fmt(REDUCED_BELOW)} with AVSC on and off", _chattering_reduced),
    Claim("the fuzzy output smooths the control signal compared with the sign term", "abstract; conclusions",
          f"torque total variation fuzzy / sgn below {fmt(REDUCED_BELOW)}, same law and AVSC", _fuzzy_vs_sgn),
    Claim("the NTSMC eliminates the singularity of the control input", "abstract; conclusions",
          f"peak joint torque NTSMC within {fmt(BLOW_UP_FACTOR)}x the SMC's (AVSC on)", _non_singular),
    Claim("the modal-force control (AVSC, infinite-horizon LQR) suppresses the flexible vibration",
          "abstract; section 5 (fig. 12); conclusions",
          f"first-mode RMS over [2 s, T] AVSC off / on at least {fmt(VIBRATION_FACTOR)}x for each law; "
          "correction: the modal force acts on the modes directly and the sign of f2 is fixed (with the "
          "paper's sign the feedforward doubles the excitation)", _vibration),
    Claim("the grasping force between end-effector and payload is held at the desired value",
          "section 5 (fig. 13); conclusions",
          f"contact force after 1 s within {fmt(GRASP_TARGET_N)} ± {fmt(GRASP_BAND_N)} N in every case; correction: "
          "a two-contact squeeze grasp (the paper's grasp loop through the arm torques is degenerate: its "
          "internal force is identically zero)", _grasp),
)


def evaluate(cases: list[tuple[str, Metrics]]) -> list[tuple[Claim, Finding]]:
    """Every claim with its finding for these cases."""
    cs = Cases(cases)
    return [(c, c.judge(cs)) for c in CLAIMS]


def claims_markdown(cases: list[tuple[str, Metrics]]) -> list[str]:
    """The claims table, then how each verdict is decided."""
    found = evaluate(cases)
    lines = table(["#", "the paper claims", "where", "flexarm measures", "verdict"],
                  [[i + 1, c.text, c.where, f.measured, f.verdict] for i, (c, f) in enumerate(found)])
    lines += ["", f"Verdicts decided from the numbers: {REPRODUCED} (the paper's method as written passes), "
                  f"{CORRECTED} (only flexarm's correction passes: the regularized NTSMC, or the part named "
                  f"below), {REFUTED}, {NOT_TESTABLE} (no case measures it). The NTSMC \"as written\" is eq. 28 "
                  "with its coefficient and exponent corrected but not regularized (the printed eq. 28 is wrong "
                  "and is not run). The tests:", ""]
    lines += [f"{i + 1}. {c.rule}." for i, (c, _) in enumerate(found)]
    return lines
