"""The result table of a campaign: DIR/results.parquet, a Parquet dataset directory that
`pyarrow.parquet.read_table` reads, one part per finished batch (part-<first index>.parquet,
written beside, then renamed: a part is whole or absent, and a batch run twice writes the same
part). Its columns are fixed at the start, from the nominal run: index, seed, status, passed,
log_digest, every dispersed value under its configuration key, every metric of metrics.json under
its dotted name, worker, wall_s, config_toml."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from .runner import FIXED_COLUMNS, TAIL_COLUMNS

TABLE = "results.parquet"


def _arrow_type(v: Any) -> str:
    if isinstance(v, bool):
        return "bool"
    if isinstance(v, int):
        return "int64"
    if isinstance(v, str):
        return "string"
    return "float64"


def columns_of(nominal_row: dict[str, Any], value_columns: list[str]) -> list[tuple[str, str]]:
    """(name, arrow type) of every column, from the nominal run's row (metrics) and the draws."""
    fixed = [("index", "int64"), ("seed", "int64"), ("status", "string"), ("passed", "bool"),
             ("log_digest", "string")]
    values = [(c, _arrow_type(nominal_row.get(c))) for c in value_columns]
    skip = {*FIXED_COLUMNS, *TAIL_COLUMNS, *value_columns}
    metrics = [(k, _arrow_type(v)) for k, v in nominal_row.items() if k not in skip]
    tail = [("worker", "string"), ("wall_s", "float64"), ("config_toml", "string")]
    return fixed + values + metrics + tail


def schema(columns: list[tuple[str, str]]) -> Any:
    import pyarrow as pa

    return pa.schema([(n, pa.type_for_alias(t)) for n, t in columns])


def _cell(v: Any, kind: str) -> Any:
    if v is None:
        return None
    if kind == "float64":
        return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else None
    if kind == "int64":
        return int(v) if isinstance(v, int) and not isinstance(v, bool) else None
    if kind == "bool":
        return bool(v) if isinstance(v, bool) else None
    return str(v)


def write_part(directory: Path, rows: list[dict[str, Any]], columns: list[tuple[str, str]]) -> Path:
    """One batch's rows as a part of the table, atomically."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table_dir = directory / TABLE
    table_dir.mkdir(parents=True, exist_ok=True)
    first = min(int(r["index"]) for r in rows)
    data = {n: [_cell(r.get(n), t) for r in rows] for n, t in columns}
    table = pa.table(data, schema=schema(columns))
    path = table_dir / f"part-{first:07d}.parquet"
    tmp = table_dir / f".{path.name}.{os.getpid()}.tmp"
    pq.write_table(table, tmp)
    with open(tmp, "rb") as f:
        os.fsync(f.fileno())
    os.replace(tmp, path)
    return path


def read_results(directory: Path) -> Any:
    """The table so far (a pyarrow Table sorted by index; empty with the schema if no part yet)."""
    import pyarrow.parquet as pq

    table_dir = directory / TABLE
    if not table_dir.is_dir() or not any(table_dir.glob("part-*.parquet")):
        return None
    table = pq.read_table(table_dir)
    return table.sort_by("index")


def done_indices(directory: Path) -> set[int]:
    table = read_results(directory)
    return set() if table is None else set(table.column("index").to_pylist())
