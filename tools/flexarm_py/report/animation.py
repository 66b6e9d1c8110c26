"""The run as a picture of the arm (docs/sil.md, "The run directory"): run_dir/arm.gif, an
animation at FPS frames per simulated second, and run_dir/plots/filmstrip.png, the arm at key
moments, which report.md embeds.

Each frame draws, from the truth channel (analysis/arm_geometry.py): the base, links 1-2, link 3
with its modal deflection times a stated exaggeration, the payload, and beside it the payload's
desired and actual path so far (zoomed: the path is centimetres, the arm metres); the flight
software's mode of that tick (the command's) and the time in the corner. Decimated: one frame per
1 / FPS s of simulated time, at most MAX_FRAMES (longer runs step further), so a 20 s run renders
200 frames (the cost is measured in README.md, "Seeing the arm")."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional, Sequence

import numpy as np

from ..analysis.arm_geometry import ArmDimensions, ArmPose, arm_pose, exaggeration_for
from ..analysis.maneuver import Segment

FPS = 10
MAX_FRAMES = 600
FILMSTRIP_PANELS = 6
ANIMATION = "arm.gif"
FILMSTRIP = "filmstrip"
MODE_NAMES = ("normal", "hold", "safe", "recovering")  # mode_event_t MODE_*
MODE_COLOURS = ("#2ca02c", "#ff7f0e", "#d62728", "#1f77b4")


@dataclass
class Scene:
    """What every frame draws from: the run's series at the truth ticks."""
    t: np.ndarray
    arm: ArmPose
    pose: np.ndarray          # (n, 3) actual payload pose
    des: np.ndarray           # (n, 3) desired
    mode: np.ndarray          # (n,) int, the command's mode at each truth tick
    eta: np.ndarray           # (n, 2) link 3's modal coordinates [m]
    segments: Sequence[Segment]


def scene(t: np.ndarray, q: np.ndarray, pose: np.ndarray, des: np.ndarray, tc: np.ndarray, mode: np.ndarray,
          dims: ArmDimensions, segments: Sequence[Segment]) -> Scene:
    eta = q[:, 6:8]
    arm = arm_pose(q, dims, exaggeration_for(eta))
    at = np.clip(np.searchsorted(tc, t, side="right") - 1, 0, max(len(tc) - 1, 0))
    modes = np.asarray(mode, dtype=np.int64)[at] if len(tc) else np.zeros(len(t), dtype=np.int64)
    return Scene(t, arm, pose, des, modes, eta, segments)


def frame_ticks(t: np.ndarray, fps: int = FPS, most: int = MAX_FRAMES) -> np.ndarray:
    """Indices of the truth ticks drawn: one per 1 / fps s (a run of T s that ends at its last tick
    T - dt: floor((T - dt) fps) + 1), at most `most`, the last tick last."""
    n = min(most, max(2, int(np.floor((t[-1] - t[0]) * fps)) + 1))
    want = np.linspace(t[0], t[-1], n)
    idx: np.ndarray = np.clip(np.searchsorted(t, want), 0, len(t) - 1)
    return idx


def _bounds(s: Scene) -> tuple[tuple[float, float], tuple[float, float]]:
    pts = np.concatenate([s.arm.joints.reshape(-1, 2), s.arm.base, s.arm.payload], axis=0)
    r = max(float(np.max(np.abs(s.arm.payload - s.arm.joints[:, 3]))), 0.0) + 0.6
    lo, hi = pts.min(axis=0) - r, pts.max(axis=0) + r
    base_r = 1.6
    lo = np.minimum(lo, s.arm.base.min(axis=0) - base_r)
    hi = np.maximum(hi, s.arm.base.max(axis=0) + base_r)
    half = float(max(hi - lo)) / 2
    mid = (lo + hi) / 2
    return (mid[0] - half, mid[0] + half), (mid[1] - half, mid[1] + half)


