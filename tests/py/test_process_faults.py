"""Process faults ([[faults.process]], docs/sil.md "Process faults"): a process stalls
(SIGSTOP at the tick boundary of at_s, continued by the supervisor after duration_s of wall
time) or is killed (SIGKILL at that boundary), through `tools/flexarm run`:

- a stalled firmware in real time (LCM and CAN): the plant's actuators hold its last command
  hold_ticks, then apply the safe state (the payload stays grasped); when the firmware is back
  they leave it; a stall longer than the peer timeout ends the run with exit 3 naming it;
- a stalled firmware or plant in lockstep (LCM and CAN): the peer waits, and the run is
  bit-identical with the run without the stall (log_digest); longer than the peer timeout:
  exit 3 naming the stalled peer;
- a stalled plant in real time (LCM): the firmware's mode manager holds, goes safe, recovers;
- a killed firmware or plant (LCM and CAN): the survivor stops by itself with exit 3 and a
  message naming the lost peer, within the peer timeout and a margin; status.json says why and
  the log reads up to the kill.

Every injection is confirmed by a count (the stalled process's stats, the supervisor's record)
and every outcome is bounded in ticks, not in tight wall-clock numbers (2 shared cores).
"""

from __future__ import annotations

import struct
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from support.paths import BUILD_DIR
from support.process_faults import (AT_S, AT_TICK, GRASP_MIN_N, MODE_HOLD, MODE_NORMAL, MODE_RECOVERING, MODE_SAFE,
                                    RATE_HZ, SAFE_MARGIN_TICKS, SOURCE_FIRMWARE, SOURCE_PLANT, Run, completed, run)
from support.realtime import judged
from support.sil import needs_netns

from flexarm_py import exit_codes  # noqa: E402
from flexarm_py.logs.lcmlog import read_log  # noqa: E402

HOLD_TICKS = 10     # [safety] hold_ticks of the paper configuration
STALL_S = 0.3       # shorter than the default peer timeout (2 s)
PEER_TIMEOUT_S = 0.5  # the runs that end on a lost peer
CAUSE_MISSING_DATA = 2  # mode_event_t CAUSE_MISSING_DATA



def fault_config(path: Path, target: str, kind: str, duration_s: float = STALL_S) -> Path:
    text = f'[[faults.process]]\ntarget = "{target}"\nkind = "{kind}"\nat_s = {AT_S}\n'
    if kind == "stall":
        text += f"duration_s = {duration_s}\n"
    path.write_text(text)
    return path



def mode_events(log: Any, source: int) -> list[tuple[int, int, int]]:
    """(tick, from, to) of the mode changes of the firmware or the plant's actuators."""
    ev = log.channels.get("FLEXARM_MODE")
    if ev is None:
        return []
    return [(int(t), int(f), int(to)) for t, s, f, to in zip(ev["tick"], ev["source"], ev["from_mode"], ev["to_mode"])
            if int(s) == source]


def stall_seen(r: Run, target: str) -> dict[str, Any]:
    """The supervisor's record of the stall: it saw the process stopped and continued it."""
    seen = r.json("supervisor.json")["process_faults"]
    assert [(f["target"], f["kind"]) for f in seen] == [(target, "stall")], seen
    return dict(seen[0])


# --- a stalled firmware in real time: the actuators hold, go safe, recover --------------------

@needs_netns
@pytest.mark.parametrize("transport", ["lcm", "can"])
def test_a_stalled_firmware_in_real_time_leaves_the_actuators_safe_then_normal(tmp_path: Path, transport: str) -> None:
    def make(out: Path) -> Run:
        return run(out, "--transport", transport, "--clock", "realtime", "--duration", "2.5",
                   config=fault_config(tmp_path / "f.toml", "firmware", "stall"))

    def check(r: Run) -> None:
        m = completed(r)
        assert stall_seen(r, "firmware")["continued_after_s"] >= STALL_S
        assert r.json("firmware_stats.json")["process_faults"]["stalls"] == 1
        assert m["faults"]["injected"]["stall_firmware"] == 1, m["faults"]
        plant = m["modes"]["plant"]
        assert plant["safe_entries"] >= 1 and plant["recoveries"] >= 1, plant
        log = read_log(r.dir / "run.lcmlog", BUILD_DIR)
        ev = mode_events(log, SOURCE_PLANT)
        safe = [t for t, _, to in ev if to == MODE_SAFE and t >= AT_TICK - HOLD_TICKS]
        assert safe, ev
        # Safe within hold_ticks (and the margin of a late last command) of the stall's start.
        assert AT_TICK < safe[0] <= AT_TICK + HOLD_TICKS + SAFE_MARGIN_TICKS, (safe[0], ev)
        # Back to normal, directly or through hold (the firmware's first command after the stall may be late).
        back = [t for t, _, to in ev if to == MODE_NORMAL and t > safe[0]]
        assert back and back[0] >= AT_TICK + STALL_S * RATE_HZ * 0.9, (back, ev)  # left safe when the firmware was back
        fc = log.channels["FLEXARM_TRUTH"]["contact_force_N"]
        assert fc[AT_TICK:].min() > GRASP_MIN_N, "the payload was released"
        print(f"{transport}: plant safe at tick {safe[0]} (stall at {AT_TICK}), normal again at {back[0]}; "
              f"plant hold {plant['hold_ticks']} safe {plant['safe_ticks']} entries {plant['safe_entries']}; "
              f"min grasp {fc[AT_TICK:].min():.2f} N")

    judged(check, make, tmp_path, transport)


