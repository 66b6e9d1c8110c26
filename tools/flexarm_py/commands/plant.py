"""`flexarm plant`: drive the SIL plant open loop from a command table (no controller).

Front end of the C++ driver build/release/plant_sil/flexarm_plant_open: checks the input
files, builds the release tree (a no-op when up to date), then runs the driver with the
same arguments. The driver's own stdout, stderr and exit code are passed through.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
from pathlib import Path

from ..errors import ConfigError, FlexarmError

_DRIVER = Path("plant_sil") / "flexarm_plant_open"

_COMMANDS_COLUMNS = "t,tau1,tau2,tau3,fm1,fm2,uj"
_STATE_COLUMNS = (
    "t,xb,yb,thb,th1,th2,th3,eta1,eta2,sj,"
    "xb_dot,yb_dot,thb_dot,th1_dot,th2_dot,th3_dot,eta1_dot,eta2_dot,sj_dot,"
    "xc,yc,thc,contact_force_N,energy_J,work_actuators_J,work_nonconservative_J,px,py,Lz")

_DESCRIPTION = """\
Integrate the plant (the [plant] truth of the configuration: 9 coordinates, RK4 with
[plant] substeps per tick) from its initial state under a table of held inputs, with no
controller in the loop, and write the state at every tick.

Builds build/release first (a no-op when it is up to date), then runs
build/release/plant_sil/flexarm_plant_open with the same arguments; its output and exit
code are passed through (exit 2 with a message on stderr for a bad input)."""

_EPILOG = f"""\
CMD.csv (input), comma-separated, no spaces inside cells:
  header   {_COMMANDS_COLUMNS}    (exactly this line)
  t        [s]   strictly increasing, the first row at t = 0
  tau1..3  [N m] joint torques on th1..th3
  fm1, fm2 [N]   modal forces on eta1, eta2 (actuators bonded on link 3)
  uj       [N]   gripper squeeze command (true force = [plant.gripper] actuator_gain * uj)
  Zero-order hold: over tick [t_k, t_k+1) the plant holds the last row with t <= t_k
  (t_k = k / rate_hz, compared to within 1e-9 of a tick). A row between two ticks therefore
  first acts from the next tick on; the last row holds until the end.
  Every row has 7 finite numbers; blank lines are ignored.

STATE.csv (output): one row per tick k = 0 .. round(T * rate_hz), t = k / rate_hz
  (1 kHz in the paper scenario: N + 1 rows for T = N ms), starting with the initial
  state at t = 0. Every value is printed with %.17g, so it parses back to the exact
  double. Row k is the state at t_k, before the command of tick k acts. Columns:
  t                          [s]
  xb, yb, thb                base pose [m, m, rad]
  th1, th2, th3              relative joint angles [rad]
  eta1, eta2                 modal coordinates of the flexible link 3 [m]
  sj                         hook distance from the palm [m]
  xb_dot .. sj_dot           the time derivatives of the 9 coordinates above, same order
  xc, yc, thc                payload pose [m, m, rad] (the paper start: 2.6, 4.0, 0.1)
  contact_force_N            hook-payload contact force [N] (>= 0)
  energy_J                   kinetic + elastic + contact-spring energy [J]
  work_actuators_J           work done by tau, fm and the gripper since t = 0 [J]
  work_nonconservative_J     work of disturbances, damping, contact damping since t = 0 [J]
  px, py, Lz                 linear momentum [kg m/s] and angular momentum about the
                             base centre [kg m^2/s]; conserved (all forces are internal)
  Header: {_STATE_COLUMNS}

Examples:
  printf 't,tau1,tau2,tau3,fm1,fm2,uj\\n0,0,0,0,0,0,0\\n' > zero.csv
  tools/flexarm plant --commands zero.csv --duration 10 --out free.csv --no-disturbances
"""


def register(subparsers: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    p = subparsers.add_parser(
        "plant", help="run the plant open loop from a command table, write the state per tick",
        description=_DESCRIPTION, epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--commands", type=Path, required=True, metavar="CMD.csv",
                   help="input table (format below)")
    p.add_argument("--duration", type=_duration, required=True, metavar="T",
                   help="simulated time [s], > 0")
    p.add_argument("--out", type=Path, required=True, metavar="STATE.csv",
                   help="state table to write (format below); parent directories are created")
    p.add_argument("--config", type=Path, metavar="FILE",
                   help="TOML configuration; [scenario] and [plant] are read and validated, unknown "
                        "keys and sections are errors (default: the paper scenario, "
                        "config/paper.toml)")
    p.add_argument("--no-disturbances", action="store_true",
                   help="switch off the disturbances d1, d2, d3 ([plant.disturbances] enabled)")
    p.set_defaults(func=run, needs_venv=False)


def _duration(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds")
    if not math.isfinite(value) or value <= 0.0:
        raise argparse.ArgumentTypeError(f"{text!r}: needs a positive number of seconds")
    return value


def _check_input(path: Path, what: str) -> None:
    if not path.exists():
        raise ConfigError(f"{path}: no such {what} file")
    if not path.is_file():
        raise ConfigError(f"{path}: {what} is not a regular file")


def run(args: argparse.Namespace) -> int:
    from ..dev.build import ensure_built

    _check_input(args.commands, "commands")
    if args.config is not None:
        _check_input(args.config, "configuration")
    if args.out.exists() and args.out.is_dir():
        raise ConfigError(f"{args.out}: is a directory (--out needs a file)")
    from ..out_path import check_writable_file
    check_writable_file(args.out)

    bdir = ensure_built("release")
    driver = bdir / _DRIVER
    if not os.access(driver, os.X_OK):
        raise FlexarmError(f"{driver}: not built (is the plant_sil target gone?)")

    args.out.parent.mkdir(parents=True, exist_ok=True)
    argv = [str(driver), "--commands", str(args.commands), "--duration", repr(args.duration),
            "--out", str(args.out)]
    if args.config is not None:
        argv += ["--config", str(args.config)]
    if args.no_disturbances:
        argv.append("--no-disturbances")
    rc = subprocess.run(argv).returncode
    return rc if rc >= 0 else 128 - rc  # killed by signal N: the shell's 128 + N
