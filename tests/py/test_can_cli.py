"""`tools/flexarm can` without a bus: --help of every subcommand, `can dbc`, and `can decode` of
.asc and .blf files written with python-can's writers (frames encoded with cantools from the
DBC, E2E-protected, plus an unknown id and a corrupted frame). The live subcommands (monitor,
log) run against a real bus in tests/py/test_can_interop.py.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any, List

import pytest

from support.paths import FRONT_DOOR, REPO

from flexarm_py.can import dbc as can_dbc  # noqa: E402

can = pytest.importorskip("can")


def flexarm(*args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, str(FRONT_DOOR), *args], capture_output=True, text=True, timeout=timeout)


def test_help_of_every_subcommand() -> None:
    r = flexarm("can", "--help")
    assert r.returncode == 0
    for sub in ("dbc", "monitor", "log", "decode", "codegen"):
        assert sub in r.stdout
        h = flexarm("can", sub, "--help")
        assert h.returncode == 0, sub
        assert "usage: flexarm can " + sub in h.stdout
    assert "--netns" in flexarm("can", "monitor", "--help").stdout
    assert "--duration" in flexarm("can", "log", "--help").stdout
    assert flexarm("can").returncode == 2  # a subcommand is required


def test_dbc_prints_the_path() -> None:
    r = flexarm("can", "dbc")
    assert r.returncode == 0
    assert Path(r.stdout.strip()) == REPO / "firmware" / "drivers" / "can" / "flexarm.dbc"
    assert Path(r.stdout.strip()).is_file()
    r = flexarm("can", "dbc", "--profile", "classic")
    assert Path(r.stdout.strip()) == REPO / "firmware" / "drivers" / "can" / "flexarm_classic.dbc"


def _frames() -> List[Any]:
    """A SYNC, node frames and a command of both profiles, an unknown id and a corrupted frame."""
    msgs = []
    t = 100.0
    for profile, fd in (("fd", True), ("classic", False)):
        db = can_dbc.load(profile)
        for m in db.messages:
            values = {}
            for s in m.signals:
                if s.is_float:
                    values[s.name] = 0.5
                elif s.choices:
                    values[s.name] = list(s.choices)[0]
                elif s.name in ("Crc", "Counter"):
                    values[s.name] = 0
                else:
                    values[s.name] = 0 if s.scale == 1 else s.scale * 1000
            data = can_dbc.e2e_protect(can_dbc.data_id(m), bytearray(m.encode(values)), 3)
            t += 0.001
            msgs.append(can.Message(timestamp=t, arbitration_id=m.frame_id, is_extended_id=False, is_fd=fd,
                                    bitrate_switch=fd, data=bytes(data), channel=0))
    msgs.append(can.Message(timestamp=t + 1, arbitration_id=0x555, is_extended_id=False, data=b"\x01\x02", channel=0))
    bad = bytearray(msgs[1].data)
    bad[-1] ^= 0xFF
    msgs.append(can.Message(timestamp=t + 2, arbitration_id=msgs[1].arbitration_id, is_extended_id=False, is_fd=True,
                            bitrate_switch=True, data=bytes(bad), channel=0))
    return msgs


@pytest.mark.parametrize("suffix", [".asc", ".blf"])
def test_decode_a_recorded_file(tmp_path: Path, suffix: str) -> None:
    path = tmp_path / f"bus{suffix}"
    msgs = _frames()
    writer: Any = can.ASCWriter(str(path)) if suffix == ".asc" else can.BLFWriter(str(path))
    for m in msgs:
        writer.on_message_received(m)
    writer.stop()
    n_known = len(msgs) - 1

    r = flexarm("can", "decode", str(path))
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert any(" SYNC " in ln and "e2e=ok" in ln for ln in lines)
    assert any("ACT_CMD" in ln and "Mode=NORMAL" in ln for ln in lines)
    assert any("CMD_TAU12" in ln for ln in lines)
    assert any("<unknown id>" in ln and " 555 " in ln for ln in lines)
    assert f"frames: {len(msgs)}, decoded: {n_known}, unknown ids: 1 (0x555 x1), undecodable: 0, e2e crc errors: 1" \
        in r.stdout

    r = flexarm("can", "decode", "--json", str(path))
    assert r.returncode == 0, r.stderr
    rows = [json.loads(ln) for ln in r.stdout.splitlines()]
    summary = rows[-1]["summary"]
    assert summary["frames"] == len(msgs) and summary["decoded"] == n_known
    assert summary["unknown_ids"] == {"0x555": 1} and summary["e2e_crc_errors"] == 1
    frames = rows[:-1]
    by_name = {(f["name"], f["fd"]): f for f in frames if f["name"] and f["e2e"] == "ok"}
    assert by_name["JD1_STATE", True]["signals"]["Angle"] == 0.5          # FD: float32
    assert by_name["JD1_STATE", False]["signals"]["Angle"] == pytest.approx(1e-3)  # classical: 1000 * 1e-6 rad
    assert by_name["CMD_FM", False]["signals"]["Fm1"] == pytest.approx(0.01)
    assert ("ACT_CMD", True) in by_name
    assert sum(1 for f in frames if f["e2e"] == "crc") == 1


def test_decode_with_one_profile_or_dbc(tmp_path: Path) -> None:
    path = tmp_path / "bus.asc"
    writer = can.ASCWriter(str(path))
    for m in _frames():
        writer.on_message_received(m)
    writer.stop()
    r = flexarm("can", "decode", "--profile", "classic", str(path))
    assert r.returncode == 0
    # FD frames decoded with the classical DBC: same ids, other lengths -> not decodable, or wrong CRC
    assert "undecodable: 0" not in r.stdout or "e2e crc errors: 0" not in r.stdout
    r = flexarm("can", "decode", "--dbc", str(can_dbc.dbc_path("fd")), str(path))
    assert r.returncode == 0


def test_decode_errors(tmp_path: Path) -> None:
    r = flexarm("can", "decode", str(tmp_path / "missing.asc"))
    assert r.returncode == 2 and "no such file" in r.stderr
    other = tmp_path / "x.txt"
    other.write_text("hello")
    r = flexarm("can", "decode", str(other))
    assert r.returncode == 2 and ".asc or .blf" in r.stderr
    r = flexarm("can", "log", "--out", str(tmp_path / "x.csv"), "--duration", "0.1")
    assert r.returncode == 2 and ".asc or .blf" in r.stderr
