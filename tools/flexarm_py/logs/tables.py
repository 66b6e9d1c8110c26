"""A run's LCM log as tables, one per channel: the one place that turns log events into
columns, for the exporters (`tools/flexarm export`: MCAP and CSV) and the notebook API
(flexarm_py.api). Decoding is the generated Python LCM types' (lcm_gen.lcm_types), each event
by its type's fingerprint.

A table's columns (numpy arrays, one row per message; a batch: one row per valid record):
- `log_time_us`: the event's time stamp in the log (wall clock, microseconds since the epoch);
- `tick_time_s` where the message has a tick: tick / rate_hz, the deterministic time t_k = k / rate
  (rate_hz: [scenario] rate_hz of the run info's configuration, 1000 when absent);
- then every field of the LCM type (lcm_types/*.lcm) by its name and in its order: an array field
  is one 2-D column (rows x elements); integers int64, `byte` uint8, `boolean` bool, floating point
  float64, strings str. A batch (ctrl_telemetry_batch_t, timing_batch_t: `count` records of
  consecutive control cycles) gives the batch's run_id and epoch, then the record's fields.
A channel that carries one type is one table named after the channel; one that carries several
(FLEXARM_FOREIGN: well-formed messages of another run) one table per type, CHANNEL/type. Events
that decode as no type of the build (injected garbage) are counted in `undecodable`.

CAN runs: the raw frames are the FLEXARM_CAN table (can_frame_t); with decode_can, one more table
per DBC frame, FLEXARM_CAN/<FRAME>: log_time_us, tick_time_s, tick, direction, e2e ("ok" or "crc":
the E2E CRC recomputed from the frame), then the frame's signals by their DBC names (scaled;
named values as their numbers), decoded with the DBC of the frame's format (can_dbc.BusDecoder).
Frames that no DBC decodes (an unknown id, a wrong length) are counted in `can_undecoded`.
"""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any, Optional

import numpy as np

from ..errors import FlexarmError
from ..exit_codes import BAD_CONFIGURATION
from ..lcm_gen import lcm_types
from .lcmlog import CAN, RUN_INFO, events, types_by_fingerprint

LOG_NAMES = ("run.lcmlog", "sim.lcmlog")  # written by `tools/flexarm run`, by `tools/flexarm sim`
DEFAULT_RATE_HZ = 1000.0
LOG_TIME, TICK_TIME = "log_time_us", "tick_time_s"
_INTEGERS = {"int8_t", "int16_t", "int32_t", "int64_t"}
_DTYPES: dict[str, Any] = {"byte": np.uint8, "boolean": np.bool_, "float": np.float64, "double": np.float64,
                           "string": np.str_}


@dataclass
class Table:
    topic: str                      # the channel, CHANNEL/type, or FLEXARM_CAN/<FRAME>
    schema: str                     # "flexarm.<LCM type>", or "flexarm.can.<FRAME>" for a decoded frame
    columns: dict[str, np.ndarray]  # see the module docstring
    events: int                     # log events behind the rows (a batch: one event, several rows)

    @property
    def rows(self) -> int:
        return len(self.columns[LOG_TIME])


@dataclass
class LogTables:
    log: Path
    rate_hz: float
    tables: dict[str, Table] = field(default_factory=dict)
    events: dict[str, int] = field(default_factory=dict)       # log events per channel
    undecodable: dict[str, int] = field(default_factory=dict)  # events of no known type, per channel
    can_undecoded: int = 0


def run_log(run_dir: Path) -> Path:
    """The LCM log of a run directory: the one its metrics.json names (after a restart of the plant,
    the last plant's), else run.lcmlog (`run`), else sim.lcmlog (`sim`). FlexarmError (exit 2) when
    run_dir is no run directory or the log is no LCM log."""
    from ..can.export import resolve_log

    if not run_dir.is_dir():
        raise FlexarmError(f"{run_dir}: not a run directory ({'no such directory' if not run_dir.exists() else 'not a directory'})",
                           BAD_CONFIGURATION)
    names = list(LOG_NAMES)
    try:
        named = json.loads((run_dir / "metrics.json").read_text())["configuration"]["log"]
        names.insert(0, str(named))
    except (OSError, ValueError, KeyError, TypeError):
        pass  # no metrics.json (a run that did not complete) or one without the key (sim)
    log = next((run_dir / n for n in names if (run_dir / n).is_file()), None)
    if log is None:
        raise FlexarmError(f"{run_dir}: not a run directory (no {' or '.join(LOG_NAMES)})", BAD_CONFIGURATION)
    return resolve_log(log)


