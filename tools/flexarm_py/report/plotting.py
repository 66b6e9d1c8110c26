"""Figure primitives shared by the run and the comparison plots: matplotlib through its Agg
canvas (no pyplot, no display), one style, long series thinned to a min/max envelope.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from .markdown import Plot

DPI = 110
MAX_PLOT_POINTS = 40_000    # longer series are thinned for plotting
SEGMENT_GID = "segment"     # the gid of a maneuver's segment marks (lines and labels)

_STYLE = {
    "font.size": 9, "axes.titlesize": 10, "axes.labelsize": 9, "legend.fontsize": 8,
    "xtick.labelsize": 8, "ytick.labelsize": 8, "figure.titlesize": 11,
    "axes.grid": True, "grid.alpha": 0.3, "lines.linewidth": 1.1,
    "axes.formatter.useoffset": False, "axes.formatter.limits": (-4, 5),
}


def style() -> Any:
    """Context manager applying the reports' matplotlib style."""
    import matplotlib
    rc: Any = _STYLE  # matplotlib types rc keys as a Literal union; ours are plain strings
    return matplotlib.rc_context(rc)


def new_figure(rows: int, cols: int = 1, height_per_row: float = 1.9, width: float = 8.0,
               sharex: bool = True, **gridspec: Any) -> tuple[Any, list[Any]]:
    """A figure with a rows x cols grid of axes (flattened)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, 0.9 + height_per_row * rows), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, sharex=sharex, squeeze=False, gridspec_kw=gridspec or None)
    return fig, [ax for row in axes for ax in row]


def finish(fig: Any, title: str, path: Path, note: str) -> Plot:
    """Titles the figure, writes it to path as PNG and returns its Plot."""
    fig.suptitle(title)
    fig.savefig(path, dpi=DPI, format="png")
    return Plot(path.stem, title, note)


def thin(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """At most MAX_PLOT_POINTS points keeping each bucket's min and max (peaks stay visible)."""
    n = t.size
    if n <= MAX_PLOT_POINTS:
        return t, y
    b = int(math.ceil(n / (MAX_PLOT_POINTS // 2)))
    m = (n // b) * b
    tb = t[:m].reshape(-1, b)
    yb = y[:m].reshape(-1, b)
    tt = np.column_stack([tb[:, 0], tb[:, b // 2]]).ravel()
    yy = np.column_stack([yb.min(axis=1), yb.max(axis=1)]).ravel()
    return np.concatenate([tt, t[m:]]), np.concatenate([yy, y[m:]])


def plot(ax: Any, t: np.ndarray, y: np.ndarray, *args: Any, **kw: Any) -> None:
    tt, yy = thin(t, y)
    ax.plot(tt, yy, *args, **kw)


def log_limits(ax: Any, values: Iterable[np.ndarray]) -> None:
    """Log-axis limits from the data: the first samples of a run (error 0 at t = 0) do not
    stretch the axis down to the floor."""
    v = np.concatenate([np.asarray(x, dtype=float).ravel() for x in values])
    v = v[np.isfinite(v) & (v > 0)]
    if v.size:
        ax.set_ylim(float(np.percentile(v, 1)) / 2, float(v.max()) * 2)


def positive(y: np.ndarray) -> np.ndarray:
    """y with non-positive values as nan (gaps on a log axis)."""
    return np.where(y > 0, y, np.nan)


def plot_path(ax: Any, x: np.ndarray, y: np.ndarray, *args: Any, **kw: Any) -> None:
    """A curve y(x) of at most MAX_PLOT_POINTS points, every k-th and the last kept: thin's
    min/max buckets would pair an x with another sample's y."""
    k = max(1, int(math.ceil(x.size / MAX_PLOT_POINTS)))
    i = np.unique(np.append(np.arange(0, x.size, k), x.size - 1)) if x.size else np.arange(0)
    ax.plot(x[i], y[i], *args, **kw)


def segment_lines(axes: Sequence[Any], starts: Sequence[tuple[float, str]]) -> None:
    """A thin vertical line at each (start time, kind) on every axis given, the kind written small
    at the top of the first: where the maneuver changes what it asks for. Only the starts within
    an axis' data (a line outside would stretch a zoom)."""
    for k, ax in enumerate(axes):
        lo, hi = ax.dataLim.intervalx
        for s, kind in starts:
            if not lo <= s <= hi:
                continue
            ax.axvline(s, color="0.45", lw=0.6, alpha=0.8, zorder=0.5, gid=SEGMENT_GID)
            if k == 0:
                ax.text(s, 0.97, f" {kind}", transform=ax.get_xaxis_transform(), fontsize=6, color="0.3",
                        va="top", ha="left", clip_on=True, gid=SEGMENT_GID,
                        bbox={"fc": "white", "ec": "none", "alpha": 0.7, "pad": 0.5})
