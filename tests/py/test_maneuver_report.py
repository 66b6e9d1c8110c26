"""The run report of a maneuver (issue #22): the payload's x-y path plot (desired and actual,
the segment starts on the desired path), the segment starts as vertical lines on every time plot,
and the "Maneuver" section's table, which must show metrics.json's `maneuver.segments` figures.
The paper's circle (no segments) gets the path plot too but no lines and no section. Runs:
`tools/flexarm sim --scenario stowage --duration 6` and the default circle for 2 s, reported
with write_run_report (as `run` does; `sim` writes no report)."""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from support.front_door import front_door
from support.paths import BUILD_DIR

from flexarm_py.logs.lcmlog import RunLog, read_log  # noqa: E402
from flexarm_py.report import run_plots, write_run_report  # noqa: E402
from flexarm_py.report.plotting import SEGMENT_GID, new_figure, segment_lines, style  # noqa: E402

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
MIN_PNG_BYTES = 10_000   # a labelled plot with data; an empty canvas is a few kB
STOWAGE_STARTS = (0.0, 1.0, 5.0)  # config/scenarios/stowage.toml: hold 1 s, min_jerk 4 s, hold 3 s
NOT_FLOWN = "—"
FIGURES = ("pos_rms_mm", "pos_max_mm", "att_max_mrad", "eta1_rms_mm", "eta1_max_mm", "pos_err_at_end_mm")


@dataclass
class Reported:
    dir: Path
    log: RunLog
    metrics: dict[str, Any]
    md: str


def _sim(out: Path, *args: str) -> tuple[RunLog, dict[str, Any]]:
    r = front_door("sim", "--out", str(out), *args)
    assert r.returncode == 0, f"flexarm sim {' '.join(args)} failed (exit {r.returncode}):\n{r.stderr}"
    return read_log(out / "sim.lcmlog", BUILD_DIR), json.loads((out / "metrics.json").read_text())


