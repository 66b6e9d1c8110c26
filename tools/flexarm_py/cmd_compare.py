"""`flexarm compare`: the comparisons the paper only claims, in one go: SMC vs NTSMC
(convergence and chattering), AVSC on vs off, and the NTSMC as written (unregularized),
over the SIL (default) or in process; a table, plots and report.md."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any, Optional

from .compare_cases import CASES
from .run_options import add_config, add_duration, add_out



def register(subparsers: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    p = subparsers.add_parser(
        "compare", help="SMC vs NTSMC, AVSC on vs off, NTSMC as written: runs, table, plots, report",
        description="Runs the comparison cases (" + "; ".join(c[1] for c in CASES) + ") over the SIL "
                    "(lockstep LCM, default; or lockstep over the arm's CAN bus) or in process, then writes DIR/report.md with the table and the "
                    "overlay plots, DIR/compare.json and one run directory per case.")
    p.add_argument("--transport", choices=["lcm", "can", "inproc"], default="lcm",
                   help="lcm: separate processes over LCM in lockstep (default); can: the same over the arm's "
                        "CAN bus; inproc: `flexarm sim`")
    add_duration(p, 10.0, what="simulated seconds per case")
    add_config(p, what="base configuration")
    add_out(p, "output directory, new or empty: one run directory per case in it")
    p.add_argument("--readme", action="store_true",
                   help="rewrite the README's table of the paper's claims (between the claims markers) from this "
                        "comparison")
    p.set_defaults(func=run, needs_venv=True)


def _case_config(base: Optional[Path], unregularized: bool, case_dir: Path) -> Optional[Path]:
    """The base configuration, with [controller.ntsmc] regularized = false for the paper's law."""
    if not unregularized:
        return base
    import tomllib

    text = base.read_text() if base else ""
    doc = tomllib.loads(text)
    if "regularized" in doc.get("controller", {}).get("ntsmc", {}):
        from .errors import FlexarmError
        raise FlexarmError(f"{base}: sets [controller.ntsmc] regularized itself; compare needs to set it")
    if "ntsmc" in doc.get("controller", {}):  # append the key to the existing table
        lines = text.splitlines()
        i = next(n for n, line in enumerate(lines) if line.strip().startswith("[controller.ntsmc]"))
        lines.insert(i + 1, "regularized = false")
        text = "\n".join(lines) + "\n"
    else:
        text += "\n[controller.ntsmc]\nregularized = false\n"
    case_dir.mkdir(parents=True, exist_ok=True)
    path = case_dir / "ntsmc_as_written.toml"  # kept with the run, so it can be rerun
    path.write_text(text)
    return path


def run(args: argparse.Namespace) -> int:
    from .build import ensure_built
    from .run_dir import RunStatus
    from .run_options import check_config, check_duration, check_out

    check_duration(args.duration)
    check_config(args.config)
    check_out(args.out)  # never a reused directory: each case's run directory is new
    build = ensure_built("release")
    args.out.mkdir(parents=True, exist_ok=True)
    with RunStatus(args.out):
        return _compare(args, build)


def _compare(args: argparse.Namespace, build: Path) -> int:
    from .cmd_run import sil_run
    from .cmd_sim import HEADER, simulate, summary_line
    from .lcmlog import read_log
    from .proc import log
    from .report import write_compare_report
    from .run_dir import write_json_atomic

    results: list[tuple[str, Any, dict[str, Any]]] = []
    for i, (slug, label, controller, switching, avsc, unreg) in enumerate(CASES):
        log(f"[{i + 1}/{len(CASES)}] {label}")
        out = args.out / slug
        cfg = _case_config(args.config, unreg, out)
        if args.transport in ("lcm", "can"):
            m = sil_run(build, out, controller=controller, switching=switching, avsc=avsc, clock="lockstep",
                        duration=args.duration, config=cfg, netns=None, peer_timeout=None, quiet=True,
                        transport=args.transport)
            logfile = out / "run.lcmlog"
        else:
            m = simulate(build, out, controller, switching, avsc, args.duration, cfg, quiet=True)
            logfile = out / "sim.lcmlog"
        results.append((label, read_log(logfile, build), m))
    report = write_compare_report(args.out, results, title=f"SMC vs NTSMC, AVSC on vs off ({args.transport}, "
                                                             f"{args.duration:g} s)")
    write_json_atomic(args.out / "compare.json", {label: m for label, _, m in results})
    print(HEADER)
    for label, _, m in results:
        print(summary_line(label, m))
    print(f"report: {report}")
    if args.readme:
        update_readme([(label, m) for label, _, m in results], args.transport, args.duration)
    return 0


README_BEGIN = "<!-- claims:begin (generated by tools/flexarm compare --readme) -->"
README_END = "<!-- claims:end -->"


def update_readme(results: list[tuple[str, dict[str, Any]]], transport: str, duration: float,
                  readme: Optional[Path] = None) -> None:
    """Rewrites the claims section of README.md (created after "What the paper scenario gives")."""
    import datetime

    from .paths import REPO
    from .readme import rewrite_section
    from .report.claims import claims_markdown

    path = readme or REPO / "README.md"
    body = [f"`tools/flexarm compare --transport {transport} --duration {duration:g}` on "
            f"{datetime.date.today().isoformat()}; each verdict is computed from the {len(results)} cases' metrics "
            "(SMC / NTSMC x AVSC on / off, NTSMC as written):", ""] + claims_markdown(results)
    rewrite_section(path, README_BEGIN, README_END, "\n".join(body), heading="## The paper's claims, measured",
                    after="## What the paper scenario gives")
    print(f"updated {path}")
