"""The generated Python LCM types (lcm_types/*.lcm, built into build/<tree>/lcm_gen/python).
Standard library only: below every package that decodes LCM messages."""

from __future__ import annotations

import importlib
import sys
from pathlib import Path
from types import ModuleType

from .errors import FlexarmError


def lcm_types(build_dir: Path) -> ModuleType:
    """The generated Python package `flexarm` of LCM types of a build tree."""
    path = str(build_dir / "lcm_gen" / "python")
    if path not in sys.path:
        sys.path.insert(0, path)
    try:
        return importlib.import_module("flexarm")
    except ImportError as e:
        raise FlexarmError(f"generated LCM types not found under {path}: build first ({e})") from e
