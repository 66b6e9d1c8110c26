"""Smoke test of the generated LCM Python types: every type round-trips encode/decode,
and every loop message is fixed-size (no strings, no variable-length arrays).

The generated package's directory comes from FLEXARM_LCM_PY (set by ctest); without it
the release build tree's copy is used.
"""

from __future__ import annotations

import importlib
import os
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

TYPES = [
    "sensor_sample_t",
    "actuator_cmd_t",
    "ctrl_telemetry_t",
    "timing_telemetry_t",
    "plant_truth_t",
    "run_control_t",
    "run_info_t",
]
# Telemetry of several control cycles per message (nested fixed-size records).
BATCH_TYPES = ["ctrl_telemetry_batch_t", "timing_batch_t"]
# Published once at boot, outside the control loop: strings are allowed there only.
VARIABLE_SIZE_ALLOWED = {"run_info_t"}

# Encoded size of each LCM primitive [bytes].
PRIMITIVE_SIZE = {"int8_t": 1, "byte": 1, "boolean": 1, "int16_t": 2, "int32_t": 4,
                  "int64_t": 8, "float": 4, "double": 8}
FINGERPRINT_SIZE = 8


def _lcm_py_dir() -> Path:
    env = os.environ.get("FLEXARM_LCM_PY")
    if env:
        return Path(env)
    repo = Path(os.environ.get("FLEXARM_REPO", Path(__file__).resolve().parents[2]))
    return repo / "build" / "release" / "lcm_gen" / "python"


@pytest.fixture(scope="module")
def flexarm_pkg() -> ModuleType:
    py_dir = _lcm_py_dir()
    if not (py_dir / "flexarm" / "__init__.py").is_file():
        if "FLEXARM_LCM_PY" in os.environ:
            pytest.fail(f"FLEXARM_LCM_PY={py_dir} holds no generated flexarm package")
        pytest.skip(f"no generated LCM types at {py_dir} (build first: tools/flexarm test)")
    sys.path.insert(0, str(py_dir))
    return importlib.import_module("flexarm")


def _sample_value(typename: str, seed: int) -> Any:
    """A distinct, exactly representable value of an LCM primitive type."""
    if typename in ("double", "float"):
        return seed + 0.25  # k + 1/4 is exact in float32 and float64
    if typename == "boolean":
        return bool(seed % 2)
    if typename == "string":
        return f"value-{seed}\nline 2 \u00b5s"
    if typename == "int64_t":
        return seed * (1 << 40) + seed  # needs more than 32 bits
    return seed  # int8/16/32, byte: small seeds fit


def _fill(msg: Any) -> None:
    seed = 1
    for name, typename, dims in zip(msg.__slots__, msg.__typenames__, msg.__dimensions__):
        if dims is None:
            setattr(msg, name, _sample_value(typename, seed))
            seed += 1
        else:
            assert len(dims) == 1, "only 1-D arrays are used"
            values = []
            for _ in range(dims[0]):
                values.append(_sample_value(typename, seed))
                seed += 1
            setattr(msg, name, values)


@pytest.mark.parametrize("type_name", TYPES)
def test_round_trip(flexarm_pkg: ModuleType, type_name: str) -> None:
    cls = getattr(flexarm_pkg, type_name)
    msg = cls()
    _fill(msg)
    data = msg.encode()
    back = cls.decode(data)
    for name in msg.__slots__:
        got, sent = getattr(back, name), getattr(msg, name)
        if isinstance(sent, list):
            got = list(got)  # decode returns fixed arrays as tuples
        assert got == sent, f"{type_name}.{name}"
    assert back.encode() == data


def _payload_size(pkg: ModuleType, type_name: str, cls: Any) -> int:
    """Encoded size without the fingerprint; nested flexarm structs recursively."""
    size = 0
    for name, typename, dims in zip(cls.__slots__, cls.__typenames__, cls.__dimensions__):
        count = 1
        for d in dims or []:
            assert isinstance(d, int), f"{type_name}.{name}: variable-length array"
            count *= d
        if typename in PRIMITIVE_SIZE:
            size += count * PRIMITIVE_SIZE[typename]
        else:
            nested = typename.split(".")[-1]
            assert hasattr(pkg, nested), f"{type_name}.{name}: {typename} is not fixed-size"
            size += count * _payload_size(pkg, nested, getattr(pkg, nested))
    return size


@pytest.mark.parametrize("type_name", [t for t in TYPES + BATCH_TYPES if t not in VARIABLE_SIZE_ALLOWED])
def test_loop_messages_are_fixed_size(flexarm_pkg: ModuleType, type_name: str) -> None:
    cls = getattr(flexarm_pkg, type_name)
    assert len(cls().encode()) == FINGERPRINT_SIZE + _payload_size(flexarm_pkg, type_name, cls)


@pytest.mark.parametrize("batch,record", [("ctrl_telemetry_batch_t", "ctrl_telemetry_t"),
                                          ("timing_batch_t", "timing_telemetry_t")])
def test_batch_round_trip(flexarm_pkg: ModuleType, batch: str, record: str) -> None:
    msg = getattr(flexarm_pkg, batch)()
    msg.count = 3
    records = []
    for i in range(10):
        r = getattr(flexarm_pkg, record)()
        _fill(r)
        r.tick = i
        records.append(r)
    msg.records = records
    back = getattr(flexarm_pkg, batch).decode(msg.encode())
    assert back.count == 3
    assert [r.tick for r in back.records] == list(range(10))
    assert back.records[7].encode() == records[7].encode()


def test_decode_rejects_wrong_type(flexarm_pkg: ModuleType) -> None:
    data = flexarm_pkg.sensor_sample_t().encode()
    with pytest.raises(ValueError):
        flexarm_pkg.actuator_cmd_t.decode(data)
