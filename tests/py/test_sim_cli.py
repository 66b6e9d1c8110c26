"""Tests of the in-process closed loop `tools/flexarm sim` (binary plant_sil/flexarm_sim of
build/release): metrics.json, the paper scenario's bounds, determinism, the AVSC and effort
comparisons, the LCM log and its log_digest, and bad inputs.

Every run goes through the front door (it builds build/release first, a no-op when up to
date). Each 10 s run takes about 1 s. Reference: docs/model.md §5, §6 and §8; the
log_digest definition is the docstring of tools/flexarm_py/logs/lcmlog.py.
"""

from __future__ import annotations

import hashlib
import importlib
import json
import os
import re
import struct
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any, Optional

import numpy as np
import pytest

from support.paths import BUILD_DIR, FRONT_DOOR
GAIN_HEADER = BUILD_DIR / "generated" / "avsc_gain_generated.hpp"

TICKS_10S = 10_000
LOOP_CHANNELS = ("FLEXARM_SAMPLE", "FLEXARM_COMMAND", "FLEXARM_TRUTH")  # one event per tick
DIGEST_CHANNELS = ("FLEXARM_SAMPLE", "FLEXARM_COMMAND")


def front_door(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, str(FRONT_DOOR), *args], stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, text=True, timeout=600)


@dataclass
class SimRun:
    dir: Path
    metrics: dict[str, Any]
    stdout: str

    @property
    def log(self) -> Path:
        return self.dir / "sim.lcmlog"


def run_sim(out: Path, *args: str) -> SimRun:
    r = front_door("sim", "--out", str(out), *args)
    assert r.returncode == 0, f"flexarm sim {' '.join(args)} failed (exit {r.returncode}):\n{r.stderr}"
    assert "Traceback" not in r.stderr
    return SimRun(out, json.loads((out / "metrics.json").read_text()), r.stdout)


