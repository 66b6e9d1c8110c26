"""The Cortex-M7 image as the flight computer of a lockstep SIL run (`flexarm pil run`,
docs/target.md "Closed loop"): this process stands where flexarm_firmware stands on the LCM
bus, and the image under QEMU mps2-an500 computes every command.

The image is the one `pil replay` runs, unchanged: it reads its sample records from one
semihosting file and writes its command records to another (firmware/target/pil_format.hpp).
Here both are named pipes, so each sample the plant publishes is stepped when it arrives and
its command goes back on the bus before the plant's next tick: the plant's lockstep is the
image's. What the bridge does is the LCM link's part of the flight software (fsw/lcm_link.cpp),
no more: boot heartbeats until the first sample; each sample's E2E CRC, type, size, run
identity, tick and time stamp checked (a bad one counted and dropped); the command stamped with
the run's identity and sealed; a copy of the sample last answered answered with the same bytes
again, and a heartbeat after 20 ms of silence (docs/sil.md, "Retransmission"); STOP ends the run.
It computes nothing: the sample's values go to the image as the bits the plant sent, the
command's come back as the image computed them.

The image runs the whole flight cycle (sample monitor, mode manager, controller, command check)
with the run's [safety] (--policy: its policy record, written ahead of the samples). Faulted
runs are refused by `flexarm pil run`: this bridge carries the image's commands, not its mode
events, so their log could not be the host's.

Exit codes (exit_codes.py): 0 the plant's STOP came and the image finished; 3 no sample for
--peer-timeout (10 s before the first); 4 the image died or stopped answering; 6 SIGINT/SIGTERM.
The generated LCM types come from --lcm-py.
"""

from __future__ import annotations

import argparse
import json
import os
import select
import signal
import struct
import subprocess
import sys
import tempfile
import time
import zlib
from collections import deque
from pathlib import Path
from typing import Any, Optional

from .. import exit_codes
from ..supervisor import network
from .replay import (COMMAND_RECORD_BYTES, HEADER_BYTES, MACHINE, SAMPLE_FIELDS, TARGET, TRAILER_FIELDS, qemu_argv)

SAMPLE, COMMAND, CONTROL = "FLEXARM_SAMPLE", "FLEXARM_COMMAND", "FLEXARM_RUN_CONTROL"
HEARTBEAT_S = 0.020   # as fsw/lcm_link.hpp: boot heartbeats, and after this long without a sample
BOOT_TIMEOUT_S = 10.0  # for the plant's first sample (it starts beside us)
IMAGE_TIMEOUT_S = 5.0  # one step takes well under a millisecond under QEMU
_stop = {"signal": 0}


class BridgeError(Exception):
    def __init__(self, message: str, code: int) -> None:
        super().__init__(message)
        self.code = code


def sealed(data: bytes) -> bool:
    return len(data) > 4 and zlib.crc32(data[:-4]).to_bytes(4, "big") == data[-4:]


def seal(data: bytes) -> bytes:
    return data[:-4] + zlib.crc32(data[:-4]).to_bytes(4, "big")


