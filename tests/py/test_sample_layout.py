"""The sensor sample's layout has one source (issue: it was written by hand in about ten places):
FLEXARM_SAMPLE_FIELDS and kSampleChannelTable in firmware/core/sample_channels.hpp. The C++ side
derives from it (the LCM conversion does not compile against a type that lacks a field; the
struct's offsets are static_asserts); these tests hold the rest to it: the LCM type's fields, the
DBC's signals (test_can_dbc.py takes its channel set from here) and the Python readers
(tests/cpp/test_sample_layout.cpp takes a sample through the derived C++ code channel by
channel)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from flexarm_py import sample_layout
from flexarm_py.errors import FlexarmError
from flexarm_py.logs import lcmlog
from flexarm_py.target import replay
from support.paths import REPO

LCM_TYPE = REPO / "lcm_types" / "sensor_sample_t.lcm"


def test_the_lcm_type_has_the_tables_fields_in_order_and_no_others() -> None:
    text = re.sub(r"//.*", "", LCM_TYPE.read_text())
    text = text[text.index("{") + 1:text.rindex("}")]  # the struct's body
    decls = re.findall(r"(\w+)\s+(\w+)(?:\[(\d+)\])?\s*;", text)
    doubles = [(name, int(n) if n else 1) for typ, name, n in decls if typ == "double" and name != "t_s"]
    assert doubles == list(sample_layout.SAMPLE_FIELDS)
    others = [name for typ, name, _ in decls if typ != "double"]
    assert others == ["run_id", "epoch", "tick", "status_flags", "crc"], others  # identity, header, status, E2E


def test_the_channel_names_follow_the_fields() -> None:
    expected = [name if n == 1 else f"{name}[{i}]" for name, n in sample_layout.SAMPLE_FIELDS for i in range(n)]
    assert list(sample_layout.SAMPLE_CHANNELS) == expected and len(expected) == 19


def test_the_python_readers_take_the_table() -> None:
    assert replay.SAMPLE_FIELDS == sample_layout.SAMPLE_FIELDS
    assert lcmlog._FIELDS[lcmlog.SAMPLE] == ("tick", "t_s", *(n for n, _ in sample_layout.SAMPLE_FIELDS))


def test_a_table_that_cannot_be_read_is_an_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "h.hpp").write_text("#pragma once\n")
    monkeypatch.setattr(sample_layout, "HEADER", tmp_path / "h.hpp")
    with pytest.raises(FlexarmError, match="not found"):
        sample_layout._read()