def sha256_file(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def paper(tmp_path_factory: pytest.TempPathFactory) -> SimRun:
    """`tools/flexarm sim --out DIR`: the paper scenario, 10 s."""
    return run_sim(tmp_path_factory.mktemp("sim") / "paper")


@pytest.fixture(scope="module")
def smc_sat(tmp_path_factory: pytest.TempPathFactory) -> SimRun:
    return run_sim(tmp_path_factory.mktemp("sim") / "smc_sat", "--controller", "smc", "--switching", "sat")


@pytest.fixture(scope="module")
def avsc_off(tmp_path_factory: pytest.TempPathFactory) -> SimRun:
    return run_sim(tmp_path_factory.mktemp("sim") / "avsc_off", "--avsc", "off")


@pytest.fixture(scope="module")
def lcm_module() -> ModuleType:
    import lcm  # the venv's lcm wheel (the python running pytest)
    return lcm


@pytest.fixture(scope="module")
def lcm_types() -> ModuleType:
    py_dir = Path(os.environ.get("FLEXARM_LCM_PY", BUILD_DIR / "lcm_gen" / "python"))
    if not (py_dir / "flexarm" / "__init__.py").is_file():
        pytest.fail(f"no generated LCM python package under {py_dir}")
    if str(py_dir) not in sys.path:
        sys.path.insert(0, str(py_dir))
    return importlib.import_module("flexarm")


# --- metrics.json ---------------------------------------------------------------------------

REQUIRED = {
    "tracking": ("pos_rms_mm", "pos_max_mm", "att_rms_mrad", "t_settle_1mm_s"),
    "vibration": ("eta1_rms_mm", "eta1_max_mm"),
    "grasp": ("fg_mean_N", "fg_std_N"),
    "effort": ("tau_tv_Nm_per_s",),
}


def test_metrics_json_has_the_required_figures(paper: SimRun) -> None:
    m = paper.metrics
    for group, keys in REQUIRED.items():
        assert group in m, f"metrics.json has no {group!r}"
        for k in keys:
            v = m[group].get(k)
            assert isinstance(v, float) and np.isfinite(v), f"{group}.{k} = {v!r}"
    assert isinstance(m["realtime_factor"], (int, float)) and m["realtime_factor"] > 0
    assert re.fullmatch(r"[0-9a-f]{64}", m["log_digest"]), m["log_digest"]
    assert m["ticks"] == TICKS_10S
    assert m["configuration"]["controller"] == "ntsmc"
    assert m["configuration"]["switching"] == "fuzzy"
    assert m["configuration"]["avsc"] == "on"
    # Sanity of the figures themselves (not vacuous: values a working loop gives).
    tr, vb, gr = m["tracking"], m["vibration"], m["grasp"]
    assert 0 < tr["pos_rms_mm"] <= tr["pos_max_mm"]
    assert 0 < vb["eta1_rms_mm"] <= vb["eta1_max_mm"]
    assert 0.0 < tr["t_settle_1mm_s"] < 10.0
    assert abs(gr["fg_mean_N"] - 10.0) < 0.2 and gr["fg_std_N"] > 0
    assert m["log_digest"][:16] in paper.stdout
    print(f"paper: {json.dumps({k: m[k] for k in ('tracking', 'vibration', 'grasp', 'effort')})}, "
          f"RTF {m['realtime_factor']}")


def test_paper_bounds(paper: SimRun) -> None:
    m = paper.metrics
    assert m["tracking"]["pos_max_after_0p6s_mm"] < 1.0, m["tracking"]
    assert m["grasp"]["fg_min_after_1s_N"] > 9.8, m["grasp"]
    assert m["grasp"]["fg_max_after_1s_N"] < 10.2, m["grasp"]
    assert 0 <= m["momentum_drift"]["linear"] < 1e-8, m["momentum_drift"]
    assert 0 <= m["momentum_drift"]["angular"] < 1e-8, m["momentum_drift"]


def test_run_info_names_the_compiled_gain(paper: SimRun) -> None:
    h = re.search(r"kAvscDesignHash\s*=\s*0x([0-9a-fA-F]{16})ull", GAIN_HEADER.read_text())
    assert h, GAIN_HEADER
    assert paper.metrics["configuration"]["gain_hash"] == h.group(1).lower()


# --- Determinism and comparisons -------------------------------------------------------------

def test_same_command_gives_the_same_digest_and_log(paper: SimRun, tmp_path: Path) -> None:
    again = run_sim(tmp_path / "again")
    assert again.metrics["log_digest"] == paper.metrics["log_digest"]
    # Byte-identical log (run info included: same config, commit, tool versions).
    assert sha256_file(again.log) == sha256_file(paper.log)
    assert again.log.stat().st_size > 1_000_000


def test_another_controller_gives_another_digest(paper: SimRun, smc_sat: SimRun) -> None:
    assert smc_sat.metrics["configuration"]["controller"] == "smc"
    assert smc_sat.metrics["configuration"]["switching"] == "sat"
    assert smc_sat.metrics["log_digest"] != paper.metrics["log_digest"]
    assert smc_sat.metrics["ticks"] == TICKS_10S
    # Section 5: NTSMC reaches 1 mm faster than SMC (about 0.45 s against 0.9 s).
    assert paper.metrics["tracking"]["t_settle_1mm_s"] < smc_sat.metrics["tracking"]["t_settle_1mm_s"]


def test_avsc_off_vibrates_at_least_ten_times_more(paper: SimRun, avsc_off: SimRun) -> None:
    on = paper.metrics["vibration"]["eta1_rms_mm"]
    off = avsc_off.metrics["vibration"]["eta1_rms_mm"]
    print(f"eta1 RMS: AVSC on {on:.5g} mm, off {off:.5g} mm, ratio {off / on:.1f}")
    assert avsc_off.metrics["configuration"]["avsc"] == "off"
    assert off >= 10.0 * on
    # AVSC is decoupled from tracking: the payload stays on its bound either way.
    assert avsc_off.metrics["tracking"]["pos_max_after_0p6s_mm"] < 1.0


def test_ntsmc_effort_within_three_times_smc_sat(paper: SimRun, smc_sat: SimRun) -> None:
    nt = paper.metrics["effort"]["tau_tv_Nm_per_s"]
    smc = smc_sat.metrics["effort"]["tau_tv_Nm_per_s"]
    print(f"tau TV: NTSMC {nt:.4g} N m/s, SMC-sat {smc:.4g} N m/s, ratio {nt / smc:.3f}")
    assert 0 < nt <= 3.0 * smc


def test_duration_3_gives_3000_ticks(tmp_path: Path) -> None:
    r = run_sim(tmp_path / "d3", "--duration", "3")
    assert r.metrics["ticks"] == 3000
    assert r.metrics["configuration"]["duration_s"] == 3.0


# --- The log ----------------------------------------------------------------------------------

def test_log_is_readable_and_its_digest_recomputes(paper: SimRun, lcm_module: ModuleType,
                                                   lcm_types: ModuleType) -> None:
    log = lcm_module.EventLog(str(paper.log), "r")
    counts: dict[str, int] = {}
    sha = hashlib.sha256()
    first: Optional[str] = None
    run_info_data = b""
    truth: list[Any] = []
    telemetry: list[Any] = []
    sample_ticks: list[int] = []
    truth_stamps: list[int] = []
    for ev in log:
        if first is None:
            first = ev.channel
            run_info_data = ev.data
        counts[ev.channel] = counts.get(ev.channel, 0) + 1
        if ev.channel in DIGEST_CHANNELS:
            data = bytes(ev.data)
            sha.update(ev.channel.encode("ascii") + b"\x00" + struct.pack(">I", len(data)) + data)
        if ev.channel == "FLEXARM_TRUTH":
            truth.append(lcm_types.plant_truth_t.decode(ev.data))
            truth_stamps.append(ev.timestamp)
        elif ev.channel == "FLEXARM_TELEMETRY":
            batch = lcm_types.ctrl_telemetry_batch_t.decode(ev.data)  # 10 cycles per message
            assert 1 <= batch.count <= 10
            telemetry.extend(batch.records[:batch.count])
        elif ev.channel == "FLEXARM_SAMPLE":
            sample_ticks.append(lcm_types.sensor_sample_t.decode(ev.data).tick)
    log.close()

    assert first == "FLEXARM_RUN_INFO"
    assert counts.get("FLEXARM_RUN_INFO") == 1
    for ch in LOOP_CHANNELS:
        assert counts.get(ch) == TICKS_10S, f"{ch}: {counts.get(ch)} events"
    assert counts.get("FLEXARM_TELEMETRY") == TICKS_10S // 10  # batches of 10 cycles
    assert [x.tick for x in telemetry] == list(range(TICKS_10S))
    assert sha.hexdigest() == paper.metrics["log_digest"]

    info = lcm_types.run_info_t.decode(run_info_data)
    assert info.gain_hash == paper.metrics["configuration"]["gain_hash"]
    assert info.role.split()[:4] == ["sim", "controller=ntsmc", "switching=fuzzy", "avsc=on"]

    # Tick k, stamped with simulated time t_k = k / 1000 s.
    assert sample_ticks == list(range(TICKS_10S))
    assert [t.tick for t in truth] == list(range(TICKS_10S))
    assert truth_stamps == [1000 * k for k in range(TICKS_10S)]
    assert all(t.t_s == k / 1000.0 for k, t in enumerate(truth))

    # Recompute a few figures from the log (not through tools/flexarm_py/analysis/metrics.py).
    t = np.array([x.t_s for x in truth])
    eta1_mm = 1e3 * np.array([x.q[6] for x in truth])
    pose = np.array([x.payload_pose for x in truth])
    des = np.array([x.xc_des for x in telemetry])
    mom = np.array([x.momentum for x in truth])
    w = t >= 2.0
    eta1_rms = float(np.sqrt(np.mean(eta1_mm[w] ** 2)))
    assert abs(eta1_rms - paper.metrics["vibration"]["eta1_rms_mm"]) <= 1e-12 * eta1_rms
    pos_mm = 1e3 * np.hypot(pose[:, 0] - des[:, 0], pose[:, 1] - des[:, 1])
    assert abs(float(pos_mm[t >= 0.6].max()) - paper.metrics["tracking"]["pos_max_after_0p6s_mm"]) <= 1e-12
    assert float(np.max(np.abs(mom[:, 2] - mom[0, 2]))) == paper.metrics["momentum_drift"]["angular"]
    # Xc^d(t) of section 5.
    want = np.column_stack([2.5 + 0.1 * np.cos(2 * t), 4 + 0.1 * np.sin(2 * t), 0.1 * np.cos(2 * t)])
    assert np.max(np.abs(des - want)) < 1e-12


# --- Bad inputs and help ----------------------------------------------------------------------

@dataclass(frozen=True)
class Bad:
    args: tuple[str, ...] = ()
    config: Optional[str] = None   # TOML text; "MISSING": a path that does not exist
    message: str = ""              # regex expected on stderr
    message2: str = ""             # a second one, if any


BAD = {
    "nonexistent config": Bad(config="MISSING", message=r"missing\.toml: no such configuration file"),
    "unknown controller key": Bad(config="[controller]\nfoo = 1\n", message=r"controller\.foo: unknown key"),
    "unknown law": Bad(config='[controller]\nlaw = "pid"\n', message=r"controller\.law: .*pid"),
    "W_diag of the wrong length": Bad(
        config="[controller.lqr]\nW_diag = [60.0, 6.0, 6.0]\n", message=r"controller\.lqr\.W_diag: expected an array of 4"),
    "negative duration": Bad(args=("--duration", "-1"), message=r"--duration must be in"),
    "duration shorter than a smoke run": Bad(args=("--duration", "0.1"), message=r"windowed metrics are over"),
    "unknown controller": Bad(args=("--controller", "foo"), message=r"--controller: invalid choice: 'foo'"),
}


@pytest.mark.parametrize("case", BAD.values(), ids=BAD.keys())
def test_bad_input_fails_with_a_clear_message(tmp_path: Path, case: Bad) -> None:
    args = list(case.args)
    if case.config == "MISSING":
        args += ["--config", str(tmp_path / "missing.toml")]
    elif case.config is not None:
        (tmp_path / "bad.toml").write_text(case.config)
        args += ["--config", str(tmp_path / "bad.toml")]
    out = tmp_path / "out"
    r = front_door("sim", "--out", str(out), *args)
    assert r.returncode != 0
    assert re.search(case.message, r.stderr), r.stderr
    if case.message2:
        assert re.search(case.message2, r.stderr), r.stderr
    assert "error" in r.stderr
    assert "Traceback" not in r.stderr and "terminate called" not in r.stderr
    assert not (out / "metrics.json").exists()
    assert not (out / "sim.lcmlog").exists()


def test_out_is_a_file_fails_without_traceback(tmp_path: Path) -> None:
    f = tmp_path / "a_file"
    f.write_text("x")
    r = front_door("sim", "--out", str(f), "--duration", "3")
    assert r.returncode != 0
    assert "Traceback" not in r.stderr, r.stderr


def test_help() -> None:
    r = front_door("sim", "--help")
    assert r.returncode == 0, r.stderr
    for needle in ("--out", "--controller", "--switching", "--avsc", "--duration", "--config"):
        assert needle in r.stdout, needle
