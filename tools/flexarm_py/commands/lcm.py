"""`flexarm lcm spy|logger`: LCM's own tools from the lcm wheel, with the paths set: the run's LCM
URL (network.LCM_URL), the real lcm-logger binary (the venv's console-script wrapper does not
forward signals), and for lcm-spy the project's Java types (build/release/flexarm_lcmtypes.jar,
built by the release tree where a JDK is installed) on its class path."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Optional

from ..supervisor.network import LCM_URL

_DESCRIPTION = """\
LCM's tools, from the lcm wheel in .venv, on the run's LCM URL ({url}; --url to change it):

  logger  lcm-logger: record every message into an LCM log (lcm-logger's FILE argument, default
          lcmlog-<date>.NN); Ctrl-C stops it with the log whole.
  spy     lcm-spy: a live table of the channels, their rates and decoded fields (a Java GUI: it
          needs a display and a JDK, Debian default-jdk-headless); the project's types jar is
          built first when it is missing.

The SIL runs in a network namespace: watch a run with `tools/flexarm netns up NAME`,
`tools/flexarm run --netns NAME` and `tools/flexarm lcm spy --netns NAME` (or logger).
Arguments after `--` go to the tool, e.g. `tools/flexarm lcm logger -- --help`."""


def register(subparsers: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    p = subparsers.add_parser("lcm", help="LCM's lcm-spy and lcm-logger with the project's paths set",
                              description=_DESCRIPTION.format(url=LCM_URL),
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="lcm_command", metavar="TOOL", required=True)
    for name, what in (("logger", "record the run's messages into an LCM log (lcm-logger)"),
                       ("spy", "watch the run's messages live, decoded with the project's types (lcm-spy)")):
        t = sub.add_parser(name, help=what, description=f"{what}; see `tools/flexarm lcm --help`. "
                           f"Arguments after `--` go to lcm-{name} (`tools/flexarm lcm {name} -- --help`).")
        t.add_argument("--netns", metavar="NAME",
                       help="run inside the named network namespace (`tools/flexarm netns up NAME`)")
        t.add_argument("--url", default=LCM_URL, help=f"LCM URL (LCM_DEFAULT_URL; default {LCM_URL})")
        t.add_argument("tool_args", nargs=argparse.REMAINDER, metavar="-- ARGS", help=f"arguments of lcm-{name}")
        t.set_defaults(func=run, needs_venv=True)


def _wheel_file(*parts: str) -> Path:
    """A file the lcm wheel installs into the venv's site-packages (bin/, share/java/)."""
    import sysconfig

    from ..errors import FlexarmError

    path = Path(sysconfig.get_paths()["platlib"], *parts)
    if not path.is_file():
        raise FlexarmError(f"{path}: not found (the lcm wheel of requirements.txt installs it)")
    return path


def types_jar() -> Path:
    """The project's Java LCM types, built into build/release when missing."""
    import shutil

    from ..dev.build import build_lock, ensure_built
    from ..errors import FlexarmError
    from ..proc import run as run_cmd

    if shutil.which("java") is None or shutil.which("javac") is None:
        raise FlexarmError("lcm spy needs a JDK (java and javac; Debian: apt-get install default-jdk-headless)")
    tree = ensure_built("release")
    jar = tree / "flexarm_lcmtypes.jar"
    if not jar.is_file():  # configured before the JDK was installed: CMake looks for it again
        with build_lock():
            run_cmd(["cmake", str(tree)])
            run_cmd(["cmake", "--build", str(tree), "--target", "flexarm_lcm_java"])
    if not jar.is_file():
        raise FlexarmError(f"{jar}: not built (CMake found no JDK of version 11 or later)")
    return jar


def command(tool: str, url: str, netns: Optional[str], tool_args: list[str]) -> tuple[list[str], dict[str, str]]:
    """The command line and environment of `flexarm lcm TOOL`."""
    from ..errors import FlexarmError
    from ..exit_codes import BAD_CONFIGURATION

    env = {**os.environ, "LCM_DEFAULT_URL": url}
    if tool == "spy":
        env["CLASSPATH"] = os.pathsep.join(p for p in (str(types_jar()), os.environ.get("CLASSPATH", "")) if p)
    argv = [str(_wheel_file("bin", f"lcm-{tool}")), *tool_args]
    if netns:
        if not (Path("/run/netns") / netns).exists():
            raise FlexarmError(f"network namespace {netns!r} does not exist (tools/flexarm netns up {netns})",
                               BAD_CONFIGURATION)
        argv = ["ip", "netns", "exec", netns, *argv]
    return argv, env


def run(args: argparse.Namespace) -> int:
    from ..errors import FlexarmError

    tool_args = args.tool_args[1:] if args.tool_args[:1] == ["--"] else args.tool_args
    argv, env = command(args.lcm_command, args.url, args.netns, tool_args)
    sys.stdout.flush()
    sys.stderr.flush()
    try:
        os.execvpe(argv[0], argv, env)  # the tool gets the terminal's signals itself
    except OSError as e:
        raise FlexarmError(f"cannot run {argv[0]}: {e.strerror or e}") from e
