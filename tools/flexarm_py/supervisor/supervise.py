"""Supervisor of one SIL run: starts the plant and the firmware in the current network
namespace, shows the plant's progress, and stops everything cleanly. If either process
dies, the other is stopped (SIGTERM, then SIGKILL after 2 s) and the run fails within
seconds; the log written so far stays readable (the plant flushes it every 100 ticks).

Exit code (flexarm_py/exit_codes.py): 0 when both processes completed; the code of the
process that failed first (3 peer lost, 5 plant diverged, ...); 6 when the supervisor itself
was interrupted (SIGINT, SIGTERM: the children get SIGTERM and write their files); 9 (CRASHED)
for a child killed by a signal nobody injected (a crash, a SIGKILL from outside); 1 on a
wall-time overrun. With `--result FILE` it also writes both
processes' exit codes and the reason there (JSON), for the run's status.json.

Process faults ([[faults.process]], docs/sil.md "Process faults"): the processes stop or kill
themselves at a tick boundary; the supervisor, given the faults in the spec, sees a stall
(the child's state is T in /proc/PID/stat) and continues it (SIGCONT) after the stall's
duration of wall time, and after an injected kill (the child ended by SIGKILL) it lets the
survivor detect the loss by itself, for at most its peer timeout and a margin, and ends the run
with the survivor's exit code (3, peer lost). After an injected restart (a kill too) it starts
the same command line again after the restart's duration, once, with `--restarted` (so that the
new process does not inject it again) and, for the plant, its own log (`run.restart1.lcmlog`
beside `run.lcmlog`: the first plant's log is kept as it was at the kill); while the process is
down its absence ends nothing. The result file lists what it saw (`process_faults`).

Progress (the spec's `progress`): the plant writes its progress on a pipe (--progress-fd) that
the supervisor draws on its stderr (flexarm_py/progress.py), a restarted plant too.

Floods ([[faults.flood]], docs/sil.md "Floods"): one flooder per entry (flexarm_py/supervisor/flood.py),
started beside the processes in the same namespace and stopped after them.

Run inside a private network namespace by `flexarm run` (`unshare -n`), or inside a
user's namespace with `ip netns exec NAME`. Standard library only.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import select
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Optional

from .. import exit_codes
from .network import PEER_TIMEOUT_S

POLL_S = 0.05
GRACE_S = 2.0


def setup_loopback_multicast() -> None:
    """Inside a fresh namespace: bring lo up and route multicast over it (docs/sil.md)."""
    for cmd in (["ip", "link", "set", "lo", "up"], ["ip", "link", "set", "lo", "multicast", "on"],
                ["ip", "route", "replace", "224.0.0.0/4", "dev", "lo"]):
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            sys.exit(f"flexarm run: error: {' '.join(cmd)} failed: {r.stderr.strip()}")


KILL_MARGIN_S = 3.0  # after an injected kill: the survivor's peer timeout plus this, at most


def is_stopped(p: subprocess.Popen[bytes]) -> bool:
    """The child is stopped (SIGSTOP): state T in /proc/PID/stat (False when it is gone)."""
    try:
        stat = Path(f"/proc/{p.pid}/stat").read_text()
    except OSError:
        return False
    return stat[stat.rindex(")") + 2:].startswith("T")


def stop(p: subprocess.Popen[bytes]) -> None:
    if p.poll() is None:
        p.send_signal(signal.SIGTERM)
        if is_stopped(p):  # a stalled child: SIGTERM waits for it to run again
            p.send_signal(signal.SIGCONT)
        try:
            p.wait(GRACE_S)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


_signals: list[int] = []  # SIGINT / SIGTERM received, in order


def _on_signal(signum: int, frame: object) -> None:
    _signals.append(signum)  # the loop looks at it every POLL_S; nothing is raised mid-cleanup


def _failure_code(code: int) -> int:
    """The run's exit code for a child's: its own when it is one of ours, CRASHED when a signal
    ended it (the injected kills are judged before this), else TOOL_ERROR."""
    if code < 0:
        return exit_codes.CRASHED
    return code if code in exit_codes.CODES.values() and code != exit_codes.OK else exit_codes.TOOL_ERROR


def restart_log(log: str, n: int) -> str:
    """The log of the n-th restart of the plant: run.lcmlog -> run.restart<n>.lcmlog."""
    stem = log[:-len(".lcmlog")] if log.endswith(".lcmlog") else log
    return f"{stem}.restart{n}.lcmlog"


def restart_argv(name: str, argv: list[str], n: int) -> list[str]:
    """The command line of a process started again after an injected restart: the same, with
    --restarted, and for the plant the log of its restart (restart_log)."""
    out = list(argv)
    if name == "plant" and "--log" in out:
        i = out.index("--log") + 1
        out[i] = restart_log(out[i], n)
    return [*out, "--restarted"]


class ProcessFaults:
    """The run's [[faults.process]] (as the spec lists them) and what the supervisor saw of
    them: stalls continued after their duration, kills observed, restarts started again."""

    def __init__(self, faults: list[dict[str, Any]], procs: dict[str, subprocess.Popen[bytes]], t0: float,
                 argv: Optional[dict[str, list[str]]] = None,
                 pass_fds: Optional[dict[str, tuple[int, ...]]] = None) -> None:
        self.pending = {n: sorted((f for f in faults if f.get("target") == n), key=lambda f: float(f["at_s"]))
                        for n in procs}
        self.procs, self.t0 = procs, t0
        self.argv = argv or {}
        self.pass_fds = pass_fds or {}  # name -> the descriptors its command line names (progress)
        self.stalled: dict[str, tuple[float, dict[str, Any]]] = {}  # name -> (stopped at, fault)
        self.down: dict[str, tuple[float, dict[str, Any]]] = {}  # name -> (killed at, its restart), until started
        self.restarts: dict[str, int] = {}  # name -> restarts started
        self.seen: list[dict[str, Any]] = []  # the result's process_faults

    def restarting(self, name: str, code: int) -> bool:
        """The child ended by SIGKILL and a restart of it is configured: the injected restart
        (recorded; poll() starts it again after its duration)."""
        f = self._next(name, "restart")
        if code != -signal.SIGKILL or f is None or name in self.down:
            return False
        self.pending[name].remove(f)
        self.down[name] = (time.monotonic(), f)
        self.seen.append({"target": name, "kind": "restart", "at_s": f["at_s"],
                          "died_wall_s": round(time.monotonic() - self.t0, 3)})
        return True

    def restarted(self) -> list[str]:
        return [str(f["target"]) for f in self.seen if f["kind"] == "restart"]

    def poll(self) -> None:
        """Continues every stalled child whose stall has lasted its duration, and starts again
        every child whose restart's downtime is over."""
        now = time.monotonic()
        for name, (since, f) in list(self.down.items()):
            if now - since >= float(f["duration_s"]):
                n = self.restarts[name] = self.restarts.get(name, 0) + 1
                argv = restart_argv(name, self.argv[name], n)
                self.procs[name] = subprocess.Popen(argv, pass_fds=self.pass_fds.get(name, ()))
                del self.down[name]
                entry = next(e for e in reversed(self.seen) if e["target"] == name and e["kind"] == "restart")
                entry.update({"started_wall_s": round(time.monotonic() - self.t0, 3),
                              "down_s": round(time.monotonic() - since, 3)})
                if name == "plant" and "--log" in argv:
                    entry["log"] = Path(argv[argv.index("--log") + 1]).name
                print(f"flexarm run: the {name} was down {time.monotonic() - since:.2f} s (injected restart); "
                      "started again", file=sys.stderr)
        for name, p in self.procs.items():
            if name in self.stalled:
                since, f = self.stalled[name]
                if now - since >= float(f["duration_s"]):
                    p.send_signal(signal.SIGCONT)
                    del self.stalled[name]
                    self.seen.append({"target": name, "kind": "stall", "at_s": f["at_s"],
                                      "stopped_wall_s": round(since - self.t0, 3),
                                      "continued_after_s": round(time.monotonic() - since, 3)})
                    print(f"flexarm run: the {name} was stalled {time.monotonic() - since:.2f} s (injected); "
                          "continued", file=sys.stderr)
            else:
                due = self._next(name, "stall")  # a stop no fault explains is left alone
                if due is not None and p.returncode is None and is_stopped(p):
                    self.pending[name].remove(due)
                    self.stalled[name] = (now, due)

    def killed(self, name: str, code: int) -> bool:
        """The child ended by SIGKILL and a kill of it is configured: the injected kill (recorded)."""
        f = self._next(name, "kill")
        if code != -signal.SIGKILL or f is None:
            return False
        self.pending[name].remove(f)
        self.seen.append({"target": name, "kind": "kill", "at_s": f["at_s"],
                          "died_wall_s": round(time.monotonic() - self.t0, 3)})
        return True

    def stalled_now(self) -> list[str]:
        return list(self.stalled)

    def _next(self, name: str, kind: str) -> Optional[dict[str, Any]]:
        return next((f for f in self.pending[name] if f.get("kind") == kind), None)


