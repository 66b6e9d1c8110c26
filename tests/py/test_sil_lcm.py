"""Tests of the SIL over LCM: `tools/flexarm run` (supervisor tools/flexarm_py/supervisor/supervise.py) and the
two processes it starts, build/release/plant_sil/flexarm_plant_sil and
build/release/firmware/flexarm_firmware.

- lockstep 10 s: the paper bounds, the required metrics keys, transport counters, and bit
  identity with the in-process `tools/flexarm sim` (log_digest and, independently of the
  digest code, the sample and command messages one by one);
- the run log: python lcm.EventLog, run info of both processes, lcm-logplayer;
- real time 3 s;
- faults: a missing peer, a peer killed mid-run, the supervisor when a child dies or when it
  is terminated, bad messages on the bus (published by tests/py/support/sil_inject.py inside the
  test's namespace), bad configuration and arguments.

Every run happens inside a private network namespace that the test (or `flexarm run`)
creates with `unshare -n`, with lo up and multicast routed over it (docs/sil.md):
no traffic leaves it. Skipped as a whole when `unshare -n` does not work.
"""

from __future__ import annotations

import hashlib
import importlib
import json
import os
import re
import shutil
import signal
import struct
import subprocess
import sys
import sysconfig
import time
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

from flexarm_py.supervisor import network
from support.paths import BUILD_DIR, LCM_PY, REPO
from support.sil import (NETNS_PROBLEM, Proc, SilRun, check_paper_bounds, check_required_keys, flexarm_run, front_door,
                         in_netns, needs_netns, run_argv, script_values)

GAIN_HEADER = BUILD_DIR / "generated" / "avsc_gain_generated.hpp"
LOGPLAYER = Path(sysconfig.get_paths()["platlib"]) / "bin" / "lcm-logplayer"

URL = network.LCM_URL
SAMPLE, COMMAND, TRUTH, RUN_INFO = "FLEXARM_SAMPLE", "FLEXARM_COMMAND", "FLEXARM_TRUTH", "FLEXARM_RUN_INFO"
TICKS_10S = 10_000
PEER_TIMEOUT_S = 0.5

# --- helpers --------------------------------------------------------------------------------


def read_events(path: Path, lcm: ModuleType) -> list[tuple[str, bytes]]:
    log = lcm.EventLog(str(path), "r")
    try:
        return [(ev.channel, ev.data) for ev in log]
    finally:
        log.close()


def complete_events(path: Path) -> tuple[int, int]:
    """(complete events, bytes after the last complete one), walking the lcm-logger format:
    per event, magic 0xEDA1DA01, event number (int64), timestamp (int64), channel length and
    data length (int32), channel, data; big endian."""
    raw = path.read_bytes()
    off = n = 0
    while off + 28 <= len(raw):
        magic, _num, _ts, clen, dlen = struct.unpack(">IqqII", raw[off:off + 28])
        assert magic == 0xEDA1DA01, f"{path}: bad event magic at byte {off}"
        if off + 28 + clen + dlen > len(raw):
            break
        off += 28 + clen + dlen
        n += 1
    return n, len(raw) - off


def compiled_gain_hash() -> str:
    h = re.search(r"kAvscDesignHash\s*=\s*0x([0-9a-fA-F]{16})ull", GAIN_HEADER.read_text())
    assert h, f"no kAvscDesignHash in {GAIN_HEADER}"
    return h.group(1).lower()


# --- fixtures -------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def lcm_module() -> ModuleType:
    import lcm  # the venv's wheel
    return lcm


@pytest.fixture(scope="module")
def lcm_types() -> ModuleType:
    if not (LCM_PY / "flexarm" / "__init__.py").is_file():
        pytest.fail(f"no generated LCM python package under {LCM_PY}")
    if str(LCM_PY) not in sys.path:
        sys.path.insert(0, str(LCM_PY))
    return importlib.import_module("flexarm")


@pytest.fixture(scope="module")
def sil(tmp_path_factory: pytest.TempPathFactory) -> SilRun:
    """`tools/flexarm run --duration 10 --out D --no-report`: the paper scenario, lockstep."""
    if NETNS_PROBLEM:
        pytest.skip(NETNS_PROBLEM)
    return flexarm_run(tmp_path_factory.mktemp("sil") / "a", "--duration", "10")


