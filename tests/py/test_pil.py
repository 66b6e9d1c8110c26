"""Tests of the Cortex-M7 image, `tools/flexarm pil replay` and `pil run` (docs/target.md): the
core cross-built for arm-none-eabi (build/m7) runs bare metal under QEMU's mps2-an500 and steps a
fresh `tools/flexarm sim --duration 3` run's samples; in `pil run` it computes the flight cycle of
a lockstep SIL run over LCM (the host firmware's --cycle-image), whose log must be the host
firmware's run's, with sensor and message faults too.

Bit identity with the host is required: the core computes its elementary functions itself
(firmware/core/math/, docs/determinism.md) and Eigen runs scalar on both sides, so the image
and the host compute the same bits. The size and stack budgets are test limits here; the measured figures are
in README.md ("The core on a Cortex-M7"). Skipped, loudly, without the Arm toolchain or QEMU.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from support.paths import FIRMWARE, FRONT_DOOR, REPO
from support.front_door import front_door

from flexarm_py.target import replay as pil_replay  # noqa: E402  (standard library at import; numpy inside the venv)

TEXT_BUDGET = 64 * 1024       # .text of the image
RAM_BUDGET = 16 * 1024        # .data + .bss of the image
STEP_STACK_BUDGET = 8 * 1024  # one step, measured and static
FRAME_SHARE_BUDGET = 0.10     # of a 1 kHz frame at 480 MHz, CPI 1

pytestmark = pytest.mark.skipif(pil_replay.tools_missing() is not None,
                                reason=f"the Cortex-M7 image cannot be built or run here: {pil_replay.tools_missing()}")




@pytest.fixture(scope="module")
def sim_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("pil") / "sim3"
    r = front_door("sim", "--duration", "3", "--out", str(out))
    assert r.returncode == 0, r.stderr
    return out


@pytest.fixture(scope="module")
def result(sim_run: Path) -> tuple[int, dict[str, Any], str]:
    out = sim_run.parent / "pil.json"
    r = front_door("pil", "replay", str(sim_run), "--json", str(out))
    assert "Traceback" not in r.stderr, r.stderr
    assert out.exists(), f"exit {r.returncode}\n{r.stdout}\n{r.stderr}"
    return r.returncode, json.loads(out.read_text()), r.stdout + r.stderr


def test_the_image_replays_every_command_and_agrees_with_the_host(result: tuple[int, dict[str, Any], str]) -> None:
    rc, res, text = result
    assert res["target"] == "cortex-m7" and res["board"] == "mps2-an500"
    assert res["commands"] == 3000 and res["unverified_commands"] == 0, text
    assert res["identical"] and rc == 0 and res["max_abs_diff"] == 0.0, text
    assert res["first_mismatch_tick"] is None and res["max_rel_diff"] == 0.0


def test_size_and_stack_are_within_their_budgets(result: tuple[int, dict[str, Any], str]) -> None:
    _, res, _ = result
    image, stack = res["size"]["image"], res["stack"]
    assert image["text"] < TEXT_BUDGET, image
    assert image["data"] + image["bss"] < RAM_BUDGET, image
    assert 0 < res["size"]["core"]["text"] < image["text"]
    assert 0 < stack["step_measured"] < STEP_STACK_BUDGET, stack
    assert stack["step_static"]["bytes"] < STEP_STACK_BUDGET, stack["step_static"]
    assert stack["used"] < stack["size"], stack
    # The paint confirms the call graph: the measured step is the static worst case plus at most
    # one SysTick exception frame (26 words with the FP context, and the handler's own frame).
    assert stack["step_static"]["bytes"] - 64 <= stack["step_measured"] <= stack["step_static"]["bytes"] + 128, stack


def test_a_step_takes_a_small_share_of_the_frame(result: tuple[int, dict[str, Any], str]) -> None:
    _, res, _ = result
    ins = res["instructions"]
    assert ins["icount_shift"] == 0 and ins["instructions_per_systick_count"] == 40.0
    assert 1000 < ins["instructions_per_step_min"] <= ins["instructions_per_step_mean"] <= ins["instructions_per_step_max"]
    assert ins["frame_share_max"] < FRAME_SHARE_BUDGET, ins
    assert ins["emulated_frame_overruns"] == 0


def test_the_image_links_no_heap_exceptions_or_rtti() -> None:
    """The post-link check of firmware/target/check_image.cmake, run on the built image: clean
    here, and a planted reference to the heap fails it."""
    build = REPO / "build" / "m7"
    image = build / pil_replay.IMAGE
    assert image.exists(), "build/m7 not built (the pil replay fixture builds it)"
    check = REPO / "firmware" / "target" / "check_image.cmake"
    ok = subprocess.run(["cmake", "-DNM=arm-none-eabi-nm", f"-DIMAGE={image}", "-P", str(check)],
                        capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr
    planted = Path(str(image) + ".planted")
    shutil.copy(image, planted)
    r = subprocess.run(["arm-none-eabi-objcopy", "--add-symbol", "malloc=0x100,global,function", str(planted)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    bad = subprocess.run(["cmake", "-DNM=arm-none-eabi-nm", f"-DIMAGE={planted}", "-P", str(check)],
                         capture_output=True, text=True)
    assert bad.returncode != 0 and "malloc" in bad.stderr, bad.stderr
    assert not planted.exists()  # removed, so a failed build stays failed


def test_the_image_cycle_allocates_nothing_in_steady_state(result: tuple[int, dict[str, Any], str]) -> None:
    """The host's side of the cycle on the image (fsw/image_cycle.hpp), counted by the malloc
    interposer of the gtest test_image_cycle_no_allocation, run here on the built image: nothing
    allocated over 2000 steps, and every command the in-process cycle's, bit for bit."""
    binary = REPO / "build" / "release" / "tests" / "cpp" / "test_image_cycle_no_allocation"
    image = REPO / "build" / "m7" / pil_replay.IMAGE
    assert binary.exists() and image.exists(), (binary, image)
    r = subprocess.run([str(binary)], capture_output=True, text=True, timeout=300,
                       env={**os.environ, "FLEXARM_M7_IMAGE": str(image)})
    assert r.returncode == 0 and "[  PASSED  ] 1 test." in r.stdout and "SKIPPED" not in r.stdout, r.stdout + r.stderr


