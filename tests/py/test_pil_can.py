"""`tools/flexarm pil replay` of runs over the arm's CAN bus (docs/target.md, "CAN runs"): a
lockstep CAN run's logged samples (FD at 1 kHz, classical at 250 Hz) stepped by the Cortex-M7
image under QEMU, its commands through the C++ CAN codec
(build/release/firmware/flexarm_pil_can_commands), bit for bit against the recorded ones, and the
same count as the host's `tools/flexarm replay` of the run.

What the replay feeds the image: the plant logs FLEXARM_SAMPLE as its SampleAssembler (the
flight computer's) decodes the state frames it sends. Proven here from the raw traffic: the
run's FLEXARM_CAN frames, assembled by the C++ codec (`flexarm_can_probe recv --stdin`, the
probe of the CAN interop tests), give the logged samples bit for bit, and in the FD profile
those are float32 values widened to double, not the sensors' doubles.

An altered log (a sample the flight computer did not step, a command it did not send) is caught,
its first differing tick named; the runs the image cannot reproduce are refused with the reason.
Skipped without the Arm toolchain or QEMU, or where no private network namespace can be made.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zlib
from pathlib import Path
from typing import Any, Callable

import pytest

from support.paths import BUILD_DIR, LCM_PY
from support.front_door import front_door
PROBE = BUILD_DIR / "tests" / "cpp" / "flexarm_can_probe"
sys.path.insert(0, str(LCM_PY))

from flexarm_py.can import dbc as can_dbc  # noqa: E402
from flexarm_py.target import replay as pil_replay  # noqa: E402

lcm = pytest.importorskip("lcm")
np = pytest.importorskip("numpy")
flexarm_types = pytest.importorskip("flexarm")

DURATION_S = "2.5"
TICKS = 2500
CLASSIC_TICKS = 625  # 2.5 s at 250 Hz
# The classical profile runs at 250 Hz (docs/can.md). The sample monitor's jump limits are per
# tick, so at four times the paper's tick they are four times the defaults
# (firmware/config/safety_config.hpp): with the defaults the fault-free run's first sample
# after the start "jumps" and the firmware holds it, which no replay reproduces.
CLASSIC_CONFIG = """[scenario]
rate_hz = 250.0

[transport]
kind = "can"

[transport.can]
profile = "classic"

[safety.limits]
base_position_m = [100.0, 0.04]
base_attitude_rad = [3.2, 0.04]
base_speed_mps = [1.0, 0.04]
base_rate_radps = [2.0, 0.2]
joint_angle_rad = [6.3, 0.08]
joint_rate_radps = [5.0, 0.8]
modal_coord_m = [0.05, 0.008]
modal_rate_mps = [1.0, 0.2]
grip_force_N = [200.0, 80.0]
hook_pos_m = [5.0, 0.04]
hook_rate_mps = [1.0, 0.2]
"""
ALTERED_TICK = 1234
SAMPLE_FIELDS = [name for name, _ in pil_replay.SAMPLE_FIELDS]


def _netns_problem() -> str:
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        return "`unshare` or `ip` not installed"
    cmd = ["unshare", "-n"] if os.geteuid() == 0 else ["unshare", "-rn"]  # as runs/sil.py netns_prefix
    r = subprocess.run([*cmd, "true"], capture_output=True, text=True, timeout=20)
    return "" if r.returncode == 0 else f"`{' '.join(cmd)}` failed: {r.stderr.strip()}"


pytestmark = [
    pytest.mark.skipif(pil_replay.tools_missing() is not None,
                       reason=f"the Cortex-M7 image cannot be built or run here: {pil_replay.tools_missing()}"),
]




def can_run_of(tmp: Path, name: str, *args: str) -> Path:
    problem = _netns_problem()
    if problem:
        pytest.skip(f"no private network namespace here: {problem}")
    out = tmp / name
    r = front_door("run", "--transport", "can", "--duration", DURATION_S, "--out", str(out), "--no-report", *args)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-4000:]
    return out


@pytest.fixture(scope="module")
def fd_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return can_run_of(tmp_path_factory.mktemp("pil_can"), "fd")


@pytest.fixture(scope="module")
def classic_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("pil_can_classic")
    (tmp / "classic.toml").write_text(CLASSIC_CONFIG)
    return can_run_of(tmp, "classic", "--config", str(tmp / "classic.toml"))


def replays(run: Path, json_out: Path) -> tuple[subprocess.CompletedProcess[str], dict[str, Any],
                                                subprocess.CompletedProcess[str], dict[str, Any]]:
    """`pil replay` and the host's `replay` of run, with their JSON results."""
    p = front_door("pil", "replay", str(run), "--json", str(json_out.with_suffix(".pil.json")))
    h = front_door("replay", str(run), "--json", str(json_out.with_suffix(".host.json")))
    for r in (p, h):
        assert "Traceback" not in r.stderr, r.stderr
    pj = json.loads(json_out.with_suffix(".pil.json").read_text()) if json_out.with_suffix(".pil.json").exists() else {}
    hj = json.loads(json_out.with_suffix(".host.json").read_text()) if json_out.with_suffix(".host.json").exists() else {}
    return p, pj, h, hj


