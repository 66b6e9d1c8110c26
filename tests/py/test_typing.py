"""The Python side is typed: mypy --strict over tools/flexarm_py."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(os.environ.get("FLEXARM_REPO", Path(__file__).resolve().parents[2]))
BUILD = Path(os.environ.get("FLEXARM_BUILD_DIR", REPO / "build" / "release"))


def test_tools_pass_mypy_strict() -> None:
    r = subprocess.run([sys.executable, "-m", "mypy", "--strict", "--ignore-missing-imports", "--no-error-summary",
                        "--cache-dir", str(BUILD / "mypy_cache"), "flexarm_py"], cwd=REPO / "tools", capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-2000:]