def test_the_image_flies_the_runs_safety_policy_and_refuses_a_file_without_one(tmp_path: Path) -> None:
    """The image's flight cycle takes the run's [safety] from the policy record ahead of the
    samples (flexarm_pil_policy, the flight software's reader): its fields are the configured ones,
    a bad [safety] is refused naming the key, and a samples file without the record stops the
    image with exit 2 and the reason."""
    import struct

    from flexarm_py.errors import FlexarmError

    release = REPO / "build" / "release"
    cfg = tmp_path / "safety.toml"
    cfg.write_text("[safety]\nhold_ticks = 7\nrecover_ticks = 3\nfreeze_ticks = 40\n"
                   "[safety.limits]\njoint_angle_rad = [6.0, 0.5]\n")
    rec = pil_replay.policy_record(release, cfg)
    assert len(rec) == (26 + 178) * 8  # the policy record, then the maneuver record (none: the circle)
    words = struct.unpack("<Qqqq22d", rec[:26 * 8])
    assert words[:4] == (0x314C4F5058454C46, 7, 3, 40), words[:4]
    assert words[4 + 2 * 4:6 + 2 * 4] == (6.0, 0.5), words  # SensorGroup::kJointAngle
    assert pil_replay.policy_record(release, None, "") != rec  # the defaults differ
    cfg.write_text("[safety]\nhold_ticks = -1\n")
    with pytest.raises(FlexarmError, match="hold_ticks") as e:
        pil_replay.policy_record(release, cfg)
    assert e.value.exit_code == pil_replay.BAD_INPUT
    image = REPO / "build" / "m7" / pil_replay.IMAGE
    assert image.exists(), "build/m7 not built (the pil replay fixture builds it)"
    tool = subprocess.run([str(release / pil_replay.POLICY_TOOL)], capture_output=True, text=True)
    assert tool.returncode == 2 and "usage: flexarm_pil_policy CONFIG OUT" in tool.stderr, tool.stderr
    sample = b"\0" * 8 * 21  # one sample record
    inconsistent = struct.pack("<Qqqq22d", 0x314C4F5058454C46, 10, 10, 5, *words[4:])  # freeze_ticks <= hold_ticks
    for name, data in (("none", sample), ("inconsistent", inconsistent + sample)):
        (tmp_path / "samples.bin").write_bytes(data)
        r = subprocess.run(pil_replay.qemu_argv(image, "samples.bin", "commands.bin"), cwd=tmp_path,
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=60)
        assert r.returncode == 2 and "no valid policy record" in r.stdout, (name, r.stdout)


