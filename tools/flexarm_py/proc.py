"""Running external commands, echoing them first in verbose mode.

Verbose mode (`tools/flexarm --verbose`, `COMMAND --verbose`, or FLEXARM_VERBOSE=1 in the
environment) is kept in the environment, so that the re-exec into the venv and the processes
tools/flexarm starts (the SIL supervisor) see it too."""

from __future__ import annotations

import contextlib

import os
import shlex
import subprocess
import sys
from pathlib import Path
from typing import Iterator, Mapping, Optional, Sequence, Tuple, Union

from .errors import FlexarmError

Arg = Union[str, Path]


def log(message: str) -> None:
    print(f"flexarm: {message}", file=sys.stderr, flush=True)


VERBOSE_ENV = "FLEXARM_VERBOSE"


def verbose() -> bool:
    return os.environ.get(VERBOSE_ENV, "") not in ("", "0")


def set_verbose() -> None:
    os.environ[VERBOSE_ENV] = "1"


def echo(argv: Sequence[str]) -> None:
    """`+ command` on stderr, in verbose mode only."""
    if verbose():
        print(f"+ {shlex.join(argv)}", file=sys.stderr, flush=True)


def _argv(cmd: Sequence[Arg]) -> list[str]:
    return [str(c) for c in cmd]


def _env(extra: Optional[Mapping[str, str]]) -> Optional[dict[str, str]]:
    return None if extra is None else {**os.environ, **extra}


def run(cmd: Sequence[Arg], *, cwd: Optional[Path] = None,
        env: Optional[Mapping[str, str]] = None, check: bool = True) -> int:
    """Run cmd with inherited stdio; raise FlexarmError on failure when check."""
    argv = _argv(cmd)
    echo(argv)
    rc = subprocess.run(argv, cwd=cwd, env=_env(env)).returncode
    if check and rc != 0:
        raise FlexarmError(f"command failed (exit {rc}): {shlex.join(argv)}", rc)
    return rc


def run_tee(cmd: Sequence[Arg], *, cwd: Optional[Path] = None,
            env: Optional[Mapping[str, str]] = None) -> Tuple[int, str]:
    """Run cmd, streaming its stdout+stderr to our stdout, and also return it."""
    argv = _argv(cmd)
    echo(argv)
    lines: list[str] = []
    with subprocess.Popen(argv, cwd=cwd, env=_env(env), stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True, errors="replace") as p:
        assert p.stdout is not None
        for line in p.stdout:
            sys.stdout.write(line)
            sys.stdout.flush()
            lines.append(line)
    return p.returncode, "".join(lines)


def capture(cmd: Sequence[Arg]) -> str:
    """stdout of cmd (stripped); raise FlexarmError on failure."""
    argv = _argv(cmd)
    r = subprocess.run(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if r.returncode != 0:
        raise FlexarmError(f"command failed (exit {r.returncode}): {shlex.join(argv)}\n"
                           f"{r.stderr.strip()}")
    return r.stdout.strip()


@contextlib.contextmanager
def stdout_to_stderr() -> Iterator[None]:
    """Send our stdout (file descriptor 1, so child processes too) to stderr meanwhile, so that
    a command's stdout carries only its own result, not the build's chatter."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)
