"""The report's "Modes and faults" section: what the mode managers did (hold, safe, recovery
on the flight software's side and the plant's actuators'), what was injected and what detected
it, and the fault timeline: each injected sensor fault's window, process fault and CAN node
window (outage, bus-off) beside the mode changes that followed (channel FLEXARM_MODE), in tick order."""

from __future__ import annotations

import importlib
import tomllib
from typing import Any

from ..logs.lcmlog import MODE, RunLog
from .markdown import table

def _names(prefix: str) -> tuple[str, ...]:
    """mode_event_t's PREFIX_* constants, in value order, as words ("stale data"): one source."""
    t = importlib.import_module("flexarm").mode_event_t  # the log's reader put it on the path
    pairs = sorted((getattr(t, k), k[len(prefix):].lower().replace("_", " "))
                   for k in dir(t) if k.startswith(prefix))
    return tuple(n for _, n in pairs)


def _channels() -> tuple[str, ...]:
    """The sample channels in sensor_sample_t's field order after t_s (core/sample_channels.hpp)."""
    m = importlib.import_module("flexarm").sensor_sample_t()
    out: list[str] = []
    for f in m.__slots__:
        v = getattr(m, f)
        if f in ("t_s", "tick", "run_id", "epoch", "status_flags", "crc"):
            continue
        out += [f"{f}[{i}]" for i in range(len(v))] if isinstance(v, list) else [f]
    return tuple(out)


MAX_EVENTS = 60  # timeline rows at most; the counts cover the rest


def _name(names: tuple[str, ...], i: int) -> str:
    return names[i] if 0 <= i < len(names) else str(i)


def sensor_faults(log: RunLog) -> list[dict[str, Any]]:
    """[[faults.sensor]] of the run's configuration (from its run info)."""
    for info in log.run_info:
        try:
            doc = tomllib.loads(info.get("config_toml", ""))
        except tomllib.TOMLDecodeError:
            continue
        faults = doc.get("faults", {}).get("sensor", [])
        if faults:
            return [f for f in faults if isinstance(f, dict)]
    return []


def process_faults(log: RunLog) -> list[dict[str, Any]]:
    """[[faults.process]] of the run's configuration (from its run info)."""
    for info in log.run_info:
        try:
            doc = tomllib.loads(info.get("config_toml", ""))
        except tomllib.TOMLDecodeError:
            continue
        faults = doc.get("faults", {}).get("process", [])
        if faults:
            return [f for f in faults if isinstance(f, dict)]
    return []


def can_windows(log: RunLog) -> list[tuple[float, str, str]]:
    """The node windows of [transport.can.faults] (outage, transmit errors: bus-off) of the run's
    configuration (from its run info), as (start_s, what, detail); none without a node."""
    for info in log.run_info:
        try:
            doc = tomllib.loads(info.get("config_toml", ""))
        except tomllib.TOMLDecodeError:
            continue
        f = doc.get("transport", {}).get("can", {}).get("faults", {})
        out = []
        for key, what in (("outage", "CAN outage"), ("error", "CAN transmit errors (bus-off)")):
            node, dur = f.get(f"{key}_node", "none"), float(f.get(f"{key}_duration_s", 0.0))
            if node != "none" and dur > 0:
                start = float(f.get(f"{key}_start_s", 0.0))
                out.append((start, f"{what} {node}", f"from {start:.3f} s until {start + dur:.3f} s"))
        if f:
            return out
    return []


def timeline(log: RunLog, rate_hz: float) -> list[tuple[str, str, str, str]]:
    """Rows (t, source, what, detail) of injected faults and mode changes, in time order."""
    rows: list[tuple[float, str, str, str]] = []
    for f in sensor_faults(log):
        start = float(f.get("start_s", 0.0))
        dur = f.get("duration_s")
        end = f" until {start + float(dur):.3f} s" if dur is not None else " to the end"
        value = f" value {f['value']}" if "value" in f else ""
        rows.append((start, "injected", f"{f.get('kind', 'freeze')} {f.get('channel', '?')}", f"from {start:.3f} s{end}{value}"))
    for f in process_faults(log):
        at = float(f.get("at_s", 0.0))
        dur = f" for {float(f['duration_s']):g} s of wall time" if "duration_s" in f else ""
        rows.append((at, "injected", f"{f.get('kind', '?')} {f.get('target', '?')}", f"at {at:.3f} s{dur}"))
    for start, what, detail in can_windows(log):
        rows.append((start, "injected", what, detail))
    ev = log.channels.get(MODE)
    if ev is not None and ev["tick"].size:
        modes, causes, plaus, channels = _names("MODE_"), _names("CAUSE_"), _names("PLAUS_"), _channels()
        for i in range(ev["tick"].size):
            t = float(ev["tick"][i]) / rate_hz
            src = "firmware" if int(ev["source"][i]) == 0 else "plant actuators"
            what = f"{_name(modes, int(ev['from_mode'][i]))} -> {_name(modes, int(ev['to_mode'][i]))}"
            detail = _name(causes, int(ev["cause"][i]))
            p = int(ev["plausibility"][i])
            if p > 0:
                detail += f": {_name(plaus, p)} {_name(channels, int(ev['channel'][i]))}"
            rows.append((t, src, what, detail))
    rows.sort(key=lambda r: r[0])
    return [(f"{t:.3f}", s, w, d) for t, s, w, d in rows]


def section(log: RunLog, metrics: dict[str, Any], rate_hz: float) -> list[str]:
    """Markdown lines of the section (empty for a run without mode data)."""
    modes = metrics.get("modes")
    if not isinstance(modes, dict):
        return []
    lines = ["", "## Modes and faults", ""]
    sides = [(name, modes[name]) for name in ("firmware", "plant") if isinstance(modes.get(name), dict)]
    keys = ("hold_ticks", "safe_ticks", "safe_entries", "recoveries")
    lines += table(("side", *keys), [(name, *(m.get(k, 0) for k in keys)) for name, m in sides])
    faults = metrics.get("faults", {})
    for what in ("injected", "detected"):
        counts = {k: v for k, v in faults.get(what, {}).items() if v}
        lines += ["", f"{what.capitalize()}: " + (", ".join(f"{k} {v}" for k, v in counts.items()) or "none") + "."]
    rows = timeline(log, rate_hz)
    if rows:
        lines += ["", "Timeline (t [s]; injected faults and every mode change):", ""]
        lines += table(("t", "source", "what", "detail"), rows[:MAX_EVENTS])
        if len(rows) > MAX_EVENTS:
            lines += ["", f"({len(rows) - MAX_EVENTS} more rows not shown.)"]
    return lines
