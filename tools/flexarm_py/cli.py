"""Argument parsing and dispatch of tools/flexarm.

Subcommands register themselves: every module `flexarm_py/commands/<name>.py` is imported
(sorted by name) and its `register(subparsers)` is called. A module therefore looks like

    def register(subparsers: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
        p = subparsers.add_parser("name", help="one line", description="more")
        p.add_argument(...)
        p.set_defaults(func=run, needs_venv=True)   # needs_venv: see below

    def run(args: argparse.Namespace) -> int:       # the exit code
        import numpy as np                          # third-party imports only in here
        ...

Module top levels must import the standard library only: they are all imported to build
`--help`, with whatever python3 started tools/flexarm. With `needs_venv=True` the command
is re-executed inside <repo>/.venv (bootstrapped if missing) before `func` runs.

`--verbose` (before or after COMMAND, or FLEXARM_VERBOSE=1) shows the build's output and the
command lines run (proc.py). An OSError no command caught ends in one line naming the path,
exit code IO, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from typing import Optional, Sequence

from . import commands
from .dev.bootstrap import reexec_in_venv
from .errors import FlexarmError, os_error_text
from .paths import REPO
from .version import version
from .proc import set_verbose

_VERBOSE_HELP = "show the build's output and the commands run (also FLEXARM_VERBOSE=1)"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="flexarm",
        description=f"flexarm project tool (repository {REPO}).",
        epilog="Run `flexarm COMMAND --help` for the options of a command.")
    parser.add_argument("--version", action="version", version=f"flexarm {version()}")
    parser.add_argument("--verbose", action="store_true", help=_VERBOSE_HELP)
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        module.register(subparsers)
    for sub in subparsers.choices.values():  # also after COMMAND; SUPPRESS: unset keeps the global one
        sub.add_argument("--verbose", action="store_true", default=argparse.SUPPRESS, help=_VERBOSE_HELP)
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    if args.verbose:
        set_verbose()  # in the environment: the re-exec and our child processes see it
    try:
        if getattr(args, "needs_venv", False):
            reexec_in_venv()  # returns only when already running in the venv
        rc: int = args.func(args)
        return rc
    except FlexarmError as e:
        print(f"flexarm: error: {e}", file=sys.stderr)
        return e.exit_code
    except OSError as e:  # the last resort: every command names its own paths where it can
        from .exit_codes import IO
        print(f"flexarm: error: {os_error_text(e)}", file=sys.stderr)
        return IO
    except KeyboardInterrupt:
        from .exit_codes import INTERRUPTED
        print("flexarm: interrupted", file=sys.stderr)
        return INTERRUPTED

