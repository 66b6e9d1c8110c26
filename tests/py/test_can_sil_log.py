"""The CAN frames of a SIL run over CAN (`tools/flexarm run --transport can`), logged by the
plant on FLEXARM_CAN, exported with `tools/flexarm can export` to .blf and .asc and read back
with python-can's readers; and the interop check: the frames the C++ sent decode with cantools
and firmware/drivers/can/flexarm.dbc to exactly the samples and commands of the same log (float32 on
the wire, widened to double in the log), every frame's E2E CRC verifies and the rolling
counters advance by one per id. Plus the errors of `can export`.

One 2.5 s run (lockstep, about 0.3 s of wall time), shared by the module; `flexarm run` puts
its traffic in a private network namespace by itself. Skipped when no namespace can be made.
"""

from __future__ import annotations

import os
import shutil
import struct
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, Iterator, List, Optional, Tuple

import pytest

from support.paths import BUILD_DIR, FRONT_DOOR, LCM_PY
sys.path.insert(0, str(LCM_PY))

from flexarm_py.can import dbc as can_dbc  # noqa: E402
from flexarm_py.can.export import export_can_log  # noqa: E402

can = pytest.importorskip("can")
lcm = pytest.importorskip("lcm")
flexarm_types = pytest.importorskip("flexarm")

DURATION_S = 2.5  # > 2 s (the run is long enough for its metrics window)
TICKS = 2500
STATE_FRAMES = {0x182: "JD1_STATE", 0x183: "JD2_STATE", 0x184: "JD3_STATE", 0x185: "BASE_STATE",
                0x186: "SGU_STATE", 0x188: "GRIP_STATE"}
ACT_CMD = 0x181
DIR_RX, DIR_TX = 0, 1


def _netns_problem() -> Optional[str]:
    """Why `flexarm run` could not make its private network namespace here (None: it can)."""
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        return "`unshare` or `ip` not installed"
    cmd = ["unshare", "-n"] if os.geteuid() == 0 else ["unshare", "-rn"]  # as runs/sil.py netns_prefix
    try:
        r = subprocess.run([*cmd, "true"], capture_output=True, text=True, timeout=20)
    except (OSError, subprocess.TimeoutExpired) as e:
        return f"`{' '.join(cmd)}` failed: {e}"
    return None if r.returncode == 0 else f"`{' '.join(cmd)}` failed: {r.stderr.strip()}"


def flexarm(*args: str, timeout: float = 300, python: Optional[List[str]] = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*(python or [sys.executable]), str(FRONT_DOOR), *args], capture_output=True, text=True,
                          timeout=timeout)


# --- the run and its log --------------------------------------------------------------------

@dataclass
class Event:
    t_us: int
    frame: Any  # flexarm.can_frame_t

    @property
    def data(self) -> bytes:
        return bytes(self.frame.data[:self.frame.len])


@dataclass
class CanRun:
    dir: Path
    frames: List[Event] = field(default_factory=list)
    samples: Dict[int, Any] = field(default_factory=dict)   # tick -> sensor_sample_t
    commands: Dict[int, Any] = field(default_factory=dict)  # tick -> actuator_cmd_t


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> CanRun:
    problem = _netns_problem()
    if problem:
        pytest.skip(f"no private network namespace here: {problem}")
    out = tmp_path_factory.mktemp("can_run") / "run"
    r = flexarm("run", "--transport", "can", "--duration", str(DURATION_S), "--out", str(out), "--no-report")
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-4000:]
    res = CanRun(out)
    log = lcm.EventLog(str(out / "run.lcmlog"), "r")
    for ev in log:
        if ev.channel == "FLEXARM_CAN":
            res.frames.append(Event(ev.timestamp, flexarm_types.can_frame_t.decode(ev.data)))
        elif ev.channel == "FLEXARM_SAMPLE":
            s = flexarm_types.sensor_sample_t.decode(ev.data)
            assert s.tick not in res.samples
            res.samples[s.tick] = s
        elif ev.channel == "FLEXARM_COMMAND":
            c = flexarm_types.actuator_cmd_t.decode(ev.data)
            assert c.tick not in res.commands
            res.commands[c.tick] = c
    log.close()
    assert sorted(res.samples) == list(range(TICKS)) and sorted(res.commands) == list(range(TICKS))
    return res


def export(run: CanRun, name: str, *extra: str) -> Tuple[Path, subprocess.CompletedProcess[str]]:
    path = run.dir.parent / name
    r = flexarm("can", "export", str(run.dir / "run.lcmlog"), "--out", str(path), "--build", str(BUILD_DIR), *extra)
    assert r.returncode == 0, r.stderr
    return path, r


