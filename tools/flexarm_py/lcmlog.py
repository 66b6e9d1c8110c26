"""Reading flexarm LCM event logs (from `sim` or from lcm-logger in `run`) into numpy arrays,
and the run's `log_digest`.

log_digest = SHA-256 over the ordered sample and command messages: for each event on
FLEXARM_SAMPLE or FLEXARM_COMMAND, in log order, the channel name, a NUL byte, the payload
length as a 4-byte big-endian integer and the payload with its identity (run id and boot epoch,
IDENTITY_BYTES after the type hash: who sent it, not what it computed) and its CRC (which
covers the identity) zeroed. Event timestamps
and every other channel (truth, telemetry, timing) are left out, so two runs of one
configuration, and a lockstep SIL run and the in-process run of it, have the same digest.

can_digest (CAN runs): the same construction over the FLEXARM_CAN events from the first SYNC
on (tick >= 0; the handshake before it depends on wall time): every frame the plant sent and
received, in order (tick, direction, id, flags, data; no time stamps), RUN_CONTROL's run token
and the E2E CRC over it zeroed (the run's identity, not what it computed).
"""

from __future__ import annotations

import hashlib
import importlib
import struct
import sys
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any, Iterator

import numpy as np

from .errors import FlexarmError

SAMPLE = "FLEXARM_SAMPLE"
COMMAND = "FLEXARM_COMMAND"
TELEMETRY = "FLEXARM_TELEMETRY"
TRUTH = "FLEXARM_TRUTH"
RUN_INFO = "FLEXARM_RUN_INFO"
RUN_CONTROL = "FLEXARM_RUN_CONTROL"
TIMING = "FLEXARM_TIMING"
CAN = "FLEXARM_CAN"
MODE = "FLEXARM_MODE"
FOREIGN = "FLEXARM_FOREIGN"  # well-formed messages of another run, kept as evidence by the run's logger
DIGEST_CHANNELS = (SAMPLE, COMMAND)
IDENTITY_BYTES = slice(8, 20)  # run_id (int64) and epoch (int32) after LCM's 8-byte type hash


CRC_BYTES = 4  # the E2E CRC-32 closing sensor_sample_t and actuator_cmd_t (it covers the identity)


# can_frame_t: type hash (8), tick (8), direction (1), id (4), extended, fd, brs, len (1 each),
# then the frame's data; RUN_CONTROL (standard id 0) carries the E2E CRC in data byte 0 and the
# run token (docs/can.md) in byte 3.
_CAN_ID_OFFSET, _CAN_DATA_OFFSET, _RUN_CONTROL_ID = 17, 25, 0


def can_canonical(event: bytes) -> bytes:
    """A FLEXARM_CAN event with RUN_CONTROL's token and CRC zeroed (what can_digest hashes)."""
    if len(event) < _CAN_DATA_OFFSET + 4 or struct.unpack_from(">i", event, _CAN_ID_OFFSET)[0] != _RUN_CONTROL_ID:
        return event
    b = bytearray(event)
    b[_CAN_DATA_OFFSET] = 0
    b[_CAN_DATA_OFFSET + 3] = 0
    return bytes(b)


def canonical(payload: bytes) -> bytes:
    """The payload with its identity and its CRC zeroed (what log_digest and replay compare)."""
    if len(payload) < IDENTITY_BYTES.stop + CRC_BYTES:
        return payload
    return (payload[:IDENTITY_BYTES.start] + bytes(IDENTITY_BYTES.stop - IDENTITY_BYTES.start)
            + payload[IDENTITY_BYTES.stop:-CRC_BYTES] + bytes(CRC_BYTES))


def lcm_types(build_dir: Path) -> ModuleType:
    """The generated Python package `flexarm` of LCM types of a build tree."""
    path = str(build_dir / "lcm_gen" / "python")
    if path not in sys.path:
        sys.path.insert(0, path)
    try:
        return importlib.import_module("flexarm")
    except ImportError as e:
        raise FlexarmError(f"generated LCM types not found under {path}: build first ({e})") from e


