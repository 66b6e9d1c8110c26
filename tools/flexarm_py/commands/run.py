"""`flexarm run`: the SIL over LCM or over the arm's virtual CAN bus. Plant and firmware as
separate processes in a private network namespace (or a user's, with --netns), lockstep or
real time; then metrics.json, plots and report.md from the run's LCM log (and, over CAN,
can.blf: the bus as the plant saw it).

The run directory is this run's alone (flexarm_py/runs/directory.py): a unique default name, a
non-empty --out refused, results written atomically, status.json saying how the run ended.
The exit code is the one of the process that ended the run (flexarm_py/exit_codes.py)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any, Optional

from ..runs.options import add_config, add_scenario, add_duration, add_law_options, add_out, add_overrides
from ..runs.sil import MAX_RUN_ID

DEFAULT_DURATION_S = 20.0


def register(subparsers: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    p = subparsers.add_parser(
        "run", help="run the SIL over LCM or CAN (plant and firmware processes) and report",
        description="Builds if needed, starts the plant and the firmware as separate processes talking "
                    "LCM (or, with --transport can, the arm's CAN bus: python-can's udp_multicast wire "
                    "format) inside a private network namespace (unless --netns names an existing one), shows "
                    "progress, and writes into the run directory: run.lcmlog (every message; lcm-logplayer "
                    "and python lcm.EventLog read it; over CAN also every frame, channel FLEXARM_CAN), "
                    "can.blf (CAN runs: python-can, cantools and CAN tools read it), metrics.json, plots/ and "
                    "report.md. With no options: the `paper` scenario, 20 s, lockstep, LCM.")
    add_law_options(p, default="configuration")
    p.add_argument("--transport", choices=["lcm", "can"], default="lcm",
                   help="lcm, or can: the arm's CAN nodes on the virtual bus, profile from [transport.can] "
                        "(default lcm)")
    p.add_argument("--clock", choices=["lockstep", "realtime"], default="lockstep",
                   help="lockstep (deterministic, as fast as possible) or realtime (paced to wall time)")
    add_duration(p, DEFAULT_DURATION_S)
    add_config(p)
    add_scenario(p)
    p.add_argument("--faults", type=Path, metavar="FILE",
                   help="a TOML file of [faults] (message faults, [[faults.sensor]], [[faults.process]], "
                        "[[faults.flood]]) and/or [safety], added to the configuration for this run "
                        "(docs/sil.md, \"Safety\"); the run directory keeps the whole as config.toml")
    add_overrides(p)
    add_out(p, "run directory, new or empty (default runs/<UTC time>-<controller>-<clock>-<random>)", required=False)
    p.add_argument("--netns", help="run inside this existing network namespace (see `flexarm netns`)")
    p.add_argument("--peer-timeout", type=float, help="seconds without the peer before giving up (default 2)")
    p.add_argument("--no-report", action="store_true", help="skip plots and report.md")
    p.add_argument("--view", action="store_true",
                   help="stream the run live to Foxglove (ws://127.0.0.1:PORT, --view-port), from a listener "
                        "beside the processes that only subscribes (LCM only)")
    p.add_argument("--view-port", type=int, default=8765, metavar="PORT",
                   help="the live view's port (default 8765, Foxglove's; 0: any free port)")
    p.add_argument("--inject-load", metavar="US:EVERY",
                   help="overload test: the firmware busy-waits US microseconds in every EVERY-th cycle")
    p.add_argument("--no-pin", action="store_true",
                   help="do not pin plant and firmware to separate CPUs (pinned by default on >= 2 CPUs)")
    p.add_argument("--run-id", type=int, metavar="ID",
                   help=f"the run's identity (1..{MAX_RUN_ID}; default random): every message carries it, and "
                        "messages of another run are ignored; a fixed one makes a lockstep run's log "
                        "byte for byte reproducible (tests/fuzz/make_corpus.py)")
    p.set_defaults(func=run, needs_venv=True)


def print_summary(m: dict[str, Any], out: Path) -> None:
    from ..analysis.metrics import window_label
    from ..analysis.summary import latency_text

    tr, vb, gr, ef = m["tracking"], m["vibration"], m["grasp"], m["effort"]
    tm, tp = m.get("timing", {}), m["transport"]
    settle = tr["t_settle_1mm_s"]
    settles = (f"settles to 1 mm at {settle:.3f} s" if isinstance(settle, float) and math.isfinite(settle)
               else "never settles to 1 mm within the run")
    print(f"payload: {settles}, RMS {tr['pos_rms_mm']:.4f} mm, "
          f"max {tr['pos_max_mm']:.4f} mm, attitude RMS {tr['att_rms_mrad']:.4f} mrad (over {window_label(m)})")
    print(f"vibration: eta1 RMS {vb['eta1_rms_mm']:.4f} mm, max {vb['eta1_max_mm']:.4f} mm; "
          f"grasp {gr['fg_mean_N']:.3f} +- {gr['fg_std_N']:.3f} N; torque TV {ef['tau_tv_Nm_per_s']:.1f} N m/s")
    if tm:
        print(f"timing: exec p50 {tm['exec_us_p50']:.1f} us, p99 {tm['exec_us_p99']:.1f} us, max {tm['exec_us_max']:.1f} us; "
              f"{latency_text(tm)}; slips {tm['cycle_slips']}, deadline misses {tm['deadline_misses']}")
    print(f"transport: sent {tp['sent']}, received {tp['received']}, rejected {tp['rejected']}, lost {tp['lost']}; "
          f"{m['ticks']} ticks at {m['realtime_factor']:.1f}x real time; log_digest {m['log_digest'][:16]}")
    if tp.get("kind") == "can":
        fw, act, inj = tp["firmware"], tp["actuators"], tp["injected"]
        print(f"CAN ({tp['profile']}): bus load max {tp['bus_load_max_pct']:.1f} %, mean {tp['bus_load_mean_pct']:.1f} %; "
              f"injected drop {inj['dropped']} corrupt {inj['corrupted']} delay {inj['delayed']} dup {inj['duplicated']}; "
              f"E2E rejected {sum(v for k, v in tp['e2e'].items() if k not in ('ok', 'stale'))}, wrong tick {tp['wrong_tick']}; "
              f"firmware held {fw['held_ticks']} safe {fw['safe_ticks']}, actuators held {act['held_ticks']} "
              f"safe {act['safe_ticks']}; can_digest {tp['can_digest'][:16]}")
        if inj.get("bus_off_events", 0) or inj.get("tx_errors", 0):
            print(f"CAN bus-off: {inj['tx_errors']} transmit errors, {inj['bus_off_events']} bus-off "
                  f"({inj['bus_off_ticks']} ticks), {inj['bus_off_recoveries']} recoveries, largest TEC {inj['tec_max']}")
        si = tp.get("sync_interval_us")
        if si and m.get("configuration", {}).get("clock") == "realtime":
            print(f"SYNC interval at the nodes: p0.1 {si['p001']:.0f} us, p50 {si['p50']:.0f} us, "
                  f"p99 {si['p99']:.0f} us, max {si['max']:.0f} us")
    from ..analysis.requirements import print_verdict
    print_verdict(m)
    print(f"run directory: {out}")


def default_out(controller: Optional[str], clock: str) -> Path:
    """A new directory runs/<UTC time to the ms>-<controller>-<clock>-<random> (created)."""
    from ..paths import REPO
    from ..runs.directory import unique_dir
    return unique_dir(REPO / "runs", f"{controller or 'paper'}-{clock}")


def run(args: argparse.Namespace) -> int:
    from ..dev.build import ensure_built
    from ..errors import ConfigError, FlexarmError
    from ..runs.config import check
    from ..runs.options import check_config, check_duration, check_out, resolve_config
    from ..runs.sil import check_programs, sil_run

    check_duration(args.duration)
    check_config(args.config)
    if args.peer_timeout is not None and not args.peer_timeout > 0:
        raise ConfigError("--peer-timeout must be positive")
    if args.run_id is not None and not 1 <= args.run_id <= MAX_RUN_ID:
        raise ConfigError(f"--run-id {args.run_id}: must be in 1..{MAX_RUN_ID}")
    if args.view and args.transport != "lcm":
        raise ConfigError("--view: over LCM only (the listener subscribes to the run's LCM channels)")
    if not 0 <= args.view_port <= 65535:
        raise ConfigError("--view-port must be in [0, 65535]")
    if args.out is not None:
        check_out(args.out)  # before the build and before any process: never a reused directory
    build = ensure_built("release")
    # Resolved and checked by both programs before the run directory exists (runs/config.py).
    rc = resolve_config(build, args, args.faults)
    check(rc, check_programs(build, args.clock, args.transport, args.controller, args.switching, args.avsc))
    out: Path = args.out or default_out(args.controller, args.clock)
    title = None if args.no_report else f"SIL over {args.transport.upper()} ({args.clock}): {{controller}}"
    m = sil_run(build, out, controller=args.controller, switching=args.switching, avsc=args.avsc, clock=args.clock,
                duration=args.duration, config=args.config, netns=args.netns, peer_timeout=args.peer_timeout,
                pin=not args.no_pin, inject_load=args.inject_load, transport=args.transport, report_title=title,
                run_config=rc, run_id=args.run_id, view_port=args.view_port if args.view else None)
    print_summary(m, out)
    from ..analysis.requirements import exit_code
    return exit_code(m)