@pytest.fixture(scope="module")
def sil_again(tmp_path_factory: pytest.TempPathFactory) -> SilRun:
    if NETNS_PROBLEM:
        pytest.skip(NETNS_PROBLEM)
    return flexarm_run(tmp_path_factory.mktemp("sil") / "b", "--duration", "10")


@pytest.fixture(scope="module")
def sim(tmp_path_factory: pytest.TempPathFactory) -> SilRun:
    """`tools/flexarm sim --duration 10`: the in-process reference."""
    out = tmp_path_factory.mktemp("sim") / "ref"
    r = front_door("sim", "--duration", "10", "--out", str(out))
    assert r.rc == 0, f"flexarm sim failed (exit {r.rc}):\n{r.stderr}"
    return SilRun(out, json.loads((out / "metrics.json").read_text()), r)


# --- 1. lockstep metrics --------------------------------------------------------------------


@needs_netns
def test_lockstep_metrics_have_the_required_keys(sil: SilRun) -> None:
    m = sil.metrics
    check_required_keys(m)
    assert m["ticks"] == TICKS_10S
    c = m["configuration"]
    assert (c["mode"], c["transport"], c["clock"]) == ("sil", "lcm", "lockstep"), c
    assert (c["controller"], c["switching"], c["avsc"]) == ("ntsmc", "fuzzy", "on"), c
    assert c["ntsmc_regularized"] is True and c["duration_s"] == 10.0, c
    assert m["log_digest"][:16] in sil.proc.stdout  # the summary names the run
    t = m["timing"]
    assert 0 < t["exec_us_p50"] <= t["exec_us_p99"] <= t["exec_us_max"], t


@needs_netns
def test_lockstep_meets_the_in_process_bounds(sil: SilRun) -> None:
    check_paper_bounds(sil.metrics)



@needs_netns
def test_lockstep_transport_counts_every_message(sil: SilRun) -> None:
    tp, n = sil.metrics["transport"], sil.metrics["ticks"]
    assert tp["sent"] == tp["received"] == 2 * n, tp
    assert tp["rejected"] == 0 and tp["lost"] == 0, tp
    assert tp.get("command_stale_ticks", 0) == 0, tp
    fw = json.loads((sil.dir / "firmware_stats.json").read_text())
    pl = json.loads((sil.dir / "plant_stats.json").read_text())
    assert fw["cycles"] == fw["samples_received"] == fw["commands_sent"] == n, fw
    assert pl["samples_sent"] == pl["commands_received"] == pl["ticks"] == n, pl
    assert fw["last_tick"] == n - 1 and fw["publish_failures"] == 0, fw


# --- 2. bit identity with the in-process run ------------------------------------------------

def without_identity(data: bytes) -> bytes:
    """The payload with run_id and epoch (the 12 bytes after LCM's type hash) and the closing
    CRC-32 (4 bytes, over them too) zeroed."""
    return data[:8] + bytes(12) + data[20:-4] + bytes(4)


def digest_of(events: list[tuple[str, bytes]]) -> str:
    """log_digest as defined in the docstring of tools/flexarm_py/logs/lcmlog.py, written anew."""
    sha = hashlib.sha256()
    for ch, data in events:
        if ch in (SAMPLE, COMMAND):
            sha.update(ch.encode() + b"\0" + len(data).to_bytes(4, "big") + without_identity(data))
    return sha.hexdigest()


@needs_netns
def test_lockstep_digest_equals_sim_and_a_second_run(sil: SilRun, sil_again: SilRun, sim: SilRun,
                                                       lcm_module: ModuleType) -> None:
    d = sil.metrics["log_digest"]
    assert d == sim.metrics["log_digest"], "SIL lockstep and in-process logs differ"
    assert d == sil_again.metrics["log_digest"], "two identical SIL runs differ"
    assert digest_of(read_events(sil.log, lcm_module)) == d
    assert digest_of(read_events(sim.dir / "sim.lcmlog", lcm_module)) == d


def _loop_messages(events: list[tuple[str, bytes]], channel: str, decoder: Any) -> list[tuple[int, bytes]]:
    out = []
    for ch, data in events:
        if ch == channel:
            msg = decoder.decode(data)
            assert msg.encode() == data, f"{channel}: decode/encode of the python type changes the bytes"
            out.append((msg.tick, data))
    return out