def read_back(path: Path) -> List[Any]:
    reader: Any = can.LogReader(str(path))
    return [m for m in reader]


# --- export and read back -------------------------------------------------------------------

@pytest.mark.parametrize("suffix", [".blf", ".asc"])
def test_export_reads_back_with_python_can(run: CanRun, suffix: str) -> None:
    path, r = export(run, f"bus{suffix}")
    n_tx = sum(1 for e in run.frames if e.frame.direction == DIR_TX)
    assert f"can export: {len(run.frames)} frames (tx {n_tx}, rx {len(run.frames) - n_tx})" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    msgs = read_back(path)
    assert len(msgs) == len(run.frames)
    t0 = run.frames[0].t_us / 1e6
    for i, (m, e) in enumerate(zip(msgs, run.frames)):
        f = e.frame
        got = (m.arbitration_id, m.is_extended_id, m.is_fd, m.bitrate_switch, m.is_rx, m.dlc, bytes(m.data))
        want = (f.id, f.extended, f.fd, f.brs, f.direction == DIR_RX, f.len, e.data)
        assert got == want, (i, got, want)
        assert m.channel == 0 and not m.is_remote_frame and not m.is_error_frame
        if suffix == ".blf":  # absolute: start to the millisecond in the header, offsets in ns
            assert m.timestamp == pytest.approx(e.t_us / 1e6, abs=1e-6)
        else:  # python-can's ASCReader: relative to the first frame by default, 6 decimals
            assert m.timestamp == pytest.approx(e.t_us / 1e6 - t0, abs=1.5e-6)
    assert {m.is_fd for m in msgs} == {True}  # the FD profile: every frame is FD with BRS
    assert {m.bitrate_switch for m in msgs} == {True}


def test_tick_time_base(run: CanRun) -> None:
    """--time tick: tick / 1000 + 1 us per frame within the tick; the same in .blf and .asc."""
    got = {}
    for suffix in (".blf", ".asc"):
        path, r = export(run, f"tick{suffix}", "--time", "tick")
        assert "tick time 0.000000 .." in r.stderr
        got[suffix] = [m.timestamp for m in read_back(path)]
    want = []
    prev, j = None, 0
    for e in run.frames:
        tick = max(e.frame.tick, 0)  # the handshake before SYNC 0 shares tick 0's interval
        j = j + 1 if tick == prev else 0
        prev = tick
        want.append(tick / 1000.0 + j * 1e-6)
    for suffix, times in got.items():
        assert times == pytest.approx(want, abs=2e-9 if suffix == ".blf" else 1e-6), suffix  # BLF: ns, truncated
        assert all(a <= b for a, b in zip(times, times[1:])), suffix
    syncs = [m_t for m_t, e in zip(got[".blf"], run.frames) if e.frame.id == 0x080 and e.frame.tick >= 0]
    assert [int(t * 1000 + 1e-3) for t in syncs] == list(range(len(syncs)))  # SYNC k within tick k


def test_export_function(run: CanRun, tmp_path: Path) -> None:
    """export_can_log, as `flexarm run` calls it: the run directory in, a summary out."""
    r = export_can_log(run.dir, tmp_path / "can.blf", BUILD_DIR)
    n_tx = sum(1 for e in run.frames if e.frame.direction == DIR_TX)
    assert (r["frames"], r["tx"], r["rx"], r["skipped"]) == (len(run.frames), n_tx, len(run.frames) - n_tx, 0)
    assert (r["format"], r["time_base"], r["rate_hz"]) == ("blf", "wall", 1000.0)
    assert (r["first_tick"], r["last_tick"]) == (run.frames[0].frame.tick, run.frames[-1].frame.tick)
    assert r["span_s"] == pytest.approx((run.frames[-1].t_us - run.frames[0].t_us) / 1e6, abs=1e-6)
    assert len(read_back(tmp_path / "can.blf")) == len(run.frames)
    assert [p.name for p in tmp_path.iterdir()] == ["can.blf"]  # no temporary file left behind


def _write_log(path: Path, events: List[Tuple[int, str, bytes]]) -> None:
    log = lcm.EventLog(str(path), "w", overwrite=True)
    for t_us, channel, data in events:
        log.write_event(t_us, channel, data)
    log.close()


def _frame(tick: int, fid: int, direction: int, data: bytes, fd: bool = False) -> bytes:
    f = flexarm_types.can_frame_t()
    f.tick, f.direction, f.id, f.extended, f.fd, f.brs, f.len = tick, direction, fid, fid > 0x7FF, fd, fd, len(data)
    f.data = data + bytes(64 - len(data))
    return bytes(f.encode())


