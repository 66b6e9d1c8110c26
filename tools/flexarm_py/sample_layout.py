"""The sensor sample's layout, read from its one table: FLEXARM_SAMPLE_FIELDS and
kSampleChannelTable in firmware/core/sample_channels.hpp (the C++ side derives the LCM
conversion, the checks and the PIL records from it; tests/py/test_sample_layout.py holds the LCM
type and the DBC to it). The log readers and the PIL records on this side take it from here."""

from __future__ import annotations

import re

from .errors import FlexarmError
from .paths import REPO

HEADER = REPO / "firmware" / "core" / "sample_channels.hpp"


def _read() -> tuple[tuple[tuple[str, int], ...], tuple[str, ...]]:
    try:
        text = HEADER.read_text()
    except OSError as e:
        raise FlexarmError(f"the sample layout {HEADER} cannot be read: {e}") from e
    table = re.search(r"#define FLEXARM_SAMPLE_FIELDS\(X\)(.*?)\n\n", text, re.S)
    channels = re.search(r"kSampleChannelTable\[kSampleChannels\] = \{(.*?)\n\};", text, re.S)
    if table is None or channels is None:
        raise FlexarmError(f"{HEADER}: FLEXARM_SAMPLE_FIELDS or kSampleChannelTable not found")
    fields = tuple((name, int(n)) for name, n in re.findall(r"X\((\w+), (\d+)\)", table.group(1)))
    names = tuple(re.findall(r'\{"([\w\[\]]+)", SensorGroup::', channels.group(1)))
    return fields, names


# (name, length) of each field after tick and t_s, in order; the channels' names in order.
SAMPLE_FIELDS, SAMPLE_CHANNELS = _read()
