"""`tools/flexarm export RUN --mcap OUT.mcap --csv DIR` (tools/flexarm_py/commands/export.py): of a
`sim` run, an LCM `run` and a CAN `run` (3 s each), the MCAP file read back with the mcap reader and
the CSV files, against the run's log decoded here on its own (lcm.EventLog and the generated types):
every channel's message count, the first and last sample bit for bit, the schemas, the decoded CAN
signals against cantools; and bad inputs: one line, the documented exit code.
"""

from __future__ import annotations

import csv
import importlib
import json
import os
import subprocess
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

from support.paths import BUILD_DIR, FRONT_DOOR

from flexarm_py import exit_codes  # noqa: E402
from flexarm_py.can import dbc as can_dbc  # noqa: E402

lcm = pytest.importorskip("lcm")
mcap_reader = pytest.importorskip("mcap.reader")

BATCHED = {"FLEXARM_TELEMETRY", "FLEXARM_TIMING"}  # one message per record of the batch


def flexarm(*args: str, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, str(FRONT_DOOR), *args], capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def types() -> ModuleType:
    sys.path.insert(0, str(Path(os.environ.get("FLEXARM_LCM_PY", BUILD_DIR / "lcm_gen" / "python"))))
    return importlib.import_module("flexarm")


def _made(out: Path, *args: str) -> Path:
    r = flexarm(*args, "--duration", "3", "--out", str(out))
    assert r.returncode == 0, f"flexarm {' '.join(args)} failed (exit {r.returncode}):\n{r.stderr[-3000:]}"
    return out


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("runs")
    return {"sim": _made(d / "sim", "sim"), "lcm": _made(d / "lcm", "run", "--no-report"),
            "can": _made(d / "can", "run", "--transport", "can", "--no-report")}


class Expected:
    """What the run's log holds, decoded here: messages per channel, samples, CAN frames."""

    def __init__(self, log: Path, types: ModuleType) -> None:
        self.counts: dict[str, int] = {}
        self.samples: list[Any] = []
        self.frames: list[Any] = []
        for ev in lcm.EventLog(str(log), "r"):
            ch = ev.channel
            n = 1
            if ch == "FLEXARM_TELEMETRY":
                n = types.ctrl_telemetry_batch_t.decode(ev.data).count
            elif ch == "FLEXARM_TIMING":
                n = types.timing_batch_t.decode(ev.data).count
            elif ch == "FLEXARM_SAMPLE":
                self.samples.append(types.sensor_sample_t.decode(ev.data))
            elif ch == "FLEXARM_CAN":
                self.frames.append(types.can_frame_t.decode(ev.data))
            self.counts[ch] = self.counts.get(ch, 0) + n


@pytest.fixture(scope="module", params=["sim", "lcm", "can"])
def exported(request: pytest.FixtureRequest, runs: dict[str, Path], types: ModuleType,
             tmp_path_factory: pytest.TempPathFactory) -> tuple[str, Path, Path, Expected, str]:
    kind = request.param
    out = tmp_path_factory.mktemp(f"export-{kind}")
    r = flexarm("export", str(runs[kind]), "--mcap", str(out / "run.mcap"), "--csv", str(out / "csv"))
    assert r.returncode == 0, r.stderr
    log = runs[kind] / ("sim.lcmlog" if kind == "sim" else "run.lcmlog")
    return kind, out / "run.mcap", out / "csv", Expected(log, types), r.stdout


def _mcap(path: Path) -> tuple[dict[str, Any], dict[str, list[Any]]]:
    """The log's channels (topic -> (schema, channel)) and every message's JSON, by topic, in file
    order; the arm's scene (/arm/*: Foxglove's schemas, protobuf, tests/py/test_arm_view.py reads
    them) apart, checked for its encoding and counted under SCENE."""
    with open(path, "rb") as f:
        reader = mcap_reader.make_reader(f)
        summary = reader.get_summary()
        channels = {c.topic: (summary.schemas[c.schema_id], c) for c in summary.channels.values()}
        messages: dict[str, list[Any]] = {t: [] for t in channels}
        for _, channel, message in reader.iter_messages(log_time_order=False):
            if channel.topic.startswith("/arm/"):
                assert channel.message_encoding == "protobuf" and summary.schemas[channel.schema_id].name.startswith(
                    "foxglove."), channel
                messages[channel.topic].append((message.log_time, None))
                continue
            messages[channel.topic].append((message.log_time, json.loads(message.data)))
    scene = {t for t in channels if t.startswith("/arm/")}
    SCENE.update({t: len(messages.pop(t)) for t in scene})
    return {t: c for t, c in channels.items() if t not in scene}, messages