def test_a_run_of_another_controller_is_refused_with_the_reason(tmp_path: Path) -> None:
    out = tmp_path / "smc"
    r = front_door("sim", "--duration", "0.2", "--controller", "smc", "--out", str(out))
    assert r.returncode == 0, r.stderr
    p = front_door("pil", "replay", str(out))
    assert p.returncode == pil_replay.BAD_INPUT, p.stdout + p.stderr
    assert "controller=smc" in p.stderr and "Traceback" not in p.stderr
    # One line (besides the build's, when FLEXARM_VERBOSE shows it, as `tools/flexarm test` does).
    said = [x for x in p.stderr.strip().splitlines() if not x.startswith(("+ ", "ninja: "))]
    assert len(said) == 1, p.stderr


def test_a_run_at_another_whole_rate_replays_and_a_fractional_one_is_refused(tmp_path: Path) -> None:
    """The image is given the run's control rate (RATE_HZ): a 500 Hz run replays bit for bit; a
    rate that is not a whole number of hertz is refused with the reason."""
    for rate in ("500.0", "333.5"):
        r = front_door("sim", "--duration", "0.5", "--set", f"scenario.rate_hz={rate}", "--out", str(tmp_path / rate))
        assert r.returncode == 0, r.stderr
    p = front_door("pil", "replay", str(tmp_path / "500.0"), "--json", str(tmp_path / "500.json"))
    res = json.loads((tmp_path / "500.json").read_text())
    assert p.returncode == 0 and res["identical"] and res["rate_hz"] == 500 and res["commands"] == 250, p.stderr
    p = front_door("pil", "replay", str(tmp_path / "333.5"))
    assert p.returncode == pil_replay.BAD_INPUT and "rate_hz = 333.5 is not a whole number of hertz" in p.stderr, p.stderr


def test_a_missing_log_is_bad_input(tmp_path: Path) -> None:
    p = front_door("pil", "replay", str(tmp_path / "nothing"))
    assert p.returncode == pil_replay.BAD_INPUT and "no such log file" in p.stderr, p.stderr


def test_help_names_the_target() -> None:
    p = front_door("pil", "replay", "--help")
    assert p.returncode == 0 and "mps2-an500" in p.stdout and "--json" in p.stdout


def pil_run(tmp_path: Path, *args: str) -> tuple[subprocess.CompletedProcess[str], dict[str, Any]]:
    out = tmp_path / "loop"
    r = front_door("pil", "run", "--out", str(out), *args)
    res = json.loads((out / "pil_run.json").read_text()) if (out / "pil_run.json").exists() else {}
    return r, res


def test_the_image_flies_the_closed_loop_and_its_log_is_the_host_firmwares(tmp_path: Path) -> None:
    """The image computing the cycle of a lockstep SIL run: the same log_digest as the host
    firmware's lockstep run over LCM of the same configuration (pil run's reference), and as the
    in-process run (`flexarm sim`, run here apart)."""
    r, res = pil_run(tmp_path, "--duration", "2")
    assert r.returncode == 0, r.stdout + r.stderr
    assert res["target"] == "cortex-m7" and res["ticks"] == 2000 and res["commands"] == 2000, res
    assert res["identical"] is True and res["log_digest"] == res["host_log_digest"], res
    sim = tmp_path / "sim"
    h = front_door("sim", "--duration", "2", "--out", str(sim))
    assert h.returncode == 0, h.stderr
    assert json.loads((sim / "metrics.json").read_text())["log_digest"] == res["log_digest"]
    bridge = json.loads((tmp_path / "loop" / "pil_bridge.json").read_text())
    assert bridge["steps"] == 2000 and bridge["trailer"]["steps"] == 2000 and bridge["exit_code"] == 0, bridge
    assert res["instructions"]["frame_share_max"] < FRAME_SHARE_BUDGET, res["instructions"]
    # The image's [safety] policy record, as the ground tool writes it (its fields: the faulted test).
    assert (tmp_path / "loop" / "pil_policy.bin").stat().st_size == (26 + 178) * 8


