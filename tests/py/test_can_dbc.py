"""The DBC files (firmware/drivers/can/flexarm.dbc, flexarm_classic.dbc) as the single source of the
frame layout: every frame of the bus is in them with E2E fields, cantools loads, encodes and
decodes them, the generated code of the build comes from them, and the bus budget that
docs/can.md shows is the one the C++ computes from them.
"""

from __future__ import annotations

import math
import re
import struct
import subprocess
from pathlib import Path
from typing import Any, Dict

import pytest

from support.paths import BUILD_DIR, REPO
PROBE = BUILD_DIR / "tests" / "cpp" / "flexarm_can_probe"
GENERATED = BUILD_DIR / "generated" / "can"

from flexarm_py.can import dbc as can_dbc  # noqa: E402
from flexarm_py.sample_layout import SAMPLE_CHANNELS  # noqa: E402

cantools = pytest.importorskip("cantools")

NODES = {"FC", "JD1", "JD2", "JD3", "BASE", "SGU", "PIEZO", "GRIP", "EGSE"}
FD_FRAMES = {"RUN_CONTROL", "SYNC", "HB_FC", "HB_JD1", "HB_JD2", "HB_JD3", "HB_BASE", "HB_SGU", "HB_PIEZO",
             "HB_GRIP", "JD1_STATE", "JD2_STATE", "JD3_STATE", "BASE_STATE", "SGU_STATE", "GRIP_STATE", "ACT_CMD"}
CLASSIC_FRAMES = (FD_FRAMES - {"BASE_STATE", "SGU_STATE", "ACT_CMD"}) | {
    "BASE_POS", "BASE_ATT", "BASE_VEL", "SGU_ETA", "SGU_RATE", "GRIP_HOOK", "CMD_TAU12", "CMD_TAU3_UJ", "CMD_FM"}

FIELDS = can_dbc.SIGNAL_FIELDS
SAMPLE_FIELDS = set(SAMPLE_CHANNELS)  # the sample's one table (firmware/core/sample_channels.hpp)
COMMAND_FIELDS = {"tau_Nm[0]", "tau_Nm[1]", "tau_Nm[2]", "fm_N[0]", "fm_N[1]", "uj_N"}


@pytest.fixture(scope="module")
def dbs() -> Dict[str, Any]:
    return {p: can_dbc.load(p) for p in can_dbc.PROFILES}


def test_both_dbc_files_pass_the_firmware_invariants(dbs: Dict[str, Any]) -> None:
    for p, db in dbs.items():
        assert can_dbc.check_database(p, db) == [], p
    assert can_dbc.check_common_frames(dbs["fd"], dbs["classic"]) == []


def test_every_frame_of_the_bus_is_in_the_dbc(dbs: Dict[str, Any]) -> None:
    assert {m.name for m in dbs["fd"].messages} == FD_FRAMES
    assert {m.name for m in dbs["classic"].messages} == CLASSIC_FRAMES
    for db in dbs.values():
        assert {n.name for n in db.nodes} == NODES
        for m in db.messages:
            names = [s.name for s in m.signals]
            assert names[:2] == ["Crc", "Counter"], m.name  # E2E on every frame
            assert m.comment, m.name
            for s in m.signals:
                assert s.comment, (m.name, s.name)
    fd = dbs["fd"]
    assert fd.get_message_by_name("SYNC").frame_id == 0x080
    assert fd.get_message_by_name("RUN_CONTROL").senders == ["EGSE"]
    assert [fd.get_message_by_name(f"HB_{n}").frame_id for n in ("FC", "JD1", "JD2", "JD3", "BASE", "SGU", "PIEZO", "GRIP")] \
        == list(range(0x701, 0x709))


def test_the_signals_cover_sample_and_command_exactly_once(dbs: Dict[str, Any]) -> None:
    for p, frames in FIELDS.items():
        carried = [f for sigs in frames.values() for f in sigs.values()]
        assert sorted(carried) == sorted(SAMPLE_FIELDS | COMMAND_FIELDS), p
        for name, sigs in frames.items():
            m = dbs[p].get_message_by_name(name)
            physical = {s.name for s in m.signals} - {"Crc", "Counter", "Status", "Mode", "TickLow"}
            assert physical == set(sigs), (p, name)


