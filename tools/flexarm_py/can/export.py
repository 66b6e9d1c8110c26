"""The CAN frames of a SIL run (channel FLEXARM_CAN of its run.lcmlog) as a .blf or .asc file,
written with python-can's writers: for python-can, cantools and CAN tools (CANoe, ...).

Every FLEXARM_CAN event (lcm_types/can_frame_t.lcm: one frame the plant sent or received, in
order) becomes one `can.Message`: arbitration_id, is_extended_id, is_fd, bitrate_switch,
dlc = len (the byte count, as python-can keeps it), data (the first len bytes), is_rx
(direction DIR_RX), channel 0 (python-can's writers store it as 1 and its readers return 0).

Time stamps (`time_base`):
- "wall": the event time of the log (wall clock, microseconds), in seconds since the epoch.
- "tick": tick / rate_hz plus 1 us per frame within the tick (in log order): independent of
  the wall clock (lockstep runs of one configuration get the same times) and aligned with the
  run's t_k = k / rate.
  rate_hz is the [scenario] rate_hz of the run info's configuration (1000 when absent). The
  frames before the first SYNC (tick -1: the start handshake) share the interval of tick 0,
  ahead of its SYNC, so no time is negative (python-can's BLF writer clamps negative offsets).

Top level: standard library only (commands/can.py and commands/run.py import this module for --help);
python-can, lcm and the generated LCM types are imported in the functions.
"""

from __future__ import annotations

import os
import struct
from pathlib import Path
from typing import Any, Dict, Iterator, List, Optional, Tuple

from ..errors import FlexarmError

CAN_CHANNEL = "FLEXARM_CAN"
RUN_INFO_CHANNEL = "FLEXARM_RUN_INFO"
LOG_NAME = "run.lcmlog"
SUFFIXES = (".asc", ".blf")
TIME_BASES = ("wall", "tick")
DEFAULT_RATE_HZ = 1000.0
TICK_STEP_S = 1e-6  # in-tick offset per frame with --time tick
_LCM_SYNC = b"\xed\xa1\xda\x01"  # every event of an LCM log starts with this word

# The leading fields of can_frame_t after its 8-byte fingerprint: tick, direction, id, extended,
# fd, brs, len, data[64] (a fast path; _frame_decoder checks it against the generated type)
_FRAME = struct.Struct(">8sqbibbbb64s")

#: A frame: (event time [us], tick, direction, id, extended, fd, brs, data)
Frame = Tuple[int, int, int, int, bool, bool, bool, bytes]


def resolve_log(log: Path) -> Path:
    """LOG itself, or LOG/run.lcmlog for a run directory; FlexarmError (exit 2) when unusable."""
    if log.is_dir():
        inner = log / LOG_NAME
        if not inner.is_file():
            raise FlexarmError(f"{log}: a directory without {LOG_NAME} (not a run directory)", 2)
        log = inner
    elif not log.exists():
        raise FlexarmError(f"{log}: no such file", 2)
    elif not log.is_file():
        raise FlexarmError(f"{log}: not a regular file", 2)
    try:
        with open(log, "rb") as f:
            head = f.read(4)
    except OSError as e:
        raise FlexarmError(f"{log}: cannot read: {e}", 2) from e
    if head != _LCM_SYNC:
        raise FlexarmError(f"{log}: not an LCM log" + (" (empty file)" if not head else ""), 2)
    return log


def check_out(out: Path) -> str:
    """The format of the output file ("asc" or "blf"), from its suffix."""
    suffix = out.suffix.lower()
    if suffix not in SUFFIXES:
        raise FlexarmError(f"{out}: unsupported output suffix {suffix or '(none)'!r}: "
                           "write a .blf or .asc file", 2)
    if out.is_dir():
        raise FlexarmError(f"{out}: is a directory", 2)
    from ..out_path import check_writable_file
    check_writable_file(out)
    return suffix[1:]


def rate_from_config(config_toml: str) -> Optional[float]:
    """[scenario] rate_hz of a configuration text (None when absent or not valid TOML)."""
    import tomllib

    try:
        scenario = tomllib.loads(config_toml).get("scenario", {})
    except tomllib.TOMLDecodeError:
        return None
    rate = scenario.get("rate_hz") if isinstance(scenario, dict) else None
    return float(rate) if isinstance(rate, (int, float)) and rate > 0 else None


def _frame_decoder(types: Any) -> Tuple[bytes, int, bool]:
    """The can_frame_t fingerprint, its encoded size, and whether its leading fields have the layout
    of _FRAME (checked on a probe frame encoded by the generated type; fields appended later do not
    matter; otherwise the generated decoder is used)."""
    fingerprint: bytes = types.can_frame_t._get_packed_fingerprint()
    probe = types.can_frame_t()
    probe.tick, probe.direction, probe.id, probe.extended, probe.fd, probe.brs, probe.len = \
        -123456789, 1, 0x1ABCDEF, True, True, False, 7
    probe.data = bytes(range(64))
    raw = probe.encode()
    fast = (len(raw) >= _FRAME.size and
            _FRAME.unpack_from(raw) == (fingerprint, -123456789, 1, 0x1ABCDEF, 1, 1, 0, 7, bytes(range(64))))
    return fingerprint, len(raw), fast


