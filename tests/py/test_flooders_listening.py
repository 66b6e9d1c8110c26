"""The supervisor starts the processes once every flooder says it listens (supervise.py
start_flooders): a flooder that dies before it does is waited for no longer than its end, and
the run is told so in one warning line, not a hang. (A flooder that listens: every run of
test_floods.py, in its namespace.)"""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from flexarm_py.supervisor import supervise


def test_a_flooder_that_dies_before_listening_is_warned_of_and_not_waited_for(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    broken = {"channel": "can", "kind": "foreign", "rate_hz": 10.0, "at_s": 0.0, "duration_s": 0.1,
              "record": str(tmp_path / "flood_0.json"), "lcm_url": "udpm://239.255.76.67:7667?ttl=0",
              "can_group": "239.74.163.2", "can_port": 43113}  # no can_sync_id: it fails before listening
    t0 = time.monotonic()
    procs = supervise.start_flooders([broken])
    waited = time.monotonic() - t0
    supervise.stop_beside(procs)
    assert waited < supervise.FLOODERS_LISTENING_S, waited  # its end (EOF) ended the wait
    assert "a flooder did not say it listens" in capsys.readouterr().err
    assert procs[0].returncode != 0