class Image:
    """The image under QEMU, fed through two named pipes."""

    def __init__(self, elf: Path, policy: bytes) -> None:
        self.dir = Path(tempfile.mkdtemp(prefix="flexarm-pil-loop-"))
        os.mkfifo(self.dir / "samples.fifo")
        os.mkfifo(self.dir / "commands.fifo")
        self.qemu = subprocess.Popen(qemu_argv(elf, "samples.fifo", "commands.fifo"), cwd=self.dir,
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        self.out = self._open(self.dir / "samples.fifo", os.O_WRONLY)  # the image opens its input first
        os.write(self.out, policy)  # the run's [safety], read before the image opens its output (< PIPE_BUF)
        self.inp = self._open(self.dir / "commands.fifo", os.O_RDONLY)
        self.header = self._read(HEADER_BYTES, "its header")
        self.steps = 0

    def _open(self, path: Path, mode: int) -> int:
        end = time.monotonic() + IMAGE_TIMEOUT_S
        while True:
            try:
                return os.open(path, mode | os.O_NONBLOCK)
            except OSError:  # ENXIO: a pipe's write end opens only once the image reads it
                if self.qemu.poll() is not None or time.monotonic() > end:
                    raise BridgeError(f"the image did not open {path.name}: {self.console()}", exit_codes.TRANSPORT)
                time.sleep(0.002)

    def _read(self, n: int, what: str) -> bytes:
        buf = b""
        end = time.monotonic() + IMAGE_TIMEOUT_S
        while len(buf) < n:
            left = end - time.monotonic()
            if left <= 0:
                raise BridgeError(f"the image gave no {what} within {IMAGE_TIMEOUT_S:g} s", exit_codes.TRANSPORT)
            ready, _, _ = select.select([self.inp], [], [], left)
            chunk = os.read(self.inp, n - len(buf)) if ready else b""
            if ready and not chunk and self.qemu.poll() is not None:
                raise BridgeError(f"the image ended before {what}: {self.console()}", exit_codes.TRANSPORT)
            if not chunk:
                time.sleep(0.0005)  # no writer yet (the image opens its output after its input)
            buf += chunk
        return buf

    def step(self, record: bytes) -> bytes:
        os.write(self.out, record)  # one record, under PIPE_BUF: written whole
        self.steps += 1
        return self._read(COMMAND_RECORD_BYTES, f"command for step {self.steps}")

    def finish(self) -> dict[str, int]:
        """End of input: the image writes its trailer and exits."""
        os.close(self.out)
        trailer = self._read(8 * len(TRAILER_FIELDS), "trailer")
        try:
            self.qemu.wait(timeout=IMAGE_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            raise BridgeError("the image did not exit after its input ended", exit_codes.TRANSPORT)
        if self.qemu.returncode != 0:
            raise BridgeError(f"the image exited {self.qemu.returncode}: {self.console()}", exit_codes.TRANSPORT)
        return dict(zip(TRAILER_FIELDS, struct.unpack(f"<{len(TRAILER_FIELDS)}Q", trailer)))

    def console(self) -> str:
        if self.qemu.poll() is None:
            return "(running)"
        assert self.qemu.stdout is not None
        text = self.qemu.stdout.read().decode(errors="replace").strip()
        return text.splitlines()[-1] if text else "(no output)"

    def close(self) -> None:
        if self.qemu.poll() is None:
            self.qemu.kill()
            self.qemu.wait()
        for fd in (self.out, self.inp):
            try:
                os.close(fd)
            except OSError:
                pass
        for f in ("samples.fifo", "commands.fifo"):
            (self.dir / f).unlink(missing_ok=True)
        self.dir.rmdir()


def sample_record(s: Any) -> bytes:
    """An LCM sensor_sample_t as the image's sample record: tick, t_s, the 19 channels."""
    values = [float(v) for name, width in SAMPLE_FIELDS
              for v in (getattr(s, name) if width > 1 else [getattr(s, name)])]
    return struct.pack(f"<qd{len(values)}d", s.tick, s.t_s, *values)


class Bridge:
    def __init__(self, types: Any, lcm_mod: Any, run_id: int, peer_timeout_s: float, rate_hz: float) -> None:
        self.types = types
        self.lc = lcm_mod.LCM(network.LCM_URL)
        self.run_id = run_id
        self.epoch = int.from_bytes(os.urandom(4), "big") & 0x7FFF_FFFF or 1
        self.peer_epoch: Optional[int] = None
        self.peer_timeout_s = peer_timeout_s
        self.rate_hz = rate_hz
        self.inbox: deque[tuple[str, bytes]] = deque()  # a flood queues here: O(1) at both ends
        for ch in (SAMPLE, CONTROL):
            self.lc.subscribe(ch, lambda c, d: self.inbox.append((c, bytes(d)))).set_queue_capacity(100000)
        self.seq = 0
        self.last_tick = -1
        self.last_command = b""
        self.stats = {"samples_received": 0, "commands_sent": 0, "commands_resent": 0, "duplicate_samples": 0,
                      "rejected_samples": 0, "crc_failures": 0, "foreign_messages": 0, "suspect_messages": 0,
                      "control_rejected": 0,
                      "quiet_heartbeats": 0}

    def heartbeat(self) -> None:
        m = self.types.run_control_t()
        m.run_id, m.epoch, m.command, m.tick = self.run_id, self.epoch, self.types.run_control_t.CMD_HEARTBEAT, \
            self.last_tick
        self.seq += 1
        m.seq = self.seq
        self.lc.publish(CONTROL, m.encode())

    def ours(self, run_id: int, epoch: int, announces: bool) -> bool:
        """The plant's message (fsw run_identity.hpp: learnt from its first, a restart not followed)."""
        if run_id != self.run_id or epoch == self.epoch:
            self.stats["foreign_messages"] += run_id != self.run_id
            return False
        if self.peer_epoch is None and announces:
            self.peer_epoch = epoch
        if epoch != self.peer_epoch:
            self.stats["suspect_messages"] += 1  # an epoch that announced nothing: corrupted, or not our plant
            return False
        return True

    def command_message(self, record: bytes) -> bytes:
        w = struct.unpack("<q7dq", record)
        c = self.types.actuator_cmd_t()
        c.run_id, c.epoch, c.tick, c.t_s = self.run_id, self.epoch, w[0], w[1]
        c.tau_Nm, c.fm_N, c.uj_N, c.mode, c.status_flags = list(w[2:5]), list(w[5:7]), w[7], int(w[8]), 0
        c.crc = 0
        return seal(c.encode())

    def decoded(self, cls: Any, data: bytes) -> Optional[Any]:
        """data as a message of cls, or None: another type, truncated or too long (any sender
        may seal garbage with a valid CRC: the CRC says intact, not ours)."""
        try:
            m = cls.decode(data)
        except (ValueError, struct.error, IndexError):
            return None
        return m if len(m.encode()) == len(data) else None

    def on_sample(self, data: bytes, image: Image) -> None:
        self.stats["samples_received"] += 1
        if not sealed(data):
            self.stats["crc_failures"] += 1
            self.stats["rejected_samples"] += 1
            return
        s = self.decoded(self.types.sensor_sample_t, data)
        if s is None:
            self.stats["rejected_samples"] += 1
            return
        if not self.ours(s.run_id, s.epoch, s.tick == 0):
            self.stats["samples_received"] -= 1
            return
        if not abs(s.t_s - s.tick / self.rate_hz) <= 1e-6 / self.rate_hz:  # as fsw/sample_validation.hpp
            self.stats["rejected_samples"] += 1
            return
        if s.tick == self.last_tick and self.last_command:  # a retransmission: its command was lost
            self.stats["samples_received"] -= 1
            self.stats["duplicate_samples"] += 1
            self.lc.publish(COMMAND, self.last_command)
            self.stats["commands_resent"] += 1
            return
        if s.tick != self.last_tick + 1:
            self.stats["rejected_samples"] += 1  # lockstep: the next tick only
            return
        self.last_command = self.command_message(image.step(sample_record(s)))
        self.last_tick = s.tick
        self.lc.publish(COMMAND, self.last_command)
        self.stats["commands_sent"] += 1

    def is_stop(self, data: bytes) -> bool:
        m = self.decoded(self.types.run_control_t, data)
        if m is None:
            self.stats["control_rejected"] += 1
            return False
        return bool(m.command == self.types.run_control_t.CMD_STOP and m.seq >= 0
                    and self.ours(m.run_id, m.epoch, False))

    def run(self, image: Image) -> None:
        last_sample = time.monotonic()
        last_beat = 0.0
        while not _stop["signal"]:
            while self.inbox:
                ch, data = self.inbox.popleft()
                if ch == SAMPLE:
                    before = self.last_tick
                    self.on_sample(data, image)
                    if self.last_tick != before:
                        last_sample = time.monotonic()
                elif self.is_stop(data):
                    return
            now = time.monotonic()
            timeout = self.peer_timeout_s if self.last_tick >= 0 else max(self.peer_timeout_s, BOOT_TIMEOUT_S)
            if now - last_sample > timeout:
                raise BridgeError(f"no sample for {timeout:g} s: plant lost", exit_codes.PEER_LOST)
            if now - last_sample >= HEARTBEAT_S and now - last_beat >= HEARTBEAT_S:
                self.heartbeat()  # at boot, and while quiet: the plant sends its sample again
                last_beat = now
                self.stats["quiet_heartbeats"] += self.last_tick >= 0
            self.lc.handle_timeout(int(HEARTBEAT_S * 1000))


def _on_signal(signum: int, frame: object) -> None:
    _stop["signal"] = signum


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(prog="flexarm_py.target.flight_computer", description=__doc__.split("\n\n")[0])
    ap.add_argument("--lcm-py", required=True, type=Path, help="the generated python package `flexarm` (its parent)")
    ap.add_argument("--image", required=True, type=Path, help="the PIL image (build/m7/flexarm_m7_pil.elf)")
    ap.add_argument("--run-id", required=True, type=int)
    ap.add_argument("--peer-timeout", type=float, default=network.PEER_TIMEOUT_S, metavar="S")
    ap.add_argument("--rate-hz", type=float, default=1000.0, help="the control rate (the image's: the paper's)")
    ap.add_argument("--stats", required=True, type=Path, help="write the bridge's counts and the image's figures here")
    ap.add_argument("--policy", required=True, type=Path,
                    help="the image's policy record of the run's [safety] (tools/ground/pil_policy.cpp)")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(args.lcm_py))
    import lcm

    import flexarm as types

    signal.signal(signal.SIGTERM, _on_signal)
    signal.signal(signal.SIGINT, _on_signal)
    bridge = Bridge(types, lcm, args.run_id, args.peer_timeout, args.rate_hz)
    t0 = time.monotonic()
    code, reason, trailer = exit_codes.OK, "", {}
    image: Optional[Image] = None
    try:
        image = Image(args.image, args.policy.read_bytes())
        bridge.run(image)
        if _stop["signal"]:
            code, reason = exit_codes.INTERRUPTED, f"signal {_stop['signal']}"
        else:
            trailer = image.finish()
    except BridgeError as e:
        code, reason = e.code, str(e)
    finally:
        if image is not None:
            image.close()
    stats = {"target": TARGET, "board": MACHINE, **bridge.stats, "last_tick": bridge.last_tick,
             "steps": image.steps if image else 0, "trailer": trailer, "wall_s": round(time.monotonic() - t0, 3),
             "exit_code": code, "reason": reason}
    args.stats.write_text(json.dumps(stats, indent=2) + "\n")
    if code:
        print(f"flexarm pil bridge: error: {reason}", file=sys.stderr)
    return code


if __name__ == "__main__":
    sys.exit(main())
