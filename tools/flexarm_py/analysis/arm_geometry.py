"""The planar arm's geometry from the truth channel's q (docs/model.md §1), for pictures and
viewers: the base, the joints, link 3's deflected shape and the payload, tick by tick.

    O1 = rb + R(thb) (0, base_radius)       joint 1 on the base rim along its +y axis
    O2 = O1 + L1 e1, O3 = O2 + L2 e2        ek = (cos phik, sin phik), phik = thb + th1 + ... + thk
    link 3 at x in [0, L3]: O3 + x e3 + w(x) n3, w(x) = eta1 sin(pi x / L3) + eta2 sin(2 pi x / L3)
    the tip P3 = O3 + L3 e3 (w(L3) = 0); the payload's centre P3 + payload_radius e3, attitude phi3

Written from the model's text, not from the C++: the payload pose it gives is checked against the
plant's own (the truth channel's payload_pose) by tests/py/test_arm_view.py."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..paths import REPO


@dataclass(frozen=True)
class ArmDimensions:
    base_radius_m: float
    link_length_m: tuple[float, float, float]
    payload_radius_m: float

    @classmethod
    def of_config(cls, config_text: str) -> "ArmDimensions":
        """[plant.arm] of a run's configuration over config/paper.toml's (the truth's dimensions)."""
        arm: dict[str, Any] = dict(tomllib.loads((REPO / "config" / "paper.toml").read_text())["plant"]["arm"])
        arm.update(tomllib.loads(config_text).get("plant", {}).get("arm", {}))
        lengths = [float(x) for x in arm["link_length_m"]]
        return cls(float(arm["base_radius_m"]), (lengths[0], lengths[1], lengths[2]), float(arm["payload_radius_m"]))


@dataclass
class ArmPose:
    """(n, ...) arrays, one row per tick."""
    base: np.ndarray          # (n, 2) the base's centre
    base_angle: np.ndarray    # (n,) thb
    joints: np.ndarray        # (n, 4, 2) O1, O2, O3 and link 3's tip P3
    link3: np.ndarray         # (n, k, 2) link 3's deflected shape, the deflection times `exaggeration`
    payload: np.ndarray       # (n, 2) the payload's centre
    payload_angle: np.ndarray  # (n,) phi3
    exaggeration: float


def _unit(phi: np.ndarray) -> np.ndarray:
    return np.stack([np.cos(phi), np.sin(phi)], axis=-1)


def arm_pose(q: np.ndarray, dims: ArmDimensions, exaggeration: float = 1.0, points: int = 21) -> ArmPose:
    """The geometry of each row of q = [xb, yb, thb, th1, th2, th3, eta1, eta2, ...]."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    base, thb = q[:, 0:2], q[:, 2]
    phi = thb[:, None] + np.cumsum(q[:, 3:6], axis=1)          # phi1, phi2, phi3
    rim = np.stack([-np.sin(thb), np.cos(thb)], axis=-1) * dims.base_radius_m  # R(thb) (0, R)
    o1 = base + rim
    e = _unit(phi)                                              # (n, 3, 2)
    L = dims.link_length_m
    o2 = o1 + L[0] * e[:, 0]
    o3 = o2 + L[1] * e[:, 1]
    tip = o3 + L[2] * e[:, 2]
    x = np.linspace(0.0, L[2], points)
    w = q[:, 6:7] * np.sin(np.pi * x / L[2]) + q[:, 7:8] * np.sin(2 * np.pi * x / L[2])  # (n, k)
    n3 = np.stack([-np.sin(phi[:, 2]), np.cos(phi[:, 2])], axis=-1)
    link3 = o3[:, None, :] + x[None, :, None] * e[:, None, 2] + exaggeration * w[:, :, None] * n3[:, None, :]
    payload = tip + dims.payload_radius_m * e[:, 2]
    return ArmPose(base, thb, np.stack([o1, o2, o3, tip], axis=1), link3, payload, phi[:, 2], exaggeration)


def exaggeration_for(eta: np.ndarray, visible_m: float = 0.15, most: float = 1e5) -> float:
    """A round factor that shows the largest modal deflection as about visible_m (1 when it is
    already that large; at most `most`)."""
    peak = float(np.max(np.abs(eta))) if eta.size else 0.0
    if peak == 0.0 or peak >= visible_m:
        return 1.0
    raw = min(visible_m / peak, most)
    decade = float(10 ** np.floor(np.log10(raw)))
    return (5.0 if raw / decade >= 5 else 2.0 if raw / decade >= 2 else 1.0) * decade
