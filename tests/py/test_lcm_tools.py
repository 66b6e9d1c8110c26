"""`tools/flexarm lcm logger|spy` (tools/flexarm_py/commands/lcm.py): the logger records, in a named
namespace made by `tools/flexarm netns up`, what is published on its URL and nothing of another
URL, and stops on SIGINT with its log whole; lcm-spy, with no display, finds every project type
on its class path (its own "Found N LCM types") and then fails only for the display
(java.awt.HeadlessException): the GUI itself is not tested.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Iterator

import pytest

from support.paths import FRONT_DOOR, LCM_PY, REPO
OTHER_URL = "udpm://239.255.76.99:7699?ttl=0"

lcm = pytest.importorskip("lcm")


def flexarm(*args: str, timeout: float = 300, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, str(FRONT_DOOR), *args], capture_output=True, text=True, timeout=timeout,
                          env=env)


def test_help() -> None:
    r = flexarm("lcm", "--help")
    assert r.returncode == 0 and "logger" in r.stdout and "spy" in r.stdout
    for tool in ("logger", "spy"):
        h = flexarm("lcm", tool, "--help")
        assert h.returncode == 0 and f"usage: flexarm lcm {tool}" in h.stdout and "--netns" in h.stdout
    assert flexarm("lcm").returncode == 2  # a tool is required


def test_an_unknown_namespace_is_one_line_and_exit_2() -> None:
    r = flexarm("lcm", "logger", "--netns", "flexarm-no-such-ns")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert [ln for ln in r.stderr.splitlines() if ln.startswith("flexarm: error:")] == [
        "flexarm: error: network namespace 'flexarm-no-such-ns' does not exist (tools/flexarm netns up flexarm-no-such-ns)"]


@pytest.fixture
def netns() -> Iterator[str]:
    name = f"flexarm-lcmtest-{os.getpid()}"
    up = flexarm("netns", "up", name, timeout=60)
    if up.returncode != 0:
        pytest.skip(f"cannot create a named network namespace: {up.stderr.strip()}")
    try:
        yield name
    finally:
        flexarm("netns", "down", name, timeout=60)


PUBLISH = """
import sys, time
import lcm, flexarm
lc = lcm.LCM(sys.argv[1])
for tick in map(int, sys.argv[2:]):
    m = flexarm.sensor_sample_t()
    m.tick = tick
    m.joint_angle = [0.5, -0.25, float(tick)]
    lc.publish("FLEXARM_SAMPLE", m.encode())
    time.sleep(0.02)
"""


def _publish(netns: str, url: str, ticks: range) -> None:
    r = subprocess.run(["ip", "netns", "exec", netns, sys.executable, "-c", PUBLISH, url, *map(str, ticks)],
                       capture_output=True, text=True, timeout=60, env={**os.environ, "PYTHONPATH": str(LCM_PY)})
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize("url", [None, OTHER_URL])
def test_the_logger_records_its_url_in_a_named_namespace(tmp_path: Path, netns: str, url: str | None) -> None:
    """Messages on the run's URL (network.LCM_URL) and on another group: the logger records those of
    its URL (the run's by default, --url) only."""
    log = tmp_path / "spy.lcmlog"
    p = subprocess.Popen([sys.executable, str(FRONT_DOOR), "lcm", "logger", "--netns", netns,
                          *(["--url", url] if url else []), "--", str(log)],
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 120  # the front door may first check the venv and the build
        while not log.exists() and p.poll() is None and time.monotonic() < deadline:
            time.sleep(0.1)
        assert log.exists(), "lcm-logger never opened its log"
        time.sleep(0.5)  # subscribed after opening the file
        _publish(netns, OTHER_URL, range(100, 103))
        _publish(netns, "udpm://239.255.76.67:7667?ttl=0", range(5))
        time.sleep(0.5)
    finally:
        p.send_signal(signal.SIGINT)  # the process is lcm-logger itself by now (exec, ip netns exec)
        out, _ = p.communicate(timeout=30)
    assert p.returncode == 0, out
    events = list(lcm.EventLog(str(log), "r"))
    sys.path.insert(0, str(LCM_PY))
    import flexarm  # the generated types

    samples = [flexarm.sensor_sample_t.decode(e.data) for e in events]
    ticks = list(range(100, 103)) if url else list(range(5))
    assert [e.channel for e in events] == ["FLEXARM_SAMPLE"] * len(ticks)
    assert [s.tick for s in samples] == ticks and list(samples[-1].joint_angle) == [0.5, -0.25, float(ticks[-1])]


@pytest.mark.skipif(shutil.which("java") is None or shutil.which("javac") is None, reason="no JDK")
def test_spy_finds_every_project_type_and_fails_only_on_the_missing_display() -> None:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["LCM_JVM_OPT"] = "-Djava.awt.headless=true -Xmx128m"
    r = flexarm("lcm", "spy", env=env, timeout=300)
    out = r.stdout + r.stderr
    n_types = len(list((REPO / "lcm_types").glob("*.lcm")))
    assert f"Found {n_types} LCM types" in out, out[-3000:]  # lcm-spy's class discovery, over CLASSPATH
    assert "java.awt.HeadlessException" in out and r.returncode != 0, out[-3000:]
    assert "ClassNotFoundException" not in out and "flexarm/" not in out.split("Found")[0], out[-3000:]
