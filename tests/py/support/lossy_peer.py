"""A scripted lockstep peer that loses datagrams on purpose, for tests/py/test_retransmission.py
(run inside the test's private network namespace, next to one real SIL process; never on a
shared network).

It plays the other side of a recorded clean run (its run.lcmlog): as `plant` it publishes the
recorded samples to a real flexarm_firmware and checks its commands; as `firmware` it answers a
real flexarm_plant_sil with the recorded commands and checks its samples. At the ticks of
--lose it behaves as a lost datagram looks to that side (docs/sil.md, "Retransmission"):

  plant,    sample:K   sample K is not sent until the firmware's quiet heartbeat asks for it;
  plant,    command:K  command K is received and dropped; the heartbeat gets sample K again,
                       and the firmware must send command K again, the same bytes;
  firmware, command:K  command K is not sent; a heartbeat after 25 ms; sample K must come again;
  firmware, sample:K   sample K is ignored as if lost; a heartbeat; it must come again;
  firmware, dup:K      command K is sent twice (a duplicated datagram).

With --markers, the protocol of a run with message faults (each tick ends with the plant's TICK
and the firmware's TICK_DONE):

  plant,    tick:K     sample K and its marker are not sent; after the heartbeat, the marker only;
  plant,    done:K     TICK_DONE K is dropped; the heartbeat gets the marker again, and the
                       firmware must end the tick again;
  firmware, tick:K     sample K and its marker are ignored; a heartbeat; the marker must come again;
  firmware, done:K     TICK_DONE K is held back; a heartbeat; the marker must come again.

Writes what it saw as JSON to --out. Usage:
  python lossy_peer.py {plant|firmware} --lcm-py DIR --log CLEAN.lcmlog --run-id ID --lose K1:T1,...
                       [--markers] --out OUT.json
"""

from __future__ import annotations

import argparse
import json
import struct
import sys
import time
import zlib
from pathlib import Path
from typing import Any, Callable, Optional

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "tools"))
from flexarm_py.supervisor import network  # noqa: E402

SAMPLE, COMMAND, CONTROL = "FLEXARM_SAMPLE", "FLEXARM_COMMAND", "FLEXARM_RUN_CONTROL"
IDENTITY = slice(8, 20)  # run_id (int64) and epoch (int32) after the 8-byte type hash
EPOCH = 0x5EED           # ours: the real process learns it from our first message
HEARTBEAT_AFTER_S = 0.025  # a quiet firmware's heartbeat comes after 20 ms of silence
WAIT_S = 5.0


def tick_of(data: bytes) -> int:
    return struct.unpack_from(">q", data, 20)[0]  # the field after the identity


def canonical(data: bytes) -> bytes:
    """The message without who sent it and its CRC (what log_digest hashes)."""
    return data[:8] + bytes(12) + data[20:-4] + bytes(4)


def restamp(data: bytes, run_id: int) -> bytes:
    """A recorded message as ours: our identity, sealed again (zlib's CRC-32, big-endian)."""
    b = bytearray(data)
    b[IDENTITY] = struct.pack(">qi", run_id, EPOCH)
    b[-4:] = zlib.crc32(bytes(b[:-4])).to_bytes(4, "big")
    return bytes(b)


class Peer:
    def __init__(self, lcm_mod: Any, types: Any, run_id: int) -> None:
        self.lc = lcm_mod.LCM(network.LCM_URL)
        self.types = types
        self.run_id = run_id
        self.inbox: list[tuple[str, bytes]] = []
        for ch in (SAMPLE, COMMAND, CONTROL):
            self.lc.subscribe(ch, lambda c, d: self.inbox.append((c, bytes(d)))).set_queue_capacity(10000)
        self.seq = 0
        self.seen: dict[str, int] = {"heartbeats": 0, "copies": 0}

    def theirs(self, ch: str, data: bytes) -> bool:
        if ch == CONTROL:
            m = self.types.run_control_t.decode(data)
            return bool(m.run_id == self.run_id and m.epoch != EPOCH)
        run_id, epoch = struct.unpack_from(">qi", data, 8)
        return bool(run_id == self.run_id and epoch != EPOCH)

    def poll(self, want: Callable[[str, bytes], bool], seconds: float) -> Optional[tuple[str, bytes]]:
        """The next message of the other side that `want` takes within seconds (others are dropped)."""
        end = time.monotonic() + seconds
        while True:
            while self.inbox:
                ch, data = self.inbox.pop(0)
                if self.theirs(ch, data) and want(ch, data):
                    return ch, data
            if time.monotonic() > end:
                return None
            self.lc.handle_timeout(5)

    def next(self, want: Callable[[str, bytes], bool], what: str) -> tuple[str, bytes]:
        got = self.poll(want, WAIT_S)
        if got is None:
            raise SystemExit(f"lossy_peer: no {what} within {WAIT_S} s")
        return got

    def heartbeat_from_them(self, tick: Optional[int] = None) -> int:
        def hb(ch: str, data: bytes) -> bool:
            if ch != CONTROL:
                return False
            m = self.types.run_control_t.decode(data)
            return bool(m.command == self.types.run_control_t.CMD_HEARTBEAT and (tick is None or m.tick == tick))
        _, data = self.next(hb, f"heartbeat (tick {tick})")
        self.seen["heartbeats"] += 1
        return int(self.types.run_control_t.decode(data).tick)

    def control(self, command: int, tick: int) -> None:
        m = self.types.run_control_t()
        m.run_id, m.epoch, m.command, m.tick = self.run_id, EPOCH, command, tick
        self.seq += 1
        m.seq = self.seq
        self.lc.publish(CONTROL, m.encode())


