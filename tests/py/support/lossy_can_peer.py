"""A scripted lockstep CAN peer that loses SYNC and TICK_DONE frames on purpose, for
tests/py/test_can_retransmission.py (run inside the test's private network namespace, next to one
real SIL process; never on a shared network).

It plays the other side of a recorded clean CAN run (its run.lcmlog: every frame the plant sent
and received, per tick, on FLEXARM_CAN), with python-can's udp_multicast bus:

  nodes  the arm's nodes and EGSE for a real flexarm_firmware: on SYNC k the plant's recorded
         frames of tick k (heartbeats, state frames, TICK_DONE k; STOP at the end); it records
         the firmware's command frames per tick and compares them with the clean run's;
  fc     the flight computer for a real flexarm_plant_sil: SYNC k, then, once TICK_DONE k has
         come, command k (the recorded frames); it compares the plant's frames with the clean run's.

--lose K1:T1,... says where (docs/sil.md, "Retransmission"):

  nodes, sync:K  SYNC K is lost: no answer to it; the firmware's copy of SYNC K is answered;
  nodes, drop:K  JD2_STATE of tick K is lost (the tick then needs TICK_DONE K to end);
  nodes, done:K  JD2_STATE and TICK_DONE of tick K are lost; TICK_DONE K again (the same
                 bytes) on the firmware's copy of SYNC K;
  fc,    sync:K  SYNC K is lost: sent only after 25 ms (as the firmware's copy would come);
  fc,    done:K  TICK_DONE K is lost: command K is not sent; after 25 ms SYNC K again (the same
                 bytes), and the plant must send TICK_DONE K again, the same bytes.

Frames are identified by the DBC's names; the peer's own frames (multicast loopback) by the
ids it sends. Writes what it saw as JSON to --out. Usage:
  python lossy_can_peer.py {nodes|fc} --build DIR --log CLEAN.lcmlog --lose K1:T1,... --out OUT.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any, Optional

import can

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "tools"))
from flexarm_py.can import dbc as can_dbc  # noqa: E402
from flexarm_py.lcm_gen import lcm_types  # noqa: E402
from flexarm_py.logs.lcmlog import CAN, events  # noqa: E402

LOST_FOR_S = 0.025  # a quiet firmware sends SYNC again after 20 ms
WAIT_S = 5.0
Frame = tuple[int, bool, bool, bool, bytes]  # id, extended, fd, brs, data


def recorded(log: Path, build: Path) -> tuple[dict[int, list[Frame]], dict[int, list[Frame]]]:
    """The clean run's frames the plant sent (tx) and received (rx), by tick (-1: the handshake)."""
    t = lcm_types(build).can_frame_t
    tx: dict[int, list[Frame]] = {}
    rx: dict[int, list[Frame]] = {}
    for ev in events(log):
        if ev.channel != CAN:
            continue
        m = t.decode(ev.data)
        f = (int(m.id), bool(m.extended), bool(m.fd), bool(m.brs), bytes(m.data)[:m.len])
        (tx if m.direction == t.DIR_TX else rx).setdefault(int(m.tick), []).append(f)
    return tx, rx


class Peer:
    def __init__(self, own_ids: set[int]) -> None:
        self.db = can_dbc.load("fd")
        self.ids = {m.name: m.frame_id for m in self.db.messages}
        self.own = own_ids
        self.bus = can.Bus(interface="udp_multicast", channel="239.74.163.2", fd=True)

    def send(self, f: Frame) -> None:
        self.bus.send(can.Message(arbitration_id=f[0], is_extended_id=f[1], is_fd=f[2], bitrate_switch=f[3],
                                  data=f[4]))

    def recv(self, until: float) -> Optional[Frame]:
        """The next frame not our own, or None at `until`."""
        while True:
            left = until - time.monotonic()
            if left <= 0:
                return None
            msg = self.bus.recv(timeout=left)
            if msg is None:
                return None
            if msg.arbitration_id in self.own:
                continue
            return (msg.arbitration_id, msg.is_extended_id, msg.is_fd, msg.bitrate_switch, bytes(msg.data))

    def field(self, f: Frame, name: str) -> Any:
        return self.db.decode_message(f[0], f[4], decode_choices=False)[name]

    def is_(self, f: Frame, name: str) -> bool:
        return f[0] == self.ids[name] and not f[1]


