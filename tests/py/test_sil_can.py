"""Tests of the SIL over the arm's CAN bus: `tools/flexarm run --transport can`, the firmware as
flight computer (firmware/fsw/can_flight_computer.*) and the plant as the arm's nodes
(plant_sil/can_arm_nodes.*), over python-can's udp_multicast wire format inside the private
network namespace that `flexarm run` creates.

- lockstep 10 s (CAN FD, 1 kHz): the paper bounds of the in-process harness; the trajectory
  within the float32 tolerance of the in-process one (docs/can.md: FD signals are float32, so
  the run is close to, not bit-identical with, the LCM run); bit identity across two CAN runs
  (log_digest and can_digest); every frame counted; the measured bus load;
- seeded bus faults (drop, corrupt, delay, duplicate): every injected fault detected and
  counted by its E2E verdict, the run still bit-identical across two runs;
- node outages: the flight computer holds a silent node's data for hold_ticks, then commands
  the safe state; the actuator nodes do the same for a silent flight computer; the payload
  is never released;
- real time, the classical profile at 250 Hz, bad configuration.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from support.paths import BUILD_DIR, REPO
from support.realtime import judged
from support.sil import (NETNS_PROBLEM, SilRun, check_paper_bounds, check_required_keys, config_with, flexarm_run,
                         front_door, in_netns, needs_netns, run_beside, script_values)

from flexarm_py.logs.lcmlog import read_log  # noqa: E402

HOLD_TICKS = 10  # [transport.can] hold_ticks of the paper configuration



def can_run(out: Path, *args: str) -> SilRun:
    if NETNS_PROBLEM:
        pytest.skip(NETNS_PROBLEM)
    return flexarm_run(out, "--transport", "can", *args)


def stats(run: SilRun) -> tuple[dict[str, Any], dict[str, Any]]:
    return (json.loads((run.dir / "firmware_stats.json").read_text()),
            json.loads((run.dir / "plant_stats.json").read_text()))


@pytest.fixture(scope="module")
def can10(tmp_path_factory: pytest.TempPathFactory) -> SilRun:
    return can_run(tmp_path_factory.mktemp("can") / "a", "--duration", "10")


@pytest.fixture(scope="module")
def can10_again(tmp_path_factory: pytest.TempPathFactory) -> SilRun:
    return can_run(tmp_path_factory.mktemp("can") / "b", "--duration", "10")


@pytest.fixture(scope="module")
def sim10(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sim") / "ref"
    r = front_door("sim", "--duration", "10", "--out", str(out))
    assert r.rc == 0, r.stderr
    return out


FAULTS = {"transport.can.faults.drop_rate": "0.01", "transport.can.faults.corrupt_rate": "0.01",
          "transport.can.faults.delay_rate": "0.01", "transport.can.faults.duplicate_rate": "0.01",
          "transport.can.faults.seed": "7"}


@pytest.fixture(scope="module")
def faulty(tmp_path_factory: pytest.TempPathFactory) -> tuple[SilRun, SilRun]:
    d = tmp_path_factory.mktemp("faults")
    cfg = config_with(d / "faults.toml", FAULTS)
    return (can_run(d / "a", "--duration", "4", "--config", str(cfg)),
            can_run(d / "b", "--duration", "4", "--config", str(cfg)))


# --- lockstep, no faults ----------------------------------------------------------------------

@needs_netns
def test_can_lockstep_meets_the_paper_bounds(can10: SilRun) -> None:
    m = can10.metrics
    check_required_keys(m)
    check_paper_bounds(m)
    c = m["configuration"]
    assert (c["transport"], c["clock"], c["can_profile"]) == ("can", "lockstep", "fd"), c
    assert m["ticks"] == 10_000


@needs_netns
def test_can_lockstep_is_the_in_process_run_within_float32_quantization(can10: SilRun, sim10: Path) -> None:
    """float32 signals (relative error <= 2^-24) act like sensor noise of ~1e-7 rad: the payload
    trajectory stays within 1 um of the in-process one (measured: 1.8e-8 m over 10 s) and the
    figures within 1e-4 of their value; it is not bit-identical (LCM carries doubles)."""
    a = read_log(can10.log, BUILD_DIR)
    s = read_log(sim10 / "sim.lcmlog", BUILD_DIR)
    ta, ts = a.channels["FLEXARM_TRUTH"], s.channels["FLEXARM_TRUTH"]
    assert np.array_equal(ta["tick"], ts["tick"])
    assert np.abs(ta["payload_pose"] - ts["payload_pose"]).max() < 1e-6
    assert np.abs(ta["q"] - ts["q"]).max() < 1e-6
    assert a.digest != s.digest  # quantized samples: a different run, by design
    ms = json.loads((sim10 / "metrics.json").read_text())
    for group in ("tracking", "vibration", "grasp"):
        for k, v in ms[group].items():
            assert can10.metrics[group][k] == pytest.approx(v, rel=1e-4, abs=1e-6), (group, k)
    # The samples the plant logged are the float32 values the frames carry.
    sa = a.channels["FLEXARM_SAMPLE"]
    for k in ("joint_angle", "base_pose", "modal_coord", "hook_pos_m"):
        assert np.array_equal(sa[k], sa[k].astype(np.float32).astype(float)), k


@needs_netns
def test_can_lockstep_is_bit_identical_across_two_runs(can10: SilRun, can10_again: SilRun) -> None:
    a, b = can10.metrics, can10_again.metrics
    assert re.fullmatch(r"[0-9a-f]{64}", a["transport"]["can_digest"])
    assert a["log_digest"] == b["log_digest"]
    assert a["transport"]["can_digest"] == b["transport"]["can_digest"]


@needs_netns
def test_can_lockstep_counts_every_frame(can10: SilRun) -> None:
    fw, pl = stats(can10)
    n = 10_000
    assert fw["cycles"] == fw["complete_samples"] == n and fw["last_tick"] == n - 1, fw
    assert fw["commands_sent"] == n and fw["held_ticks"] == fw["safe_ticks"] == 0, fw
    assert pl["steps"] == pl["commands_complete"] == pl["syncs"] == n, pl
    assert pl["held_ticks"] == pl["safe_ticks"] == 0 and pl["skipped_sync_ticks"] == 0, pl
    tp = can10.metrics["transport"]
    assert tp["rejected"] == 0 and tp["lost"] == 0 and tp["wrong_tick"] == 0, tp
    rejected = {k: v for k, v in tp["e2e"].items() if k not in ("ok", "stale")}
    assert not any(rejected.values()), tp["e2e"]
    # Per tick: SYNC, 6 state frames, TICK_DONE, ACT_CMD; heartbeats 8 per 100 ticks.
    assert fw["frames"]["accepted"] == 6 * n and pl["frames"]["accepted"] == n, (fw, pl)
    assert fw["heartbeats_received"] >= 7 * (n // 100) and pl["fc_heartbeats"] >= n // 100, (fw, pl)
    assert tp["rtt_us_p50"] > 0


@needs_netns
def test_can_measured_bus_load_is_the_budgeted_one(can10: SilRun) -> None:
    """The plant meters every frame's worst-case bit time per SYNC period: the worst period is
    the budget's worst tick (docs/can.md: 57.6 %, RUN_CONTROL counted every tick), < 60 %."""
    tp = can10.metrics["transport"]
    assert tp["bus_load_max_pct"] < 60.0, tp
    assert tp["bus_load_max_pct"] == pytest.approx(57.6, abs=0.1), tp
    assert 45.0 < tp["bus_load_mean_pct"] < tp["bus_load_max_pct"], tp