def supervise(plant_cmd: list[str], firmware_cmd: list[str], wall_limit_s: float,
              result: Optional[Path] = None, process_faults: Optional[list[dict[str, Any]]] = None,
              peer_timeout_s: float = PEER_TIMEOUT_S, plant_fds: tuple[int, ...] = ()) -> int:
    for sig in (signal.SIGTERM, signal.SIGINT):  # a CI timeout, `kill` or Ctrl-C still stops the children
        signal.signal(sig, _on_signal)
    plant = subprocess.Popen(plant_cmd, pass_fds=plant_fds)
    firmware = subprocess.Popen(firmware_cmd)
    procs = {"plant": plant, "firmware": firmware}
    t0 = time.monotonic()
    faults = ProcessFaults(process_faults or [], procs, t0, {"plant": plant_cmd, "firmware": firmware_cmd},
                           {"plant": plant_fds})
    killed: Optional[str] = None  # the child an injected kill ended
    kill_deadline = 0.0
    rc = 0
    reason = "completed"
    try:
        while True:
            if _signals:
                name = signal.Signals(_signals[0]).name
                print(f"flexarm run: {name}; stopping plant and firmware", file=sys.stderr)
                rc, reason = exit_codes.INTERRUPTED, f"interrupted ({name})"
                break
            faults.poll()
            codes = {name: p.poll() for name, p in procs.items()}
            for name, code in list(codes.items()):
                if code is not None and faults.restarting(name, code):
                    print(f"flexarm run: the {name} was killed (injected restart); starting it again in "
                          f"{float(faults.down[name][1]['duration_s']):g} s", file=sys.stderr)
                if name in faults.down:
                    del codes[name]  # down for its restart: its absence ends nothing
            if killed is None:
                for name, code in codes.items():
                    if code is not None and faults.killed(name, code):
                        killed, kill_deadline = name, time.monotonic() + peer_timeout_s + KILL_MARGIN_S
                        print(f"flexarm run: the {name} was killed (injected fault); waiting for the other to "
                              "notice", file=sys.stderr)
            if killed is not None:
                survivor = "plant" if killed == "firmware" else "firmware"
                code = codes[survivor]
                if code is None and time.monotonic() < kill_deadline:
                    time.sleep(POLL_S)
                    continue
                faults.seen[-1]["survivor_ended_wall_s"] = round(time.monotonic() - t0, 3)
                if code is None:
                    reason = (f"the {survivor} did not stop within {peer_timeout_s + KILL_MARGIN_S:g} s of the "
                              f"injected kill of the {killed}")
                    rc = exit_codes.TOOL_ERROR
                elif code == 0:
                    reason = f"the {killed} was killed (injected fault) and the {survivor} completed"
                    rc = exit_codes.TOOL_ERROR
                else:
                    reason = (f"the {survivor} exited with code {code} ({exit_codes.meaning(code)}) after the "
                              f"injected kill of the {killed}")
                    rc = _failure_code(code)
                print(f"flexarm run: error: {reason}; stopping the run", file=sys.stderr)
                break
            failed = [n for n, c in codes.items() if c not in (None, 0)]
            if failed:
                name = failed[0]
                code = codes[name]
                assert code is not None
                reason = f"the {name} exited with code {code} ({exit_codes.meaning(code)})"
                for other in faults.stalled_now():
                    reason += f" while the {other} was stalled (injected fault)"
                for other in faults.down:
                    reason += f" while the {other} was down for its restart (injected fault)"
                for other in faults.restarted():
                    if other not in faults.down:
                        reason += f" after the injected restart of the {other}"
                print(f"flexarm run: error: {reason}; stopping the run", file=sys.stderr)
                rc = _failure_code(code)
                break
            if codes.get("plant") == 0:
                firmware = procs["firmware"]
                try:  # the firmware stops on the plant's STOP message
                    firmware.wait(3.0)
                except subprocess.TimeoutExpired:
                    reason = "the firmware did not stop after the plant finished"
                    print(f"flexarm run: error: {reason}", file=sys.stderr)
                    rc = exit_codes.TOOL_ERROR
                else:
                    if firmware.returncode != 0:
                        reason = (f"the firmware exited with code {firmware.returncode} "
                                  f"({exit_codes.meaning(firmware.returncode)})")
                        rc = _failure_code(firmware.returncode)
                break
            if time.monotonic() - t0 > wall_limit_s:
                reason = f"run exceeded {wall_limit_s:.0f} s of wall time"
                print(f"flexarm run: error: {reason}", file=sys.stderr)
                rc = exit_codes.TOOL_ERROR
                break
            time.sleep(POLL_S)
    finally:
        for p in procs.values():
            stop(p)
        if result is not None:
            codes = {name: p.returncode for name, p in procs.items() if p.returncode is not None}
            outcome: dict[str, object] = {"exit_codes": codes, "reason": reason, "exit_code": rc}
            if process_faults:
                outcome["process_faults"] = faults.seen
            write_result(result, outcome)
    return rc


