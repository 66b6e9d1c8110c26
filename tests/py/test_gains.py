"""Tests of the AVSC gain design `tools/flexarm gains` (docs/model.md §6) and of the
gain compiled into the firmware (build/<tree>/generated/avsc_gain_generated.hpp, written by
the same command from FLEXARM_GAINS_CONFIG, see firmware/CMakeLists.txt).

The CARE is checked independently of tools/flexarm_py/analysis/gains.py: the modal model, the
Riccati residual and a Hamiltonian (stable invariant subspace) CARE solver are written
here with numpy only. Reference numbers: docs/model.md §6.
"""

from __future__ import annotations

import json
import math
import os
import re
import struct
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import pytest

from support.paths import BUILD_DIR, REPO
from support.front_door import front_door
PAPER_TOML = REPO / "config" / "paper.toml"
GAIN_HEADER = BUILD_DIR / "generated" / "avsc_gain_generated.hpp"

# The paper design (section 6): W = 6 I4, R = 1.5 I2, link 3 EI = 200 N m^2, L = 2 m.
EI, L = 200.0, 2.0
ZETA_PAPER = 0.005
W = 6.0 * np.eye(4)
R = 1.5 * np.eye(2)

# Section 6, C = 0 (zeta = 0).
P_REF_C0 = np.array([[3654.346, 0.0, 0.00246, 0.0],
                     [0.0, 58446.955, 0.0, 0.00015],
                     [0.00246, 0.0, 3.00123, 0.0],
                     [0.0, 0.00015, 0.0, 3.00008]])
GAIN_REF_C0 = np.array([[0.00164, 0.0, 2.00082, 0.0],
                        [0.0, 0.00010, 0.0, 2.00005]])
POLES_REF_C0 = [complex(-1.0004, 34.880), complex(-1.0004, -34.880),
                complex(-1.00003, 139.574), complex(-1.00003, -139.574)]
RATE_GAINS_REF_PAPER = (1.682, 1.043)  # zeta = 0.005




def run_gains(out: Path, *args: str) -> dict[str, Any]:
    r = front_door("gains", "--out", str(out), *args)
    assert r.returncode == 0, f"flexarm gains failed (exit {r.returncode}):\n{r.stderr}"
    assert "Traceback" not in r.stderr
    return json.loads(out.read_text())


def modal_model(zeta: float, ei: float = EI, length: float = L) -> tuple[np.ndarray, np.ndarray]:
    """x = [eta, eta_dot], A = [[0, I], [-K, -C]], B = [0; I], K_ii = EI (i pi/L)^4 L/2."""
    k = np.diag([ei * (i * math.pi / length) ** 4 * length / 2.0 for i in (1, 2)])
    c = np.diag(2.0 * zeta * np.sqrt(np.diag(k)))
    a = np.block([[np.zeros((2, 2)), np.eye(2)], [-k, -c]])
    b = np.vstack([np.zeros((2, 2)), np.eye(2)])
    return a, b


def riccati_residual_rel(a: np.ndarray, b: np.ndarray, p: np.ndarray) -> float:
    """max |A^T P + P A - P B R^-1 B^T P + W| / max |P|."""
    res = a.T @ p + p @ a - p @ b @ np.linalg.inv(R) @ b.T @ p + W
    return float(np.max(np.abs(res)) / np.max(np.abs(p)))


