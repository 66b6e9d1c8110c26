"""Seeing the arm move (docs/sil.md, "The run directory"; README "Seeing the arm"): the planar
geometry written from docs/model.md §1 gives the plant's own payload pose; every run directory of
`tools/flexarm run` has arm.gif (its frame count, size and frame rate as stated) and
plots/filmstrip.png, which report.md embeds; the drawing shows the flight software's mode."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np
import pytest

from support.front_door import front_door
from support.paths import BUILD_DIR
from support.sil import needs_netns

from flexarm_py.analysis.arm_geometry import ArmDimensions, arm_pose, exaggeration_for  # noqa: E402
from flexarm_py.report import animation as an  # noqa: E402


def _log(run: Path) -> object:
    from flexarm_py.logs.lcmlog import read_log
    return read_log(run, BUILD_DIR)


@pytest.fixture(scope="module")
def stowage(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("arm") / "stowage"
    r = front_door("sim", "--scenario", "stowage", "--duration", "6", "--set", "plant.eta0_m=[0.004, -0.001]",
                   "--set", "plant.arm.link_length_m=[2.0, 2.2, 1.8]", "--set", "plant.arm.payload_radius_m=0.4",
                   "--out", str(out))
    assert r.returncode == 0, r.stderr
    return out


def test_the_geometry_gives_the_plants_payload_pose(stowage: Path) -> None:
    """Independent of the C++: the model's text, on a configured arm (other link lengths, another
    payload radius), with the flexible link deflected."""
    from flexarm_py.logs.lcmlog import config_toml_of
    from flexarm_py.logs.lcmlog import TRUTH
    log = _log(stowage / "sim.lcmlog")
    truth = log.channels[TRUTH]  # type: ignore[attr-defined]
    dims = ArmDimensions.of_config(config_toml_of(log))  # type: ignore[arg-type]
    assert dims.link_length_m == (2.0, 2.2, 1.8) and dims.payload_radius_m == 0.4
    arm = arm_pose(truth["q"], dims)
    assert np.max(np.abs(arm.payload - truth["payload_pose"][:, :2])) < 1e-12
    assert np.max(np.abs(np.angle(np.exp(1j * (arm.payload_angle - truth["payload_pose"][:, 2]))))) < 1e-12
    # Link 3's ends are the chord's, its middle deflected by eta1 (w(L/2) = eta1), as drawn.
    assert np.allclose(arm.link3[:, 0], arm.joints[:, 2]) and np.allclose(arm.link3[:, -1], arm.joints[:, 3])
    mid = arm.link3[:, arm.link3.shape[1] // 2] - 0.5 * (arm.joints[:, 2] + arm.joints[:, 3])
    assert np.allclose(np.linalg.norm(mid, axis=1), np.abs(truth["q"][:, 6]), atol=1e-12)
    assert np.abs(truth["q"][0, 6] - 0.004) < 1e-12  # the deflection is there to see


def test_sim_draws_the_arm_unless_told_not_to(stowage: Path, tmp_path: Path) -> None:
    from PIL import Image
    assert Image.open(stowage / "arm.gif").n_frames == 60 and (stowage / "plots" / "filmstrip.png").is_file()
    r = front_door("sim", "--duration", "1", "--no-animation", "--out", str(tmp_path / "bare"))
    assert r.returncode == 0 and not (tmp_path / "bare" / "arm.gif").exists(), r.stderr


def test_the_exaggeration_is_a_round_factor_that_makes_the_deflection_visible() -> None:
    assert exaggeration_for(np.array([[1.6e-5, 0.0]])) == 5000.0
    assert exaggeration_for(np.array([[0.3, 0.0]])) == 1.0 and exaggeration_for(np.zeros((3, 2))) == 1.0
    assert exaggeration_for(np.array([[1e-12, 0.0]])) == 1e5


def test_frames_are_one_per_tenth_of_a_second_and_bounded() -> None:
    t = np.arange(20001) / 1000.0
    idx = an.frame_ticks(t)
    assert len(idx) == 201 and idx[0] == 0 and idx[-1] == 20000
    assert len(an.frame_ticks(np.arange(3_600_001) / 1000.0)) == an.MAX_FRAMES


@needs_netns
def test_a_run_directory_has_the_animation_and_the_report_its_filmstrip(tmp_path: Path) -> None:
    from PIL import Image
    out = tmp_path / "run"
    faults = tmp_path / "faults.toml"
    faults.write_text('[[faults.sensor]]\nchannel = "joint_angle[1]"\nkind = "nan"\nstart_s = 1.0\nduration_s = 0.5\n')
    r = front_door("run", "--duration", "3", "--faults", str(faults), "--out", str(out))
    assert r.returncode == 0, r.stderr
    gif = Image.open(out / "arm.gif")
    assert gif.format == "GIF" and gif.n_frames == 30 and gif.size == (640, 336)
    assert gif.info["duration"] == 1000 // an.FPS and gif.info.get("loop") == 0
    frames = []
    for k in range(gif.n_frames):
        gif.seek(k)
        frames.append(np.asarray(gif.convert("RGB"), dtype=np.int16))
    assert all(np.abs(frames[0] - f).sum() > 0 for f in frames[1:])  # the arm moves, the clock runs
    # The mode badge of each frame has the colour of the flight software's mode at its tick (the
    # command's), and the NaN encoder takes it out of normal mode in some frames.
    from flexarm_py.logs.lcmlog import COMMAND, TRUTH
    log = _log(out / "run.lcmlog")
    t, tc = log.channels[TRUTH]["t_s"], log.channels[COMMAND]["t_s"]  # type: ignore[attr-defined]
    mode = log.channels[COMMAND]["mode"]  # type: ignore[attr-defined]
    ticks = an.frame_ticks(t)
    want = mode[np.clip(np.searchsorted(tc, t[ticks], side="right") - 1, 0, len(tc) - 1)]
    assert len(want) == len(frames) and want[0] == 0 and (want != 0).any(), want

    def badge(frame: np.ndarray) -> np.ndarray:
        h, w = frame.shape[:2]
        patch = frame[int(0.06 * h):int(0.12 * h), int(0.40 * w):int(0.5 * w)].reshape(-1, 3)
        return patch[np.argmax(patch.max(axis=1) - patch.min(axis=1))]  # its most saturated pixel
    colours = np.array([[int(c[i:i + 2], 16) for i in (1, 3, 5)] for c in an.MODE_COLOURS])
    seen = [int(np.argmin(np.abs(colours - badge(frame)).sum(axis=1))) for frame in frames]  # the nearest
    assert seen == [int(m) for m in want], (seen, want)
    strip = Image.open(out / "plots" / "filmstrip.png")
    assert strip.format == "PNG" and strip.size == (3 * 256, 2 * 256)
    report = (out / "report.md").read_text()
    assert "![The arm at key moments](plots/filmstrip.png)" in report and "[arm.gif](arm.gif), 30 frames" in report


# --- the run in Foxglove: the recording and the server --------------------------------------------

REQS = '[requirements]\ngrip = { metric = "contact_force_N", min = 0.0, max = 100.0 }\nno_safe = { metric = "modes.firmware.safe_ticks", max = 0 }\n'


@pytest.fixture(scope="module")
def faulted(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 3 s SIL run with a NaN encoder (hold, safe, recovery) and two requirements (one fails)."""
    d = tmp_path_factory.mktemp("view")
    (d / "faults.toml").write_text('[[faults.sensor]]\nchannel = "joint_angle[1]"\nkind = "nan"\n'
                                   'start_s = 1.0\nduration_s = 0.5\n')
    (d / "req.toml").write_text(REQS)
    r = front_door("run", "--duration", "3", "--scenario", "stowage", "--faults", str(d / "faults.toml"),
                   "--requirements", str(d / "req.toml"), "--no-report", "--out", str(d / "run"))
    assert r.returncode == 8, r.stdout + r.stderr  # no_safe fails: the fault took it safe
    return d / "run"


