"""One source per fact: the DBC files (firmware/drivers/can/*.dbc) are the only place that spells a CAN
id or says which SensorSample / ActuatorCommand field a signal carries. The C++ has both from
the code the build generates from them (flexarm_can_dbc.hpp, flexarm_can_frames.inc), the
Python from can_dbc. These tests fail if a source of firmware/, plant_sil/ or tools/flexarm_py
spells either again, and check that the C++ mapping (frames packed by flexarm_can_probe) is
the Python one (SIGNAL_FIELDS, COMMAND_FRAMES).
"""

from __future__ import annotations

import json
import re
import struct
import subprocess
from pathlib import Path
from typing import Any, Dict, Iterator, List, Set, Tuple

import pytest

from support.paths import BUILD_DIR, REPO
PROBE = BUILD_DIR / "tests" / "cpp" / "flexarm_can_probe"

from flexarm_py.can import dbc as can_dbc  # noqa: E402

cantools = pytest.importorskip("cantools")

SOURCE_DIRS = ("firmware", "plant_sil", "tools/flexarm_py")
SOURCE_SUFFIXES = {".c", ".h", ".cpp", ".hpp", ".inc", ".py"}


def _sources() -> Iterator[Tuple[Path, int, str]]:
    """(file, line number, line) of every C++ and Python source line under SOURCE_DIRS."""
    for d in SOURCE_DIRS:
        for path in sorted((REPO / d).rglob("*")):
            if path.suffix in SOURCE_SUFFIXES and path.is_file():
                for n, line in enumerate(path.read_text().splitlines(), 1):
                    yield path, n, line


def _ids() -> Set[int]:
    """Every frame id of both profiles and the CANopen bases the generated header names."""
    dbs = {p: can_dbc.load(p) for p in can_dbc.PROFILES}
    ids, problems = can_dbc.bus_ids(dbs)
    assert problems == []
    return {m.frame_id for db in dbs.values() for m in db.messages} | {ids.heartbeat_base, *ids.pdo_function_codes}


def _id_literal() -> "re.Pattern[str]":
    # CAN ids are spelled with at least three hex digits (0x080, 0x700u); shorter literals such
    # as the CRC's 0x80 are bit masks.
    alternatives = "|".join(f"0*{i:03X}" for i in sorted(_ids()))
    return re.compile(rf"\b0x(?:{alternatives})(?:u|ul|ull)?\b", re.IGNORECASE)


def _pairings() -> Set[Tuple[str, str]]:
    """(signal, field name without its index) of every signal of SIGNAL_FIELDS."""
    return {(sig, fld.split("[")[0]) for frames in can_dbc.SIGNAL_FIELDS.values()
            for sigs in frames.values() for sig, fld in sigs.items()}


def _spellings(sig: str) -> "re.Pattern[str]":
    """How code names a signal: as in the DBC ("AttRate"), or as the cantools C code does, a
    struct member (m.att_rate) or in a function name (..._att_rate_encode)."""
    from cantools.database.can.c_source import camel_to_snake_case

    snake = re.escape(camel_to_snake_case(sig))
    return re.compile(rf"\b{re.escape(sig)}\b|\.{snake}\b(?!\s*\()|_{snake}_(?:encode|decode)\b")


def test_no_source_spells_a_can_id() -> None:
    pattern = _id_literal()
    hits = [f"{p.relative_to(REPO)}:{n}: {line.strip()}" for p, n, line in _sources() if pattern.search(line)]
    assert hits == [], "CAN ids come from the DBC files (flexarm_can_dbc.hpp, can_dbc):\n" + "\n".join(hits)


def test_no_source_pairs_a_signal_with_its_field() -> None:
    pairs = [(_spellings(s), re.compile(rf"\b{re.escape(f)}\b"), s, f) for s, f in _pairings()]
    hits = [f"{p.relative_to(REPO)}:{n}: {s} / {f}: {line.strip()}" for p, n, line in _sources()
            for sp, fp, s, f in pairs if sp.search(line) and fp.search(line)]
    assert hits == [], "signal -> field pairs come from the DBC's FlexarmField attributes:\n" + "\n".join(hits)


def test_the_scans_see_what_they_look_for() -> None:
    assert _id_literal().search("constexpr std::uint32_t kSyncId = 0x080;")
    assert _id_literal().search("return 0x700u + n;") and _id_literal().search("fn == 0x380u")
    assert not _id_literal().search("c & 0x80 ? (c << 1) ^ 0x1D") and not _id_literal().search("0x1080u")
    assert ("Angle", "joint_angle") in _pairings() and ("AttRate", "base_rate") in _pairings()
    att_rate = _spellings("AttRate")
    assert att_rate.search("m.att_rate = x") and att_rate.search("flexarm_base_state_att_rate_encode(v)")
    assert att_rate.search('"AttRate": "base_rate[2]"') and not att_rate.search("plant.att_rate(s)")


def _field(values: Dict[str, Any], path: str) -> float:
    m = re.fullmatch(r"(\w+)(?:\[(\d+)\])?", path)
    assert m is not None, path
    v = values[m.group(1)]
    return float(v[int(m.group(2))] if m.group(2) is not None else v)


def _packed(profile: str, ticks: int) -> List[Dict[str, Any]]:
    if not PROBE.exists():
        pytest.skip(f"{PROBE} not built (ninja -C {BUILD_DIR})")
    out = subprocess.run([str(PROBE), "pack", "--profile", profile, "--ticks", str(ticks)], capture_output=True,
                         text=True, check=True, timeout=60).stdout
    return [json.loads(line) for line in out.splitlines()]


def _check_frame(profile: str, m: Any, data: bytes, tick: Dict[str, Any]) -> None:
    values = m.decode(data, decode_choices=False)
    carrier = tick["command" if m.name in can_dbc.COMMAND_FRAMES[profile] else "sample"]
    for sig, path in can_dbc.SIGNAL_FIELDS[profile][m.name].items():
        want = _field(carrier, path)
        s = m.get_signal_by_name(sig)
        if s.is_float:
            assert values[sig] == struct.unpack("<f", struct.pack("<f", want))[0], (m.name, sig, path)
        else:
            assert abs(values[sig] - want) <= s.scale / 2 * (1 + 1e-9), (m.name, sig, path)
    assert can_dbc.e2e_crc(can_dbc.data_id(m), data) == data[0], m.name


@pytest.mark.parametrize("profile", sorted(can_dbc.PROFILES))
def test_cpp_frames_carry_the_fields_python_says(profile: str) -> None:
    db = can_dbc.load(profile)
    for tick in _packed(profile, 6)[1:]:  # from tick 1 on every field has its own value
        sample = [_field(tick["sample"], f) for f in can_dbc.struct_fields("SensorSample")]
        assert len(set(sample)) == len(sample), "the probe's values must tell the fields apart"
        names = []
        for f in tick["frames"]:
            m = db.get_message_by_frame_id(f["id"])
            assert f["fd"] == m.is_fd, m.name
            names.append(m.name)
            _check_frame(profile, m, bytes.fromhex(f["data"]), tick)
        assert names == list(can_dbc.SIGNAL_FIELDS[profile]), "pack_sample + pack_command: every frame, DBC order"
        commands = [n for n in names if n in can_dbc.COMMAND_FRAMES[profile]]
        assert commands == names[len(names) - len(commands):], "sample frames, then command frames"