def _reported(out: Path, *args: str) -> Reported:
    log, metrics = _sim(out, *args)
    report = write_run_report(out, log, metrics, "maneuver report")
    return Reported(out, log, metrics, report.read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def stowage(tmp_path_factory: pytest.TempPathFactory) -> Reported:
    return _reported(tmp_path_factory.mktemp("mreport") / "stowage", "--scenario", "stowage", "--duration", "6")


@pytest.fixture(scope="module")
def circle(tmp_path_factory: pytest.TempPathFactory) -> Reported:
    return _reported(tmp_path_factory.mktemp("mreport") / "circle", "--duration", "2")


def _g(v: float) -> str:
    """4 significant digits, the report's number format."""
    return f"{v:.4g}"


def _section(md: str, heading: str) -> str:
    """The text of a `## heading` section up to the next `## `."""
    assert f"\n## {heading}\n" in md, f"no section {heading}"
    return md.split(f"\n## {heading}\n", 1)[1].split("\n## ", 1)[0]


def _table(text: str) -> list[list[str]]:
    """The first markdown table of text, header row first, cells stripped (no separator row)."""
    rows = [ln for ln in text.splitlines() if ln.startswith("|")]
    cells = [[c.strip() for c in ln.strip().strip("|").split("|")] for ln in rows]
    return [c for c in cells if not all(set(x) <= {"-"} for x in c)]


def _png_size(p: Path) -> tuple[int, int]:
    data = p.read_bytes()
    assert data[:8] == PNG_SIGNATURE, f"{p.name} is not a PNG"
    assert len(data) > MIN_PNG_BYTES, f"{p.name}: only {len(data)} bytes"
    assert data[12:16] == b"IHDR"
    w, h = struct.unpack(">II", data[16:24])
    return int(w), int(h)


@pytest.mark.parametrize("which", ["stowage", "circle"])
def test_the_path_plot_is_a_png_and_embedded(which: str, request: pytest.FixtureRequest) -> None:
    r: Reported = request.getfixturevalue(which)
    w, h = _png_size(r.dir / "plots" / "payload_path.png")
    assert 400 <= w <= 2000 and 400 <= h <= 2000, (w, h)
    assert r.md.count("](plots/payload_path.png)") == 1
    for name in ("base_pose", "payload_tracking", "tracking_error", "modal_force", "modal_coords", "grasp_force",
                 "joint_torques"):  # the existing plots keep their names
        assert f"](plots/{name}.png)" in r.md, name


def test_the_maneuver_table_is_metrics_json(stowage: Reported) -> None:
    segs = stowage.metrics["maneuver"]["segments"]
    assert [s["start_s"] for s in segs] == list(STOWAGE_STARTS)
    section = _section(stowage.md, "Maneuver")
    header, *rows = _table(section)
    assert header[:3] == ["segment", "kind", "window [s]"] and len(header) == 3 + len(FIGURES), header
    assert len(rows) == len(segs), rows
    for row, seg in zip(rows, segs):
        assert row[:3] == [str(seg["index"]), seg["kind"], f"{_g(seg['start_s'])}–{_g(seg['end_s'])}"], row
        want = [NOT_FLOWN if seg.get(k) is None else _g(seg[k]) for k in FIGURES]
        assert row[3:] == want, (row, seg)
    # The run ends 3 s into the last hold: it has no position error at its end, every other figure.
    assert rows[-1][-1] == NOT_FLOWN and NOT_FLOWN not in rows[-1][:-1]
    assert NOT_FLOWN not in [c for r in rows[:-1] for c in r]
    # The path plot is embedded in the section (not again under Plots), the raw list not dumped.
    assert "](plots/payload_path.png)" in section
    assert "](plots/payload_path.png)" not in _section(stowage.md, "Plots")
    assert "| maneuver | segments | 3 (section Maneuver) |" in stowage.md
    assert "'kind'" not in _section(stowage.md, "Metrics")


def test_a_segment_not_reached_reads_not_flown(stowage: Reported, tmp_path: Path) -> None:
    segs = [dict(s) for s in stowage.metrics["maneuver"]["segments"]]
    segs.append({"index": 3, "kind": "hold", "start_s": 8.0, "end_s": 9.0, "flown": False})
    metrics = dict(stowage.metrics, maneuver={"segments": segs})
    md = write_run_report(tmp_path / "r", stowage.log, metrics, "x").read_text(encoding="utf-8")
    rows = _table(_section(md, "Maneuver"))[1:]
    assert len(rows) == 4
    assert rows[3] == ["3", "hold", "8–9", *([NOT_FLOWN] * len(FIGURES))]


def test_the_paper_circle_has_no_maneuver_section(circle: Reported) -> None:
    assert "maneuver" not in circle.metrics
    assert "## Maneuver" not in circle.md
    assert "| maneuver |" not in circle.md
    assert "](plots/payload_path.png)" in _section(circle.md, "Plots")


def test_segment_lines_mark_each_start_within_the_data() -> None:
    with style():
        fig, ax = new_figure(2)
        t = np.linspace(0.0, 6.0, 601)
        for a in ax:
            a.plot(t, np.sin(t))
        xlim = ax[0].get_xlim()
        segment_lines(ax, [(0.0, "hold"), (1.0, "min_jerk"), (5.0, "hold"), (7.0, "line")])
        for a in ax:
            xs = sorted(float(ln.get_xdata()[0]) for ln in a.lines if ln.get_gid() == SEGMENT_GID)
            assert xs == [0.0, 1.0, 5.0]  # 7 s is after the data: not drawn
            for ln in a.lines:
                if ln.get_gid() == SEGMENT_GID:
                    assert list(ln.get_xdata()) == [ln.get_xdata()[0]] * 2  # vertical
        labels = [(float(x.get_position()[0]), x.get_text().strip()) for x in ax[0].texts
                  if x.get_gid() == SEGMENT_GID]
        assert labels == [(0.0, "hold"), (1.0, "min_jerk"), (5.0, "hold")]  # once, on the top axis
        assert not [x for x in ax[1].texts if x.get_gid() == SEGMENT_GID]
        assert ax[0].get_xlim() == xlim  # the lines do not move the axis
        segment_lines(ax, [])  # the paper's circle: nothing
        assert sum(1 for ln in ax[0].lines if ln.get_gid() == SEGMENT_GID) == 3


def _figures(r: Reported, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> dict[str, Any]:
    """Each figure the run report draws, by file stem (run_plots.finish intercepted)."""
    figs: dict[str, Any] = {}
    finish = run_plots.finish

    def keep(fig: Any, title: str, path: Path, note: str) -> Any:
        figs[path.stem] = fig
        return finish(fig, title, path, note)

    monkeypatch.setattr(run_plots, "finish", keep)
    write_run_report(tmp_path / "again", r.log, r.metrics, "x")
    return figs


def _marked(ax: Any) -> list[float]:
    return sorted(float(ln.get_xdata()[0]) for ln in ax.lines if ln.get_gid() == SEGMENT_GID)


def test_every_time_plot_marks_the_segment_starts(stowage: Reported, tmp_path: Path,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    figs = _figures(stowage, tmp_path, monkeypatch)
    time_plots = set(figs) - {"payload_path"}
    assert time_plots >= {"base_pose", "payload_tracking", "tracking_error", "modal_force", "modal_coords",
                          "grasp_force", "joint_torques"}
    for name in sorted(time_plots):
        for ax in figs[name].axes:
            lo, hi = ax.dataLim.intervalx
            assert _marked(ax) == [s for s in STOWAGE_STARTS if lo <= s <= hi], (name, ax.get_ylabel())
        labels = [x.get_text().strip() for x in figs[name].axes[0].texts if x.get_gid() == SEGMENT_GID]
        assert labels == ["hold", "min_jerk", "hold"], name
    # The path: a diamond at each place a segment starts (hold 0 and min_jerk 1 share the capture pose).
    path_ax = figs["payload_path"].axes[0]
    marks = sorted(tuple(np.round(np.ravel([ln.get_xdata(), ln.get_ydata()]), 9)) for ln in path_ax.lines
                   if ln.get_gid() == SEGMENT_GID)
    assert marks == [(1.9, 3.3), (2.6, 4.0)], marks
    assert path_ax.get_aspect() == 1.0


def test_the_paper_circle_has_no_segment_lines(circle: Reported, tmp_path: Path,
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    figs = _figures(circle, tmp_path, monkeypatch)
    assert "payload_path" in figs
    for name, fig in figs.items():
        for ax in fig.axes:
            assert not _marked(ax), name
            assert not [x for x in ax.texts if x.get_gid() == SEGMENT_GID], name