# --- faults -----------------------------------------------------------------------------------

@needs_netns
def test_injected_faults_are_detected_and_counted(faulty: tuple[SilRun, SilRun]) -> None:
    run = faulty[0]
    tp = run.metrics["transport"]
    inj, e2e = tp["injected"], tp["e2e"]
    assert min(inj["dropped"], inj["corrupted"], inj["delayed"], inj["duplicated"]) > 100, inj
    # A flipped bit always fails the CRC-8; the second copy of a frame repeats its counter.
    assert e2e["wrong_crc"] == inj["corrupted"], (e2e, inj)
    assert e2e["repeated"] == inj["duplicated"], (e2e, inj)
    # A frame sent after the sender's next SYNC: a state or command frame of the past tick.
    assert 0 < tp["wrong_tick"] <= inj["delayed"], tp
    # A lost or corrupted frame leaves a counter gap at the next frame of its id (rejected,
    # re-synchronized), unless that one is lost too or the run ends first.
    gaps = inj["dropped"] + inj["corrupted"]
    assert 0.9 * gaps <= e2e["skipped"] <= gaps, (e2e, inj)
    fw, act = tp["firmware"], tp["actuators"]
    assert fw["held_ticks"] > 0 and act["held_ticks"] > 0, tp
    # Single losses are bridged by the hold: position tracking keeps its bound.
    tr, gr = run.metrics["tracking"], run.metrics["grasp"]
    assert tr["pos_max_after_0p6s_mm"] < 1.0 and gr["fg_min_after_1s_N"] > 9.8, (tr, gr)