@needs_netns
def test_lockstep_messages_are_byte_identical_to_sim(sil: SilRun, sim: SilRun, lcm_module: ModuleType,
                                                      lcm_types: ModuleType) -> None:
    ev_sil = read_events(sil.log, lcm_module)
    ev_sim = read_events(sim.dir / "sim.lcmlog", lcm_module)
    for ch, typ in ((SAMPLE, lcm_types.sensor_sample_t), (COMMAND, lcm_types.actuator_cmd_t),
                    (TRUTH, lcm_types.plant_truth_t)):
        a, b = _loop_messages(ev_sil, ch, typ), _loop_messages(ev_sim, ch, typ)
        assert [t for t, _ in a] == list(range(TICKS_10S)), f"SIL {ch}: ticks are not 0..{TICKS_10S - 1} in order"
        assert [t for t, _ in b] == list(range(TICKS_10S)), f"sim {ch}: ticks are not 0..{TICKS_10S - 1} in order"
        for (tick, x), (_, y) in zip(a, b):
            if ch != TRUTH:  # who sent it differs (the run's identity, the harness's none), not what
                x, y = without_identity(x), without_identity(y)
            if x != y:
                mx, my = typ.decode(x), typ.decode(y)
                diff = [f for f in typ.__slots__ if getattr(mx, f) != getattr(my, f)]
                pytest.fail(f"{ch} tick {tick}: SIL and sim differ in {diff}")
    # Interleaving: sample k, then command k (the order the digest depends on).
    seq_sil = [ch for ch, _ in ev_sil if ch in (SAMPLE, COMMAND)]
    assert seq_sil == [SAMPLE, COMMAND] * TICKS_10S
    assert seq_sil == [ch for ch, _ in ev_sim if ch in (SAMPLE, COMMAND)]


@needs_netns
def test_lockstep_figures_equal_the_in_process_ones(sil: SilRun, sim: SilRun) -> None:
    for group in ("tracking", "vibration", "grasp", "effort", "momentum_drift", "ticks"):
        assert sil.metrics[group] == sim.metrics[group], group


# --- 3. the run log -------------------------------------------------------------------------

def run_infos(events: list[tuple[str, bytes]], lcm_types: ModuleType) -> list[Any]:
    return [lcm_types.run_info_t.decode(d) for ch, d in events if ch == RUN_INFO]


@needs_netns
def test_run_log_begins_with_run_info_and_has_the_firmware_s(sil: SilRun, lcm_module: ModuleType,
                                                              lcm_types: ModuleType) -> None:
    events = read_events(sil.log, lcm_module)
    assert events[0][0] == RUN_INFO, f"the log begins with {events[0][0]}"
    infos = run_infos(events, lcm_types)
    commit = sil.metrics["configuration"]["git_commit"]
    assert re.fullmatch(r"[0-9a-f]{40}(-dirty)?", commit), commit
    plant = lcm_types.run_info_t.decode(events[0][1])
    assert plant.role.startswith("plant") and "clock=lockstep" in plant.role, plant.role
    assert plant.git_commit == commit and plant.tool_versions, (plant.git_commit, plant.tool_versions)
    # The plant runs no controller: the gain hash is the firmware's to report, not the plant's.
    assert plant.gain_hash == "", f"plant run info gain_hash {plant.gain_hash!r}"
    fw = [i for i in infos if i.role.startswith("firmware")]
    assert fw, f"no firmware run info in the log: {[i.role for i in infos]}"
    assert all(i.encode() == fw[0].encode() for i in fw), "the firmware's run infos differ"  # it may repeat it
    assert fw[0].role == "firmware clock=lockstep transport=lcm controller=ntsmc switching=fuzzy avsc=on regularized=true"
    assert fw[0].gain_hash == compiled_gain_hash() == sil.metrics["configuration"]["gain_hash"]
    assert fw[0].git_commit == commit and "lcm 1." in fw[0].tool_versions, fw[0].tool_versions
    assert plant.config_toml == fw[0].config_toml == ""  # built-in paper scenario: no file


@needs_netns
def test_run_info_carries_the_configuration_file(tmp_path: Path, lcm_module: ModuleType,
                                                 lcm_types: ModuleType) -> None:
    cfg = REPO / "config" / "paper.toml"
    run = flexarm_run(tmp_path / "cfg", "--duration", "3", "--config", str(cfg))
    infos = run_infos(read_events(run.log, lcm_module), lcm_types)
    text = cfg.read_text()
    roles = [i.role.split()[0] for i in infos]
    assert roles[0] == "plant" and "firmware" in roles and set(roles) == {"plant", "firmware"}, roles
    assert all(i.config_toml == text for i in infos)
    assert all(i.gain_hash == compiled_gain_hash() for i in infos if i.role.startswith("firmware"))
    assert run.metrics["configuration"]["config"] == str(cfg)


