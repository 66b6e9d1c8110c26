"""Real-time tests on a shared machine (README, "Tests on a shared machine").

A real-time run's figures (deadline misses, cycle slips, late frames, held ticks) depend on the
machine as much as on the code: two shared cores of a virtual machine now and then stop a
process for several milliseconds, and a 1 kHz loop then slips whatever the code does. A test
of real time is therefore judged against the machine it ran on, measured in the same minute:

- the test's checks run on its run; if they pass, the test passes;
- if they fail, a clean real-time run of the same transport (no fault, no flood) measures the
  machine now. If that run too misses more than MACHINE_SLIP_SHARE of its cycles, holds
  more than MACHINE_HOLD_SHARE of them or goes safe, the machine cannot hold 1 kHz now and
  the test is skipped, its reason naming both runs' figures (never a pass);
- otherwise the test runs again once (a burst of load can end before the clean run starts),
  and a second failure on a machine that holds real time fails the test with both failures.

Deterministic properties (lockstep digests, counters a fault must move) are never judged so:
only the tests whose figures depend on the scheduler call `judged`.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Callable, Optional, TypeVar

import pytest

from support.paths import FRONT_DOOR

MACHINE_SLIP_SHARE = 0.05   # deadline misses + cycle slips of a clean run, of its cycles (docs/sil.md)
MACHINE_HOLD_SHARE = 0.01   # ticks a clean run held (a late sample), of its cycles
CLEAN_RUN_S = 2.0
ATTEMPTS = 2

R = TypeVar("R")


def machine_cannot_hold_real_time(out: Path, transport: str) -> Optional[str]:
    """None if a clean real-time run of `transport` made now holds its rate, else what it missed."""
    r = subprocess.run([sys.executable, str(FRONT_DOOR), "run", "--clock", "realtime", "--transport", transport,
                        "--duration", str(CLEAN_RUN_S), "--no-report", "--out", str(out)],
                       capture_output=True, text=True, timeout=300)
    if r.returncode != 0:
        return None  # a clean run that fails is no excuse: the test's failure stands
    m = json.loads((out / "metrics.json").read_text())
    ticks = int(m["ticks"])
    slips = int(m["timing"]["deadline_misses"]) + int(m["timing"]["cycle_slips"])
    modes = m["modes"]["firmware"]
    figures = (f"a clean real-time {transport} run of {CLEAN_RUN_S} s measured after it missed {slips} deadlines "
               f"or cycles, held {modes['hold_ticks']} and went safe {modes['safe_entries']} times in {ticks} "
               f"ticks (wake-up latency p99 {m['timing']['wake_latency_us_p99']:.0f} us)")
    if slips > MACHINE_SLIP_SHARE * ticks or modes["hold_ticks"] > MACHINE_HOLD_SHARE * ticks \
            or modes["safe_entries"] > 0:
        return figures
    return None


def judged(check: Callable[[R], None], make: Callable[[Path], R], tmp: Path, transport: str,
           first: Optional[R] = None, always: Optional[Callable[[R], None]] = None) -> R:
    """check(make(dir)) judged against the machine (module docstring); `first` is a run already
    made (a fixture's), checked before any new one; `always` checks what holds whatever the
    machine (accounting invariants) on every run, never skipped. Returns the run that passed."""
    failures: list[str] = []
    for i in range(ATTEMPTS):
        got = first if (i == 0 and first is not None) else make(tmp / f"attempt{i}")
        if always is not None:
            always(got)
        try:
            check(got)
            if failures:
                print(f"passed on attempt {i + 1}; before: {failures}")
            return got
        except AssertionError as e:
            failures.append(f"attempt {i + 1}: {str(e)[:1500]}")
            print(failures[-1])
            busy = machine_cannot_hold_real_time(tmp / f"machine{i}", transport)
            if busy is not None:
                pytest.skip(f"real time not judged, the machine cannot hold 1 kHz now: {busy}; the test's "
                            f"failure: {failures[-1][:600]}")
    raise AssertionError("failed on a machine that holds real time, twice:\n" + "\n".join(failures))


def judged_when(clock: str, check: Callable[[R], None], make: Callable[[Path], R], tmp: Path, transport: str) -> R:
    """A test of both clocks: real time judged against the machine, lockstep checked as it is."""
    if clock == "realtime":
        return judged(check, make, tmp, transport)
    got = make(tmp / "run")
    check(got)
    return got
