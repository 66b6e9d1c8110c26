"""Supervisor of one SIL run: starts the plant and the firmware in the current network
namespace, shows the plant's progress, and stops everything cleanly. If either process
dies, the other is stopped (SIGTERM, then SIGKILL after 2 s) and the run fails within
seconds; the log written so far stays readable (the plant flushes it every 100 ticks).

Run inside a private network namespace by `flexarm run` (`unshare -n`), or inside a
user's namespace with `ip netns exec NAME`. Standard library only.
"""

from __future__ import annotations

import argparse
import json
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Optional

POLL_S = 0.05
GRACE_S = 2.0


def setup_loopback_multicast() -> None:
    """Inside a fresh namespace: bring lo up and route multicast over it (docs/sil.md)."""
    for cmd in (["ip", "link", "set", "lo", "up"], ["ip", "link", "set", "lo", "multicast", "on"],
                ["ip", "route", "replace", "224.0.0.0/4", "dev", "lo"]):
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            sys.exit(f"flexarm run: error: {' '.join(cmd)} failed: {r.stderr.strip()}")


def stop(p: subprocess.Popen[bytes]) -> None:
    if p.poll() is None:
        p.send_signal(signal.SIGTERM)
        try:
            p.wait(GRACE_S)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


class Terminated(Exception):
    pass


def _on_sigterm(signum: int, frame: object) -> None:
    raise Terminated()


def supervise(plant_cmd: list[str], firmware_cmd: list[str], wall_limit_s: float) -> int:
    signal.signal(signal.SIGTERM, _on_sigterm)  # a CI timeout or `kill` still stops the children
    plant = subprocess.Popen(plant_cmd)
    firmware = subprocess.Popen(firmware_cmd)
    procs = {"plant": plant, "firmware": firmware}
    t0 = time.monotonic()
    rc = 0
    try:
        while True:
            codes = {name: p.poll() for name, p in procs.items()}
            failed = [n for n, c in codes.items() if c not in (None, 0)]
            if failed:
                name = failed[0]
                print(f"flexarm run: error: the {name} exited with code {codes[name]}; stopping the run",
                      file=sys.stderr)
                rc = 1
                break
            if codes["plant"] == 0:
                try:  # the firmware stops on the plant's STOP message
                    firmware.wait(3.0)
                except subprocess.TimeoutExpired:
                    print("flexarm run: error: the firmware did not stop after the plant finished", file=sys.stderr)
                    rc = 1
                else:
                    rc = 0 if firmware.returncode == 0 else 1
                break
            if time.monotonic() - t0 > wall_limit_s:
                print(f"flexarm run: error: run exceeded {wall_limit_s:.0f} s of wall time", file=sys.stderr)
                rc = 1
                break
            time.sleep(POLL_S)
    except KeyboardInterrupt:
        rc = 130
    except Terminated:
        print("flexarm run: terminated; stopping plant and firmware", file=sys.stderr)
        rc = 143
    finally:
        for p in procs.values():
            stop(p)
    return rc


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(description="internal: supervise one SIL run (see `flexarm run`)")
    ap.add_argument("--spec", type=Path, required=True, help="JSON with plant, firmware argv and wall limit")
    ap.add_argument("--setup-netns", action="store_true", help="configure lo for multicast first")
    args = ap.parse_args(argv)
    spec = json.loads(args.spec.read_text())
    if args.setup_netns:
        setup_loopback_multicast()
    return supervise(spec["plant"], spec["firmware"], float(spec["wall_limit_s"]))


if __name__ == "__main__":
    sys.exit(main())
