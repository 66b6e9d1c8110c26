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
and the E2E CRC over it zeroed (the run's identity, not what it computed). An event equal to the
previous one of its id and direction is left out: a copy of a frame (a lockstep retransmission of
SYNC or TICK_DONE, or an injected duplicate), which every receiver's E2E check discards as
repeated, so a run that retransmitted keeps the clean run's digest (docs/sil.md, "Retransmission").
"""

from __future__ import annotations

import hashlib
import struct
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any, Iterator, Sequence

import numpy as np

from ..errors import FlexarmError
from ..lcm_gen import lcm_types
from ..sample_layout import SAMPLE_FIELDS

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
_CAN_KEY = slice(16, 21)  # direction and id: a copy is equal to the previous event of its key


def can_canonical(event: bytes) -> bytes:
    """A FLEXARM_CAN event with RUN_CONTROL's token and CRC zeroed (what can_digest hashes)."""
    if len(event) < _CAN_DATA_OFFSET + 4 or struct.unpack_from(">i", event, _CAN_ID_OFFSET)[0] != _RUN_CONTROL_ID:
        return event
    b = bytearray(event)
    b[_CAN_DATA_OFFSET] = 0
    b[_CAN_DATA_OFFSET + 3] = 0
    return bytes(b)


def canonicalize(payloads: np.ndarray) -> None:
    """Zeroes the identity and the CRC of payloads of one size, one per row (uint8), in place:
    what log_digest hashes of them."""
    size = payloads.shape[1]
    if size >= IDENTITY_BYTES.stop + CRC_BYTES:
        payloads[:, IDENTITY_BYTES] = 0
        payloads[:, size - CRC_BYTES:] = 0


def _records(into: np.ndarray, head: np.ndarray, payloads: np.ndarray) -> None:
    """log_digest's records of payloads of one channel and size, one per row of `into`."""
    into[:, :head.size] = head
    into[:, head.size:] = payloads
    canonicalize(into[:, head.size:])


def log_digest(kinds: Sequence[tuple[str, np.ndarray]], order: np.ndarray) -> str:
    """log_digest (the module's docstring) of a sequence of (channel, payload) events of
    DIGEST_CHANNELS, given by kind: kinds[i] = (channel, its payloads of one size as rows of uint8,
    in log order), order[e] = the kind of the e-th event. When every tick has one event of each
    kind in kind order (a `sim` log, the in-process runs), the records of a tick are one row."""
    heads = [np.frombuffer(ch.encode() + b"\0" + struct.pack(">I", rows.shape[1]), np.uint8) for ch, rows in kinds]
    widths = [h.size + rows.shape[1] for h, (_, rows) in zip(heads, kinds)]
    m = len(kinds)
    if m and order.size % m == 0 and bool((order.reshape(-1, m) == np.arange(m)).all()):
        ticks = np.empty((order.size // m, sum(widths)), np.uint8)
        at = np.cumsum([0, *widths])
        for i, (head, (_, rows)) in enumerate(zip(heads, kinds)):
            _records(ticks[:, at[i]:at[i + 1]], head, rows)
        return hashlib.sha256(ticks.data).hexdigest()
    sizes = np.array(widths, dtype=np.int64)[order]
    starts = np.cumsum(sizes) - sizes
    stream = np.empty(int(sizes.sum()), np.uint8)
    for i, (head, (_, rows)) in enumerate(zip(heads, kinds)):
        rec = np.empty((rows.shape[0], widths[i]), np.uint8)
        _records(rec, head, rows)
        stream[starts[order == i][:, None] + np.arange(widths[i])] = rec
    return hashlib.sha256(stream.data).hexdigest()


# Fields decoded per channel (their shapes and types: the LCM type's, lcm_arrays.py).
_FIELDS: dict[str, tuple[str, ...]] = {
    SAMPLE: ("tick", "t_s", *(name for name, _ in SAMPLE_FIELDS)),
    COMMAND: ("tick", "t_s", "tau_Nm", "fm_N", "uj_N", "mode"),
    TELEMETRY: ("tick", "t_s", "xc", "xc_des", "err", "err_dot", "s", "u1", "f1_hat", "tau_tracking", "tau_avsc",
                "fm_unsat", "grip_integral", "saturated"),
    TRUTH: ("tick", "t_s", "q", "qd", "payload_pose", "contact_force_N", "energy_J", "work_actuators_J",
            "work_nonconservative_J", "momentum"),
    CAN: ("tick", "direction", "id", "len", "frame_time_ns"),
    MODE: ("tick", "source", "from_mode", "to_mode", "cause", "plausibility", "channel"),
    TIMING: ("tick", "exec_us", "wake_latency_us", "period_us", "cycle_slips", "deadline_misses", "rejected_samples",
             "lost_samples", "max_exec_us"),
}
TYPE_OF = {SAMPLE: "sensor_sample_t", COMMAND: "actuator_cmd_t", TELEMETRY: "ctrl_telemetry_batch_t",
           TRUTH: "plant_truth_t", TIMING: "timing_batch_t", CAN: "can_frame_t", MODE: "mode_event_t"}
BATCHED = (TELEMETRY, TIMING)  # these carry `count` records of several control cycles


def _column_type(field: np.dtype) -> type:
    return np.int64 if field.base.kind in "iub" else np.float64


def channel_columns(channel: str, messages: np.ndarray) -> dict[str, np.ndarray]:
    """A channel's table (read_log's `channels[channel]`) from its decoded messages
    (lcm_arrays.decode): the fields of _FIELDS, integers as int64, the others float64, arrays
    (n, width); a batch contributes its first `count` records (as Python slices them)."""
    if channel not in BATCHED:
        return {k: messages[k].astype(_column_type(messages.dtype[k])) for k in _FIELDS[channel]}
    records = messages["records"]  # (batches, slots)
    slots = records.shape[1]
    count = messages["count"].astype(np.int64)
    count = np.clip(np.where(count < 0, count + slots, count), 0, slots)
    rows: slice | np.ndarray = np.flatnonzero(np.arange(slots) < count[:, None])
    if bool((count[:-1] == slots).all()):  # full batches but the last: the records are a prefix
        rows = slice(0, int(count.sum()))
    return {k: records[k].astype(_column_type(records.dtype[k])).reshape(-1, *records.dtype[k].shape)[rows]
            for k in _FIELDS[channel]}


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


def run_info_of(types: ModuleType, payload: bytes) -> dict[str, str]:
    """A run info message as RunLog.run_info holds it."""
    info = types.run_info_t.decode(payload)
    return {k: getattr(info, k) for k in ("config_toml", "gain_hash", "git_commit", "tool_versions", "role")}


def read_log(path: Path, build_dir: Path) -> RunLog:
    from .lcm_arrays import decode, fixed_dtype

    types = lcm_types(build_dir)
    classes = {ch: getattr(types, t) for ch, t in TYPE_OF.items()}
    sizes = {ch: fixed_dtype(cls).itemsize for ch, cls in classes.items()}
    fingerprints = {ch: cls._get_packed_fingerprint() for ch, cls in classes.items()}
    payloads: dict[str, list[bytes]] = {ch: [] for ch in TYPE_OF}
    kind_of: dict[tuple[str, int], int] = {}  # the digest's events by (channel, size): log_digest's kinds
    kinds: list[list[bytes]] = []
    order: list[int] = []
    out = RunLog()
    can_sha = hashlib.sha256()
    can_last: dict[bytes, bytes] = {}  # the last event hashed per direction and id
    for ev in events(path):
        ch, data = ev.channel, ev.data
        out.counts[ch] = out.counts.get(ch, 0) + 1
        if ch in DIGEST_CHANNELS:
            kind = kind_of.setdefault((ch, len(data)), len(kind_of))
            if kind == len(kinds):
                kinds.append([])
            kinds[kind].append(data)
            order.append(kind)
        elif ch == CAN and struct.unpack_from(">q", data, 8)[0] >= 0:  # after the 8-byte type hash
            event = can_canonical(data)
            if can_last.get(data[_CAN_KEY]) != event:  # else a copy: left out
                can_last[data[_CAN_KEY]] = event
                can_sha.update(ch.encode() + b"\0" + struct.pack(">I", len(data)) + event)
        if ch in payloads:
            size = sizes[ch]  # a longer payload decodes as its first `size` bytes (as the class decodes it)
            if len(data) < size or data[:8] != fingerprints[ch]:
                out.undecodable[ch] = out.undecodable.get(ch, 0) + 1
            else:
                payloads[ch].append(data[:size])
        elif ch == RUN_INFO:
            out.run_info.append(run_info_of(types, data))
    out.digest = log_digest([(ch, np.frombuffer(b"".join(kinds[i]), np.uint8).reshape(len(kinds[i]), size))
                             for (ch, size), i in kind_of.items()], np.array(order, dtype=np.int64))
    if out.counts.get(CAN):
        out.can_digest = can_sha.hexdigest()
    for ch, rows in payloads.items():
        if ch in (TIMING, CAN, MODE) and not rows:
            continue  # no timing channel (in-process run), no CAN frames (not a CAN run), no mode change
        out.channels[ch] = channel_columns(ch, decode(classes[ch], b"".join(rows)))
    return out


def config_toml_of(log: RunLog) -> str:
    """The configuration text the run used (the first run info carrying one; "" if none does)."""
    return next((i["config_toml"] for i in log.run_info if i["config_toml"]), "")