FAULTED = """
[[faults.sensor]]
channel = "joint_angle[1]"
kind = "nan"
start_s = 0.5
duration_s = 0.05

[faults]
drop_rate = 0.02
corrupt_rate = 0.01
delay_rate = 0.01
duplicate_rate = 0.01
reorder_rate = 0.01
seed = 3

[safety]
hold_ticks = 7          # not the defaults: the image must fly the policy the firmware sent it
recover_ticks = 5
"""


def test_a_faulted_closed_loop_on_the_image_is_the_host_firmwares(tmp_path: Path) -> None:
    """Sensor and message faults: the image's cycle holds, goes safe and recovers as the host's
    does, tick for tick: the same log_digest, the same mode events and the same [safety] counts."""
    cfg = tmp_path / "faults.toml"
    cfg.write_text(FAULTED)
    r, res = pil_run(tmp_path, "--duration", "2", "--config", str(cfg))
    assert r.returncode == 0, r.stdout + r.stderr
    assert res["identical"] is True, res
    fw = res["modes"]["firmware"]
    assert fw["safe_entries"] >= 1 and fw["recoveries"] >= 1 and fw["invalid_samples"] >= 40, fw
    injected = res["faults"]["injected"]
    assert injected.get("sample_drop", 0) > 0 and injected.get("command_drop", 0) > 0, injected
    loop, host = (json.loads((tmp_path / "loop" / d / "firmware_stats.json").read_text())["safety"]
                  for d in (".", "host"))
    assert loop == host, (loop, host)
    import struct
    policy = struct.unpack("<Qqqq22d", (tmp_path / "loop" / "pil_policy.bin").read_bytes()[:26 * 8])
    assert policy[:3] == (0x314C4F5058454C46, 7, 5), policy[:4]
    from support.faults import mode_events
    events = [mode_events(tmp_path / "loop" / d / "run.lcmlog") for d in (".", "host")]
    for source in (0, 1):  # the firmware's and the plant's, each in its order (they interleave by timing)
        loop_events, host_events = ([e for e in ev if e["source"] == source] for ev in events)
        assert loop_events == host_events and loop_events, source


def test_a_closed_loop_that_fails_its_requirements_says_so(tmp_path: Path) -> None:
    """Bit-identical to the host, and the run fails a [requirements] bound: exit 8 naming it, as
    `flexarm run` would (the identity is not the run's verdict)."""
    cfg = tmp_path / "req.toml"
    cfg.write_text('[requirements]\ntight = { metric = "eta1_mm", stat = "rms", max = 1e-9 }\n')
    r, res = pil_run(tmp_path, "--duration", "1", "--config", str(cfg), "--no-reference")
    assert r.returncode == 8 and "requirements failed: tight" in r.stderr, r.stderr
    assert res["log_digest"], res


def test_a_configured_plant_flies_with_the_image(tmp_path: Path) -> None:
    """The plant's configuration reaches the closed loop (another digest), the commands still the host's."""
    r, res = pil_run(tmp_path, "--duration", "1", "--set", "plant.arm.payload_mass_kg=6.0")
    assert r.returncode == 0, r.stdout + r.stderr
    assert res["identical"] is True, res
    default = pil_run(tmp_path / "default", "--duration", "1", "--no-reference")[1]
    assert default["identical"] is None and default["log_digest"] != res["log_digest"]


