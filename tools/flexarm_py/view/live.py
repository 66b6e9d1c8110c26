"""The live view of a running SIL (`tools/flexarm run --view`, README "Seeing the arm"): the front
door's side. It makes the pipe the listener (view/listen.py, in the run's namespace) writes its
frames to, and serves them to Foxglove over its WebSocket protocol (foxglove-sdk's server, outside
the namespace, so the app on this machine can connect): /arm/tf and /arm/scene as the recording
has them (report/scene.py's frame_messages), drawn from the sensed configuration, the flight
software's mode, the payload's path so far and the scenario's desired path; /arm/events on each
change of mode. A viewer that never connects, or goes away, changes nothing: the server drops
what no one takes, the listener drops what the pipe cannot take."""

from __future__ import annotations

import json
import os
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

import numpy as np

from ..analysis.arm_geometry import ArmDimensions, arm_pose
from ..errors import FlexarmError
from ..exit_codes import BAD_CONFIGURATION
from ..logs.exporters import Encoded
from ..report.scene import EVENTS, MODES, frame_messages

LIVE_HZ = 20                 # frames per simulated second
LIVE_EXAGGERATION = 5000.0   # link 3's deflection, drawn (the recording chooses its own)
TRAIL_POINTS = 400           # the payload's path: its last frames


@dataclass
class LiveStats:
    frames: int = 0
    listener_sent: Optional[int] = None
    listener_dropped: Optional[int] = None
    first_frame_wall_s: Optional[float] = None
    subscribed: bool = False
    modes: list[str] = field(default_factory=list)


class LiveView:
    def __init__(self, host: str, port: int, dims: ArmDimensions, rate_hz: float, desired: np.ndarray) -> None:
        self.host, self.port, self.dims = host, port, dims
        self.every = max(1, int(round(rate_hz / LIVE_HZ)))
        self.desired = desired
        self.stats = LiveStats()
        self._server: Any = None
        self._channels: dict[str, Any] = {}
        self._thread: Optional[threading.Thread] = None
        self._read_fd = -1

    def start(self) -> int:
        """Starts the server and the reader; returns the pipe's write end for the listener."""
        import foxglove

        stats = self.stats

        class Listener(foxglove.ServerListener):  # type: ignore[misc,name-defined]  # the SDK's protocol
            def on_subscribe(self, client: Any, channel: Any) -> None:
                stats.subscribed = True

        try:
            self._server = foxglove.start_server(name="flexarm live", host=self.host, port=self.port,
                                                 server_listener=Listener())
        except Exception as err:  # the SDK's own error types (a port in use)
            raise FlexarmError(f"--view: cannot serve on {self.host}:{self.port}: {err}", BAD_CONFIGURATION) from err
        self.port = int(self._server.port)
        r, w = os.pipe()
        self._read_fd = r
        self._thread = threading.Thread(target=self._read, name="flexarm-live-view", daemon=True)
        self._thread.start()
        print(f"flexarm: live view on ws://{self.host}:{self.port} (Foxglove: Open connection > Foxglove "
              f"WebSocket), {LIVE_HZ} frames per simulated second", file=sys.stderr, flush=True)
        return w

    def listener_argv(self, url: str, fd: int, types: Path) -> list[str]:
        return [sys.executable, "-m", "flexarm_py.view.listen", "--url", url, "--fd", str(fd), "--types", str(types),
                "--every", str(self.every)]

    def _publish(self, e: Encoded) -> None:
        import foxglove

        ch = self._channels.get(e.topic)
        if ch is None:
            ch = self._channels[e.topic] = foxglove.Channel(
                e.topic, message_encoding="protobuf",
                schema=foxglove.Schema(name=e.schema_name, encoding="protobuf", data=e.schema_data))
        ch.log(e.data, log_time=e.log_time_ns)

    def _read(self) -> None:
        from foxglove import messages as m

        from ..report.scene import encode, timestamp

        trail: list[np.ndarray] = []
        mode = 0
        with os.fdopen(self._read_fd, "rb") as pipe:
            for line in pipe:
                frame = json.loads(line)
                if frame.get("end"):
                    self.stats.listener_sent, self.stats.listener_dropped = frame["sent"], frame["dropped"]
                    continue
                ns = time.time_ns()
                arm = arm_pose(np.asarray([frame["q"]], dtype=float), self.dims, LIVE_EXAGGERATION)
                trail = [*trail[-(TRAIL_POINTS - 1):], arm.payload[0]]
                first = self.stats.frames == 0
                for e in frame_messages(ns, float(frame["t"]), arm, 0, self.dims, int(frame["mode"]), np.array(trail),
                                        self.desired if first else None):
                    self._publish(e)
                if first:
                    self.stats.first_frame_wall_s = time.monotonic()
                if int(frame["mode"]) != mode or first:
                    mode = int(frame["mode"])
                    name = MODES[mode] if 0 <= mode < len(MODES) else "?"
                    self.stats.modes.append(name)
                    self._publish(encode(EVENTS, m.Log(timestamp=timestamp(ns), level=m.LogLevel.Info, name="firmware",
                                                         message=f"t = {frame['t']:.3f} s: mode {name}"), ns))
                self.stats.frames += 1

    def stop(self) -> LiveStats:
        """After the run: the reader done (the listener closed its end), the server stopped."""
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        if self._server is not None:
            self._server.stop()
        return self.stats
