"""`flexarm campaign run|resume|rerun|report`: Monte Carlo campaigns of dispersed runs on Dask
(flexarm_py/campaign/, docs/campaigns.md)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..runs.options import add_scenario

if TYPE_CHECKING:
    from ..campaign.runner import CampaignSpec

DEFAULT_BATCH = 4   # runs per Dask task
KEEP_WORST = 3      # full logs kept for the worst runs by each requirement (and every failing run)


def register(subparsers: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    p = subparsers.add_parser(
        "campaign", help="Monte Carlo campaigns: dispersed runs on Dask, a result table, pass rates, a report",
        description="Thousands of dispersed runs of a configuration, on this machine (a Dask LocalCluster) or "
                    "on a running Dask cluster, each reproducible bit for bit from (seed, index) alone "
                    "(docs/campaigns.md).")
    sub = p.add_subparsers(dest="campaign_command", metavar="SUBCOMMAND", required=True)

    r = sub.add_parser("run", help="run a new campaign into DIR",
                       description="Draws run i's configuration from --dispersions with numpy's "
                                   "SeedSequence(seed, spawn_key=(i,)), runs every run and writes DIR/results.parquet "
                                   "(one row per run, in parts as runs finish), DIR/campaign.json and the full logs "
                                   "of the failing runs and of the worst few by each requirement in DIR/runs/.")
    r.add_argument("--runs", type=int, required=True, help="number of runs")
    r.add_argument("--dispersions", type=Path, required=True, metavar="FILE",
                   help="TOML: [dispersions.\"key\"] entries, optional [set], [campaign], [requirements] "
                        "(e.g. config/dispersions/paper-mc.toml)")
    r.add_argument("--out", type=Path, required=True, help="campaign directory, new or empty")
    r.add_argument("--seed", type=int, default=0, help="campaign seed (default 0)")
    _add_cluster(r)
    r.add_argument("--duration", type=float, help="simulated seconds per run (default: the file's, else 10)")
    r.add_argument("--config", type=Path, help="base configuration (default: the paper scenario)")
    add_scenario(r)
    r.add_argument("--transport", choices=["inproc", "lcm", "can"], default="inproc",
                   help="inproc: the in-process harness (default, fast); lcm / can: the full SIL per run")
    r.add_argument("--batch", type=int, default=DEFAULT_BATCH, help=f"runs per Dask task (default {DEFAULT_BATCH})")
    r.add_argument("--keep-worst", type=int, default=KEEP_WORST,
                   help=f"full logs of the worst N runs by each requirement (default {KEEP_WORST})")
    r.set_defaults(func=run_new, needs_venv=True)

    s = sub.add_parser("resume", help="run what an interrupted campaign has not finished",
                       description="Runs only the indices missing from DIR/results.parquet, with DIR's own "
                                   "campaign.json (seed, dispersions, configuration): the final table equals an "
                                   "uninterrupted campaign's.")
    s.add_argument("dir", type=Path, metavar="DIR")
    _add_cluster(s)
    s.add_argument("--keep-worst", type=int, default=KEEP_WORST, help="as for run")
    s.set_defaults(func=run_resume, needs_venv=True)

    e = sub.add_parser("rerun", help="reproduce one run of a campaign with full logs",
                       description="Runs INDEX of DIR again (its configuration from the seed and the index) "
                                   "into RUN with its full log and metrics.json, and checks its log_digest "
                                   "against the table's (over CAN: its own digest, float32 by design).")
    e.add_argument("dir", type=Path, metavar="DIR")
    e.add_argument("index", type=int, metavar="INDEX")
    e.add_argument("--transport", choices=["inproc", "lcm", "can"], help="default: the campaign's")
    e.add_argument("--out", type=Path, required=True, metavar="RUN", help="run directory, new or empty")
    e.set_defaults(func=run_rerun, needs_venv=True)

    b = sub.add_parser("bench", help="measure a campaign run's cost: the per-run split and runs/min on 1 and 2 workers",
                       description="Runs --runs runs in this process, timing each step (configuration, simulation, "
                                   "decode and digest, metrics and requirements, row, result write), then a campaign "
                                   "of --campaign-runs runs on 1 and on 2 LocalCluster workers; prints the numbers.")
    b.add_argument("--dispersions", type=Path, required=True, metavar="FILE", help="as for run")
    b.add_argument("--runs", type=int, default=20, help="runs timed step by step (default 20)")
    b.add_argument("--campaign-runs", type=int, default=100, help="runs of each timed campaign (default 100; 0: none)")
    b.add_argument("--duration", type=float, help="simulated seconds per run (default: the file's, else 10)")
    b.add_argument("--seed", type=int, default=0, help="campaign seed")
    b.set_defaults(func=run_bench, needs_venv=True)

    t = sub.add_parser("report", help="DIR/report.md: histograms, scatter, sensitivity, worst runs, pass rates",
                       description="Writes DIR/report.md and DIR/plots/ from the result table.")
    t.add_argument("dir", type=Path, metavar="DIR")
    t.set_defaults(func=run_report, needs_venv=True)


def _add_cluster(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="a running Dask scheduler, e.g. tcp://HOST:8786 (default: a LocalCluster here)")
    p.add_argument("--workers", type=int, help="LocalCluster worker processes (default: one per core)")


def _check_cluster_args(args: argparse.Namespace) -> None:
    from ..errors import FlexarmError
    if args.workers is not None and args.workers < 1:
        raise FlexarmError("--workers must be >= 1", 2)
    if args.workers is not None and args.scheduler:
        raise FlexarmError("--workers sizes a LocalCluster: not with --scheduler (its workers are its own)", 2)


def run_new(args: argparse.Namespace) -> int:
    from ..dev.build import ensure_built
    from ..campaign.cluster import check_cluster, cluster
    from ..campaign.dispersions import parse_dispersions
    from ..campaign.engine import nominal_row, write_spec
    from ..campaign.results import columns_of
    from ..campaign.runner import CampaignSpec
    from ..errors import FlexarmError
    from ..errors import ConfigError
    from ..runs.config import merge_fragment, read_toml
    from ..runs.options import check_out, scenario_fragment

    if not 1 <= args.runs <= 10_000_000:
        raise FlexarmError("--runs must be in [1, 1e7]", 2)
    if not 1 <= args.batch <= 10_000:
        raise FlexarmError("--batch must be in [1, 10000]", 2)
    if args.keep_worst < 0:
        raise FlexarmError("--keep-worst must be >= 0", 2)
    if not 0 <= args.seed < 2**63:
        raise FlexarmError("--seed must be in [0, 2^63)", 2)
    _check_cluster_args(args)
    check_out(args.out)
    base_doc = read_toml(args.config, "--config")[1] if args.config is not None else {}
    if args.scenario:
        merge_fragment(base_doc, scenario_fragment(args.scenario))
    disp = parse_dispersions(args.dispersions, base_doc)
    if base_doc.get("requirements") is not None and disp.requirements is not None:
        raise FlexarmError("[requirements] is in both the --config and the --dispersions file: put it in one", 2)
    if disp.requirements is not None:
        base_doc = {**base_doc, "requirements": disp.requirements}
    if disp.pass_rate_min is not None and base_doc.get("requirements") is None:
        raise ConfigError(f"--dispersions {args.dispersions}: campaign.pass_rate_min judges the runs' requirements: "
                          "give [requirements] (in the dispersions file or the --config)")
    duration = args.duration if args.duration is not None else (disp.duration_s or 10.0)
    if not 0 < duration <= 1e5:
        raise FlexarmError("--duration must be in (0, 1e5] s", 2)
    build = ensure_built("release")
    spec = CampaignSpec(args.seed, args.runs, duration, args.transport,
                        str(args.config.resolve()) if args.config else None, base_doc, disp)
    from ..campaign.checks import check_extremes
    check_extremes(build, spec)  # every distribution's ends, by the programs' own readers
    nominal = nominal_row(spec, build)
    columns = columns_of(nominal, disp.columns)
    with cluster(args.scheduler, args.workers) as client:
        check_cluster(client, spec)  # before anything is written
        args.out.mkdir(parents=True, exist_ok=True)
        write_spec(args.out, spec, columns, nominal, args.batch)
        return _run(args.out, spec, columns, client, args.batch, args.keep_worst)


def run_resume(args: argparse.Namespace) -> int:
    from ..dev.build import ensure_built
    from ..campaign.cluster import check_cluster, cluster
    from ..campaign.engine import read_spec
    from ..campaign.results import done_indices

    _check_cluster_args(args)
    spec, rec = read_spec(args.dir)
    ensure_built("release")
    columns = [(str(n), str(t)) for n, t in rec["columns"]]
    if not set(range(spec.runs)) - done_indices(args.dir):  # nothing to run: no cluster
        return _run(args.dir, spec, columns, None, int(rec["batch"]), args.keep_worst)
    with cluster(args.scheduler, args.workers) as client:
        check_cluster(client, spec)
        return _run(args.dir, spec, columns, client, int(rec["batch"]), args.keep_worst)


def _run(out: Path, spec: "CampaignSpec", columns: list[tuple[str, str]], client: Any, batch: int,
         keep_worst: int) -> int:
    """The campaign's runs (client None: none are missing), its kept logs and its summary; the exit
    code of its verdict (engine.outcome), which status.json records too."""
    from ..campaign.engine import outcome, run_campaign
    from ..campaign.retention import keep_logs
    from ..runs.directory import RunStatus

    with RunStatus(out) as status:
        done, failures = run_campaign(out, spec, client, batch=batch, columns=columns) if client else (0, 0)
        kept = keep_logs(out, spec, keep_worst)
        code, lines = outcome(out, spec)
        print(f"table: {out / 'results.parquet'}  ({done} runs now, {failures} failed to run); full logs of "
              f"{kept} runs in {out / 'runs'}")
        for line in lines:
            print(line)
        status.set_verdict(lines[-1], code)
    return code


def run_rerun(args: argparse.Namespace) -> int:
    from ..dev.build import ensure_built
    from ..campaign.engine import read_spec
    from ..campaign.rerun import rerun
    from ..runs.options import check_out

    check_out(args.out)
    spec, _ = read_spec(args.dir)
    return rerun(args.dir, spec, args.index, args.transport or spec.transport, args.out, ensure_built("release"))


def run_bench(args: argparse.Namespace) -> int:
    from ..dev.build import ensure_built
    from ..campaign.bench import bench
    from ..campaign.dispersions import parse_dispersions
    from ..campaign.runner import CampaignSpec
    from ..errors import FlexarmError

    if args.runs < 1 or args.campaign_runs < 0:
        raise FlexarmError("--runs must be >= 1 and --campaign-runs >= 0", 2)
    disp = parse_dispersions(args.dispersions, {})
    duration = args.duration if args.duration is not None else (disp.duration_s or 10.0)
    base_doc = {"requirements": disp.requirements} if disp.requirements is not None else {}
    spec = CampaignSpec(args.seed, args.runs, duration, "inproc", None, base_doc, disp)
    spec_args = ["--dispersions", str(args.dispersions), "--duration", repr(duration), "--seed", str(args.seed)]
    for line in bench(spec, spec_args, ensure_built("release"), args.runs, args.campaign_runs, DEFAULT_BATCH):
        print(line, flush=True)
    return 0


def run_report(args: argparse.Namespace) -> int:
    from ..campaign.report import write_report

    print(f"report: {write_report(args.dir)}")
    return 0
