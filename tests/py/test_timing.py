"""Real-time executive under overload (issue: timing and determinism): injected extra
computation is detected and counted as deadline misses and cycle slips, the rate group
does not drift (absolute deadlines), the overrun shows in telemetry, and control holds.
The injected overruns are 2.5 ms, far above the machine's usual jitter; a minute in which the
machine itself cannot hold 1 kHz is told apart (tests/py/support/realtime.py)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from support.paths import REPO
from support.realtime import judged
FLEXARM = REPO / "tools" / "flexarm"
INJECT_US, EVERY = 2500, 200
DURATION_S = 3.0


def _netns_ok() -> bool:
    return subprocess.run(["unshare", "-n", "true"], capture_output=True).returncode == 0


pytestmark = pytest.mark.skipif(not _netns_ok(), reason="cannot create a private network namespace (unshare -n)")


def overload_run(out: Path) -> Path:
    r = subprocess.run([sys.executable, str(FLEXARM), "run", "--clock", "realtime", "--duration", str(DURATION_S),
                        "--inject-load", f"{INJECT_US}:{EVERY}", "--out", str(out), "--no-report"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-3000:]
    return out


@pytest.fixture(scope="module")
def overload(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return overload_run(tmp_path_factory.mktemp("overload"))


def test_overruns_are_detected_and_counted(overload: Path, tmp_path: Path) -> None:
    def check(out: Path) -> None:
        fw = json.loads((out / "firmware_stats.json").read_text())
        injected = fw["cycles"] // EVERY
        assert injected >= 10
        # Every injected overload ends its cycle after the next deadline...
        assert fw["deadline_misses"] >= injected
        # ...and a 2.5 ms overrun at 1 kHz skips at least 2 deadlines (policy: skip, not catch up).
        assert fw["cycle_slips"] >= 2 * injected
        assert fw["max_exec_us"] >= INJECT_US
        assert fw["histogram"]["exec_us_p999"] >= INJECT_US  # the fixed-buffer histogram saw them

    judged(check, overload_run, tmp_path, "lcm", first=overload)


def test_rate_group_does_not_drift(overload: Path, tmp_path: Path) -> None:
    def check(out: Path) -> None:
        fw = json.loads((out / "firmware_stats.json").read_text())
        ticks = int(DURATION_S * 1000)
        # Cycles run + deadlines skipped + cycles that found no new sample = elapsed periods.
        periods = fw["cycles"] + fw["cycle_slips"] + fw["cycles_without_sample"]
        assert abs(periods - ticks) <= 0.01 * ticks, fw

    judged(check, overload_run, tmp_path, "lcm", first=overload)


def test_overrun_reported_in_telemetry_and_control_holds(overload: Path, tmp_path: Path) -> None:
    def check(out: Path) -> None:
        m = json.loads((out / "metrics.json").read_text())
        assert m["timing"]["exec_us_max"] >= INJECT_US
        assert m["timing"]["cycle_slips"] >= 2 * 10
        assert m["tracking"]["pos_max_after_0p6s_mm"] < 1.0
        assert m["grasp"]["fg_min_after_1s_N"] > 9.8 and m["grasp"]["fg_max_after_1s_N"] < 10.2
        assert m["configuration"]["clock"] == "realtime"

    judged(check, overload_run, tmp_path, "lcm", first=overload)
