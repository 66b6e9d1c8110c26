"""Pass/fail of a run: the configuration's [requirements], checked after every run (`run`,
`sim`, `compare`), each a named bound on one figure:

    [requirements]
    settle_1mm   = { metric = "tracking.t_settle_1mm_s", max = 1.0 }
    pos_after_1s = { metric = "pos_err_mm", after_s = 1.0, max = 1.0 }
    grasp_band   = { metric = "contact_force_N", after_s = 1.0, min = 9.5, max = 10.5 }
    eta1_rms     = { metric = "eta1_mm", stat = "rms", after_s = 2.0, max = 0.05 }
    no_safe      = { metric = "modes.firmware.safe_ticks", max = 0 }

`metric` is either a number of metrics.json by its dotted name (a figure that does not apply to
the run, e.g. `timing.*` in process, is "n/a": neither pass nor fail), or one of SERIES, a
quantity of the plant's truth at every tick over [after_s, T] (default 0), reduced by `stat`:
"all" (default: every value within [min, max]), "rms" or "mean". A figure without a value (a
payload that never settles: null) fails. Exit code 8 (exit_codes.REQUIREMENTS_FAIL) when any fails.

A series requirement can be bound to a maneuver's segments ([[scenario.segment]], docs/model.md §9):
`segment` is a kind ("min_jerk", "hold", ...: every segment of it) or an index (0-based); its window
is the segment's own [start, end), or with `from_end_s` the time after it ends, [end + from_end_s,
the next segment's end] (the end of the run after the last). Each window is judged; the worst
decides:

    settled  = { metric = "pos_err_mm", segment = "min_jerk", from_end_s = 0.5, max = 1.0 }
    still    = { metric = "eta1_mm", stat = "rms", segment = "hold", max = 0.01 }
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from typing import Any, Optional

from ..errors import ConfigError, FlexarmError

# The truth series a requirement may bound: (unit, what).
SERIES = {
    "pos_err_mm": ("mm", "payload position error, |(x, y) - desired|"),
    "att_err_mrad": ("mrad", "payload attitude error, |phi - desired|"),
    "eta1_mm": ("mm", "first modal coordinate, |eta1|"),
    "eta2_mm": ("mm", "second modal coordinate, |eta2|"),
    "contact_force_N": ("N", "gripper contact (grasp) force"),
}
STATS = ("all", "rms", "mean")
# metrics.json's groups (a dotted metric must start with one).
GROUPS = ("tracking", "vibration", "grasp", "effort", "momentum_drift", "timing", "transport", "modes", "faults",
          "ticks", "realtime_factor", "maneuver")
_KEYS = {"metric", "min", "max", "after_s", "stat", "segment", "from_end_s"}
SEGMENT_KINDS = ("hold", "min_jerk", "line", "sinusoid")


@dataclass
class Requirement:
    name: str
    metric: str
    min: Optional[float]
    max: Optional[float]
    after_s: Optional[float]
    stat: str
    segment: Optional[Any] = None       # a kind (str) or an index (int)
    from_end_s: Optional[float] = None

    def bound_text(self) -> str:
        if self.min is not None and self.max is not None:
            return f"in [{self.min:g}, {self.max:g}]"
        return f"<= {self.max:g}" if self.max is not None else f">= {self.min:g}"

    def what(self) -> str:
        if self.metric not in SERIES:
            return self.metric
        stat = {"all": "", "rms": "RMS of ", "mean": "mean of "}[self.stat]
        if self.segment is not None:
            which = f"segment {self.segment}" if isinstance(self.segment, int) else f"each {self.segment} segment"
            when = f"from {self.from_end_s:g} s after {which} ends" if self.from_end_s is not None else f"during {which}"
            return f"{stat}{self.metric} {when}"
        return f"{stat}{self.metric} after {self.after_s or 0:g} s"


def _near(word: str, words: Any) -> str:
    m = difflib.get_close_matches(word, list(words), n=1)
    return f"; did you mean '{m[0]}'?" if m else ""


def _number(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ConfigError(f"{where}: expected a finite number, got {v!r}")
    return float(v)


def parse_requirements(table: Any) -> list[Requirement]:
    """[requirements] checked, every error naming the requirement and key."""
    if not isinstance(table, dict):
        raise ConfigError("requirements: expected a table [requirements] of name = { metric = ..., max = ... }")
    out: list[Requirement] = []
    for name, spec in table.items():
        where = f"requirements.{name}"
        if not isinstance(spec, dict):
            raise ConfigError(f"{where}: expected an inline table {{ metric = \"...\", max = ... }}")
        unknown = sorted(set(spec) - _KEYS)
        if unknown:
            raise ConfigError(f"{where}.{unknown[0]}: unknown key{_near(unknown[0], _KEYS)}")
        metric = spec.get("metric")
        if not isinstance(metric, str) or not metric:
            raise ConfigError(f"{where}.metric: expected a metric name (a dotted name of metrics.json, or one of "
                               f"{', '.join(SERIES)})")
        series = metric in SERIES
        if not series and metric.split(".")[0] not in GROUPS:
            raise ConfigError(f"{where}.metric: {metric!r} is neither a series ({', '.join(SERIES)}) nor a metric of "
                               f"metrics.json (tracking.*, vibration.*, grasp.*, modes.*, timing.*, ...)"
                               f"{_near(metric, [*SERIES, *GROUPS])}")
        lo = _number(spec["min"], f"{where}.min") if "min" in spec else None
        hi = _number(spec["max"], f"{where}.max") if "max" in spec else None
        if lo is None and hi is None:
            raise ConfigError(f"{where}: give min, max or both")
        if lo is not None and hi is not None and lo > hi:
            raise ConfigError(f"{where}: min {lo:g} > max {hi:g}")
        after = _number(spec["after_s"], f"{where}.after_s") if "after_s" in spec else None
        stat = spec.get("stat", "all")
        if not series and (after is not None or "stat" in spec):
            raise ConfigError(f"{where}: after_s and stat apply to the series ({', '.join(SERIES)}), not to "
                               f"{metric}, a number of metrics.json")
        if after is not None and after < 0:
            raise ConfigError(f"{where}.after_s: must be >= 0")
        if stat not in STATS:
            raise ConfigError(f"{where}.stat: {stat!r} is not one of {', '.join(STATS)}{_near(str(stat), STATS)}")
        segment = spec.get("segment")
        from_end = _number(spec["from_end_s"], f"{where}.from_end_s") if "from_end_s" in spec else None
        if (segment is not None or from_end is not None) and not series:
            raise ConfigError(f"{where}: segment and from_end_s apply to the series ({', '.join(SERIES)})")
        if from_end is not None and segment is None:
            raise ConfigError(f"{where}.from_end_s: give the segment it counts from (segment = a kind or an index)")
        if segment is not None:
            if after is not None:
                raise ConfigError(f"{where}: after_s or segment, not both (a segment has its own window)")
            if isinstance(segment, bool) or not (isinstance(segment, str) and segment in SEGMENT_KINDS or
                                                 isinstance(segment, int) and segment >= 0):
                raise ConfigError(f"{where}.segment: {segment!r} is neither a kind ({', '.join(SEGMENT_KINDS)}) nor "
                                   f"a segment index >= 0{_near(str(segment), SEGMENT_KINDS)}")
        if from_end is not None and from_end < 0:
            raise ConfigError(f"{where}.from_end_s: must be >= 0")
        out.append(Requirement(name, metric, lo, hi, after, stat, segment, from_end))
    return out


def series_of(log: Any) -> dict[str, tuple[Any, Any]]:
    """(t, values) of every SERIES quantity from the log's truth."""
    import numpy as np

    from ..logs.lcmlog import TRUTH
    from .metrics import desired_pose, position_error_mm

    truth = log.channels[TRUTH]
    t = truth["t_s"]
    err = truth["payload_pose"] - desired_pose(log, t)
    return {"pos_err_mm": (t, position_error_mm(err)), "att_err_mrad": (t, 1e3 * np.abs(err[:, 2])),
            "eta1_mm": (t, 1e3 * np.abs(truth["q"][:, 6])), "eta2_mm": (t, 1e3 * np.abs(truth["q"][:, 7])),
            "contact_force_N": (t, truth["contact_force_N"])}


