"""Seeing the arm move (docs/sil.md, "The run directory"; README "Seeing the arm"): the planar
geometry written from docs/model.md §1 gives the plant's own payload pose; every run directory of
`tools/flexarm run` has arm.gif (its frame count, size and frame rate as stated) and
plots/filmstrip.png, which report.md embeds; the drawing shows the flight software's mode."""

from __future__ import annotations

from pathlib import Path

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
