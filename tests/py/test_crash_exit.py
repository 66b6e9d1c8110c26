"""A process killed by a signal nobody injected (a crash, a SIGKILL from outside) ends
`tools/flexarm run` with exit 9 (CRASHED), and status.json says which process and which signal;
an injected kill keeps its own outcome (the survivor's exit code: test_process_faults.py)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(os.environ.get("FLEXARM_REPO", Path(__file__).resolve().parents[2]))
FRONT_DOOR = REPO / "tools" / "flexarm"


def _find(name: str, timeout: float = 120) -> int:
    """The pid of the newest process whose command line starts with a program named `name`."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        found = []
        for pid in os.listdir("/proc"):
            if not pid.isdigit():
                continue
            try:
                argv0 = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")[0].decode()
            except OSError:
                continue
            if Path(argv0).name == name:
                found.append(int(pid))
        if found:
            return max(found)
        time.sleep(0.05)
    raise AssertionError(f"no {name} process within {timeout} s")


@pytest.mark.parametrize("victim,program", [("plant", "flexarm_plant_sil"), ("firmware", "flexarm_firmware")])
def test_a_process_killed_from_outside_ends_the_run_with_exit_9(tmp_path: Path, victim: str, program: str) -> None:
    out = tmp_path / "run"
    p = subprocess.Popen([sys.executable, str(FRONT_DOOR), "run", "--clock", "realtime", "--duration", "20", "--out",
                          str(out), "--no-report"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        pid = _find(program)
        time.sleep(1.0)  # the run under way
        os.kill(pid, signal.SIGKILL)
        _, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 9, err[-3000:]
    status = json.loads((out / "status.json").read_text())
    assert status["status"] == "failed" and status["exit_code"] == 9, status
    assert f"the {victim} exited with code -9 (killed by signal 9 (SIGKILL))" in status["reason"], status
    assert status["exit_codes"][victim] == -9, status