@needs_netns
def test_firmware_run_info_is_logged_when_the_firmware_starts_first(tmp_path: Path, lcm_module: ModuleType,
                                                                   lcm_types: ModuleType) -> None:
    """The firmware may boot before the plant listens (the peer timeout allows it; under CPU
    load `flexarm run` starts them in that order in effect). Its run info must still reach
    the log: metrics.json takes controller, switching, avsc and gain_hash from it."""
    r = in_netns('"$FIRMWARE" --peer-timeout 3 & F=$!\n'
                 'sleep 0.3\n'
                 '"$PLANT" --log "$D/run.lcmlog" --duration 0.5 --quiet; echo "PLANT $?"\n'
                 'wait $F; echo "FIRMWARE $?"\n', timeout=30, D=str(tmp_path))
    v = script_values(r.stdout)
    assert v.get("PLANT") == ["0"] and v.get("FIRMWARE") == ["0"], r.stdout + r.stderr
    roles = [i.role for i in run_infos(read_events(tmp_path / "run.lcmlog", lcm_module), lcm_types)]
    assert any(x.startswith("firmware") for x in roles), (
        f"the firmware's FLEXARM_RUN_INFO is missing from the log (run infos: {roles}): the firmware publishes "
        "it once at boot, before the plant is subscribed")


@needs_netns
def test_lcm_logplayer_plays_the_run_log(sil: SilRun, lcm_module: ModuleType) -> None:
    if not os.access(LOGPLAYER, os.X_OK):
        pytest.skip(f"no lcm-logplayer at {LOGPLAYER}")
    r = in_netns(f'exec "{LOGPLAYER}" -v -s 1000 -l "{URL}" "{sil.log}"\n', timeout=60)
    assert r.rc == 0, r.stderr
    played = re.findall(r"Channel (\S+)\s+size (\d+)", r.stdout)
    logged = [(ch, str(len(d))) for ch, d in read_events(sil.log, lcm_module)]
    assert played == logged, f"lcm-logplayer played {len(played)} events, EventLog read {len(logged)}"


# --- 4. real time ---------------------------------------------------------------------------

@needs_netns
def test_realtime_run_completes(tmp_path: Path) -> None:
    """10 s at 1 kHz with its timing figures (no jitter assertions: the machine is noisy)."""
    out = tmp_path / "rt"
    r = front_door("run", "--clock", "realtime", "--duration", "10", "--out", str(out))
    fw = (out / "firmware_stats.json").read_text() if (out / "firmware_stats.json").exists() else "(none)"
    assert r.rc == 0, f"realtime run failed (exit {r.rc}):\n{r.stderr[-2000:]}\nfirmware stats: {fw}"
    assert "Traceback" not in r.stderr
    m = json.loads((out / "metrics.json").read_text())
    check_required_keys(m)
    assert m["ticks"] == 10000, m["ticks"]
    assert m["configuration"]["clock"] == "realtime", m["configuration"]
    for key in ("exec_us_p50", "exec_us_p99", "exec_us_max", "wake_latency_us_p50", "wake_latency_us_p99"):
        assert m["timing"][key] > 0, m["timing"]
    assert 0.5 < m["realtime_factor"] < 1.5, m["realtime_factor"]
    assert 9.5 < r.elapsed_s < 90, r.elapsed_s
    # The report of a real-time run has the timing panel (histogram and time series).
    assert (out / "plots" / "timing.png").stat().st_size > 10_000
    assert "timing.png" in (out / "report.md").read_text()


# --- 5. faults ------------------------------------------------------------------------------

@needs_netns
@pytest.mark.parametrize("who, peer", [("plant", "firmware"), ("firmware", "plant")])
def test_a_process_alone_gives_up_naming_its_peer(tmp_path: Path, who: str, peer: str) -> None:
    exe = "$PLANT" if who == "plant" else "$FIRMWARE"
    extra = f'--log "{tmp_path}/x.lcmlog" --duration 1 ' if who == "plant" else ""
    r = in_netns(f'exec "{exe}" {extra}--peer-timeout {PEER_TIMEOUT_S}\n', timeout=30)
    assert r.rc == 3, f"exit {r.rc}: {r.stderr}"
    assert r.elapsed_s < PEER_TIMEOUT_S + 2.5, r.elapsed_s
    assert peer in r.stderr and "error" in r.stderr, r.stderr
    print(f"{who} alone: exit {r.rc} after {r.elapsed_s:.2f} s: {r.stderr.strip()}")


