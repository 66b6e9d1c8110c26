"""A recorded run served to Foxglove over its WebSocket protocol (foxglove-sdk's server): the
run's channels (JSON, as `export --mcap` writes them) and its scene (report/scene.py, protobuf)
played back in log-time order, paced by the run's simulated time at a chosen speed, from when
the first client subscribes."""

from __future__ import annotations

import threading
import time
from typing import Any, Iterable, Sequence

import numpy as np

from ..errors import FlexarmError
from ..exit_codes import BAD_CONFIGURATION
from ..logs.exporters import Encoded, json_schema, json_values
from ..logs.tables import LOG_TIME, Table

WAIT_HINT_S = 10.0  # how often a waiting server says it is still waiting


def _first_subscriber(event: threading.Event) -> Any:
    """A foxglove ServerListener that sets `event` on the first subscription."""
    import foxglove

    class FirstSubscriber(foxglove.ServerListener):  # type: ignore[misc,name-defined]  # the SDK's protocol
        def on_subscribe(self, client: Any, channel: Any) -> None:
            event.set()

    return FirstSubscriber()


def _messages(tables: Sequence[Table], scene: Sequence[Encoded]) -> list[tuple[int, int, int]]:
    """(log time ns, source, row) in log-time order: source i < len(tables) a table's row, else the
    scene message `row`."""
    out = [(int(ns) * 1000, i, j) for i, t in enumerate(tables) for j, ns in enumerate(t.columns[LOG_TIME].tolist())]
    out += [(e.log_time_ns, len(tables), k) for k, e in enumerate(scene)]
    out.sort(key=lambda m: m[0])
    return out


def serve(tables_in: Iterable[Table], scene: Sequence[Encoded], clock: tuple[np.ndarray, np.ndarray], host: str,
          port: int, speed: float, wait: bool = True) -> int:
    """Plays the messages back paced by the run's simulated time (clock: the truth's log times [ns]
    and t_s: a lockstep run logs faster than real time), `speed` times real time."""
    import foxglove

    tables = list(tables_in)
    subscribed = threading.Event()
    try:
        server = foxglove.start_server(name="flexarm", host=host, port=port,
                                       server_listener=_first_subscriber(subscribed))
    except Exception as err:  # the SDK raises its own error types for a taken port
        raise FlexarmError(f"cannot serve on {host}:{port}: {err}", BAD_CONFIGURATION) from err
    try:
        json_ch = [foxglove.Channel(t.topic, schema=json_schema(t)) for t in tables]
        own = {}
        for e in scene:
            if e.topic not in own:
                own[e.topic] = foxglove.Channel(e.topic, message_encoding="protobuf",
                                                schema=foxglove.Schema(name=e.schema_name, encoding="protobuf",
                                                                       data=e.schema_data))
        values = [{k: json_values(c) for k, c in t.columns.items()} for t in tables]
        order = _messages(tables, scene)
        print(f"view: serving {len(order)} messages on ws://{host}:{server.port} (Foxglove: Open connection > "
              f"Foxglove WebSocket); {'waiting for a client' if wait else 'playing'}", flush=True)
        while wait and not subscribed.wait(WAIT_HINT_S):
            print(f"view: still waiting for a client on ws://{host}:{server.port}", flush=True)
        log_ns, sim_s = clock
        sim = np.interp(np.array([m[0] for m in order], dtype=float), log_ns.astype(float), sim_s)
        w0 = time.monotonic()
        for (ns, src, row), at in zip(order, (sim - sim[0]).tolist()):
            ahead = at / speed - (time.monotonic() - w0)
            if ahead > 0:
                time.sleep(ahead)
            if src < len(tables):
                json_ch[src].log({k: v[row] for k, v in values[src].items()}, log_time=ns)
            else:
                e = scene[row]
                own[e.topic].log(e.data, log_time=ns)
        print(f"view: played {len(order)} messages ({sim[-1] - sim[0]:.1f} s of the run) in "
              f"{time.monotonic() - w0:.1f} s", flush=True)
        time.sleep(0.5)  # let the last messages leave
    finally:
        server.stop()
    return 0
