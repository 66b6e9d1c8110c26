"""The flooder of `[[faults.flood]]` (docs/sil.md, "Floods"): one small process per entry that
the supervisor (flexarm_py/supervisor/supervise.py) starts in the run's network namespace beside the plant and
the firmware. It sends `rate_hz` messages per second on one channel from `at_s` to
`at_s + duration_s` (wall seconds after its start, which is the processes' start) and then
writes what it sent to its record file (JSON), also when it is stopped early (SIGTERM).

- LCM channel (FLEXARM_SAMPLE, FLEXARM_COMMAND, FLEXARM_RUN_CONTROL), kind "garbage": random
  bytes (24 to 200) that are no message of any type (their type hash is random);
  kind "foreign": the first message the run sends on the channel (the flooders listen
  before the processes start: the supervisor waits until each says so, `listening` on its
  stdout, so the capture sees the handshake's run control too), with another
  run_id written into its identity bytes and, on the sealed channels, its CRC-32 made valid
  again: a well-formed message of another run.
- channel "can" (the udp_multicast bus), kind "garbage": datagrams that are not python-can's
  format (a first byte no msgpack value starts with, then random bytes); kind "foreign": the
  first frames the run sends on the bus from its first SYNC on (up to 16 distinct ids; not the
  boot-up and pre-operational announcements before it, whose replay is a restart), captured and
  sent again as they were: well-formed frames with valid E2E CRCs but stale counters.

The entries are validated by both processes at boot (firmware/config/flood_fault_config.hpp);
the flooder only reads them. It needs the lcm and python-can packages of the venv, not the
C++ build.
"""

from __future__ import annotations

import argparse
import json
import random
import signal
import socket
import struct
import sys
import time
import zlib
from pathlib import Path
from typing import Any, Callable, Optional

from . import network

SEALED = ("FLEXARM_SAMPLE", "FLEXARM_COMMAND")  # their last field is a CRC-32 (message_crc.hpp)
IDENTITY_OFFSET = 8  # run_id after LCM's 8-byte type hash (lcm_messages.hpp kIdentityOffset)
KEYS = ("channel", "kind", "rate_hz", "at_s", "duration_s")
CAPTURE_TIMEOUT_S = 30.0
MAX_CAN_TEMPLATES = 16
LISTENING = "listening"  # the flooder's one line on stdout: it hears the channel (supervise.py waits for it)

_stop: list[int] = []


def floods_of(doc: dict[str, Any], out: Path) -> list[dict[str, Any]]:
    """The [[faults.flood]] entries of a parsed configuration, each with what its flooder needs
    (record file in out, LCM URL, CAN group and port); [] without any. Malformed entries are
    left out: the processes refuse them at boot, naming the key."""
    entries = doc.get("faults", {}).get("flood", [])
    if not isinstance(entries, list):
        return []
    transport = doc.get("transport", {})
    can = transport.get("can", {})
    floods = []
    for i, e in enumerate(entries):
        if not isinstance(e, dict) or any(k not in e for k in KEYS):
            continue
        floods.append({**{k: e[k] for k in KEYS}, "record": str(out / f"flood_{i}.json"),
                       "lcm_url": str(transport.get("lcm_url", network.LCM_URL)),
                       "can_group": str(can.get("group", network.CAN_GROUP)),
                       "can_port": int(can.get("port", network.CAN_PORT))})
    return floods


def add_flood_records(metrics: dict[str, Any], out: Path) -> None:
    """metrics["faults"]["injected"]["flood_<channel>"]: the messages sent per channel, and
    metrics["faults"]["floods"]: the records, from the run's flood_<i>.json files."""
    records = []
    for path in sorted(out.glob("flood_*.json")):
        try:
            records.append(json.loads(path.read_text()))
        except (OSError, ValueError):
            continue  # a flooder that never wrote: nothing to count
    if not records:
        return
    faults = metrics.setdefault("faults", {})
    injected = faults.setdefault("injected", {})
    for r in records:
        key = f"flood_{r['channel']}"
        injected[key] = injected.get(key, 0) + int(r["sent"])
    faults["floods"] = records


class _Sender:
    """One channel's sender: send() one message; what it sent and failed to send."""

    def __init__(self, send: Callable[[], object]) -> None:
        self.send_one, self.sent, self.errors = send, 0, 0

    def send(self) -> None:
        try:
            self.send_one()
            self.sent += 1
        except OSError:
            self.errors += 1


def _garbage(rng: random.Random) -> bytes:
    return bytes(rng.getrandbits(8) for _ in range(rng.randint(24, 200)))


