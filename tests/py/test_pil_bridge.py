"""The PIL bridge's link checks (tools/flexarm_py/target/flight_computer.py), each bad input injected and its
count asserted, without QEMU or a network: a fake LCM records what the bridge publishes and a
fake image answers each record it is given. The closed loop itself is tests/py/test_pil.py's."""

from __future__ import annotations

import os
import struct
import sys
from pathlib import Path
from typing import Any, Callable

import pytest

from support.paths import BUILD_DIR
LCM_PY = Path(os.environ.get("FLEXARM_LCM_PY", BUILD_DIR / "lcm_gen" / "python"))
sys.path.insert(0, str(LCM_PY))

from flexarm_py.target import flight_computer  # noqa: E402

types = pytest.importorskip("flexarm", reason="generated LCM types not built")
RUN_ID, PLANT_EPOCH = 99, 1234


class FakeLcm:
    def __init__(self, url: str) -> None:
        self.published: list[tuple[str, bytes]] = []

    def subscribe(self, channel: str, handler: Callable[[str, bytes], None]) -> Any:
        class Sub:
            def set_queue_capacity(self, n: int) -> None:
                pass
        return Sub()

    def publish(self, channel: str, data: bytes) -> None:
        self.published.append((channel, data))


class FakeLcmModule:
    LCM = FakeLcm


class FakeImage:
    """Answers each sample record with a command record of its tick (the image's layout)."""

    def __init__(self) -> None:
        self.records: list[bytes] = []

    def step(self, record: bytes) -> bytes:
        self.records.append(record)
        tick, t_s = struct.unpack_from("<qd", record)
        return struct.pack("<q7dq", tick, t_s, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 0)


def sample(tick: int, t_s: float | None = None, run_id: int = RUN_ID) -> bytes:
    s = types.sensor_sample_t()
    s.run_id, s.epoch, s.tick = run_id, PLANT_EPOCH, tick
    s.t_s = tick / 1000.0 if t_s is None else t_s
    return flight_computer.seal(s.encode())


@pytest.fixture
def bridge() -> tuple[flight_computer.Bridge, FakeImage]:
    return flight_computer.Bridge(types, FakeLcmModule, RUN_ID, 2.0, 1000.0), FakeImage()


def commands(b: flight_computer.Bridge) -> list[bytes]:
    return [d for ch, d in b.lc.published if ch == flight_computer.COMMAND]


def test_each_sample_is_stepped_once_and_its_command_is_sealed_with_our_identity(bridge: Any) -> None:
    b, image = bridge
    for k in range(3):
        b.on_sample(sample(k), image)
    assert len(image.records) == 3 and b.stats["commands_sent"] == 3 and b.stats["samples_received"] == 3
    for k, data in enumerate(commands(b)):
        assert flight_computer.sealed(data)
        c = types.actuator_cmd_t.decode(data)
        assert (c.run_id, c.epoch, c.tick, c.t_s, list(c.tau_Nm)) == (RUN_ID, b.epoch, k, k / 1000.0, [1.0, 2.0, 3.0])


def test_a_copy_of_the_last_sample_gets_the_same_command_again_unstepped(bridge: Any) -> None:
    b, image = bridge
    b.on_sample(sample(0), image)
    b.on_sample(sample(0), image)  # the plant's retransmission
    assert len(image.records) == 1
    assert commands(b)[0] == commands(b)[1]
    assert b.stats["commands_resent"] == 1 and b.stats["duplicate_samples"] == 1 and b.stats["samples_received"] == 1


@pytest.mark.parametrize("bad,counter", [
    (lambda: sample(0)[:-1] + bytes([sample(0)[-1] ^ 1]), "crc_failures"),           # corrupted
    (lambda: flight_computer.seal(types.actuator_cmd_t().encode()), "rejected_samples"),  # another type, valid CRC
    (lambda: flight_computer.seal(sample(0)[:-4] + b"\0" * 8), "rejected_samples"),       # too long, valid CRC
    (lambda: sample(0, t_s=0.5), "rejected_samples"),                                # a bad time stamp
    (lambda: sample(2), "suspect_messages"),                    # an epoch that announced nothing (not tick 0)
    (lambda: sample(0, run_id=7), "foreign_messages"),                               # another run's
])
def test_a_bad_sample_is_counted_and_never_reaches_the_image(bridge: Any, bad: Callable[[], bytes],
                                                            counter: str) -> None:
    b, image = bridge
    b.on_sample(bad(), image)
    assert image.records == [] and commands(b) == [], b.stats
    assert b.stats[counter] == 1, b.stats
    b.on_sample(sample(0), image)  # and the good one after it is taken
    assert len(image.records) == 1 and b.stats["commands_sent"] == 1


def test_a_stop_is_obeyed_only_from_the_plant_and_garbage_is_counted(bridge: Any) -> None:
    b, image = bridge
    b.on_sample(sample(0), image)  # learns the plant's epoch
    rc = types.run_control_t

    def stop(run_id: int, epoch: int) -> bytes:
        m = rc()
        m.run_id, m.epoch, m.command, m.seq, m.tick = run_id, epoch, rc.CMD_STOP, 1, 1
        return bytes(m.encode())
    assert not b.is_stop(stop(7, PLANT_EPOCH)) and not b.is_stop(stop(RUN_ID, b.epoch))
    assert not b.is_stop(os.urandom(40)) and b.stats["control_rejected"] == 1
    assert b.is_stop(stop(RUN_ID, PLANT_EPOCH))


def test_a_tick_that_skips_ahead_is_refused_in_lockstep(bridge: Any) -> None:
    b, image = bridge
    b.on_sample(sample(0), image)
    b.on_sample(sample(2), image)
    assert len(image.records) == 1 and b.stats["rejected_samples"] == 1, b.stats
    b.on_sample(sample(1), image)
    assert len(image.records) == 2 and b.stats["commands_sent"] == 2
