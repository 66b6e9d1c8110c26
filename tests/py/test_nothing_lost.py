"""Nothing lost (docs/sil.md, "Start, stop, failure"; tools/flexarm_py/runs/directory.py):

- SIGTERM to either SIL process, over LCM and over CAN: it stops at a tick boundary with
  exit code INTERRUPTED, its stats file is whole JSON, the log has no torn event and holds the
  firmware's telemetry up to its last cycle; the peer stops (STOP, or peer lost);
- SIGINT to the whole `tools/flexarm run` (a Ctrl-C) or SIGTERM to it: exit INTERRUPTED,
  status.json "interrupted" with both processes' exit codes, their stats files written;
- a full disk (a 1 MiB tmpfs in a private mount namespace) ends the run with exit code IO and
  a message naming the log, and status.json says so; never a silently short log;
- a used --out is refused before anything runs; default run directories are unique; a failed
  run's status.json says why;
- metrics.json's counts reconcile with the events in the log and the processes' counters, for
  a short LCM run and a short CAN run.

Needs root (network and mount namespaces); skipped where they cannot be made.
"""

from __future__ import annotations

import json
import os
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Optional

import pytest

from support.netns import netns_problem  # noqa: E402
from support.paths import BUILD_DIR, FRONT_DOOR
from support.front_door import front_door
LCM_PY = Path(os.environ.get("FLEXARM_LCM_PY", BUILD_DIR / "lcm_gen" / "python"))
PLANT = BUILD_DIR / "plant_sil" / "flexarm_plant_sil"
FIRMWARE = BUILD_DIR / "firmware" / "flexarm_firmware"
SIM = BUILD_DIR / "plant_sil" / "flexarm_sim"

from flexarm_py import exit_codes  # noqa: E402

NETNS_SETUP = "ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo || exit 99\n"
_NETNS = netns_problem()
needs_netns = pytest.mark.skipif(_NETNS is not None, reason=f"no private network namespace: {_NETNS}")
_MOUNTNS = os.geteuid() != 0
needs_root = pytest.mark.skipif(_MOUNTNS, reason="a tmpfs in a private mount namespace needs root")


def sh(script: str, timeout: float, prefix: tuple[str, ...] = ("unshare", "-n"), **env: str) -> subprocess.CompletedProcess[str]:
    p = subprocess.Popen([*prefix, "sh", "-c", NETNS_SETUP + script], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, env={**os.environ, "PLANT": str(PLANT), "FIRMWARE": str(FIRMWARE), **env},
                         start_new_session=True)
    try:
        out, err = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        out, err = p.communicate()
        pytest.fail(f"script did not finish in {timeout} s:\n{out}\n{err}")
    return subprocess.CompletedProcess(p.args, p.returncode, out, err)


def values(out: str) -> dict[str, str]:
    return {ln.split()[0]: ln.split()[1] for ln in out.splitlines() if len(ln.split()) == 2 and ln.split()[0].isupper()}


def lcm_types() -> Any:
    if str(LCM_PY) not in sys.path:
        sys.path.insert(0, str(LCM_PY))
    import flexarm
    return flexarm


def raw_events(path: Path) -> list[tuple[str, bytes]]:
    """The log's complete events, walking the lcm-logger format; asserts no torn tail."""
    raw = path.read_bytes()
    off, events = 0, []
    while off + 28 <= len(raw):
        magic, _n, _t, clen, dlen = struct.unpack(">IqqII", raw[off:off + 28])
        assert magic == 0xEDA1DA01, f"{path}: bad magic at {off}"
        if off + 28 + clen + dlen > len(raw):
            break
        events.append((raw[off + 28:off + 28 + clen].decode(), raw[off + 28 + clen:off + 28 + clen + dlen]))
        off += 28 + clen + dlen
    assert off == len(raw), f"{path}: {len(raw) - off} bytes of a torn last event: the log was not closed"
    return events


def telemetry_ticks(events: list[tuple[str, bytes]]) -> list[int]:
    t = lcm_types()
    ticks: list[int] = []
    for ch, data in events:
        if ch == "FLEXARM_TELEMETRY":
            b = t.ctrl_telemetry_batch_t.decode(data)
            ticks += [r.tick for r in b.records[:b.count]]
    return ticks


def count(events: list[tuple[str, bytes]], channel: str) -> int:
    return sum(1 for ch, _ in events if ch == channel)




# --- SIGTERM to one process -------------------------------------------------------------------

