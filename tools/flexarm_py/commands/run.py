"""`flexarm run`: the SIL over LCM or over the arm's virtual CAN bus. Plant and firmware as
separate processes in a private network namespace (or a user's, with --netns), lockstep or
real time; then metrics.json, plots and report.md from the run's LCM log (and, over CAN,
can.blf: the bus as the plant saw it).

The run directory is this run's alone (flexarm_py/runs/directory.py): a unique default name, a
non-empty --out refused, results written atomically, status.json saying how the run ended.
The exit code is the one of the process that ended the run (flexarm_py/exit_codes.py)."""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional

from ..runs.options import add_config, add_duration, add_law_options, add_out, add_overrides
from ..supervisor.network import PEER_TIMEOUT_S

if TYPE_CHECKING:
    from ..runs.config import RunConfig

DEFAULT_DURATION_S = 20.0
MAX_RUN_ID = 0x7FFF_FFFF_FFFF_FFFF  # an int64 of the LCM messages, > 0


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
    p.add_argument("--faults", type=Path, metavar="FILE",
                   help="a TOML file of [faults] (message faults, [[faults.sensor]], [[faults.process]], "
                        "[[faults.flood]]) and/or [safety], added to the configuration for this run "
                        "(docs/sil.md, \"Safety\"); the run directory keeps the whole as config.toml")
    add_overrides(p)
    add_out(p, "run directory, new or empty (default runs/<UTC time>-<controller>-<clock>-<random>)", required=False)
    p.add_argument("--netns", help="run inside this existing network namespace (see `flexarm netns`)")
    p.add_argument("--peer-timeout", type=float, help="seconds without the peer before giving up (default 2)")
    p.add_argument("--no-report", action="store_true", help="skip plots and report.md")
    p.add_argument("--inject-load", metavar="US:EVERY",
                   help="overload test: the firmware busy-waits US microseconds in every EVERY-th cycle")
    p.add_argument("--no-pin", action="store_true",
                   help="do not pin plant and firmware to separate CPUs (pinned by default on >= 2 CPUs)")
    p.add_argument("--run-id", type=int, metavar="ID",
                   help=f"the run's identity (1..{MAX_RUN_ID}; default random): every message carries it, and "
                        "messages of another run are ignored; a fixed one makes a lockstep run's log "
                        "byte for byte reproducible (tests/fuzz/make_corpus.py)")
    p.set_defaults(func=run, needs_venv=True)


def netns_prefix(netns: Optional[str]) -> list[str]:
    """Command prefix that runs inside a private namespace, or the user's named one."""
    from ..errors import ConfigError, FlexarmError

    if netns:
        names = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout.split()
        if netns not in names:
            raise ConfigError(f"network namespace {netns!r} does not exist (create it: tools/flexarm netns up {netns})")
        return ["ip", "netns", "exec", netns]
    if shutil.which("unshare") is None:
        raise FlexarmError("`unshare` (util-linux) is needed to create a private network namespace")
    # As root a plain network namespace; otherwise a user namespace maps us to root in it.
    return ["unshare", "-n"] if os.geteuid() == 0 else ["unshare", "-rn"]


def sil_run(build: Path, out: Path, *, controller: Optional[str], switching: Optional[str], avsc: Optional[str],
            clock: str, duration: float, config: Optional[Path], netns: Optional[str],
            peer_timeout: Optional[float], quiet: bool = False, pin: bool = True,
            inject_load: Optional[str] = None, transport: str = "lcm",
            report_title: Optional[str] = None, run_config: Optional["RunConfig"] = None,
            run_id: Optional[int] = None) -> dict[str, Any]:
    """Runs one SIL into out (new or empty) and returns its metrics (also written to
    out/metrics.json; with report_title, where "{controller}" is replaced by the run's law, also
    report.md and plots/). out/status.json follows
    the run from start to end, whatever ends it. run_config: the resolved configuration
    (flexarm_py/runs/config.py; default: `config` alone), checked before out is created. run_id:
    the run's identity (default: random)."""
    from ..runs.config import check, materialize, resolve
    from ..runs.directory import RunStatus

    rc = run_config or resolve(build, config)
    check(rc, check_programs(build, clock, transport, controller, switching, avsc))
    out.mkdir(parents=True, exist_ok=True)
    materialize(rc, out)
    with RunStatus(out) as status:
        m = _sil_run(build, out, status, controller=controller, switching=switching, avsc=avsc, clock=clock,
                     duration=duration, cfg=rc, netns=netns, peer_timeout=peer_timeout, quiet=quiet,
                     pin=pin, inject_load=inject_load, transport=transport, run_id=run_id)
        if report_title is not None:
            from ..logs.lcmlog import read_log
            from ..report import write_run_report
            write_run_report(out, read_log(out / m["configuration"]["log"], build), m,
                             title=report_title.format(controller=m["configuration"]["controller"]))
        return status.judge(m)