@needs_netns
def test_a_faulty_run_is_bit_identical_across_two_runs(faulty: tuple[SilRun, SilRun]) -> None:
    a, b = faulty[0].metrics, faulty[1].metrics
    assert a["transport"]["injected"] == b["transport"]["injected"]
    assert a["log_digest"] == b["log_digest"]
    assert a["transport"]["can_digest"] == b["transport"]["can_digest"]


def outage_run(tmp: Path, node: str, duration_s: str = "0.05") -> tuple[SilRun, Any]:
    cfg = config_with(tmp / f"outage_{node}.toml", {
        "transport.can.faults.outage_node": f'"{node}"', "transport.can.faults.outage_start_s": "1.0",
        "transport.can.faults.outage_duration_s": duration_s})
    run = can_run(tmp / node, "--duration", "3", "--config", str(cfg))
    return run, read_log(run.log, BUILD_DIR)


def check_safe_window(log: Any, first: int, last: int) -> None:
    """COMMAND (as applied) is the safe state exactly in ticks [first, last): zero torques and
    modal forces, the squeeze of the last normal command; the payload stays grasped."""
    c = log.channels["FLEXARM_COMMAND"]
    safe = np.flatnonzero(c["mode"] == 1)
    assert safe.size and (safe[0], safe[-1] + 1) == (first, last), (safe[:3], safe[-3:])
    assert safe.size == last - first
    assert not np.any(c["tau_Nm"][first:last]) and not np.any(c["fm_N"][first:last])
    assert np.all(c["uj_N"][first:last] == c["uj_N"][first - 1]) and c["uj_N"][first] > 0
    fc = log.channels["FLEXARM_TRUTH"]["contact_force_N"]
    assert fc[1000:].min() > 5.0, "the payload was released"


@needs_netns
def test_a_silent_node_is_held_then_the_flight_computer_commands_the_safe_state(tmp_path: Path) -> None:
    run, log = outage_run(tmp_path, "sgu")
    fw, _ = stats(run)
    # The SGU is silent in ticks [1000, 1050): its data is held 10 ticks, then SAFE; its first
    # frame after the outage is a counter jump (rejected), so SAFE ends one tick later.
    assert fw["held_ticks"] == HOLD_TICKS and fw["stale_data_ticks"] == fw["safe_ticks"] == 41, fw
    assert fw["safe_entries"] == 1, fw
    check_safe_window(log, 1000 + HOLD_TICKS, 1051)
    assert run.metrics["tracking"]["pos_max_mm"] < 1.0  # and tracking recovers


@needs_netns
def test_a_silent_flight_computer_is_held_then_the_actuators_go_safe(tmp_path: Path) -> None:
    run, log = outage_run(tmp_path, "fc")
    _, pl = stats(run)
    assert pl["held_ticks"] == HOLD_TICKS and pl["safe_ticks"] == 41 and pl["safe_entries"] == 1, pl
    assert pl["fc_heartbeat_losses"] == 0, pl  # 50 ms: within the heartbeat timeout (0.35 s)
    check_safe_window(log, 1000 + HOLD_TICKS, 1051)