# Fields decoded per channel: name -> width (1 = scalar).
_FIELDS: dict[str, dict[str, int]] = {
    SAMPLE: {"tick": 1, "t_s": 1, "base_pose": 3, "base_rate": 3, "joint_angle": 3, "joint_rate": 3,
             "modal_coord": 2, "modal_rate": 2, "grip_force_N": 1, "hook_pos_m": 1,
             "hook_rate_mps": 1},
    COMMAND: {"tick": 1, "t_s": 1, "tau_Nm": 3, "fm_N": 2, "uj_N": 1, "mode": 1},
    TELEMETRY: {"tick": 1, "t_s": 1, "xc": 3, "xc_des": 3, "err": 3, "err_dot": 3, "s": 3, "u1": 3,
                "f1_hat": 3, "tau_tracking": 3, "tau_avsc": 3, "fm_unsat": 2, "grip_integral": 1,
                "saturated": 1},
    TRUTH: {"tick": 1, "t_s": 1, "q": 9, "qd": 9, "payload_pose": 3, "contact_force_N": 1,
            "energy_J": 1, "work_actuators_J": 1, "work_nonconservative_J": 1, "momentum": 3},
    CAN: {"tick": 1, "direction": 1, "id": 1, "len": 1, "frame_time_ns": 1},
    MODE: {"tick": 1, "source": 1, "from_mode": 1, "to_mode": 1, "cause": 1, "plausibility": 1, "channel": 1},
    TIMING: {"tick": 1, "exec_us": 1, "wake_latency_us": 1, "period_us": 1, "cycle_slips": 1,
             "deadline_misses": 1, "rejected_samples": 1, "lost_samples": 1, "max_exec_us": 1},
}
_TYPE_OF = {SAMPLE: "sensor_sample_t", COMMAND: "actuator_cmd_t", TELEMETRY: "ctrl_telemetry_batch_t",
            TRUTH: "plant_truth_t", TIMING: "timing_batch_t", CAN: "can_frame_t",
            MODE: "mode_event_t"}
BATCHED = (TELEMETRY, TIMING)  # these carry `count` records of several control cycles


_INTEGER_FIELDS = {"tick", "mode", "saturated", "source", "from_mode", "to_mode", "cause", "plausibility", "channel", "cycle_slips", "deadline_misses", "rejected_samples",
                   "lost_samples", "direction", "id", "len", "frame_time_ns"}


@dataclass
class RunLog:
    channels: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    run_info: list[dict[str, str]] = field(default_factory=list)
    digest: str = ""
    can_digest: str = ""  # empty: no FLEXARM_CAN channel (not a CAN run)
    counts: dict[str, int] = field(default_factory=dict)
    undecodable: dict[str, int] = field(default_factory=dict)  # e.g. injected garbage, kept out of the arrays


def types_by_fingerprint(types: ModuleType) -> dict[bytes, Any]:
    """The generated LCM types of the package `types`, by their 8-byte fingerprint (what every
    encoded message starts with)."""
    return {cls._get_packed_fingerprint(): cls for cls in vars(types).values()
            if isinstance(cls, type) and hasattr(cls, "_get_packed_fingerprint")}


def events(path: Path) -> Iterator[Any]:
    """The events of an LCM log in log order (lcm.EventLog's: channel, timestamp [us], data)."""
    import lcm  # the wheel's Python bindings

    try:
        log = lcm.EventLog(str(path), "r")
    except (IOError, OSError) as e:
        raise FlexarmError(f"{path}: cannot open LCM log: {e}") from e
    try:
        yield from log
    finally:
        log.close()


def read_log(path: Path, build_dir: Path) -> RunLog:
    types = lcm_types(build_dir)
    decoders = {ch: getattr(types, t) for ch, t in _TYPE_OF.items()}
    rows: dict[str, dict[str, list[Any]]] = {ch: {k: [] for k in f} for ch, f in _FIELDS.items()}
    out = RunLog()
    sha = hashlib.sha256()
    can_sha = hashlib.sha256()
    for ev in events(path):
        ch = ev.channel
        out.counts[ch] = out.counts.get(ch, 0) + 1
        if ch in DIGEST_CHANNELS:
            sha.update(ch.encode() + b"\0" + struct.pack(">I", len(ev.data)) + canonical(ev.data))
        elif ch == CAN and struct.unpack_from(">q", ev.data, 8)[0] >= 0:  # after the 8-byte type hash
            can_sha.update(ch.encode() + b"\0" + struct.pack(">I", len(ev.data)) + can_canonical(ev.data))
        if ch in decoders:
            try:
                msg = decoders[ch].decode(ev.data)
            except (ValueError, struct.error, EOFError):
                out.undecodable[ch] = out.undecodable.get(ch, 0) + 1
                continue
            for rec in (msg.records[:msg.count] if ch in BATCHED else (msg,)):
                for k in _FIELDS[ch]:
                    rows[ch][k].append(getattr(rec, k))
        elif ch == RUN_INFO:
            info = types.run_info_t.decode(ev.data)
            out.run_info.append({k: getattr(info, k) for k in
                                 ("config_toml", "gain_hash", "git_commit", "tool_versions", "role")})
    out.digest = sha.hexdigest()
    if out.counts.get(CAN):
        out.can_digest = can_sha.hexdigest()
    for ch, cols in rows.items():
        if ch in (TIMING, CAN, MODE) and not cols["tick"]:
            continue  # no timing channel (in-process run), no CAN frames (not a CAN run), no mode change
        out.channels[ch] = {k: np.asarray(v, dtype=np.int64 if k in _INTEGER_FIELDS else float)
                            for k, v in cols.items()}
    return out
