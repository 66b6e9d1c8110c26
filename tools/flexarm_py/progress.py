"""The progress of a run, drawn from the `progress <done> <total>` lines that flexarm_sim and the
SIL plant write on the pipe given to them with --progress-fd (firmware/platform/progress.hpp):
a live bar with its ETA when stderr is a terminal (tqdm), else one whole line per 10 %
("flexarm: run  10 % (t = 2 of 20 s)"), so that a log file or CI gets no carriage returns.

Top level standard library only: the SIL supervisor (sil.py) imports it too.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import threading
from typing import Any, Iterator, Optional, Sequence, TextIO

from .proc import echo

JOIN_S = 2.0  # at the end, how long to wait for the last lines of a program that still holds the pipe


def parse(line: str) -> Optional[tuple[int, int]]:
    """(done, total) of a `progress <done> <total>` line; None for any other line."""
    parts = line.split()
    if len(parts) != 3 or parts[0] != "progress" or not (parts[1].isdigit() and parts[2].isdigit()):
        return None
    done, total = int(parts[1]), int(parts[2])
    return (done, total) if 0 <= done <= total and total > 0 else None


class ProgressView:
    """What the user sees of one program's progress."""

    def __init__(self, label: str, duration_s: float, stream: TextIO = sys.stderr) -> None:
        self.label, self.duration_s, self.stream = label, duration_s, stream
        self.tty = stream.isatty()
        self.bar: Any = None  # the tqdm bar (terminal), made at the first line
        self.decile = 0  # 10 % steps printed (no terminal)

    def update(self, done: int, total: int) -> None:
        if self.tty:
            self._draw(done, total)
            return
        if done * 10 // total < self.decile + 1:
            return
        self.decile = done * 10 // total
        t = self.duration_s * done / total
        print(f"flexarm: {self.label} {100 * done // total:3d} % (t = {t:.4g} of {self.duration_s:.4g} s)",
              file=self.stream, flush=True)

    def _draw(self, done: int, total: int) -> None:
        from tqdm import tqdm

        if self.bar is None:
            self.bar = tqdm(total=total, desc=f"flexarm: {self.label}", unit="tick", unit_scale=True,
                            file=self.stream, dynamic_ncols=True, mininterval=0.2)
        if total != self.bar.total:  # a restarted plant counts from 0 again
            self.bar.reset(total=total)
        self.bar.update(done - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def _follow(fd: int, view: ProgressView) -> None:
    with os.fdopen(fd, "r", errors="replace") as lines:
        for line in lines:
            parsed = parse(line)
            if parsed is not None:
                view.update(*parsed)


@contextlib.contextmanager
def progress_pipe(label: str, duration_s: float) -> Iterator[int]:
    """A pipe whose write end (yielded: give it to the program with --progress-fd and in
    pass_fds) is drawn as progress while the block runs."""
    read, write = os.pipe()
    view = ProgressView(label, duration_s)
    reader = threading.Thread(target=_follow, args=(read, view), daemon=True)
    reader.start()
    try:
        yield write
    finally:
        os.close(write)  # the reader ends at EOF, once the programs holding it have ended too
        reader.join(JOIN_S)
        view.close()


def run_with_progress(argv: Sequence[str], label: str, duration_s: float, quiet: bool) -> int:
    """Runs a program that takes --progress-fd (or, quiet, --quiet) and returns its exit code."""
    if quiet:
        echo([*argv, "--quiet"])
        return subprocess.run([*argv, "--quiet"]).returncode
    with progress_pipe(label, duration_s) as fd:
        full = [*argv, "--progress-fd", str(fd)]
        echo(full)
        return subprocess.run(full, pass_fds=(fd,)).returncode
