"""The SIL run harness of the tests: processes run with a timeout (their process group killed
on expiry, ours only), `tools/flexarm` and `flexarm run` as the tests call them, scripts in a
private network namespace, the metrics every run has and the paper's bounds, and the paper
configuration with values replaced."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional

import pytest

from support.netns import NETNS_SETUP, netns_problem
from support.paths import FIRMWARE, FRONT_DOOR, LCM_PY, PLANT, REPO

INJECT = Path(__file__).resolve().parent / "sil_inject.py"
PIN = (os.cpu_count() or 1) >= 2  # as `flexarm run`: plant on CPU 0, firmware on CPU 1


NETNS_PROBLEM = netns_problem()
needs_netns = pytest.mark.skipif(NETNS_PROBLEM is not None,
                                 reason=f"no private network namespace here: {NETNS_PROBLEM}")


@dataclass
class Proc:
    rc: int
    stdout: str
    stderr: str
    elapsed_s: float


def run_argv(argv: list[str], timeout: float, env: Optional[dict[str, str]] = None) -> Proc:
    """Runs argv in its own session; on timeout kills that process group (ours only)."""
    t0 = time.monotonic()
    p = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env={**os.environ, **(env or {})}, start_new_session=True)
    try:
        out, err = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        out, err = p.communicate()
        pytest.fail(f"{argv[:3]}... did not finish within {timeout} s\nstdout:\n{out}\nstderr:\n{err}")
    return Proc(p.returncode, out, err, time.monotonic() - t0)


def netns_name(kind: str) -> str:
    """A name for a named network namespace a test creates (`tools/flexarm netns up`): unique to
    this pytest process, so that two suites on one machine (a CI run beside a developer's) never
    share a namespace and hear each other's runs."""
    return f"flexarm-{kind}-{os.getpid()}"


def front_door(*args: str, timeout: float = 300) -> Proc:
    return run_argv([sys.executable, str(FRONT_DOOR), *args], timeout)


def in_netns(script: str, timeout: float = 60, **env: str) -> Proc:
    """Runs a sh script inside a fresh private network namespace with lo multicast set up.
    Environment: PLANT, FIRMWARE, PY (this python), INJECT, LCM_PY, PCPU/FCPU (--cpu flags)."""
    base = {"PLANT": str(PLANT), "FIRMWARE": str(FIRMWARE), "PY": sys.executable, "INJECT": str(INJECT),
            "LCM_PY": str(LCM_PY), "PCPU": "--cpu 0" if PIN else "", "FCPU": "--cpu 1" if PIN else ""}
    return run_argv(["unshare", "-n", "sh", "-c", NETNS_SETUP + script], timeout, {**base, **env})


def script_values(out: str) -> dict[str, list[str]]:
    """`KEY v1 v2` lines printed by a netns script."""
    vals: dict[str, list[str]] = {}
    for line in out.splitlines():
        parts = line.split()
        if parts and parts[0].isupper():
            vals[parts[0]] = parts[1:]
    return vals


@dataclass
class SilRun:
    dir: Path
    metrics: dict[str, Any]
    proc: Proc

    @property
    def log(self) -> Path:
        return self.dir / "run.lcmlog"


def flexarm_run(out: Path, *args: str) -> SilRun:
    r = front_door("run", "--out", str(out), "--no-report", *args)
    assert r.rc == 0, (
        f"flexarm run {' '.join(args)} failed (exit {r.rc}) after {r.elapsed_s:.1f} s:\n{r.stderr[-4000:]}")
    assert "Traceback" not in r.stderr, r.stderr
    print(f"flexarm run {' '.join(args)}: {r.elapsed_s:.1f} s wall")
    return SilRun(out, json.loads((out / "metrics.json").read_text()), r)


def run_beside(kind: str, script: str, script_args: list[str], run_dir: Path, *run_args: str,
               timeout: float = 120) -> tuple[SilRun, str]:
    """A `flexarm run` in a named namespace (netns_name(kind)) with a Python script beside it,
    started first and saying "ready" once it listens: the run and the script's stdout. The
    script must end by itself, with exit 0; the namespace is removed afterwards."""
    name = netns_name(kind)
    up = front_door("netns", "up", name, timeout=60)
    if up.rc != 0:
        pytest.skip(f"cannot create a named network namespace: {up.stderr.strip()}")
    p: Optional[subprocess.Popen[str]] = None
    try:
        path = run_dir.parent / f"{kind}.py"
        path.write_text(script)
        p = subprocess.Popen(["ip", "netns", "exec", name, sys.executable, str(path), *script_args],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert p.stdout is not None and p.stdout.readline().strip() == "ready", p.stderr
        run = flexarm_run(run_dir, *run_args, "--netns", name)
        out, err = p.communicate(timeout=timeout)
        assert p.returncode == 0, err
    finally:
        if p is not None and p.poll() is None:
            p.kill()
            p.communicate()
        front_door("netns", "down", name, timeout=60)
    return run, out


REQUIRED: dict[str, dict[str, int]] = {  # key -> 1 (a number) or the length of a list
    "tracking": {"pos_rms_mm": 1, "pos_max_mm": 1, "att_rms_mrad": 1, "att_max_mrad": 1, "t_settle_1mm_s": 1},
    "vibration": {"eta1_rms_mm": 1, "eta1_max_mm": 1, "eta2_rms_mm": 1},
    "grasp": {"fg_mean_N": 1, "fg_std_N": 1},
    "effort": {"tau_rms_Nm": 3, "tau_tv_Nm_per_s": 1, "fm_rms_N": 2},
    "momentum_drift": {"linear": 1, "angular": 1},
    "timing": {"exec_us_p50": 1, "exec_us_p99": 1, "exec_us_max": 1, "cycle_slips": 1, "deadline_misses": 1},
    "transport": {"sent": 1, "received": 1, "rejected": 1, "lost": 1},
}


def check_required_keys(m: dict[str, Any]) -> None:
    for group, keys in REQUIRED.items():
        assert isinstance(m.get(group), dict), f"metrics.json has no {group!r}"
        for k, width in keys.items():
            v = m[group].get(k)
            if width == 1:
                assert isinstance(v, (int, float)) and not isinstance(v, bool) and v == v, f"{group}.{k} = {v!r}"
            else:
                assert isinstance(v, list) and len(v) == width and all(isinstance(x, (int, float)) for x in v), \
                    f"{group}.{k} = {v!r}"
    for k in ("cycle_slips", "deadline_misses"):
        assert isinstance(m["timing"][k], int), m["timing"]
    for k in REQUIRED["transport"]:
        assert isinstance(m["transport"][k], int), m["transport"]
    assert isinstance(m.get("realtime_factor"), (int, float)) and m["realtime_factor"] > 0
    assert isinstance(m.get("ticks"), int)
    assert re.fullmatch(r"[0-9a-f]{64}", m.get("log_digest", "")), m.get("log_digest")
    assert isinstance(m.get("configuration"), dict)


def check_paper_bounds(m: dict[str, Any]) -> None:
    """The paper scenario's bounds of the in-process harness (also used over CAN)."""
    tr, vb, gr, md = m["tracking"], m["vibration"], m["grasp"], m["momentum_drift"]
    assert tr["pos_max_after_0p6s_mm"] < 1.0, tr
    assert 0.0 < tr["t_settle_1mm_s"] < 0.6, tr
    assert 0 < tr["pos_rms_mm"] <= tr["pos_max_mm"] < 1.0, tr
    assert gr["fg_min_after_1s_N"] > 9.8 and gr["fg_max_after_1s_N"] < 10.2, gr
    assert abs(gr["fg_mean_N"] - 10.0) < 0.05 and 0 < gr["fg_std_N"] < 0.1, gr
    # AVSC on: first mode RMS ~0.018 mm (AVSC off gives ~0.8 mm, README).
    assert 0 < vb["eta1_rms_mm"] < 0.1 and vb["eta1_max_mm"] < 0.2, vb
    assert 0 <= md["linear"] < 1e-8 and 0 <= md["angular"] < 1e-8, md


PAPER = REPO / "config" / "paper.toml"


def config_with(path: Path, changes: dict[str, str]) -> Path:
    """The paper configuration with `section.key` values replaced (each must exist)."""
    section, seen, lines = "", set(), []
    for line in PAPER.read_text().splitlines():
        m = re.match(r"\[([^\]]+)\]", line)
        if m:
            section = m.group(1)
        k = re.match(r"(\w+)\s*=", line)
        full = f"{section}.{k.group(1)}" if k else ""
        if full in changes:
            line = f"{k.group(1)} = {changes[full]}" if k else line
            seen.add(full)
        lines.append(line)
    assert seen == set(changes), f"not in {PAPER}: {set(changes) - seen}"
    path.write_text("\n".join(lines) + "\n")
    return path
