"""`flexarm can`: the arm's CAN bus from the Python side: the DBC files, a live monitor, a
logger (.asc / .blf), an offline decoder and the export of a CAN run's frames (.blf / .asc),
all over python-can's unmodified udp_multicast interface and cantools, plus the code
generation step the build runs (docs/can.md)."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any, Callable, List, Optional

from ..can.dbc import DEFAULT_GROUP as _DEFAULT_GROUP, DEFAULT_PORT as _DEFAULT_PORT  # standard library only
from ..paths import ENTRY_SCRIPT

_PROFILES = ("fd", "classic")

_DESCRIPTION = """\
The arm's CAN bus: one CAN FD profile at 1 kHz (firmware/drivers/can/flexarm.dbc) and a classical
CAN profile at 250 Hz (firmware/drivers/can/flexarm_classic.dbc), carried between processes by
python-can's udp_multicast wire format (IPv4 group {group}, port {port}), which the C++
firmware and plant speak natively. See docs/can.md for the frames, E2E protection and bus load.

Subcommands:
  dbc      print the path of a profile's DBC file
  monitor  print the decoded frames of the bus live (Ctrl-C stops)
  log      record the bus into a .asc or .blf file (python-can writers)
  decode   decode a recorded .asc or .blf file with the DBC files
  export   write the CAN frames of a SIL run's log (run.lcmlog) as a .blf or .asc file
  codegen  write the C++ the build generates from the DBC files (metadata, frame conversions)