def kill_script(victim: str, clock: str) -> str:
    """Plant + firmware with short peer timeouts; SIGKILL `victim` after 1 s; print when
    the other one exits and how."""
    other = "F" if victim == "P" else "P"
    return (
        f'"$PLANT" --log "$D/run.lcmlog" --duration 60 --clock {clock} --peer-timeout {PEER_TIMEOUT_S} --quiet '
        f'--stats "$D/plant_stats.json" $PCPU 2>"$D/plant.err" & P=$!\n'
        f'"$FIRMWARE" --clock {clock} --peer-timeout {PEER_TIMEOUT_S} --stats "$D/firmware_stats.json" $FCPU '
        f'2>"$D/firmware.err" & F=$!\n'
        'sleep 1\n'
        f'kill -KILL ${victim}; echo "KILLED $(date +%s%N)"\n'
        f'wait ${other}; echo "OTHER $? $(date +%s%N)"\n'
        f'wait ${victim}; echo "VICTIM $?"\n')


def check_partial_log(path: Path, lcm_module: ModuleType, lcm_types: ModuleType) -> None:
    events = read_events(path, lcm_module)  # must not raise
    n_complete, tail = complete_events(path)
    assert len(events) == n_complete, f"EventLog read {len(events)} events, the file holds {n_complete} complete ones"
    samples = [lcm_types.sensor_sample_t.decode(d).tick for ch, d in events if ch == SAMPLE]
    assert len(samples) >= 300, f"only {len(samples)} samples logged"
    assert samples == list(range(len(samples)))
    print(f"{path.name}: {len(events)} events, {len(samples)} samples, {tail} bytes of a truncated last event "
          "(EventLog stops silently at the last complete event)")


@needs_netns
@pytest.mark.parametrize("clock", ["lockstep", "realtime"])
def test_plant_stops_when_the_firmware_is_killed(tmp_path: Path, clock: str, lcm_module: ModuleType,
                                                 lcm_types: ModuleType) -> None:
    r = in_netns(kill_script("F", clock), timeout=90, D=str(tmp_path))
    v = script_values(r.stdout)
    assert "KILLED" in v and "OTHER" in v, r.stdout + r.stderr
    rc, dt = int(v["OTHER"][0]), (int(v["OTHER"][1]) - int(v["KILLED"][0])) * 1e-9
    err = (tmp_path / "plant.err").read_text()
    assert rc == 3, f"plant exit {rc}: {err}"
    assert dt < PEER_TIMEOUT_S + 1.0, f"the plant took {dt:.2f} s to notice"
    assert "firmware" in err, err
    check_partial_log(tmp_path / "run.lcmlog", lcm_module, lcm_types)
    stats = json.loads((tmp_path / "plant_stats.json").read_text())
    assert 300 <= stats["samples_sent"] < stats["ticks"], stats
    print(f"{clock}: plant exit {rc} {dt:.2f} s after the kill: {err.strip()}")


@needs_netns
@pytest.mark.parametrize("clock", ["lockstep", "realtime"])
def test_firmware_stops_when_the_plant_is_killed(tmp_path: Path, clock: str, lcm_module: ModuleType,
                                                 lcm_types: ModuleType) -> None:
    r = in_netns(kill_script("P", clock), timeout=90, D=str(tmp_path))
    v = script_values(r.stdout)
    assert "KILLED" in v and "OTHER" in v, r.stdout + r.stderr
    rc, dt = int(v["OTHER"][0]), (int(v["OTHER"][1]) - int(v["KILLED"][0])) * 1e-9
    err = (tmp_path / "firmware.err").read_text()
    assert rc == 3, f"firmware exit {rc}: {err}"
    assert dt < PEER_TIMEOUT_S + 1.0, f"the firmware took {dt:.2f} s to notice"
    assert "plant" in err, err
    # The plant died by SIGKILL: its log ends wherever the last write stopped.
    check_partial_log(tmp_path / "run.lcmlog", lcm_module, lcm_types)
    print(f"{clock}: firmware exit {rc} {dt:.2f} s after the kill: {err.strip()}")


