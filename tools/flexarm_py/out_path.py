"""Output paths checked before anything runs: a command's --out (or --json) that cannot be created
or written is refused with one line naming it, exit code IO, before any build, process or run
directory, and with nothing left behind. Tried, not guessed: the directories that are missing
are made and a probe file written, then all of it removed again (permission bits say nothing
to root, a read-only mount or /proc say no only when tried). And the writes that follow:
whole or not at all. Standard library only.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

from . import exit_codes
from .errors import FlexarmError, os_error_text


def _missing_dirs(path: Path) -> list[Path]:
    """path and its ancestors that do not exist, outermost first."""
    missing: list[Path] = []
    p = path.absolute()
    while not os.path.lexists(p) and p != p.parent:
        missing.append(p)
        p = p.parent
    return missing[::-1]


def _probe(d: Path) -> None:
    """Makes d (and its missing parents) and writes a probe file in it, then removes all of that;
    OSError if any step fails."""
    created: list[Path] = []
    try:
        for m in _missing_dirs(d):
            m.mkdir()
            created.append(m)
        fd, probe = tempfile.mkstemp(dir=d, prefix=".flexarm-probe-")
        os.close(fd)
        os.unlink(probe)
    finally:
        for m in reversed(created):
            try:
                m.rmdir()
            except OSError:
                pass  # not ours to force: left as it is


def _refused(option: str, path: Path, e: OSError) -> FlexarmError:
    return FlexarmError(f"{option} {path}: cannot be written: {os_error_text(e)}", exit_codes.IO)


def check_writable_dir(out: Path, option: str = "--out") -> None:
    """out, an existing directory or one to create, can be created and written into."""
    try:
        _probe(out)
    except OSError as e:
        raise _refused(option, out, e) from e


def check_writable_file(path: Path, option: str = "--out") -> None:
    """path, a file to write (its directory created if missing), can be written; an existing one
    is opened for writing, not truncated."""
    try:
        _probe(path.parent)
        if path.exists():
            os.close(os.open(path, os.O_WRONLY))
    except OSError as e:
        raise _refused(option, path, e) from e


def write_atomic(path: Path, text: str) -> Path:
    """Writes text to path whole or not at all (path.tmp, flushed and synced, then renamed)."""
    tmp = path.with_name(path.name + ".tmp")
    try:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as e:
        try:
            tmp.unlink()
        except OSError:
            pass
        raise FlexarmError(f"{path}: write failed ({e.strerror or e})", exit_codes.IO) from e
    return path


def json_safe(value: Any) -> Any:
    """value with every non-finite float as None: JSON has no NaN, and a bare NaN (e.g. the
    settle time of a payload that never settles) makes the file unreadable to strict parsers."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


def write_json_atomic(path: Path, value: Any) -> Path:
    """path as strict JSON (non-finite numbers written as null), whole or not at all."""
    return write_atomic(path, json.dumps(json_safe(value), indent=2, allow_nan=False) + "\n")