def test_fd_signals_are_float32_and_classic_signals_scaled_integers(dbs: Dict[str, Any]) -> None:
    for name, sigs in FIELDS["fd"].items():
        for s in sigs:
            sig = dbs["fd"].get_message_by_name(name).get_signal_by_name(s)
            assert sig.is_float and sig.length == 32 and sig.scale == 1 and sig.offset == 0
    for name, sigs in FIELDS["classic"].items():
        for s in sigs:
            sig = dbs["classic"].get_message_by_name(name).get_signal_by_name(s)
            assert not sig.is_float and sig.is_signed and sig.length in (24, 32)
            assert sig.minimum == pytest.approx(-(2 ** (sig.length - 1)) * sig.scale)
            assert sig.maximum == pytest.approx((2 ** (sig.length - 1) - 1) * sig.scale)


def test_cantools_round_trips_every_frame(dbs: Dict[str, Any]) -> None:
    for p, db in dbs.items():
        for m in db.messages:
            values: Dict[str, Any] = {}
            for s in m.signals:
                if s.is_float:
                    values[s.name] = 1.25e-3
                elif s.choices:
                    values[s.name] = list(s.choices)[-1]
                else:
                    values[s.name] = s.maximum if s.scale == 1 else s.scale * 12345
            data = m.encode(values, strict=True)
            assert len(data) == m.length
            back = m.decode(data, decode_choices=False)
            for k, v in values.items():
                assert back[k] == pytest.approx(v, rel=1e-7, abs=1e-12), (p, m.name, k)


def _edited(tmp_path: Path, profile: str, old: str, new: str) -> Any:
    text = can_dbc.PROFILES[profile].read_text()
    assert old in text
    path = tmp_path / can_dbc.PROFILES[profile].name
    path.write_text(text.replace(old, new))
    return can_dbc.load(path=path)


def test_check_database_rejects_a_wrong_or_missing_field(tmp_path: Path) -> None:
    bad = _edited(tmp_path, "fd", '"joint_rate[0]"', '"joint_rate[3]"')
    problems = can_dbc.check_database("fd", bad)
    assert any("JD1_STATE.Rate: FlexarmField 'joint_rate[3]' is not a field of SensorSample" in x for x in problems)
    assert any("every field of SensorSample exactly once" in x for x in problems)
    bad = _edited(tmp_path, "classic", 'BA_ "FlexarmField" SG_ 385 Tau1 "tau_Nm[0]";\n', "")
    assert any("CMD_TAU12.Tau1: FlexarmField '' is not a field of ActuatorCommand" in x
               for x in can_dbc.check_database("classic", bad))
    bad = _edited(tmp_path, "fd", 'BA_ "FlexarmCarries" BO_ 385 "ActuatorCommand";',
                  'BA_ "FlexarmCarries" BO_ 385 "SensorSample";')
    assert any("ACT_CMD: only frames that carry ActuatorCommand have a Mode signal" in x
               for x in can_dbc.check_database("fd", bad))


def test_the_ids_the_cpp_names_follow_the_canopen_scheme(dbs: Dict[str, Any], tmp_path: Path) -> None:
    ids, problems = can_dbc.bus_ids(dbs)
    assert problems == []
    assert (ids.sync, ids.run_control, ids.heartbeat_base) == (0x080, 0x000, 0x700)
    assert ids.pdo_function_codes == [0x180, 0x280, 0x380]
    header = can_dbc.render_header()
    assert "kSyncId = 0x080u;" in header and "kPdoFunctionCodes[] = {0x180u, 0x280u, 0x380u};" in header
    assert "enum class Node : std::uint8_t { kFc = 1, kJd1 = 2, kJd2 = 3, kJd3 = 4, kBase = 5, kSgu = 6, " \
           "kPiezo = 7, kGrip = 8 };" in header
    moved = dict(dbs, classic=_edited(tmp_path, "classic", "BA_ \"NodeId\" BU_ GRIP 8;", "BA_ \"NodeId\" BU_ GRIP 9;"))
    assert any("HB_GRIP: id is not a function code + the NodeId of GRIP" in x for x in can_dbc.bus_ids(moved)[1])