@needs_netns
def test_eventlog_reads_the_complete_prefix_of_a_truncated_log(sil: SilRun, tmp_path: Path,
                                                               lcm_module: ModuleType) -> None:
    """How python lcm.EventLog treats a torn tail (what a killed plant can leave): for a
    cut anywhere inside the last event it returns the complete events before it and stops,
    without an exception and without a partial event."""
    raw = sil.log.read_bytes()
    full = read_events(sil.log, lcm_module)
    n_last = len(full[-1][0]) + len(full[-1][1]) + 28
    for keep_of_last in (0, 5, 27, 28 + 3, n_last - 1):
        cut = tmp_path / "cut.lcmlog"
        cut.write_bytes(raw[:len(raw) - n_last + keep_of_last])
        assert read_events(cut, lcm_module) == full[:-1], f"cut {keep_of_last} bytes into the last event"


SPEC_CASES = {
    # name: (plant argv, firmware argv, max seconds)
    "firmware exits 7": (["sh", "-c", "echo $$ > {pid}; exec sleep 60"], ["sh", "-c", "sleep 1; exit 7"], 5.0),
    "plant exits 5": (["sh", "-c", "sleep 1; exit 5"], ["sh", "-c", "echo $$ > {pid}; exec sleep 60"], 5.0),
    "firmware dies, plant ignores SIGTERM": (
        ["sh", "-c", "trap '' TERM; echo $$ > {pid}; while :; do sleep 0.2; done"],
        ["sh", "-c", "sleep 1; kill -KILL $$"], 6.0),
}


@pytest.mark.parametrize("case", list(SPEC_CASES))
def test_supervisor_stops_the_run_when_a_child_dies(tmp_path: Path, case: str) -> None:
    plant, firmware, limit = SPEC_CASES[case]
    pid_file = tmp_path / "survivor.pid"
    fmt = [[a.replace("{pid}", str(pid_file)) for a in argv] for argv in (plant, firmware)]
    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps({"plant": fmt[0], "firmware": fmt[1], "wall_limit_s": 120}))
    r = run_argv([sys.executable, "-m", "flexarm_py.supervisor.supervise", "--spec", str(spec)], timeout=60,
             env={"PYTHONPATH": str(REPO / "tools")})
    assert r.rc != 0, r.stderr
    assert r.elapsed_s < limit, f"the supervisor took {r.elapsed_s:.1f} s"
    assert "exited with code" in r.stderr and "Traceback" not in r.stderr, r.stderr
    pid = int(pid_file.read_text())
    time.sleep(0.3)
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)  # the survivor was stopped (and reaped)
    print(f"{case}: supervisor exit {r.rc} after {r.elapsed_s:.2f} s: {r.stderr.strip()}")


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def test_supervisor_stops_its_children_when_terminated(tmp_path: Path) -> None:
    """SIGTERM to the supervisor (a CI timeout, `kill`) must not leave the plant and the
    firmware running on their own (flexarm_py/supervisor/supervise.py: "stops everything cleanly")."""
    pid_files = [tmp_path / "plant.pid", tmp_path / "firmware.pid"]
    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps({"plant": ["sh", "-c", f"echo $$ > {pid_files[0]}; exec sleep 60"],
                                "firmware": ["sh", "-c", f"echo $$ > {pid_files[1]}; exec sleep 60"],
                                "wall_limit_s": 120}))
    p = subprocess.Popen([sys.executable, "-m", "flexarm_py.supervisor.supervise", "--spec", str(spec)], stderr=subprocess.PIPE,
                         text=True, env={**os.environ, "PYTHONPATH": str(REPO / "tools")}, start_new_session=True)
    pids: list[int] = []
    try:
        t0 = time.monotonic()
        while not all(f.exists() and f.read_text().strip() for f in pid_files):
            assert time.monotonic() - t0 < 10 and p.poll() is None, "the supervisor did not start its children"
            time.sleep(0.05)
        pids = [int(f.read_text()) for f in pid_files]
        p.send_signal(signal.SIGTERM)
        p.wait(10)
        deadline = time.monotonic() + 3.0  # SIGTERM, then SIGKILL after the 2 s grace
        while any(_alive(x) for x in pids) and time.monotonic() < deadline:
            time.sleep(0.05)
        survivors = [x for x in pids if _alive(x)]
    finally:
        for x in pids:  # our own sleeps, by pid
            if _alive(x):
                os.kill(x, signal.SIGKILL)
        if p.poll() is None:
            p.kill()
        p.wait()
    assert p.returncode != 0
    assert not survivors, (f"supervisor exit {p.returncode}; children still running 3 s after it was terminated "
                           f"(pids {survivors}): the supervisor handles KeyboardInterrupt only, not SIGTERM")