class _Collector:
    """The rows of one LCM type on one channel, field by field."""

    def __init__(self, cls: Any, types: ModuleType) -> None:
        fields = list(zip(cls.__slots__, cls.__typenames__, cls.__dimensions__))
        nested = [f for f in fields if "." in f[1]]
        self.records: Optional[str] = None
        self.outer: list[str] = []  # a batch's own fields, in each of its rows
        if nested:  # a batch: the valid `count` of its record array
            (name, typename, _), = nested
            self.records = name
            record = getattr(types, typename.rsplit(".", 1)[1])
            fields = [f for f in fields if f[0] not in (name, "count")]
            self.outer = [f[0] for f in fields]
            fields += list(zip(record.__slots__, record.__typenames__, record.__dimensions__))
        self.fields: list[tuple[str, str, Optional[list[int]]]] = fields
        self.schema = f"flexarm.{cls.__name__}"
        self.times: list[int] = []
        self.values: dict[str, list[Any]] = {f[0]: [] for f in fields}
        self.events = 0

    def add(self, time_us: int, msg: Any) -> None:
        self.events += 1
        if self.records is None:
            self.times.append(time_us)
            for name, v in self.values.items():
                v.append(getattr(msg, name))
            return
        for rec in getattr(msg, self.records)[:msg.count]:
            self.times.append(time_us)
            for name, v in self.values.items():
                v.append(getattr(msg if name in self.outer else rec, name))

    def columns(self, rate_hz: float) -> dict[str, np.ndarray]:
        n = len(self.times)
        cols: dict[str, np.ndarray] = {LOG_TIME: np.asarray(self.times, dtype=np.int64)}
        for name, typename, dims in self.fields:
            values = self.values[name]
            shape = (n, *(dims or ()))
            if typename == "byte":
                cols[name] = np.frombuffer(b"".join(values), dtype=np.uint8).reshape(shape)
            else:
                dtype = np.int64 if typename in _INTEGERS else _DTYPES[typename]
                cols[name] = np.asarray(values, dtype=dtype).reshape(shape)
            if name == "tick":
                cols[TICK_TIME] = cols[name] / rate_hz
        order = [LOG_TIME] + ([TICK_TIME] if TICK_TIME in cols else []) + [f[0] for f in self.fields]
        return {k: cols[k] for k in order}


def _rate_hz(groups: dict[tuple[str, str], _Collector]) -> float:
    from ..can.export import rate_from_config

    for (channel, _), c in groups.items():
        if channel == RUN_INFO:
            for text in c.values["config_toml"]:
                rate = rate_from_config(text) if text else None
                if rate:
                    return rate
    return DEFAULT_RATE_HZ


def read_tables(log: Path, build_dir: Path, decode_can: bool = True) -> LogTables:
    """The tables of an LCM log (a file; run_log finds a run directory's)."""
    types = lcm_types(build_dir)
    by_fingerprint = types_by_fingerprint(types)
    groups: dict[tuple[str, str], _Collector] = {}
    counts: dict[str, int] = {}
    undecodable: dict[str, int] = {}
    for ev in events(log):
        ch = ev.channel
        counts[ch] = counts.get(ch, 0) + 1
        cls = by_fingerprint.get(ev.data[:8])
        try:
            msg = cls.decode(ev.data) if cls is not None else None
        except (ValueError, struct.error, EOFError, UnicodeDecodeError):
            msg = None
        if cls is None or msg is None:
            undecodable[ch] = undecodable.get(ch, 0) + 1
            continue
        key = (ch, cls.__name__)
        if key not in groups:
            groups[key] = _Collector(cls, types)
        groups[key].add(ev.timestamp, msg)
    if not counts:
        raise FlexarmError(f"{log}: no LCM event could be read (not an LCM log, or damaged at its start)",
                           BAD_CONFIGURATION)
    out = LogTables(log, _rate_hz(groups), events=counts, undecodable=undecodable)
    per_channel: dict[str, int] = {}
    for ch, _ in groups:
        per_channel[ch] = per_channel.get(ch, 0) + 1
    for (ch, type_name), c in groups.items():
        topic = ch if per_channel[ch] == 1 else f"{ch}/{type_name}"
        out.tables[topic] = Table(topic, c.schema, c.columns(out.rate_hz), c.events)
    if decode_can and CAN in out.tables:
        frames, out.can_undecoded = _decoded_can(out.tables[CAN], out.rate_hz)
        out.tables.update(frames)
    return out


def _decoded_can(raw: Table, rate_hz: float) -> tuple[dict[str, Table], int]:
    """The DBC-decoded tables of the raw CAN frames, and the count of frames no DBC decodes."""
    import can

    from ..can.dbc import BusDecoder

    decoder = BusDecoder()
    c = raw.columns
    rows: dict[str, dict[str, list[Any]]] = {}
    undecoded = 0
    for t, tick, direction, fid, ext, fd, brs, n, data in zip(
            c[LOG_TIME].tolist(), c["tick"].tolist(), c["direction"].tolist(), c["id"].tolist(),
            c["extended"].tolist(), c["fd"].tolist(), c["brs"].tolist(), c["len"].tolist(), c["data"]):
        msg = can.Message(arbitration_id=fid, is_extended_id=ext, is_fd=fd, bitrate_switch=brs,
                          data=data[:max(n, 0)].tobytes())
        d = decoder.decode(msg)
        if d.name is None or d.error:
            undecoded += 1
            continue
        if d.name not in rows:
            rows[d.name] = {k: [] for k in (LOG_TIME, "tick", "direction", "e2e", *d.signals)}
        r = rows[d.name]
        for k, v in ((LOG_TIME, t), ("tick", tick), ("direction", direction), ("e2e", d.e2e)):
            r[k].append(v)
        for k, v in d.signals.items():
            r[k].append(v.value if hasattr(v, "value") else v)  # a named value (cantools) as its number
    tables: dict[str, Table] = {}
    for name, r in rows.items():
        cols = {k: np.asarray(v) for k, v in r.items()}
        cols = {LOG_TIME: cols.pop(LOG_TIME), TICK_TIME: cols["tick"] / rate_hz, **cols}
        topic = f"{CAN}/{name}"
        tables[topic] = Table(topic, f"flexarm.can.{name}", cols, len(r[LOG_TIME]))
    return tables, undecoded


def flat_columns(columns: dict[str, np.ndarray]) -> list[tuple[str, np.ndarray]]:
    """The columns with every array field spread out, name[0], name[1], ... (CSV, DataFrames)."""
    out: list[tuple[str, np.ndarray]] = []
    for name, col in columns.items():
        if col.ndim == 1:
            out.append((name, col))
        else:
            out += [(f"{name}[{i}]", col[:, i]) for i in range(col.shape[1])]
    return out
