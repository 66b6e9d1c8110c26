"""AVSC gain design (paper eq. 36-39, docs/model.md §6): the LQR of the modal model
x = [eta, eta_dot], x_dot = A x + B u2, A = [[0, I], [-K, -C]], B = [0; I] (modal mass 1),
K_ii = EI (i pi / L)^4 L / 2, C = diag(2 zeta sqrt(K_ii)). P solves the CARE
A^T P + P A - P B R^-1 B^T P + W = 0; gain G = R^-1 B^T P, u2 = -G x.

The design inputs are hashed (FNV-1a 64 over their IEEE-754 little-endian bytes, in the order
of AvscDesign in firmware/core/control/avsc.hpp): the firmware runs the gain compiled into it
for that design and a gain table (this module's JSON, config/gain_table.hpp) for any other.
"""

from __future__ import annotations

import math
import struct
import tomllib
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Optional

import numpy as np
import scipy.linalg

from ..errors import ConfigError, FlexarmError
from ..paths import REPO

PAPER_CONFIG = REPO / "config" / "paper.toml"


@dataclass
class AvscDesign:
    W_diag: list[float]
    R_diag: list[float]
    modal_damping_ratio: float
    link3_EI_Nm2: float
    link3_mass_kg: float
    link3_length_m: float

    def values(self) -> list[float]:
        return [*self.W_diag, *self.R_diag, self.modal_damping_ratio, self.link3_EI_Nm2,
                self.link3_mass_kg, self.link3_length_m]


def _fnv1a64(data: bytes) -> int:
    h = 0xCBF29CE484222325
    for byte in data:
        h ^= byte
        h = (h * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def design_hash(d: AvscDesign) -> int:
    return _fnv1a64(b"".join(struct.pack("<d", float(v)) for v in d.values()))


def gain_bits(gain: np.ndarray) -> str:
    """The gain as the firmware reads it (config/gain_table.hpp): row-major IEEE-754 bit patterns."""
    return ",".join(struct.pack(">d", float(v)).hex() for v in gain.reshape(-1))


def table_hash(design: int, gain: np.ndarray) -> int:
    """FNV-1a 64 over the design hash and the gain's doubles, little-endian (config/gain_table.hpp)."""
    return _fnv1a64(struct.pack("<Q", design) + b"".join(struct.pack("<d", float(v)) for v in gain.reshape(-1)))


def _check_number(v: Any, where: str, lo: float, hi: float) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
        raise ConfigError(f"{where}: expected a number in [{lo}, {hi}], got {v!r}")
    return float(v)


def _number(table: dict[str, Any], key: str, default: float, path: str, lo: float, hi: float) -> float:
    return _check_number(table[key], f"{path}.{key}", lo, hi) if key in table else default


def _numbers(table: dict[str, Any], key: str, default: list[float], path: str, lo: float, hi: float) -> list[float]:
    if key not in table:
        return default
    v = table[key]
    if not isinstance(v, list) or len(v) != len(default):
        raise ConfigError(f"{path}.{key}: expected an array of {len(default)} numbers")
    return [_check_number(x, f"{path}.{key}[{i}]", lo, hi) for i, x in enumerate(v)]


def _table(root: dict[str, Any], dotted: str) -> dict[str, Any]:
    t: Any = root
    for part in dotted.split("."):
        t = t.get(part, {}) if isinstance(t, dict) else {}
        if not isinstance(t, dict):
            raise ConfigError(f"{dotted}: expected a table")
    table: dict[str, Any] = t
    return table


def _read_toml(path: Path) -> dict[str, Any]:
    try:
        root: dict[str, Any] = tomllib.loads(path.read_text())
        return root
    except OSError as e:
        raise ConfigError(f"{path}: cannot read: {e.strerror}") from e
    except UnicodeDecodeError as e:
        raise ConfigError(f"{path}: not UTF-8 text: {e}") from e
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{path}: invalid TOML: {e}") from e


def paper_design() -> AvscDesign:
    """The built-in design: config/paper.toml's, which states every default of the firmware
    (tests/cpp/test_config.cpp holds the two together)."""
    controller = _read_toml(PAPER_CONFIG)["controller"]
    lqr, arm = controller["lqr"], controller["arm"]
    return AvscDesign(W_diag=[float(v) for v in lqr["W_diag"]], R_diag=[float(v) for v in lqr["R_diag"]],
                      modal_damping_ratio=float(lqr["modal_damping_ratio"]),
                      link3_EI_Nm2=float(arm["link3_EI_Nm2"]), link3_mass_kg=float(arm["link_mass_kg"][2]),
                      link3_length_m=float(arm["link_length_m"][2]))


def read_design(config: Optional[Path]) -> AvscDesign:
    """The design of [controller.lqr] and [controller.arm] (the built-in ones when absent)."""
    return design_of(_read_toml(config) if config is not None else {})


def design_of(root: dict[str, Any]) -> AvscDesign:
    """The design of a configuration document's [controller.lqr] and [controller.arm]."""
    d = paper_design()
    lqr = _table(root, "controller.lqr")
    known = ["W_diag", "R_diag", "modal_damping_ratio"]
    unknown = sorted(set(lqr) - set(known))
    if unknown:
        import difflib
        near = difflib.get_close_matches(unknown[0], known, n=1)
        raise ConfigError(f"controller.lqr.{unknown[0]}: unknown key" + (f"; did you mean '{near[0]}'?" if near else ""))
    d.W_diag = _numbers(lqr, "W_diag", d.W_diag, "controller.lqr", 1e-12, 1e12)
    d.R_diag = _numbers(lqr, "R_diag", d.R_diag, "controller.lqr", 1e-12, 1e12)
    d.modal_damping_ratio = _number(lqr, "modal_damping_ratio", d.modal_damping_ratio, "controller.lqr", 0.0, 1.0)
    arm = _table(root, "controller.arm")
    d.link3_EI_Nm2 = _number(arm, "link3_EI_Nm2", d.link3_EI_Nm2, "controller.arm", 1e-3, 1e12)
    # Links 1 and 2 do not enter the modal model: only the array's shape and ranges are checked.
    d.link3_mass_kg = _numbers(arm, "link_mass_kg", [d.link3_mass_kg] * 3, "controller.arm", 1e-3, 1e9)[2]
    d.link3_length_m = _numbers(arm, "link_length_m", [d.link3_length_m] * 3, "controller.arm", 1e-2, 100.0)[2]
    return d


def modal_model(d: AvscDesign) -> tuple[np.ndarray, np.ndarray]:
    L = d.link3_length_m
    k = np.array([d.link3_EI_Nm2 * ((i + 1) * math.pi / L) ** 4 * L / 2.0 for i in range(2)])
    c = 2.0 * d.modal_damping_ratio * np.sqrt(k)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.diag(k), -np.diag(c)]])
    B = np.vstack([np.zeros((2, 2)), np.eye(2)])
    return A, B