def recorded(log: Path, lcm_mod: Any) -> tuple[list[bytes], list[bytes]]:
    samples: list[bytes] = []
    commands: list[bytes] = []
    for ev in lcm_mod.EventLog(str(log), "r"):
        if ev.channel == SAMPLE:
            samples.append(ev.data)
        elif ev.channel == COMMAND:
            commands.append(ev.data)
    return samples, commands


def play_plant(p: Peer, samples: list[bytes], commands: list[bytes], lose: dict[int, str]) -> dict[str, Any]:
    """We are the plant; the real firmware answers."""
    rc = p.types.run_control_t
    p.heartbeat_from_them(-1)  # its boot heartbeat: it is up
    identical = 0
    resent_identical: list[bool] = []
    is_command = lambda k: (lambda ch, d: ch == COMMAND and tick_of(d) == k)  # noqa: E731
    for k, s in enumerate(samples):
        if lose.get(k) == "sample":
            p.heartbeat_from_them(k - 1)  # it still has k - 1: it asks
        p.lc.publish(SAMPLE, restamp(s, p.run_id))
        _, cmd = p.next(is_command(k), f"command {k}")
        if lose.get(k) == "command":  # dropped: it must send the same bytes again
            p.heartbeat_from_them(k)
            p.lc.publish(SAMPLE, restamp(s, p.run_id))
            _, again = p.next(is_command(k), f"command {k} again")
            resent_identical.append(again == cmd)
        identical += canonical(cmd) == canonical(commands[k])
    p.control(rc.CMD_STOP, len(samples))
    return {"commands": len(samples), "identical": identical, "resent_identical": resent_identical}


def play_firmware(p: Peer, samples: list[bytes], commands: list[bytes], lose: dict[int, str]) -> dict[str, Any]:
    """We are the firmware; the real plant sends its samples."""
    rc = p.types.run_control_t
    identical = 0
    retransmitted_identical: list[bool] = []
    first: Optional[tuple[str, bytes]] = None
    end = time.monotonic() + WAIT_S
    while first is None and time.monotonic() < end:  # boot heartbeats until its first sample
        p.control(rc.CMD_HEARTBEAT, -1)
        first = p.poll(lambda ch, d: ch == SAMPLE and tick_of(d) == 0, 0.02)
    if first is None:
        raise SystemExit(f"lossy_peer: no sample 0 within {WAIT_S} s")
    sample = first[1]
    for k in range(len(samples)):
        if k > 0:
            _, sample = p.next(lambda ch, d, k=k: ch == SAMPLE and tick_of(d) == k, f"sample {k}")
        fate = lose.get(k)
        if fate in ("command", "sample"):  # silence: its answer, or the sample itself, was lost
            time.sleep(HEARTBEAT_AFTER_S)
            p.control(rc.CMD_HEARTBEAT, k if fate == "command" else k - 1)
            _, again = p.next(lambda ch, d, k=k: ch == SAMPLE and tick_of(d) == k, f"sample {k} again")
            retransmitted_identical.append(again == sample)
        identical += canonical(sample) == canonical(samples[k])
        answer = restamp(commands[k], p.run_id)
        p.lc.publish(COMMAND, answer)
        if fate == "dup":
            p.lc.publish(COMMAND, answer)
    p.next(lambda ch, d: ch == CONTROL and p.types.run_control_t.decode(d).command == rc.CMD_STOP, "STOP")
    return {"samples": len(samples), "identical": identical, "retransmitted_identical": retransmitted_identical}


