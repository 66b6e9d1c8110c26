"""The live view's listener (`tools/flexarm run --view`, README "Seeing the arm"): a process the
supervisor starts in the run's network namespace beside the plant and the firmware. It only
subscribes (FLEXARM_SAMPLE, and FLEXARM_MODE: the firmware's mode events), never publishes, so the run is the same run: in
lockstep its log_digest is a run's without it. Every `every`-th sample (the live rate) it writes
one JSON line to a pipe that the front door, outside the namespace, serves to Foxglove
(view/live.py): the tick, t_s, the sensed configuration and the flight software's mode (its last
mode event's). The pipe is non-blocking: a reader that falls behind or goes away loses frames, never
slows the run.

    python -m flexarm_py.view.listen --url URL --fd N --types DIR --every K
"""

from __future__ import annotations

import argparse
import errno
import json
import os
import signal
import sys
import time
from typing import Any, Optional

_stop = False


def _on_signal(signum: int, frame: object) -> None:
    global _stop
    _stop = True


class Listener:
    def __init__(self, fd: int, every: int, types: Any) -> None:
        self.fd, self.every, self.types = fd, every, types
        self.mode = 0
        self.sent = self.dropped = 0
        self.gone = False

    def on_mode(self, channel: str, data: bytes) -> None:
        try:
            e = self.types.mode_event_t.decode(data)
        except ValueError:
            return  # a foreign message on the channel: not the view's to judge
        if e.source == self.types.mode_event_t.SOURCE_FIRMWARE:
            self.mode = int(e.to_mode)

    def on_sample(self, channel: str, data: bytes) -> None:
        try:
            s = self.types.sensor_sample_t.decode(data)
        except ValueError:
            return
        if s.tick % self.every:
            return
        q = [*s.base_pose, *s.joint_angle, *s.modal_coord]
        self.write({"tick": s.tick, "t": s.t_s, "q": q, "mode": self.mode})

    def write(self, frame: dict[str, Any]) -> None:
        if self.gone:
            return
        line = (json.dumps(frame, separators=(",", ":")) + "\n").encode()
        try:
            n = os.write(self.fd, line)
            self.sent += 1 if n == len(line) else 0
            self.dropped += 0 if n == len(line) else 1
        except BlockingIOError:
            self.dropped += 1  # the viewer is behind: this frame is lost, the run goes on
        except OSError as e:
            if e.errno != errno.EPIPE:
                raise
            self.gone = True  # the viewer went away


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(description="internal: the live view's listener (see `flexarm run --view`)")
    ap.add_argument("--url", required=True, help="the run's LCM URL")
    ap.add_argument("--fd", type=int, required=True, help="the pipe to write the frames to")
    ap.add_argument("--types", required=True, help="the build's generated LCM Python types (lcm_gen/python)")
    ap.add_argument("--every", type=int, required=True, help="one frame per this many samples")
    args = ap.parse_args(argv)
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, _on_signal)
    signal.signal(signal.SIGPIPE, signal.SIG_IGN)
    os.set_blocking(args.fd, False)
    sys.path.insert(0, args.types)
    import lcm
    import flexarm as types  # the generated package

    lc = lcm.LCM(args.url)
    listener = Listener(args.fd, max(1, args.every), types)
    lc.subscribe("FLEXARM_SAMPLE", listener.on_sample)
    lc.subscribe("FLEXARM_MODE", listener.on_mode)
    while not _stop:
        try:
            lc.handle_timeout(100)
        except OSError:  # lcm's wait interrupted by a signal: its handler runs at the next bytecode
            time.sleep(0.01)
            if not _stop:
                raise
    listener.write({"end": True, "sent": listener.sent, "dropped": listener.dropped})
    return 0


if __name__ == "__main__":
    sys.exit(main())
