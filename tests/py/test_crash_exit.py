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

from support.paths import FRONT_DOOR


def _descends_from(pid: int, root: int) -> bool:
    while pid > 1:
        if pid == root:
            return True
        try:
            pid = int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])  # the parent
        except (OSError, ValueError, IndexError):
            return False
    return False


def _find(name: str, root: int, timeout: float = 120) -> int:
    """The pid of the run's process `name` under `root`: not the short-lived `--check-config`
    invocation of the same program that checks the configuration before the run."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        for pid in os.listdir("/proc"):
            if not pid.isdigit():
                continue
            try:
                argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            if Path(argv[0].decode()).name == name and b"--check-config" not in argv and \
                    _descends_from(int(pid), root):
                return int(pid)
        time.sleep(0.05)
    raise AssertionError(f"no {name} process of the run within {timeout} s")


@pytest.mark.parametrize("victim,program", [("plant", "flexarm_plant_sil"), ("firmware", "flexarm_firmware")])
def test_a_process_killed_from_outside_ends_the_run_with_exit_9(tmp_path: Path, victim: str, program: str) -> None:
    out = tmp_path / "run"
    p = subprocess.Popen([sys.executable, str(FRONT_DOOR), "run", "--clock", "realtime", "--duration", "20", "--out",
                          str(out), "--no-report"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        pid = _find(program, p.pid)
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