class _Drawing:
    """One figure whose artists are moved frame by frame: no re-layout, and only what moves is
    drawn again (about 5 ms a frame here, against 40 for a full redraw)."""

    def __init__(self, s: Scene, dims: ArmDimensions, path_panel: bool = True, size: tuple[float, float] = (8.0, 4.2),
                 dpi: int = 80) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.patches import Circle

        self.s = s
        self.fig = Figure(figsize=size, dpi=dpi)  # no pyplot: nothing global, nothing to close
        canvas: Any = FigureCanvasAgg(self.fig)  # Agg: blitting and the pixel buffer (untyped)
        self.canvas = canvas
        self.ax = self.fig.add_axes((0.02, 0.04, 0.5, 0.86) if path_panel else (0.04, 0.04, 0.92, 0.86))
        xl, yl = _bounds(s)
        self.ax.set_xlim(*xl)
        self.ax.set_ylim(*yl)
        self.ax.set_aspect("equal")
        self.ax.set_xticks([])
        self.ax.set_yticks([])
        self.base = Circle((0, 0), dims.base_radius_m, fc="#d9d9d9", ec="#555555", lw=1.0)
        self.ax.add_patch(self.base)
        self.base_mark, = self.ax.plot([], [], color="#555555", lw=1.0)
        self.rigid, = self.ax.plot([], [], color="#333333", lw=3.0, solid_capstyle="round")
        self.flex, = self.ax.plot([], [], color="#9467bd", lw=2.5, solid_capstyle="round")
        self.chord, = self.ax.plot([], [], color="#9467bd", lw=0.6, ls=":")
        self.joints, = self.ax.plot([], [], "o", color="#333333", ms=4)
        self.payload = Circle((0, 0), dims.payload_radius_m, fc="#aec7e8", ec="#1f77b4", lw=1.0, alpha=0.9)
        self.ax.add_patch(self.payload)
        self.payload_mark, = self.ax.plot([], [], color="#1f77b4", lw=1.0)
        self.time = self.ax.text(0.02, 0.97, "", transform=self.ax.transAxes, va="top", fontsize=9, family="monospace")
        self.mode = self.ax.text(0.98, 0.97, "", transform=self.ax.transAxes, va="top", ha="right", fontsize=9,
                                 fontweight="bold", color="white", bbox={"boxstyle": "round", "fc": "#2ca02c",
                                                                         "ec": "none"})
        self.ax.text(0.02, 0.02, f"link 3 deflection x {s.arm.exaggeration:g}", transform=self.ax.transAxes,
                     fontsize=7, color="#9467bd")
        self.path_ax: Optional[Any] = None
        if path_panel:
            self._path_panel()
        # Blitting: the still parts drawn once; a frame redraws only the moving artists.
        arm = [self.base, self.base_mark, self.rigid, self.flex, self.chord, self.joints, self.payload,
               self.payload_mark, self.time, self.mode]
        self.moving: list[tuple[Any, Any]] = [(self.ax, a) for a in arm]
        if self.path_ax is not None:
            self.moving += [(self.path_ax, self.actual), (self.path_ax, self.now)]
        for _, artist in self.moving:
            artist.set_animated(True)
        canvas.draw()
        self.background = canvas.copy_from_bbox(self.fig.bbox)

    def _path_panel(self) -> None:
        s = self.s
        ax = self.fig.add_axes((0.6, 0.1, 0.38, 0.78))
        ax.set_title("payload path [m]", fontsize=9)
        ax.plot(s.des[:, 0], s.des[:, 1], color="black", lw=0.8, ls="--", label="desired")
        self.actual, = ax.plot([], [], color="#1f77b4", lw=1.5, label="actual")
        self.now, = ax.plot([], [], "o", color="#d62728", ms=4)
        pts = np.concatenate([s.des[:, :2], s.pose[:, :2]])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        half = max(float(max(hi - lo)) / 2 * 1.15, 0.01)
        mid = (lo + hi) / 2
        ax.set_xlim(mid[0] - half, mid[0] + half)
        ax.set_ylim(mid[1] - half, mid[1] + half)
        ax.set_aspect("equal")
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=7, loc="upper right")
        self.path_ax = ax

    def draw(self, i: int) -> None:
        s, a = self.s, self.s.arm
        c = a.base[i]
        self.base.center = (float(c[0]), float(c[1]))
        rim = a.joints[i, 0]
        self.base_mark.set_data([c[0], rim[0]], [c[1], rim[1]])
        self.rigid.set_data(a.joints[i, :3, 0], a.joints[i, :3, 1])
        self.flex.set_data(a.link3[i, :, 0], a.link3[i, :, 1])
        self.chord.set_data(a.joints[i, 2:4, 0], a.joints[i, 2:4, 1])
        self.joints.set_data(a.joints[i, :, 0], a.joints[i, :, 1])
        p = a.payload[i]
        self.payload.center = (float(p[0]), float(p[1]))
        tip = a.joints[i, 3]
        self.payload_mark.set_data([tip[0], p[0]], [tip[1], p[1]])
        self.time.set_text(f"t = {s.t[i]:6.2f} s")
        m = int(s.mode[i]) if 0 <= int(s.mode[i]) < len(MODE_NAMES) else 0
        self.mode.set_text(MODE_NAMES[m])
        badge = self.mode.get_bbox_patch()
        if badge is not None:
            badge.set_facecolor(MODE_COLOURS[m])
        if self.path_ax is not None:
            self.actual.set_data(s.pose[: i + 1, 0], s.pose[: i + 1, 1])
            self.now.set_data([s.pose[i, 0]], [s.pose[i, 1]])

    def image(self) -> Any:
        from PIL import Image

        self.canvas.restore_region(self.background)
        for ax, artist in self.moving:
            ax.draw_artist(artist)
        rgba = np.asarray(self.canvas.buffer_rgba())
        return Image.fromarray(rgba[:, :, :3].copy())