def segment_windows(r: Requirement, log: Any, t_end: float) -> list[tuple[float, float]]:
    """The windows of r's segments in the run's maneuver: during each, or from_end_s after each ends."""
    from ..logs.lcmlog import config_toml_of
    from .maneuver import scenario_of, segments

    segs = segments(scenario_of(config_toml_of(log)))
    if not segs:
        raise FlexarmError(f"requirements.{r.name}.segment: the run's scenario has no maneuver "
                           "([[scenario.segment]])")
    if isinstance(r.segment, int) and r.segment >= len(segs):
        raise FlexarmError(f"requirements.{r.name}.segment: {r.segment} but the maneuver has {len(segs)} segments")
    chosen = [g for g in segs if (g.index == r.segment if isinstance(r.segment, int) else g.kind == r.segment)]
    out = []
    for g in chosen:
        if r.from_end_s is None:
            out.append((g.start_s, g.end_s - 1e-12))
        else:
            until = segs[g.index + 1].end_s if g.index + 1 < len(segs) else t_end
            out.append((g.end_s + r.from_end_s, until))
    return out


def _dotted(metrics: dict[str, Any], name: str) -> tuple[bool, Any]:
    v: Any = metrics
    for part in name.split("."):
        if not isinstance(v, dict) or part not in v:
            return False, None
        v = v[part]
    return True, v