def test_a_multi_segment_maneuver_is_bit_identical_on_the_image(tmp_path: Path) -> None:
    """The library's stowage transfer (hold, min_jerk, hold: config/scenarios/stowage.toml): its
    samples replayed on the image give every command of the in-process run bit for bit, and the
    image flying the closed loop gives the host firmware's log_digest and the in-process run's;
    the maneuver record carries its three segments."""
    sim = tmp_path / "sim"
    h = front_door("sim", "--duration", "3", "--scenario", "stowage", "--out", str(sim))
    assert h.returncode == 0, h.stderr
    out = tmp_path / "replay.json"
    r = front_door("pil", "replay", str(sim), "--json", str(out))
    assert r.returncode == 0, r.stdout + r.stderr
    rep = json.loads(out.read_text())
    assert rep["identical"] is True and rep["commands"] == 3000, rep
    r, res = pil_run(tmp_path, "--duration", "3", "--scenario", "stowage")
    assert r.returncode == 0, r.stdout + r.stderr
    assert res["identical"] is True and res["ticks"] == 3000, res
    assert res["log_digest"] == json.loads((sim / "metrics.json").read_text())["log_digest"]
    import struct
    maneuver = (tmp_path / "loop" / "pil_policy.bin").read_bytes()[26 * 8:]
    magic, count, kind0, kind1 = struct.unpack_from("<QqQ", maneuver) + struct.unpack_from("<Q", maneuver, 8 * 13)
    assert (magic, count, kind0, kind1) == (0x314E414D58454C46, 3, 0, 1)  # "FLEXMAN1", hold then min_jerk
    # Not the paper's circle: the maneuver changed what flew.
    assert res["log_digest"] != pil_run(tmp_path / "paper", "--duration", "3", "--no-reference")[1]["log_digest"]


@pytest.mark.parametrize("args,config,why", [
    (("--set", "controller.arm.link3_EI_Nm2=100.0"), "", "controller.arm.link3_EI_Nm2"),
    ((), '[[faults.process]]\ntarget = "firmware"\nkind = "kill"\nat_s = 0.5\n', "[[faults.process]]"),
])
def test_a_closed_loop_the_image_cannot_fly_is_refused_before_it_starts(tmp_path: Path, args: tuple[str, ...],
                                                                        config: str, why: str) -> None:
    if config:
        (tmp_path / "config.toml").write_text(config)
        args = (*args, "--config", str(tmp_path / "config.toml"))
    r, _ = pil_run(tmp_path, "--duration", "1", *args)
    assert r.returncode == pil_replay.BAD_INPUT and why in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert not (tmp_path / "loop").exists()