SCENE: dict[str, int] = {}  # the scene topics of the last file read, and their message counts


def test_every_channel_has_the_log_s_messages(exported: tuple[str, Path, Path, Expected, str]) -> None:
    kind, mcap_path, csv_dir, expected, stdout = exported
    channels, messages = _mcap(mcap_path)
    lcm_topics = {t: len(m) for t, m in messages.items() if not t.startswith("FLEXARM_CAN/")}
    assert lcm_topics == expected.counts
    for must in ("FLEXARM_SAMPLE", "FLEXARM_COMMAND", "FLEXARM_TRUTH", "FLEXARM_TELEMETRY", "FLEXARM_RUN_INFO"):
        assert expected.counts[must] > 0, must
    if kind != "sim":
        assert expected.counts["FLEXARM_TIMING"] == 3000
    assert ("FLEXARM_RUN_CONTROL" in expected.counts) == (kind == "lcm")  # the LCM SIL's handshake, heartbeats, STOP
    assert ("FLEXARM_CAN" in expected.counts) == (kind == "can")
    assert expected.counts["FLEXARM_SAMPLE"] == 3000 and expected.counts["FLEXARM_TELEMETRY"] == 3000
    for topic, n in lcm_topics.items():  # the CSV files have as many rows, and stdout says so
        with open(csv_dir / f"{topic}.csv", newline="") as f:
            assert sum(1 for _ in csv.reader(f)) == n + 1, topic
        assert any(line.split()[:1] == [topic] and f" {n} messages" in line for line in stdout.splitlines()), topic
    for topic, (schema, channel) in channels.items():
        assert channel.message_encoding == "json" and schema.encoding == "jsonschema"
        props = json.loads(schema.data)["properties"]
        assert all(set(props) == set(m) for _, m in messages[topic]), topic
    assert channels["FLEXARM_SAMPLE"][0].name == "flexarm.sensor_sample_t"
    assert channels["FLEXARM_TELEMETRY"][0].name == "flexarm.ctrl_telemetry_batch_t"
    assert SCENE["/arm/scene"] == SCENE["/arm/tf"] == 150, SCENE  # 50 frames per simulated second
    assert "the arm's scene in Foxglove's schemas on /arm/scene, /arm/tf" in stdout