def check_programs(build: Path, clock: str, transport: str, controller: Optional[str], switching: Optional[str],
                   avsc: Optional[str]) -> list[tuple[list[str], bool]]:
    """The plant's and the firmware's command lines for run_config.check (which adds --check-config)."""
    from ..runs.options import law_argv

    common = ["--clock", clock, "--transport", transport]
    return [([str(build / "plant_sil" / "flexarm_plant_sil"), *common], False),
            ([str(build / "firmware" / "flexarm_firmware"), *common, *law_argv(controller, switching, avsc)], True)]


def _sil_run(build: Path, out: Path, status: Any, *, controller: Optional[str], switching: Optional[str],
             avsc: Optional[str], clock: str, duration: float, cfg: "RunConfig", netns: Optional[str],
             peer_timeout: Optional[float], quiet: bool, pin: bool, inject_load: Optional[str],
             transport: str, run_id: Optional[int] = None) -> dict[str, Any]:
    from .. import exit_codes
    from ..errors import ConfigError, FlexarmError
    from ..logs.lcmlog import read_log
    from ..analysis.metrics import compute_metrics, timing_metrics
    from ..paths import REPO
    from ..proc import log
    from ..runs.provenance import git_commit, law_configuration, role_of
    from ..runs.directory import write_atomic, write_json_atomic
    from ..runs.options import law_argv

    commit = git_commit()
    # The run's identity: messages of any other run (or sender) are counted and ignored.
    if run_id is None:
        run_id = int.from_bytes(os.urandom(8), "big") & MAX_RUN_ID or 1
    common = ["--clock", clock, "--transport", transport, "--git-commit", commit, "--run-id", str(run_id),
              *cfg.config_argv()]
    config = cfg.path
    if peer_timeout:
        common += ["--peer-timeout", repr(peer_timeout)]
    plant = [str(build / "plant_sil" / "flexarm_plant_sil"), *common, "--duration", repr(duration),
             "--log", str(out / "run.lcmlog"), "--stats", str(out / "plant_stats.json")]
    if quiet:
        plant.append("--quiet")
    firmware = [str(build / "firmware" / "flexarm_firmware"), *common, "--stats", str(out / "firmware_stats.json")]
    firmware += law_argv(controller, switching, avsc) + cfg.gain_argv()
    if inject_load:
        firmware += ["--inject-load", inject_load]
    if pin and (os.cpu_count() or 1) >= 2:  # plant on CPU 0, firmware on CPU 1
        plant += ["--cpu", "0"]
        firmware += ["--cpu", "1"]
    wall_limit = 60.0 + (3.0 if clock == "lockstep" else 1.5) * duration
    spec = out / "sil_spec.json"
    faults, config_timeout = process_faults_of(config)
    write_json_atomic(spec, {"plant": plant, "firmware": firmware, "wall_limit_s": wall_limit,
                             "process_faults": faults, "peer_timeout_s": peer_timeout or config_timeout,
                             "floods": floods_of_config(config, out),
                             "progress": None if quiet else {"label": "run", "duration_s": duration}})
    result = out / "supervisor.json"
    from ..supervisor.supervise import RESULT_RESERVE
    write_atomic(result, "{}".ljust(RESULT_RESERVE - 1) + "\n")  # reserves the blocks of the outcome
    cmd = [*netns_prefix(netns), sys.executable, "-m", "flexarm_py.supervisor.supervise", "--spec", str(spec), "--result", str(result)]
    if not netns:
        cmd.append("--setup-netns")
    env = {**os.environ, "PYTHONPATH": str(REPO / "tools")}
    log(f"SIL {clock}: plant + firmware ({controller or 'config'}) over {transport.upper()} for {duration:g} s -> {out}")
    rc = _run_forwarding_signals(cmd, env)
    outcome = json.loads(result.read_text()) if result.is_file() else {}
    status.set_exit_codes(outcome.get("exit_codes", {}))
    if faults:
        status.set_process_faults(outcome.get("process_faults", []))
    if rc != 0:
        why = outcome.get("reason", f"the supervisor exited with code {rc}")
        code = rc if rc in exit_codes.CODES.values() else exit_codes.TOOL_ERROR
        raise FlexarmError(f"SIL run failed: {why}; the log so far is in {out / 'run.lcmlog'}", code)
    # A restarted plant ran the scenario again from tick 0 into its own log (sil.restart_log):
    # the metrics are of the run that completed, the last plant's.
    logs = [str(f["log"]) for f in outcome.get("process_faults", []) if f.get("kind") == "restart" and "log" in f]
    runlog = read_log(out / (logs[-1] if logs else "run.lcmlog"), build)
    metrics = compute_metrics(runlog)
    from ..runs.stats import load_stats
    fw_stats, pl_stats = load_stats(out / "firmware_stats.json"), load_stats(out / "plant_stats.json")
    metrics.update(timing_metrics(runlog, fw_stats, pl_stats))
    metrics["realtime_factor"] = pl_stats["realtime_factor"]
    from ..supervisor.flood import add_flood_records
    add_flood_records(metrics, out)
    from ..analysis.requirements import apply as apply_requirements
    apply_requirements(metrics, cfg.requirements(), runlog)
    role = role_of(runlog, "firmware")
    metrics["configuration"] = {"mode": "sil", "transport": transport, "clock": clock,
                                **law_configuration(runlog, role, duration, config, commit), **cfg.info(),
                                "netns": netns or "private", "run_id": run_id,
                                "log": logs[-1] if logs else "run.lcmlog"}
    if transport == "can":
        from ..can.export import export_can_log, summary_line
        metrics["configuration"]["can_profile"] = role.get("profile", "")
        exported = export_can_log(out / "run.lcmlog", out / "can.blf", build)
        if not quiet:
            log(summary_line(exported))
    write_json_atomic(out / "metrics.json", metrics)
    return metrics


