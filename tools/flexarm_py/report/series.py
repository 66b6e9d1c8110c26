"""The series a report reads from a decoded run log, checked: a missing channel or field, or
too short a channel, raises FlexarmError naming it.

The tracking error is the one analysis/metrics.py measures (true payload pose minus the scenario's
desired pose, at every truth tick), so a plot and the metrics table never disagree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional, Sequence

import numpy as np

from ..errors import FlexarmError
from ..logs.lcmlog import COMMAND, TELEMETRY, TIMING, TRUTH, RunLog, config_toml_of
from ..analysis.maneuver import Segment, scenario_of, segments
from ..analysis.metrics import desired_pose, position_error_mm, run_length, window_start

GRASP_TARGET_N = 10.0       # F_d of the grasp loop
GRASP_BAND_N = 0.2          # the paper scenario's grasp-force bound
TRACK_BOUND_MM = 1.0        # the settle bound of metrics' t_settle_1mm_s
ZOOM_START_S = 5.0          # chattering zoom window [5, 5.2] s (moved inside shorter runs)
ZOOM_LEN_S = 0.2

# Channel -> fields a report needs.
_NEEDED: dict[str, tuple[str, ...]] = {
    TRUTH: ("tick", "t_s", "q", "payload_pose", "contact_force_N"),
    TELEMETRY: ("tick", "t_s", "fm_unsat"),
    COMMAND: ("tick", "t_s", "tau_Nm", "fm_N"),
}
_NEEDED_TIMING = ("exec_us", "wake_latency_us")


def channel(log: RunLog, name: str, fields: Sequence[str], what: str) -> dict[str, np.ndarray]:
    """The named fields of a channel, all of one length >= 2."""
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
class Run:
    """The series a report plots, each on its own channel's time base."""
    t: np.ndarray          # truth time [s]
    q: np.ndarray          # truth q (n, 9)
    fc: np.ndarray         # contact force [N]
    pose: np.ndarray       # payload pose at t (n, 3)
    des: np.ndarray        # desired pose at t (n, 3)
    tc: np.ndarray         # command time [s]
    tau: np.ndarray        # (n, 3) [N m]
    fm: np.ndarray         # (n, 2) [N]
    tt: np.ndarray         # telemetry time [s]
    fm_unsat: np.ndarray   # (n, 2) [N]
    timing: Optional[dict[str, np.ndarray]]
    segments: list[Segment] = field(default_factory=list)  # the maneuver's; [] for the paper's circle

    @property
    def err(self) -> np.ndarray:
        e: np.ndarray = self.pose - self.des
        return e

    @property
    def pos_err_mm(self) -> np.ndarray:
        return position_error_mm(self.err)

    @property
    def window_start(self) -> float:
        """Where the metrics' window [start, T] starts (metrics.window_start)."""
        return window_start(run_length(self.t))


def _timing(log: RunLog, what: str) -> Optional[dict[str, np.ndarray]]:
    """FLEXARM_TIMING of a SIL run (None without it; the panel needs at least 2 cycles)."""
    tch = log.channels.get(TIMING)
    if not tch:
        return None
    missing = [f for f in _NEEDED_TIMING if f not in tch]
    if missing:
        raise FlexarmError(f"{what}: channel {TIMING} lacks field(s) {', '.join(missing)}")
    if len(tch["exec_us"]) < 2:
        return None
    return channel(log, TIMING, _NEEDED_TIMING + tuple(f for f in ("period_us",) if f in tch), what)


def extract(log: RunLog, what: str) -> Run:
    """The checked series of a run; `what` names it in error messages."""
    tr = channel(log, TRUTH, _NEEDED[TRUTH], what)
    tm = channel(log, TELEMETRY, _NEEDED[TELEMETRY], what)
    cm = channel(log, COMMAND, _NEEDED[COMMAND], what)
    t = np.asarray(tr["t_s"], dtype=float)
    if not np.all(np.isfinite(t)) or t[-1] <= t[0]:
        raise FlexarmError(f"{what}: {TRUTH} time stamps are not increasing")
    return Run(t=t, q=_cols(tr["q"], 8, "q", what), fc=np.asarray(tr["contact_force_N"], dtype=float),
               pose=_cols(tr["payload_pose"], 3, "payload_pose", what), des=desired_pose(log, t),
               tc=np.asarray(cm["t_s"], dtype=float), tau=_cols(cm["tau_Nm"], 3, "tau_Nm", what),
               fm=_cols(cm["fm_N"], 2, "fm_N", what),
               tt=np.asarray(tm["t_s"], dtype=float), fm_unsat=_cols(tm["fm_unsat"], 2, "fm_unsat", what),
               timing=_timing(log, what), segments=segments(scenario_of(config_toml_of(log))))


def window(t: np.ndarray, start: float) -> np.ndarray:
    """Mask of the metrics' window [start, T] (the whole run if that is empty)."""
    w = t >= start
    return w if w.any() else np.ones_like(t, dtype=bool)


def zoom_window(t_end: float, t_start: float = 0.0) -> tuple[float, float]:
    """The chattering zoom [a, a + 0.2] s: from 5 s, or the last whole tenth inside a shorter run."""
    if t_end >= ZOOM_START_S + ZOOM_LEN_S:
        a = ZOOM_START_S
    else:
        a = max(t_start, math.floor(10.0 * (t_end - ZOOM_LEN_S)) / 10.0)
    return a, a + ZOOM_LEN_S