@needs_netns
@pytest.mark.parametrize("transport", ["lcm", "can"])
@pytest.mark.parametrize("victim", ["plant", "firmware"])
def test_sigterm_stops_a_process_with_its_files_written(tmp_path: Path, victim: str, transport: str) -> None:
    v, o = ("P", "F") if victim == "plant" else ("F", "P")
    r = sh(f'"$PLANT" --transport {transport} --log "$D/run.lcmlog" --duration 60 --peer-timeout 1 --quiet '
           f'--stats "$D/plant_stats.json" 2>"$D/plant.err" & P=$!\n'
           f'"$FIRMWARE" --transport {transport} --peer-timeout 1 --stats "$D/firmware_stats.json" '
           f'2>"$D/firmware.err" & F=$!\n'
           f'sleep 1.5; kill -TERM ${v}\n'
           f'wait ${v}; echo "VICTIM $?"; wait ${o}; echo "OTHER $?"\n', timeout=60, D=str(tmp_path))
    vals = values(r.stdout)
    errs = {n: (tmp_path / f"{n}.err").read_text() for n in ("plant", "firmware")}
    assert int(vals["VICTIM"]) == exit_codes.INTERRUPTED, (r.stdout, errs)
    assert "interrupted" in errs[victim], errs
    fw = json.loads((tmp_path / "firmware_stats.json").read_text())
    pl = json.loads((tmp_path / "plant_stats.json").read_text())
    events = raw_events(tmp_path / "run.lcmlog")  # closed: no torn event
    ticks = telemetry_ticks(events)
    assert ticks and ticks == list(range(ticks[0], ticks[-1] + 1)), "telemetry records missing"
    # The firmware's last cycle is in the log: its last batch was flushed and logged.
    assert ticks[-1] == fw["last_tick"], (ticks[-1], fw["last_tick"])
    if victim == "plant":
        assert pl["exit_code"] == exit_codes.INTERRUPTED and "interrupted" in pl["exit_reason"], pl
        assert int(vals["OTHER"]) == exit_codes.OK, errs  # the plant's STOP
    else:
        assert pl["exit_code"] == exit_codes.PEER_LOST, pl
        assert int(vals["OTHER"]) == exit_codes.PEER_LOST, errs
    print(f"{transport}, SIGTERM to the {victim}: last telemetry tick {ticks[-1]}; "
          f"{len(events)} events; {errs[victim].strip()}")


def test_sigterm_stops_the_in_process_harness_with_its_log_whole(tmp_path: Path) -> None:
    p = subprocess.Popen([str(SIM), "--out", str(tmp_path), "--duration", "10000", "--quiet"],
                         stderr=subprocess.PIPE, text=True)
    # Stopped well before t = 145.7 s: there the paper scenario's drifting base brings the arm to a
    # joint rate out of its [safety.limits] range, and the flight cycle holds, then goes safe (no
    # controller record for those ticks). This machine reaches it in about a second.
    time.sleep(0.3)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=30)
    assert p.returncode == exit_codes.INTERRUPTED, err
    assert "interrupted by SIGTERM" in err, err
    events = raw_events(tmp_path / "sim.lcmlog")
    n = count(events, "FLEXARM_SAMPLE")
    assert n > 100 and count(events, "FLEXARM_COMMAND") == n == count(events, "FLEXARM_TRUTH")
    assert telemetry_ticks(events) == list(range(n)), "the last, partial telemetry batch is in the log"
    info = json.loads((tmp_path / "sim_info.json").read_text())
    assert info["exit_code"] == exit_codes.INTERRUPTED, info


# --- the front door interrupted ---------------------------------------------------------------

