"""Which runs keep their full logs (DIR/runs/<index>/): every run that failed its requirements or
failed to run, and the worst `keep` runs by each requirement's figure. Any run can be rerun
bit for bit, so the others keep only their row (a run that could not run keeps its config.toml
and failure.txt); these are rerun here, at the end, since the
workers may be other machines and the worst are known only once all have run."""

from __future__ import annotations

import math
import shutil
from pathlib import Path
from typing import Any

from .runner import CampaignSpec, run_one

MAX_FAILING_KEPT = 50  # beyond this, failing runs are listed in the table only (a broken controller fails them all)


def _worst(rows: list[dict[str, Any]], column: str, keep: int, high_is_bad: bool) -> list[int]:
    vals = [(r[column], r["index"]) for r in rows if isinstance(r.get(column), (int, float))
            and not isinstance(r.get(column), bool) and math.isfinite(r[column])]
    vals.sort(reverse=high_is_bad)
    return [i for _, i in vals[:keep]]


def chosen(directory: Path, spec: CampaignSpec, keep: int) -> list[int]:
    from ..analysis.requirements import parse_requirements
    from .results import read_results

    table = read_results(directory)
    if table is None:
        return []
    rows = table.to_pylist()
    picks = [r["index"] for r in rows if r["status"] != "ok" or r["passed"] is False][:MAX_FAILING_KEPT]
    reqs = spec.base_doc.get("requirements")
    for req in parse_requirements(reqs) if reqs is not None else []:
        base = f"requirements.{req.name}"
        if req.max is not None:  # the highest figures are the worst (of a band: its upper edge)
            column = f"{base}.value" if f"{base}.value" in table.column_names else f"{base}.hi"
            picks += _worst(rows, column, keep, high_is_bad=True)
        if req.min is not None:
            column = f"{base}.value" if f"{base}.value" in table.column_names else f"{base}.lo"
            picks += _worst(rows, column, keep, high_is_bad=False)
    return sorted(set(picks))


def keep_logs(directory: Path, spec: CampaignSpec, keep: int) -> int:
    """Reruns the chosen runs into DIR/runs/<index> (those already there are kept)."""
    from ..paths import REPO

    runs = directory / "runs"
    picks = chosen(directory, spec, keep)
    build = REPO / "build" / "release"
    for i in picks:
        dest = runs / f"{i:06d}"
        if (dest / "metrics.json").is_file():
            continue
        shutil.rmtree(dest, ignore_errors=True)
        row, metrics = run_one(spec, i, build, out=dest)
        if metrics is None:  # refused or failed: what it ran with and why, to reproduce it by hand
            dest.mkdir(parents=True, exist_ok=True)
            if row.get("config_toml"):
                (dest / "config.toml").write_text(str(row["config_toml"]))
            (dest / "failure.txt").write_text(f"run {i} (seed {row['seed']}): {row['status']}\n")
    return len(picks)
