"""Argument parsing and dispatch of tools/flexarm.

Subcommands register themselves: every module `flexarm_py/cmd_<name>.py` is imported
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
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from typing import Optional, Sequence

from . import __name__ as _package
from .bootstrap import reexec_in_venv
from .errors import FlexarmError
from .paths import REPO
from .version import version

_CMD_PREFIX = "cmd_"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="flexarm",
        description=f"flexarm project tool (repository {REPO}).",
        epilog="Run `flexarm COMMAND --help` for the options of a command.")
    parser.add_argument("--version", action="version", version=f"flexarm {version()}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    pkg_path = [str(p) for p in sys.modules[_package].__path__]
    for info in sorted(pkgutil.iter_modules(pkg_path), key=lambda m: m.name):
        if info.name.startswith(_CMD_PREFIX):
            module = importlib.import_module(f"{_package}.{info.name}")
            module.register(subparsers)
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    try:
        if getattr(args, "needs_venv", False):
            reexec_in_venv()  # returns only when already running in the venv
        rc: int = args.func(args)
        return rc
    except FlexarmError as e:
        print(f"flexarm: error: {e}", file=sys.stderr)
        return e.exit_code
    except KeyboardInterrupt:
        from .exit_codes import INTERRUPTED
        print("flexarm: interrupted", file=sys.stderr)
        return INTERRUPTED