def test_rate_from_the_run_info_and_undecodable_events(tmp_path: Path) -> None:
    """A hand-made log: [scenario] rate_hz = 250 in the run info sets the tick time base; an
    event that is not a can_frame_t is skipped and counted; classical and extended frames."""
    info = flexarm_types.run_info_t()
    info.config_toml, info.gain_hash, info.git_commit, info.tool_versions, info.role = \
        "[scenario]\nrate_hz = 250.0\n", "", "", "", "plant"
    t = 1_700_000_000_000_000
    _write_log(tmp_path / "run.lcmlog", [
        (t, "FLEXARM_RUN_INFO", bytes(info.encode())),
        (t + 10, "FLEXARM_CAN", _frame(0, 0x080, DIR_RX, b"\x01\x02\x00\x00\x00\x00")),
        (t + 20, "FLEXARM_CAN", b"garbage"),
        (t + 30, "FLEXARM_CAN", _frame(0, 0x182, DIR_TX, bytes(range(8)))),
        (t + 4000, "FLEXARM_CAN", _frame(1, 0x1234567, DIR_TX, b"\xAA", fd=True)),
    ])
    for suffix in (".blf", ".asc"):
        r = export_can_log(tmp_path, tmp_path / f"x{suffix}", BUILD_DIR, "tick")
        assert (r["frames"], r["tx"], r["rx"], r["skipped"], r["rate_hz"]) == (3, 2, 1, 1, 250.0)
        msgs = read_back(tmp_path / f"x{suffix}")
        assert [m.timestamp for m in msgs] == pytest.approx([0.0, 1e-6, 0.004], abs=2e-9)
        assert [(m.arbitration_id, m.is_extended_id, m.is_fd, m.is_rx, bytes(m.data)) for m in msgs] == [
            (0x080, False, False, True, b"\x01\x02\x00\x00\x00\x00"), (0x182, False, False, False, bytes(range(8))),
            (0x1234567, True, True, False, b"\xAA")]
    r = flexarm("can", "export", str(tmp_path), "--out", str(tmp_path / "y.blf"), "--build", str(BUILD_DIR))
    assert r.returncode == 0 and "1 undecodable events skipped" in r.stderr, r.stderr
    _write_log(tmp_path / "junk.lcmlog", [(t, "FLEXARM_CAN", b"garbage")])
    _assert_clean_error(flexarm("can", "export", str(tmp_path / "junk.lcmlog"), "--out", str(tmp_path / "z.blf"),
                                "--build", str(BUILD_DIR)), "none of its 1 FLEXARM_CAN events decodes")


# --- interop: the C++ frames decode with cantools to the logged values ------------------------

def _field(msg: Any, path: str) -> float:
    """A SIGNAL_FIELDS path such as "joint_angle[0]" or "uj_N" of a sample or command."""
    if path.endswith("]"):
        name, idx = path[:-1].split("[")
        return float(getattr(msg, name)[int(idx)])
    return float(getattr(msg, path))


def _frames_of(run: CanRun, fid: int, direction: int) -> Iterator[Event]:
    return (e for e in run.frames if e.frame.id == fid and e.frame.direction == direction and e.frame.tick >= 0)


def _same(decoded: float, logged: float) -> bool:
    """Bit-equal (NaN too): the logged double is the float32 on the wire, widened."""
    return struct.pack("<d", decoded) == struct.pack("<d", logged)


def test_state_frames_decode_to_the_logged_samples(run: CanRun) -> None:
    db = can_dbc.load("fd")
    fields = can_dbc.SIGNAL_FIELDS["fd"]
    for fid, name in STATE_FRAMES.items():
        m = db.get_message_by_frame_id(fid)
        assert m.name == name
        ticks = []
        for e in _frames_of(run, fid, DIR_TX):
            k = e.frame.tick
            ticks.append(k)
            values = m.decode(e.data, decode_choices=False)
            assert values["TickLow"] == k & 0xFFFF, (name, k)
            assert values["Status"] == 0, (name, k)
            sample = run.samples[k]
            for sig, path in fields[name].items():
                logged = _field(sample, path)
                assert struct.unpack("<f", struct.pack("<f", logged))[0] == logged or logged != logged, \
                    (name, k, path, logged)  # a float32 value
                assert _same(float(values[sig]), logged), (name, k, sig, values[sig], logged)
        assert ticks == list(range(TICKS)), name  # one per tick, no faults configured