@dataclass
class GainResult:
    P: np.ndarray
    gain: np.ndarray
    poles: np.ndarray
    riccati_residual: float
    design: AvscDesign
    hash: int


def design_gain(d: AvscDesign) -> GainResult:
    A, B = modal_model(d)
    W = np.diag(d.W_diag)
    R = np.diag(d.R_diag)
    P = scipy.linalg.solve_continuous_are(A, B, W, R)
    P = 0.5 * (P + P.T)
    G = np.linalg.solve(R, B.T @ P)
    residual = A.T @ P + P @ A - P @ B @ np.linalg.solve(R, B.T @ P) + W
    poles = np.linalg.eigvals(A - B @ G)
    poles = poles[np.lexsort((poles.imag, np.abs(poles)))]
    return GainResult(P, G, poles, float(np.abs(residual).max() / max(1.0, np.abs(P).max())), d, design_hash(d))


def to_json(r: GainResult, source: str) -> dict[str, Any]:
    return {
        "P": r.P.tolist(),
        "gain": r.gain.tolist(),
        "poles": [[float(p.real), float(p.imag)] for p in r.poles],
        "riccati_residual_rel": r.riccati_residual,
        "design": asdict(r.design),
        "design_hash": f"{r.hash:016x}",
        "gain_bits": gain_bits(r.gain),
        "table_hash": f"{table_hash(r.hash, r.gain):016x}",
        "source": source,
    }


def to_header(r: GainResult, source: str) -> str:
    rows = ",\n    ".join("{" + ", ".join(f"{v:.17g}" for v in row) + "}" for row in r.gain)
    return (
        "#pragma once\n"
        f"// Generated by `tools/flexarm gains` from {source}. Do not edit.\n"
        "// AVSC LQR gain G (u2 = -G [eta; eta_dot]) and the hash of its design inputs.\n"
        "#include <cstdint>\n\n"
        "namespace flexarm::generated {\n\n"
        f"constexpr double kAvscGain[2][4] = {{\n    {rows}}};\n"
        f"constexpr std::uint64_t kAvscDesignHash = 0x{r.hash:016x}ull;\n\n"
        "}  // namespace flexarm::generated\n")