def _verdict(r: Requirement, lo_value: Optional[float], hi_value: Optional[float]) -> bool:
    if lo_value is None or hi_value is None or not (math.isfinite(lo_value) and math.isfinite(hi_value)):
        return False
    return (r.min is None or lo_value >= r.min) and (r.max is None or hi_value <= r.max)


def evaluate(reqs: list[Requirement], metrics: dict[str, Any], log: Any) -> dict[str, Any]:
    """metrics.json's `requirements`: each verdict (PASS, FAIL or n/a) with its value."""
    import numpy as np

    series = series_of(log) if any(r.metric in SERIES for r in reqs) else {}
    results: dict[str, Any] = {}
    for r in reqs:
        lo: Optional[float]
        hi: Optional[float]
        entry: dict[str, Any] = {"metric": r.metric, "min": r.min, "max": r.max, "what": r.what(),
                                 "bound": r.bound_text()}
        if r.metric in SERIES:
            t, y_all = series[r.metric]
            entry.update({"after_s": r.after_s or 0.0, "stat": r.stat})
            windows = segment_windows(r, log, float(t[-1])) if r.segment is not None else [(r.after_s or 0.0, math.inf)]
            if r.segment is not None:
                entry.update({"segment": r.segment, "from_end_s": r.from_end_s,
                              "windows": [[a, b] for a, b in windows]})
            parts = [y_all[(t >= a) & (t <= b)] for a, b in windows]
            parts = [p for p in parts if p.size]
            if not parts:
                why = (f"the run ends before {r.after_s or 0:g} s" if r.segment is None else
                       f"no tick of the run in a window of segment {r.segment!r} (none, or not reached)")
                entry.update({"verdict": "FAIL", "value": None, "why": why})
                results[r.name] = entry
                continue
            if r.stat == "all":
                lo, hi = min(float(p.min()) for p in parts), max(float(p.max()) for p in parts)
            else:
                vals = [float(np.sqrt(np.mean(np.square(p)))) if r.stat == "rms" else float(p.mean()) for p in parts]
                lo, hi = min(vals), max(vals)
            value: Any = [lo, hi] if (r.stat == "all" and r.min is not None and r.max is not None) else (
                lo if (r.max is None) else hi)
        else:
            found, value = _dotted(metrics, r.metric)
            if not found:
                entry.update({"verdict": "n/a", "value": None, "why": f"this run has no {r.metric}"})
                results[r.name] = entry
                continue
            if isinstance(value, bool) or not (value is None or isinstance(value, (int, float))):
                raise FlexarmError(f"requirements.{r.name}.metric: {r.metric} is not a number in metrics.json "
                                   f"({type(value).__name__}); name one of its numbers")
            lo = hi = None if value is None else float(value)
        ok = _verdict(r, lo, hi)
        entry.update({"verdict": "PASS" if ok else "FAIL", "value": value})
        if not ok and (lo is None or not math.isfinite(lo)):
            entry["why"] = "no value (e.g. never settles)"
        results[r.name] = entry
    failed = [n for n, e in results.items() if e["verdict"] == "FAIL"]
    return {"passed": not failed, "checked": sum(e["verdict"] != "n/a" for e in results.values()),
            "failed": failed, "results": results}