def test_command_frames_decode_to_the_logged_commands(run: CanRun) -> None:
    db = can_dbc.load("fd")
    m = db.get_message_by_frame_id(ACT_CMD)
    assert m.name == "ACT_CMD"
    ticks = []
    for e in _frames_of(run, ACT_CMD, DIR_RX):
        k = e.frame.tick
        ticks.append(k)
        values = m.decode(e.data, decode_choices=False)
        assert values["TickLow"] == k & 0xFFFF, k
        cmd = run.commands[k]
        assert values["Mode"] == cmd.mode, k
        for sig, path in can_dbc.SIGNAL_FIELDS["fd"]["ACT_CMD"].items():
            assert _same(float(values[sig]), _field(cmd, path)), (k, sig, values[sig], _field(cmd, path))
    assert ticks == list(range(TICKS))
    assert {c.mode for c in run.commands.values()} == {0}  # NORMAL throughout (no faults)


def test_every_frame_passes_e2e_and_counters_advance_by_one(run: CanRun) -> None:
    db = can_dbc.load("fd")
    names = {m.frame_id: m for m in db.messages}
    for e in run.frames:
        m = names[e.frame.id]
        assert e.frame.len == m.length, m.name
        assert can_dbc.e2e_crc(can_dbc.data_id(m), e.data) == e.data[0], (m.name, e.frame.tick)
    # Rolling counters, per id: within the start handshake (tick -1) and from SYNC 0 on (the
    # flight computer restarts its counters there: the run's frames must not depend on how
    # many announcements the handshake took; firmware/fsw/can_link.cpp).
    for in_run in (False, True):
        last: Dict[int, int] = {}
        for e in run.frames:
            if (e.frame.tick >= 0) != in_run:
                continue
            c = e.data[1] & 0x0F
            if e.frame.id in last:
                assert c == (last[e.frame.id] + 1) & 0x0F, (hex(e.frame.id), e.frame.tick)
            last[e.frame.id] = c
    senders = {e.frame.id: e.frame.direction for e in run.frames}
    assert all(senders[fid] == DIR_TX for fid in STATE_FRAMES) and senders[ACT_CMD] == DIR_RX
    assert sum(1 for e in run.frames if e.frame.id == 0x080 and e.frame.tick >= 0) >= TICKS  # a SYNC per tick


# --- errors and help --------------------------------------------------------------------------

def _assert_clean_error(r: subprocess.CompletedProcess[str], words: str) -> None:
    assert r.returncode != 0, r.stdout
    assert "Traceback" not in r.stderr, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("flexarm: error: ") and words in lines[0], r.stderr


def test_export_errors(run: CanRun, tmp_path: Path) -> None:
    out = str(tmp_path / "x.blf")
    b = ["--build", str(BUILD_DIR)]
    _assert_clean_error(flexarm("can", "export", str(tmp_path / "missing.lcmlog"), "--out", out, *b), "no such file")
    _assert_clean_error(flexarm("can", "export", str(tmp_path), "--out", out, *b), "without run.lcmlog")
    text = tmp_path / "notes.lcmlog"
    text.write_text("not an event log\n")
    _assert_clean_error(flexarm("can", "export", str(text), "--out", out, *b), "not an LCM log")
    (tmp_path / "empty.lcmlog").write_bytes(b"")
    _assert_clean_error(flexarm("can", "export", str(tmp_path / "empty.lcmlog"), "--out", out, *b), "not an LCM log")
    r = flexarm("sim", "--duration", str(DURATION_S), "--out", str(tmp_path / "sim"))
    assert r.returncode == 0, r.stderr[-2000:]
    _assert_clean_error(flexarm("can", "export", str(tmp_path / "sim" / "sim.lcmlog"), "--out", out, *b),
                        "not a CAN run")
    for bad in ("x.csv", "x.log", "x"):
        _assert_clean_error(flexarm("can", "export", str(run.dir), "--out", str(tmp_path / bad), *b),
                            "unsupported output suffix")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty.lcmlog", "notes.lcmlog", "sim"]  # nothing written


def test_export_help() -> None:
    r = flexarm("can", "export", "--help", timeout=60)
    assert r.returncode == 0 and "usage: flexarm can export" in r.stdout and "--time" in r.stdout
    assert "export" in flexarm("can", "--help", timeout=60).stdout
    # without the venv's packages (python -S: no site-packages): --help must not import them
    r = flexarm("can", "export", "--help", timeout=60, python=[sys.executable, "-S"])
    assert r.returncode == 0 and "usage: flexarm can export" in r.stdout, r.stderr