The bus exists only inside a network namespace with loopback multicast: run monitor and log
inside it (`--netns NAME` with `tools/flexarm netns up NAME`, or `ip netns exec`)."""

_DECODE_NOTE = """\
Frames are decoded with the DBC of their format: CAN FD frames with flexarm.dbc, classical
frames with flexarm_classic.dbc (--profile auto, the default), or with one DBC (--profile,
--dbc). Each line: receive time, id (hex), FD/CAN, length, frame name, e2e=ok|crc (the E2E
CRC recomputed from the frame, see docs/can.md) and the signals with units. Ids that no DBC
knows are printed raw and counted."""


def _bus_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--channel", default=_DEFAULT_GROUP,
                   help=f"IPv4 multicast group of the udp_multicast bus (default {_DEFAULT_GROUP})")
    p.add_argument("--port", type=int, default=_DEFAULT_PORT, help=f"UDP port (default {_DEFAULT_PORT})")
    p.add_argument("--netns", metavar="NAME",
                   help="run inside the named network namespace (`ip netns exec NAME`; see `tools/flexarm netns`)")


def _decoder_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--profile", choices=("auto",) + _PROFILES, default="auto",
                   help="DBC to decode with: auto (by frame format), fd or classic (default auto)")
    p.add_argument("--dbc", type=Path, help="decode with this DBC file instead")


def register(subparsers: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    p = subparsers.add_parser("can", help="the arm's CAN bus: DBC path, monitor, log, decode, export",
                              description=_DESCRIPTION.format(group=_DEFAULT_GROUP, port=_DEFAULT_PORT), formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="can_command", metavar="SUBCOMMAND", required=True)

    d = sub.add_parser("dbc", help="print the path of the DBC file",
                       description="Print the absolute path of a profile's DBC file (the single source of the "
                                   "frame layout): flexarm.dbc (CAN FD, 1 kHz, the configured profile) or "
                                   "flexarm_classic.dbc (classical CAN, 250 Hz).")
    d.add_argument("--profile", choices=_PROFILES, default="fd", help="fd (default) or classic")
    d.set_defaults(func=_run_dbc, needs_venv=False)

    m = sub.add_parser("monitor", help="print decoded frames live (python-can udp_multicast + cantools)",
                       description="Join the udp_multicast bus with python-can and print every frame decoded "
                                   "with the DBC, until Ctrl-C (SIGINT) or SIGTERM, --count or --duration; then "
                                   "a summary on stderr. Malformed datagrams are counted, not fatal.\n\n"
                                   + _DECODE_NOTE, formatter_class=argparse.RawDescriptionHelpFormatter)
    _bus_args(m)
    _decoder_args(m)
    m.add_argument("--count", type=int, default=0, help="stop after N frames (default: no limit)")
    m.add_argument("--duration", type=float, default=0.0, help="stop after S seconds (default: no limit)")
    m.set_defaults(func=_run_monitor, needs_venv=True)

    lg = sub.add_parser("log", help="record the bus to FILE.asc or FILE.blf",
                        description="Record every frame of the udp_multicast bus into a Vector ASC (.asc) or "
                                    "BLF (.blf) file with python-can's writers, until Ctrl-C (SIGINT), SIGTERM or "
                                    "--duration. The file is valid even when nothing was recorded. Prints the "
                                    "number of frames recorded (and malformed datagrams skipped) on stderr.")
    lg.add_argument("--out", type=Path, required=True, help="FILE.asc or FILE.blf to write")
    lg.add_argument("--duration", type=float, default=0.0, help="stop after S seconds (default: until a signal)")
    _bus_args(lg)
    lg.set_defaults(func=_run_log, needs_venv=True)

    dc = sub.add_parser("decode", help="decode a recorded FILE.asc or FILE.blf with the DBC",
                        description="Print the decoded signals of every frame of a .asc or .blf file (python-can "
                                    "readers, cantools), then a summary: frames, decoded, unknown ids (counted "
                                    "per id), undecodable frames, E2E CRC errors. Exit 0, or 2 when the file "
                                    "cannot be read.\n\n" + _DECODE_NOTE,
                        formatter_class=argparse.RawDescriptionHelpFormatter)
    dc.add_argument("file", type=Path, help="FILE.asc or FILE.blf")
    _decoder_args(dc)
    dc.add_argument("--json", action="store_true",
                    help="one JSON object per frame ({t, id, fd, name, e2e, signals}), then {\"summary\": ...}")
    dc.set_defaults(func=_run_decode, needs_venv=True)

    ex = sub.add_parser("export", help="a CAN run's frames (run.lcmlog) as FILE.blf or FILE.asc",
                        description="Write the frames of the FLEXARM_CAN channel of a SIL run over CAN (`tools/"
                                    "flexarm run --transport can`: every frame the plant sent or received, in "
                                    "order) as a .blf or .asc file with python-can's writers, for python-can, "
                                    "cantools (`can decode`) and CAN tools. Each frame keeps its id, format (FD, "
                                    "BRS, extended), data and direction (Tx: sent by the plant, Rx: received by "
                                    "it), on channel 1 of the file (python-can's readers return channel 0). "
                                    "Prints a one-line summary on stderr. Exit 2 when LOG is missing, not an "
                                    "LCM log or not a CAN run, or the suffix is neither .blf nor .asc.",
                        epilog="Time stamps: --time wall (default) is the wall time the frame passed the plant "
                               "(the log's event time); --time tick is tick / rate_hz ([scenario] rate_hz of "
                               "the run's configuration, 1000 by default) plus 1 us per frame within the tick, "
                               "in log order, independent of the wall clock (the start handshake before the "
                               "first SYNC shares tick 0's interval). python-can's .asc files "
                               "store times relative to the first frame (its ASCReader returns them so by "
                               "default); .blf files keep the absolute start to the millisecond.")
    ex.add_argument("log", type=Path, metavar="LOG", help="run.lcmlog of a CAN run, or its run directory")
    ex.add_argument("--out", type=Path, required=True, help="FILE.blf or FILE.asc to write")
    ex.add_argument("--time", choices=("wall", "tick"), default="wall", dest="time_base",
                    help="time stamps: wall (the log's event times, default) or tick (tick / rate)")
    ex.add_argument("--build", type=Path, metavar="DIR",
                    help="build tree with the generated LCM types (default build/release)")
    ex.set_defaults(func=_run_export, needs_venv=True)

    cg = sub.add_parser("codegen", help="(build) write the C++ metadata and frame conversions from the DBC files",
                        description="Check both DBC files against the invariants the firmware relies on (E2E "
                                    "fields, frame formats, cycle times, ids, the SensorSample / ActuatorCommand "
                                    "field of every signal) and write the C++ header of ids, frame and signal "
                                    "metadata (flexarm_can_dbc.hpp) and the per-frame conversions between the "
                                    "structs and the cantools codec (flexarm_can_frames.inc). The build runs "
                                    "this, next to `cantools generate_c_source` for the pack/unpack code.")
    cg.add_argument("--header", type=Path, required=True, help="metadata header to write")
    cg.add_argument("--frames", type=Path, required=True,
                    help="C++ to write: SensorSample / ActuatorCommand <-> frames (included by can_messages.cpp)")
    cg.set_defaults(func=_run_codegen, needs_venv=True)


# --- helpers -------------------------------------------------------------------------------

def _reexec_in_netns(args: argparse.Namespace) -> None:
    """Replaces this process by the same command inside `ip netns exec NAME` (without --netns)."""
    argv = list(sys.argv[1:])
    out: List[str] = []
    skip = False
    for a in argv:
        if skip:
            skip = False
            continue
        if a == "--netns":
            skip = True
            continue
        if a.startswith("--netns="):
            continue
        out.append(a)
    sys.stdout.flush()
    sys.stderr.flush()
    cmd = ["ip", "netns", "exec", args.netns, sys.executable, str(ENTRY_SCRIPT), *out]
    try:
        os.execvp("ip", cmd)
    except OSError as e:
        from ..errors import FlexarmError
        raise FlexarmError(f"cannot run `ip netns exec {args.netns}`: {e}") from e


class _Stop:
    """SIGINT and SIGTERM end the loop between two frames (the file or summary is still written)."""

    def __init__(self) -> None:
        import signal

        self.requested = False
        self._old: List[Any] = []
        for sig in (signal.SIGINT, signal.SIGTERM):
            self._old.append((sig, signal.signal(sig, self._handler)))

    def _handler(self, signum: int, frame: Any) -> None:
        self.requested = True

    def restore(self) -> None:
        import signal

        for sig, old in self._old:
            signal.signal(sig, old)


def _open_bus(args: argparse.Namespace) -> Any:
    import can

    from ..errors import FlexarmError

    try:
        return can.Bus(interface="udp_multicast", channel=args.channel, port=args.port)
    except (can.CanError, OSError) as e:
        raise FlexarmError(f"cannot join the udp_multicast bus {args.channel}:{args.port}: {e} "
                           "(run inside a network namespace with loopback multicast: docs/can.md)", 4) from e


def _receive_loop(args: argparse.Namespace, on_message: Callable[[Any], bool], what: str) -> int:
    """Receives until a signal, the duration or on_message returning False; returns malformed datagrams."""
    import time

    import can

    bus = _open_bus(args)
    stop = _Stop()
    print(f"{what} on udp_multicast {args.channel}:{args.port} (Ctrl-C stops)", file=sys.stderr, flush=True)
    malformed = 0
    deadline = time.monotonic() + args.duration if args.duration > 0 else None
    try:
        while not stop.requested:
            timeout = 0.1
            if deadline is not None:
                left = deadline - time.monotonic()
                if left <= 0:
                    break
                timeout = min(timeout, left)
            try:
                msg = bus.recv(timeout=timeout)
            except can.CanOperationError:
                malformed += 1
                continue
            if msg is not None and not on_message(msg):
                break
    finally:
        stop.restore()
        bus.shutdown()
    return malformed


# --- subcommands ---------------------------------------------------------------------------

def _run_dbc(args: argparse.Namespace) -> int:
    from ..can.dbc import dbc_path

    print(dbc_path(args.profile))
    return 0


def _run_monitor(args: argparse.Namespace) -> int:
    if args.netns:
        _reexec_in_netns(args)
    from ..can.dbc import BusDecoder, DecodeSummary, format_decoded

    decoder = BusDecoder(args.profile, args.dbc)
    summary = DecodeSummary()

    def on_message(msg: Any) -> bool:
        d = decoder.decode(msg)
        summary.add(msg, d)
        try:
            print(format_decoded(msg, d), flush=True)
        except BrokenPipeError:
            return False
        return not (args.count and summary.frames >= args.count)

    malformed = _receive_loop(args, on_message, "monitor: listening")
    for line in summary.lines():
        print(f"monitor: {line}", file=sys.stderr)
    print(f"monitor: malformed datagrams: {malformed}", file=sys.stderr)
    return 0


def _run_log(args: argparse.Namespace) -> int:
    if args.netns:
        _reexec_in_netns(args)
    import can

    from ..errors import FlexarmError

    suffix = args.out.suffix.lower()
    if suffix not in (".asc", ".blf"):
        raise FlexarmError(f"{args.out}: the log must be a .asc or .blf file", 2)
    if args.out.is_dir():
        raise FlexarmError(f"{args.out}: is a directory", 2)
    from ..out_path import check_writable_file
    check_writable_file(args.out)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    writer: Any = can.ASCWriter(str(args.out)) if suffix == ".asc" else can.BLFWriter(str(args.out))
    count = 0

    def on_message(msg: Any) -> bool:
        nonlocal count
        writer.on_message_received(msg)
        count += 1
        return True

    try:
        malformed = _receive_loop(args, on_message, f"log: recording into {args.out}")
    finally:
        writer.stop()
    print(f"log: {count} frames recorded into {args.out} (malformed datagrams skipped: {malformed})",
          file=sys.stderr)
    return 0


def _run_decode(args: argparse.Namespace) -> int:
    import can

    from ..can.dbc import BusDecoder, DecodeSummary, format_decoded
    from ..errors import FlexarmError

    if not args.file.is_file():
        raise FlexarmError(f"{args.file}: no such file", 2)
    if args.file.suffix.lower() not in (".asc", ".blf"):
        raise FlexarmError(f"{args.file}: expected a .asc or .blf file", 2)
    decoder = BusDecoder(args.profile, args.dbc)
    summary = DecodeSummary()
    try:
        reader: Optional[Any] = can.LogReader(str(args.file))
        assert reader is not None
        for msg in reader:
            if msg.is_error_frame or msg.is_remote_frame:
                continue
            d = decoder.decode(msg)
            summary.add(msg, d)
            print(_json_line(msg, d) if args.json else format_decoded(msg, d))
    except BrokenPipeError:
        return 0
    except (ValueError, OSError, EOFError, can.CanError) as e:  # python-can's readers raise these on bad files
        raise FlexarmError(f"{args.file}: cannot read: {e}", 2) from e
    if args.json:
        import json

        print(json.dumps({"summary": {"frames": summary.frames, "decoded": summary.decoded,
                                      "unknown_ids": {f"0x{k:03X}": v for k, v in sorted(summary.unknown.items())},
                                      "undecodable": summary.undecodable, "e2e_crc_errors": summary.e2e_bad,
                                      "per_frame": summary.per_name}}))
    else:
        for line in summary.lines():
            print(line)
    return 0


def _run_export(args: argparse.Namespace) -> int:
    from ..can.export import export_can_log, summary_line
    from ..paths import build_dir

    result = export_can_log(args.log, args.out, args.build or build_dir("release"), args.time_base)
    print(summary_line(result), file=sys.stderr)
    return 0


def _json_line(msg: Any, d: Any) -> str:
    import json

    from ..out_path import json_safe

    def plain(v: Any) -> Any:
        return v if isinstance(v, (int, float)) else str(v)  # named choices as their names

    # Strict JSON, one object a line: a signal that decodes to NaN (garbage on the bus) is null.
    line = {"t": msg.timestamp, "id": msg.arbitration_id, "fd": bool(msg.is_fd), "len": len(msg.data),
            "name": d.name, "e2e": d.e2e, "error": d.error, "data": bytes(msg.data).hex(),
            "signals": {k: plain(v) for k, v in d.signals.items()}}
    return json.dumps(json_safe(line), allow_nan=False)


def _write_if_changed(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    if not path.exists() or path.read_text() != text:  # keep the mtime: no needless rebuilds
        path.write_text(text)


def _run_codegen(args: argparse.Namespace) -> int:
    from ..can.dbc import render_frames, render_header

    _write_if_changed(args.header, render_header())
    _write_if_changed(args.frames, render_frames())
    print(f"CAN metadata header: {args.header}, frame conversions: {args.frames}")
    return 0
