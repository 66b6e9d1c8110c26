"""`flexarm fuzz [TARGET] [--time S]`: build the clang tree (build/fuzz) and fuzz its harnesses.

Each harness (tests/fuzz/harness_<target>.cpp, docs/fuzzing.md) runs for --time seconds over
its committed seeds (tests/fuzz/corpus/<target>/, and regressions/<target>/ if any) plus the
tree's own growing corpus (build/fuzz/fuzz/corpus/<target>/, where new inputs go); a crash,
leak or sanitizer report is kept as build/fuzz/fuzz/crash-<target>-* and fails the command.
One harness at a time (libFuzzer uses one core). Prints libFuzzer's figures per harness as a
Markdown table: executions, executions per second, coverage, features, corpus size.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

from ..dev.build import ensure_built, fuzz_unavailable
from ..errors import FlexarmError
from ..paths import REPO, build_dir
from ..proc import log

FUZZ_DIR = REPO / "tests" / "fuzz"
_DONE = re.compile(r"#(\d+)\s+DONE\s+cov: (\d+) ft: (\d+) corp: (\d+)/(\S+)")
_STAT = re.compile(r"stat::(\w+):\s+(\d+)")


def targets() -> list[str]:
    """The harnesses: one tests/fuzz/harness_<target>.cpp each."""
    return sorted(p.stem[len("harness_"):] for p in FUZZ_DIR.glob("harness_*.cpp"))


@dataclass
class Figures:
    target: str
    seconds: float
    execs: int = 0
    execs_per_s: int = 0
    cov: int = 0
    ft: int = 0
    corpus: int = 0
    corpus_size: str = ""
    rss_mb: int = 0
    ok: bool = False


def register(subparsers: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    p = subparsers.add_parser(
        "fuzz", help="fuzz the harnesses of tests/fuzz for a while (clang tree build/fuzz)",
        description=__doc__)
    p.add_argument("target", nargs="?", choices=targets(), metavar="TARGET",
                   help="one harness (" + ", ".join(targets()) + "); default: all, one after the other")
    p.add_argument("--time", type=float, default=60.0, metavar="S",
                   help="seconds per harness (default 60)")
    p.set_defaults(func=run, needs_venv=False)


def fuzz(bdir: Path, target: str, seconds: float) -> Figures:
    """One bounded libFuzzer run of a harness; its figures (ok False on any finding)."""
    out = bdir / "fuzz"
    work = out / "corpus" / target
    work.mkdir(parents=True, exist_ok=True)
    dirs = [work, FUZZ_DIR / "corpus" / target]
    if (FUZZ_DIR / "regressions" / target).is_dir():
        dirs.append(FUZZ_DIR / "regressions" / target)
    cmd = [str(out / f"fuzz_{target}"), f"-max_total_time={int(seconds)}", "-timeout=10",
           "-rss_limit_mb=2048", "-close_fd_mask=3", "-print_final_stats=1",
           f"-artifact_prefix={out}/crash-{target}-", *map(str, dirs)]
    log(f"fuzz {target} for {seconds:g} s: " + " ".join(cmd))
    start = time.monotonic()
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, errors="replace")
    fig = Figures(target, time.monotonic() - start, ok=r.returncode == 0)
    text = r.stdout
    done = _DONE.findall(text)
    if done:
        execs, cov, ft, corp, size = done[-1]
        fig.execs, fig.cov, fig.ft, fig.corpus, fig.corpus_size = int(execs), int(cov), int(ft), int(corp), size
    stats = dict(_STAT.findall(text))
    fig.execs = int(stats.get("number_of_executed_units", fig.execs))
    fig.execs_per_s = int(stats.get("average_exec_per_sec", 0))
    fig.rss_mb = int(stats.get("peak_rss_mb", 0))
    if not fig.ok:
        print(text[-6000:])
        log(f"fuzz {target}: FINDING (exit {r.returncode}); the input is in {out}/crash-{target}-*")
    return fig


def table(figs: list[Figures]) -> str:
    rows = ["| harness | time [s] | executions | exec/s | coverage (edges) | features | corpus | peak RSS [MB] | findings |",
            "|---|---|---|---|---|---|---|---|---|"]
    for f in figs:
        rows.append(f"| {f.target} | {f.seconds:.0f} | {f.execs} | {f.execs_per_s} | {f.cov} | {f.ft} | "
                    f"{f.corpus} ({f.corpus_size}) | {f.rss_mb} | {'none' if f.ok else 'CRASH'} |")
    return "\n".join(rows)


def run(args: argparse.Namespace) -> int:
    why: Optional[str] = fuzz_unavailable()
    if why is not None:
        raise FlexarmError(f"cannot fuzz here: {why}", exit_code=2)
    if args.time < 1:
        raise FlexarmError("--time needs at least 1 second", exit_code=2)
    ensure_built("fuzz")
    bdir = build_dir("fuzz")
    figs = [fuzz(bdir, t, args.time) for t in ([args.target] if args.target else targets())]
    print(table(figs))
    return 0 if all(f.ok for f in figs) else 1
