"""Processor-in-the-loop replay: a recorded run's samples through the controller step on the
Cortex-M7 image (build/m7, firmware/target) under QEMU's mps2-an500, its commands compared with
the recorded ones (docs/target.md).

The files the image reads and writes are those of firmware/target/pil_format.hpp: little-endian
8-byte words. The image flies the paper scenario only (ControllerParams' defaults and the gain
compiled in; the control rate is given on its command line), so a run is replayed only if its
controller was that one and its firmware never left normal mode (as `flexarm replay` refuses
those: tools/ground/replay_log.cpp). A CAN run's logged samples are the flight computer's
decoding of the frames; the image's commands go through the C++ CAN codec (CanCodec) before
they are compared with the ones the actuator nodes decoded.

Instructions per step: QEMU runs with -icount shift=ICOUNT_SHIFT (each instruction takes 2**shift
ns of virtual time), so a SysTick count of the core clock (the AN500's 25 MHz) is
1e9 / 25e6 / 2**shift = 40 instructions. Cycles are instructions x CPI, a stated assumption.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional

import numpy as np

from ..errors import FlexarmError
from ..logs.lcmlog import COMMAND, MODE, SAMPLE, TELEMETRY, RunLog
from ..paths import REPO
from .. import sample_layout

TARGET = "cortex-m7"
MACHINE = "mps2-an500"
QEMU = "qemu-system-arm"
SIZE = "arm-none-eabi-size"
IMAGE = "flexarm_m7_pil.elf"
ICOUNT_SHIFT = 0
# What a step costs on a flight part: an STM32H7-class Cortex-M7 at 480 MHz, one instruction
# per cycle (the M7 dual-issues, its double-precision divide and square root take tens of
# cycles, flash wait states and cache misses add more: 1.0 is a middle, not a bound).
FLIGHT_CLOCK_HZ = 480e6
ASSUMED_CPI = 1.0
FRAME_S = 1e-3  # the 1 kHz control frame

CAN_PROFILES = ("fd", "classic")
RATE_MIN_HZ, RATE_MAX_HZ = 10, 10000  # the image's RATE_HZ (firmware/target/pil_main.cpp), [scenario] rate_hz's range
CAN_COMMANDS_TOOL = Path("firmware") / "flexarm_pil_can_commands"  # in build/release (tools/ground)
POLICY_TOOL = Path("firmware") / "flexarm_pil_policy"  # in build/release (tools/ground)

MISMATCH, BAD_INPUT, UNRUNNABLE = 1, 2, 3  # exit codes of `flexarm pil replay` besides 0

# firmware/target/pil_format.hpp
HEADER_MAGIC = 0x314C495058454C46
TRAILER_MAGIC = 0x31444E4558454C46
SAMPLE_FIELDS = sample_layout.SAMPLE_FIELDS  # the input record's channels after its head
COMMAND_FIELDS = ("t_s", "tau_Nm[0]", "tau_Nm[1]", "tau_Nm[2]", "fm_N[0]", "fm_N[1]", "uj_N")
TRAILER_FIELDS = ("magic", "steps", "counts_total", "counts_max", "counts_min", "overruns", "core_clock_hz",
                  "stack_size", "stack_used", "step_stack")
_HEADER_WORDS = 5
RECORDS_HEADER = REPO / "firmware" / "core" / "cycle" / "cycle_records.hpp"


def _record_words() -> tuple[int, int, int, int]:
    """The cycle records' sizes in words (core/cycle/cycle_records.hpp, their one source): the
    input record's head and whole, the command at the output record's start, the output record."""
    text = RECORDS_HEADER.read_text()
    sizes = [re.search(rf"constexpr std::size_t {name} = (\d+);", text)
             for name in ("kInputHeadWords", "kInputWords", "kCommandWords", "kOutputWords")]
    if any(m is None for m in sizes):
        raise FlexarmError(f"{RECORDS_HEADER}: the record sizes are not found")
    head, inp, cmd, out = (int(m.group(1)) for m in sizes if m is not None)
    return head, inp, cmd, out


_INPUT_HEAD_WORDS, INPUT_WORDS, _COMMAND_WORDS, OUTPUT_WORDS = _record_words()
_OP_STEP = 1  # cycle_records::Op::kStep

PAPER = REPO / "config" / "paper.toml"
# The scenario keys the controller reads (config/scenario_config.cpp): the trajectory and rate.
_SCENARIO_KEYS = ("rate_hz", "traj_center", "traj_amplitude", "traj_omega_rad_s")


@dataclass
class Replayed:
    ticks: np.ndarray      # int64
    values: np.ndarray     # float64 (N, 7): COMMAND_FIELDS
    modes: np.ndarray      # int64
    hashes: tuple[int, int]  # the compiled gain's design hash, the image's parameters' design hash
    trailer: dict[str, int]
    console: str           # what the image wrote to the semihosting console
    wall_s: float


def tools_missing() -> Optional[str]:
    """Why the image cannot be built or run here (the cross toolchain or QEMU absent), or None."""
    for tool, package in (("arm-none-eabi-g++", "gcc-arm-none-eabi"), (QEMU, "qemu-system-arm")):
        if shutil.which(tool) is None:
            return f"{tool} not found (Debian package {package})"
    return None


def _paper() -> dict[str, Any]:
    with open(PAPER, "rb") as f:
        return tomllib.load(f)


def paper_rate_hz() -> float:
    """The control rate the image flies (config/paper.toml [scenario] rate_hz)."""
    return float(_paper()["scenario"]["rate_hz"])


def _differing_key(run: Any, default: Any, path: str) -> Optional[str]:
    """The first key of the run's table whose value is not the default's ("key = run (default d)")."""
    if isinstance(run, dict):
        if not isinstance(default, dict):
            return f"{path}: a table where the default is {default!r}"
        for k, v in run.items():
            if k not in default:
                return f"{path}.{k}: not a key of the default controller"
            why = _differing_key(v, default[k], f"{path}.{k}")
            if why:
                return why
        return None
    return None if run == default else f"{path} = {run!r} (the default: {default!r})"


def refusal(info: dict[str, str], compiled_hash: str) -> Optional[str]:
    """Why the image cannot reproduce the run of this run info (its controller is not the
    paper's default), or None."""
    words = info["role"].split()
    role = dict(w.split("=", 1) for w in words[1:] if "=" in w)
    if role.get("transport") == "can":
        why = _can_refusal(role)
        if why:
            return why
    paper = _paper()
    ctl = paper["controller"]
    defaults = {"controller": ctl["law"], "switching": ctl["switching"], "avsc": "on" if ctl["avsc"] else "off",
                "regularized": "true" if ctl["ntsmc"]["regularized"] else "false"}
    for key, want in defaults.items():
        if role.get(key, want) != want:
            return f"its controller is not the default: its run info says {key}={role[key]} (the image flies {key}={want})"
    if info["gain_hash"] != compiled_hash:
        return (f"its AVSC gain (design {info['gain_hash'] or 'none'}) is not the one compiled into the image "
                f"(design {compiled_hash}, config/paper.toml)")
    try:
        config = tomllib.loads(info["config_toml"])
    except tomllib.TOMLDecodeError as e:
        return f"its run info's configuration does not parse ({e})"
    rate = config.get("scenario", {}).get("rate_hz", paper_rate_hz())
    if not (isinstance(rate, (int, float)) and float(rate).is_integer() and RATE_MIN_HZ <= rate <= RATE_MAX_HZ):
        return f"its control rate [scenario] rate_hz = {rate!r} is not a whole number of hertz in [10, 10000]"
    return (controller_refusal(config, any_rate=True)
            or (can_faults_refusal(config) if role.get("transport") == "can" else None))


def run_rate_hz(info: dict[str, str]) -> int:
    """The control rate of the run of this run info ([scenario] rate_hz of its configuration,
    by default the paper's), as the image takes it: a whole number of hertz (refusal() checks it)."""
    return int(tomllib.loads(info["config_toml"]).get("scenario", {}).get("rate_hz", paper_rate_hz()))


def can_profile(info: dict[str, str]) -> Optional[str]:
    """The CAN profile of a CAN run's run info (its role's profile=), or None for a run over LCM."""
    role = dict(w.split("=", 1) for w in info["role"].split()[1:] if "=" in w)
    return role.get("profile", "") if role.get("transport") == "can" else None


def _can_refusal(role: dict[str, str]) -> Optional[str]:
    """Why the image cannot replay this CAN run's role (its profile), or None."""
    profile = role.get("profile")
    if profile not in CAN_PROFILES:
        return f"a CAN run without a valid profile= in its run info's role (profile={profile}; fd or classic)"
    return None


def can_faults_refusal(config: dict[str, Any]) -> Optional[str]:
    """Why a CAN run of this configuration cannot be replayed from its logged samples: it injected
    bus faults (a rate > 0 or an outage of a node, as FaultConfig::any), so its flight computer held
    data the log does not show (tools/ground/replay_config.cpp refuses it too); or None."""
    faults = config.get("transport", {}).get("can", {}).get("faults", {})
    rates = [k for k in ("drop_rate", "corrupt_rate", "delay_rate", "duplicate_rate") if faults.get(k, 0.0) > 0.0]
    rate_hz = float(config.get("scenario", {}).get("rate_hz", paper_rate_hz()))
    outage = faults.get("outage_node", "none") != "none" and round(faults.get("outage_duration_s", 0.0) * rate_hz) > 0
    if not rates and not outage:
        return None
    what = ", ".join([f"{k} = {faults[k]!r}" for k in rates] + ([f"outage_node = {faults['outage_node']!r}"] if outage else []))
    return (f"the run injected CAN bus faults ([transport.can.faults] {what}): its flight computer held data that "
            "the log does not show, so its commands cannot be replayed from the logged samples")


def controller_refusal(config: dict[str, Any], any_rate: bool = False) -> Optional[str]:
    """Why the image does not fly the controller of this configuration document (its
    [controller] or the controller's [scenario] keys are not the defaults), or None. any_rate:
    the image is given the run's control rate (the replay: RATE_HZ on its command line), so
    [scenario] rate_hz may be any whole number of hertz it takes (run_rate_hz)."""
    paper = _paper()
    scenario = {k: v for k, v in config.get("scenario", {}).items()
                if k in _SCENARIO_KEYS and not (any_rate and k == "rate_hz")}
    why = (_differing_key(config.get("controller", {}), paper["controller"], "controller")
           or _differing_key(scenario, paper["scenario"], "scenario"))
    return f"its controller configuration is not the default: {why}" if why else None


def mode_refusal(log: RunLog, types: Any, over_can: bool = False) -> Optional[str]:
    """Why the commands cannot be reproduced from the logged samples: the firmware left normal
    mode (held data or the safe state), as tools/ground/replay_log.cpp refuses (over CAN a hold
    too: the flight computer computes each tick's command from held data); or None."""
    modes = log.channels.get(MODE)
    if modes is None:
        return None
    m = types.mode_event_t
    names = {m.MODE_NORMAL: "normal", m.MODE_HOLD: "hold", m.MODE_SAFE: "safe", m.MODE_RECOVERING: "recovering"}
    for tick, source, to, cause in zip(modes["tick"], modes["source"], modes["to_mode"], modes["cause"]):
        if source != m.SOURCE_FIRMWARE or to == m.MODE_NORMAL:
            continue
        if to == m.MODE_HOLD and cause == m.CAUSE_MISSING_DATA and not over_can:
            continue  # a hold on a missing LCM sample sends no command: every command answers its own sample
        return (f"the firmware went {names.get(int(to), '?')} at tick {int(tick)}: its commands from there were "
                "computed from held data or were the safe state, which the logged samples do not show")
    return None


def stepped_samples(log: RunLog) -> np.ndarray:
    """Indices of the samples the firmware stepped, in log order: those with a command or a
    telemetry record of their tick, each tick once and increasing (the firmware rejects a
    repeated or reordered sample)."""
    samples = log.channels[SAMPLE]
    processed = set(log.channels[COMMAND]["tick"].tolist())
    if TELEMETRY in log.channels:
        processed |= set(log.channels[TELEMETRY]["tick"].tolist())
    keep, last = [], None
    for i, tick in enumerate(samples["tick"].tolist()):
        if tick in processed and (last is None or tick > last):
            keep.append(i)
            last = tick
    return np.asarray(keep, dtype=np.int64)


def policy_record(release: Path, config: Optional[Path], config_text: str = "") -> bytes:
    """The image's policy and maneuver records (core/cycle/cycle_records.hpp) of a run's [safety]
    and trajectory, as the flight software reads them: flexarm_pil_policy (tools/ground) on the
    configuration file, or on config_text (a log's run info; "" for the defaults)."""
    tool = release / POLICY_TOOL
    if not tool.is_file():
        raise FlexarmError(f"{tool}: not built (it writes the image's policy and maneuver records)", UNRUNNABLE)
    with tempfile.TemporaryDirectory(prefix="flexarm-pil-policy-") as tmp:
        src = config if config is not None else Path(tmp) / "config.toml"
        if config is None:
            src.write_text(config_text)
        r = subprocess.run([str(tool), str(src), str(Path(tmp) / "policy.bin")], stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, text=True)
        if r.returncode != 0:
            raise FlexarmError(f"the run's [safety] policy or maneuver: {r.stdout.strip()}", BAD_INPUT)
        # Their layout is cycle_records.hpp's alone: the tool writes it, the image checks it.
        return (Path(tmp) / "policy.bin").read_bytes()


def write_samples(path: Path, log: RunLog, index: np.ndarray, policy: bytes) -> None:
    """The image's samples file: the policy and maneuver records, then one input record per sample `index` of
    the log: a step of its tick with the sample new and complete (core/cycle/cycle_records.hpp)."""
    s = log.channels[SAMPLE]
    ticks = s["tick"][index].astype("<i8")
    words = np.zeros((len(index), INPUT_WORDS), dtype="<i8")
    words[:, 0] = _OP_STEP
    words[:, 1] = ticks     # the tick
    words[:, 2] = 0         # CycleInput::Data::kSample
    words[:, 3] = 1         # age.complete
    words[:, 4] = ticks     # age.oldest_tick
    words[:, 7] = ticks     # the sample's tick
    values = words.view("<f8")
    values[:, 8] = s["t_s"][index]
    col = _INPUT_HEAD_WORDS
    for name, width in SAMPLE_FIELDS:
        values[:, col:col + width] = np.asarray(s[name][index], dtype=float).reshape(len(index), width)
        col += width
    assert col == INPUT_WORDS
    path.write_bytes(policy + words.tobytes())


def read_commands(path: Path) -> tuple[tuple[int, int], np.ndarray, dict[str, int]]:
    """The header's hashes, the commands of the output records (uint64 words, N x 9: tick, t_s,
    the 6 commands, the actuator mode) and the trailer of a commands file."""
    w = np.fromfile(path, dtype="<u8")
    n_trailer = len(TRAILER_FIELDS)
    body = len(w) - _HEADER_WORDS - n_trailer
    if len(w) < _HEADER_WORDS + n_trailer or int(w[0]) != HEADER_MAGIC or int(w[-n_trailer]) != TRAILER_MAGIC:
        raise FlexarmError(f"{path}: not a complete commands file of the image ({len(w) * 8} bytes)", UNRUNNABLE)
    if (int(w[3]), int(w[4])) != (INPUT_WORDS, OUTPUT_WORDS) or body % OUTPUT_WORDS:
        raise FlexarmError(f"{path}: the image's records are {int(w[3])} and {int(w[4])} words, "
                           f"{RECORDS_HEADER.name}'s {INPUT_WORDS} and {OUTPUT_WORDS}: rebuild build/m7", UNRUNNABLE)
    trailer = {k: int(v) for k, v in zip(TRAILER_FIELDS, w[-n_trailer:])}
    records = w[_HEADER_WORDS:-n_trailer].reshape(-1, OUTPUT_WORDS)
    return (int(w[1]), int(w[2])), np.ascontiguousarray(records[:, :_COMMAND_WORDS]), trailer


def qemu_argv(image: Path, samples: str, commands: str, rate_hz: Optional[int] = None) -> list[str]:
    """QEMU running the image on the samples file, into the commands file (paths relative to
    QEMU's working directory: the semihosting command line has no quoting), at the control rate
    rate_hz (default: the image's, the paper's)."""
    rate = "" if rate_hz is None else f",arg={rate_hz}"
    return [QEMU, "-M", MACHINE, "-nographic", "-monitor", "none", "-serial", "none",
            "-icount", f"shift={ICOUNT_SHIFT}",
            "-semihosting-config", f"enable=on,target=native,arg=flexarm_m7_pil,arg={samples},arg={commands}{rate}",
            "-kernel", str(image.resolve())]


@dataclass
class CanCodec:
    """The C++ CAN codec the image's commands go through before a CAN run's comparison: the
    flight computer's packing and the actuator nodes' CommandAssembler
    (tools/ground/pil_can_commands.cpp, the code `flexarm replay` passes the host's commands
    through), since a CAN run's log records the command the nodes decoded."""
    tool: Path      # build/release/firmware/flexarm_pil_can_commands
    profile: str    # fd or classic
    rate_hz: float

    def decode(self, records: np.ndarray, work: Path) -> np.ndarray:
        """The command records (uint64 words, N x 9, as read_commands gives them) as the nodes
        decode them."""
        records.astype("<u8").tofile(work / "commands_image.bin")
        r = subprocess.run([str(self.tool), "--profile", self.profile, "--rate-hz", repr(self.rate_hz),
                            str(work / "commands_image.bin"), str(work / "commands_can.bin")],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        if r.returncode != 0:
            raise FlexarmError(f"passing the image's commands through the CAN codec failed: {r.stdout.strip()}",
                               UNRUNNABLE)
        decoded = np.fromfile(work / "commands_can.bin", dtype="<u8")
        if decoded.size != records.size:
            raise FlexarmError(f"the CAN codec gave {decoded.size // _COMMAND_WORDS} of {len(records)} commands",
                               UNRUNNABLE)
        return decoded.reshape(-1, _COMMAND_WORDS)


def run_image(image: Path, log: RunLog, index: np.ndarray, timeout_s: float, policy: bytes,
              codec: Optional[CanCodec] = None, rate_hz: Optional[int] = None) -> Replayed:
    """Runs the image's flight cycle, with the run's policy and maneuver records, on the samples `index`
    of the log under QEMU at the control rate rate_hz (default: the paper's); its commands
    (through the CAN codec for a CAN run) and figures."""
    with tempfile.TemporaryDirectory(prefix="flexarm-pil-") as tmp:
        work = Path(tmp)
        write_samples(work / "samples.bin", log, index, policy)
        argv = qemu_argv(image, "samples.bin", "commands.bin", rate_hz)
        t0 = time.monotonic()
        try:
            r = subprocess.run(argv, cwd=work, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                               errors="replace", timeout=timeout_s)
        except subprocess.TimeoutExpired:
            raise FlexarmError(f"{QEMU} {MACHINE}: the image did not finish within {timeout_s:g} s", UNRUNNABLE)
        wall = time.monotonic() - t0
        console = r.stdout.strip()
        if r.returncode != 0:
            raise FlexarmError(f"the image under {QEMU} {MACHINE} exited {r.returncode}: "
                               f"{console.splitlines()[-1] if console else '(no output)'}", UNRUNNABLE)
        hashes, records, trailer = read_commands(work / "commands.bin")
        if codec is not None:
            records = codec.decode(records, work)
    if trailer["steps"] != len(index) or len(records) != len(index):
        raise FlexarmError(f"the image stepped {trailer['steps']} of {len(index)} samples", UNRUNNABLE)
    return Replayed(ticks=records[:, 0].view("<i8"), values=records[:, 1:8].view("<f8"),
                    modes=records[:, 8].view("<i8"), hashes=hashes, trailer=trailer, console=console, wall_s=wall)


def compare(log: RunLog, rep: Replayed) -> dict[str, Any]:
    """The replayed commands against the recorded ones of the same tick, bit for bit."""
    c = log.channels[COMMAND]
    recorded = np.column_stack([c["t_s"], c["tau_Nm"], c["fm_N"], c["uj_N"]]).astype("<f8")
    row = {int(t): i for i, t in reversed(list(enumerate(c["tick"].tolist())))}  # the first of a tick
    compared, mismatching, first, first_fields = 0, 0, None, {}
    max_abs = max_rel = 0.0
    # Relative to each field's largest recorded magnitude: a torque crossing zero has no
    # meaningful elementwise relative difference.
    scale = np.abs(recorded).max(axis=0)
    scale[scale == 0] = 1.0
    for k, tick in enumerate(rep.ticks.tolist()):
        j = row.get(tick)
        if j is None:
            continue  # stepped (telemetry says so), but its command is not in the log
        compared += 1
        a, b = recorded[j], rep.values[k]
        same = a.view("<u8") == b.view("<u8")
        diff = np.abs(a - b)
        max_abs, max_rel = max(max_abs, float(diff.max())), max(max_rel, float((diff / scale).max()))
        if same.all() and int(c["mode"][j]) == int(rep.modes[k]):
            continue
        mismatching += 1
        if first is None:
            first = tick
            first_fields = {name: {"recorded": float(a[f]), "replayed": float(b[f])}
                            for f, name in enumerate(COMMAND_FIELDS) if not same[f]}
            if int(c["mode"][j]) != int(rep.modes[k]):
                first_fields["mode"] = {"recorded": int(c["mode"][j]), "replayed": int(rep.modes[k])}
    return {"commands": compared, "identical": compared > 0 and mismatching == 0,
            "mismatching_commands": mismatching, "first_mismatch_tick": first, "fields": first_fields,
            "max_abs_diff": max_abs, "max_rel_diff": max_rel,
            "unverified_commands": len(row) - compared, "samples": int(len(log.channels[SAMPLE]["tick"]))}


def instruction_figures(trailer: dict[str, int]) -> dict[str, Any]:
    """Instructions per step from the SysTick counts under -icount, and the frame they take on a
    flight part at FLIGHT_CLOCK_HZ and ASSUMED_CPI."""
    per_count = 1e9 / trailer["core_clock_hz"] / 2 ** ICOUNT_SHIFT
    steps = max(trailer["steps"], 1)
    mean = trailer["counts_total"] / steps * per_count
    frame_cycles = FLIGHT_CLOCK_HZ * FRAME_S
    return {"icount_shift": ICOUNT_SHIFT, "instructions_per_systick_count": per_count,
            "instructions_per_step_mean": mean, "instructions_per_step_max": trailer["counts_max"] * per_count,
            "instructions_per_step_min": trailer["counts_min"] * per_count,
            "flight_clock_hz": FLIGHT_CLOCK_HZ, "assumed_cpi": ASSUMED_CPI,
            "frame_share_mean": mean * ASSUMED_CPI / frame_cycles,
            "frame_share_max": trailer["counts_max"] * per_count * ASSUMED_CPI / frame_cycles,
            "emulated_frame_overruns": trailer["overruns"]}


def stack_figures(trailer: dict[str, int]) -> dict[str, int]:
    """The painted stack's figures of the image's trailer (bytes)."""
    return {"size": trailer["stack_size"], "used": trailer["stack_used"], "step_measured": trailer["step_stack"]}


def sizes(build: Path) -> dict[str, dict[str, int]]:
    """arm-none-eabi-size (Berkeley) of the image and of the core's two libraries (their objects
    before the link drops unused sections)."""
    def berkeley(*files: Path) -> dict[str, int]:
        out = subprocess.run([SIZE, "-B", "-t", *map(str, files)], stdout=subprocess.PIPE, text=True, check=True).stdout
        text, data, bss = (int(x) for x in out.strip().splitlines()[-1].split()[:3])
        return {"text": text, "data": data, "bss": bss}
    return {"image": berkeley(build / IMAGE),
            "core": berkeley(build / "core" / "libflexarm_control.a", build / "core" / "libflexarm_model.a")}


def compiled_design_hash(build: Path) -> str:
    """The design hash of the gain compiled into the image (build/m7/generated/avsc_gain.json)."""
    import json
    return str(json.loads((build / "generated" / "avsc_gain.json").read_text())["design_hash"])