@needs_netns
@pytest.mark.parametrize("how", ["SIGINT to the process group (Ctrl-C)", "SIGTERM to tools/flexarm"])
def test_an_interrupted_run_says_so_and_keeps_its_files(tmp_path: Path, how: str) -> None:
    out = tmp_path / "run"
    p = subprocess.Popen([sys.executable, str(FRONT_DOOR), "run", "--duration", "60", "--no-report", "--out", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        t0 = time.monotonic()
        log = out / "run.lcmlog"
        while not (log.is_file() and log.stat().st_size > 500_000):
            assert p.poll() is None and time.monotonic() - t0 < 120, "the run did not start"
            time.sleep(0.05)
        if how.startswith("SIGINT"):
            os.killpg(p.pid, signal.SIGINT)
        else:
            p.send_signal(signal.SIGTERM)
        _, err = p.communicate(timeout=30)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    assert p.returncode == exit_codes.INTERRUPTED, err
    assert "Traceback" not in err, err
    status = json.loads((out / "status.json").read_text())
    assert status["status"] == "interrupted" and status["exit_code"] == exit_codes.INTERRUPTED, status
    assert status["finished_utc"] >= status["started_utc"]
    assert set(status["exit_codes"]) == {"plant", "firmware"}, status
    assert exit_codes.INTERRUPTED in status["exit_codes"].values(), status
    for name in ("plant_stats.json", "firmware_stats.json"):
        json.loads((out / name).read_text())
    raw_events(out / "run.lcmlog")
    assert not (out / "metrics.json").exists()
    print(f"{how}: {status}")


# --- a full disk ------------------------------------------------------------------------------

@needs_netns
@needs_root
def test_a_full_disk_ends_the_plant_with_an_io_error_naming_the_log(tmp_path: Path) -> None:
    disk = tmp_path / "disk"
    disk.mkdir()
    r = sh(f'mount -t tmpfs -o size=1m tmpfs "$DISK" || exit 98\n'
           f'"$PLANT" --log "$DISK/run.lcmlog" --duration 20 --peer-timeout 1 --quiet '
           f'--stats "$D/plant_stats.json" 2>"$D/plant.err" & P=$!\n'
           f'"$FIRMWARE" --peer-timeout 1 --stats "$D/firmware_stats.json" 2>"$D/firmware.err" & F=$!\n'
           f'wait $P; echo "PLANT $?"; wait $F; echo "FIRMWARE $?"\n',
           timeout=60, prefix=("unshare", "-m", "-n"), D=str(tmp_path), DISK=str(disk))
    assert r.returncode != 98, f"cannot mount a tmpfs: {r.stderr}"
    vals = values(r.stdout)
    err = (tmp_path / "plant.err").read_text()
    assert int(vals["PLANT"]) == exit_codes.IO, (r.stdout, err)
    assert f"{disk}/run.lcmlog" in err and "No space left on device" in err, err
    pl = json.loads((tmp_path / "plant_stats.json").read_text())
    assert pl["exit_code"] == exit_codes.IO and "run.lcmlog" in pl["exit_reason"], pl
    assert int(vals["FIRMWARE"]) == exit_codes.OK  # the plant still sent STOP
    print(err.strip())


@needs_netns
@needs_root
def test_a_full_disk_fails_the_run_and_its_status_says_why(tmp_path: Path) -> None:
    disk = tmp_path / "disk"
    disk.mkdir()
    r = subprocess.run(["unshare", "-m", "sh", "-c",
                        f'mount -t tmpfs -o size=1m tmpfs "{disk}" || exit 98\n'
                        f'"{sys.executable}" "{FRONT_DOOR}" run --duration 20 --no-report --out "{disk}/run"; rc=$?\n'
                        f'cp "{disk}/run/status.json" "{tmp_path}/status.json"; exit $rc\n'],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode != 98, f"cannot mount a tmpfs: {r.stderr}"
    assert r.returncode == exit_codes.IO, r.stderr
    assert "run.lcmlog" in r.stderr and "No space left on device" in r.stderr, r.stderr
    status = json.loads((tmp_path / "status.json").read_text())
    assert status["status"] == "failed" and status["exit_code"] == exit_codes.IO, status
    assert status["exit_codes"]["plant"] == exit_codes.IO, status


# --- run directories ----------------------------------------------------------------------------

@pytest.mark.parametrize("command", [["run", "--duration", "3"], ["sim", "--duration", "3"],
                                     ["compare", "--duration", "3", "--transport", "inproc"]])
def test_a_used_out_is_refused_before_anything_runs(tmp_path: Path, command: list[str]) -> None:
    out = tmp_path / "used"
    out.mkdir()
    (out / "metrics.json").write_text("{}\n")
    r = front_door(*command, "--out", str(out), timeout=120)
    assert r.returncode == exit_codes.BAD_CONFIGURATION, r.stderr
    assert "is not empty" in r.stderr and "never reused" in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json"]  # untouched
    assert (out / "metrics.json").read_text() == "{}\n"


def test_default_run_directories_are_unique(tmp_path: Path) -> None:
    from flexarm_py.runs.directory import unique_dir
    dirs = [unique_dir(tmp_path, "paper-lockstep") for _ in range(200)]
    assert len(set(dirs)) == 200 and all(d.is_dir() for d in dirs)
    assert all(d.name.split("-", 1)[1].startswith("paper-lockstep-") for d in dirs), dirs[0].name


def test_atomic_write_leaves_no_partial_file(tmp_path: Path) -> None:
    from flexarm_py.errors import FlexarmError
    from flexarm_py.out_path import write_atomic
    with pytest.raises(FlexarmError) as e:
        write_atomic(Path("/dev/full/x") if Path("/dev/full").exists() else tmp_path / "no" / "x", "text")
    assert e.value.exit_code == exit_codes.IO and "write failed" in str(e.value)
    write_atomic(tmp_path / "m.json", "{}\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.json"]


@needs_netns
def test_a_failed_run_leaves_its_status(tmp_path: Path) -> None:
    faults = tmp_path / "kill.toml"
    faults.write_text('[[faults.process]]\ntarget = "firmware"\nkind = "kill"\nat_s = 1.0\n'
                      '[safety]\nhold_ticks = 10\n')
    out = tmp_path / "out"
    r = front_door("run", "--faults", str(faults), "--peer-timeout", "0.5", "--duration", "3", "--no-report",
                   "--out", str(out), timeout=120)
    assert r.returncode == exit_codes.PEER_LOST, r.stderr
    status = json.loads((out / "status.json").read_text())
    assert status["status"] == "failed" and status["exit_code"] == exit_codes.PEER_LOST, status
    assert "firmware" in status["reason"], status
    assert set(status["exit_codes"]) == {"plant", "firmware"}, status
    assert not (out / "metrics.json").exists()


@needs_netns
def test_a_refused_configuration_leaves_no_run_directory(tmp_path: Path) -> None:
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[scenario]\nbogus_key = 1\n")
    out = tmp_path / "out"
    r = front_door("run", "--config", str(cfg), "--duration", "3", "--no-report", "--out", str(out), timeout=120)
    assert r.returncode == exit_codes.BAD_CONFIGURATION, r.stderr
    assert "scenario.bogus_key: unknown key" in r.stderr and "before anything starts" in r.stderr, r.stderr
    assert not out.exists()


# --- metrics.json against the log ----------------------------------------------------------------

@needs_netns
@pytest.mark.parametrize("transport", ["lcm", "can"])
def test_metrics_counts_reconcile_with_the_log(tmp_path: Path, transport: str) -> None:
    out = tmp_path / "run"
    r = front_door("run", "--transport", transport, "--duration", "3", "--no-report", "--out", str(out))
    assert r.returncode == 0, r.stderr[-3000:]
    m = json.loads((out / "metrics.json").read_text())
    fw = json.loads((out / "firmware_stats.json").read_text())
    pl = json.loads((out / "plant_stats.json").read_text())
    status = json.loads((out / "status.json").read_text())
    assert status["status"] == "complete" and status["exit_codes"] == {"plant": 0, "firmware": 0}, status
    events = raw_events(out / "run.lcmlog")
    t = lcm_types()
    timing = sum(t.timing_batch_t.decode(d).count for ch, d in events if ch == "FLEXARM_TIMING")
    log = {"events": len(events), "samples": count(events, "FLEXARM_SAMPLE"),
           "commands": count(events, "FLEXARM_COMMAND"), "truth": count(events, "FLEXARM_TRUTH"),
           "telemetry_batches": count(events, "FLEXARM_TELEMETRY"), "telemetry_records": len(telemetry_ticks(events)),
           "timing_batches": count(events, "FLEXARM_TIMING"), "timing_records": timing,
           "can_frames": count(events, "FLEXARM_CAN"), "undecodable": 0}
    assert m["log_events"] == log
    ticks = m["ticks"]
    assert ticks == 3000 == log["truth"] == log["samples"] == log["commands"]
    assert log["telemetry_records"] == fw["cycles"] == ticks  # no safe tick in a clean run
    assert log["timing_records"] == fw["cycles"]
    if transport == "lcm":
        assert log["samples"] == pl["samples_sent"] == fw["samples_received"]
        assert log["commands"] == pl["commands_received"] == fw["commands_sent"]
        assert m["transport"]["sent"] == log["samples"] + log["commands"] == m["transport"]["received"]
        assert log["can_frames"] == 0
    else:
        assert log["can_frames"] == pl["frames_recorded"]
        assert pl["steps"] == ticks and pl["commands_complete"] == ticks == fw["complete_samples"]
        assert m["transport"]["lost"] == 0 and m["transport"]["rejected"] == 0
    print(f"{transport}: {log}")
