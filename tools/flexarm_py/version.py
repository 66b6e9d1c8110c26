"""flexarm's version: the VERSION file at the repository root, the one source (CMake's
project(VERSION), pyproject.toml and the run info read it too). Standard library only."""

from __future__ import annotations

from .paths import REPO


def version() -> str:
    try:
        return (REPO / "VERSION").read_text().strip()
    except OSError:
        return "unknown"