@needs_netns
def test_a_lost_flight_computer_heartbeat_keeps_the_actuators_safe_until_it_is_back(tmp_path: Path) -> None:
    """A 0.5 s outage outlasts the heartbeat timeout: the actuator nodes (heartbeat consumers)
    stay in the safe state after the commands return, until the flight computer's heartbeat is
    valid again (its period is 100 ticks; the first one after the gap is an E2E counter jump)."""
    run, log = outage_run(tmp_path, "fc", "0.5")
    _, pl = stats(run)
    assert pl["held_ticks"] == HOLD_TICKS and pl["fc_heartbeat_losses"] == 1 and pl["lost_fc_ticks"] > 0, pl
    mode = log.channels["FLEXARM_COMMAND"]["mode"]
    safe = np.flatnonzero(mode == 1)
    assert safe[0] == 1000 + HOLD_TICKS and safe.size == safe[-1] + 1 - safe[0], (safe[0], safe[-1], safe.size)
    assert 1501 < safe[-1] + 1 <= 1500 + 2 * 100 + 1, safe[-1]
    assert pl["safe_ticks"] == safe.size and pl["safe_entries"] == 1, pl
    assert log.channels["FLEXARM_TRUTH"]["contact_force_N"][1000:].min() > 5.0, "the payload was released"


# --- real time, classical profile, errors -----------------------------------------------------

@needs_netns
def test_can_realtime_run_completes(tmp_path: Path) -> None:
    def accounted(run: SilRun) -> None:
        check_required_keys(run.metrics)
        assert run.metrics["ticks"] == 3000
        _, pl = stats(run)
        # Every tick has a SYNC (skipped ones are stepped through and counted), whatever the machine.
        assert pl["steps"] == 3000 and pl["syncs"] + pl["skipped_sync_ticks"] == 3000, pl

    def check(run: SilRun) -> None:
        m = run.metrics
        tp = m["transport"]
        assert tp["bus_load_max_pct"] < 60.0, tp
        fw, _ = stats(run)
        # The loop holds: samples complete, the rate group at its period.
        assert fw["complete_samples"] > 0.95 * fw["cycles"], fw
        si = tp["sync_interval_us"]  # the flight computer's rate group as the nodes see it
        assert 900 <= si["p50"] <= 1100 and si["p001"] <= si["p50"] <= si["p99"] <= si["max"], si
        assert m["tracking"]["pos_max_after_0p6s_mm"] < 1.0, m["tracking"]

    judged(check, lambda out: can_run(out, "--duration", "3", "--clock", "realtime"), tmp_path, "can",
           always=accounted)


@needs_netns
def test_classical_profile_at_250_hz(tmp_path: Path) -> None:
    cfg = config_with(tmp_path / "classic.toml", {"scenario.rate_hz": "250.0", "transport.can.profile": '"classic"'})
    run = can_run(tmp_path / "classic", "--duration", "3", "--config", str(cfg))
    tp = run.metrics["transport"]
    assert run.metrics["configuration"]["can_profile"] == "classic"
    assert run.metrics["ticks"] == 750 and tp["lost"] == 0 and tp["rejected"] == 0, tp
    # docs/can.md: 52.0 % worst case at 250 Hz and 1 Mbit/s.
    assert tp["bus_load_max_pct"] == pytest.approx(52.0, abs=0.1), tp
    assert run.metrics["tracking"]["t_settle_1mm_s"] < 0.6, run.metrics["tracking"]