def test_the_samples_are_the_log_s_bit_for_bit(exported: tuple[str, Path, Path, Expected, str],
                                               types: ModuleType) -> None:
    kind, mcap_path, csv_dir, expected, _ = exported
    channels, messages = _mcap(mcap_path)
    samples = messages["FLEXARM_SAMPLE"]
    props = json.loads(channels["FLEXARM_SAMPLE"][0].data)["properties"]
    assert set(types.sensor_sample_t.__slots__) <= set(props)  # every field of the type, by name
    with open(csv_dir / "FLEXARM_SAMPLE.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    for i in (0, -1):
        want = expected.samples[i]
        log_time, got = samples[i]
        assert got["joint_angle"] == list(want.joint_angle) and got["tick"] == want.tick
        assert got["grip_force_N"] == want.grip_force_N and got["hook_rate_mps"] == want.hook_rate_mps
        assert got["tick_time_s"] == want.tick / 1000.0 and got["log_time_us"] * 1000 == log_time
        assert [float(rows[i][f"joint_angle[{k}]"]) for k in range(3)] == list(want.joint_angle)
        assert float(rows[i]["modal_rate[1]"]) == want.modal_rate[1] and int(rows[i]["tick"]) == want.tick
    assert [m["tick"] for _, m in samples] == [s.tick for s in expected.samples]
    assert samples[-1][1]["tick"] == 2999


def test_can_frames_are_raw_and_decoded_by_the_dbc(exported: tuple[str, Path, Path, Expected, str]) -> None:
    kind, mcap_path, csv_dir, expected, _ = exported
    if kind != "can":
        pytest.skip("a CAN run's channels")
    _, messages = _mcap(mcap_path)
    db = can_dbc.load("fd")
    by_name: dict[str, list[Any]] = {}
    for fr in expected.frames:
        by_name.setdefault(db.get_message_by_frame_id(fr.id).name, []).append(fr)
    decoded = {t.split("/", 1)[1]: m for t, m in messages.items() if t.startswith("FLEXARM_CAN/")}
    assert {k: len(v) for k, v in decoded.items()} == {k: len(v) for k, v in by_name.items()}
    assert sum(len(v) for v in decoded.values()) == len(messages["FLEXARM_CAN"]) == expected.counts["FLEXARM_CAN"]
    raw = messages["FLEXARM_CAN"][100][1]
    assert raw["id"] == expected.frames[100].id and bytes(raw["data"]) == expected.frames[100].data
    for name in ("ACT_CMD", "JD2_STATE", "SYNC"):
        frame = by_name[name][-1]
        want = db.get_message_by_name(name).decode(frame.data[:frame.len], decode_choices=False)
        got = decoded[name][-1][1]
        assert {k: got[k] for k in want} == want and got["e2e"] == "ok" and got["tick"] == frame.tick, name
        with open(csv_dir / f"FLEXARM_CAN.{name}.csv", newline="") as f:
            rows = list(csv.DictReader(f))
        assert len(rows) == len(by_name[name]) and float(rows[-1][next(iter(want))]) == next(iter(want.values()))


def test_help() -> None:
    r = flexarm("export", "--help")
    assert r.returncode == 0 and "--mcap" in r.stdout and "--csv" in r.stdout and "Foxglove" in r.stdout


def _refused(r: subprocess.CompletedProcess[str], code: int, names: Path) -> None:
    assert r.returncode == code, (r.returncode, r.stderr)
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("flexarm: error:")]
    assert len(lines) == 1 and str(names) in lines[0], r.stderr
    assert "Traceback" not in r.stderr


def test_bad_inputs_fail_with_one_line_and_the_exit_code(tmp_path: Path, runs: dict[str, Path]) -> None:
    sim = runs["sim"]
    out = str(tmp_path / "x.mcap")
    _refused(flexarm("export", str(tmp_path / "missing"), "--mcap", out), exit_codes.BAD_CONFIGURATION,
             tmp_path / "missing")
    empty = tmp_path / "empty"
    empty.mkdir()
    _refused(flexarm("export", str(empty), "--mcap", out), exit_codes.BAD_CONFIGURATION, empty)
    (tmp_path / "file").write_text("x")
    _refused(flexarm("export", str(tmp_path / "file"), "--mcap", out), exit_codes.BAD_CONFIGURATION, tmp_path / "file")
    for garbage, data in (("notlcm", b"not an LCM log at all"), ("damaged", b"\xed\xa1\xda\x01" + bytes(range(256)) * 4)):
        d = tmp_path / garbage
        d.mkdir()
        (d / "run.lcmlog").write_bytes(data)
        _refused(flexarm("export", str(d), "--mcap", out), exit_codes.BAD_CONFIGURATION, d / "run.lcmlog")
    # Unwritable outputs: under a regular file, so whoever runs the test cannot write there.
    _refused(flexarm("export", str(sim), "--mcap", str(tmp_path / "file" / "x.mcap")), exit_codes.IO, tmp_path / "file")
    _refused(flexarm("export", str(sim), "--csv", str(tmp_path / "file" / "csv")), exit_codes.IO, tmp_path / "file")
    # Usage: no output, a wrong suffix, a CSV directory in use.
    r = flexarm("export", str(sim))
    assert r.returncode == exit_codes.BAD_CONFIGURATION and "--mcap" in r.stderr and "Traceback" not in r.stderr
    _refused(flexarm("export", str(sim), "--mcap", str(tmp_path / "x.json")), exit_codes.BAD_CONFIGURATION,
             tmp_path / "x.json")
    _refused(flexarm("export", str(sim), "--csv", str(tmp_path)), exit_codes.BAD_CONFIGURATION, tmp_path)
    assert not (tmp_path / "x.mcap").exists() and not list(tmp_path.glob("*.part"))
