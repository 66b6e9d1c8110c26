"""Whether the tests can make a private network namespace with loopback multicast
(docs/sil.md), shared by the test files that run traffic inside one."""

from __future__ import annotations

import shutil
import subprocess
from typing import Optional

# Inside a fresh namespace: lo up, multicast routed over it; exit 99 if that fails.
NETNS_SETUP = "ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo || exit 99\n"


def netns_problem() -> Optional[str]:
    """None if `unshare -n` + the loopback multicast setup works here, else why not."""
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        return "`unshare` or `ip` not installed"
    try:
        r = subprocess.run(["unshare", "-n", "sh", "-c", NETNS_SETUP], capture_output=True, text=True, timeout=20)
    except (OSError, subprocess.TimeoutExpired) as e:
        return f"`unshare -n` failed: {e}"
    if r.returncode != 0:
        return f"`unshare -n` + lo multicast setup failed (exit {r.returncode}): {r.stderr.strip()}"
    return None