def read_can_frames(log: Path, build_dir: Path) -> Tuple[List[Frame], Dict[str, Any]]:
    """The FLEXARM_CAN frames of an LCM log (already resolved) and facts about the log:
    rate_hz (from the run info), skipped (undecodable events), can_events."""
    import lcm

    from ..lcm_gen import lcm_types

    types = lcm_types(build_dir)
    fingerprint, size, fast = _frame_decoder(types)
    frames: List[Frame] = []
    rate: Optional[float] = None
    skipped = 0
    events = 0
    try:
        eventlog = lcm.EventLog(str(log), "r")
    except (IOError, OSError) as e:
        raise FlexarmError(f"{log}: cannot open LCM log: {e}", 2) from e
    unpack = _FRAME.unpack_from
    try:
        for ev in eventlog:
            ch = ev.channel
            if ch == CAN_CHANNEL:
                events += 1
                data = ev.data
                try:
                    if fast:
                        if len(data) != size:
                            raise ValueError("not a can_frame_t")
                        fp, tick, direction, fid, ext, fd, brs, n, payload = unpack(data)
                        if fp != fingerprint:
                            raise ValueError("not a can_frame_t")
                    else:
                        m = types.can_frame_t.decode(data)
                        tick, direction, fid, ext, fd, brs, n, payload = \
                            m.tick, m.direction, m.id, m.extended, m.fd, m.brs, m.len, bytes(m.data)
                except (ValueError, struct.error, EOFError):
                    skipped += 1
                    continue
                if not 0 <= n <= 64 or direction not in (0, 1) or fid < 0:
                    skipped += 1
                    continue
                frames.append((ev.timestamp, tick, direction, fid, bool(ext), bool(fd), bool(brs), payload[:n]))
            elif ch == RUN_INFO_CHANNEL and rate is None:
                try:
                    info = types.run_info_t.decode(ev.data)
                except (ValueError, struct.error, EOFError):
                    continue
                if info.config_toml:
                    rate = rate_from_config(info.config_toml)
    finally:
        eventlog.close()
    if events == 0:
        raise FlexarmError(f"{log}: no {CAN_CHANNEL} channel: not a CAN run "
                           "(record one with `tools/flexarm run --transport can`)", 2)
    if not frames:
        raise FlexarmError(f"{log}: none of its {events} {CAN_CHANNEL} events decodes as the can_frame_t of "
                           f"{build_dir} (a log of another version of the type?)", 2)
    return frames, {"rate_hz": rate or DEFAULT_RATE_HZ, "skipped": skipped, "can_events": events}


def frame_times(frames: List[Frame], time_base: str, rate_hz: float) -> Iterator[float]:
    """The time stamp [s] of every frame in the given time base (see the module docstring)."""
    if time_base == "wall":
        for f in frames:
            yield f[0] / 1e6
        return
    if time_base != "tick":
        raise FlexarmError(f"unknown time base {time_base!r} (wall or tick)", 2)
    cap = max(int(1.0 / rate_hz / TICK_STEP_S) - 1, 0)  # the offset stays inside the tick
    current: Optional[int] = None
    j = 0
    for f in frames:
        tick = max(f[1], 0)
        if tick != current:
            current, j = tick, 0
        yield tick / rate_hz + min(j, cap) * TICK_STEP_S
        j += 1


def export_can_log(log_path: Path, out: Path, build_dir: Path, time_base: str = "wall") -> Dict[str, Any]:
    """Writes the FLEXARM_CAN frames of log_path (a run.lcmlog or a run directory) to out (.blf or
    .asc by suffix) and returns a summary: path, format, time_base, rate_hz, frames, tx, rx,
    skipped (undecodable events), first_s, last_s, span_s (time stamps as written), first_tick,
    last_tick. The file appears complete or not at all (written aside, then renamed).
    Raises FlexarmError (exit code 2) for a missing or non-LCM log, a log without CAN frames and
    an unsupported suffix; FlexarmError (1) when the file cannot be written."""
    import can

    if time_base not in TIME_BASES:
        raise FlexarmError(f"unknown time base {time_base!r} (wall or tick)", 2)
    fmt = check_out(out)
    log = resolve_log(log_path)
    frames, facts = read_can_frames(log, build_dir)
    rate = float(facts["rate_hz"])

    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.{os.getpid()}.part")
    tx = 0
    first_s = last_s = 0.0
    Message = can.Message
    try:
        writer: Any = can.ASCWriter(str(tmp)) if fmt == "asc" else can.BLFWriter(str(tmp))
        try:
            write = writer.on_message_received
            for i, (f, t) in enumerate(zip(frames, frame_times(frames, time_base, rate))):
                _, _, direction, fid, ext, fd, brs, data = f
                tx += direction
                if i == 0:
                    first_s = t
                last_s = t
                write(Message(timestamp=t, arbitration_id=fid, is_extended_id=ext, is_fd=fd,
                              bitrate_switch=brs, dlc=len(data), data=data, is_rx=direction == 0,
                              channel=0, check=False))
        finally:
            writer.stop()
        os.replace(tmp, out)
    except OSError as e:
        raise FlexarmError(f"{out}: cannot write: {e}") from e
    finally:
        if tmp.exists():
            tmp.unlink()
    return {"path": str(out), "format": fmt, "time_base": time_base, "rate_hz": rate, "frames": len(frames),
            "tx": tx, "rx": len(frames) - tx, "skipped": facts["skipped"], "first_s": first_s, "last_s": last_s,
            "span_s": last_s - first_s, "first_tick": frames[0][1] if frames else 0,
            "last_tick": frames[-1][1] if frames else 0}


def summary_line(r: Dict[str, Any]) -> str:
    """One line for stderr about an export_can_log result."""
    skipped = f", {r['skipped']} undecodable events skipped" if r["skipped"] else ""
    return (f"can export: {r['frames']} frames (tx {r['tx']}, rx {r['rx']}{skipped}), "
            f"{r['time_base']} time {r['first_s']:.6f} .. {r['last_s']:.6f} s (span {r['span_s']:.6f} s, "
            f"ticks {r['first_tick']} .. {r['last_tick']}) -> {r['path']}")