def test_a_can_fd_run_replays_on_the_image_bit_for_bit_as_on_the_host(fd_run: Path) -> None:
    p, pj, h, hj = replays(fd_run, fd_run.parent / "fd")
    assert p.returncode == 0, p.stdout + p.stderr
    assert h.returncode == 0, h.stdout + h.stderr
    assert pj["transport"] == "can fd" and pj["identical"] is True, pj
    assert pj["commands"] == TICKS and pj["unverified_commands"] == 0 and pj["max_abs_diff"] == 0.0, pj
    assert f"pil replay: {TICKS} commands bit-identical" in p.stdout, p.stdout
    assert hj["identical"] is True and hj["commands"] == pj["commands"], hj
    assert f"replay: {TICKS} commands reproduced bit for bit" in h.stdout, h.stdout


def _policy(log: Any) -> bytes:
    """The image's policy record of the run's [safety] (its run info's configuration)."""
    from flexarm_py.logs.lcmlog import config_toml_of
    return pil_replay.policy_record(BUILD_DIR, None, config_toml_of(log))


def test_without_the_codec_the_images_commands_are_not_the_recorded_ones(fd_run: Path) -> None:
    """The codec is what makes them equal: the image's float64 commands differ from the ones the
    actuator nodes decoded (float32), so a replay that skipped the codec would fail."""
    from flexarm_py.dev.build import ensure_built
    from flexarm_py.logs.lcmlog import read_log
    log = read_log(fd_run / "run.lcmlog", BUILD_DIR)
    index = pil_replay.stepped_samples(log)
    rep = pil_replay.run_image(ensure_built("m7") / pil_replay.IMAGE, log, index, 300.0, _policy(log))
    res = pil_replay.compare(log, rep)
    assert res["commands"] == TICKS and res["mismatching_commands"] > TICKS // 2, res
    assert 0 < res["max_rel_diff"] < 1e-6, res  # float32 rounding, nothing else


def _frames_and_samples(run: Path) -> tuple[list[Any], dict[int, Any]]:
    frames, samples = [], {}
    for ev in lcm.EventLog(str(run / "run.lcmlog"), "r"):
        if ev.channel == "FLEXARM_CAN":
            f = flexarm_types.can_frame_t.decode(ev.data)
            if f.tick >= 0:
                frames.append(f)
        elif ev.channel == "FLEXARM_SAMPLE":
            s = flexarm_types.sensor_sample_t.decode(ev.data)
            samples[int(s.tick)] = s
    return frames, samples


def _values(s: Any) -> list[float]:
    out = [float(s.t_s)]
    for name in SAMPLE_FIELDS:
        v = getattr(s, name)
        out.extend(float(x) for x in (v if isinstance(v, (list, tuple)) else [v]))
    return out


