"""Tests of the run and comparison reports (tools/flexarm_py/report/): two short in-process
runs (`tools/flexarm sim --duration 3`, AVSC on and off) go through write_run_report and
write_compare_report; the report.md must embed every PNG written, the PNGs must be real
images, the tables must show the metrics.json values, and a log lacking a channel or a
field must fail with FlexarmError (a message, not a traceback).
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from support.paths import BUILD_DIR, FRONT_DOOR


from flexarm_py.errors import FlexarmError  # noqa: E402
from flexarm_py.logs.lcmlog import RunLog, read_log  # noqa: E402
from flexarm_py.report import write_compare_report, write_run_report  # noqa: E402

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
MIN_PNG_BYTES = 10_000   # a labelled plot with data; an empty canvas is a few kB
RUN_PLOTS = {"base_pose", "payload_tracking", "tracking_error", "modal_force", "modal_coords",
             "grasp_force", "joint_torques"}
COMPARE_PLOTS = {"compare_error_norm", "compare_eta1", "compare_tau2_zoom", "compare_tau_tv",
                 "compare_eta1_envelope"}
LINK = re.compile(r"!\[[^\]]*\]\((plots/[^)]+\.png)\)")


@dataclass
class Run:
    dir: Path
    log: RunLog
    metrics: dict[str, Any]


def _sim(out: Path, *args: str) -> Run:
    r = subprocess.run([sys.executable, str(FRONT_DOOR), "sim", "--duration", "3", "--out", str(out), *args],
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=600)
    assert r.returncode == 0, f"flexarm sim {' '.join(args)} failed (exit {r.returncode}):\n{r.stderr}"
    return Run(out, read_log(out / "sim.lcmlog", BUILD_DIR), json.loads((out / "metrics.json").read_text()))


@pytest.fixture(scope="module")
def on(tmp_path_factory: pytest.TempPathFactory) -> Run:
    return _sim(tmp_path_factory.mktemp("report") / "on")


@pytest.fixture(scope="module")
def off(tmp_path_factory: pytest.TempPathFactory) -> Run:
    return _sim(tmp_path_factory.mktemp("report") / "off", "--avsc", "off")


def _copy(log: RunLog) -> RunLog:
    return RunLog(channels={ch: dict(cols) for ch, cols in log.channels.items()}, run_info=list(log.run_info),
                  digest=log.digest, counts=dict(log.counts))


def _g(v: float) -> str:
    """4 significant digits, the report's number format."""
    return f"{v:.4g}"


def _check_plots_and_links(report: Path, expected: set[str]) -> str:
    assert report.is_file()
    md = report.read_text(encoding="utf-8")
    pngs = sorted((report.parent / "plots").glob("*.png"))
    names = {p.stem for p in pngs}
    assert expected <= names, f"missing plots: {expected - names}"
    for p in pngs:
        data = p.read_bytes()
        assert data[:8] == PNG_SIGNATURE, f"{p.name} is not a PNG"
        assert len(data) > MIN_PNG_BYTES, f"{p.name}: only {len(data)} bytes"
        assert f"](plots/{p.name})" in md, f"report.md does not embed {p.name}"
    for link in LINK.findall(md):
        assert (report.parent / link).is_file(), f"report.md links {link}, which does not exist"
    return md


def test_run_report(on: Run, tmp_path: Path) -> None:
    out = tmp_path / "run"
    report = write_run_report(out, on.log, on.metrics, "NTSMC fuzzy + AVSC, 3 s")
    assert report == out / "report.md"
    md = _check_plots_and_links(report, RUN_PLOTS)
    assert not (out / "plots" / "timing.png").exists()   # a sim log has no FLEXARM_TIMING
    assert md.startswith("# NTSMC fuzzy + AVSC, 3 s")
    m = on.metrics
    for group, key in (("tracking", "pos_rms_mm"), ("tracking", "pos_max_mm"), ("tracking", "t_settle_1mm_s"),
                       ("vibration", "eta1_rms_mm"), ("grasp", "fg_std_N"), ("effort", "tau_tv_Nm_per_s")):
        assert re.search(rf"\| {key} \| {re.escape(_g(m[group][key]))} \|", md), f"{group}.{key} not in the table"
    assert re.search(rf"\| {re.escape(_g(m['momentum_drift']['angular']))} \|", md)
    assert m["log_digest"] in md
    for k in ("controller", "switching", "avsc", "gain_hash"):
        assert f"| {k} | {m['configuration'][k]} |" in md
    # The controller's paper figures: NTSMC is figs. 8-10; 11-13 for any controller.
    for fig in ("Fig. 8", "Fig. 9", "Fig. 10", "Fig. 11", "Fig. 12", "Fig. 13"):
        assert fig in md, fig