# --- 6. bad messages on the bus -------------------------------------------------------------

@dataclass
class Injected:
    dir: Path
    proc: Proc
    rc: dict[str, int]
    sent: dict[str, int]
    firmware: dict[str, Any]
    plant: dict[str, Any]


def injected_run(d: Path, clock: str, duration: float, inject_args: str) -> Injected:
    """Plant + firmware in one namespace with sil_inject.py publishing bad messages."""
    r = in_netns(
        f'"$PY" "$INJECT" --lcm-py "$LCM_PY" --out "$D/injected.json" {inject_args} & I=$!\n'
        f'"$PLANT" --log "$D/run.lcmlog" --duration {duration} --clock {clock} --peer-timeout 1 --quiet '
        f'--stats "$D/plant_stats.json" $PCPU 2>"$D/plant.err" & P=$!\n'
        f'"$FIRMWARE" --clock {clock} --peer-timeout 1 --stats "$D/firmware_stats.json" $FCPU '
        f'2>"$D/firmware.err" & F=$!\n'
        'wait $I; echo "INJECT $?"; wait $P; echo "PLANT $?"; wait $F; echo "FIRMWARE $?"\n',
        timeout=90, D=str(d))
    v = script_values(r.stdout)
    rc = {k.lower(): int(v[k][0]) for k in ("INJECT", "PLANT", "FIRMWARE") if k in v}

    def load(name: str) -> dict[str, Any]:
        p = d / name
        return json.loads(p.read_text()) if p.exists() else {}
    return Injected(d, r, rc, load("injected.json"), load("firmware_stats.json"), load("plant_stats.json"))


def describe(x: Injected) -> str:
    errs = "".join(f"\n{n}: {(x.dir / n).read_text().strip()}" for n in ("plant.err", "firmware.err")
                   if (x.dir / n).exists())
    return (f"exit codes {x.rc}; injected {x.sent}\nfirmware stats {x.firmware}\nplant stats {x.plant}"
            f"{errs}\n{x.proc.stderr[-1500:]}")


@pytest.fixture(scope="module")
def injected_realtime(tmp_path_factory: pytest.TempPathFactory) -> Injected:
    if NETNS_PROBLEM:
        pytest.skip(NETNS_PROBLEM)
    # 1 s of injection (~200 bad messages, every ~5 ms at random phase) during a 3 s real-time run.
    return injected_run(tmp_path_factory.mktemp("inject_rt"), "realtime", 3.0,
                        "--commands --duration 1 --interval-ms 5")


@needs_netns
def test_bad_messages_are_not_fatal_in_real_time(injected_realtime: Injected) -> None:
    x = injected_realtime
    assert x.rc == {"inject": 0, "plant": 0, "firmware": 0}, describe(x)
    s = x.sent
    assert min(s["sample_garbage"], s["sample_nan"], s["sample_dup"], s["command_garbage"], s["command_dup"]) >= 20, s
    assert x.plant["ticks"] == x.plant["samples_sent"] == 3000, describe(x)
    assert x.firmware["last_tick"] == 2999, describe(x)
    # Every decodable sample reaches the firmware's handler; every undecodable one is rejected there.
    assert x.firmware["samples_received"] >= 3000 + s["sample_nan"] + s["sample_dup"], describe(x)
    assert x.firmware["rejected_samples"] >= s["sample_garbage"], describe(x)
    # The plant validates every command it receives: garbage and duplicates are all rejected.
    assert x.plant["commands_rejected"] >= s["command_garbage"] + s["command_dup"], describe(x)
    assert x.plant["commands_received"] > 0, describe(x)
    print(f"injected {s}: firmware rejected {x.firmware['rejected_samples']}, lost {x.firmware['lost_samples']}; "
          f"plant rejected {x.plant['commands_rejected']}")


