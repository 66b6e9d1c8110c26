"""A process's stats file (firmware_stats.json, plant_stats.json), read strictly.

The C++ stats structs are the schema: each pairs its counters with their keys once
(`visit_fields`, firmware/platform/json_file.hpp). The reader asks for the keys it needs; one that
is not there (a counter renamed on one side) is an error naming the file and the key, never a
silent 0. A key that only some runs have (one transport's, one clock's) is asked for with `in`.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from .. import exit_codes
from ..errors import FlexarmError


class StatsError(FlexarmError):
    """A stats file is missing, unreadable, or lacks a key its reader needs (exit code 1)."""

    def __init__(self, message: str) -> None:
        super().__init__(message, exit_codes.TOOL_ERROR)


class Stats(dict[str, Any]):
    """A stats file's object (or one of its objects): `s[key]` of a missing key raises StatsError
    naming the file and the key's path; nested objects are Stats too. `get` is strict the same way:
    a default would hide a renamed counter."""

    def __init__(self, data: dict[str, Any], where: str) -> None:
        super().__init__(data)
        self.where = where

    def __getitem__(self, key: str) -> Any:
        try:
            value = super().__getitem__(key)
        except KeyError:
            raise StatsError(f"{self.where}: no '{key}' (the stats file and its reader disagree: "
                             f"a renamed or removed counter?)") from None
        return Stats(value, f"{self.where}.{key}") if isinstance(value, dict) else value

    def get(self, key: str, default: Any = None) -> Any:  # noqa: ARG002 - strict on purpose
        return self[key]

    def items(self) -> Any:
        return ((k, self[k]) for k in self.keys())


def load_stats(path: Path) -> Stats:
    """The stats file at `path`, or StatsError saying why it cannot be read."""
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise StatsError(f"{path}: missing (the process left no stats)") from None
    except (OSError, ValueError) as e:
        raise StatsError(f"{path}: unreadable ({e})") from None
    if not isinstance(data, dict):
        raise StatsError(f"{path}: not a JSON object")
    return Stats(data, path.name)
