"""The C++ udp_multicast datagram codec (firmware/drivers/can/udp_multicast_bus.cpp) against python-can
4.6.1 itself, without a network: the bytes the C++ encoder writes are python-can's
pack_message bytes, and over a corpus of valid, malformed and odd datagrams the C++ decoder
accepts exactly what python-can's receive path (unpack_message(check=True)) accepts, except
for the documented stricter cases (docs/can.md), where it rejects with the stated reason.
The C++ side is build/release/tests/cpp/flexarm_can_probe (encode / decode subcommands).
"""

from __future__ import annotations

import json
import random
import subprocess
from typing import Any, Dict, List, Optional, Tuple

import pytest

from support.paths import BUILD_DIR
PROBE = BUILD_DIR / "tests" / "cpp" / "flexarm_can_probe"

can = pytest.importorskip("can")
msgpack = pytest.importorskip("msgpack")
from can.interfaces.udp_multicast.utils import pack_message, unpack_message  # noqa: E402

pytestmark = pytest.mark.skipif(not PROBE.exists(), reason=f"{PROBE} not built (ninja -C {BUILD_DIR})")


def cpp_encode(msg: Any) -> bytes:
    argv = [str(PROBE), "encode", "--id", str(msg.arbitration_id), "--data", bytes(msg.data).hex(),
            "--timestamp", repr(msg.timestamp)]
    argv += [flag for flag, on in (("--ext", msg.is_extended_id), ("--fd", msg.is_fd), ("--brs", msg.bitrate_switch),
                                   ("--esi", msg.error_state_indicator)) if on]
    if msg.channel is not None:
        argv += ["--channel", msg.channel]
    return bytes.fromhex(subprocess.run(argv, capture_output=True, text=True, check=True).stdout.strip())


def cpp_decode(datagrams: List[bytes]) -> List[Dict[str, Any]]:
    out = subprocess.run([str(PROBE), "decode"], input="".join(d.hex() + "\n" for d in datagrams),
                         capture_output=True, text=True, check=True).stdout
    return [json.loads(line) for line in out.splitlines()]


def python_can_accepts(d: bytes) -> Optional[Any]:
    """python-can's receive path: the Message, or None where its recv() raises CanOperationError."""
    try:
        return unpack_message(d, replace={"timestamp": 1.0}, check=True)
    except Exception:
        return None


def test_cpp_encoder_writes_python_cans_bytes() -> None:
    rng = random.Random(7)
    cases = [can.Message(timestamp=0.0, arbitration_id=0x80, is_extended_id=False, data=b""),
             can.Message(timestamp=1.5e9, arbitration_id=0x7FF, is_extended_id=False, data=bytes(8)),
             can.Message(timestamp=3.25, arbitration_id=0x1FFFFFFF, is_extended_id=True, data=b"\x01\x02"),
             can.Message(timestamp=2.0, arbitration_id=0x185, is_extended_id=False, is_fd=True, bitrate_switch=True,
                         error_state_indicator=True, data=bytes(range(64))),
             can.Message(timestamp=2.0, arbitration_id=0x7F, is_extended_id=False, channel="vcan-sil", data=b"x")]
    for _ in range(40):
        fd = rng.random() < 0.5
        n = rng.choice([0, 1, 5, 8, 12, 16, 20, 24, 32, 48, 64] if fd else list(range(9)))
        ext = rng.random() < 0.3
        cases.append(can.Message(timestamp=rng.uniform(0, 2e9), arbitration_id=rng.randrange(0x20000000 if ext else 0x800),
                                 is_extended_id=ext, is_fd=fd, bitrate_switch=fd and rng.random() < 0.8,
                                 data=bytes(rng.randrange(256) for _ in range(n))))
    for m in cases:
        assert cpp_encode(m) == pack_message(m), m


def _dgram(**fields: Any) -> bytes:
    return msgpack.packb(fields, use_bin_type=True)


def _base(**over: Any) -> Dict[str, Any]:
    d: Dict[str, Any] = {"timestamp": 1.0, "arbitration_id": 0x182, "is_extended_id": False, "is_remote_frame": False,
                         "is_error_frame": False, "channel": None, "dlc": 8, "data": bytes(range(8)), "is_fd": False,
                         "bitrate_switch": False, "error_state_indicator": False}
    d.update(over)
    return d


