"""Restart ([[faults.process]] kind = "restart", docs/sil.md "Restart"): a process kills itself
at the tick boundary of at_s and the supervisor starts the same command line again after
duration_s (with --restarted; the plant into its own log, run.restart1.lcmlog), through
`tools/flexarm run`:

- over LCM, real time and lockstep, [safety] on_peer_restart = "resync": the run completes; the
  survivor counts the restart (peer_restarts); a restarted plant sends tick 0 again and the
  firmware goes safe with cause peer_restart, then recovers; a restarted firmware's commands are
  taken as they come (real time: the actuators held, then safe while it was down); the payload
  stays grasped;
- over LCM, "stop": the survivor stops with exit 3 and a message naming the restart;
  status.json is failed with that reason;
- over CAN, real time and lockstep: "resync" works as over LCM: a restarted flight computer gets
  the running nodes' heartbeats and START of the tick to go on from (lockstep: the next one, no tick
  without a command); a restarted plant finds the flight computer, STARTs tick 0, and the flight
  computer's ticks count again from 0 (safe with cause peer_restart, then recovered); "stop": the
  survivor detects the restarted peer (the nodes' boot-up heartbeat, the flight computer's
  pre-operational one) and stops with exit 3 naming it.

Counts and ticks are asserted, wall-clock numbers only loosely (2 shared cores).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from support.paths import BUILD_DIR
from support.process_faults import (AT_TICK, GRASP_MIN_N, MODE_NORMAL, MODE_RECOVERING, MODE_SAFE, SAFE_MARGIN_TICKS,
                                    SOURCE_FIRMWARE, SOURCE_PLANT, Run, completed, run)
from support.realtime import judged_when
from support.sil import needs_netns
from flexarm_py import exit_codes
from flexarm_py.logs.lcmlog import read_log

DOWN_S = 0.3
CAUSE_PEER_RESTART = 7  # mode_event_t CAUSE_PEER_RESTART


def restart_config(path: Path, target: str, policy: str) -> Path:
    path.write_text(f'[safety]\non_peer_restart = "{policy}"\n\n'
                    f'[[faults.process]]\ntarget = "{target}"\nkind = "restart"\nat_s = 1.0\nduration_s = {DOWN_S}\n')
    return path


def restart_seen(r: Run, target: str) -> dict[str, object]:
    """The supervisor's record: the restart's kill, and the process started again after the downtime."""
    seen = r.json("supervisor.json")["process_faults"]
    assert [(f["target"], f["kind"]) for f in seen] == [(target, "restart")], seen
    f = dict(seen[0])
    assert float(f["down_s"]) >= DOWN_S and float(f["started_wall_s"]) > float(f["died_wall_s"]), f
    assert r.json("status.json")["process_faults"] == seen
    return f


def events(log: object, source: int) -> list[tuple[int, int, int, int]]:
    ev = log.channels.get("FLEXARM_MODE")  # type: ignore[attr-defined]
    if ev is None:
        return []
    return [(int(t), int(f), int(to), int(c)) for t, s, f, to, c in
            zip(ev["tick"], ev["source"], ev["from_mode"], ev["to_mode"], ev["cause"]) if int(s) == source]


def restarted_plant_seen(r: Run, fw: dict[str, Any], clock: str) -> list[tuple[int, int, int, int]]:
    """The firmware's side of a plant restart, either transport: the first plant's log kept to its
    last flush before the kill, the new one a whole run; the firmware safe from the new tick 0
    (real time: from the first sample it got, tick 0's may be late), then recovered. Its events."""
    first = read_log(r.dir / "run.lcmlog", BUILD_DIR)
    assert 900 <= int(first.channels["FLEXARM_SAMPLE"]["tick"].max()) < AT_TICK
    ev = events(read_log(r.dir / "run.restart1.lcmlog", BUILD_DIR), SOURCE_FIRMWARE)
    restart = [(t, f, to) for t, f, to, c in ev if c == CAUSE_PEER_RESTART]
    assert restart and restart[0][0] <= (0 if clock == "lockstep" else SAFE_MARGIN_TICKS), ev
    assert restart[0][2] == MODE_SAFE, ev
    assert any(to == MODE_NORMAL for t, _, to, _ in ev if t >= restart[0][0]), ev
    assert fw["safety"]["recoveries"] >= 1, fw["safety"]
    return ev


@needs_netns
@pytest.mark.parametrize("clock", ["realtime", "lockstep"])
def test_a_restarted_firmware_is_resynchronized_over_lcm(tmp_path: Path, clock: str) -> None:
    def make(out: Path) -> Run:
        return run(out, "--clock", clock, "--duration", "3",
                   config=restart_config(tmp_path / "f.toml", "firmware", "resync"))

    def check(r: Run) -> None:
        m = completed(r)
        restart_seen(r, "firmware")
        pl, fw = r.json("plant_stats.json"), r.json("firmware_stats.json")
        assert pl["peer_restarts"] == 1, pl
        assert fw["process_faults"]["restarts"] == 1 and fw["last_tick"] == 2999, fw  # the new firmware ran to the end
        assert m["faults"]["injected"]["restart_firmware"] == 1, m["faults"]
        assert m["grasp"]["fg_min_after_1s_N"] > GRASP_MIN_N, m["grasp"]
        ev = events(read_log(r.dir / "run.lcmlog", BUILD_DIR), SOURCE_PLANT)
        if clock == "lockstep":
            assert pl["samples_resent"] == 1, pl  # the sample the new firmware started from
            assert pl["safe_ticks"] == 0, pl     # the plant waited: no tick ran without a command
        else:
            safe = [t for t, _, to, _ in ev if to == MODE_SAFE and t > AT_TICK]
            assert safe and safe[0] <= AT_TICK + 10 + 25, ev  # hold_ticks, then safe while the firmware was down
            # Normal again once the new firmware's commands come; a late first one may be held on the way.
            back = [t for t, _, to, _ in ev if to == MODE_NORMAL and t > safe[0]]
            assert back and back[0] >= AT_TICK + DOWN_S * 1000 * 0.9, ev  # normal with the new firmware's commands
            print(f"plant safe at tick {safe[0]}, normal at {back[0]}")
        print(f"{clock}: plant peer_restarts {pl['peer_restarts']}, safe {pl['safe_ticks']}; "
              f"min grasp after 1 s {m['grasp']['fg_min_after_1s_N']:.2f} N")

    judged_when(clock, check, make, tmp_path, "lcm")


@needs_netns
@pytest.mark.parametrize("clock", ["realtime", "lockstep"])
def test_a_restarted_plant_is_resynchronized_over_lcm(tmp_path: Path, clock: str) -> None:
    def make(out: Path) -> Run:
        return run(out, "--clock", clock, "--duration", "2.5",
                   config=restart_config(tmp_path / "f.toml", "plant", "resync"))

    def check(r: Run) -> None:
        m = completed(r)
        assert restart_seen(r, "plant")["log"] == "run.restart1.lcmlog"
        fw, pl = r.json("firmware_stats.json"), r.json("plant_stats.json")
        assert fw["peer_restarts"] == 1 and fw["quiet_heartbeats"] >= 1, fw  # heard the new plant, was heard by it
        assert pl["process_faults"]["restarts"] == 1, pl
        assert m["faults"]["injected"]["restart_plant"] == 1, m["faults"]
        assert m["configuration"]["log"] == "run.restart1.lcmlog"
        ev = restarted_plant_seen(r, fw, clock)
        assert m["grasp"]["fg_min_after_1s_N"] > GRASP_MIN_N, m["grasp"]
        print(f"{clock}: firmware events {ev}; min grasp {m['grasp']['fg_min_after_1s_N']:.2f} N")

    judged_when(clock, check, make, tmp_path, "lcm")


@needs_netns
@pytest.mark.parametrize("target", ["firmware", "plant"])
@pytest.mark.parametrize("clock", ["realtime", "lockstep"])
def test_with_stop_the_survivor_ends_the_run_naming_the_restart(tmp_path: Path, target: str, clock: str) -> None:
    r = run(tmp_path / "run", "--clock", clock, "--duration", "3",
            config=restart_config(tmp_path / "f.toml", target, "stop"))
    survivor = "plant" if target == "firmware" else "firmware"
    assert r.proc.rc == exit_codes.PEER_LOST, r.proc.stderr[-3000:]
    named = f"the {target} restarted (a new boot epoch)"
    assert f"flexarm {survivor}: error: {named}" in r.proc.stderr, r.proc.stderr[-3000:]
    restart_seen(r, target)
    st = r.json("status.json")
    assert st["status"] == "failed" and st["exit_code"] == exit_codes.PEER_LOST, st
    assert st["exit_codes"][survivor] == exit_codes.PEER_LOST, st
    assert f"the {survivor} exited with code 3" in st["reason"], st
    assert f"after the injected restart of the {target}" in st["reason"], st
    stats = r.json(f"{survivor}_stats.json")
    assert stats["peer_restarts"] == 1, stats
    if survivor == "plant":
        assert named in stats["exit_reason"], stats


@needs_netns
@pytest.mark.parametrize("clock", ["realtime", "lockstep"])
def test_a_restarted_flight_computer_rejoins_the_running_nodes_over_can(tmp_path: Path, clock: str) -> None:
    """The nodes answer the restarted flight computer's pre-operational heartbeat with their
    heartbeats and START of the next tick; it goes on from there, booted safe."""
    def make(out: Path) -> Run:
        return run(out, "--transport", "can", "--clock", clock, "--duration", "3",
                   config=restart_config(tmp_path / "f.toml", "firmware", "resync"))

    def check(r: Run) -> None:
        m = completed(r)
        restart_seen(r, "firmware")
        pl, fw = r.json("plant_stats.json"), r.json("firmware_stats.json")
        assert pl["peer_restarts"] == 1 and pl["rejoin_starts"] >= 1, pl
        assert fw["process_faults"]["restarts"] == 1, fw
        # The new one ran to the end (real time: a flight computer that slipped at the end is past it).
        assert fw["last_tick"] == 2999 if clock == "lockstep" else fw["last_tick"] >= 2999, fw
        assert m["faults"]["injected"]["restart_firmware"] == 1, m["faults"]
        assert m["grasp"]["fg_min_after_1s_N"] > GRASP_MIN_N, m["grasp"]  # its safe state kept the squeeze
        log = read_log(r.dir / "run.lcmlog", BUILD_DIR)
        fw_ev = events(log, SOURCE_FIRMWARE)
        if clock == "lockstep":
            # The nodes waited: the new flight computer's first SYNC is the next tick, and no tick ran
            # without a command.
            assert pl["rejoined_at_tick"] == AT_TICK, pl
            assert pl["held_ticks"] == 0 and pl["safe_ticks"] == 0 and pl["skipped_sync_ticks"] == 0, pl
        else:
            # The world went on while it was down: the actuators held, went safe, and the new
            # flight computer joined at the tick the clock had reached.
            assert pl["rejoined_at_tick"] >= AT_TICK + DOWN_S * 1000 * 0.9, pl
            pl_ev = events(log, SOURCE_PLANT)
            safe = [t for t, _, to, _ in pl_ev if to == MODE_SAFE and t >= AT_TICK]
            assert safe and safe[0] <= AT_TICK + 10 + 25, pl_ev
            back = [t for t, _, to, _ in pl_ev if to == MODE_NORMAL and t > safe[0]]  # directly or through hold
            assert back and back[0] >= pl["rejoined_at_tick"], pl_ev
        # The new flight computer booted safe (cause restarted) and recovered from its first samples.
        first = [e for e in fw_ev if e[0] >= pl["rejoined_at_tick"]]
        assert first and first[0][1] == MODE_SAFE and first[0][2] == MODE_RECOVERING, fw_ev
        # From its first samples: at once in lockstep; in real time a late sample may hold it a little.
        assert first[0][0] <= pl["rejoined_at_tick"] + (0 if clock == "lockstep" else SAFE_MARGIN_TICKS), (
            first, pl["rejoined_at_tick"])
        assert any(to == MODE_NORMAL for _, _, to, _ in first), fw_ev
        print(f"{clock}: rejoined at tick {pl['rejoined_at_tick']}, plant held {pl['held_ticks']} safe {pl['safe_ticks']}; "
              f"firmware events after it {first[:3]}; min grasp {m['grasp']['fg_min_after_1s_N']:.2f} N")

    judged_when(clock, check, make, tmp_path, "can")


@needs_netns
@pytest.mark.parametrize("clock", ["realtime", "lockstep"])
def test_a_restarted_plant_is_resynchronized_over_can(tmp_path: Path, clock: str) -> None:
    """The restarted nodes find the flight computer (its heartbeat, or in lockstep the SYNC it
    sends again while it waits), announce themselves and START tick 0; the flight computer's
    ticks count again from 0, as over LCM."""
    def make(out: Path) -> Run:
        return run(out, "--transport", "can", "--clock", clock, "--duration", "2.5",
                   config=restart_config(tmp_path / "f.toml", "plant", "resync"))

    def check(r: Run) -> None:
        m = completed(r)
        assert restart_seen(r, "plant")["log"] == "run.restart1.lcmlog"
        fw, pl = r.json("firmware_stats.json"), r.json("plant_stats.json")
        assert fw["peer_restarts"] == 1, fw
        assert fw["last_tick"] == 2499 if clock == "lockstep" else fw["last_tick"] >= 2499, fw
        assert pl["process_faults"]["restarts"] == 1 and pl["steps"] == 2500, pl
        assert m["faults"]["injected"]["restart_plant"] == 1, m["faults"]
        assert m["configuration"]["log"] == "run.restart1.lcmlog"
        if clock == "lockstep":
            assert fw["syncs_resent"] >= 1, fw  # it waited for the lost tick, sending its SYNC again
        ev = restarted_plant_seen(r, fw, clock)
        assert m["grasp"]["fg_min_after_1s_N"] > GRASP_MIN_N, m["grasp"]
        print(f"{clock}: firmware events {ev[:4]}; min grasp {m['grasp']['fg_min_after_1s_N']:.2f} N")

    judged_when(clock, check, make, tmp_path, "can")


@needs_netns
@pytest.mark.parametrize("clock", ["realtime", "lockstep"])
@pytest.mark.parametrize("target, survivor, named", [
    ("firmware", "plant", "the flight computer restarted (its pre-operational heartbeat"),
    ("plant", "firmware", "the arm's nodes restarted (a boot-up heartbeat)")])
def test_over_can_with_stop_the_survivor_ends_the_run_naming_the_restart(tmp_path: Path, clock: str, target: str,
                                                                         survivor: str, named: str) -> None:
    r = run(tmp_path / "run", "--transport", "can", "--clock", clock, "--duration", "3",
            config=restart_config(tmp_path / "f.toml", target, "stop"))
    assert r.proc.rc == exit_codes.PEER_LOST, r.proc.stderr[-3000:]
    assert f"flexarm {survivor}: error: {named}" in r.proc.stderr, r.proc.stderr[-3000:]
    assert 'stopping ([safety] on_peer_restart = "stop")' in r.proc.stderr, r.proc.stderr[-3000:]
    restart_seen(r, target)
    st = r.json("status.json")
    assert st["status"] == "failed" and f"after the injected restart of the {target}" in st["reason"], st
    assert st["exit_codes"][survivor] == exit_codes.PEER_LOST, st
    assert r.json(f"{survivor}_stats.json")["peer_restarts"] == 1