@pytest.mark.parametrize("args,config,why", [
    (("--clock", "realtime"), "", "lockstep only"),
    (("--transport", "can"), "", "over LCM only"),
    (("--controller", "smc"), "", "the paper's controller"),
    ((), "[scenario]\ntraj_omega_rad_s = 1.0\n", "on a maneuver or the paper's circle, not this configuration's "
                                                 "(controller=ntsmc"),
])
def test_the_firmware_refuses_a_cycle_the_image_cannot_fly(tmp_path: Path, args: tuple[str, ...], config: str,
                                                           why: str) -> None:
    """--cycle-image with a configuration the image does not compute: exit 2 at --check-config,
    before QEMU or a bus is touched."""
    cfg = tmp_path / "config.toml"
    cfg.write_text(config)
    r = subprocess.run([str(FIRMWARE), "--check-config", "--config", str(cfg), "--cycle-image",
                        str(REPO / "build" / "m7" / pil_replay.IMAGE), *args], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and why in r.stderr, r.stderr


@pytest.mark.parametrize("args,why", [
    (("--cycle-image", "/etc/hostname"), "Cortex-M7 image"),
    (("--cycle-image", str(REPO / "build" / "m7" / pil_replay.IMAGE), "--qemu", "/nonexistent/qemu"), "cannot start"),
])
def test_an_image_that_cannot_run_ends_the_firmware_with_the_reason(args: tuple[str, ...], why: str) -> None:
    """Not an image, or no QEMU: exit 4 (transport) with the reason, at boot, before any sample."""
    r = subprocess.run([str(FIRMWARE), *args, "--peer-timeout", "1"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 4 and why in r.stderr and "image" in r.stderr, r.stderr


def test_an_image_that_dies_mid_run_ends_the_run_with_the_reason(tmp_path: Path) -> None:
    """QEMU killed while the loop flies: the firmware's cycle fails (exit 4 naming the image), the
    run ends, and `pil run` exits 3 with the reason; nothing says ok."""
    import time
    out = tmp_path / "loop"
    p = subprocess.Popen([sys.executable, str(FRONT_DOOR), "pil", "run", "--duration", "30", "--no-reference",
                          "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    killed = False
    end = time.monotonic() + 60
    while not killed and time.monotonic() < end and p.poll() is None:
        time.sleep(0.5)
        for pid in os.listdir("/proc"):
            try:
                cmd = (Path("/proc") / pid / "cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            if cmd[0].endswith(b"qemu-system-arm") and any(b"flexarm-cycle-" in a for a in cmd):
                os.kill(int(pid), 9)  # the image's QEMU, started by the run's firmware
                killed = True
    _, err = p.communicate(timeout=120)
    assert killed, "no QEMU of the run was seen"
    assert p.returncode == pil_replay.UNRUNNABLE, err
    assert "flexarm firmware: error: the Cortex-M7 image: it" in err and "QEMU killed by signal 9" in err, err
    assert "Traceback" not in err, err
    assert not (out / "pil_run.json").exists()
    assert json.loads((out / "status.json").read_text())["exit_codes"]["firmware"] == 4


HOSTILE = r'''
import os, sys, time, zlib
sys.path.insert(0, sys.argv[1])
import lcm
from flexarm import actuator_cmd_t, sensor_sample_t
lc = lcm.LCM(sys.argv[2])
seen = {"tick": -1}
lc.subscribe("FLEXARM_SAMPLE", lambda ch, d: seen.update(tick=max(seen["tick"], sensor_sample_t.decode(d).tick)
                                                         if len(d) == len(sensor_sample_t().encode()) else seen))
end = time.monotonic() + 30
while seen["tick"] < 100 and time.monotonic() < end:
    lc.handle_timeout(10)
def sealed(b):
    return b[:-4] + zlib.crc32(b[:-4]).to_bytes(4, "big")
other = sensor_sample_t(); other.run_id = 12345; other.epoch = 7; other.tick = 1; other.t_s = 0.001
sent = 0
for i in range(200):
    for ch, data in (("FLEXARM_SAMPLE", sealed(os.urandom(64 + i % 200))),       # garbage with a valid CRC
                     ("FLEXARM_SAMPLE", sealed(actuator_cmd_t().encode())),       # another type
                     ("FLEXARM_SAMPLE", sealed(other.encode())),                  # another run's sample
                     ("FLEXARM_RUN_CONTROL", os.urandom(40))):                    # undecodable run control
        lc.publish(ch, data); sent += 1
    time.sleep(0.001)
print("SENT", sent)
'''


def test_the_closed_loop_survives_hostile_messages_on_its_channels(tmp_path: Path) -> None:
    """Another sender in the namespace seals garbage, messages of another type and another run's
    samples with valid CRCs: the host firmware's link counts and drops them, and the loop computes
    the host's run."""
    from support.paths import LCM_PY
    from flexarm_py.supervisor import network
    name = f"flexarm-pil-{os.getpid()}"
    up = front_door("netns", "up", name)
    assert up.returncode == 0, up.stderr
    try:
        (tmp_path / "hostile.py").write_text(HOSTILE)
        hostile = subprocess.Popen(["ip", "netns", "exec", name, sys.executable, str(tmp_path / "hostile.py"),
                                    str(LCM_PY), network.LCM_URL], stdout=subprocess.PIPE, text=True)
        r, res = pil_run(tmp_path, "--duration", "3", "--netns", name)
        out, _ = hostile.communicate(timeout=60)
    finally:
        front_door("netns", "down", name)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "SENT 800" in out, out
    assert res["identical"] is True, res
    bridge = json.loads((tmp_path / "loop" / "pil_bridge.json").read_text())
    # Counted while the run lasted (on 2 shared cores some come after its end).
    assert bridge["rejected_samples"] >= 20 and bridge["foreign_messages"] >= 10, bridge
    assert bridge["control_rejected"] >= 10 and bridge["steps"] == 3000, bridge


def test_pil_run_help() -> None:
    p = front_door("pil", "run", "--help")
    assert p.returncode == 0 and "pil_run.json" in p.stdout and "--set" in p.stdout


# --- docs/target.md's commands and figures are what runs ------------------------------------

def _by_hand_block() -> list[str]:
    """The shell lines of docs/target.md's "By hand:" block (continuations joined, comments cut)."""
    doc = (REPO / "docs" / "target.md").read_text()
    start = doc.index("```sh\n", doc.index("By hand:")) + len("```sh\n")
    text = doc[start:doc.index("```", start)].replace("\\\n", " ")
    return [line.split("#")[0].strip() for line in text.splitlines() if line.split("#")[0].strip()]


def test_the_documented_m7_build_is_the_tools_and_runs_as_written() -> None:
    """docs/target.md's by-hand cmake and ninja lines configure build/m7 with the arguments
    tools/flexarm_py/dev/build.py uses (the toolchain file as an absolute path), and run as written
    from the repository root."""
    import shlex
    from flexarm_py.dev import build
    lines = _by_hand_block()
    assert len(lines) == 2 and lines[1] == "ninja -C build/m7", lines
    doc_args = [a.replace("$PWD", str(REPO)) for a in shlex.split(lines[0])]
    for flag in ("-S", "-B"):
        i = doc_args.index(flag)
        doc_args[i + 1] = str(REPO / doc_args[i + 1])
    tools_args = build._configure_args(build._tree("m7"))
    assert sorted(doc_args) == sorted(tools_args), (doc_args, tools_args)
    for line in lines:  # build/m7 is the tools' tree: configured the same way, a no-op when built
        r = subprocess.run(["bash", "-c", line], cwd=REPO, capture_output=True, text=True, timeout=1200)
        assert r.returncode == 0, f"{line}: exit {r.returncode}\n{r.stdout[-2000:]}{r.stderr[-2000:]}"


def test_the_documented_pil_replay_commands_are_valid() -> None:
    """The sim command docs/target.md shows before a replay gives the --out it requires."""
    doc = (REPO / "docs" / "target.md").read_text()
    import re
    sims = re.findall(r"tools/flexarm sim [^\n`]*", doc)
    assert sims and all("--out " in c for c in sims), sims

TARGET_MD = REPO / "docs" / "target.md"


def _n(x: float) -> str:
    """An integer as docs/target.md writes it: thousands separated by a space (6 000, 33 600)."""
    return f"{int(round(x)):,}".replace(",", " ")


def _built_column(doc: str, row: str) -> str:
    """The "-O2 (built)" cell of the Figures table's row whose first cell starts with `row`."""
    for line in doc.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.startswith("|") and cells[0].startswith(row):
            return cells[1]
    raise AssertionError(f"docs/target.md: no Figures row {row!r}")


def doc_figures_mismatches(doc: str, res: dict[str, Any]) -> list[str]:
    """Each figure of docs/target.md's "Figures" (the built column, the stack path, the SysTick
    count) that is not what `pil replay --json` of the 3 s paper run gives: "what: doc / json"."""
    import re
    ins, stack, size = res["instructions"], res["stack"], res["size"]
    steps = res["commands"]
    want = {
        "image .text / .data / .bss": f"{_n(size['image']['text'])} / {_n(size['image']['data'])} / "
                                      f"{_n(size['image']['bss'])} B",
        "the core's libraries": f"{_n(size['core']['text'])} / {_n(size['core']['data'])} / {_n(size['core']['bss'])} B",
        "instructions per step, mean (min, max)": f"{_n(ins['instructions_per_step_mean'])} "
                                                  f"({_n(ins['instructions_per_step_min'])}, "
                                                  f"{_n(ins['instructions_per_step_max'])})",
        "at 480 MHz, CPI 1: one step": f"{ins['instructions_per_step_mean'] * ins['assumed_cpi'] / 480.0:.1f} us, "
                                       f"{100 * ins['frame_share_mean']:.2f} % of a 1 kHz frame",
        "stack of one step: static worst case": f"{_n(stack['step_static']['bytes'])} B",
        "stack of one step: measured": f"{_n(stack['step_measured'])} B",
        "whole stack while stepping": f"{_n(stack['used'])} B",
        "replay: commands compared, bit-identical, max relative difference":
            f"{_n(res['commands'])}, {_n(res['commands'] if res['identical'] else 0)}, {res['max_rel_diff']:g}",
    }
    bad = [f"{row}: {_built_column(doc, row)!r} / {v!r}" for row, v in want.items() if _built_column(doc, row) != v]
    if f"of {_n(stack['size'])} |" not in doc:
        bad.append(f"stack size: not 'of {_n(stack['size'])}'")
    path = re.search(r"The path is\s+(.*?)\.\s", doc, re.S)
    frames = [int(x.replace(" ", "")) for x in re.findall(r"\((\d[\d ]*) B\)", path.group(1))] if path else []
    if frames != list(stack["step_static"]["frames"]) or sum(frames) != stack["step_static"]["bytes"]:
        bad.append(f"the stack path's frames: {frames} / {stack['step_static']['frames']}")
    painted = re.search(r"The painted stack measures (\d+) B more", doc)
    if not painted or int(painted.group(1)) != stack["step_measured"] - stack["step_static"]["bytes"]:
        bad.append(f"the painted stack's excess: {painted.group(1) if painted else None} / "
                   f"{stack['step_measured'] - stack['step_static']['bytes']}")
    counts = re.search(r"([\d ]+) SysTick counts over the (\d[\d ]*) steps", doc)
    total = ins["instructions_per_step_mean"] * steps / ins["instructions_per_systick_count"]
    if not counts or counts.group(1).strip() != _n(total) or counts.group(2) != _n(steps):
        bad.append(f"the SysTick count: {counts.group(0) if counts else None} / {_n(total)} over {_n(steps)} steps")
    return bad


def test_the_figures_of_docs_target_md_are_the_commands(result: tuple[int, dict[str, Any], str]) -> None:
    """docs/target.md's figures (the built column, the stack path and its sum, the SysTick count)
    are what `tools/flexarm pil replay --json` prints for the 3 s paper run, so they cannot drift."""
    _, res, _ = result
    assert doc_figures_mismatches(TARGET_MD.read_text(), res) == []


def readme_figures_mismatches(readme: str, res: dict[str, Any]) -> list[str]:
    """The README's table "Measured on the 3 s paper run": each cell that is not what `pil replay
    --json` of the 3 s paper run gives."""
    ins, stack, size = res["instructions"], res["stack"], res["size"]
    want = [
        f"| image .text / .data / .bss | {_n(size['image']['text'])} / {_n(size['image']['data'])} / "
        f"{_n(size['image']['bss'])} B |",
        f"| {_n(size['core']['text'])} / {_n(size['core']['data'])} / {_n(size['core']['bss'])} B |",
        f"| {_n(stack['step_static']['bytes'])} / {_n(stack['step_measured'])} B (",
        f"| mean {_n(ins['instructions_per_step_mean'])}, max {_n(ins['instructions_per_step_max'])} |",
        f"| {ins['instructions_per_step_mean'] * ins['assumed_cpi'] / 480.0:.1f} us: "
        f"{100 * ins['frame_share_mean']:.2f} % of a 1 kHz frame |",
        f"| {res['commands']} compared, all bit-identical" if res["identical"] else "| (not identical)",
    ]
    return [w for w in want if w not in readme]


def test_the_figures_of_the_readme_are_the_commands(result: tuple[int, dict[str, Any], str]) -> None:
    readme = (REPO / "README.md").read_text()
    _, res, _ = result
    assert readme_figures_mismatches(readme, res) == []
    mean = res["instructions"]["instructions_per_step_mean"]
    drifted = readme.replace(f"mean {_n(mean)},", f"mean {_n(mean + 1)},", 1)
    assert drifted != readme and readme_figures_mismatches(drifted, res)  # a drift is caught


def test_a_drifted_figure_of_docs_target_md_is_caught(result: tuple[int, dict[str, Any], str]) -> None:
    _, res, _ = result
    doc = TARGET_MD.read_text()
    static = _n(res["stack"]["step_static"]["bytes"])
    drifted = doc.replace(f"| {static} B |", f"| {_n(res['stack']['step_static']['bytes'] + 928)} B |", 1)
    assert drifted != doc
    assert any(m.startswith("stack of one step: static") for m in doc_figures_mismatches(drifted, res))
    old_path = doc.replace("(864 B)", "(1 792 B)", 1) if "(864 B)" in doc else doc.replace(" B) →", "0 B) →", 1)
    assert any(m.startswith("the stack path") for m in doc_figures_mismatches(old_path, res))
