"""The process-fault runs of test_process_faults.py (a stall, a kill, a restart of the plant or
the firmware) as other tests run them too: `flexarm run` with a fault configuration, its exit
and files, the fault's tick and the mode and source numbers of FLEXARM_MODE."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from support.sil import NETNS_PROBLEM, Proc, front_door

RATE_HZ = 1000
AT_S = 1.0          # every fault at t = 1 s: tick 1000
AT_TICK = int(AT_S * RATE_HZ)
GRASP_MIN_N = 5.0   # the payload is held: contact force above this throughout (10 N nominal)
MODE_SAFE, MODE_NORMAL, MODE_HOLD, MODE_RECOVERING = 2, 0, 1, 3
SOURCE_FIRMWARE, SOURCE_PLANT = 0, 1
SAFE_MARGIN_TICKS = 25  # real time: the last command before a fault may be that much older, a late sample as late


@dataclass
class Run:
    dir: Path
    proc: Proc

    def json(self, name: str) -> dict[str, Any]:
        return dict(json.loads((self.dir / name).read_text()))


def run(out: Path, *args: str, config: Path | None = None) -> Run:
    if NETNS_PROBLEM:
        pytest.skip(NETNS_PROBLEM)
    argv = ["run", "--out", str(out), "--no-report", *args] + (["--config", str(config)] if config else [])
    r = front_door(*argv, timeout=180)
    assert "Traceback" not in r.stderr, r.stderr
    print(f"flexarm {' '.join(argv)}: exit {r.rc}, {r.elapsed_s:.1f} s wall")
    return Run(out, r)


def completed(r: Run) -> dict[str, Any]:
    assert r.proc.rc == 0, f"exit {r.proc.rc}:\n{r.proc.stderr[-3000:]}"
    return r.json("metrics.json")