def process_faults_of(config: Optional[Path]) -> tuple[list[dict[str, Any]], float]:
    """The configuration's [[faults.process]] entries and its [transport] peer_timeout_s, for the
    supervisor (the processes validate both: a bad entry stops them before the run)."""
    import tomllib

    if config is None:
        return [], PEER_TIMEOUT_S
    try:
        doc = tomllib.loads(config.read_text())
    except (OSError, tomllib.TOMLDecodeError):
        return [], PEER_TIMEOUT_S  # the processes report it, naming the file
    entries = doc.get("faults", {}).get("process", [])
    faults = [{k: e[k] for k in ("target", "kind", "at_s", "duration_s") if k in e}
              for e in entries if isinstance(e, dict)] if isinstance(entries, list) else []
    timeout = doc.get("transport", {}).get("peer_timeout_s", PEER_TIMEOUT_S)
    return faults, float(timeout) if isinstance(timeout, (int, float)) else PEER_TIMEOUT_S


def floods_of_config(config: Optional[Path], out: Path) -> list[dict[str, Any]]:
    """The configuration's [[faults.flood]] entries for the supervisor's flooders (supervisor/flood.py)."""
    import tomllib

    from ..supervisor.flood import floods_of

    if config is None:
        return []
    try:
        return floods_of(tomllib.loads(config.read_text()), out)
    except (OSError, tomllib.TOMLDecodeError):
        return []  # the processes report it, naming the file


def _run_forwarding_signals(cmd: list[str], env: dict[str, str]) -> int:
    """Runs the supervisor; SIGTERM or SIGINT to us is passed on, so it stops its children."""
    import signal
    import threading

    proc = subprocess.Popen(cmd, env=env)

    def forward(signum: int, frame: object) -> None:
        proc.send_signal(signal.SIGTERM)

    # Only the main thread may take signals (a campaign's Dask worker runs this in a thread:
    # its worker process stops the children by itself).
    main = threading.current_thread() is threading.main_thread()
    old = {s: signal.signal(s, forward) for s in (signal.SIGTERM, signal.SIGINT)} if main else {}
    try:
        while True:
            try:
                return proc.wait()
            except InterruptedError:
                continue
    finally:
        for s, h in old.items():
            signal.signal(s, h)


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

    check_duration(args.duration)
    check_config(args.config)
    if args.peer_timeout is not None and not args.peer_timeout > 0:
        raise ConfigError("--peer-timeout must be positive")
    if args.run_id is not None and not 1 <= args.run_id <= MAX_RUN_ID:
        raise ConfigError(f"--run-id {args.run_id}: must be in 1..{MAX_RUN_ID}")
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
                run_config=rc, run_id=args.run_id)
    print_summary(m, out)
    from ..analysis.requirements import exit_code
    return exit_code(m)
