"""The figures of a run's printed summary (`run`, `sim`, `compare`) that may have no number: a
settle time the run did not reach, a figure that does not apply (None in metrics.json).
Standard library only."""

from __future__ import annotations

import math
from typing import Any

NOT_SETTLED = "not settled"


def settle_text(t: Any, width: int = 0) -> str:
    """A settle time to 3 decimals, or "not settled" (None or NaN), right-aligned to width."""
    text = f"{t:.3f}" if isinstance(t, (int, float)) and math.isfinite(t) else NOT_SETTLED
    return text.rjust(width)


def latency_text(timing: dict[str, Any]) -> str:
    """The firmware's wake-up latency: its p99, or n/a (lockstep: no timer wakes the firmware)."""
    p99 = timing.get("wake_latency_us_p99")
    return "wake-up latency n/a in lockstep" if p99 is None else f"wake-up latency p99 {p99:.1f} us"
