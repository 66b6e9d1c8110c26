"""Provenance of a closed-loop run, in one place: the repository's git commit and the tool
versions handed to the binaries (they record them in the log's FLEXARM_RUN_INFO), and what the
log's run info says was run (the role's key=value fields, the compiled AVSC gain's hash),
gathered into the law part of metrics.json's `configuration`.

The role of a run info is "<process> key=value ...", e.g. "firmware clock=lockstep
controller=ntsmc switching=fuzzy avsc=on regularized=true".
"""

from __future__ import annotations

import platform
import subprocess
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional

from ..paths import REPO

if TYPE_CHECKING:  # lcmlog imports numpy; this module stays importable without it
    from ..logs.lcmlog import RunLog

BUILT_IN_CONFIG = "paper (built-in)"   # `config` of a run without --config


def git_commit() -> str:
    """HEAD of the repository, "-dirty" appended when tracked files differ; "unknown" without git."""
    try:
        sha = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"], capture_output=True, text=True,
                             check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(REPO), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True).stdout.strip()
        return sha + ("-dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def tool_versions() -> str:
    """"flexarm V, python X, numpy Y" (numpy: call it inside the venv only)."""
    import numpy

    from ..version import version
    return f"flexarm {version()}, python {platform.python_version()}, numpy {numpy.__version__}"


def role_of(log: RunLog, process: str = "") -> dict[str, str]:
    """The key=value fields of the first run info whose role starts with `process` ({} if none)."""
    role = next((i["role"] for i in log.run_info if i["role"].startswith(process)), "")
    return dict(kv.split("=", 1) for kv in role.split()[1:])


def gain_hash_of(log: RunLog) -> str:
    """The AVSC gain hash the run's processes report ("" if none does)."""
    return next((i["gain_hash"] for i in log.run_info if i["gain_hash"]), "")


def law_configuration(log: RunLog, role: dict[str, str], duration: float, config: Optional[Path],
                      commit: str) -> dict[str, Any]:
    """The keys of `configuration` that `sim` and `run` share, in metrics.json's order."""
    return {
        "controller": role.get("controller", ""), "switching": role.get("switching", ""),
        "avsc": role.get("avsc", ""), "ntsmc_regularized": role.get("regularized", "") == "true",
        "duration_s": duration, "config": str(config) if config else BUILT_IN_CONFIG,
        "gain_hash": gain_hash_of(log), "git_commit": commit,
    }
