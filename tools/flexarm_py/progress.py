"""The progress of a run, drawn from the `progress <done> <total>` lines that flexarm_sim and the
SIL plant write on the pipe given to them with --progress-fd (firmware/platform/progress.hpp):
a live bar with its ETA when stderr is a terminal (tqdm), else one whole line per 10 %
("flexarm: run  10 % (t = 2 of 20 s)"), so that a log file or CI gets no carriage returns.

Top level standard library only: the SIL supervisor (supervisor/supervise.py) imports it too.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import threading
from typing import Any, Callable, Iterator, Optional, Sequence, TextIO

from .proc import echo

JOIN_S = 2.0  # at the end, how long to wait for the last lines of a program that still holds the pipe


def parse(line: str) -> Optional[tuple[int, int]]:
    """(done, total) of a `progress <done> <total>` line; None for any other line."""
    parts = line.split()
    if len(parts) != 3 or parts[0] != "progress" or not (parts[1].isdigit() and parts[2].isdigit()):
        return None
    done, total = int(parts[1]), int(parts[2])
    return (done, total) if 0 <= done <= total and total > 0 else None


class Bar:
    """Progress of `total` units: a tqdm bar on a terminal (its ETA and rate), else one whole
    line per 10 % ("flexarm: LABEL  10 % TEXT", TEXT the caller's), never a carriage return.
    Every progress display of flexarm is one of these."""

    def __init__(self, label: str, unit: str, total: int, initial: int = 0, stream: Optional[TextIO] = None) -> None:
        self.label, self.unit, self.total = label, unit, max(total, 1)
        self.stream = stream if stream is not None else sys.stderr  # the one of now (tests replace it)
        self.done = initial
        self.tty = self.stream.isatty()
        self.bar: Any = None  # the tqdm bar (terminal), made at the first update
        self.decile = initial * 10 // self.total  # 10 % steps printed (no terminal)

    def update(self, done: int, text: Callable[[], str], total: Optional[int] = None,
               postfix: Optional[dict[str, Any]] = None) -> None:
        """Now `done` of `total` (unchanged when None); `text` is called only for a printed line."""
        if total is not None and total != self.total:  # a restarted plant counts from 0 again
            self.total = max(total, 1)
            self.decile = done * 10 // self.total
            if self.bar is not None:
                self.bar.reset(total=self.total)
        self.done = done
        if self.tty:
            self._draw(postfix)
        elif done * 10 // self.total > self.decile:
            self.decile = done * 10 // self.total
            print(f"flexarm: {self.label} {100 * done // self.total:3d} % {text()}", file=self.stream, flush=True)

    def _draw(self, postfix: Optional[dict[str, Any]]) -> None:
        from tqdm import tqdm

        if self.bar is None:
            self.bar = tqdm(total=self.total, initial=self.done, desc=f"flexarm: {self.label}", unit=self.unit,
                            unit_scale=self.unit == "tick", file=self.stream, dynamic_ncols=True, mininterval=0.2)
        if postfix is not None:
            self.bar.set_postfix(postfix, refresh=False)
        self.bar.update(self.done - self.bar.n)

    def note(self, line: str) -> None:
        """A whole line above the bar (tqdm.write on a terminal, so the bar is redrawn below it)."""
        if self.bar is not None:
            self.bar.write(line, file=self.stream)
        else:
            print(line, file=self.stream, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


class ProgressView:
    """What the user sees of one program's progress (ticks of a simulated duration)."""

    def __init__(self, label: str, duration_s: float, stream: TextIO = sys.stderr) -> None:
        self.label, self.duration_s, self.stream = label, duration_s, stream
        self.tty = stream.isatty()
        self.bar: Optional[Bar] = None  # made at the first line, which gives the total

    def update(self, done: int, total: int) -> None:
        def text() -> str:
            return f"(t = {self.duration_s * done / total:.4g} of {self.duration_s:.4g} s)"
        if self.bar is None:
            self.bar = Bar(self.label, "tick", total, initial=done, stream=self.stream)
        self.bar.update(done, text, total)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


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
