"""`campaign bench`: what a campaign run costs, measured. The per-run split in this process
(the draw and the configuration, the in-process simulation, handing its data to Python and
decoding it, metrics and requirements, the row, the part written) and the throughput of one
campaign on a LocalCluster of 1 and of 2 workers. Prints numbers; asserts nothing (a shared
machine is noisy: compare ratios)."""

from __future__ import annotations

import json
import statistics
import tempfile
import time
from pathlib import Path
from .runner import CampaignSpec


def per_run_split(spec: CampaignSpec, build: Path, runs: int, batch: int) -> dict[str, float]:
    """Median seconds per run of each step, over `runs` runs in this process."""
    from ..runs.sim import sim_metrics
    from ..runs.native_sim import run_log, run_native
    from ..runs.config import config_text, resolve_doc
    from .results import columns_of, write_part
    from .runner import flatten_metrics, requirement_columns

    steps: dict[str, list[float]] = {k: [] for k in ("configuration", "simulation", "decode and digest",
                                                     "metrics and requirements", "row", "result write")}
    base = Path(spec.base_path) if spec.base_path else None
    rows: list[dict[str, object]] = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(runs):
            t0 = time.perf_counter()
            run_seed, sets, values = spec.dispersions.draw(spec.seed, i)
            rc = resolve_doc(build, base, spec.base_doc, sets)
            text = config_text(rc)
            t1 = time.perf_counter()
            result = run_native(build, rc, spec.duration_s)
            t2 = time.perf_counter()
            log = run_log(build, result)
            t3 = time.perf_counter()
            m = sim_metrics(log, rc, base, spec.duration_s, "bench", spec.duration_s / result["wall_s"],
                            json.loads(result["safety"]))
            t4 = time.perf_counter()
            row = {"index": i, "seed": run_seed, "status": "ok", "passed": None, "log_digest": m["log_digest"],
                   **values, **flatten_metrics(m), **requirement_columns(m.get("requirements")),
                   "worker": "bench", "wall_s": 0.0, "config_toml": text}
            t5 = time.perf_counter()
            rows.append(row)
            for k, a, b in (("configuration", t0, t1), ("simulation", t1, t2), ("decode and digest", t2, t3),
                            ("metrics and requirements", t3, t4), ("row", t4, t5)):
                steps[k].append(b - a)
        columns = columns_of(rows[0], spec.dispersions.columns)
        for first in range(0, len(rows), batch):  # one part per batch, as the campaign's client writes them
            part = rows[first:first + batch]
            t0 = time.perf_counter()
            write_part(Path(tmp), part, columns)
            steps["result write"] += [(time.perf_counter() - t0) / len(part)] * len(part)
    return {k: statistics.median(v) for k, v in steps.items()}


def throughput(spec_args: list[str], workers: int, runs: int) -> tuple[float, float]:
    """Runs per minute of a campaign of `runs` runs on a LocalCluster of `workers`: over the whole
    command (cluster start, the checks and the nominal run included), and in steady state (from
    the first part written to the last)."""
    import subprocess
    import sys

    from ..paths import REPO

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "mc"
        t0 = time.perf_counter()
        subprocess.run([sys.executable, str(REPO / "tools" / "flexarm"), "campaign", "run", "--runs", str(runs),
                        "--out", str(out), "--workers", str(workers), "--keep-worst", "0", *spec_args],
                       check=True, capture_output=True)
        whole = 60.0 * runs / (time.perf_counter() - t0)
        parts = sorted(p.stat().st_mtime for p in (out / "results.parquet").glob("part-*.parquet"))
        steady = 60.0 * (runs * (len(parts) - 1) / len(parts)) / max(parts[-1] - parts[0], 1e-9)
        return whole, steady


def report(split: dict[str, float], rates: dict[int, tuple[float, float]]) -> list[str]:
    sim = split["simulation"]
    lines = ["per run (median, in process):"]
    lines += [f"  {k:<26} {1e3 * v:8.2f} ms  ({100 * v / sim:5.1f} % of the simulation)" for k, v in split.items()]
    overhead = split["configuration"] + split["row"] + split["result write"]
    analysis = split["decode and digest"] + split["metrics and requirements"]
    lines.append(f"  overhead (configuration, row, result write): {100 * overhead / sim:.1f} % of the simulation; "
                 f"with the analysis of the run (decode, digest, metrics, requirements): "
                 f"{100 * (overhead + analysis) / sim:.1f} %")
    for w, (whole, steady) in rates.items():
        lines.append(f"campaign throughput, {w} worker(s): {steady:.0f} runs/min in steady state, "
                     f"{whole:.0f} runs/min over the whole command")
    if 1 in rates and 2 in rates:
        lines.append(f"2-worker speed-up: {rates[2][1] / rates[1][1]:.2f}x in steady state, "
                     f"{rates[2][0] / rates[1][0]:.2f}x over the whole command")
    return lines


def bench(spec: CampaignSpec, spec_args: list[str], build: Path, runs: int, campaign_runs: int,
          batch: int) -> list[str]:
    split = per_run_split(spec, build, runs, batch)
    rates: dict[int, tuple[float, float]] = {}
    if campaign_runs > 0:
        rates = {w: throughput(spec_args, w, campaign_runs) for w in (1, 2)}
    return report(split, rates)
