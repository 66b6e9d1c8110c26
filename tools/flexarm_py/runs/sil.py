"""The SIL run engine: plant and firmware as separate processes under the supervisor
(supervisor/supervise.py), in a private network namespace or a user's, lockstep or real time;
then metrics.json from the run's LCM log and the processes' stats files. `flexarm run`
(commands/run.py) and campaigns (campaign/runner.py) call it.

Top level: standard library only (the front door imports every command module for --help)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional, Sequence

from ..supervisor.network import PEER_TIMEOUT_S

if TYPE_CHECKING:
    from .config import RunConfig

MAX_RUN_ID = 0x7FFF_FFFF_FFFF_FFFF  # an int64 of the LCM messages, > 0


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
            run_id: Optional[int] = None, firmware_args: Sequence[str] = (),
            label: str = "run", view_port: Optional[int] = None) -> dict[str, Any]:
    """Runs one SIL into out (new or empty) and returns its metrics (also written to
    out/metrics.json; with report_title, where "{controller}" is replaced by the run's law, also
    report.md and plots/). out/status.json follows
    the run from start to end, whatever ends it. run_config: the resolved configuration
    (flexarm_py/runs/config.py; default: `config` alone), checked before out is created. run_id:
    the run's identity (default: random). firmware_args: more options of flexarm_firmware (e.g.
    `pil run`'s --cycle-image), checked with the configuration. label: the progress line's.
    view_port: stream the run live to Foxglove on that port (view/live.py; LCM only)."""
    from .config import check, materialize, resolve
    from .directory import RunStatus

    rc = run_config or resolve(build, config)
    check(rc, check_programs(build, clock, transport, controller, switching, avsc, firmware_args))
    out.mkdir(parents=True, exist_ok=True)
    materialize(rc, out)
    with RunStatus(out) as status:
        m = _sil_run(build, out, status, controller=controller, switching=switching, avsc=avsc, clock=clock,
                     duration=duration, cfg=rc, netns=netns, peer_timeout=peer_timeout, quiet=quiet,
                     pin=pin, inject_load=inject_load, transport=transport, run_id=run_id,
                     firmware_args=firmware_args, label=label, view_port=view_port)
        if report_title is not None:
            from ..logs.lcmlog import read_log
            from ..report import write_run_report
            write_run_report(out, read_log(out / m["configuration"]["log"], build), m,
                             title=report_title.format(controller=m["configuration"]["controller"]))
        return status.judge(m)


def check_programs(build: Path, clock: str, transport: str, controller: Optional[str], switching: Optional[str],
                   avsc: Optional[str], firmware_args: Sequence[str] = ()) -> list[tuple[list[str], bool]]:
    """The plant's and the firmware's command lines for run_config.check (which adds --check-config)."""
    from .options import law_argv

    common = ["--clock", clock, "--transport", transport]
    return [([str(build / "plant_sil" / "flexarm_plant_sil"), *common], False),
            ([str(build / "firmware" / "flexarm_firmware"), *common, *law_argv(controller, switching, avsc),
              *firmware_args], True)]


def _sil_run(build: Path, out: Path, status: Any, *, controller: Optional[str], switching: Optional[str],
             avsc: Optional[str], clock: str, duration: float, cfg: "RunConfig", netns: Optional[str],
             peer_timeout: Optional[float], quiet: bool, pin: bool, inject_load: Optional[str],
             transport: str, run_id: Optional[int] = None, firmware_args: Sequence[str] = (),
             label: str = "run", view_port: Optional[int] = None) -> dict[str, Any]:
    from .. import exit_codes
    from ..errors import ConfigError, FlexarmError
    from ..logs.lcmlog import read_log
    from ..analysis.metrics import compute_metrics, timing_metrics
    from ..paths import REPO
    from ..proc import log
    from .provenance import git_commit, law_configuration, role_of
    from ..out_path import write_atomic, write_json_atomic
    from .options import law_argv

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
    firmware += law_argv(controller, switching, avsc) + cfg.gain_argv() + list(firmware_args)
    if inject_load:
        firmware += ["--inject-load", inject_load]
    if pin and (os.cpu_count() or 1) >= 2:  # plant on CPU 0, firmware on CPU 1
        plant += ["--cpu", "0"]
        firmware += ["--cpu", "1"]
    wall_limit = 60.0 + (3.0 if clock == "lockstep" else 1.5) * duration
    spec = out / "sil_spec.json"
    faults, config_timeout = process_faults_of(config)
    view = _live_view(cfg, view_port, duration) if view_port is not None else None
    view_fd = view.start() if view is not None else -1
    listeners = [] if view is None else [{"argv": view.listener_argv(_lcm_url(cfg), view_fd, build / "lcm_gen" / "python"),
                                          "fd": view_fd}]
    write_json_atomic(spec, {"plant": plant, "firmware": firmware, "wall_limit_s": wall_limit,
                             "process_faults": faults, "peer_timeout_s": peer_timeout or config_timeout,
                             "floods": floods_of_config(config, out), "listeners": listeners,
                             "progress": None if quiet else {"label": label, "duration_s": duration}})
    result = out / "supervisor.json"
    from ..supervisor.supervise import RESULT_RESERVE
    write_atomic(result, "{}".ljust(RESULT_RESERVE - 1) + "\n")  # reserves the blocks of the outcome
    cmd = [*netns_prefix(netns), sys.executable, "-m", "flexarm_py.supervisor.supervise", "--spec", str(spec), "--result", str(result)]
    if not netns:
        cmd.append("--setup-netns")
    env = {**os.environ, "PYTHONPATH": str(REPO / "tools")}
    log(f"SIL {clock}: plant + firmware ({controller or 'config'}) over {transport.upper()} for {duration:g} s -> {out}")
    try:
        rc = _run_forwarding_signals(cmd, env, (view_fd,) if view is not None else ())
    finally:
        if view is not None:
            os.close(view_fd)  # the listener's copy is the last: its exit ends the reader
            _record_view(out, view.stop())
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
    from ..logs.stats import load_stats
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


def _lcm_url(cfg: "RunConfig") -> str:
    from ..supervisor.network import LCM_URL
    url = cfg.doc.get("transport", {}).get("lcm_url", LCM_URL)
    return str(url)


def _live_view(cfg: "RunConfig", port: int, duration: float) -> Any:
    """The run's live view (view/live.py): its arm's dimensions, rate and desired path from the
    configuration the programs read."""
    import numpy as np

    from ..analysis.arm_geometry import ArmDimensions
    from ..analysis.maneuver import desired, scenario_of
    from ..view.live import LiveView
    from .config import config_text

    text = config_text(cfg)
    scenario = scenario_of(text)
    rate = float(scenario.get("rate_hz", 1000.0))
    t = np.arange(0.0, duration, 0.1)
    return LiveView("127.0.0.1", port, ArmDimensions.of_config(text), rate, desired(scenario, t)[:, :2])


def _record_view(out: Path, stats: Any) -> None:
    """out/view.json: what the live view served (frames, the listener's counts, the modes seen)."""
    from dataclasses import asdict

    from ..out_path import write_json_atomic
    write_json_atomic(out / "view.json", {k: v for k, v in asdict(stats).items() if k != "first_frame_wall_s"})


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
    """The configuration's [[faults.flood]] entries for the supervisor's flooders (supervisor/flood.py),
    each with the SYNC id from the DBC (a common frame: the same in both profiles)."""
    import tomllib

    from ..can import dbc
    from ..supervisor.flood import floods_of

    if config is None:
        return []
    try:
        floods = floods_of(tomllib.loads(config.read_text()), out)
    except (OSError, tomllib.TOMLDecodeError):
        return []  # the processes report it, naming the file
    if any(f["channel"] == "can" for f in floods):
        sync_id = int(dbc.load("fd").get_message_by_name("SYNC").frame_id)
        floods = [{**f, "can_sync_id": sync_id} if f["channel"] == "can" else f for f in floods]
    return floods


def _run_forwarding_signals(cmd: list[str], env: dict[str, str], pass_fds: tuple[int, ...] = ()) -> int:
    """Runs the supervisor; SIGTERM or SIGINT to us is passed on, so it stops its children."""
    import signal
    import threading

    proc = subprocess.Popen(cmd, env=env, pass_fds=pass_fds)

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
