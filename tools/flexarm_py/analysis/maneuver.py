"""The scenario's desired payload pose on the Python side: the paper's circle, or a maneuver of
[[scenario.segment]] (docs/model.md §9), evaluated as firmware/core/control/desired_trajectory.hpp
does (the configuration readers have checked it; tests/py/test_maneuvers.py holds this to the
controller's own logged desired pose). numpy's cos and sin, not the core's: equal to the
controller's within a few ulps, which the metrics do not see."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..paths import REPO

KINDS = ("hold", "min_jerk", "line", "sinusoid")


@dataclass
class Segment:
    index: int
    kind: str
    start_s: float
    duration_s: float
    start: np.ndarray      # the pose it starts from (sinusoid: its centre)
    end_or_amp: np.ndarray  # min_jerk, line: the end pose; sinusoid: the amplitude
    omega: float = 0.0
    blend_s: float = 0.0

    @property
    def end_s(self) -> float:
        return self.start_s + self.duration_s

    def start_pose(self) -> np.ndarray:
        """Where the desired pose is at start_s (a sinusoid's start is not its centre)."""
        if self.kind == "sinusoid":
            start: np.ndarray = _sinusoid(self.start, self.end_or_amp, self.omega, np.array([0.0]))[0]
            return start
        return self.start

    def end_pose(self) -> np.ndarray:
        if self.kind == "hold":
            return self.start
        if self.kind == "sinusoid":
            end: np.ndarray = _sinusoid(self.start, self.end_or_amp, self.omega, np.array([self.duration_s]))[0]
            return end
        return self.end_or_amp


def scenario_of(config_text: str) -> dict[str, Any]:
    """[scenario] of a run's configuration over the built-in defaults (config/paper.toml's, which a
    test holds to the C++ defaults)."""
    scenario: dict[str, Any] = dict(tomllib.loads((REPO / "config" / "paper.toml").read_text())["scenario"])
    scenario.update(tomllib.loads(config_text).get("scenario", {}))
    return scenario


def _sinusoid(c: np.ndarray, a: np.ndarray, w: float, t: np.ndarray) -> np.ndarray:
    return np.column_stack([c[0] + a[0] * np.cos(w * t), c[1] + a[1] * np.sin(w * t), c[2] + a[2] * np.cos(w * t)])


def segments(scenario: dict[str, Any]) -> list[Segment]:
    """The maneuver's segments with their start times and poses ([] for the paper's circle)."""
    raw = scenario.get("segment")
    if not raw:
        return []
    c = np.asarray(scenario["traj_center"], dtype=float)
    a = np.asarray(scenario["traj_amplitude"], dtype=float)
    w = float(scenario["traj_omega_rad_s"])
    pose = np.asarray(scenario.get("start_pose", _sinusoid(c, a, w, np.array([0.0]))[0]), dtype=float)
    out: list[Segment] = []
    t = 0.0
    for i, s in enumerate(raw):
        kind = s.get("kind", "hold")
        dur = float(s.get("duration_s", 1.0))
        if kind == "sinusoid":
            g = Segment(i, kind, t, dur, np.asarray(s.get("center", c), dtype=float),
                        np.asarray(s.get("amplitude", a), dtype=float), float(s.get("omega_rad_s", w)))
        elif kind in ("min_jerk", "line"):
            g = Segment(i, kind, t, dur, pose.copy(), np.asarray(s.get("to", pose), dtype=float),
                        blend_s=float(s.get("blend_s", min(0.5, dur / 4.0))))
        else:
            g = Segment(i, "hold", t, dur, pose.copy(), pose.copy())
        out.append(g)
        pose = g.end_pose()
        t += dur
    return out


def _segment_pose(g: Segment, tau: np.ndarray) -> np.ndarray:
    if g.kind == "hold":
        return np.tile(g.start, (tau.size, 1))
    if g.kind == "sinusoid":
        return _sinusoid(g.start, g.end_or_amp, g.omega, tau)
    T = g.duration_s
    if g.kind == "min_jerk":
        s = tau / T
        p = s ** 3 * (10.0 + s * (-15.0 + 6.0 * s))
    else:
        b = g.blend_s
        v = 1.0 / (T - b)
        acc = v / b
        r = T - tau
        p = np.where(tau < b, 0.5 * acc * tau * tau,
                     np.where(tau < T - b, 0.5 * acc * b * b + v * (tau - b), 1.0 - 0.5 * acc * r * r))
    pose: np.ndarray = g.start + p[:, None] * (g.end_or_amp - g.start)
    return pose


def desired(scenario: dict[str, Any], t: np.ndarray) -> np.ndarray:
    """Xc^d(t), (n, 3)."""
    segs = segments(scenario)
    t = np.asarray(t, dtype=float)
    if not segs:
        return _sinusoid(np.asarray(scenario["traj_center"], dtype=float),
                         np.asarray(scenario["traj_amplitude"], dtype=float), float(scenario["traj_omega_rad_s"]), t)
    out = np.tile(segs[-1].end_pose(), (t.size, 1))  # after the last segment: its end pose held
    done = np.zeros(t.size, dtype=bool)
    for g in segs:
        m = ~done & (t < g.end_s)
        if m.any():
            out[m] = _segment_pose(g, np.maximum(t[m] - g.start_s, 0.0))
        done |= m
    return out
