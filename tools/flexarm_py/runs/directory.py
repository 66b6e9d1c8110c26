"""A run directory is written by one run only, and says how that run ended.

- Never reused: the default name is unique (UTC time to the millisecond plus a random
  suffix, and the directory is created with an exclusive mkdir, so two runs started at the
  same moment still get two directories); a given `--out` that exists and is not empty is
  refused before any process starts (`claim`).
- Results appear whole or not at all: `write_atomic` writes beside the file and renames it
  (metrics.json, report.md, compare.json); a failed write is an error naming the file
  (exit code IO), never a short file.
- `status.json` (`RunStatus`): written "running" when the run starts and finalised when it
  ends, however it ends (completed, a process failed, Ctrl-C or SIGTERM, a tool error):

      {"status": "running" | "complete" | "failed" | "interrupted",
       "reason": "completed" or why not,
       "exit_code": the exit code of tools/flexarm for this run (flexarm_py/exit_codes.py),
       "exit_codes": {"plant": N, "firmware": N} (SIL runs; {"sim": N} in process; a process
                     that was never started or never ended is absent),
       "started_utc": "...Z", "finished_utc": "...Z" (absent while running)}

  A directory whose status.json still says "running" after its run ended belongs to a run
  that was killed outright (SIGKILL, power loss).

Standard library only.
"""

from __future__ import annotations

import datetime
import json
import os
import secrets
from pathlib import Path
from types import TracebackType
from typing import Any, Optional, Type

from .. import exit_codes
from ..errors import FlexarmError, os_error_text
from ..out_path import json_safe, write_atomic

STATUS_FILE = "status.json"
STATUS_RESERVE = 4096  # bytes: status.json is padded with blanks to this size (still JSON)


def utc_now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%S.%fZ")


def unique_dir(parent: Path, label: str) -> Path:
    """Creates and returns parent/<UTC time to the ms>-<label>-<random>: a new directory."""
    parent.mkdir(parents=True, exist_ok=True)
    for _ in range(100):
        stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y%m%dT%H%M%S.%f")[:-3] + "Z"
        path = parent / f"{stamp}-{label}-{secrets.token_hex(3)}"
        try:
            path.mkdir()  # exclusive: a collision raises instead of sharing the directory
            return path
        except FileExistsError:
            continue
    raise FlexarmError(f"cannot create a new run directory under {parent}")


def check_fresh(out: Path, option: str = "--out") -> None:
    """Refuses an existing `out` that is not an empty directory (before anything runs)."""
    if not out.exists():
        return
    if not out.is_dir():
        raise FlexarmError(f"{option} {out}: exists and is not a directory", exit_codes.BAD_CONFIGURATION)
    if any(out.iterdir()):
        raise FlexarmError(f"{option} {out}: exists and is not empty; a run directory is never reused "
                           "(give a new one, or leave --out out for a unique name)", exit_codes.BAD_CONFIGURATION)


def claim(out: Path) -> Path:
    """`out` checked fresh (check_fresh) and created; returns it."""
    check_fresh(out)
    out.mkdir(parents=True, exist_ok=True)
    return out


class RunStatus:
    """status.json of one run directory; a context manager that finalises it however the
    block ends (see the module docstring). Exceptions pass through unchanged."""

    def __init__(self, out: Path) -> None:
        self.path = out / STATUS_FILE
        self.doc: dict[str, Any] = {"status": "running", "reason": "running", "exit_codes": {},
                                    "started_utc": utc_now()}
        self._verdict: tuple[str, int] = ("completed", exit_codes.OK)
        self._write()

    def set_verdict(self, reason: str, exit_code: int) -> None:
        """How a block that ends normally is finalised: completed, but with this exit code (a run
        that failed its requirements, a campaign with runs that failed to run)."""
        self._verdict = (reason, exit_code)

    def judge(self, metrics: dict[str, Any]) -> dict[str, Any]:
        """The verdict of a run's metrics: exit 8 with the failed requirements named, if any."""
        from ..analysis.requirements import exit_code
        code = exit_code(metrics)
        if code != exit_codes.OK:
            self.set_verdict("completed; requirements failed: " + ", ".join(metrics["requirements"]["failed"]), code)
        return metrics

    def set_exit_codes(self, codes: dict[str, int]) -> None:
        self.doc["exit_codes"] = dict(codes)
        self._write()

    def set_process_faults(self, seen: list[dict[str, Any]]) -> None:
        """The injected process faults the supervisor saw ([[faults.process]]: stalls, kills)."""
        self.doc["process_faults"] = list(seen)
        self._write()

    def finish(self, status: str, reason: str, exit_code: int) -> None:
        self.doc.update(status=status, reason=reason, exit_code=exit_code, finished_utc=utc_now())
        self._write()

    def _write(self) -> None:
        text = json.dumps(json_safe(self.doc), indent=2, allow_nan=False) + "\n"
        try:
            # Padded to STATUS_RESERVE bytes: the file holds its blocks for the final status.
            write_atomic(self.path, text.ljust(STATUS_RESERVE - 1) + "\n")
        except FlexarmError:
            # A full disk (the run's own log filled it): overwrite in place, in the blocks the
            # "running" status reserved, so that the reason still reaches the directory.
            try:
                with open(self.path, "r+", encoding="utf-8") as f:
                    f.write(text.ljust(STATUS_RESERVE - 1) + "\n")
                    f.flush()
                    os.fsync(f.fileno())
            except OSError as e:
                raise FlexarmError(f"{self.path}: write failed ({e.strerror or e})", exit_codes.IO) from e

    def __enter__(self) -> "RunStatus":
        return self

    def __exit__(self, kind: Optional[Type[BaseException]], exc: Optional[BaseException],
                 tb: Optional[TracebackType]) -> None:
        if exc is None:
            self.finish("complete", *self._verdict)
        elif isinstance(exc, KeyboardInterrupt):
            self.finish("interrupted", "interrupted (SIGINT)", exit_codes.INTERRUPTED)
        elif isinstance(exc, FlexarmError):
            interrupted = exc.exit_code == exit_codes.INTERRUPTED
            try:
                self.finish("interrupted" if interrupted else "failed", str(exc), exc.exit_code)
            except FlexarmError:
                pass  # the disk that failed the run cannot take the status either: the original error stands
        elif isinstance(exc, OSError):  # the exit code tools/flexarm gives it (cli.main)
            try:
                self.finish("failed", os_error_text(exc), exit_codes.IO)
            except FlexarmError:
                pass
        else:
            try:
                self.finish("failed", f"{type(exc).__name__}: {exc}", exit_codes.TOOL_ERROR)
            except FlexarmError:
                pass