@needs_netns
def test_every_invalid_sample_is_counted_as_rejected(injected_realtime: Injected) -> None:
    x = injected_realtime
    assert x.rc.get("firmware") == 0, describe(x)
    s = x.sent
    bad = s["sample_garbage"] + s["sample_nan"] + s["sample_dup"]
    assert x.firmware["rejected_samples"] >= bad, (
        f"{bad} invalid samples injected ({s['sample_garbage']} undecodable, {s['sample_nan']} NaN, "
        f"{s['sample_dup']} duplicates), firmware rejected_samples = {x.firmware['rejected_samples']}: a decodable "
        "bad sample that a newer sample replaces before the cycle validates it is counted nowhere\n" + describe(x))


@needs_netns
def test_metrics_of_a_log_with_bad_commands_end_without_a_traceback(injected_realtime: Injected) -> None:
    """The plant logs every command message it receives, rejected ones included. With another
    publisher on the bus (a shared `--netns`), `flexarm run` computes its metrics from such a
    log: that must give metrics or a FlexarmError (a message, exit 1), never a traceback."""
    x = injected_realtime
    assert x.sent.get("command_garbage", 0) > 0 and (x.dir / "run.lcmlog").is_file(), describe(x)
    tools = str(REPO / "tools")
    if tools not in sys.path:
        sys.path.insert(0, tools)
    from flexarm_py.errors import FlexarmError
    from flexarm_py.logs.lcmlog import read_log
    from flexarm_py.analysis.metrics import compute_metrics
    try:
        compute_metrics(read_log(x.dir / "run.lcmlog", BUILD_DIR))
    except FlexarmError:
        pass
    except Exception as e:  # noqa: BLE001 - the point of the test
        pytest.fail(f"read_log/compute_metrics raised {type(e).__name__}: {e} (an uncaught traceback in `flexarm run`)")


@needs_netns
def test_a_bad_sample_in_lockstep_is_not_fatal(tmp_path: Path) -> None:
    """Lockstep: a NaN sample or a duplicate of an old tick arriving next to sample k must be
    rejected without losing sample k (otherwise the plant waits for command k forever)."""
    x = injected_run(tmp_path, "lockstep", 30.0, "--kinds sample_nan,sample_dup --duration 0.3 --interval-ms 10")
    assert x.sent.get("sample_nan", 0) >= 5, describe(x)
    assert x.rc == {"inject": 0, "plant": 0, "firmware": 0}, describe(x)
    assert x.firmware["cycles"] == 30000 and x.firmware["lost_samples"] == 0, describe(x)


# --- 7, 8. bad configuration and arguments --------------------------------------------------

BAD_CONFIGS = {
    "unknown key": ("[scenario]\nbogus_key = 1\n", "bogus_key"),
    "unknown section": ("[bogus]\nx = 1\n", "bogus"),
    "a gain design of the wrong shape": ("[controller.lqr]\nW_diag = [60.0, 6.0, 6.0]\n", "W_diag"),
}


@needs_netns
@pytest.mark.parametrize("case", list(BAD_CONFIGS))
def test_bad_configuration_fails_clearly(tmp_path: Path, case: str) -> None:
    text, needle = BAD_CONFIGS[case]
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text)
    r = front_door("run", "--config", str(cfg), "--duration", "3", "--out", str(tmp_path / "out"), "--no-report",
                   timeout=120)
    assert r.rc != 0
    assert "Traceback" not in r.stderr, r.stderr
    assert needle in r.stderr and "flexarm: error:" in r.stderr, r.stderr
    assert not (tmp_path / "out" / "metrics.json").exists()


@pytest.mark.skipif(shutil.which("ip") is None, reason="`ip` (iproute2) not installed")
def test_missing_netns_fails_clearly(tmp_path: Path) -> None:
    r = front_door("run", "--netns", "doesnotexist", "--duration", "3", "--out", str(tmp_path / "o"), "--no-report",
                   timeout=120)
    assert r.rc != 0 and "Traceback" not in r.stderr, r.stderr
    assert "doesnotexist" in r.stderr and "namespace" in r.stderr, r.stderr


def test_too_short_duration_fails_clearly(tmp_path: Path) -> None:
    r = front_door("run", "--duration", "0.1", "--out", str(tmp_path / "o"), "--no-report", timeout=120)
    assert r.rc != 0 and "Traceback" not in r.stderr, r.stderr
    assert "--duration" in r.stderr, r.stderr
    assert not (tmp_path / "o").exists()


def test_help() -> None:
    r = front_door("run", "--help", timeout=60)
    assert r.rc == 0, r.stderr
    for opt in ("--clock", "--duration", "--config", "--out", "--netns", "--peer-timeout", "--no-report"):
        assert opt in r.stdout, opt