def _lcm_sender(f: dict[str, Any], rng: random.Random, deadline: float, listening: Callable[[], None]) -> _Sender:
    import lcm

    lc = lcm.LCM(f["lcm_url"])
    channel = f["channel"]
    if f["kind"] == "garbage":
        return _Sender(lambda: lc.publish(channel, _garbage(rng)))
    captured: list[bytes] = []
    sub = lc.subscribe(channel, lambda ch, data: captured.append(bytes(data)) if not captured else None)
    listening()
    while not captured and not _stop and time.monotonic() < deadline:
        lc.handle_timeout(20)
    lc.unsubscribe(sub)
    if not captured:
        raise RuntimeError(f"no message on {channel} to capture")
    msg = bytearray(captured[0])
    (run_id,) = struct.unpack_from(">q", msg, IDENTITY_OFFSET)
    struct.pack_into(">q", msg, IDENTITY_OFFSET, (run_id ^ 0x5A5A_5A5A_5A5A_5A5A) & 0x7FFF_FFFF_FFFF_FFFF or 1)
    if channel in SEALED:
        struct.pack_into(">I", msg, len(msg) - 4, zlib.crc32(bytes(msg[:-4])) & 0xFFFF_FFFF)
    data = bytes(msg)
    return _Sender(lambda: lc.publish(channel, data))


def _can_sender(f: dict[str, Any], rng: random.Random, deadline: float, listening: Callable[[], None]) -> _Sender:
    to = (f["can_group"], int(f["can_port"]))
    if f["kind"] == "garbage":
        raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        raw.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)  # never beyond this host
        return _Sender(lambda: raw.sendto(b"\xc1" + _garbage(rng), to))
    import can

    sync_id = int(f["can_sync_id"])  # from the DBC (runs/sil.py floods_of_config)
    bus = can.Bus(interface="udp_multicast", channel=f["can_group"], port=int(f["can_port"]))
    listening()
    templates: dict[int, Any] = {}
    first = 0.0
    while not _stop and time.monotonic() < deadline and len(templates) < MAX_CAN_TEMPLATES:
        m = bus.recv(0.02)
        if m is None:
            if templates and time.monotonic() - first > 0.05:
                break
            continue
        if not templates:
            if m.arbitration_id != sync_id or m.is_extended_id:
                continue  # before the run's first tick
            first = time.monotonic()
        templates.setdefault(m.arbitration_id, m)
    if not templates:
        raise RuntimeError("no frame on the CAN bus to capture")
    frames = list(templates.values())
    turn = [0]

    def send() -> None:
        bus.send(frames[turn[0] % len(frames)])
        turn[0] += 1

    return _Sender(send)


def flood(f: dict[str, Any], say_listening: Callable[[], None] = lambda: None) -> dict[str, Any]:
    """Sends the flood f and returns its record. say_listening() is called once, as soon as the
    flooder hears the channel (or needs not: garbage), or fails to; at_s counts from then, when
    the supervisor starts the processes."""
    t0 = time.monotonic()
    said: list[bool] = []

    def listening() -> None:
        nonlocal t0
        if not said:
            said.append(True)
            t0 = time.monotonic()
            say_listening()

    rng = random.Random(f"{f['channel']}/{f['kind']}")
    rate, at, duration = float(f["rate_hz"]), float(f["at_s"]), float(f["duration_s"])
    record: dict[str, Any] = {k: f[k] for k in KEYS}
    record.update({"sent": 0, "send_errors": 0})
    try:  # a foreign flood captures its templates from the start: the run's first messages
        make = _can_sender if f["channel"] == "can" else _lcm_sender
        sender = make(f, rng, t0 + at + min(duration, CAPTURE_TIMEOUT_S), listening)
    except (RuntimeError, OSError, ImportError) as e:
        listening()
        record["error"] = str(e)
        return record
    listening()
    while not _stop and time.monotonic() - t0 < at:
        time.sleep(min(0.01, max(0.0, at - (time.monotonic() - t0))))
    start = time.monotonic()
    record["started_wall_s"] = round(start - t0, 3)
    end = t0 + at + duration
    while not _stop and (now := time.monotonic()) < end:
        due = min(int((now - start) * rate) + 1, int((end - start) * rate))
        while sender.sent + sender.errors < due and not _stop:
            sender.send()
        time.sleep(0.0005)
    record.update({"sent": sender.sent, "send_errors": sender.errors,
                   "ended_wall_s": round(time.monotonic() - t0, 3)})
    return record


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(description="internal: flood one channel of a SIL run ([[faults.flood]])")
    ap.add_argument("--flood", required=True, help="the entry (JSON, as floods_of gives it)")
    args = ap.parse_args(argv)
    f = json.loads(args.flood)
    signal.signal(signal.SIGTERM, lambda signum, frame: _stop.append(signum))
    signal.signal(signal.SIGINT, lambda signum, frame: _stop.append(signum))
    def say_listening() -> None:
        sys.stdout.write(LISTENING + "\n")
        sys.stdout.flush()
    record = flood(f, say_listening)
    Path(f["record"]).write_text(json.dumps(record) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