@needs_netns
@pytest.mark.parametrize("changes, message", [
    ({"transport.can.profile": '"classic"'}, "rate_hz = 250"),
    ({"transport.can.faults.drop_rate": "0.7", "transport.can.faults.corrupt_rate": "0.7"}, "sum"),
    ({"transport.can.hold_ticks": "-1"}, "hold_ticks"),
    ({"transport.can.faults.outage_node": '"arm"'}, "outage_node"),
    ({"transport.can.backend": '"socketcan"'}, "SocketCAN is not available"),  # this kernel has no AF_CAN
])
def test_bad_can_configuration_fails_clearly(tmp_path: Path, changes: dict[str, str], message: str) -> None:
    cfg = config_with(tmp_path / "bad.toml", changes)
    r = front_door("run", "--transport", "can", "--duration", "3", "--no-report", "--out", str(tmp_path / "r"),
                   "--config", str(cfg), timeout=60)
    assert r.rc != 0 and message in r.stderr and "Traceback" not in r.stderr, r.stderr[-2000:]


# --- replay -----------------------------------------------------------------------------------

@needs_netns
def test_a_can_run_replays_bit_for_bit_through_the_can_codec(can10: SilRun) -> None:
    """The logged commands are the ones the actuator nodes decoded (float32): the replay passes
    the controller's output through the same codec and reproduces every one."""
    r = front_door("replay", str(can10.log), timeout=120)
    assert r.rc == 0, r.stderr
    assert "10000 commands reproduced bit for bit" in r.stdout, r.stdout


@needs_netns
def test_a_faulty_can_run_is_not_replayed(faulty: tuple[SilRun, SilRun]) -> None:
    r = front_door("replay", str(faulty[0].log), timeout=120)
    assert r.rc == 2 and "injected CAN bus faults" in r.stderr and "Traceback" not in r.stderr, r.stderr


# --- a user's python-can script on the run's bus ----------------------------------------------

LISTENER = r"""
import collections, json, sys, time
import can, cantools
db = cantools.database.load_file(sys.argv[1])
bus = can.Bus(interface="udp_multicast", channel="239.74.163.2", receive_own_messages=False)
print("ready", flush=True)
counts, bad, last = collections.Counter(), 0, None
deadline = time.monotonic() + 60
while time.monotonic() < deadline:
    msg = bus.recv(timeout=2.0 if last else 30.0)
    if msg is None:
        break
    last = msg
    counts[msg.arbitration_id] += 1
    try:
        db.decode_message(msg.arbitration_id, msg.data)
    except Exception:
        bad += 1
bus.shutdown()
print(json.dumps({"counts": {hex(k): v for k, v in counts.items()}, "undecodable": bad}), flush=True)
"""


@needs_netns
def test_a_python_can_script_in_the_run_namespace_sees_the_run(tmp_path: Path) -> None:
    """`--netns NAME`: an unmodified python-can bus in that namespace receives the run's frames
    and cantools decodes every one with flexarm.dbc (real time: python-can keeps up at 1 kHz)."""
    run, out = run_beside("cansil", LISTENER, [str(REPO / "firmware" / "drivers" / "can" / "flexarm.dbc")],
                          tmp_path / "run", "--transport", "can", "--clock", "realtime", "--duration", "2.5",
                          timeout=60)
    seen = json.loads(out.strip().splitlines()[-1])
    c = seen["counts"]
    assert seen["undecodable"] == 0
    fw, pl = stats(run)
    # Every SYNC and command of the run, and the state frames every node sent in answer to the
    # SYNCs it answered (a real-time flight computer that slipped sent fewer than 2500).
    assert c.get("0x80", 0) >= fw["syncs_sent"] - 5, c
    assert c.get("0x181", 0) >= fw["commands_sent"] - 5, c
    assert pl["syncs"] >= 1000, pl
    for node_frame in ("0x182", "0x183", "0x184", "0x185", "0x186", "0x188"):
        assert c.get(node_frame, 0) >= pl["syncs"] - 5, (node_frame, c, pl["syncs"])
    assert run.metrics["configuration"]["netns"].startswith("flexarm-cansil-"), run.metrics["configuration"]


# --- a lost peer --------------------------------------------------------------------------------

PEER_TIMEOUT_S = 0.5


