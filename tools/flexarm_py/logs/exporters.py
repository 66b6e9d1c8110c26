"""A run's tables (tables.py) as an MCAP file and as CSV files, for Foxglove and PlotJuggler.

MCAP: one channel per table, topic = the table's topic (FLEXARM_SAMPLE, ..., FLEXARM_CAN/ACT_CMD),
message encoding `json`, schema encoding `jsonschema`, schema name = the table's schema
("flexarm.sensor_sample_t"); one message per row: a JSON object of the table's columns (an array
field as a JSON array), log_time and publish_time = the event's log time in nanoseconds, sequence
= the row's index in its table. A non-finite number is null (JSON has none). Messages are written
in log-time order (ties: table by table), zstd-compressed chunks, with message indexes and
statistics. The run's metrics.json and status.json, when present, are metadata records. Beside
them, messages already encoded (the run's scene in Foxglove's schemas, report/scene.py) on their
own topics, message and schema encoding `protobuf`.

CSV: one file per table, DIR/<topic with "/" as ".">.csv: a header row of the flattened column
names (an array as name[0], name[1], ...), then one row per table row; numbers as Python's repr
(shortest round-trip form: float64 values read back bit for bit), booleans as 0 / 1.

Both are written aside and renamed: a file is whole or absent.
"""

from __future__ import annotations

import contextlib
import csv
import json
import os
from pathlib import Path
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Sequence

import numpy as np

from ..errors import FlexarmError
from ..exit_codes import IO
from .tables import LOG_TIME, TICK_TIME, Table, flat_columns

_DESCRIPTIONS = {LOG_TIME: "the event's time stamp in the LCM log: wall clock, microseconds since the epoch",
                 TICK_TIME: "tick / rate_hz: the deterministic time of the tick [s]"}


def _json_type(dtype: np.dtype[Any]) -> dict[str, Any]:
    if dtype.kind == "b":
        return {"type": "boolean"}
    if dtype.kind in "iu":
        return {"type": "integer"}
    if dtype.kind == "f":
        return {"type": ["number", "null"]}  # null: not finite
    return {"type": "string"}


def json_schema(table: Table) -> dict[str, Any]:
    """The JSON schema of a table's messages."""
    props: dict[str, Any] = {}
    for name, col in table.columns.items():
        item = _json_type(col.dtype)
        if col.ndim > 1:
            item = {"type": "array", "items": item, "minItems": col.shape[1], "maxItems": col.shape[1]}
        if name in _DESCRIPTIONS:
            item = {**item, "description": _DESCRIPTIONS[name]}
        props[name] = item
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": table.schema, "type": "object",
            "properties": props, "required": list(props)}


def json_values(col: np.ndarray) -> list[Any]:
    """A column as Python values for JSON: floats exact, non-finite as None."""
    values: list[Any] = col.tolist()
    if col.dtype.kind == "f" and not np.isfinite(col).all():
        def clean(v: Any) -> Any:
            return [clean(x) for x in v] if isinstance(v, list) else (v if np.isfinite(v) else None)
        values = [clean(v) for v in values]
    return values


def _written(path: Path, write: Callable[[Path], None]) -> None:
    """Runs write(part) on path's side file, then renames it to path; FlexarmError (IO) naming path."""
    part = path.with_name(path.name + ".part")
    try:
        write(part)
        os.replace(part, path)
    except OSError as e:
        with contextlib.suppress(OSError):
            part.unlink()
        raise FlexarmError(f"{path}: cannot write: {e.strerror or e}", IO) from e


@dataclass(frozen=True)
class Encoded:
    """A message already encoded, protobuf (report/scene.py's, of Foxglove's schemas)."""
    topic: str
    schema_name: str
    schema_data: bytes    # a protobuf FileDescriptorSet
    log_time_ns: int
    data: bytes


def write_mcap(tables: Iterable[Table], out: Path, metadata: dict[str, str],
               encoded: Sequence[Encoded] = ()) -> dict[str, int]:
    """Writes the tables (and the encoded messages, protobuf, on their own topics) to out (.mcap),
    all in log-time order; returns the messages written per topic."""
    from mcap.writer import CompressionType, Writer

    tables = list(tables)
    times = np.concatenate([np.zeros(0, np.int64)] + [t.columns[LOG_TIME] * 1000 for t in tables]
                           + [np.array([e.log_time_ns for e in encoded], dtype=np.int64)])
    which = np.concatenate([np.zeros(0, np.int64)] + [np.full(t.rows, i) for i, t in enumerate(tables)]
                           + [np.full(len(encoded), -1)])
    row = np.concatenate([np.zeros(0, np.int64)] + [np.arange(t.rows) for t in tables] + [np.arange(len(encoded))])
    order = np.argsort(times, kind="stable")
    topics = sorted({e.topic for e in encoded})

    def write(part: Path) -> None:
        with open(part, "wb") as f:
            w: Any = Writer(f, compression=CompressionType.ZSTD)  # partly untyped
            w.start(profile="", library="flexarm")
            ids = [w.register_channel(t.topic, "json", w.register_schema(
                t.schema, "jsonschema", json.dumps(json_schema(t)).encode())) for t in tables]
            first = {tp: next(e for e in encoded if e.topic == tp) for tp in topics}
            own = {tp: w.register_channel(tp, "protobuf", w.register_schema(
                first[tp].schema_name, "protobuf", first[tp].schema_data)) for tp in topics}
            seq = {tp: 0 for tp in topics}
            values = [{k: json_values(c) for k, c in t.columns.items()} for t in tables]
            for i, j, ns in zip(which[order].tolist(), row[order].tolist(), times[order].tolist()):
                if i < 0:
                    e = encoded[j]
                    w.add_message(own[e.topic], log_time=ns, data=e.data, publish_time=ns, sequence=seq[e.topic])
                    seq[e.topic] += 1
                    continue
                payload = json.dumps({k: v[j] for k, v in values[i].items()}, separators=(",", ":"), allow_nan=False)
                w.add_message(ids[i], log_time=ns, data=payload.encode(), publish_time=ns, sequence=j)
            for name, text in metadata.items():
                w.add_metadata(name, {"json": text})
            w.finish()

    _written(out, write)
    return {**{t.topic: t.rows for t in tables}, **{tp: sum(1 for e in encoded if e.topic == tp) for tp in topics}}


def csv_name(topic: str) -> str:
    return topic.replace("/", ".") + ".csv"


def write_csv(tables: Iterable[Table], out_dir: Path) -> dict[str, int]:
    """Writes one CSV per table into out_dir and returns the rows written per topic."""
    counts: dict[str, int] = {}
    for t in tables:
        flat = flat_columns(t.columns)

        def write(part: Path, flat: list[tuple[str, np.ndarray]] = flat) -> None:
            with open(part, "w", newline="") as f:
                w = csv.writer(f)
                w.writerow([name for name, _ in flat])
                w.writerows(zip(*(c.astype(np.int8).tolist() if c.dtype.kind == "b" else c.tolist()
                                  for _, c in flat)))

        _written(out_dir / csv_name(t.topic), write)
        counts[t.topic] = t.rows
    return counts
