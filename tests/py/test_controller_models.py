"""Any controller model from the front door (flexarm_py/runs/config.py, config/gain_table.hpp):
a configuration whose [controller.arm] or [controller.lqr] differs from the compiled-in design
runs in `sim`, over LCM with `run`, and replays, with no manual step; the gain table is
designed by the front door, checked by the programs, and the default run is unaffected.
"""

from __future__ import annotations

import json
import struct
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from support.paths import BUILD_DIR, REPO
from support.front_door import front_door
COMPILED = json.loads((BUILD_DIR / "generated" / "avsc_gain.json").read_text())

# EI x 0.5 and payload mass x 2 in the controller's model, and other LQR weights.
MISMATCH = ["--set", "controller.arm.link3_EI_Nm2=100.0", "--set", "controller.arm.payload_mass_kg=40.0",
            "--set", "controller.lqr.R_diag=[0.15, 0.15]"]




def ok(r: subprocess.CompletedProcess[str]) -> subprocess.CompletedProcess[str]:
    assert r.returncode == 0, f"exit {r.returncode}:\n{r.stderr[-3000:]}"
    assert "Traceback" not in r.stderr
    return r


def metrics(d: Path) -> dict[str, Any]:
    m: dict[str, Any] = json.loads((d / "metrics.json").read_text())
    return m


def gain_of_table(path: Path) -> np.ndarray:
    bits = json.loads(path.read_text())["gain_bits"].split(",")
    return np.array([struct.unpack(">d", bytes.fromhex(b))[0] for b in bits]).reshape(2, 4)


@pytest.fixture(scope="module")
def mismatched_sim(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("models") / "sim"
    ok(front_door("sim", "--duration", "3", "--out", str(out), *MISMATCH))
    return out


@pytest.fixture(scope="module")
def default_sim(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    out = tmp_path_factory.mktemp("models") / "default"
    ok(front_door("sim", "--duration", "3", "--out", str(out)))
    return metrics(out)


def test_a_changed_controller_model_runs_in_sim_with_its_own_gain_table(mismatched_sim: Path,
                                                                       default_sim: dict[str, Any]) -> None:
    m = metrics(mismatched_sim)
    cfg = m["configuration"]
    table = json.loads((mismatched_sim / "avsc_gain.json").read_text())
    assert cfg["avsc_gain"] == "gain table avsc_gain.json"
    assert cfg["gain_hash"] == cfg["avsc_design_hash"] == table["design_hash"] != COMPILED["design_hash"]
    assert table["design"]["link3_EI_Nm2"] == 100.0 and table["design"]["R_diag"] == [0.15, 0.15]
    # The table's exact bits are the decimal gain's (one design, two spellings).
    assert np.array_equal(gain_of_table(mismatched_sim / "avsc_gain.json"), np.array(table["gain"]))
    assert "controller.arm.link3_EI_Nm2=100.0" in cfg["overrides"]
    # What the controller believed changed the run: a heavier payload model, a stiffer modal loop.
    assert m["log_digest"] != default_sim["log_digest"]


def test_the_default_run_still_uses_the_compiled_in_gain_after_a_changed_model(
        mismatched_sim: Path, default_sim: dict[str, Any]) -> None:
    m = default_sim
    assert m["configuration"]["avsc_gain"] == "compiled in"
    assert m["configuration"]["gain_hash"] == COMPILED["design_hash"]


def test_the_changed_model_replays_bit_for_bit_from_the_gain_the_log_records(mismatched_sim: Path) -> None:
    r = ok(front_door("replay", str(mismatched_sim), "--json", str(mismatched_sim / "replay.json")))
    j = json.loads((mismatched_sim / "replay.json").read_text())
    assert j["identical"] is True and j["commands"] == 3000, r.stdout


def test_the_changed_model_runs_over_lcm_and_replays_and_equals_the_in_process_run(
        mismatched_sim: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    ok(front_door("run", "--duration", "3", "--out", str(out), "--no-report", *MISMATCH))
    m = metrics(out)
    assert m["configuration"]["gain_hash"] == metrics(mismatched_sim)["configuration"]["gain_hash"]
    assert m["log_digest"] == metrics(mismatched_sim)["log_digest"]  # lockstep LCM = in process, bit for bit
    j = tmp_path / "replay.json"
    ok(front_door("replay", str(out), "--json", str(j)))
    assert json.loads(j.read_text())["identical"] is True


def test_a_hand_started_firmware_refuses_another_design_without_its_table(tmp_path: Path) -> None:
    cfg = tmp_path / "ei.toml"
    cfg.write_text("[controller.arm]\nlink3_EI_Nm2 = 100.0\n")
    r = subprocess.run([str(BUILD_DIR / "firmware" / "flexarm_firmware"), "--config", str(cfg), "--check-config"],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and "--gain FILE" in r.stderr and "tools/flexarm gains" in r.stderr, r.stderr
    gain = tmp_path / "gain.json"
    ok(front_door("gains", "--config", str(cfg), "--out", str(gain)))
    r = subprocess.run([str(BUILD_DIR / "firmware" / "flexarm_firmware"), "--config", str(cfg), "--gain", str(gain),
                        "--check-config"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 0, r.stderr
    # The table of another design, or an edited one, is refused by the program itself.
    r = subprocess.run([str(BUILD_DIR / "plant_sil" / "flexarm_sim"), "--gain", str(gain), "--check-config"],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and "is the gain of AVSC design" in r.stderr, r.stderr
    t = json.loads(gain.read_text())
    t["gain_bits"] = t["gain_bits"].replace(t["gain_bits"][:16], struct.pack(">d", 1.0).hex(), 1)
    gain.write_text(json.dumps(t))
    r = subprocess.run([str(BUILD_DIR / "firmware" / "flexarm_firmware"), "--config", str(cfg), "--gain", str(gain),
                        "--check-config"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and "edited or damaged" in r.stderr, r.stderr


def test_model_mismatch_comparison_is_one_command(tmp_path: Path) -> None:
    configs = [REPO / "config" / "mismatch" / f"{n}.toml" for n in ("nominal", "ei-half", "payload-x2")]
    out = tmp_path / "cmp"
    r = ok(front_door("compare", "--transport", "inproc", "--duration", "3", "--out", str(out),
                      "--configs", *map(str, configs)))
    cmp = json.loads((out / "compare.json").read_text())
    assert list(cmp) == ["nominal", "ei-half", "payload-x2"], r.stdout
    assert cmp["nominal"]["configuration"]["avsc_gain"] == "compiled in"
    assert cmp["ei-half"]["configuration"]["avsc_gain"] == "gain table avsc_gain.json"
    # A payload twice as heavy in the model slows the tracking (measured: settles at 2.6 s, not 0.45 s).
    assert cmp["payload-x2"]["tracking"]["pos_rms_mm"] > 1.5 * cmp["nominal"]["tracking"]["pos_rms_mm"]
    assert (out / "report.md").is_file() and "ei-half" in r.stdout