def _decoded(path: Path, topics: list[str]) -> list[tuple[str, int, object]]:
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory
    with open(path, "rb") as f:
        return [(ch.topic, msg.log_time, dec) for _, ch, msg, dec in
                make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(topics=topics)]


@needs_netns
def test_the_recording_is_the_arm_of_the_logged_truth_read_back_with_foxgloves_reader(faulted: Path,
                                                                                     tmp_path: Path) -> None:
    out = tmp_path / "view.mcap"
    r = front_door("view", str(faulted), "--out", str(out))
    assert r.returncode == 0 and "open it in Foxglove" in r.stdout, r.stdout + r.stderr
    from mcap.reader import make_reader
    with open(out, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    topics = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
    assert topics["/arm/scene"] == "foxglove.SceneUpdate" and topics["/arm/tf"] == "foxglove.FrameTransforms"
    assert topics["/arm/events"] == topics["/arm/requirements"] == "foxglove.Log"
    assert {"FLEXARM_TRUTH", "FLEXARM_SAMPLE", "FLEXARM_COMMAND", "FLEXARM_MODE"} <= set(topics)

    from flexarm_py.logs.lcmlog import TRUTH
    from flexarm_py.logs.tables import LOG_TIME, read_tables, run_log
    truth = read_tables(run_log(faulted), BUILD_DIR).tables[TRUTH].columns
    by_time = {int(ns) * 1000: k for k, ns in enumerate(truth[LOG_TIME].tolist())}
    scenes = _decoded(out, ["/arm/scene"])
    assert len(scenes) == 3 * 50  # SCENE_HZ over 3 s (its last tick at 2.999 s)
    from flexarm_py.logs.lcmlog import config_toml_of
    dims = ArmDimensions.of_config(config_toml_of(_log(faulted / "run.lcmlog")))  # type: ignore[arg-type]
    for _, ns, dec in scenes[::17]:
        k = by_time[ns]  # each frame is its truth message's, on the log's clock
        ents = {e.id: e for e in dec.entities}  # type: ignore[attr-defined]
        want = arm_pose(truth["q"][k:k + 1], dims, float(ents["mode"].texts[0].text.split(" x ")[-1].rstrip(")")))
        centre = ents["payload"].cylinders[0].pose.position
        assert abs(centre.x - truth["payload_pose"][k, 0]) < 1e-12 and abs(centre.y - truth["payload_pose"][k, 1]) < 1e-12
        rigid, flex = ents["links"].lines
        assert np.allclose([[p.x, p.y] for p in rigid.points], want.joints[0, :3], atol=1e-12)
        assert np.allclose([[p.x, p.y] for p in flex.points], want.link3[0], atol=1e-12)
    events = [dec.message for _, _, dec in _decoded(out, ["/arm/events"])]  # type: ignore[attr-defined]
    assert any("nan joint_angle[1]" in e for e in events) and any("normal -> hold" in e for e in events), events
    verdicts = [dec.message for _, _, dec in _decoded(out, ["/arm/requirements"])]  # type: ignore[attr-defined]
    assert sorted(v.split(":")[0] for v in verdicts) == ["FAIL no_safe", "PASS grip"], verdicts
    # export --mcap carries the same scene.
    ex = tmp_path / "export.mcap"
    assert front_door("export", str(faulted), "--mcap", str(ex)).returncode == 0
    assert [(t, ns) for t, ns, _ in _decoded(ex, ["/arm/scene"])] == [(t, ns) for t, ns, _ in scenes]


def test_view_refuses_what_it_cannot_show(tmp_path: Path) -> None:
    r = front_door("view", str(tmp_path), "--out", str(tmp_path / "x.mcap"))
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    r = front_door("view", str(tmp_path), "--out", str(tmp_path / "x.txt"))
    assert r.returncode == 2 and "must end in .mcap" in r.stderr, r.stderr


def _free_port() -> int:
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


async def _live_client(port: int, want: int, timeout_s: float, advertised: Optional[set[str]] = None) -> list[object]:
    """A Foxglove WebSocket client: subscribes to the scene's channels as they are advertised and
    returns the /arm/scene messages, decoded with the schema the server advertised (at most `want`)."""
    import asyncio
    import base64
    import json

    import websockets
    from mcap.records import Schema
    from mcap_protobuf.decoder import DecoderFactory

    for _ in range(600):
        try:
            ws = await websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"])  # type: ignore[list-item]
            break
        except OSError:
            await asyncio.sleep(0.05)
    got: list[object] = []
    decoders: dict[int, tuple[str, object]] = {}
    async with ws:
        loop = asyncio.get_running_loop()
        end = loop.time() + timeout_s
        while len(got) < want and loop.time() < end:
            try:
                m = await asyncio.wait_for(ws.recv(), max(0.1, end - loop.time()))
            except (asyncio.TimeoutError, websockets.ConnectionClosed):
                break
            if isinstance(m, str):
                d = json.loads(m)
                if d["op"] == "advertise":  # the scene's channels (protobuf; the log's are JSON)
                    if advertised is not None:
                        advertised.update(c["topic"] for c in d["channels"])
                    scene = [c for c in d["channels"] if c["encoding"] == "protobuf"]
                    for c in scene:
                        decoders[c["id"]] = (c["topic"], DecoderFactory().decoder_for("protobuf", Schema(
                            id=c["id"], name=c["schemaName"], encoding="protobuf", data=base64.b64decode(c["schema"]))))
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                        {"id": c["id"], "channelId": c["id"]} for c in scene]}))
            elif m[0] == 1:
                topic, decode = decoders[int.from_bytes(m[1:5], "little")]
                if topic == "/arm/scene":
                    got.append(decode(m[13:]))  # type: ignore[operator]
    return got