def _value_text(e: dict[str, Any]) -> str:
    v = e["value"]
    if v is None:
        return str(e.get("why", "no value"))
    if isinstance(v, list):
        return f"{v[0]:.4g} .. {v[1]:.4g}"
    return f"{v:.4g}"


def summary_lines(req: dict[str, Any]) -> list[str]:
    """The PASS/FAIL table of the summary."""
    results = req["results"]
    head = (f"requirements: PASS ({req['checked']} checked)" if req["passed"] else
            f"requirements: FAIL ({len(req['failed'])} of {req['checked']} failed: {', '.join(req['failed'])})")
    width = max((len(n) for n in results), default=0)
    rows = [f"  n/a   {n:<{width}}  {e['what']}: {e['why']}" if e["verdict"] == "n/a" else
            f"  {e['verdict']:<4}  {n:<{width}}  {e['what']} = {_value_text(e)} (required {e['bound']})"
            for n, e in results.items()]
    return [head, *rows]


def report_lines(req: Optional[dict[str, Any]]) -> list[str]:
    """report.md's "Requirements" section."""
    lines = ["", "## Requirements", ""]
    if req is None:
        return lines + ["No `[requirements]` in the configuration: the run is neither passed nor failed "
                        "(`--requirements config/requirements/paper.toml` adds the paper's)."]
    verdict = "**PASS**" if req["passed"] else f"**FAIL** ({', '.join(req['failed'])})"
    lines += [f"Verdict: {verdict}, {req['checked']} checked.", "",
              "| verdict | requirement | figure | value | required |", "|---|---|---|---|---|"]
    lines += [f"| {e['verdict']} | {n} | {e['what']} | {_value_text(e)} | {e['bound']} |"
              for n, e in req["results"].items()]
    return lines


def degradation(m: dict[str, Any]) -> list[str]:
    """What made a run degraded, whatever its requirements: safe or held ticks, deadline misses,
    cycle slips, lost messages (the summary says so)."""
    out: list[str] = []
    fw = m.get("modes", {}).get("firmware", {})
    if fw.get("safe_ticks"):
        out.append(f"{fw['safe_ticks']} ticks in the safe state ({fw.get('safe_entries', 0)} entries)")
    if fw.get("hold_ticks"):
        out.append(f"{fw['hold_ticks']} ticks on held data")
    tm = m.get("timing") or {}
    for key, what in (("deadline_misses", "deadline misses"), ("cycle_slips", "cycle slips")):
        if tm.get(key):
            out.append(f"{tm[key]} {what}")
    lost = (m.get("transport") or {}).get("lost")
    if lost:
        out.append(f"{lost} messages lost")
    return out


def apply(metrics: dict[str, Any], table: Any, log: Any) -> None:
    """metrics["requirements"]: the verdicts of the configuration's table (None without one)."""
    metrics["requirements"] = None if table is None else evaluate(parse_requirements(table), metrics, log)


def exit_code(metrics: dict[str, Any]) -> int:
    """0, or REQUIREMENTS_FAIL when a requirement failed."""
    from ..exit_codes import OK, REQUIREMENTS_FAIL

    req = metrics.get("requirements")
    return REQUIREMENTS_FAIL if isinstance(req, dict) and not req["passed"] else OK


def print_verdict(metrics: dict[str, Any]) -> None:
    """The summary's requirements table and degradation line (stdout)."""
    req = metrics.get("requirements")
    for line in summary_lines(req) if isinstance(req, dict) else ["requirements: none given (neither PASS nor FAIL)"]:
        print(line)
    degraded = degradation(metrics)
    if degraded:
        print("degraded: " + "; ".join(degraded))
