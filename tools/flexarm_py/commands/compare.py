"""`flexarm compare`: the comparisons the paper only claims, in one go: SMC vs NTSMC
(convergence and chattering), AVSC on vs off, and the NTSMC as written (unregularized),
over the SIL (default) or in process; a table, plots and report.md."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional

from ..analysis.compare_cases import CASES
from ..runs.options import add_config, add_scenario, add_duration, add_out, add_overrides

if TYPE_CHECKING:
    from ..runs.config import RunConfig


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
    add_scenario(p)
    p.add_argument("--configs", type=Path, nargs="+", metavar="FILE",
                   help="compare these configurations instead (e.g. a controller model that differs from the "
                        "plant: config/mismatch/*.toml), each with its own law; one case per file")
    add_overrides(p)
    add_out(p, "output directory, new or empty: one run directory per case in it")
    p.add_argument("--readme", action="store_true",
                   help="rewrite the README's table of the paper's claims (between the claims markers) from this "
                        "comparison")
    p.set_defaults(func=run, needs_venv=True)


def run(args: argparse.Namespace) -> int:
    from ..dev.build import ensure_built
    from ..errors import ConfigError, FlexarmError
    from ..runs.directory import RunStatus
    from ..runs.options import check_config, check_duration, check_out

    check_duration(args.duration)
    check_config(args.config)
    if args.configs and (args.config or args.readme):
        raise ConfigError("--configs compares configurations with each other: not with --config or --readme")
    for c in args.configs or []:
        check_config(c)
    check_out(args.out)  # never a reused directory: each case's run directory is new
    build = ensure_built("release")
    cases = _cases(build, args)  # every configuration resolved and checked before anything runs
    args.out.mkdir(parents=True, exist_ok=True)
    with RunStatus(args.out):
        return _compare(args, build, cases)


Case = tuple[str, str, Optional[str], Optional[str], Optional[str], "RunConfig"]


def _cases(build: Path, args: argparse.Namespace) -> list[Case]:
    """(slug, label, controller, switching, avsc, configuration) of each case: the law matrix of
    the paper on one configuration, or the configuration's own law on each of --configs."""
    from ..errors import ConfigError, FlexarmError
    from ..runs.config import check
    from ..runs.options import resolve_config

    cases: list[Case] = []
    if args.configs:
        slugs = [c.stem for c in args.configs]
        if len(set(slugs)) != len(slugs):
            raise ConfigError("--configs: two files of one name; each case's directory is named after its file")
        for c in args.configs:
            cases.append((c.stem, c.stem, None, None, None, resolve_config(build, argparse.Namespace(**{**vars(args), "config": c}))))
    else:
        base = resolve_config(build, args)
        for slug, label, controller, switching, avsc, unreg in CASES:
            rc = base
            if unreg:  # the paper's law as written: [controller.ntsmc] regularized = false
                if "regularized" in base.doc.get("controller", {}).get("ntsmc", {}):
                    raise ConfigError(f"{args.config}: sets [controller.ntsmc] regularized itself; compare needs to set it")
                rc = resolve_config(build, args, extra={"controller.ntsmc.regularized": False})
            cases.append((slug, label, controller, switching, avsc, rc))
    for _, _, law, sw, av, case_rc in cases:
        if args.transport in ("lcm", "can"):
            from ..runs.sil import check_programs
            check(case_rc, check_programs(build, "lockstep", args.transport, law, sw, av))
        else:
            from ..runs.sim import sim_program
            from ..runs.options import law_argv
            check(case_rc, [([str(sim_program(build)), *law_argv(law, sw, av)], True)])
    return cases


def _compare(args: argparse.Namespace, build: Path, cases: list[Case]) -> int:
    from ..runs.sil import sil_run
    from ..runs.sim import simulate
    from .sim import HEADER, summary_line
    from ..logs.lcmlog import read_log
    from ..proc import log
    from ..report import write_animation, write_compare_report
    from ..out_path import write_json_atomic

    results: list[tuple[str, Any, dict[str, Any]]] = []
    for i, (slug, label, controller, switching, avsc, rc) in enumerate(cases):
        log(f"[{i + 1}/{len(cases)}] {label}")
        out = args.out / slug
        if args.transport in ("lcm", "can"):
            m = sil_run(build, out, controller=controller, switching=switching, avsc=avsc, clock="lockstep",
                        duration=args.duration, config=rc.base, netns=None, peer_timeout=None,
                        transport=args.transport, run_config=rc)
            logfile = out / "run.lcmlog"
        else:
            m = simulate(build, out, controller, switching, avsc, args.duration, rc.base, run_config=rc)
            logfile = out / "sim.lcmlog"
        write_animation(out, logfile, build)  # each case's run directory: arm.gif, plots/filmstrip.png
        results.append((label, read_log(logfile, build), m))
    what = "configurations" if args.configs else "SMC vs NTSMC, AVSC on vs off"
    report = write_compare_report(args.out, results, title=f"{what} ({args.transport}, {args.duration:g} s)")
    write_json_atomic(args.out / "compare.json", {label: m for label, _, m in results})
    print(HEADER)
    for label, _, m in results:
        print(summary_line(label, m))
    print(f"report: {report}")
    from ..analysis.requirements import exit_code, summary_lines
    for label, _, m in results:
        if isinstance(m.get("requirements"), dict):
            print(f"{label}: " + summary_lines(m["requirements"])[0])
    if args.readme:
        update_readme([(label, m) for label, _, m in results], args.transport, args.duration)
    return max(exit_code(m) for _, _, m in results)


README_BEGIN = "<!-- claims:begin (generated by tools/flexarm compare --readme) -->"
README_END = "<!-- claims:end -->"


def update_readme(results: list[tuple[str, dict[str, Any]]], transport: str, duration: float,
                  readme: Optional[Path] = None) -> None:
    """Rewrites the claims section of README.md (created after "What the paper scenario gives")."""
    import datetime

    from ..paths import REPO
    from ..dev.readme import rewrite_section
    from ..report.claims import claims_markdown

    path = readme or REPO / "README.md"
    body = [f"`tools/flexarm compare --transport {transport} --duration {duration:g} --out runs/claims` (and "
            "`--readme`, which writes this section) on "
            f"{datetime.date.today().isoformat()}; each verdict is computed from the {len(results)} cases' metrics "
            "(SMC / NTSMC x AVSC on / off, NTSMC as written):", ""] + claims_markdown(results)
    rewrite_section(path, README_BEGIN, README_END, "\n".join(body), heading="## The paper's claims, measured",
                    after="## What the paper scenario gives")
    print(f"updated {path}")