@needs_netns
@pytest.mark.parametrize("transport, named", [("lcm", "firmware lost"), ("can", "flight computer lost")])
def test_a_firmware_stall_past_the_peer_timeout_ends_the_run_naming_the_firmware(tmp_path: Path, transport: str,
                                                                                 named: str) -> None:
    r = run(tmp_path / "run", "--transport", transport, "--clock", "realtime", "--duration", "3",
            "--peer-timeout", str(PEER_TIMEOUT_S),
            config=fault_config(tmp_path / "f.toml", "firmware", "stall", duration_s=3.0))
    assert r.proc.rc == exit_codes.PEER_LOST, r.proc.stderr[-3000:]
    assert named in r.proc.stderr, r.proc.stderr[-3000:]
    st = r.json("status.json")
    assert st["status"] == "failed" and st["exit_code"] == exit_codes.PEER_LOST, st
    assert "the plant exited with code 3" in st["reason"] and "firmware was stalled" in st["reason"], st
    pl = r.json("plant_stats.json")
    assert pl["exit_code"] == exit_codes.PEER_LOST and named in pl["exit_reason"], pl
    # The actuators went safe before the plant gave up (CAN: no SYNC, no tick: nothing to apply);
    # a late command before the stall may have sent them safe and back once already (real time).
    if transport == "lcm":
        assert pl["safe_entries"] >= 1 and pl["safe_ticks"] > 0, pl
        assert pl["safe_ticks"] >= PEER_TIMEOUT_S * RATE_HZ * 0.5, pl  # safe through the stall, to the end


# --- lockstep: the peer waits; a short stall changes no bit ------------------------------------

