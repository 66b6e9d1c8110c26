"""`flexarm replay`: re-run a recorded run's sensor samples through the controller step and
check that it reproduces the recorded commands bit for bit.

Front end of the C++ binary build/release/firmware/flexarm_replay: finds the log (LOG itself,
or the run.lcmlog / sim.lcmlog inside a run directory) and checks it exists, builds the release tree (a no-op when it is up to date), then runs the binary; its output
and exit code are passed through.
"""

from __future__ import annotations

import argparse
import os
import subprocess
from pathlib import Path

from ..errors import FlexarmError

_BINARY = Path("firmware") / "flexarm_replay"
_RUN_LOGS = ("run.lcmlog", "sim.lcmlog")  # what `flexarm run` and `flexarm sim` write into their directory

_DESCRIPTION = """\
Feed the sensor samples (FLEXARM_SAMPLE) of a recorded run into the firmware's controller
step and check that it reproduces the recorded commands (FLEXARM_COMMAND) bit for bit: the
re-encoded actuator_cmd_t of every tick is compared byte for byte with the logged payload.

LOG is an LCM event log: DIR/sim.lcmlog of `flexarm sim` or DIR/run.lcmlog of `flexarm run`
(lockstep or real time), or DIR itself (the run directory `flexarm run` prints), whose
run.lcmlog or sim.lcmlog is replayed. The controller configuration is the one the run used: the
config_toml of the firmware's (or the sim's) FLEXARM_RUN_INFO, with the controller=,
switching= and avsc= of its role applied on top. The AVSC gain compiled into this build
must be the run's (else: rebuild with -DFLEXARM_GAINS_CONFIG=<the run's configuration>).

Samples and commands are paired by tick (the firmware answers each sample it processes
with one command of the same tick). A real-time firmware skips some samples: those have no
command and are not replayed. Replay starts from a fresh controller state, in log order.
A log whose last event is truncated (a killed run) is replayed up to that event, with a note.

Exit status: 0 every command reproduced ("replay: N commands reproduced bit for bit (ticks
A..B)"); 1 a command differs (the first differing tick and its fields, recorded and replayed
values with 17 significant digits); 2 the log is missing (also: a directory holding neither
log, or both), unreadable or malformed, has no run info or no samples, or its configuration /
gain cannot be reproduced by this build; 3 the build of build/release failed."""

_EPILOG = """\
--json OUT writes {"commands": N, "identical": bool, "first_mismatch_tick": int or null,
"fields": {"tau_Nm[1]": {"recorded": x, "replayed": y}, ...}} (the fields of the first
differing command; {} when identical), plus counters: mismatching_commands, first_tick,
last_tick, samples, samples_skipped, recorded_commands, unverified_commands, truncated, ...

Examples:
  tools/flexarm sim --duration 3 --out runs/sim3 && tools/flexarm replay runs/sim3/sim.lcmlog
  tools/flexarm replay runs/<time>-paper-lockstep/run.lcmlog --json replay.json
  tools/flexarm replay runs/<time>-paper-lockstep
"""


def register(subparsers: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    p = subparsers.add_parser(
        "replay", help="replay a run's samples through the controller, check its commands bit for bit",
        description=_DESCRIPTION, epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("log", type=Path, metavar="LOG",
                   help="LCM event log of a run (sim.lcmlog or run.lcmlog), or the run's directory")
    p.add_argument("--json", type=Path, metavar="OUT", help="also write the result as JSON to OUT")
    p.set_defaults(func=run, needs_venv=False)


def log_of(path: Path) -> Path:
    """LOG itself, or the one run log inside a run directory (FlexarmError, exit 2, otherwise)."""
    if not path.exists():
        raise FlexarmError(f"{path}: no such log file or run directory", 2)
    if path.is_dir():
        found = [path / name for name in _RUN_LOGS if (path / name).is_file()]
        if not found:
            raise FlexarmError(f"{path}: not a regular file, nor a run directory: it holds no "
                               f"{' and no '.join(_RUN_LOGS)} (the logs `flexarm run` and `flexarm sim` write)", 2)
        if len(found) > 1:
            raise FlexarmError(f"{path}: holds both {' and '.join(_RUN_LOGS)}; name the log to replay", 2)
        return found[0]
    if not path.is_file():
        raise FlexarmError(f"{path}: not a regular file (LOG is an LCM event log file or a run directory)", 2)
    return path


def run(args: argparse.Namespace) -> int:
    from ..dev.build import ensure_built

    log = log_of(args.log)
    if args.json is not None and args.json.is_dir():
        raise FlexarmError(f"--json {args.json}: is a directory (needs a file)", 2)
    if args.json is not None:
        from ..out_path import check_writable_file
        check_writable_file(args.json, "--json")

    try:
        bdir = ensure_built("release")
    except FlexarmError as e:
        raise FlexarmError(str(e), 3)  # not 1 (a mismatch) nor 2
    binary = bdir / _BINARY
    if not os.access(binary, os.X_OK):
        raise FlexarmError(f"{binary}: not built (is the flexarm_replay target gone?)", 3)

    argv = [str(binary), str(log)]
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        argv += ["--json", str(args.json)]
    rc = subprocess.run(argv).returncode
    return rc if rc >= 0 else 128 - rc  # killed by signal N: the shell's 128 + N
