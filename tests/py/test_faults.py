"""Faults and hostile input, end to end (docs/sil.md, "Safety"): each sensor fault kind over
LCM and over CAN (lockstep, so every count is exact and reproducible), what detects it and
what mode follows, with the outcome bounded; and identity: a foreign process sending
well-formed messages of every type during a run is counted and ignored, and two runs of one
configuration keep one log_digest whatever their identities.

Each run goes through `tools/flexarm run` in its own private network namespace."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from support.faults import FREEZE, HOLD, MODE, RECOVER, Run, mode_events
from support.netns import netns_problem  # noqa: E402
from support.paths import FIRMWARE, FRONT_DOOR, LCM_PY, PLANT

from flexarm_py.supervisor import network  # noqa: E402

NETNS_PROBLEM = netns_problem()
pytestmark = pytest.mark.skipif(NETNS_PROBLEM is not None, reason=f"no private network namespace: {NETNS_PROBLEM}")

RATE = 1000.0
FAULT_AT_S = 1.0



def run(out: Path, faults: str, *args: str) -> Run:
    cfg = out.parent / f"{out.name}.toml"
    cfg.write_text(faults)
    r = subprocess.run([sys.executable, str(FRONT_DOOR), "run", "--out", str(out), "--no-report", "--config",
                        str(cfg), *args], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, f"flexarm run {args} failed ({r.returncode}):\n{r.stderr[-3000:]}"
    return Run(out, json.loads((out / "metrics.json").read_text()), mode_events(out / "run.lcmlog"))


def sensor_fault(channel: str, kind: str, duration_s: float, value: float = 0.0) -> str:
    return (f'[[faults.sensor]]\nchannel = "{channel}"\nkind = "{kind}"\nstart_s = {FAULT_AT_S}\n'
            f"duration_s = {duration_s}\nvalue = {value}\n")


JOINT2 = 7  # joint_angle[1] in the sample's channel order


@pytest.fixture(scope="module", params=["lcm", "can"])
def freeze(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Run:
    """joint_angle[1] frozen for 0.5 s from t = 1 s, in a 3 s lockstep run."""
    d = tmp_path_factory.mktemp(f"freeze_{request.param}")
    return run(d / "run", sensor_fault("joint_angle[1]", "freeze", 0.5), "--transport", request.param,
               "--duration", "3")


def test_a_frozen_encoder_is_detected_held_then_safe_and_the_payload_is_kept(freeze: Run) -> None:
    m = freeze.metrics
    k0 = int(FAULT_AT_S * RATE)
    assert m["faults"]["injected"]["freeze"] == 500, m["faults"]
    # Detected freeze_ticks after it began, every sample of it after that (over CAN float32 too).
    assert m["faults"]["detected"]["frozen"] == 500 - FREEZE, m["faults"]
    fw = freeze.firmware_events()
    assert [(e["from_mode"], e["to_mode"]) for e in fw] == [(0, 1), (1, 2), (2, 3), (3, 0)], fw
    hold, safe, recovering, normal = (e["tick"] for e in fw)
    assert hold == k0 + FREEZE and fw[0]["plausibility"] == 4 and fw[0]["channel"] == JOINT2, fw
    assert safe == hold + HOLD, "the last good sample is held hold_ticks, then the safe state"
    # The sensor moves again at k0 + 500: the first sample is a jump (refused), then good ones.
    assert recovering == k0 + 500 + 1 and normal == recovering + RECOVER - 1, fw
    assert m["modes"]["firmware"]["safe_entries"] == 1 and m["modes"]["firmware"]["recoveries"] == 1
    assert m["modes"]["firmware"]["safe_ticks"] == recovering - safe
    # The payload is never released: the squeeze is kept through the safe state.
    assert m["grasp"]["fg_min_after_1s_N"] > 5.0, m["grasp"]
    # The actuators saw every command arrive: they never held.
    assert m["modes"]["plant"]["safe_entries"] == 0 and m["modes"]["plant"]["hold_ticks"] == 0


@pytest.mark.parametrize("transport", ["lcm", "can"])
def test_a_nan_burst_shorter_than_the_hold_is_held_through(tmp_path: Path, transport: str) -> None:
    r = run(tmp_path / "run", sensor_fault("modal_rate[0]", "nan", 0.005), "--transport", transport,
            "--duration", "2.5")
    m = r.metrics
    assert m["faults"]["injected"]["nan"] == 5
    assert m["faults"]["detected"]["non_finite"] == 5, m["faults"]
    assert m["modes"]["firmware"]["hold_ticks"] == 5 and m["modes"]["firmware"]["safe_entries"] == 0, m["modes"]
    assert m["tracking"]["pos_max_after_0p6s_mm"] < 1.0, "held 5 ticks on the last good sample: tracking kept"


@pytest.mark.parametrize("kind,channel,value,detection", [
    ("stick", "joint_angle[0]", 7.0, "out_of_range"),  # beyond joint_angle_rad's 6.3
    ("step", "base_pose[2]", 0.05, "jump"),           # beyond base_attitude_rad's 0.01 per tick
    ("noise", "joint_rate[2]", 1.0, "jump"),          # sigma 1 rad/s against 0.2 per tick
])
def test_each_sensor_fault_kind_is_detected_as_what_it_is(tmp_path: Path, kind: str, channel: str, value: float,
                                                          detection: str) -> None:
    r = run(tmp_path / "run", sensor_fault(channel, kind, 0.2, value), "--duration", "2.5")
    f = r.metrics["faults"]
    assert f["injected"][kind] == 200, f
    assert f["detected"][detection] >= 1, f
    others = {k: v for k, v in f["detected"].items() if k != detection and v and k in ("non_finite", "out_of_range",
                                                                                       "jump", "frozen")}
    if kind != "noise":  # a burst also has in-range samples, and its end is a jump back
        assert set(others) <= {"jump"}, f
    assert r.firmware_events()[0]["from_mode"] == MODE["normal"]
    assert r.firmware_events()[0]["plausibility"] > 0 and r.firmware_events()[0]["channel"] >= 0


def test_a_slow_bias_drift_is_not_detected_and_the_report_says_so(tmp_path: Path) -> None:
    """What the limits cannot see, shown: a drift of 0.01 rad/s (1e-5 rad per tick) passes."""
    r = run(tmp_path / "run", sensor_fault("joint_angle[2]", "bias", 0.5, 0.01), "--duration", "2.5")
    f = r.metrics["faults"]
    assert f["injected"]["bias"] == 500
    assert not any(f["detected"][k] for k in ("non_finite", "out_of_range", "jump", "frozen")), f
    assert r.metrics["modes"]["firmware"]["safe_entries"] == 0


FOREIGN = r'''
import sys, time, zlib
sys.path.insert(0, sys.argv[1])
import lcm
from flexarm import (sensor_sample_t, actuator_cmd_t, run_control_t, ctrl_telemetry_batch_t, timing_batch_t,
                     mode_event_t)
lc = lcm.LCM(sys.argv[2])
seen = {"tick": -1}
def on_sample(ch, data):
    seen["tick"] = sensor_sample_t.decode(data).tick
lc.subscribe("FLEXARM_SAMPLE", on_sample)
end = time.monotonic() + 30
while seen["tick"] < 200 and time.monotonic() < end:
    lc.handle_timeout(10)
sent = 0
for i in range(300):
    k = seen["tick"] + 1
    s = sensor_sample_t(); s.run_id = 12345; s.epoch = 7; s.tick = k; s.t_s = k / 1000.0
    c = actuator_cmd_t(); c.run_id = 12345; c.epoch = 7; c.tick = k; c.t_s = k / 1000.0; c.tau_Nm = [400.0] * 3
    stop = run_control_t(); stop.run_id = 12345; stop.epoch = 7; stop.command = run_control_t.CMD_STOP; stop.tick = k
    tm = ctrl_telemetry_batch_t(); tm.run_id = 12345; tm.epoch = 7; tm.count = 0
    tb = timing_batch_t(); tb.run_id = 12345; tb.epoch = 7; tb.count = 0
    me = mode_event_t(); me.run_id = 12345; me.epoch = 7; me.tick = k; me.to_mode = 2
    for ch, m in (("FLEXARM_SAMPLE", s), ("FLEXARM_COMMAND", c), ("FLEXARM_RUN_CONTROL", stop),
                  ("FLEXARM_TELEMETRY", tm), ("FLEXARM_TIMING", tb), ("FLEXARM_MODE", me)):
        data = bytearray(m.encode())
        if ch in ("FLEXARM_SAMPLE", "FLEXARM_COMMAND"):  # it knows the layout: a valid E2E CRC
            data[-4:] = zlib.crc32(bytes(data[:-4])).to_bytes(4, "big")
        lc.publish(ch, bytes(data)); sent += 1
    lc.handle_timeout(5)  # ~1200 messages/s: a flood beyond LCM's queues is test_floods.py's
print("SENT", sent)
'''


def test_a_foreign_sender_of_every_message_type_is_counted_and_ignored(tmp_path: Path) -> None:
    """Another process in the run's namespace publishes well-formed messages of every type, of
    another run (samples one tick ahead, commands of 400 N m, STOP, telemetry, mode events):
    none is obeyed, all are counted, the run computes what a clean run computes."""
    clean = run(tmp_path / "clean", "", "--duration", "2.5")
    d = tmp_path / "attacked"
    d.mkdir()
    (d / "foreign.py").write_text(FOREIGN)
    name = f"flexarm-foreign-{os.getpid()}"
    up = subprocess.run([sys.executable, str(FRONT_DOOR), "netns", "up", name], capture_output=True, text=True)
    assert up.returncode == 0, up.stderr
    try:
        foreign = subprocess.Popen(["ip", "netns", "exec", name, sys.executable, str(d / "foreign.py"), str(LCM_PY),
                                    network.LCM_URL], stdout=subprocess.PIPE, text=True)
        run(d / "run", "", "--duration", "2.5", "--netns", name)
        out, _ = foreign.communicate(timeout=60)
    finally:
        subprocess.run([sys.executable, str(FRONT_DOOR), "netns", "down", name], capture_output=True)
    assert "SENT 1800" in out, out
    m = json.loads((d / "run" / "metrics.json").read_text())
    fw = json.loads((d / "run" / "firmware_stats.json").read_text())
    pl = json.loads((d / "run" / "plant_stats.json").read_text())
    # Counted on both sides while the run lasted (on 2 shared cores some come after its end).
    assert fw["foreign_messages"] >= 20, fw  # its samples and STOPs
    assert pl["foreign_messages"] >= 40, pl  # its commands, telemetry, timing, run control and mode events
    assert m["log_digest"] == clean.metrics["log_digest"], "nothing foreign reached what the run computed"
    assert m["ticks"] == 2500


def test_two_runs_of_one_configuration_have_one_digest_whatever_their_identity(tmp_path: Path) -> None:
    a = run(tmp_path / "a", "", "--duration", "2.5")
    b = run(tmp_path / "b", "", "--duration", "2.5")
    assert a.metrics["configuration"]["run_id"] != b.metrics["configuration"]["run_id"]
    assert a.metrics["log_digest"] == b.metrics["log_digest"]


MESSAGE_FAULTS = ("[faults]\ndrop_rate = 0.01\ncorrupt_rate = 0.01\ndelay_rate = 0.01\nduplicate_rate = 0.01\n"
                  "reorder_rate = 0.01\nseed = 3\n")


@pytest.fixture(scope="module")
def message_faults(tmp_path_factory: pytest.TempPathFactory) -> tuple[Run, Run]:
    """Every LCM message fault at 1 % each on samples and commands, 4 s lockstep, twice."""
    d = tmp_path_factory.mktemp("msgfaults")
    return (run(d / "a", MESSAGE_FAULTS, "--duration", "4"), run(d / "b", MESSAGE_FAULTS, "--duration", "4"))


def test_lcm_message_faults_are_each_detected_and_the_payload_tracked(message_faults: tuple[Run, Run]) -> None:
    r = message_faults[0]
    inj, det = r.metrics["faults"]["injected"], r.metrics["faults"]["detected"]
    fw = json.loads((r.dir / "firmware_stats.json").read_text())
    pl = json.loads((r.dir / "plant_stats.json").read_text())
    for side in ("sample", "command"):
        for kind in ("drop", "corrupt", "delay", "duplicate", "reorder"):
            assert inj.get(f"{side}_{kind}", 0) >= 10, inj  # ~40 each in 4000 messages
    # Every corrupted message fails its CRC: none is decoded, let alone applied.
    assert fw["crc_failures"] == inj["sample_corrupt"] and pl["crc_failures"] == inj["command_corrupt"], (fw, pl)
    # A tick whose sample did not come intact in time (dropped, corrupted, held back) runs on
    # the last good sample: exactly those ticks, each ended by the plant's TICK marker.
    missing = sum(inj[f"sample_{k}"] for k in ("drop", "corrupt", "delay", "reorder"))
    assert det["ticks_without_sample"] == missing == r.metrics["modes"]["firmware"]["hold_ticks"], (det, inj)
    # Likewise the actuators hold exactly the ticks whose command did not come.
    assert r.metrics["modes"]["plant"]["hold_ticks"] == sum(inj[f"command_{k}"] for k in
                                                            ("drop", "corrupt", "delay", "reorder"))
    # Duplicates, delayed and reordered copies arrive and are refused as stale or late.
    refused = fw["rejected_samples"] - fw["crc_failures"] + fw["late_samples"]
    assert refused >= inj["sample_duplicate"] + inj["sample_reorder"] + inj["sample_delay"], fw
    assert fw["late_samples"] >= 1
    # Isolated single-tick gaps: never the safe state; tracking as without faults.
    assert r.metrics["modes"]["firmware"]["safe_entries"] == 0 and r.metrics["modes"]["plant"]["safe_entries"] == 0
    assert r.metrics["tracking"]["pos_max_after_0p6s_mm"] < 1.0, r.metrics["tracking"]
    assert r.metrics["grasp"]["fg_min_after_1s_N"] > 9.0


def test_lcm_message_faults_are_reproducible_bit_for_bit(message_faults: tuple[Run, Run]) -> None:
    a, b = message_faults
    assert a.metrics["faults"] == b.metrics["faults"]
    assert a.metrics["log_digest"] == b.metrics["log_digest"]


def test_the_faults_table_drives_the_can_bus_faults_too(tmp_path: Path) -> None:
    r = run(tmp_path / "run", "[faults]\ndrop_rate = 0.01\ncorrupt_rate = 0.01\nseed = 5\n", "--transport", "can",
            "--duration", "2.5")
    inj, det = r.metrics["faults"]["injected"], r.metrics["faults"]["detected"]
    assert inj.get("frame_dropped", 0) > 50 and inj.get("frame_corrupted", 0) > 50, inj
    assert det.get("e2e_wrong_crc", 0) >= inj["frame_corrupted"] // 2, det  # the receivers' E2E sees them
    assert r.metrics["tracking"]["pos_max_after_0p6s_mm"] < 1.0


@pytest.mark.parametrize("text,key", [
    ("[faults]\ndrop_rate = 1.5\n", "faults.drop_rate"),
    ("[faults]\ndrop_rat = 0.1\n", "faults.drop_rat: unknown key"),
    ("[faults]\ndrop_rate = 0.6\ncorrupt_rate = 0.6\n", "sum to more than 1"),
    ('[[faults.sensor]]\nchannel = "joint_angle[7]"\nkind = "freeze"\n', "faults.sensor[0].channel"),
    ('[[faults.sensor]]\nchannel = "joint_angle[1]"\nkind = "melt"\n', "faults.sensor[0].kind"),
    ("[safety]\nrecover_ticks = 0\n", "safety.recover_ticks"),
    ("[safety.limits]\njoint_angle_rad = [6.3]\n", "safety.limits.joint_angle_rad"),
    ('[safety]\non_peer_restart = "retry"\n', "safety.on_peer_restart"),
    ('[[faults.flood]]\nchannel = "FLEXARM_TRUTH"\nkind = "garbage"\nrate_hz = 100\nat_s = 0\nduration_s = 1\n',
     "faults.flood[0].channel"),
    ('[[faults.flood]]\nchannel = "FLEXARM_SAMPLE"\nkind = "noise"\nrate_hz = 100\nat_s = 0\nduration_s = 1\n',
     "faults.flood[0].kind"),
    ('[[faults.flood]]\nchannel = "FLEXARM_SAMPLE"\nkind = "garbage"\nat_s = 0\nduration_s = 1\n',
     "faults.flood[0].rate_hz: required"),
    ('[[faults.flood]]\nchannel = "can"\nkind = "garbage"\nrate_hz = 100\nat_s = 0\nduration_s = 1\n',
     "faults.flood[0].channel"),
    ('[[faults.flood]]\nchannel = "FLEXARM_SAMPLE"\nkind = "garbage"\nrate_hz = 100\nat_s = 0\nduration_s = 1\n'
     'burst = 3\n', "faults.flood[0].burst: unknown key"),
])
def test_bad_fault_and_safety_configuration_is_refused_naming_the_key(tmp_path: Path, text: str, key: str) -> None:
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text)
    for exe in (PLANT,) if "faults.sensor" in key else (PLANT, FIRMWARE):  # sensors: the plant's
        args = [str(exe), "--config", str(cfg)] + (["--log", str(tmp_path / "x.lcmlog")] if exe == PLANT else [])
        r = subprocess.run(args, capture_output=True, text=True, timeout=30)
        assert r.returncode == 2 and key in r.stderr, (exe.name, r.returncode, r.stderr)


def test_run_faults_file_is_added_to_the_configuration(tmp_path: Path) -> None:
    """`tools/flexarm run --faults FILE`: the file's [faults] join --config's document for the
    run (kept whole in the run directory as config.toml), detected as from the configuration."""
    faults = tmp_path / "freeze.toml"
    faults.write_text(sensor_fault("joint_angle[1]", "freeze", 0.5))
    base = tmp_path / "base.toml"
    base.write_text("[safety]\nhold_ticks = 5\n")
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, str(FRONT_DOOR), "run", "--out", str(out), "--no-report", "--duration", "3",
                        "--config", str(base), "--faults", str(faults)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    import tomllib
    merged = tomllib.loads((out / "config.toml").read_text())
    assert merged["faults"]["sensor"][0]["kind"] == "freeze" and merged["safety"]["hold_ticks"] == 5
    m = json.loads((out / "metrics.json").read_text())
    assert m["faults"]["injected"]["freeze"] == 500
    fw = [e for e in mode_events(out / "run.lcmlog") if e["source"] == 0]
    assert fw[1]["tick"] - fw[0]["tick"] == 5, fw  # the base's hold_ticks, not the default's


@pytest.mark.parametrize("text,why", [("[plant]\nsubsteps = 2\n", "only [faults] and [safety]"),
                                      ("[faults\n", "not valid TOML")])
def test_a_bad_faults_file_is_refused_before_anything_starts(tmp_path: Path, text: str, why: str) -> None:
    faults = tmp_path / "bad.toml"
    faults.write_text(text)
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, str(FRONT_DOOR), "run", "--out", str(out), "--faults", str(faults)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode != 0 and why in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert not out.exists(), "nothing started, no run directory"


def test_a_run_that_never_settles_writes_strict_json_and_says_so(tmp_path: Path) -> None:
    """A biased strain gauge (a persistent 10 mm step on eta1, consistent after its onset)
    keeps the payload from settling: metrics.json still parses as strict JSON (the settle time
    is null, not a bare NaN) and the summary says it never settles."""
    cfg = tmp_path / "step.toml"
    cfg.write_text('[[faults.sensor]]\nchannel = "modal_coord[0]"\nkind = "step"\nstart_s = 0.5\nvalue = 0.01\n')
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, str(FRONT_DOOR), "run", "--out", str(out), "--no-report", "--duration", "3",
                        "--config", str(cfg)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]

    def no_constants(name: str) -> None:
        raise AssertionError(f"metrics.json holds {name}: not JSON")
    m = json.loads((out / "metrics.json").read_text(), parse_constant=no_constants)
    assert m["tracking"]["t_settle_1mm_s"] is None
    assert "never settles to 1 mm" in r.stdout + r.stderr