@pytest.fixture(scope="module")
def baseline(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    """The log digests of fault-free lockstep runs, per transport."""
    out = tmp_path_factory.mktemp("base")
    return {t: completed(run(out / t, "--transport", t, "--duration", "2.5"))["log_digest"] for t in ("lcm", "can")}


@needs_netns
@pytest.mark.parametrize("transport", ["lcm", "can"])
@pytest.mark.parametrize("target", ["firmware", "plant"])
def test_a_short_stall_in_lockstep_changes_no_bit(tmp_path: Path, baseline: dict[str, str], transport: str,
                                                  target: str) -> None:
    r = run(tmp_path / "run", "--transport", transport, "--duration", "2.5",
            config=fault_config(tmp_path / "f.toml", target, "stall"))
    m = completed(r)
    assert stall_seen(r, target)["continued_after_s"] >= STALL_S
    stats = r.json(f"{target}_stats.json")["process_faults"]
    assert stats["stalls"] == 1 and stats["last_stall_tick"] == AT_TICK and stats["stalled_s"] >= STALL_S, stats
    assert m["faults"]["injected"] == {**m["faults"]["injected"], f"stall_{target}": 1}
    assert m["log_digest"] == baseline[transport]  # the peer waited: the same samples and commands
    assert m["modes"]["plant"]["safe_entries"] == 0 and m["modes"]["firmware"]["safe_entries"] == 0, m["modes"]


@needs_netns
@pytest.mark.parametrize("transport", ["lcm", "can"])
@pytest.mark.parametrize("target, survivor, named", [("firmware", "plant", {"lcm": "firmware lost", "can": "flight computer lost"}),
                                                     ("plant", "firmware", {"lcm": "plant", "can": "plant"})])
def test_a_long_stall_in_lockstep_ends_the_run_naming_the_stalled_peer(tmp_path: Path, transport: str, target: str,
                                                                        survivor: str, named: dict[str, str]) -> None:
    r = run(tmp_path / "run", "--transport", transport, "--duration", "3", "--peer-timeout", str(PEER_TIMEOUT_S),
            config=fault_config(tmp_path / "f.toml", target, "stall", duration_s=3.0))
    assert r.proc.rc == exit_codes.PEER_LOST, r.proc.stderr[-3000:]
    assert f"flexarm {survivor}: error" in r.proc.stderr and named[transport] in r.proc.stderr, r.proc.stderr[-3000:]
    st = r.json("status.json")
    assert st["exit_code"] == exit_codes.PEER_LOST and f"the {survivor} exited with code 3" in st["reason"], st
    assert f"{target} was stalled" in st["reason"], st


# --- a stalled plant in real time: the flight software holds, goes safe, recovers -------------

@needs_netns
def test_a_stalled_plant_in_real_time_takes_the_firmware_to_safe_and_back(tmp_path: Path) -> None:
    def make(out: Path) -> Run:
        return run(out, "--clock", "realtime", "--duration", "2.5",
                   config=fault_config(tmp_path / "f.toml", "plant", "stall"))

    def check(r: Run) -> None:
        m = completed(r)
        assert stall_seen(r, "plant")["continued_after_s"] >= STALL_S
        assert m["faults"]["injected"]["stall_plant"] == 1, m["faults"]
        fw = m["modes"]["firmware"]
        # No data for the stall: hold_ticks on the last good sample, then safe until the plant is back.
        assert fw["safe_entries"] >= 1 and fw["recoveries"] >= 1, fw
        assert fw["stale_data_ticks"] >= STALL_S * RATE_HZ * 0.8, fw
        log = read_log(r.dir / "run.lcmlog", BUILD_DIR)
        ev = log.channels["FLEXARM_MODE"]
        changes = [(int(to), int(c)) for s, to, c in zip(ev["source"], ev["to_mode"], ev["cause"]) if int(s) == SOURCE_FIRMWARE]
        order = [to for to, _ in changes]
        i = order.index(MODE_SAFE)
        assert order[i - 1: i + 2] == [MODE_HOLD, MODE_SAFE, MODE_RECOVERING], order
        # Then normal. On the way only a sample missing in the recovery (a late one: 2 shared cores)
        # may send it back to safe, from where it recovers again.
        j = order.index(MODE_NORMAL, i)
        assert all(to == MODE_RECOVERING or (to == MODE_SAFE and cause == CAUSE_MISSING_DATA)
                   for to, cause in changes[i + 1:j]), changes[i - 1:j + 1]
        assert m["tracking"]["pos_max_mm"] < 1.0, m["tracking"]  # over [2 s, T]: tracking is back
        print(f"firmware hold {fw['hold_ticks']} safe {fw['safe_ticks']} recovering {fw['recovering_ticks']}; "
              f"modes {order}")

    judged(check, make, tmp_path, "lcm")


# --- a killed process: the survivor stops by itself, naming it --------------------------------

def complete_events(path: Path) -> tuple[int, int]:
    """(complete events, bytes after the last one) of an lcm-logger file (a crash may tear the tail)."""
    raw = path.read_bytes()
    off = n = 0
    while off + 28 <= len(raw):
        magic, _num, _ts, clen, dlen = struct.unpack(">IqqII", raw[off:off + 28])
        assert magic == 0xEDA1DA01, f"{path}: bad event magic at byte {off}"
        if off + 28 + clen + dlen > len(raw):
            break
        off += 28 + clen + dlen
        n += 1
    return n, len(raw) - off


@needs_netns
@pytest.mark.parametrize("transport", ["lcm", "can"])
@pytest.mark.parametrize("victim, survivor, named", [("firmware", "plant", {"lcm": "firmware lost", "can": "flight computer lost"}),
                                                     ("plant", "firmware", {"lcm": "plant", "can": "plant"})])
def test_a_killed_process_is_named_by_the_survivor_which_stops_with_exit_3(
        tmp_path: Path, transport: str, victim: str, survivor: str, named: dict[str, str]) -> None:
    r = run(tmp_path / "run", "--transport", transport, "--duration", "3", "--peer-timeout", str(PEER_TIMEOUT_S),
            config=fault_config(tmp_path / "f.toml", victim, "kill"))
    assert r.proc.rc == exit_codes.PEER_LOST, r.proc.stderr[-3000:]
    err = r.proc.stderr
    assert f"flexarm {victim}: fault: kill at tick {AT_TICK}" in err, err[-3000:]
    assert f"flexarm {survivor}: error" in err and named[transport] in err, err[-3000:]
    st = r.json("status.json")
    assert st["status"] == "failed" and st["exit_code"] == exit_codes.PEER_LOST, st
    assert f"injected kill of the {victim}" in st["reason"], st
    assert st["exit_codes"] == {victim: -9, survivor: exit_codes.PEER_LOST}, st
    seen = st["process_faults"]
    assert [(f["target"], f["kind"]) for f in seen] == [(victim, "kill")], seen
    detect_s = seen[0]["survivor_ended_wall_s"] - seen[0]["died_wall_s"]
    assert 0 < detect_s < PEER_TIMEOUT_S + 1.5, seen  # the peer timeout and a margin
    assert not (r.dir / f"{victim}_stats.json").exists()  # killed: no cleanup
    assert r.json(f"{survivor}_stats.json")  # the survivor's stats are whole
    # The log reads up to the kill: the plant's closed log whole, a killed plant's to its last
    # flush (every 100 ticks), a torn tail at most.
    events, tail = complete_events(r.dir / "run.lcmlog")
    assert events > 1000, events
    if victim == "firmware":
        assert tail == 0
        log = read_log(r.dir / "run.lcmlog", BUILD_DIR)
        assert log.channels["FLEXARM_TRUTH"]["tick"].max() >= AT_TICK - 1
    print(f"{transport}: {victim} killed at tick {AT_TICK}; the {survivor} stopped {detect_s:.2f} s later "
          f"(peer timeout {PEER_TIMEOUT_S} s); {events} complete events, {tail} torn bytes")
