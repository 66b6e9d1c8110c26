"""The Python side is typed: mypy --strict over tools/flexarm_py."""

from __future__ import annotations

import subprocess
import sys

from support.paths import BUILD_DIR, REPO


def test_tools_pass_mypy_strict() -> None:
    r = subprocess.run([sys.executable, "-m", "mypy", "--strict", "--ignore-missing-imports", "--no-error-summary",
                        "--cache-dir", str(BUILD_DIR / "mypy_cache"), "flexarm_py"], cwd=REPO / "tools", capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-2000:]