def _bits(values: list[float]) -> bytes:
    return np.asarray(values, dtype="<f8").tobytes()


@pytest.mark.parametrize("profile", ["fd", "classic"])
def test_the_logged_samples_are_the_can_frames_decoded_by_the_cpp_codec(request: pytest.FixtureRequest,
                                                                         profile: str) -> None:
    """What the image steps is what the flight computer stepped: the logged FLEXARM_SAMPLE of
    every tick is, bit for bit, the sample the C++ SampleAssembler makes of the run's raw state
    frames (FLEXARM_CAN), and in the FD profile each of its values is a float32 (its wire format)."""
    run = request.getfixturevalue("fd_run" if profile == "fd" else "classic_run")
    ticks = TICKS if profile == "fd" else CLASSIC_TICKS
    frames, samples = _frames_and_samples(run)
    db = can_dbc.load(profile)
    state_ids = {m.frame_id for m in db.messages if m.senders and m.senders[0] != "FC"} | \
        {db.get_message_by_name("SYNC").frame_id}
    state_ids -= {m.frame_id for m in db.messages if m.name.startswith(("HB_", "RUN_CONTROL"))}
    lines = "".join(f"{f.id} {int(bool(f.fd))} {bytes(f.data[:f.len]).hex()}\n" for f in frames if f.id in state_ids)
    r = subprocess.run([str(PROBE), "recv", "--profile", profile, "--stdin"], input=lines, capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    decoded = {}
    for line in r.stdout.splitlines():
        if line.startswith('{"sample"'):
            s = json.loads(line)["sample"]
            decoded[int(s["tick"])] = [float(s["t_s"])] + [float(x) for name in SAMPLE_FIELDS
                                                          for x in (s[name] if isinstance(s[name], list) else [s[name]])]
    assert sorted(decoded) == sorted(samples) == list(range(ticks)), (len(decoded), len(samples))
    differing = [k for k in range(ticks) if _bits(decoded[k]) != _bits(_values(samples[k]))]
    assert differing == [], f"{len(differing)} logged samples are not the decoded frames, first tick {differing[:1]}"
    channels = np.asarray([_values(samples[k])[1:] for k in range(ticks)])
    as_float32 = np.array_equal(channels.astype(np.float32).astype(np.float64), channels)
    assert as_float32 == (profile == "fd")  # float32 on the FD wire; scaled integers are not float32 values


def _reseal(b: bytes) -> bytes:
    return b[:-4] + zlib.crc32(b[:-4]).to_bytes(4, "big")  # the messages' CRC (docs/sil.md)


def _next_float32(x: float) -> float:
    return float(np.nextafter(np.float32(x), np.float32(np.inf)))


def _alter_sample(data: bytes) -> bytes:
    s = flexarm_types.sensor_sample_t.decode(data)
    if s.tick != ALTERED_TICK:
        return data
    s.joint_angle = [_next_float32(s.joint_angle[0]), *s.joint_angle[1:]]  # one float32 step: what a frame could carry
    return _reseal(bytes(s.encode()))


def _alter_command(data: bytes) -> bytes:
    c = flexarm_types.actuator_cmd_t.decode(data)
    if c.tick != ALTERED_TICK:
        return data
    c.tau_Nm = [c.tau_Nm[0], _next_float32(c.tau_Nm[1]), c.tau_Nm[2]]
    return _reseal(bytes(c.encode()))


def _rewrite(src: Path, dst: Path, channel: str, alter: Callable[[bytes], bytes]) -> None:
    dst.mkdir()
    out = lcm.EventLog(str(dst / "run.lcmlog"), "w", overwrite=True)
    changed = 0
    for ev in lcm.EventLog(str(src / "run.lcmlog"), "r"):
        data = bytes(ev.data)
        if ev.channel == channel:
            new = alter(data)
            changed += new != data
            data = new
        out.write_event(ev.timestamp, ev.channel, data)
    out.close()
    assert changed == 1, changed


@pytest.mark.parametrize("channel,alter,field", [
    ("FLEXARM_SAMPLE", _alter_sample, "tau_Nm"),
    ("FLEXARM_COMMAND", _alter_command, "tau_Nm[1]"),
], ids=["sample", "command"])
def test_an_altered_can_log_is_caught_at_its_first_differing_tick(fd_run: Path, tmp_path: Path, channel: str,
                                                                   alter: Callable[[bytes], bytes], field: str) -> None:
    altered = tmp_path / "altered"
    _rewrite(fd_run, altered, channel, alter)
    p, pj, h, hj = replays(altered, tmp_path / "altered")
    assert p.returncode == pil_replay.MISMATCH, p.stdout + p.stderr
    assert pj["identical"] is False and pj["first_mismatch_tick"] == ALTERED_TICK, pj
    assert f"(first at tick {ALTERED_TICK})" in p.stdout and f"tick {ALTERED_TICK} {field}" in p.stderr, p.stderr
    assert h.returncode == 1 and hj["first_mismatch_tick"] == ALTERED_TICK, h.stdout + h.stderr  # the host agrees


def test_a_classical_can_run_replays_on_the_image_at_its_rate_as_on_the_host(classic_run: Path) -> None:
    p, pj, h, hj = replays(classic_run, classic_run.parent / "classic")
    assert p.returncode == 0, p.stdout + p.stderr
    assert h.returncode == 0, h.stdout + h.stderr
    assert pj["transport"] == "can classic" and pj["rate_hz"] == 250 and pj["identical"] is True, pj
    assert pj["commands"] == CLASSIC_TICKS and pj["unverified_commands"] == 0, pj
    assert hj["identical"] is True and hj["commands"] == pj["commands"], hj


def test_the_image_is_given_the_runs_rate(classic_run: Path) -> None:
    """The control rate reaches the image (RATE_HZ): at the paper's 1 kHz its commands of the
    250 Hz run are not the recorded ones."""
    from flexarm_py.dev.build import ensure_built
    from flexarm_py.logs.lcmlog import read_log
    log = read_log(classic_run / "run.lcmlog", BUILD_DIR)
    index = pil_replay.stepped_samples(log)
    codec = pil_replay.CanCodec(BUILD_DIR / pil_replay.CAN_COMMANDS_TOOL, "classic", 250.0)
    image = ensure_built("m7") / pil_replay.IMAGE
    policy = _policy(log)
    assert pil_replay.compare(log, pil_replay.run_image(image, log, index, 300.0, policy, codec, 250))["identical"]
    assert not pil_replay.compare(log, pil_replay.run_image(image, log, index, 300.0, policy, codec, None))["identical"]


def test_the_image_refuses_a_bad_rate(classic_run: Path) -> None:
    from flexarm_py.dev.build import ensure_built
    from flexarm_py.errors import FlexarmError
    from flexarm_py.logs.lcmlog import read_log
    log = read_log(classic_run / "run.lcmlog", BUILD_DIR)
    with pytest.raises(FlexarmError, match="RATE_HZ is not a whole number of hertz"):
        pil_replay.run_image(ensure_built("m7") / pil_replay.IMAGE, log, pil_replay.stepped_samples(log)[:5], 60.0,
                             _policy(log), None, 5)


def test_a_can_run_with_bus_faults_is_refused_with_the_reason(tmp_path: Path) -> None:
    (tmp_path / "faults.toml").write_text("[transport.can.faults]\ndrop_rate = 0.001\nseed = 3\n")
    run = can_run_of(tmp_path, "faults", "--config", str(tmp_path / "faults.toml"))
    p = front_door("pil", "replay", str(run))
    assert p.returncode == pil_replay.BAD_INPUT, p.stdout + p.stderr
    assert "injected CAN bus faults" in p.stderr and "drop_rate = 0.001" in p.stderr, p.stderr
    h = front_door("replay", str(run))
    assert h.returncode == 2 and "injected CAN bus faults" in h.stderr, h.stderr  # the host refuses it too
