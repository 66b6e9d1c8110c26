"""The run's scene in Foxglove's well-known schemas (foxglove-sdk's messages, protobuf), for
Foxglove's 3D, Log and Plot panels (README "Seeing the arm"):

    /arm/tf            foxglove.FrameTransforms  world -> base, link1, link2, link3, payload
    /arm/scene         foxglove.SceneUpdate      the base and the payload (cylinders), links 1-2 and
                                                 link 3's deflected shape (lines, the deflection times
                                                 the stated exaggeration), the desired path (once) and
                                                 the payload's path so far, the mode as text
    /arm/events        foxglove.Log              injected faults and mode changes (report/faults.py's
                                                 timeline), at their time
    /arm/requirements  foxglove.Log              each requirement's verdict, at the run's end

The plane of the arm is the scene's z = 0 plane. SCENE_HZ frames per simulated second of the
truth channel (decimated: a 20 s run is 1000 scene frames). Each message is (topic, schema,
log time [ns], bytes): logs/exporters.write_mcap puts them beside the run's channels."""

from __future__ import annotations

import math
from typing import Any, Iterator, Optional

import numpy as np

from ..analysis.arm_geometry import ArmDimensions, ArmPose, arm_pose, exaggeration_for
from ..logs.exporters import Encoded
from ..logs.lcmlog import COMMAND, TRUTH, RunLog, config_toml_of
from .faults import timeline

SCENE_HZ = 50
FRAME = "world"
TF, SCENE, EVENTS, REQUIREMENTS = "/arm/tf", "/arm/scene", "/arm/events", "/arm/requirements"
LINK_THICKNESS_M = 0.08
MODES = ("normal", "hold", "safe", "recovering")


def _m() -> Any:
    from foxglove import messages
    return messages


def encode(topic: str, msg: Any, ns: int) -> Encoded:
    schema = type(msg).get_schema()
    return Encoded(topic, schema.name, bytes(schema.data), ns, bytes(msg.encode()))


def timestamp(ns: int) -> Any:
    return _m().Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


def _quat(angle: float) -> Any:
    return _m().Quaternion(x=0.0, y=0.0, z=math.sin(angle / 2), w=math.cos(angle / 2))


def _pose(x: float, y: float, angle: float = 0.0, z: float = 0.0) -> Any:
    m = _m()
    return m.Pose(position=m.Vector3(x=float(x), y=float(y), z=z), orientation=_quat(float(angle)))


def _colour(hex_rgb: str, a: float = 1.0) -> Any:
    return _m().Color(r=int(hex_rgb[1:3], 16) / 255, g=int(hex_rgb[3:5], 16) / 255, b=int(hex_rgb[5:7], 16) / 255, a=a)


def _line(points: np.ndarray, colour: Any, thickness: float = LINK_THICKNESS_M, z: float = 0.0) -> Any:
    m = _m()
    return m.LinePrimitive(type=m.LinePrimitiveLineType.LineStrip, pose=_pose(0.0, 0.0), thickness=thickness,
                           scale_invariant=False, color=colour,
                           points=[m.Point3(x=float(p[0]), y=float(p[1]), z=z) for p in points])


def frame_messages(ns: int, t: float, arm: ArmPose, i: int, dims: ArmDimensions, mode: int, trail: np.ndarray,
                   desired: Optional[np.ndarray] = None) -> Iterator[Encoded]:
    """One frame: /arm/tf and /arm/scene at log time ns of row i of `arm` (the simulated time t,
    the flight software's mode, the payload's path so far; the desired path when given, once)."""
    m = _m()
    ts = timestamp(ns)
    grey, dark, purple, blue = _colour("#bbbbbb", 0.8), _colour("#333333"), _colour("#9467bd"), _colour("#1f77b4", 0.8)
    frames = [("base", arm.base[i], arm.base_angle[i])] + \
        [(f"link{k + 1}", arm.joints[i, k], float(np.arctan2(*(arm.joints[i, k + 1] - arm.joints[i, k])[::-1])))
         for k in range(3)] + [("payload", arm.payload[i], arm.payload_angle[i])]
    yield encode(TF, m.FrameTransforms(transforms=[
        m.FrameTransform(timestamp=ts, parent_frame_id=FRAME, child_frame_id=name,
                         translation=m.Vector3(x=float(p[0]), y=float(p[1]), z=0.0), rotation=_quat(float(a)))
        for name, p, a in frames]), ns)
    label = MODES[mode] if 0 <= mode < len(MODES) else "?"
    entities = [
        m.SceneEntity(timestamp=ts, frame_id=FRAME, id="base", cylinders=[m.CylinderPrimitive(
            pose=_pose(arm.base[i, 0], arm.base[i, 1], arm.base_angle[i], -0.05),
            size=m.Vector3(x=2 * dims.base_radius_m, y=2 * dims.base_radius_m, z=0.1), color=grey)]),
        m.SceneEntity(timestamp=ts, frame_id=FRAME, id="links", lines=[
            _line(arm.joints[i, :3], dark), _line(arm.link3[i], purple)]),
        m.SceneEntity(timestamp=ts, frame_id=FRAME, id="payload", cylinders=[m.CylinderPrimitive(
            pose=_pose(arm.payload[i, 0], arm.payload[i, 1], arm.payload_angle[i]),
            size=m.Vector3(x=2 * dims.payload_radius_m, y=2 * dims.payload_radius_m, z=0.1), color=blue)]),
        m.SceneEntity(timestamp=ts, frame_id=FRAME, id="payload_path", lines=[_line(trail, _colour("#1f77b4"), 0.01, 0.06)]),
        m.SceneEntity(timestamp=ts, frame_id=FRAME, id="mode", texts=[m.TextPrimitive(
            pose=_pose(arm.base[i, 0], arm.base[i, 1] - dims.base_radius_m - 0.4), billboard=True, font_size=14.0,
            scale_invariant=True, color=dark, text=f"t = {t:.2f} s  {label}  (link 3 deflection x {arm.exaggeration:g})")]),
    ]
    if desired is not None:
        entities.append(m.SceneEntity(timestamp=ts, frame_id=FRAME, id="desired_path", lines=[
            _line(desired, _colour("#000000", 0.6), 0.01, 0.05)]))
    yield encode(SCENE, m.SceneUpdate(entities=entities), ns)