@needs_netns
def test_the_server_plays_the_run_to_a_foxglove_client(faulted: Path) -> None:
    """`view RUN` serves the recording over Foxglove's WebSocket protocol: a client (here the test's,
    with the `websockets` library) gets the channels advertised and, subscribed, the scene's
    messages, which decode with the advertised schema as the recording's do."""
    import asyncio
    import subprocess
    import sys
    import time

    from support.paths import FRONT_DOOR
    port = _free_port()
    p = subprocess.Popen([sys.executable, str(FRONT_DOOR), "view", str(faulted), "--port", str(port), "--speed", "6"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        t0 = time.monotonic()
        topics: set[str] = set()
        got = asyncio.run(_live_client(port, 20, 60.0, topics))
        out, err = p.communicate(timeout=60)
    finally:
        p.kill()
    assert len(got) == 20, len(got)
    assert {"/arm/scene", "/arm/tf", "/arm/events", "FLEXARM_TRUTH", "FLEXARM_SAMPLE"} <= topics, sorted(topics)
    assert p.returncode == 0, out + err
    assert all({"base", "links", "payload"} <= {e.id for e in g.entities} for g in got)  # type: ignore[attr-defined]
    assert "played" in out and "3.0 s of the run" in out, out
    assert time.monotonic() - t0 > 3.0 / 6 * 0.8  # paced by the simulated time, not dumped at once


# --- live: `run --view` ----------------------------------------------------------------------------

@needs_netns
def test_a_live_view_streams_the_running_sil_and_changes_nothing_in_it(tmp_path: Path) -> None:
    """`run --view`: a client connected during a lockstep run receives the arm (decoded SceneUpdate
    messages drawn from the samples: the payload where the truth has it, ideal sensors), and the
    run's log_digest is the in-process run's (the listener only listened); a run whose viewer
    never connects is the same run too."""
    import asyncio
    import json
    import subprocess
    import sys

    from support.paths import FRONT_DOOR
    port = _free_port()
    p = subprocess.Popen([sys.executable, str(FRONT_DOOR), "run", "--duration", "4", "--view", "--view-port", str(port),
                          "--no-report", "--out", str(tmp_path / "live")], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    try:
        got = asyncio.run(_live_client(port, 40, 120.0))
        out, err = p.communicate(timeout=300)
    finally:
        p.kill()
    assert p.returncode == 0, out + err
    assert f"live view on ws://127.0.0.1:{port}" in err
    assert len(got) >= 20, len(got)
    assert all({"base", "links", "payload", "mode"} <= {e.id for e in g.entities} for g in got)  # type: ignore[attr-defined]
    view = json.loads((tmp_path / "live" / "view.json").read_text())
    assert view["subscribed"] and view["frames"] >= len(got) and view["listener_sent"] == view["frames"], view
    assert view["frames"] <= 4 * 20 + 1 and view["modes"][0] == "normal", view
    from flexarm_py.logs.lcmlog import TRUTH
    truth = _log(tmp_path / "live" / "run.lcmlog").channels[TRUTH]  # type: ignore[attr-defined]
    for g in got[::5]:
        ents = {e.id: e for e in g.entities}  # type: ignore[attr-defined]
        tick = int(round(float(ents["mode"].texts[0].text.split()[2]) * 1000))  # "t = 1.25 s  normal ..."
        k = int(np.flatnonzero(truth["tick"] == tick)[0])
        c = ents["payload"].cylinders[0].pose.position
        assert abs(c.x - truth["payload_pose"][k, 0]) < 1e-9 and abs(c.y - truth["payload_pose"][k, 1]) < 1e-9, tick
    live = json.loads((tmp_path / "live" / "metrics.json").read_text())["log_digest"]
    ref = front_door("sim", "--duration", "4", "--no-animation", "--out", str(tmp_path / "sim"))
    assert ref.returncode == 0
    assert live == json.loads((tmp_path / "sim" / "metrics.json").read_text())["log_digest"]
    lonely = front_door("run", "--duration", "4", "--view", "--view-port", "0", "--no-report", "--out",
                        str(tmp_path / "alone"))
    assert lonely.returncode == 0, lonely.stderr
    assert json.loads((tmp_path / "alone" / "metrics.json").read_text())["log_digest"] == live
    assert json.loads((tmp_path / "alone" / "view.json").read_text())["subscribed"] is False


def test_a_live_view_is_refused_where_it_cannot_listen(tmp_path: Path) -> None:
    r = front_door("run", "--duration", "1", "--transport", "can", "--view", "--out", str(tmp_path / "x"))
    assert r.returncode == 2 and "--view: over LCM only" in r.stderr and not (tmp_path / "x").exists(), r.stderr