RESULT_RESERVE = 4096  # bytes: the result file is padded to this size (still JSON)


def write_result(path: Path, value: dict[str, object]) -> None:
    """The result, padded to RESULT_RESERVE bytes and written in place when the file exists:
    `flexarm run` creates it before the run, so that the outcome of a run that filled the disk
    still fits in the blocks it reserved."""
    text = json.dumps(value).ljust(RESULT_RESERVE - 1) + "\n"
    try:
        with open(path, "r+" if path.exists() else "w", encoding="utf-8") as f:
            f.write(text)
    except OSError as e:
        print(f"flexarm run: error: {path}: cannot write the run's result ({e.strerror or e})", file=sys.stderr)


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(description="internal: supervise one SIL run (see `flexarm run`)")
    ap.add_argument("--spec", type=Path, required=True, help="JSON with plant, firmware argv and wall limit")
    ap.add_argument("--setup-netns", action="store_true", help="configure lo for multicast first")
    ap.add_argument("--result", type=Path, help="write the processes' exit codes and the reason here (JSON)")
    args = ap.parse_args(argv)
    spec = json.loads(args.spec.read_text())
    if args.setup_netns:
        setup_loopback_multicast()
    flooders = start_flooders(spec.get("floods", []))
    # The live view's listener (view/listen.py): it only subscribes; its pipe leads out of the namespace.
    listeners = [subprocess.Popen(v["argv"], pass_fds=(int(v["fd"]),)) for v in spec.get("listeners", [])]
    try:
        with contextlib.ExitStack() as stack:
            plant: list[str] = spec["plant"]
            fds: tuple[int, ...] = ()
            if spec.get("progress"):
                from ..progress import progress_pipe
                fd = stack.enter_context(progress_pipe(spec["progress"]["label"], spec["progress"]["duration_s"]))
                plant, fds = [*plant, "--progress-fd", str(fd)], (fd,)
            return supervise(plant, spec["firmware"], float(spec["wall_limit_s"]), args.result,
                             spec.get("process_faults"), float(spec.get("peer_timeout_s", PEER_TIMEOUT_S)), fds)
    finally:
        stop_beside(flooders + listeners)


