"""Pass/fail runs (flexarm_py/analysis/requirements.py) and the configuration a run resolves before it
starts (flexarm_py/runs/config.py): --requirements, [requirements], --set, exit code 8 on FAIL,
and every refusal before any process or run directory exists."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from support.paths import FRONT_DOOR, REPO
PAPER_REQ = REPO / "config" / "requirements" / "paper.toml"

from flexarm_py import exit_codes  # noqa: E402
from flexarm_py.errors import FlexarmError  # noqa: E402
from flexarm_py.analysis.requirements import parse_requirements  # noqa: E402


def front_door(*args: str, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, str(FRONT_DOOR), *args], capture_output=True, text=True, timeout=timeout)


def metrics(d: Path) -> dict[str, Any]:
    m: dict[str, Any] = json.loads((d / "metrics.json").read_text())
    return m


def test_a_passing_run_says_pass_and_exits_0(tmp_path: Path) -> None:
    out = tmp_path / "pass"
    r = front_door("sim", "--duration", "3", "--out", str(out), "--requirements", str(PAPER_REQ))
    assert r.returncode == 0, r.stderr
    req = metrics(out)["requirements"]
    assert req["passed"] is True and req["failed"] == [] and req["checked"] == 6
    res = req["results"]
    assert res["settle_1mm"]["verdict"] == "PASS" and 0.3 < res["settle_1mm"]["value"] < 1.0
    lo, hi = res["grasp_band"]["value"]
    assert 9.5 <= lo <= hi <= 10.5
    # In process the flight cycle runs (its modes are checked), but there is no deadline.
    assert res["no_safe_state"]["verdict"] == "PASS" and res["no_safe_state"]["value"] == 0
    assert res["no_deadline_miss"]["verdict"] == "n/a"
    assert "requirements: PASS (6 checked)" in r.stdout
    assert "PASS  settle_1mm" in r.stdout


def test_a_failing_run_says_fail_names_each_and_exits_8(tmp_path: Path) -> None:
    out = tmp_path / "fail"
    r = front_door("sim", "--duration", "3", "--out", str(out), "--requirements", str(PAPER_REQ),
                   "--config", str(REPO / "config" / "mismatch" / "payload-x2.toml"))
    assert r.returncode == exit_codes.REQUIREMENTS_FAIL == 8, r.stderr
    req = metrics(out)["requirements"]
    assert req["passed"] is False and {"settle_1mm", "pos_after_1s"} <= set(req["failed"])
    assert "requirements: FAIL (" in r.stdout and "FAIL  settle_1mm" in r.stdout
    assert json.loads((out / "status.json").read_text())["status"] == "complete"  # it ran; it failed its bounds


def test_a_sil_run_checks_every_requirement_and_reports_them(tmp_path: Path) -> None:
    out = tmp_path / "sil"
    r = front_door("run", "--duration", "3", "--out", str(out), "--requirements", str(PAPER_REQ))
    assert r.returncode == 0, r.stderr
    req = metrics(out)["requirements"]
    assert req["checked"] == 7 and req["passed"] is True, req
    assert req["results"]["no_safe_state"]["value"] == 0
    report = (out / "report.md").read_text()
    assert "## Requirements" in report and "Verdict: **PASS**, 7 checked." in report
    assert "| PASS | no_deadline_miss | timing.deadline_misses | 0 | <= 0 |" in report


def test_a_degraded_run_fails_its_requirements_and_says_it_was_degraded(tmp_path: Path) -> None:
    faults = tmp_path / "f.toml"
    faults.write_text('[[faults.sensor]]\nchannel = "joint_angle[1]"\nkind = "nan"\nstart_s = 1.0\nduration_s = 0.1\n')
    req = tmp_path / "r.toml"
    req.write_text('[requirements]\nsettle = { metric = "tracking.t_settle_1mm_s", max = 1.0 }\n'
                   'no_safe = { metric = "modes.firmware.safe_ticks", max = 0 }\n')
    out = tmp_path / "run"
    r = front_door("run", "--duration", "3", "--out", str(out), "--no-report", "--faults", str(faults),
                   "--requirements", str(req))
    assert r.returncode == 8, r.stderr
    res = metrics(out)["requirements"]["results"]
    assert res["no_safe"]["verdict"] == "FAIL" and res["no_safe"]["value"] > 0
    assert res["settle"]["verdict"] == "FAIL"  # it settled again only after the fault, past 1 s
    assert "degraded: " in r.stdout and "ticks in the safe state" in r.stdout, r.stdout


def test_without_requirements_a_run_is_neither_pass_nor_fail(tmp_path: Path) -> None:
    out = tmp_path / "none"
    r = front_door("sim", "--duration", "3", "--out", str(out))
    assert r.returncode == 0 and metrics(out)["requirements"] is None
    assert "requirements: none given" in r.stdout


BAD_REQUIREMENTS = [
    ('x = 1', "requirements.x: expected an inline table"),
    ('x = { metric = "tracking.pos_rms_mm" }', "requirements.x: give min, max or both"),
    ('x = { metric = "tracking.pos_rms_mm", maxi = 1 }', "requirements.x.maxi: unknown key; did you mean 'max'?"),
    ('x = { metric = "pos_err", max = 1 }', "did you mean 'pos_err_mm'?"),
    ('x = { metric = "trackng.pos_rms_mm", max = 1 }', "is neither a series"),
    ('x = { max = 1 }', "requirements.x.metric: expected a metric name"),
    ('x = { metric = "pos_err_mm", min = 2, max = 1 }', "requirements.x: min 2 > max 1"),
    ('x = { metric = "pos_err_mm", max = "1" }', "requirements.x.max: expected a finite number"),
    ('x = { metric = "pos_err_mm", max = nan }', "requirements.x.max: expected a finite number"),
    ('x = { metric = "tracking.pos_rms_mm", after_s = 1, max = 1 }', "after_s and stat apply to the series"),
    ('x = { metric = "eta1_mm", stat = "median", max = 1 }', "requirements.x.stat: 'median' is not one of"),
    ('x = { metric = "eta1_mm", after_s = -1, max = 1 }', "requirements.x.after_s: must be >= 0"),
]


@pytest.mark.parametrize("text,why", BAD_REQUIREMENTS)
def test_a_bad_requirement_is_refused_naming_it(text: str, why: str) -> None:
    import tomllib
    with pytest.raises(FlexarmError) as e:
        parse_requirements(tomllib.loads(text))
    assert why in str(e.value), str(e.value)


BAD_RUNS = [
    (["--requirements", "REQ:[requirements]\nx = { metric = \"pos_err_mm\" }\n"], "requirements.x: give min, max"),
    (["--requirements", "REQ:[plant]\nsubsteps = 2\n"], "only [requirements] belong there"),
    (["--requirements", "REQ:[requirements\n"], "not valid TOML"),
    (["--config", "REQ:[scenario]\nrate_hz = 1000.0\n[scenario\n"], "(at line 3, column"),
    (["--set", "plant.modal_dampin_ratio=0.004"], "did you mean 'modal_damping_ratio'?"),
    (["--set", "plant.modal_damping_ratio=[1, 2]"], "plant.modal_damping_ratio"),
    (["--set", "plant.modal_damping_ratio"], "expected KEY=VALUE"),
    (["--set", "plant..x=1"], "is not a dotted key"),
    (["--set", "plant.arm=1"], "plant.arm: expected a table"),
    (["--set", "plant.modal_damping_ratio=0.1", "--set", "plant.modal_damping_ratio.x=1"], "is a value, not a table"),
    (["--set", "plant.modal_damping_ratio.x=1", "--set", "plant.modal_damping_ratio=0.1"], "is a table; set one"),
    (["--set", "controller.lqr.R_diag=[1.5]"], "controller.lqr.R_diag: expected an array of 2 numbers"),
    (["--set", "controller.law=pid"], "controller.law: 'pid' is not one of"),
    (["--set", "scenario.rate_hz={ a = 1 }"], "scenario.rate_hz"),
]


@pytest.mark.parametrize("command", ["sim", "run"])
@pytest.mark.parametrize("args,why", BAD_RUNS)
def test_a_bad_configuration_is_refused_before_any_process_or_run_directory(
        tmp_path: Path, command: str, args: list[str], why: str) -> None:
    argv = []
    for a in args:
        if a.startswith("REQ:"):
            f = tmp_path / f"file{len(argv)}.toml"
            f.write_text(a[4:])
            a = str(f)
        argv.append(a)
    out = tmp_path / "out"
    r = front_door(command, "--duration", "3", "--out", str(out), *argv, timeout=120)
    assert r.returncode == exit_codes.BAD_CONFIGURATION, r.stderr
    assert why in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert not out.exists(), "a refused configuration leaves no run directory"
