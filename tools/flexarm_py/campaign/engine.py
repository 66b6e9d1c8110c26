"""Running a campaign on Dask distributed: a LocalCluster of single-threaded worker processes
(one per core, or --workers K), or an existing cluster (--scheduler tcp://HOST:PORT) unchanged.

One Dask task is one batch of runs (scheduling costs ~1 ms a task; a 10 s run ~0.1 s). The client
writes each finished batch as a part of the table at once (results.py), so an interrupted
campaign (Ctrl-C, a killed client, a lost worker) keeps every finished batch and `resume` runs
only the missing indices. A worker that dies mid-batch has its batch rerun elsewhere by the
scheduler (`retries`); a batch that fails on every try becomes rows with the reason, never a lost
run. Nothing here assumes one host: workers import flexarm from their own checkout and use its
build tree.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path
from typing import Any, Iterator, Optional

from ..errors import FlexarmError
from .results import columns_of, done_indices, write_part
from .runner import CampaignSpec, run_batch, run_one

SPEC_FILE = "campaign.json"
TASK_RETRIES = 2  # a batch whose worker died is run again elsewhere, twice at most


def batches(indices: list[int], size: int) -> Iterator[list[int]]:
    for i in range(0, len(indices), size):
        yield indices[i:i + size]


class Progress:
    """done/total, runs per second, ETA and failures (progress.Bar: a tqdm bar on a terminal,
    else a line per 10 %)."""

    def __init__(self, total: int, already: int) -> None:
        from ..progress import Bar

        self.total, self.done, self.failed = total, already, 0
        self.t0, self.start_done = time.monotonic(), already
        self.bar = Bar("campaign", "run", total, initial=already)

    def add(self, n: int, failed: int) -> None:
        self.done += n
        self.failed += failed
        self.bar.update(self.done, self._text, postfix={"failed": self.failed})

    def _text(self) -> str:
        rate = (self.done - self.start_done) / max(time.monotonic() - self.t0, 1e-9)
        eta = (self.total - self.done) / rate if rate > 0 else math.inf
        return f"({self.done}/{self.total} runs, {rate:.2f} runs/s, ETA {eta:.0f} s, {self.failed} failed)"

    def close(self) -> None:
        self.bar.close()


def _has_dashboard(client: Any) -> bool:
    services = client.scheduler_info().get("services", {})
    return "dashboard" in services


def run_campaign(out: Path, spec: CampaignSpec, client: Any, *, batch: int,
                 columns: list[tuple[str, str]]) -> tuple[int, int]:
    """Runs every index of spec not yet in out's table on the client's cluster (checked by
    cluster.check_cluster); (runs done now, failures)."""
    import importlib

    from .cluster import lost_workers

    as_completed: Any = importlib.import_module("distributed").as_completed
    missing = sorted(set(range(spec.runs)) - done_indices(out))
    if not missing:
        return 0, 0
    progress = Progress(spec.runs, spec.runs - len(missing))
    failures = done = 0
    futures: list[Any] = []
    try:
        link = getattr(client, "dashboard_link", None) if _has_dashboard(client) else None
        if link:
            print(f"flexarm: Dask dashboard: {link}", file=sys.stderr, flush=True)
        workers = set(client.scheduler_info().get("workers", {}))
        print(f"flexarm: campaign of {spec.runs} runs ({len(missing)} to run) on {len(workers)} Dask worker(s), "
              f"{spec.transport}, {spec.duration_s:g} s each -> {out}", file=sys.stderr, flush=True)
        remote = client.scatter(spec, broadcast=True)
        groups = list(batches(missing, batch))
        keys = [f"flexarm-run-{spec.seed}-{g[0]}-{len(g)}" for g in groups]
        futures = client.map(run_batch, [remote] * len(groups), groups, key=keys, retries=TASK_RETRIES, pure=False)
        by_key = dict(zip(keys, groups))
        for fut in as_completed(futures):
            try:
                rows = fut.result()
            except Exception as e:  # the batch failed on every try (a worker that keeps dying)
                rows = [{"index": i, "seed": None, "status": f"lost: {type(e).__name__}: {e}"[:500],
                         "passed": None} for i in by_key[fut.key]]
            write_part(out, rows, columns)
            bad = sum(r["status"] != "ok" for r in rows)
            failures += bad
            done += len(rows)
            progress.add(len(rows), bad)
            for w in lost_workers(client, workers):
                progress.bar.note(f"flexarm: campaign: worker {w} was lost; its batch runs again on another "
                                  f"(at most {TASK_RETRIES} times)")
    finally:
        progress.close()
        for f in futures:
            f.cancel()
    return done, failures


def nominal_row(spec: CampaignSpec, build: Path) -> dict[str, Any]:
    """The base configuration's own run (no draw; with the scenario chosen per run, the first
    choice's): it fixes the table's columns and is the reference of the report."""

    probe = CampaignSpec(spec.seed, 1, spec.duration_s, spec.transport, spec.base_path, spec.base_doc,
                         spec.dispersions.nominal())
    row, metrics = run_one(probe, 0, build)
    if metrics is None:
        raise FlexarmError(f"the nominal run of the base configuration fails ({row['status']}): fix it first",
                           2 if "configuration" in row["status"] else 1)
    for d in spec.dispersions.items:  # the nominal values of the dispersed keys
        for c, v in zip(d.columns(), d.nominal if isinstance(d.nominal, list) and d.index is None
                        else [d.nominal[d.index] if d.index is not None else d.nominal]):
            row[c] = v
    return row


def write_spec(out: Path, spec: CampaignSpec, columns: list[tuple[str, str]], nominal: dict[str, Any],
               batch: int) -> None:
    from ..runs.provenance import git_commit
    from ..out_path import write_json_atomic
    from ..version import version

    write_json_atomic(out / SPEC_FILE, {
        "seed": spec.seed, "runs": spec.runs, "duration_s": spec.duration_s, "transport": spec.transport,
        "base_config": spec.base_path, "base_doc": spec.base_doc, "dispersions_file": str(spec.dispersions.path),
        "dispersions_toml": spec.dispersions.text, "batch": batch, "columns": columns,
        "value_columns": spec.dispersions.columns, "nominal": nominal, "flexarm_version": version(),
        "git_commit": git_commit()})


def read_spec(out: Path) -> tuple[CampaignSpec, dict[str, Any]]:
    """The campaign of a directory, rebuilt from its campaign.json alone."""
    import tempfile

    from .dispersions import parse_dispersions

    path = out / SPEC_FILE
    try:
        rec: dict[str, Any] = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise FlexarmError(f"{out}: not a campaign directory (no readable {SPEC_FILE}: {e})", 2) from e
    with tempfile.TemporaryDirectory() as tmp:  # the dispersions as they were, whatever the file is now
        copy = Path(tmp) / Path(rec["dispersions_file"]).name
        copy.write_text(rec["dispersions_toml"])
        disp = parse_dispersions(copy, rec["base_doc"])
    disp.path = Path(rec["dispersions_file"])
    spec = CampaignSpec(rec["seed"], rec["runs"], rec["duration_s"], rec["transport"], rec["base_config"],
                        rec["base_doc"], disp)
    return spec, rec


def pass_rate(passed: int, n: int, z: float = 1.959963984540054) -> tuple[float, float, float]:
    """The pass rate and its 95 % Wilson score interval."""
    if n == 0:
        return math.nan, math.nan, math.nan
    p = passed / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return p, max(0.0, centre - half), min(1.0, centre + half)


def criterion(passed: int, n: int, pass_rate_min: float) -> tuple[bool, float]:
    """The campaign's acceptance rule: met when the lower end of the 95 % Wilson interval of the
    pass rate (passed of n, a run that failed to run counting as not passed) reaches pass_rate_min.
    A lower bound, not the observed rate: 7 passes of 7 runs (Wilson 64.6 %) do not show 90 %."""
    lo = pass_rate(passed, n)[1]
    return lo >= pass_rate_min, lo


def outcome(out: Path, spec: CampaignSpec) -> tuple[int, list[str]]:
    """The campaign's exit code and its summary lines (stdout), the verdict last: RUNS_LOST when
    runs failed to run (or have no row), else REQUIREMENTS_FAIL when the pass_rate_min criterion
    failed, else OK (failing runs without a criterion are statistics, reported)."""
    from .. import exit_codes
    from .results import read_results

    table = read_results(out)
    rows = table.select(["status", "passed"]).to_pylist() if table is not None else []
    ok = [r for r in rows if r["status"] == "ok"]
    lost, absent = len(rows) - len(ok), spec.runs - len(rows)
    lines = [f"runs: {len(rows)} finished, {len(ok)} ok, {lost} failed to run"]
    judged = [r for r in ok if r["passed"] is not None]
    npass = sum(bool(r["passed"]) for r in judged)
    if judged:
        p, lo, hi = pass_rate(npass, len(rows))
        lines.append(f"requirements: {npass} of {len(rows)} runs pass ({100 * p:.1f} %, 95 % Wilson interval "
                     f"{100 * lo:.1f} .. {100 * hi:.1f} %; a run that failed to run counts as not passed)")
    want = spec.dispersions.pass_rate_min
    met = True
    if want is not None:
        met, lo = criterion(npass, spec.runs, want)
        lines.append(f"criterion: pass_rate_min {100 * want:g} %: the lower end of the 95 % Wilson interval is "
                     f"{100 * lo:.1f} %: " + ("met" if met else "FAILED"))
    if absent > 0 or lost > 0:
        what = [f"{lost} of {spec.runs} runs failed to run"] if lost else []
        what += [f"{absent} of {spec.runs} runs have no row (`campaign resume`)"] if absent else []
        return exit_codes.RUNS_LOST, lines + [f"verdict: RUNS LOST: {'; '.join(what)} (exit {exit_codes.RUNS_LOST})"]
    if not met:
        return exit_codes.REQUIREMENTS_FAIL, lines + [
            f"verdict: FAIL: the pass-rate criterion failed (exit {exit_codes.REQUIREMENTS_FAIL})"]
    note = "every run ran"
    if want is not None:
        note += ", the criterion is met"
    elif npass < len(judged):
        note += f"; {len(judged) - npass} failed their requirements (statistics: no pass_rate_min was given)"
    return exit_codes.OK, lines + [f"verdict: OK: {note} (exit 0)"]
