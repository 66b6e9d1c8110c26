"""A clean run reports no fault (issue: every clean CAN run reported "Injected: frame_passed"):
a lockstep run of each transport with no [faults] has every injected and every detected count 0
in metrics.json, and its report says "Injected: none." and "Detected: none.". Real time is not
asserted for detections: a late frame on 2 shared cores is a genuine detection there.

The metrics side refuses a CAN fault-injector counter it does not know, so a renamed key is an
error rather than a silent fault (or a silent 0)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from flexarm_py.analysis.metrics import _add_can_frame_faults
from support.sil import front_door, needs_netns


@needs_netns
@pytest.mark.parametrize("transport", ["lcm", "can"])
def test_a_clean_lockstep_run_injects_and_detects_nothing(tmp_path: Path, transport: str) -> None:
    out = tmp_path / "run"
    r = front_door("run", "--out", str(out), "--transport", transport, "--clock", "lockstep", "--duration", "1")
    assert r.rc == 0, r.stderr[-3000:]
    faults = json.loads((out / "metrics.json").read_text())["faults"]
    assert faults["detected"], faults  # the counters are there (LCM's injected ones only when not 0)
    assert {k: v for k, v in faults["injected"].items() if v} == {}, faults["injected"]
    assert {k: v for k, v in faults["detected"].items() if v} == {}, faults["detected"]
    if transport == "can":  # the frames that passed the injector untouched are no fault
        assert "frame_passed" not in faults["injected"] and faults["injected"]["frame_dropped"] == 0
    text = (out / "report.md").read_text()
    assert "Injected: none." in text and "Detected: none." in text, text


def test_an_unknown_can_fault_counter_is_an_error_not_a_fault() -> None:
    counts = {k: 0 for k in ("passed", "exempt", "dropped", "corrupted", "delayed", "duplicated", "outage",
                             "tx_errors", "bus_off_frames", "bus_off_events", "bus_off_ticks", "bus_off_recoveries",
                             "tec_max")}
    injected: dict[str, int] = {}
    _add_can_frame_faults({**counts, "passed": 14161, "dropped": 2}, injected)
    assert injected["frame_dropped"] == 2 and "frame_passed" not in injected
    with pytest.raises(ValueError, match="frame_lost"):
        _add_can_frame_faults({**counts, "frame_lost": 1}, injected)
    with pytest.raises(KeyError):
        _add_can_frame_faults({k: v for k, v in counts.items() if k != "dropped"}, injected)
