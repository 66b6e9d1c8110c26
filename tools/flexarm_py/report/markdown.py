"""Shared formatting of the reports: numbers, table cells and units, metric look-up, the
report directory and its markdown file, embedded plots.

Numbers are shown to 4 significant digits everywhere (tests compare against that format).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Optional, Sequence

import numpy as np

from ..errors import FlexarmError
from ..analysis.summary import NOT_SETTLED


@dataclass
class Plot:
    """A written figure: its file stem under plots/, its title and what to look at."""
    name: str
    title: str
    note: str


def fmt(v: Any) -> str:
    """A metric or configuration value for a table: floats to 4 significant digits."""
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        f = float(v)
        if math.isnan(f):
            return "n/a"
        if math.isinf(f):
            return "inf" if f > 0 else "-inf"
        return f"{f:.4g}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(fmt(x) for x in v) + "]"
    if v is None:
        return "n/a"
    return str(v)


def fmt_metric(key: str, v: Any) -> str:
    """fmt, but a settle time that is missing or NaN (the payload did not settle within the run)
    reads "not settled", and a number that does not apply (None) "n/a"."""
    if key.split(".")[-1].startswith("t_settle") and (v is None or (isinstance(v, float) and math.isnan(v))):
        return NOT_SETTLED
    return fmt(v)


def _cell(v: Any) -> str:
    return fmt(v).replace("|", "\\|").replace("\n", " ")


def unit(key: str) -> str:
    """The unit a metric's key names by its suffix (exec_us_p99 -> µs), "" if none."""
    key = re.sub(r"_(p\d+|max|min|mean|median|std)$", "", key)
    for suffix, u in (("_Nm_per_s", "N m/s"), ("_mrad", "mrad"), ("_mm", "mm"), ("_Nm", "N m"),
                      ("_us", "µs"), ("_N", "N"), ("_J", "J"), ("_ticks", "ticks"), ("_s", "s")):
        if key.endswith(suffix):
            return u
    return {"linear": "kg m/s", "angular": "kg m²/s", "realtime_factor": "x"}.get(key, "")


def table(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> list[str]:
    """A markdown table, cells formatted with fmt."""
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(_cell(c) for c in r) + " |" for r in rows]
    return out


def get(metrics: dict[str, Any], path: str) -> Optional[float]:
    """metrics["a"]["b"] for path "a.b" as a finite-or-nan float, None if absent."""
    node: Any = metrics
    for part in path.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    if isinstance(node, bool) or not isinstance(node, (int, float)):
        return None
    return float(node)


def plain(title: str) -> str:
    """A matplotlib title without mathtext, for markdown."""
    s = re.sub(r"\\([A-Za-z]+)", r"\1", title.replace("$", ""))
    return s.replace("{", "").replace("}", "")


def make_dirs(d: Path) -> Path:
    """Creates d/plots (and d); returns d/plots."""
    try:
        (d / "plots").mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise FlexarmError(f"{d}: cannot create the report directory: {e}") from e
    return d / "plots"


def clear_stale(plots: Path, names: Iterable[str], keep: Iterable[str]) -> None:
    """Removes the report's own plots of a previous report that this one does not write."""
    kept = set(keep)
    for n in names:
        p = plots / f"{n}.png"
        if n not in kept and p.is_file():
            p.unlink()


def embed(lines: list[str], plots: list[Plot]) -> None:
    """Appends one section per plot: heading, image link, note."""
    for p in plots:
        t = plain(p.title)
        lines += [f"### {t}", "", f"![{t}](plots/{p.name}.png)", "", p.note, ""]


def write_md(path: Path, lines: list[str]) -> Path:
    """Writes the report whole or not at all (run_dir.write_atomic)."""
    from ..out_path import write_atomic
    return write_atomic(path, "\n".join(lines).rstrip() + "\n")


def ratio(a: Optional[float], b: Optional[float]) -> Optional[float]:
    """a / b, None unless both are finite and b is not 0."""
    if a is None or b is None or not (math.isfinite(a) and math.isfinite(b)) or b == 0:
        return None
    return a / b


def times(x: Optional[float]) -> str:
    """A factor as '12.3x' ('n/a' for None)."""
    return "n/a" if x is None else f"{fmt(x)}x"
