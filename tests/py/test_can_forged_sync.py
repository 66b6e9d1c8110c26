"""A forged SYNC on the run's bus (docs/can.md, "Plausibility"): a node in the run's network
namespace listens to the bus, then sends one SYNC with a valid E2E CRC, the next E2E counter of
the flight computer's SYNC stream and a tick 5000 ahead. Before the plausibility checks the nodes
stepped the plant through those ticks (payload error ~0.6 m, exit 0). Now, in real time and in
lockstep, the run meets its requirements (payload within 1 mm after 0.6 s, full duration, exit 0)
and the forged frame is counted where it arrived: as implausible by the nodes, as foreign by the
flight computer, and in metrics.json's `faults.detected`.

The forger is python-can (udp_multicast) with the E2E CRC of tools/flexarm_py/can/dbc.py; the
SYNC's id and data id come from the DBC.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from support.paths import REPO
from support.realtime import judged_when
from support.sil import SilRun, check_paper_bounds, needs_netns, run_beside

FORGER = r"""
import json, sys, time
import can
sys.path.insert(0, sys.argv[1])
from flexarm_py.can import dbc as can_dbc
db = can_dbc.load("fd")
sync = db.get_message_by_name("SYNC")
data_id = can_dbc.data_id(sync)
at_tick, ahead = int(sys.argv[2]), int(sys.argv[3])
bus = can.Bus(interface="udp_multicast", channel="239.74.163.2", receive_own_messages=False, fd=True)
print("ready", flush=True)
seen, out, deadline = 0, None, time.monotonic() + 90
while time.monotonic() < deadline:
    msg = bus.recv(timeout=3.0 if seen else 60.0)
    if msg is None:
        break
    if msg.arbitration_id != sync.frame_id or msg.is_extended_id or len(msg.data) != sync.length:
        continue
    seen += 1
    tick = db.decode_message(sync.frame_id, bytes(msg.data))["Tick"]
    if out is None and tick >= at_tick:
        counter = (msg.data[1] + 1) & 0x0F  # the next counter of the flight computer's SYNCs
        frame = bytearray(db.encode_message(sync.frame_id, {"Crc": 0, "Counter": 0, "Tick": tick + ahead}))
        frame = can_dbc.e2e_protect(data_id, frame, counter)
        bus.send(can.Message(arbitration_id=sync.frame_id, is_extended_id=False, data=bytes(frame), is_fd=msg.is_fd,
                             bitrate_switch=msg.bitrate_switch))
        out = {"after_tick": tick, "forged_tick": tick + ahead, "counter": counter, "data": bytes(frame).hex()}
bus.shutdown()
print(json.dumps({"syncs_seen": seen, "forged": out}), flush=True)
"""

AHEAD = 5000


@needs_netns
@pytest.mark.parametrize("clock, duration, at_tick", [("realtime", "3", 1000), ("lockstep", "5", 700)])
def test_a_forged_sync_from_the_future_changes_nothing_but_counters(tmp_path: Path, clock: str, duration: str,
                                                                     at_tick: int) -> None:
    def make(run_dir: Path) -> tuple[SilRun, dict[str, Any]]:
        run, out = run_beside("forge", FORGER, [str(REPO / "tools"), str(at_tick), str(AHEAD)], run_dir,
                              "--transport", "can", "--clock", clock, "--duration", duration)
        return run, json.loads(out.strip().splitlines()[-1])

    def check(got: tuple[SilRun, dict[str, Any]]) -> None:
        run, forger = got
        checks(run, forger, clock, duration)

    judged_when(clock, check, make, tmp_path, "can")


def checks(run: SilRun, forger: dict[str, Any], clock: str, duration: str) -> None:
    assert forger["forged"] is not None, forger  # it saw the run and sent its SYNC
    m = run.metrics
    fw = json.loads((run.dir / "firmware_stats.json").read_text())
    pl = json.loads((run.dir / "plant_stats.json").read_text())
    print(f"{clock}: forged {forger['forged']}; plant implausible {pl['implausible_syncs']}, "
          f"FC foreign {fw['foreign_syncs']}; tracking {m['tracking']}")
    # The run is the scenario's, whole: every tick stepped, the payload tracked.
    assert m["ticks"] == int(float(duration) * 1000) and pl["steps"] == m["ticks"], (m["ticks"], pl["steps"])
    assert m["tracking"]["pos_max_after_0p6s_mm"] < 1.0, m["tracking"]
    if clock == "lockstep":
        check_paper_bounds(m)  # deterministic: every bound of the paper scenario
        assert pl["syncs"] == m["ticks"] and pl["skipped_sync_ticks"] == 0, pl
    # The forged frame, counted where it arrived, and in the log (a received frame).
    # A loaded machine may make the flight computer send a SYNC again (lockstep, kSyncResendNs);
    # each copy is a duplicate at the nodes, never implausible.
    assert pl["implausible_syncs"] == 1 and pl["duplicate_syncs"] == fw["syncs_resent"], (pl, fw)
    assert fw["foreign_syncs"] == 1, fw
    # Its counter was never taken: the genuine SYNC with that counter was not refused as repeated
    # (in lockstep, where no frame is lost, no counter gap either).
    assert pl["e2e"]["repeated"] == 0, pl["e2e"]
    if clock == "lockstep":
        assert pl["e2e"]["skipped"] == 0, pl["e2e"]
    det = m["faults"]["detected"]
    assert det["implausible_syncs"] == 1 and det["foreign_syncs"] == 1, det
    assert m["transport"]["actuators"]["implausible_syncs"] == 1, m["transport"]
    assert m["transport"]["firmware"]["foreign_syncs"] == 1, m["transport"]