def scene_ticks(t: np.ndarray, hz: int = SCENE_HZ) -> np.ndarray:
    """Indices of the truth ticks drawn: one per 1 / hz s, the last tick last."""
    n = max(2, int(np.floor((t[-1] - t[0]) * hz)) + 1)
    idx: np.ndarray = np.unique(np.clip(np.searchsorted(t, np.linspace(t[0], t[-1], n)), 0, len(t) - 1))
    return idx


def scene_messages(log: RunLog, metrics: Optional[dict[str, Any]], rate_hz: float,
                   truth_log_us: Optional[np.ndarray] = None) -> Iterator[Encoded]:
    """The run's /arm/* messages in time order per topic. Stamped on the log's clock beside its
    channels: a frame with its truth event's log time (truth_log_us, one per truth message), an
    event at its time interpolated on that clock; without truth_log_us, on the simulated time."""
    m = _m()
    truth = log.channels[TRUTH]
    t = np.asarray(truth["t_s"], dtype=float)
    wall = truth_log_us is not None and len(truth_log_us) == len(t) and len(t) > 1

    def clock(x: float) -> int:
        assert truth_log_us is not None
        return int(round(float(np.interp(x, t, np.asarray(truth_log_us, dtype=float))) * 1000)) if wall \
            else int(round(x * 1e9))

    q = np.asarray(truth["q"], dtype=float)
    dims = ArmDimensions.of_config(config_toml_of(log))
    arm = arm_pose(q, dims, exaggeration_for(q[:, 6:8]))
    cmd = log.channels.get(COMMAND)
    mode = np.zeros(len(t), dtype=np.int64)
    if cmd is not None and cmd["t_s"].size:
        at = np.clip(np.searchsorted(cmd["t_s"], t, side="right") - 1, 0, cmd["t_s"].size - 1)
        mode = np.asarray(cmd["mode"], dtype=np.int64)[at]
    from ..analysis.metrics import desired_pose
    des = desired_pose(log, t)
    trail_every = max(1, int(round(0.1 * rate_hz)))
    payload = np.asarray(truth["payload_pose"], dtype=float)
    for i in scene_ticks(t).tolist():
        ns = int(truth_log_us[i]) * 1000 if wall and truth_log_us is not None else clock(float(t[i]))
        trail = np.vstack([payload[: i + 1: trail_every, :2], payload[i:i + 1, :2]])
        yield from frame_messages(ns, float(t[i]), arm, i, dims, int(mode[i]), trail,
                                  des[::trail_every, :2] if i == 0 else None)
    for when, source, what, detail in timeline(log, rate_hz):
        injected = source == "injected"
        ns = clock(float(when))
        yield encode(EVENTS, m.Log(timestamp=timestamp(ns), level=m.LogLevel.Warning if injected else m.LogLevel.Info,
                                     message=f"t = {when} s: {what}: {detail}", name=source), ns)
    req = (metrics or {}).get("requirements")
    if isinstance(req, dict):
        end = clock(float(t[-1]))
        for name, r in req.get("results", {}).items():
            ok = r.get("verdict") == "PASS"
            yield encode(REQUIREMENTS, m.Log(timestamp=timestamp(end), level=m.LogLevel.Info if ok else m.LogLevel.Error,
                                               message=f"{r.get('verdict')} {name}: {r.get('what', '')} = {r.get('value')} "
                                                       f"(required {r.get('bound', '?')})",
                                               name="requirements"), end)


def run_scene(log_path: Any, run_dir: Any, build: Any, truth_log_us: Optional[np.ndarray]) -> list[Encoded]:
    """The scene of a run directory's log ([] when its log has no truth channel to draw)."""
    import json
    from pathlib import Path

    from ..logs.lcmlog import read_log

    log = read_log(Path(log_path), Path(build))
    if TRUTH not in log.channels or log.channels[TRUTH]["t_s"].size < 2:
        return []
    t = np.asarray(log.channels[TRUTH]["t_s"], dtype=float)
    rate = float(round(1.0 / float(np.median(np.diff(t)))))
    try:
        metrics = json.loads((Path(run_dir) / "metrics.json").read_text())
    except (OSError, ValueError):
        metrics = None  # a run that did not complete: no verdicts to show
    return list(scene_messages(log, metrics, rate, truth_log_us))