def care_hamiltonian(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Stabilizing CARE solution from the stable invariant subspace of the Hamiltonian
    H = [[A, -B R^-1 B^T], [-W, -A^T]]: P = U2 U1^-1 with [U1; U2] its stable eigenvectors."""
    n = a.shape[0]
    h = np.block([[a, -b @ np.linalg.inv(R) @ b.T], [-W, -a.T]])
    lam, vec = np.linalg.eig(h)
    stable = lam.real < 0
    assert stable.sum() == n, f"Hamiltonian eigenvalues {lam}"
    u1, u2 = vec[:n, stable], vec[n:, stable]
    p = u2 @ np.linalg.inv(u1)
    assert np.max(np.abs(p.imag)) <= 1e-9 * np.max(np.abs(p.real))
    p = p.real
    return 0.5 * (p + p.T)


def as_arrays(doc: dict[str, Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    p = np.array(doc["P"], dtype=float)
    g = np.array(doc["gain"], dtype=float)
    poles = np.array([complex(re_, im) for re_, im in doc["poles"]])
    return p, g, poles


def sorted_poles(z: np.ndarray) -> np.ndarray:
    z = np.asarray(z, dtype=complex)
    return z[np.lexsort((np.round(z.imag, 6), np.round(np.abs(z), 6)))]


@pytest.fixture(scope="module")
def flexarm_py() -> ModuleType:
    sys.path.insert(0, str(REPO / "tools"))
    from flexarm_py.analysis import gains
    return gains


@pytest.fixture(scope="module")
def paper_doc(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """`tools/flexarm gains --out X.json` (built-in paper defaults), run once."""
    return run_gains(tmp_path_factory.mktemp("gains") / "gains.json")


@pytest.fixture(scope="module")
def c0_doc(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    d = tmp_path_factory.mktemp("gains_c0")
    cfg = d / "c0.toml"
    cfg.write_text("[controller.lqr]\nmodal_damping_ratio = 0.0\n")
    return run_gains(d / "gains.json", "--config", str(cfg))


# --- Shape and basic properties of the file ------------------------------------------------

def test_json_has_P_gain_poles_with_the_right_shapes(paper_doc: dict[str, Any]) -> None:
    for key in ("P", "gain", "poles"):
        assert key in paper_doc, f"no {key!r} in {sorted(paper_doc)}"
    assert len(paper_doc["P"]) == 4 and all(len(r) == 4 for r in paper_doc["P"])
    assert len(paper_doc["gain"]) == 2 and all(len(r) == 4 for r in paper_doc["gain"])
    assert len(paper_doc["poles"]) == 4 and all(len(p) == 2 for p in paper_doc["poles"])
    p, g, poles = as_arrays(paper_doc)
    assert np.all(np.isfinite(p)) and np.all(np.isfinite(g)) and np.all(np.isfinite(poles))
    # Symmetric positive definite.
    assert np.max(np.abs(p - p.T)) <= 1e-12 * np.max(np.abs(p))
    eig = np.linalg.eigvalsh(p)
    assert np.all(eig > 0), f"P eigenvalues {eig}"
    # Stable, and complex poles come in conjugate pairs.
    assert np.all(poles.real < 0), poles
    assert np.allclose(sorted_poles(poles), sorted_poles(poles.conj()), rtol=0, atol=1e-9)


def test_riccati_residual_of_the_file(paper_doc: dict[str, Any]) -> None:
    a, b = modal_model(ZETA_PAPER)
    p, _, _ = as_arrays(paper_doc)
    res = riccati_residual_rel(a, b, p)
    print(f"Riccati residual (relative) of the file's P: {res:.3g}")
    assert res < 1e-9
    # Not vacuous: a slightly wrong P (or the C = 0 model) leaves a large residual.
    assert riccati_residual_rel(a, b, p * (1 + 1e-4)) > 1e-9
    assert riccati_residual_rel(*modal_model(0.0), p) > 1e-5


def test_gain_is_R_inv_BT_P_and_poles_are_eig_of_the_closed_loop(paper_doc: dict[str, Any]) -> None:
    a, b = modal_model(ZETA_PAPER)
    p, g, poles = as_arrays(paper_doc)
    g_want = np.linalg.inv(R) @ b.T @ p
    assert np.max(np.abs(g - g_want)) <= 1e-12 * np.max(np.abs(g_want)), g - g_want
    cl = np.linalg.eigvals(a - b @ g)
    got, want = sorted_poles(poles), sorted_poles(cl)
    assert np.max(np.abs(got - want)) <= 1e-9 * np.max(np.abs(want)), (got, want)


def test_file_agrees_with_an_independent_hamiltonian_care(paper_doc: dict[str, Any]) -> None:
    a, b = modal_model(ZETA_PAPER)
    p_file, _, _ = as_arrays(paper_doc)
    p_ham = care_hamiltonian(a, b)
    # The independent solution is a solution (and the stabilizing one).
    assert riccati_residual_rel(a, b, p_ham) < 1e-9
    assert np.all(np.linalg.eigvals(a - b @ np.linalg.inv(R) @ b.T @ p_ham).real < 0)
    scale = np.max(np.abs(p_file))
    # file vs Hamiltonian, norm-wise and entry by entry (vice versa: same bound the other way).
    assert np.max(np.abs(p_file - p_ham)) <= 1e-8 * scale
    assert np.max(np.abs(p_ham - p_file)) <= 1e-8 * np.max(np.abs(p_ham))
    nz = np.abs(p_file) > 1e-12 * scale
    assert np.all(np.abs(p_file[nz] - p_ham[nz]) <= 1e-8 * np.abs(p_file[nz]))
    assert np.all(np.abs(p_ham[~nz]) <= 1e-8 * scale)


# --- Reference numbers (section 6) ---------------------------------------------------------

def test_reference_numbers_for_C_zero(c0_doc: dict[str, Any]) -> None:
    p, g, poles = as_arrays(c0_doc)
    print(f"C = 0: P = {p.tolist()}\n gain = {g.tolist()}\n poles = {poles.tolist()}")
    big = np.abs(P_REF_C0) > 100.0
    assert np.all(np.abs(p[big] - P_REF_C0[big]) <= 1e-6 * np.abs(P_REF_C0[big])), p
    assert np.all(np.abs(p[~big] - P_REF_C0[~big]) <= 1e-5), p
    assert np.all(np.abs(g - GAIN_REF_C0) <= 1e-5), g
    got, want = sorted_poles(poles), sorted_poles(np.array(POLES_REF_C0))
    assert np.all(np.abs(got.real - want.real) <= 1e-3) and np.all(np.abs(got.imag - want.imag) <= 1e-3), got
    # And the C = 0 file is consistent in itself.
    a, b = modal_model(0.0)
    assert riccati_residual_rel(a, b, p) < 1e-9
    assert np.max(np.abs(p - care_hamiltonian(a, b))) <= 1e-8 * np.max(np.abs(p))
    assert c0_doc["design"]["modal_damping_ratio"] == 0.0


def test_reference_rate_gains_for_the_paper_damping(paper_doc: dict[str, Any],
                                                   c0_doc: dict[str, Any]) -> None:
    _, g, _ = as_arrays(paper_doc)
    print(f"zeta = 0.005: rate gains {g[0, 2]!r}, {g[1, 3]!r}")
    assert abs(g[0, 2] - RATE_GAINS_REF_PAPER[0]) <= 1e-3
    assert abs(g[1, 3] - RATE_GAINS_REF_PAPER[1]) <= 1e-3
    # The modes are decoupled: no cross-mode gains.
    cross = [g[0, 1], g[0, 3], g[1, 0], g[1, 2]]
    assert np.max(np.abs(cross)) <= 1e-12 * np.max(np.abs(g)), cross
    # Damping changes the rate gains, not the position gains (C enters only the rate rows).
    _, g0, _ = as_arrays(c0_doc)
    assert abs(g[0, 0] - g0[0, 0]) <= 1e-9 and abs(g[1, 1] - g0[1, 1]) <= 1e-9
    assert g0[0, 2] - g[0, 2] > 0.3 and g0[1, 3] - g[1, 3] > 0.9


# --- The gain compiled into the firmware -----------------------------------------------------

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"


def parse_header(text: str) -> tuple[list[list[str]], int]:
    m = re.search(r"kAvscGain\s*\[\s*2\s*\]\s*\[\s*4\s*\]\s*=\s*\{(.*?)\}\s*;", text, re.S)
    assert m, "no kAvscGain[2][4] in the header"
    rows = re.findall(r"\{([^{}]*)\}", m.group(1))
    cells = [[c.strip() for c in row.split(",") if c.strip()] for row in rows]
    assert len(cells) == 2 and all(len(r) == 4 for r in cells), cells
    assert all(re.fullmatch(_NUMBER, c) for r in cells for c in r), cells
    h = re.search(r"kAvscDesignHash\s*=\s*0x([0-9a-fA-F]{16})ull\s*;", text)
    assert h, "no kAvscDesignHash = 0x...ull in the header"
    return cells, int(h.group(1), 16)


def test_compiled_gain_header_matches_the_json_of_config_paper(tmp_path: Path, flexarm_py: ModuleType,
                                                               paper_doc: dict[str, Any]) -> None:
    if not GAIN_HEADER.is_file():
        if "FLEXARM_BUILD_DIR" in os.environ:
            pytest.fail(f"FLEXARM_BUILD_DIR={BUILD_DIR} has no generated/{GAIN_HEADER.name}")
        pytest.skip(f"no {GAIN_HEADER} (build first)")
    cells, header_hash = parse_header(GAIN_HEADER.read_text())
    doc = run_gains(tmp_path / "paper.json", "--config", str(PAPER_TOML))
    gain = doc["gain"]
    for r in range(2):
        for c in range(4):
            # %.17g round-trips a double: the compiled value is the JSON value exactly.
            assert float(cells[r][c]) == gain[r][c], (r, c, cells[r][c], gain[r][c])
            assert "%.17g" % gain[r][c] == cells[r][c], (r, c, cells[r][c])
    want_hash = flexarm_py.design_hash(flexarm_py.read_design(PAPER_TOML))
    assert header_hash == want_hash, f"header {header_hash:016x}, config/paper.toml {want_hash:016x}"
    assert doc["design_hash"] == f"{want_hash:016x}"
    # config/paper.toml is the paper scenario: the built-in defaults give the same design.
    assert paper_doc["design_hash"] == doc["design_hash"]
    assert paper_doc["gain"] == doc["gain"] and paper_doc["P"] == doc["P"]


# --- Design hash -----------------------------------------------------------------------------

def _fnv1a64(values: list[float]) -> int:
    h = 0xCBF29CE484222325
    for byte in b"".join(struct.pack("<d", v) for v in values):
        h = ((h ^ byte) * 0x100000001B3) % (1 << 64)
    return h


def test_design_hash_changes_with_every_design_input(flexarm_py: ModuleType) -> None:
    base = flexarm_py.read_design(None)
    h0 = flexarm_py.design_hash(base)
    # The documented definition: FNV-1a 64 over the little-endian doubles, in struct order.
    assert h0 == _fnv1a64([6.0, 6.0, 6.0, 6.0, 1.5, 1.5, 0.005, 200.0, 2.0, 2.0])
    variants = {}
    for i in range(4):
        d = flexarm_py.read_design(None)
        d.W_diag[i] = 60.0
        variants[f"W[{i}]"] = d
    for i in range(2):
        d = flexarm_py.read_design(None)
        d.R_diag[i] = 1.25
        variants[f"R[{i}]"] = d
    d = flexarm_py.read_design(None)
    d.modal_damping_ratio = 0.0
    variants["zeta"] = d
    d = flexarm_py.read_design(None)
    d.link3_EI_Nm2 = 201.0
    variants["EI"] = d
    d = flexarm_py.read_design(None)
    d.link3_length_m = 2.5
    variants["L"] = d
    hashes = {name: flexarm_py.design_hash(d) for name, d in variants.items()}
    for name, h in hashes.items():
        assert h != h0, f"changing {name} does not change the design hash"
    assert len(set(hashes.values())) == len(hashes), hashes  # and all differ from each other
    assert flexarm_py.design_hash(flexarm_py.read_design(None)) == h0  # deterministic


def test_design_hash_of_a_changed_config_file(tmp_path: Path, flexarm_py: ModuleType) -> None:
    h0 = flexarm_py.design_hash(flexarm_py.read_design(PAPER_TOML))
    for text in ("[controller.lqr]\nW_diag = [6.0, 6.0, 6.0, 6.5]\n",
                 "[controller.lqr]\nR_diag = [1.5, 1.6]\n",
                 "[controller.lqr]\nmodal_damping_ratio = 0.01\n",
                 "[controller.arm]\nlink3_EI_Nm2 = 150.0\n"):
        cfg = tmp_path / "c.toml"
        cfg.write_text(text)
        assert flexarm_py.design_hash(flexarm_py.read_design(cfg)) != h0, text


# --- Bad input and help ----------------------------------------------------------------------

BAD_CONFIGS = {
    "nonexistent config": (None, r"missing\.toml: no such configuration file"),
    "invalid TOML": ("[controller.lqr\nW_diag = [6.0, 6.0, 6.0, 6.0]\n", r"bad\.toml: invalid TOML"),
    "W_diag of 2": ("[controller.lqr]\nW_diag = [1, 2]\n",
                    r"controller\.lqr\.W_diag: expected an array of 4 numbers"),
    "negative W entry": ("[controller.lqr]\nW_diag = [-1, 6, 6, 6]\n",
                         r"controller\.lqr\.W_diag\[0\].*expected a number in .*got -1"),
    "unknown key": ("[controller.lqr]\nbogus = 1\n", r"controller\.lqr\.bogus: unknown key"),
}


@pytest.mark.parametrize("text, message", BAD_CONFIGS.values(), ids=BAD_CONFIGS.keys())
def test_bad_config_fails_with_a_message(tmp_path: Path, text: str | None, message: str) -> None:
    cfg = tmp_path / ("missing.toml" if text is None else "bad.toml")
    if text is not None:
        cfg.write_text(text)
    out = tmp_path / "gains.json"
    r = front_door("gains", "--config", str(cfg), "--out", str(out))
    assert r.returncode != 0
    assert "flexarm: error:" in r.stderr, r.stderr
    assert re.search(message, r.stderr), r.stderr
    assert "Traceback" not in r.stderr
    assert not out.exists()


def test_bad_array_element_message_names_the_element_only(tmp_path: Path) -> None:
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[controller.lqr]\nW_diag = [-1, 6, 6, 6]\n")
    r = front_door("gains", "--config", str(cfg), "--out", str(tmp_path / "g.json"))
    assert r.returncode != 0
    assert "controller.lqr.W_diag[0]: expected a number" in r.stderr, r.stderr


def test_non_utf8_config_fails_without_traceback(tmp_path: Path) -> None:
    cfg = tmp_path / "bad.toml"
    cfg.write_bytes(b"\xff\xfe[controller.lqr]\n")
    r = front_door("gains", "--config", str(cfg), "--out", str(tmp_path / "g.json"))
    assert r.returncode != 0
    assert "bad.toml" in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_help_mentions_P_gain_and_poles() -> None:
    r = front_door("gains", "--help")
    assert r.returncode == 0, r.stderr
    for needle in ("--out", "--config", "P (4x4)", "gain (2x4", "poles"):
        assert needle in r.stdout, f"`flexarm gains --help` does not mention {needle!r}"
