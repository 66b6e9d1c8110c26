"""The report's "Maneuver" section: each segment's figures of metrics.json `maneuver.segments`
(analysis/metrics.py's segment_figures, over the segment's own window [start, end)) as one table,
and the payload's x-y path beside it. A run of the paper's circle has no segments and no section."""

from __future__ import annotations

from typing import Any, Optional, Sequence

from .markdown import Plot, embed, fmt, table

NOT_FLOWN = "—"   # a figure of a segment the run does not reach (or, at its end, does not outlast)
HEADER = ("segment", "kind", "window [s]", "pos RMS [mm]", "pos max [mm]", "att max [mrad]", "eta1 RMS [mm]",
          "eta1 max [mm]", "pos error at end [mm]")
FIGURES = ("pos_rms_mm", "pos_max_mm", "att_max_mrad", "eta1_rms_mm", "eta1_max_mm", "pos_err_at_end_mm")


def segment_rows(metrics: dict[str, Any]) -> list[dict[str, Any]]:
    """metrics.json's `maneuver.segments` ([] when absent: the paper's circle)."""
    m = metrics.get("maneuver")
    rows = m.get("segments") if isinstance(m, dict) else None
    return [r for r in rows if isinstance(r, dict)] if isinstance(rows, list) else []


def _cell(row: dict[str, Any], key: str) -> str:
    v = row.get(key)
    return NOT_FLOWN if v is None or not row.get("flown", False) else fmt(v)


def _row(row: dict[str, Any]) -> Sequence[str]:
    window = f"{fmt(row.get('start_s'))}–{fmt(row.get('end_s'))}"
    return (fmt(row.get("index")), str(row.get("kind", "?")), window, *(_cell(row, k) for k in FIGURES))


def section(metrics: dict[str, Any], path_plot: Optional[Plot]) -> list[str]:
    """Markdown lines of the section (empty without segments)."""
    rows = segment_rows(metrics)
    if not rows:
        return []
    flown = sum(1 for r in rows if r.get("flown"))
    lines = ["", "## Maneuver", "",
             f"{len(rows)} segments, {flown} flown within the run; each segment's figures are over its own window "
             f"[start, end) (not the metrics' window), the position error at its end at the first tick from its end "
             f"on ({NOT_FLOWN}: not flown, or the run ends first).", ""]
    lines += table(HEADER, [_row(r) for r in rows])
    if path_plot is not None:
        lines.append("")
        embed(lines, [path_plot])
    return lines