@needs_netns
@pytest.mark.parametrize("who, peer", [("plant", "flight computer"), ("firmware", "plant")])
def test_a_can_process_alone_gives_up_naming_its_peer(tmp_path: Path, who: str, peer: str) -> None:
    exe = "$PLANT" if who == "plant" else "$FIRMWARE"
    extra = f'--log "{tmp_path}/x.lcmlog" --duration 1 ' if who == "plant" else ""
    r = in_netns(f'exec "{exe}" --transport can {extra}--peer-timeout {PEER_TIMEOUT_S}\n', timeout=30)
    assert r.rc == 3 and r.elapsed_s < PEER_TIMEOUT_S + 2.5, (r.rc, r.elapsed_s, r.stderr)
    assert peer in r.stderr and "error" in r.stderr, r.stderr


@needs_netns
@pytest.mark.parametrize("victim, clock", [("F", "lockstep"), ("F", "realtime"), ("P", "lockstep"), ("P", "realtime")])
def test_a_can_process_stops_when_its_peer_is_killed(tmp_path: Path, victim: str, clock: str) -> None:
    other = "F" if victim == "P" else "P"
    script = (
        f'"$PLANT" --transport can --log "$D/run.lcmlog" --duration 60 --clock {clock} --peer-timeout {PEER_TIMEOUT_S} '
        f'--quiet --stats "$D/plant_stats.json" $PCPU 2>"$D/plant.err" & P=$!\n'
        f'"$FIRMWARE" --transport can --clock {clock} --peer-timeout {PEER_TIMEOUT_S} --stats "$D/firmware_stats.json" '
        f'$FCPU 2>"$D/firmware.err" & F=$!\n'
        'sleep 1\n'
        f'kill -KILL ${victim}; echo "KILLED $(date +%s%N)"\n'
        f'wait ${other}; echo "OTHER $? $(date +%s%N)"\n')
    r = in_netns(script, timeout=90, D=str(tmp_path))
    v = script_values(r.stdout)
    assert "KILLED" in v and "OTHER" in v, r.stdout + r.stderr
    rc, dt = int(v["OTHER"][0]), (int(v["OTHER"][1]) - int(v["KILLED"][0])) * 1e-9
    err = (tmp_path / ("plant.err" if victim == "F" else "firmware.err")).read_text()
    assert rc == 3 and dt < PEER_TIMEOUT_S + 1.0, (rc, dt, err)
    assert ("flight computer" if victim == "F" else "plant") in err, err
    if victim == "F":  # the plant's log and stats are complete up to the loss
        log = read_log(tmp_path / "run.lcmlog", BUILD_DIR)
        assert log.counts.get("FLEXARM_CAN", 0) > 1000 and log.counts.get("FLEXARM_TRUTH", 0) > 100, log.counts


@needs_netns
def test_paced_frames_take_their_bus_time_and_change_nothing_else(tmp_path: Path) -> None:
    """`pace = true`: each sender waits out the worst-case bit time of its frames (a lockstep
    tick carries ~576 us of frames at 1/8 Mbit/s), so lockstep cannot run faster than the bus,
    about 1.7x real time, whatever the machine; the content of the run is unchanged."""
    cfg = config_with(tmp_path / "pace.toml", {"transport.can.pace": "true"})
    paced = can_run(tmp_path / "paced", "--duration", "2.5", "--config", str(cfg))
    plain = can_run(tmp_path / "plain", "--duration", "2.5")
    assert paced.metrics["realtime_factor"] < 1.0 / 0.5, paced.metrics["realtime_factor"]
    assert paced.metrics["log_digest"] == plain.metrics["log_digest"]
    assert paced.metrics["transport"]["can_digest"] == plain.metrics["transport"]["can_digest"]


@needs_netns
def test_compare_over_can(tmp_path: Path) -> None:
    """`tools/flexarm compare --transport can`: the five cases over the CAN bus, with the
    paper's orderings (NTSMC settles before SMC; AVSC cuts the first mode)."""
    r = front_door("compare", "--transport", "can", "--duration", "2.5", "--out", str(tmp_path / "cmp"), timeout=300)
    assert r.rc == 0, r.stderr[-3000:]
    res = json.loads((tmp_path / "cmp" / "compare.json").read_text())
    assert len(res) == 5 and all(m["configuration"]["transport"] == "can" for m in res.values())
    paper, off = res["NTSMC fuzzy + AVSC (paper)"], res["NTSMC fuzzy, AVSC off"]
    smc = res["SMC sat + AVSC"]
    assert paper["tracking"]["t_settle_1mm_s"] < smc["tracking"]["t_settle_1mm_s"]
    assert off["vibration"]["eta1_rms_mm"] > 10 * paper["vibration"]["eta1_rms_mm"]
    assert (tmp_path / "cmp" / "report.md").is_file()


