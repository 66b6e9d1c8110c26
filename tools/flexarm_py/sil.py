"""Supervisor of one SIL run: starts the plant and the firmware in the current network
namespace, shows the plant's progress, and stops everything cleanly. If either process
dies, the other is stopped (SIGTERM, then SIGKILL after 2 s) and the run fails within
seconds; the log written so far stays readable (the plant flushes it every 100 ticks).

Exit code (flexarm_py/exit_codes.py): 0 when both processes completed; the code of the
process that failed first (3 peer lost, 5 plant diverged, ...); 6 when the supervisor itself
was interrupted (SIGINT, SIGTERM: the children get SIGTERM and write their files); 1 on a
wall-time overrun or a child killed by a signal. With `--result FILE` it also writes both
processes' exit codes and the reason there (JSON), for the run's status.json.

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

from . import exit_codes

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


_signals: list[int] = []  # SIGINT / SIGTERM received, in order


def _on_signal(signum: int, frame: object) -> None:
    _signals.append(signum)  # the loop looks at it every POLL_S; nothing is raised mid-cleanup


def _failure_code(code: int) -> int:
    """The run's exit code for a child's: its own when it is one of ours, else TOOL_ERROR."""
    return code if code in exit_codes.CODES.values() and code != exit_codes.OK else exit_codes.TOOL_ERROR


def supervise(plant_cmd: list[str], firmware_cmd: list[str], wall_limit_s: float,
              result: Optional[Path] = None) -> int:
    for sig in (signal.SIGTERM, signal.SIGINT):  # a CI timeout, `kill` or Ctrl-C still stops the children
        signal.signal(sig, _on_signal)
    plant = subprocess.Popen(plant_cmd)
    firmware = subprocess.Popen(firmware_cmd)
    procs = {"plant": plant, "firmware": firmware}
    t0 = time.monotonic()
    rc = 0
    reason = "completed"
    try:
        while True:
            if _signals:
                name = signal.Signals(_signals[0]).name
                print(f"flexarm run: {name}; stopping plant and firmware", file=sys.stderr)
                rc, reason = exit_codes.INTERRUPTED, f"interrupted ({name})"
                break
            codes = {name: p.poll() for name, p in procs.items()}
            failed = [n for n, c in codes.items() if c not in (None, 0)]
            if failed:
                name = failed[0]
                code = codes[name]
                assert code is not None
                reason = f"the {name} exited with code {code} ({exit_codes.meaning(code)})"
                print(f"flexarm run: error: {reason}; stopping the run", file=sys.stderr)
                rc = _failure_code(code)
                break
            if codes["plant"] == 0:
                try:  # the firmware stops on the plant's STOP message
                    firmware.wait(3.0)
                except subprocess.TimeoutExpired:
                    reason = "the firmware did not stop after the plant finished"
                    print(f"flexarm run: error: {reason}", file=sys.stderr)
                    rc = exit_codes.TOOL_ERROR
                else:
                    if firmware.returncode != 0:
                        reason = (f"the firmware exited with code {firmware.returncode} "
                                  f"({exit_codes.meaning(firmware.returncode)})")
                        rc = _failure_code(firmware.returncode)
                break
            if time.monotonic() - t0 > wall_limit_s:
                reason = f"run exceeded {wall_limit_s:.0f} s of wall time"
                print(f"flexarm run: error: {reason}", file=sys.stderr)
                rc = exit_codes.TOOL_ERROR
                break
            time.sleep(POLL_S)
    finally:
        for p in procs.values():
            stop(p)
        if result is not None:
            codes = {name: p.returncode for name, p in procs.items() if p.returncode is not None}
            write_result(result, {"exit_codes": codes, "reason": reason, "exit_code": rc})
    return rc


RESULT_RESERVE = 4096  # bytes: the result file is padded to this size (still JSON)


def write_result(path: Path, value: dict[str, object]) -> None:
    """The result, padded to RESULT_RESERVE bytes and written in place when the file exists:
    `flexarm run` creates it before the run, so that the outcome of a run that filled the disk
    still fits in the blocks it reserved."""
    text = json.dumps(value).ljust(RESULT_RESERVE - 1) + "\n"
    try:
        with open(path, "r+" if path.exists() else "w", encoding="utf-8") as f:
            f.write(text)
    except OSError as e:
        print(f"flexarm run: error: {path}: cannot write the run's result ({e.strerror or e})", file=sys.stderr)


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(description="internal: supervise one SIL run (see `flexarm run`)")
    ap.add_argument("--spec", type=Path, required=True, help="JSON with plant, firmware argv and wall limit")
    ap.add_argument("--setup-netns", action="store_true", help="configure lo for multicast first")
    ap.add_argument("--result", type=Path, help="write the processes' exit codes and the reason here (JSON)")
    args = ap.parse_args(argv)
    spec = json.loads(args.spec.read_text())
    if args.setup_netns:
        setup_loopback_multicast()
    return supervise(spec["plant"], spec["firmware"], float(spec["wall_limit_s"]), args.result)


if __name__ == "__main__":
    sys.exit(main())