def play_plant_marked(p: Peer, samples: list[bytes], commands: list[bytes], lose: dict[int, str]) -> dict[str, Any]:
    """We are the plant of a run with message faults (every tick ends with markers); the real
    firmware answers."""
    rc = p.types.run_control_t
    p.heartbeat_from_them(-1)
    first_lost = min((k for k, fate in lose.items() if fate == "tick"), default=len(samples))
    identical, done_again = 0, 0
    is_command = lambda k: (lambda ch, d: ch == COMMAND and tick_of(d) == k)  # noqa: E731

    def done(k: int) -> None:
        p.next(lambda ch, d: ch == CONTROL and rc.decode(d).command == rc.CMD_TICK_DONE and rc.decode(d).tick == k,
               f"TICK_DONE {k}")

    for k, s in enumerate(samples):
        if lose.get(k) == "tick":  # the sample and its marker lost: it asks, the marker comes again
            p.heartbeat_from_them(k - 1)
        else:
            p.lc.publish(SAMPLE, restamp(s, p.run_id))
        p.control(rc.CMD_TICK, k)
        _, cmd = p.next(is_command(k), f"command {k}")
        done(k)
        if lose.get(k) == "done":  # dropped: it must end the tick again
            p.heartbeat_from_them(k)
            p.control(rc.CMD_TICK, k)
            done(k)
            done_again += 1
        identical += k < first_lost and canonical(cmd) == canonical(commands[k])
    p.control(rc.CMD_STOP, len(samples))
    return {"commands": len(samples), "identical_before_loss": identical, "first_lost": first_lost,
            "tick_done_again": done_again}


def play_firmware_marked(p: Peer, samples: list[bytes], commands: list[bytes], lose: dict[int, str]) -> dict[str, Any]:
    """We are the firmware of a run with message faults; the real plant sends its samples, each
    followed by its TICK marker."""
    rc = p.types.run_control_t
    markers_again = 0

    def marker(k: int) -> None:
        p.next(lambda ch, d: ch == CONTROL and rc.decode(d).command == rc.CMD_TICK and rc.decode(d).tick == k,
               f"TICK {k}")

    first: Optional[tuple[str, bytes]] = None
    end = time.monotonic() + WAIT_S
    while first is None and time.monotonic() < end:
        p.control(rc.CMD_HEARTBEAT, -1)
        first = p.poll(lambda ch, d: ch == SAMPLE and tick_of(d) == 0, 0.02)
    if first is None:
        raise SystemExit(f"lossy_peer: no sample 0 within {WAIT_S} s")
    for k in range(len(samples)):
        if k > 0:
            p.next(lambda ch, d, k=k: ch == SAMPLE and tick_of(d) == k, f"sample {k}")
        marker(k)
        fate = lose.get(k)
        if fate == "tick":  # as if the sample and its marker were lost: only the marker comes again
            time.sleep(HEARTBEAT_AFTER_S)
            p.control(rc.CMD_HEARTBEAT, k - 1)
            marker(k)
            markers_again += 1
        p.lc.publish(COMMAND, restamp(commands[k], p.run_id))
        if fate == "done":  # as if our TICK_DONE were lost
            time.sleep(HEARTBEAT_AFTER_S)
            p.control(rc.CMD_HEARTBEAT, k)
            marker(k)
            markers_again += 1
        p.control(rc.CMD_TICK_DONE, k)
    p.next(lambda ch, d: ch == CONTROL and rc.decode(d).command == rc.CMD_STOP, "STOP")
    return {"samples": len(samples), "markers_again": markers_again}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("role", choices=("plant", "firmware"))
    ap.add_argument("--lcm-py", required=True, help="directory of the generated python package `flexarm`")
    ap.add_argument("--log", required=True, type=Path, help="the clean run's run.lcmlog")
    ap.add_argument("--run-id", required=True, type=int)
    ap.add_argument("--lose", default="", help="comma-separated KIND:TICK (sample, command, dup; "
                                               "with --markers: tick, done)")
    ap.add_argument("--markers", action="store_true",
                    help="the protocol of a run with message faults: TICK and TICK_DONE end every tick")
    ap.add_argument("--out", required=True, type=Path)
    args = ap.parse_args()
    sys.path.insert(0, args.lcm_py)
    import lcm
    import flexarm as types

    lose = {int(t): kind for kind, t in (x.split(":") for x in args.lose.split(",") if x)}
    samples, commands = recorded(args.log, lcm)
    peer = Peer(lcm, types, args.run_id)
    play = {("plant", False): play_plant, ("firmware", False): play_firmware,
            ("plant", True): play_plant_marked, ("firmware", True): play_firmware_marked}[(args.role, args.markers)]
    result = play(peer, samples, commands, lose)
    result["heartbeats_seen"] = peer.seen["heartbeats"]
    args.out.write_text(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