INTRUDER = r"""
import socket, sys, time
import can
bus = can.Bus(interface="udp_multicast", channel="239.74.163.2")
raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
raw.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
print("ready", flush=True)
if bus.recv(timeout=60.0) is None:  # the run's first frame: it is up (however long its start took)
    sys.exit("no frame from the run")
time.sleep(float(sys.argv[1]))
n = int(sys.argv[2])
for i in range(n):
    bus.send(can.Message(arbitration_id=0x123, data=bytes(8), is_extended_id=False))           # unknown id
    bus.send(can.Message(arbitration_id=0x182, data=bytes([0x00, 0x10]) + bytes(10), is_fd=True,
                         bitrate_switch=True, is_extended_id=False))                           # JD1_STATE, bad CRC
    raw.sendto(b"\x81\xa4junk", ("239.74.163.2", 43113))                                       # not python-can's format
    time.sleep(0.01)
bus.shutdown()
print("sent", n, flush=True)
"""


@needs_netns
def test_foreign_frames_during_a_run_are_counted_not_fatal(tmp_path: Path) -> None:
    """A python-can script on the run's bus sends unknown ids, a node frame with a wrong E2E CRC
    and garbage datagrams during a real-time run: the flight computer and the nodes count them,
    and the loop does not notice: no genuine frame is lost to them."""
    n = 100

    def make(run_dir: Path) -> SilRun:
        run, out = run_beside("canbad", INTRUDER, ["0.5", str(n)], run_dir, "--transport", "can", "--clock",
                              "realtime", "--duration", "3", timeout=60)
        assert f"sent {n}" in out, out
        return run

    def check(run: SilRun) -> None:
        fw, pl = stats(run)
        assert fw["frames"]["unknown"] >= n and pl["frames"]["unknown"] >= n, (fw["frames"], pl["frames"])
        assert fw["e2e"]["wrong_crc"] >= n and fw["frames"]["e2e_rejected"] >= n, fw
        assert fw["bus"]["rejected"] >= n and pl["bus"]["rejected"] >= n, (fw["bus"], pl["bus"])
        # The only CRC failures are the forged frames, and every E2E counter stayed in step (a forged
        # frame that moved a receiver would make the next genuine frame look repeated or skipped).
        # The few held or safe ticks a real-time run can have anyway (a late frame on 2 shared cores)
        # are not theirs, so they are not counted here; the tracking shows the loop did not notice.
        assert fw["e2e"]["wrong_crc"] == n, fw["e2e"]
        assert fw["e2e"]["repeated"] == 0 and fw["e2e"]["skipped"] == 0, fw["e2e"]
        assert pl["e2e"]["repeated"] == 0 and pl["e2e"]["skipped"] == 0 and pl["e2e"]["wrong_crc"] == 0, pl["e2e"]
        modes, timing = run.metrics["modes"]["firmware"], run.metrics["timing"]
        assert modes["invalid_samples"] == 0 and modes["lost_node_ticks"] == 0, modes  # no frame of theirs got in
        if modes["safe_entries"] == 0:
            assert run.metrics["tracking"]["pos_max_after_0p6s_mm"] < 1.0
        else:
            # A loaded machine (ci10: 154 cycle slips, wake-up p99 563 us) made frames late, and the
            # flight computer went safe on stale data: the machine's doing, not the intruder's (its
            # frames moved no E2E counter above), and a bound on the tracking would judge the machine.
            assert timing["cycle_slips"] > 0 and modes["stale_data_ticks"] > 0, (modes, timing)

    judged(check, make, tmp_path, "can")