@dataclass
class Rendered:
    animation: Path
    filmstrip: Path
    frames: int
    fps: int
    size: tuple[int, int]
    render_s: float
    moments: list[float]


def key_moments(s: Scene, panels: int = FILMSTRIP_PANELS) -> np.ndarray:
    """Ticks worth a panel: the start, the end, the largest link-3 deflection, each change of mode
    (the first few), each segment's start; evenly spaced ones fill the rest."""
    n = len(s.t)
    picks: list[int] = [0, n - 1, int(np.argmax(np.abs(s.eta).sum(axis=1)))]
    changes = np.flatnonzero(np.diff(s.mode) != 0) + 1
    picks += [int(i) for i in changes[:2]]
    for g in s.segments[1:]:
        picks.append(int(np.clip(np.searchsorted(s.t, g.start_s), 0, n - 1)))
    picks += [int(i) for i in np.linspace(0, n - 1, panels)]
    out: list[int] = []
    for i in picks:
        if all(abs(s.t[i] - s.t[j]) > 0.05 * (s.t[-1] - s.t[0]) / panels for j in out):
            out.append(i)
        if len(out) == panels:
            break
    return np.array(sorted(out), dtype=np.int64)


def render(run_dir: Path, s: Scene, dims: ArmDimensions, plots_dir: Path) -> Rendered:
    """run_dir/arm.gif and plots_dir/filmstrip.png of the scene."""
    t0 = time.perf_counter()
    d = _Drawing(s, dims)
    frames = []
    for i in frame_ticks(s.t):
        d.draw(int(i))
        frames.append(d.image().quantize(colors=64, method=2))
    gif = run_dir / ANIMATION
    tmp = gif.with_suffix(".gif.tmp")
    frames[0].save(tmp, format="GIF", save_all=True, append_images=frames[1:], duration=int(1000 / FPS), loop=0)
    tmp.replace(gif)
    moments = key_moments(s)
    strip = _filmstrip(s, dims, moments, plots_dir / f"{FILMSTRIP}.png")
    return Rendered(gif, strip, len(frames), FPS, frames[0].size, time.perf_counter() - t0,
                    [float(s.t[i]) for i in moments])


def _filmstrip(s: Scene, dims: ArmDimensions, moments: np.ndarray, out: Path) -> Path:
    from PIL import Image

    d = _Drawing(s, dims, path_panel=False, size=(3.2, 3.2), dpi=80)
    tiles = []
    for i in moments:
        d.draw(int(i))
        tiles.append(d.image())
    cols = min(3, len(tiles))
    rows = (len(tiles) + cols - 1) // cols
    w, h = tiles[0].size
    sheet = Image.new("RGB", (cols * w, rows * h), "white")
    for k, tile in enumerate(tiles):
        sheet.paste(tile, ((k % cols) * w, (k // cols) * h))
    tmp = out.with_suffix(".png.tmp")
    sheet.save(tmp, format="PNG")
    tmp.replace(out)
    return out