def corpus() -> List[Tuple[str, bytes, Optional[str]]]:
    """(name, datagram, the C++ verdict where it is stricter than python-can, else None)."""
    fd12 = pack_message(can.Message(arbitration_id=0x182, is_extended_id=False, is_fd=True, bitrate_switch=True,
                                    data=bytes(12)))
    cases: List[Tuple[str, bytes, Optional[str]]] = [
        ("python-can classical", _dgram(**_base()), None),
        ("python-can fd", fd12, None),
        ("keys reordered", _dgram(**dict(reversed(list(_base().items())))), None),
        ("only an id", _dgram(arbitration_id=5), None),
        ("empty map", _dgram(), None),
        ("dlc nil", _dgram(**_base(dlc=None)), None),
        ("data nil", _dgram(**_base(data=None, dlc=0)), None),
        ("channel str", _dgram(**_base(channel="can0")), None),
        ("channel int", _dgram(**_base(channel=1)), None),
        ("timestamp str", _dgram(**_base(timestamp="now")), None),
        ("timestamp nested", _dgram(**_base(timestamp=[{"a": 1}, None])), None),
        ("is_rx", _dgram(**_base(is_rx=True)), None),
        ("extended max", _dgram(**_base(is_extended_id=True, arbitration_id=0x1FFFFFFF)), None),
        ("fd 64", _dgram(**_base(is_fd=True, dlc=64, data=bytes(64))), None),
        # rejected by both
        ("garbage", b"\xde\xad\xbe\xef", None),
        ("empty", b"", None),
        ("not a map", msgpack.packb([1, 2, 3]), None),
        ("an int", msgpack.packb(7), None),
        ("unknown key", _dgram(**_base(priority=1)), None),
        ("check key", _dgram(**_base(check=False)), None),
        ("data as str", _dgram(**_base(data="abcdefgh")), None),
        ("dlc mismatch", _dgram(**_base(dlc=7)), None),
        ("dlc negative", _dgram(**_base(dlc=-1, data=b"")), None),
        ("std id too big", _dgram(**_base(arbitration_id=0x800)), None),
        ("ext id too big", _dgram(**_base(is_extended_id=True, arbitration_id=0x20000000)), None),
        ("negative id", _dgram(**_base(arbitration_id=-1)), None),
        ("classic too long", _dgram(**_base(dlc=9, data=bytes(9))), None),
        ("fd too long", _dgram(**_base(is_fd=True, dlc=65, data=bytes(65))), None),
        ("brs without fd", _dgram(**_base(bitrate_switch=True)), None),
        ("esi without fd", _dgram(**_base(error_state_indicator=True)), None),
        ("remote and error", _dgram(**_base(is_remote_frame=True, is_error_frame=True)), None),
        ("remote fd", _dgram(**_base(is_remote_frame=True, is_fd=True)), None),
        ("key not str", msgpack.packb({1: 2}), None),
        ("trailing bytes", _dgram(**_base()) + b"\x00", None),
        ("truncated", _dgram(**_base())[:-3], None),
        ("id nil", _dgram(**_base(arbitration_id=None)), None),
        # accepted by python-can, rejected here (docs/can.md)
        ("remote frame", _dgram(**_base(is_remote_frame=True, dlc=2, data=b"")), "remote_frame"),
        ("error frame", _dgram(**_base(is_error_frame=True)), "error_frame"),
        ("fd length 13", _dgram(**_base(is_fd=True, dlc=13, data=bytes(13))), "invalid_fd_length"),
        ("flag as int", _dgram(**_base(is_fd=1)), "bad_type"),
        ("id as float", _dgram(**_base(arbitration_id=5.0)), "bad_type"),
        ("data as list", _dgram(**_base(data=[1, 2, 3, 4, 5, 6, 7, 8])), "bad_type"),
        ("data as int", _dgram(**_base(data=8)), "bad_type"),
    ]
    dup = _dgram(arbitration_id=1)[:-1]  # {"arbitration_id": ...} as raw map of 2 with the key twice
    dup = b"\x82" + dup[1:] + b"\x01" + dup[1:] + b"\x02"
    cases.append(("duplicate key", dup, "duplicate_key"))
    rng = random.Random(11)
    for i in range(300):  # random edits of valid datagrams
        b = bytearray(fd12 if i % 2 else _dgram(**_base()))
        for _ in range(rng.randint(1, 3)):
            at = rng.randrange(len(b))
            op = rng.randrange(3)
            if op == 0:
                b[at] = rng.randrange(256)
            elif op == 1:
                b.insert(at, rng.randrange(256))
            else:
                del b[at]
        cases.append((f"mutation {i}", bytes(b), "?"))
    for i in range(100):
        cases.append((f"random {i}", bytes(rng.randrange(256) for _ in range(rng.randrange(60))), "?"))
    return cases


def test_cpp_decoder_accepts_exactly_what_python_can_accepts() -> None:
    cases = corpus()
    results = cpp_decode([d for _, d, _ in cases])
    assert len(results) == len(cases)
    for (name, d, stricter), r in zip(cases, results):
        py = python_can_accepts(d)
        if stricter is None:
            assert (r["error"] == "none") == (py is not None), f"{name}: C++ {r['error']}, python-can {py}"
        elif stricter != "?":
            assert py is not None, f"{name}: python-can should accept it"
            assert r["error"] == stricter, name
        else:  # random edits: C++ may only be stricter, never more lenient, and agrees on accepted frames
            if r["error"] == "none":
                assert py is not None, f"{name}: C++ accepted what python-can rejects: {d.hex()}"
        if r["error"] == "none":
            assert py is not None
            assert r["id"] == py.arbitration_id and r["extended"] == py.is_extended_id, name
            assert r["fd"] == py.is_fd and r["brs"] == py.bitrate_switch and r["esi"] == py.error_state_indicator
            assert bytes.fromhex(r["data"]) == bytes(py.data), name
    verdicts = {name: r["error"] for (name, _, _), r in zip(cases, results)}
    assert verdicts["unknown key"] == "unknown_key"
    assert verdicts["data as str"] == "bad_type"
    assert verdicts["dlc mismatch"] == "dlc_mismatch"
    assert verdicts["std id too big"] == "id_out_of_range"
    assert verdicts["trailing bytes"] == "trailing_bytes"
