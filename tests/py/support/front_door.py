"""`tools/flexarm ARGS...` as a user runs it, with its output captured: the one helper the test
modules run the front door with (a hang fails the test at the timeout, not the suite)."""

from __future__ import annotations

import os
import subprocess
import sys
from typing import Optional

from support.paths import FRONT_DOOR


def front_door(*args: str, timeout: float = 1800, env: Optional[dict[str, str]] = None,
               cwd: Optional[str] = None) -> subprocess.CompletedProcess[str]:
    """Runs the front door with args; env: variables added to this process's environment."""
    return subprocess.run([sys.executable, str(FRONT_DOOR), *args], capture_output=True, text=True, timeout=timeout,
                          env=None if env is None else {**os.environ, **env}, cwd=cwd)