FLOODERS_LISTENING_S = 10.0  # the longest the processes wait for the flooders to listen


def start_flooders(floods: list[dict[str, Any]]) -> list[subprocess.Popen[bytes]]:
    """[[faults.flood]]: one flooder (flexarm_py/supervisor/flood.py) per entry, in this namespace,
    started before the processes: they start once every flooder hears its channel (its line
    `listening`), so that a foreign flood captures the run's first messages, or after
    FLOODERS_LISTENING_S. Each writes its record file when its flood ends or it is stopped."""
    from .flood import LISTENING

    procs = [subprocess.Popen([sys.executable, "-m", "flexarm_py.supervisor.flood", "--flood", json.dumps(f)],
                              stdout=subprocess.PIPE) for f in floods]
    until = time.monotonic() + FLOODERS_LISTENING_S
    for p in procs:
        assert p.stdout is not None
        ready, _, _ = select.select([p.stdout], [], [], max(0.0, until - time.monotonic()))
        line = p.stdout.readline() if ready else b""
        if line.strip() != LISTENING.encode():
            print(f"flexarm run: warning: a flooder did not say it listens within {FLOODERS_LISTENING_S:.0f} s "
                  "(its record says why)", file=sys.stderr)
    return procs


def stop_beside(procs: list[subprocess.Popen[bytes]]) -> None:
    """Stops what ran beside the run once it is over (SIGTERM): the flooders still sending (each
    writes its record), the live view's listener (it writes its counts)."""
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
    for p in procs:
        try:
            p.wait(GRACE_S)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


if __name__ == "__main__":
    sys.exit(main())
