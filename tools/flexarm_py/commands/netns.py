"""`flexarm netns`: a named network namespace for SIL runs that others can join
(`ip netns exec NAME lcm-spy`, `lcm-logger`, a python-can script), configured for
loopback multicast only, so that nothing leaves the machine."""

from __future__ import annotations

import argparse
import subprocess


def register(subparsers: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    p = subparsers.add_parser(
        "netns", help="create or delete a named network namespace for SIL runs (root)",
        description="up: `ip netns add NAME`, bring lo up with multicast and route 224.0.0.0/4 over it. "
                    "down: `ip netns del NAME`. Then `tools/flexarm run --netns NAME` runs inside it and "
                    "`ip netns exec NAME <tool>` sees the traffic.")
    p.add_argument("action", choices=["up", "down"])
    p.add_argument("name", help="namespace name")
    p.set_defaults(func=run, needs_venv=False)


def _ip(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["ip", *args], capture_output=True, text=True)


def run(args: argparse.Namespace) -> int:
    from ..errors import FlexarmError

    exists = args.name in _ip("netns", "list").stdout.split()
    if args.action == "down":
        if not exists:
            raise FlexarmError(f"network namespace {args.name!r} does not exist", 2)
        r = _ip("netns", "del", args.name)
        if r.returncode != 0:
            raise FlexarmError(f"ip netns del {args.name}: {r.stderr.strip()}")
        print(f"deleted network namespace {args.name}")
        return 0
    if not exists:
        r = _ip("netns", "add", args.name)
        if r.returncode != 0:
            raise FlexarmError(f"ip netns add {args.name}: {r.stderr.strip()} (needs root)")
    for cmd in (["link", "set", "lo", "up"], ["link", "set", "lo", "multicast", "on"],
                ["route", "replace", "224.0.0.0/4", "dev", "lo"]):
        r = _ip("-n", args.name, *cmd)
        if r.returncode != 0:
            raise FlexarmError(f"ip -n {args.name} {' '.join(cmd)}: {r.stderr.strip()}")
    print(f"network namespace {args.name} ready (loopback multicast only): "
          f"tools/flexarm run --netns {args.name}; ip netns exec {args.name} <tool>")
    return 0