def test_the_flexarm_attributes_leave_cantools_users_alone(dbs: Dict[str, Any]) -> None:
    # Non-strict loading, a dump and reload (cantools keeps the attributes), and the same frames.
    for p, db in dbs.items():
        again = cantools.database.load_string(db.as_dbc_string(), database_format="dbc", strict=True)
        assert again.get_message_by_name("JD1_STATE").get_signal_by_name("Angle").dbc.attributes[
            "FlexarmField"].value == "joint_angle[0]"
        lax = cantools.database.load_file(str(can_dbc.PROFILES[p]))
        assert [(m.name, m.frame_id, m.length) for m in lax.messages] == \
            [(m.name, m.frame_id, m.length) for m in db.messages]


def test_python_e2e_matches_the_autosar_crc_vectors() -> None:
    vectors = {"00000000": 0x59, "F20183": 0x37, "0FAA0055": 0x79, "00FF5511": 0xB8,
               "332255AABBCCDDEEFF": 0xCB, "926B55": 0x8C, "FFFFFFFF": 0x74}
    for hx, crc in vectors.items():
        assert can_dbc.crc8_sae_j1850(bytes.fromhex(hx)) == crc
    f = can_dbc.e2e_protect(0x1182, bytearray(12), 5)
    assert f[1] == 5 and f[0] == can_dbc.crc8_sae_j1850(bytes([0x82, 0x11]) + bytes(f[1:]))


def test_generated_sources_of_the_build_come_from_the_dbc() -> None:
    header = GENERATED / "flexarm_can_dbc.hpp"
    if not header.exists():
        pytest.skip(f"{header} not built (ninja -C {BUILD_DIR})")
    assert header.read_text() == can_dbc.render_header()
    assert (GENERATED / "flexarm_can_frames.inc").read_text() == can_dbc.render_frames()
    for db in ("flexarm", "flexarm_classic"):
        h = (GENERATED / f"{db}.h").read_text()
        assert "generated by cantools" in h.lower() or "cantools" in h
        for m in can_dbc.load("fd" if db == "flexarm" else "classic").messages:
            assert f"#define {db.upper()}_{m.name}_FRAME_ID (0x{m.frame_id:02x}u)" in h, m.name
            assert f"#define {db.upper()}_{m.name}_LENGTH ({m.length}u)" in h, m.name


def _budget(profile: str, *extra: str) -> str:
    if not PROBE.exists():
        pytest.skip(f"{PROBE} not built (ninja -C {BUILD_DIR})")
    return subprocess.run([str(PROBE), "budget", "--profile", profile, *extra], capture_output=True, text=True,
                          check=True).stdout


def test_docs_budget_tables_are_the_computed_ones() -> None:
    doc = (REPO / "docs" / "can.md").read_text()
    for profile in ("fd", "classic"):
        out = _budget(profile)
        for line in out.splitlines():
            if line.startswith("| 0x"):
                assert line in doc, f"docs/can.md lacks the computed budget line:\n{line}"
        summary = [line for line in out.splitlines() if line.startswith("profile ")][0]
        assert summary in doc, f"docs/can.md lacks the computed summary:\n{summary}"
        load = float(re.search(r"worst tick ([0-9.]+) %", summary).group(1))  # type: ignore[union-attr]
        assert load < 60.0, summary


def test_float32_signals_carry_what_cantools_and_struct_say() -> None:
    # The FD quantization: a float32 signal decodes to (float)x, within 2^-24 |x|.
    m = can_dbc.load("fd").get_message_by_name("SGU_STATE")
    x = {"Crc": 0, "Counter": 0, "Status": 0, "TickLow": 1, "Eta1": 3.8e-5, "Eta2": -8.2e-7,
         "Eta1Rate": 7e-4, "Eta2Rate": math.pi}
    back = m.decode(m.encode(x))
    for k in ("Eta1", "Eta2", "Eta1Rate", "Eta2Rate"):
        assert back[k] == struct.unpack("<f", struct.pack("<f", x[k]))[0]
        assert abs(back[k] - x[k]) <= abs(x[k]) * 2.0 ** -24
