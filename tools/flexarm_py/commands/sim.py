"""`flexarm sim`: the in-process closed loop (controller + plant, no transport). Its --out is
new or empty, its results are written atomically and status.json says how the run ended
(flexarm_py/runs/directory.py); the exit code is flexarm_sim's (flexarm_py/exit_codes.py)."""

from __future__ import annotations

import argparse
from typing import Any

from ..analysis.compare_cases import CASES
from ..runs.options import add_config, add_scenario, add_duration, add_law_options, add_out, add_overrides


def register(subparsers: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    p = subparsers.add_parser(
        "sim", help="run the closed loop in process (no transport) and write metrics.json",
        description="Run the firmware's controller step and the plant in one process for the "
                    "scenario of the configuration (default: the `paper` scenario), writing "
                    "DIR/sim.lcmlog (LCM event log: run info, truth, sample, command, telemetry "
                    "per tick), DIR/metrics.json, and the arm as DIR/arm.gif and DIR/plots/filmstrip.png. --compare runs SMC and NTSMC with AVSC on "
                    "and off and prints the paper's comparison.")
    add_law_options(p)
    add_duration(p, 10.0)
    add_config(p)
    add_scenario(p)
    add_overrides(p)
    add_out(p, "output directory, new or empty (created)")
    p.add_argument("--compare", action="store_true",
                   help="run the SMC / NTSMC x AVSC on / off matrix into DIR/<case>/ and print a table")
    p.add_argument("--no-animation", action="store_true",
                   help="skip DIR/arm.gif and DIR/plots/filmstrip.png (the arm drawn from the truth, ~0.13 s "
                        "per simulated second)")
    p.set_defaults(func=run, needs_venv=True)


def summary_line(label: str, m: dict[str, Any]) -> str:
    from ..analysis.summary import settle_text
    tr, vb, gr, ef = m["tracking"], m["vibration"], m["grasp"], m["effort"]
    return (f"{label:<28} {settle_text(tr['t_settle_1mm_s'], 11)} {tr['pos_rms_mm']:8.4f} {tr['pos_max_mm']:8.4f} "
            f"{tr['att_rms_mrad']:8.4f} {vb['eta1_rms_mm']:9.4f} {vb['eta1_max_mm']:9.4f} "
            f"{gr['fg_mean_N']:7.3f} {gr['fg_std_N']:7.4f} {ef['tau_tv_Nm_per_s']:9.1f} {m['realtime_factor']:6.0f}")


HEADER = (f"{'case':<28} {'settle_s':>11} {'pos_rms':>8} {'pos_max':>8} {'att_rms':>8} {'eta1_rms':>9} "
          f"{'eta1_max':>9} {'fg_mean':>7} {'fg_std':>7} {'tau_TV/s':>9} {'RTF':>6}\n"
          f"{'':<28} {'':>11} {'[mm]':>8} {'[mm]':>8} {'[mrad]':>8} {'[mm]':>9} {'[mm]':>9} {'[N]':>7} {'[N]':>7} "
          f"{'[Nm/s]':>9} {'':>6}")


def run(args: argparse.Namespace) -> int:
    from ..dev.build import ensure_built
    from ..analysis.metrics import window_label
    from ..analysis.requirements import exit_code, print_verdict
    from ..runs.options import check_config, check_duration, check_out, resolve_config
    from ..runs.sim import simulate

    check_duration(args.duration)
    if args.compare and (args.controller or args.switching or args.avsc):
        from ..errors import ConfigError
        given = [f"--{k}" for k in ("controller", "switching", "avsc") if getattr(args, k)]
        raise ConfigError(f"--compare runs its four cases' own laws: not with {', '.join(given)} "
                          "(without --compare, one run of the law given)")
    check_out(args.out)
    check_config(args.config)
    build = ensure_built("release")
    rc = resolve_config(build, args)
    if not args.compare:
        m = simulate(build, args.out, args.controller, args.switching, args.avsc, args.duration, args.config,
                     run_config=rc)
        print(HEADER)
        print(summary_line("this run", m))
        print(f"metrics: {args.out / 'metrics.json'}  log_digest {m['log_digest'][:16]}; windowed figures over "
              f"{window_label(m)}")
        if not args.no_animation:
            from ..report import write_animation
            write_animation(args.out, args.out / "sim.lcmlog", build)
            print(f"animation: {args.out / 'arm.gif'}, filmstrip: {args.out / 'plots' / 'filmstrip.png'}")
        print_verdict(m)
        return exit_code(m)
    results: dict[str, Any] = {}
    for slug, label, controller, switching, avsc, unregularized in CASES:
        if unregularized:  # the NTSMC as written needs its own configuration file: `flexarm compare`
            continue
        print(f"flexarm: sim {label} ...", flush=True)
        results[slug] = {"label": label, **simulate(build, args.out / slug, controller, switching, avsc,
                                                    args.duration, args.config, quiet=True, run_config=rc)}
    print(HEADER)
    for r in results.values():
        print(summary_line(r["label"], r))
    ref = results["ntsmc-fuzzy-avsc-on"]
    off = results["ntsmc-fuzzy-avsc-off"]
    smc = results["smc-sat-avsc-on"]
    print(f"\nAVSC: first-mode RMS over {window_label(ref)} {off['vibration']['eta1_rms_mm'] / ref['vibration']['eta1_rms_mm']:.1f}x "
          f"smaller with AVSC on (NTSMC); torque TV NTSMC / SMC-sat = "
          f"{ref['effort']['tau_tv_Nm_per_s'] / smc['effort']['tau_tv_Nm_per_s']:.2f}")
    from ..out_path import write_json_atomic
    write_json_atomic(args.out / "compare.json", results)
    return 0
