"""Well-known locations of the repository."""

from __future__ import annotations

from pathlib import Path

REPO: Path = Path(__file__).resolve().parents[2]
VENV: Path = REPO / ".venv"
BUILD: Path = REPO / "build"
REQUIREMENTS: Path = REPO / "requirements.txt"
ENTRY_SCRIPT: Path = REPO / "tools" / "flexarm"


def venv_python() -> Path:
    """Interpreter of the project venv (it may not exist yet: see bootstrap.ensure_venv)."""
    return VENV / "bin" / "python"


def build_dir(tree: str) -> Path:
    """Build directory of a CMake build tree ("release", "asan", "fuzz", "m7")."""
    return BUILD / tree