def play_nodes(tx: dict[int, list[Frame]], rx: dict[int, list[Frame]], lose: set[tuple[str, int]]) -> dict[str, Any]:
    p = Peer({f[0] for frames in tx.values() for f in frames})
    command_ids = {f[0] for k, frames in rx.items() if k >= 0 for f in frames} - {p.ids["SYNC"], p.ids["HB_FC"]}
    out: dict[str, Any] = {"sync_copies": 0, "sync_copy_ticks": [], "tick_done_again": 0, "commands": {},
                           "syncs_lost": 0}
    print("ready", flush=True)
    while True:  # the firmware's announcement, then the boot-up heartbeats and START
        f = p.recv(time.monotonic() + 60)
        assert f is not None, "no flight computer heartbeat"
        if p.is_(f, "HB_FC"):
            break
    for g in tx[-1]:
        p.send(g)
    last_k, answered, held_done = -1, True, None
    stop_at = max(tx)
    commands: dict[int, list[str]] = {}

    def answer(k: int) -> None:
        nonlocal held_done
        lost = {"drop", "done"} & {what for what, at in lose if at == k}
        for g in tx.get(k, []):
            if lost and p.is_(g, "JD2_STATE"):
                continue
            if ("done", k) in lose and p.is_(g, "RUN_CONTROL") and p.field(g, "Command") == 2:
                held_done = g
                continue
            p.send(g)

    while last_k < stop_at:
        f = p.recv(time.monotonic() + WAIT_S)
        assert f is not None, f"the firmware went quiet after tick {last_k}"
        if p.is_(f, "SYNC"):
            k = int(p.field(f, "Tick"))
            if k == last_k:  # the firmware's copy of SYNC k
                out["sync_copies"] += 1
                out["sync_copy_ticks"].append(k)
                if not answered:
                    answered = True
                    answer(k)
                elif held_done is not None:
                    p.send(held_done)
                    held_done = None
                    out["tick_done_again"] += 1
                continue
            last_k, answered = k, ("sync", k) not in lose
            if answered:
                answer(k)
            else:
                out["syncs_lost"] += 1
        elif f[0] in command_ids:
            commands.setdefault(last_k, []).append(f[4].hex())
    clean = {k: [g[4].hex() for g in frames if g[0] in command_ids] for k, frames in rx.items() if k >= 0}
    clean = {k: v for k, v in clean.items() if v}
    out["commands"] = len(commands)
    out["identical"] = sum(1 for k, v in commands.items() if clean.get(k) == v)
    out["first_difference"] = next((k for k in sorted(clean) if commands.get(k) != clean[k]), None)
    out["command_frames"] = [commands.get(k, []) for k in sorted(clean)]
    return out


def play_fc(tx: dict[int, list[Frame]], rx: dict[int, list[Frame]], lose: set[tuple[str, int]]) -> dict[str, Any]:
    p = Peer({f[0] for frames in rx.values() for f in frames})
    out: dict[str, Any] = {"ticks": 0, "identical": 0, "tick_done_again_identical": []}
    print("ready", flush=True)
    hello = next(f for f in rx[-1] if p.is_(f, "HB_FC"))
    started = False
    while not started:  # announce until EGSE's START
        p.send(hello)
        until = time.monotonic() + 0.02
        while (f := p.recv(until)) is not None:
            if p.is_(f, "RUN_CONTROL") and p.field(f, "Command") == 0:
                started = True
    last = max(rx)
    for k in range(0, last + 1):
        frames = rx.get(k, [])
        first_cmd = next((i for i, g in enumerate(frames) if not (p.is_(g, "SYNC") or p.is_(g, "HB_FC"))),
                         len(frames))
        if ("sync", k) in lose:
            time.sleep(LOST_FOR_S)  # lost on the wire: what arrives is the copy
        for g in frames[:first_cmd]:
            p.send(g)
        if k == max(tx):  # SYNC of the tick after the last: the plant sends STOP
            while (f := p.recv(time.monotonic() + WAIT_S)) is not None:
                if p.is_(f, "RUN_CONTROL") and p.field(f, "Command") == 1:
                    out["stopped"] = True
                    return out
            raise AssertionError("no STOP from the plant")
        got: list[Frame] = []
        done: Optional[Frame] = None
        until = time.monotonic() + WAIT_S
        while done is None:
            f = p.recv(until)
            assert f is not None, f"no TICK_DONE {k} from the plant"
            got.append(f)
            if p.is_(f, "RUN_CONTROL") and p.field(f, "Command") == 2 and p.field(f, "Tick") == k:
                done = f
        out["ticks"] += 1
        out["identical"] += [g[4] for g in got] == [g[4] for g in tx.get(k, [])]
        if ("done", k) in lose:  # our TICK_DONE k was lost: quiet, then SYNC k again
            time.sleep(LOST_FOR_S)
            p.send(frames[0])
            f = p.recv(time.monotonic() + WAIT_S)
            assert f is not None, f"no TICK_DONE {k} again"
            out["tick_done_again_identical"].append(f == done)
        for g in frames[first_cmd:]:
            p.send(g)
    raise AssertionError("the log has no STOP")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("role", choices=("nodes", "fc"))
    ap.add_argument("--build", required=True, type=Path)
    ap.add_argument("--log", required=True, type=Path)
    ap.add_argument("--lose", default="")
    ap.add_argument("--out", required=True, type=Path)
    a = ap.parse_args()
    lose = {(w, int(k)) for w, k in (item.split(":") for item in a.lose.split(",") if item)}
    tx, rx = recorded(a.log, a.build)
    out = (play_nodes if a.role == "nodes" else play_fc)(tx, rx, lose)
    a.out.write_text(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