def test_run_report_timing_panel_only_with_a_timing_channel(on: Run, tmp_path: Path) -> None:
    log = _copy(on.log)
    n = 3000
    rng = np.random.default_rng(1)
    log.channels["FLEXARM_TIMING"] = {
        "tick": np.arange(n), "exec_us": 20.0 + rng.gamma(2.0, 2.0, n),
        "wake_latency_us": rng.gamma(1.5, 5.0, n), "period_us": np.full(n, 1000.0)}
    metrics = dict(on.metrics, timing={"exec_us_p99": 31.25, "deadline_misses": 0},
                   transport={"sent": 6000, "lost": 0})
    out = tmp_path / "sil"
    md = _check_plots_and_links(write_run_report(out, log, metrics, "SIL"), RUN_PLOTS | {"timing"})
    assert "| timing | exec_us_p99 | 31.25 | µs |" in md
    assert "| transport | sent | 6000 |" in md
    # The same directory again without timing: the stale timing plot goes, every link holds.
    _check_plots_and_links(write_run_report(out, on.log, on.metrics, "sim"), RUN_PLOTS)
    assert not (out / "plots" / "timing.png").exists()


def test_compare_report(on: Run, off: Run, tmp_path: Path) -> None:
    out = tmp_path / "cmp"
    cases = [("NTSMC fuzzy + AVSC", on.log, on.metrics), ("NTSMC fuzzy, AVSC off", off.log, off.metrics)]
    md = _check_plots_and_links(write_compare_report(out, cases, "AVSC on vs off"), COMPARE_PLOTS)
    for label, _, m in cases:
        row = next((ln for ln in md.splitlines() if ln.startswith(f"| {label} |")), "")
        assert row, f"no table row for {label}"
        for group, key in (("tracking", "t_settle_1mm_s"), ("tracking", "pos_rms_mm"), ("vibration", "eta1_rms_mm"),
                           ("vibration", "eta1_max_mm"), ("grasp", "fg_mean_N"), ("effort", "tau_tv_Nm_per_s")):
            assert f"| {_g(m[group][key])} |" in row, f"{label}: {group}.{key}"
    # The conclusion is measured, not hard-coded.
    ratio = off.metrics["vibration"]["eta1_rms_mm"] / on.metrics["vibration"]["eta1_rms_mm"]
    assert ratio > 1
    window = f"[{_g(on.metrics['window_s'][0])} s, T]"  # [1.5 s, T]: these runs are 3 s long
    assert f"Windowed figures are over {window}" in md
    assert f"AVSC on reduces eta1 RMS over {window} by {_g(ratio)}x" in md
    # The paper's claims follow, each with a computed verdict (their logic: test_claims.py).
    claims = md.split("## The paper's claims", 1)[1].split("## Plots", 1)[0]
    assert "| 1 | the tracking error of the NTSMC converges" in claims
    assert claims.count("| not testable |") >= 1   # no SMC case here: the law comparisons cannot be made


def test_missing_channel_or_field_is_a_flexarm_error(on: Run, tmp_path: Path) -> None:
    for channel in ("FLEXARM_TRUTH", "FLEXARM_TELEMETRY", "FLEXARM_COMMAND"):
        log = _copy(on.log)
        del log.channels[channel]
        with pytest.raises(FlexarmError, match=channel):
            write_run_report(tmp_path / "bad", log, on.metrics, "bad")
        with pytest.raises(FlexarmError, match=channel):
            write_compare_report(tmp_path / "bad_cmp", [("ok", on.log, on.metrics), ("bad", log, on.metrics)], "bad")
    log = _copy(on.log)
    log.channels["FLEXARM_TRUTH"] = {k: v for k, v in log.channels["FLEXARM_TRUTH"].items() if k != "q"}
    with pytest.raises(FlexarmError, match=r"FLEXARM_TRUTH lacks field\(s\) q"):
        write_run_report(tmp_path / "bad", log, on.metrics, "bad")
    with pytest.raises(FlexarmError):
        write_compare_report(tmp_path / "bad_cmp", [], "no cases")
