"""Tests of the campaign report (`tools/flexarm campaign report DIR`, flexarm_py/campaign/report.py)
on a synthetic campaign directory (no build, no run): a campaign.json and a results.parquet of two
parts written by results.write_part, from rows drawn with numpy: 200 runs, 3 dispersed values of
which the payload mass drives the position error, a few runs that failed to run, requirements
that some runs fail. The report must name every metric, give the pass rates and intervals a
formula computed here gives, rank the driving parameter first, list the worst runs with their
rerun commands, embed real plots; a directory that is no campaign, or has no finished run, is a
one-line error with exit code 2.
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from support.paths import FRONT_DOOR


from flexarm_py.campaign.results import write_part  # noqa: E402
from flexarm_py.campaign.report import MAX_SCATTER_POINTS, write_report  # noqa: E402
from flexarm_py.report.markdown import fmt  # noqa: E402

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
LINK = re.compile(r"!\[[^\]]*\]\((plots/[^)]+\.png)\)")
Z95 = 1.959963984540054

MASS, DAMPING, ETA0 = "plant.arm.payload_mass_kg", "plant.modal_damping_ratio", "plant.eta0_m[0]"
VALUES = [MASS, DAMPING, ETA0]
FAILED_TO_RUN = {17: "plant diverged (exit 5)", 88: "plant diverged (exit 5)", 150: "plant diverged (exit 5)",
                 121: "configuration refused: plant.arm.payload_mass_kg out of range"}
NEVER_SETTLED = (5, 60)
REQUIREMENTS = {
    "pos_rms": {"metric": "tracking.pos_rms_mm", "max": 1.0},
    "settle_1mm": {"metric": "tracking.t_settle_1mm_s", "max": 1.0},
    "grasp_band": {"metric": "contact_force_N", "after_s": 1.0, "min": 9.5, "max": 10.5},
    "eta1_rms": {"metric": "eta1_mm", "stat": "rms", "after_s": 2.0, "max": 0.05},
}
METRICS = ["tracking.pos_rms_mm", "tracking.pos_max_mm", "tracking.t_settle_1mm_s", "vibration.eta1_rms_mm",
           "grasp.fg_mean_N", "effort.tau_rms_Nm[0]", "effort.tau_rms_Nm[1]", "ticks", "window_s[0]"]
CONSTANT = {"ticks", "window_s[0]"}
REQ_COLUMNS = ["requirements.pos_rms.passed", "requirements.pos_rms.value", "requirements.settle_1mm.passed",
               "requirements.settle_1mm.value", "requirements.grasp_band.passed", "requirements.grasp_band.lo",
               "requirements.grasp_band.hi", "requirements.eta1_rms.passed", "requirements.eta1_rms.value"]
DISPERSIONS_TOML = """\
[dispersions."plant.arm.payload_mass_kg"]
dist = "uniform"
low = 0.9
high = 1.1
relative = true

[dispersions."plant.modal_damping_ratio"]
dist = "uniform"
low = 0.002
high = 0.01

[dispersions."plant.eta0_m[0]"]
dist = "normal"
mean = 0.0
sigma = 0.002
low = -0.006
high = 0.006
"""


def _columns() -> list[tuple[str, str]]:
    fixed = [("index", "int64"), ("seed", "int64"), ("status", "string"), ("passed", "bool"),
             ("log_digest", "string")]
    metrics = [(m, "int64" if m == "ticks" else "float64") for m in METRICS]
    reqs = [(c, "bool" if c.endswith(".passed") else "float64") for c in REQ_COLUMNS]
    tail = [("worker", "string"), ("wall_s", "float64"), ("config_toml", "string")]
    return fixed + [(v, "float64") for v in VALUES] + metrics + reqs + tail


def _nominal() -> dict[str, Any]:
    return {"index": 0, "seed": 0, "status": "ok", "passed": True, "log_digest": "0" * 16, MASS: 1.0,
            DAMPING: 0.005, ETA0: 0.0, "tracking.pos_rms_mm": 0.7, "tracking.pos_max_mm": 2.1,
            "tracking.t_settle_1mm_s": 0.5, "vibration.eta1_rms_mm": 0.035, "grasp.fg_mean_N": 10.0,
            "effort.tau_rms_Nm[0]": 1.0, "effort.tau_rms_Nm[1]": 0.5, "ticks": 10000, "window_s[0]": 2.0,
            "requirements.pos_rms.passed": True, "requirements.pos_rms.value": 0.7,
            "requirements.settle_1mm.passed": True, "requirements.settle_1mm.value": 0.5,
            "requirements.grasp_band.passed": True, "requirements.grasp_band.lo": 9.8,
            "requirements.grasp_band.hi": 10.2, "requirements.eta1_rms.passed": True,
            "requirements.eta1_rms.value": 0.035, "worker": "nominal", "wall_s": 0.1, "config_toml": ""}


def _rows(n: int, seed: int = 1) -> list[dict[str, Any]]:
    rng = np.random.default_rng(seed)
    mass = rng.uniform(0.9, 1.1, n)
    damping = rng.uniform(0.002, 0.01, n)
    eta0 = np.clip(rng.normal(0, 0.002, n), -0.006, 0.006)
    pos = 0.3 + 4.0 * (mass - 0.9) + rng.normal(0, 0.02, n)       # > 1 mm for mass > ~1.075
    eta1 = 0.06 - 4.0 * damping + rng.normal(0, 0.002, n)          # > 0.05 for the least damped
    settle = 0.5 + 0.1 * rng.random(n)
    fg_lo = 9.8 + rng.normal(0, 0.08, n)
    fg_hi = 10.2 + rng.normal(0, 0.08, n)
    rows = []
    for i in range(n):
        row: dict[str, Any] = {"index": i, "seed": 1000 + i, "status": "ok", "log_digest": f"{i:016x}",
                               MASS: float(mass[i]), DAMPING: float(damping[i]), ETA0: float(eta0[i]),
                               "worker": f"tcp://worker-{i % 2}", "wall_s": 0.1 + 0.01 * (i % 7),
                               "config_toml": "x = 1\n"}
        if i in FAILED_TO_RUN:
            row.update({"status": FAILED_TO_RUN[i], "passed": None, "log_digest": None})
            rows.append(row)
            continue
        t_settle = None if i in NEVER_SETTLED else float(settle[i])
        m = {"tracking.pos_rms_mm": float(pos[i]), "tracking.pos_max_mm": float(3 * pos[i] + rng.normal(0, 0.1)),
             "tracking.t_settle_1mm_s": t_settle, "vibration.eta1_rms_mm": float(eta1[i]),
             "grasp.fg_mean_N": float(10 + rng.normal(0, 0.05)), "effort.tau_rms_Nm[0]": float(1 + rng.normal(0, 0.1)),
             "effort.tau_rms_Nm[1]": float(0.5 + rng.normal(0, 0.05)), "ticks": 10000, "window_s[0]": 2.0}
        req = {"requirements.pos_rms.value": float(pos[i]), "requirements.pos_rms.passed": bool(pos[i] <= 1.0),
               "requirements.settle_1mm.value": t_settle,
               "requirements.settle_1mm.passed": t_settle is not None and t_settle <= 1.0,
               "requirements.grasp_band.lo": float(fg_lo[i]), "requirements.grasp_band.hi": float(fg_hi[i]),
               "requirements.grasp_band.passed": bool(fg_lo[i] >= 9.5 and fg_hi[i] <= 10.5),
               "requirements.eta1_rms.value": float(eta1[i]), "requirements.eta1_rms.passed": bool(eta1[i] <= 0.05)}
        row.update(m)
        row.update(req)
        row["passed"] = all(v for k, v in req.items() if k.endswith(".passed"))
        rows.append(row)
    return rows


def _campaign_json(d: Path, n: int) -> None:
    d.mkdir(parents=True, exist_ok=True)
    rec = {"seed": 7, "runs": n, "duration_s": 10.0, "transport": "inproc", "base_config": None,
           "base_doc": {"requirements": REQUIREMENTS}, "dispersions_file": "synthetic-mc.toml",
           "dispersions_toml": DISPERSIONS_TOML, "batch": 4, "columns": _columns(), "value_columns": VALUES,
           "nominal": _nominal(), "flexarm_version": "0.5.0", "git_commit": "0123456789abcdef"}
    (d / "campaign.json").write_text(json.dumps(rec, indent=1))


def make_campaign(d: Path, n: int = 200) -> list[dict[str, Any]]:
    _campaign_json(d, n)
    rows = _rows(n)
    half = n // 2
    write_part(d, rows[half:], _columns())   # out of order, as workers finish
    write_part(d, rows[:half], _columns())
    return rows


def _wilson(k: int, n: int) -> tuple[float, float]:
    p = k / n
    centre = (p + Z95 ** 2 / (2 * n)) / (1 + Z95 ** 2 / n)
    half = Z95 / (1 + Z95 ** 2 / n) * math.sqrt(p * (1 - p) / n + Z95 ** 2 / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


def _ci(lo: float, hi: float) -> str:
    return f"{fmt(100 * lo)} .. {fmt(100 * hi)} %"


def _section(text: str, title: str) -> str:
    start = text.index(f"\n## {title}\n")
    end = text.find("\n## ", start + 1)
    return text[start:end if end >= 0 else None]


def _front_door(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, str(FRONT_DOOR), "campaign", "report", *args], stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, text=True, timeout=600)


@pytest.fixture(scope="module")
def campaign(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[dict[str, Any]], str, str]:
    d = tmp_path_factory.mktemp("campaign") / "mc"
    rows = make_campaign(d)
    ok = [r for r in rows if r["status"] == "ok"]
    worst = max(ok, key=lambda r: r["tracking.pos_rms_mm"])["index"]
    (d / "runs" / f"{worst:06d}").mkdir(parents=True)   # its full logs kept
    r = _front_door(str(d))
    assert r.returncode == 0, r.stderr
    return d, rows, (d / "report.md").read_text(), r.stdout


def test_report_and_plots_exist(campaign: tuple[Path, list[dict[str, Any]], str, str]) -> None:
    d, _, text, stdout = campaign
    assert f"report: {d / 'report.md'}" in stdout
    links = LINK.findall(text)
    assert links, "no plot embedded"
    for link in links:
        png = d / link
        assert png.is_file(), link
        assert png.read_bytes()[:8] == PNG_SIGNATURE and png.stat().st_size > 10_000, link
    names = {Path(link).stem for link in links}
    assert {"hist_tracking", "hist_vibration", "hist_grasp", "hist_effort", "hist_requirements",
            "sensitivity"} <= names
    assert {"scatter_pos_rms.value", "scatter_settle_1mm.value", "scatter_grasp_band.lo", "scatter_grasp_band.hi",
            "scatter_eta1_rms.value"} <= names
    assert not (d / "report.md.tmp").exists()


def test_every_metric_has_its_histogram(campaign: tuple[Path, list[dict[str, Any]], str, str]) -> None:
    _, _, text, _ = campaign
    dist = _section(text, "Distributions")
    for m in METRICS:
        assert f"`{m}`" in dist, m
    for m in CONSTANT:   # said to be constant, not plotted
        assert re.search(rf"`{re.escape(m)}` \(constant ", dist), m
    assert "`ticks` (constant 10000)" in dist
    for c in REQ_COLUMNS:
        if not c.endswith(".passed"):
            assert f"`{c}`" in dist, c


def test_summary(campaign: tuple[Path, list[dict[str, Any]], str, str]) -> None:
    _, rows, text, stdout = campaign
    s = _section(text, "Summary")
    assert "| runs finished | 200 of 200 |" in s
    assert "| ran | 196 |" in s and "| failed to run | 4 |" in s
    assert "| workers used | 2 |" in s
    assert "| 3 | plant diverged (exit 5) | 17, 88, 150 |" in s
    assert "| 1 | configuration refused: plant.arm.payload_mass_kg out of range | 121 |" in s
    wall = sum(r["wall_s"] for r in rows)
    assert f"{fmt(wall)} s in all" in s
    assert "200 runs finished, 196 ran, 4 failed to run" in stdout


def test_pass_rates_and_intervals(campaign: tuple[Path, list[dict[str, Any]], str, str]) -> None:
    from scipy.stats import beta

    _, rows, text, stdout = campaign
    s = _section(text, "Pass rates")
    n = len(rows)
    k = sum(r["passed"] is True for r in rows)
    assert 0 < k < n - 10
    assert f"**{fmt(100 * k / n)} %**" in s and f"({k} / {n};" in s
    wilson = _ci(*_wilson(k, n))
    cp = _ci(float(beta.ppf(0.025, k, n - k + 1)), float(beta.ppf(0.975, k + 1, n - k)))
    assert f"| Wilson score | {wilson} |" in s
    assert f"| Clopper-Pearson (exact, conservative) | {cp} |" in s
    assert wilson in stdout and cp in stdout
    for name in REQUIREMENTS:
        judged = [r for r in rows if r["status"] == "ok"]
        kr = sum(r[f"requirements.{name}.passed"] for r in judged)
        row = next(line for line in s.splitlines() if line.startswith(f"| {name} |"))
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert cells[3:6] == [f"{fmt(100 * kr / len(judged))} %", _ci(*_wilson(kr, len(judged))),
                              f"{kr} / {len(judged)}"], row
    assert sum(not r["requirements.pos_rms.passed"] for r in rows if r["status"] == "ok") > 5
    assert sum(not r["requirements.settle_1mm.passed"] for r in rows if r["status"] == "ok") == len(NEVER_SETTLED)


def _table_rows(block: str) -> list[list[str]]:
    return [[c.strip() for c in line.strip().strip("|").split("|")] for line in block.splitlines()
            if line.startswith("| ") and not line.startswith("|---")]


def test_sensitivity_ranks_the_driver_first(campaign: tuple[Path, list[dict[str, Any]], str, str]) -> None:
    _, _, text, stdout = campaign
    s = _section(text, "Sensitivity")
    top = _table_rows(s.split("Strongest", 1)[1].split("Per figure", 1)[0])
    assert top[0][:2] == ["figure", "parameter"]
    rhos = [abs(float(r[2])) for r in top[1:]]
    assert rhos == sorted(rhos, reverse=True)
    assert top[1][1] == f"`{MASS}`" and float(top[1][2]) > 0.9
    assert "#### `tracking.pos_rms_mm`" not in s   # a requirement's figure already: ranked once
    for fig in ("requirements.pos_rms.value", "tracking.pos_max_mm"):
        block = s.split(f"#### `{fig}`", 1)[1].split("####", 1)[0]
        ranked = _table_rows(block)[1:]
        assert ranked[0][0] == f"`{MASS}`", fig
        assert len(ranked) == len(VALUES)
        assert ranked[0][2].endswith("*")   # significant after Bonferroni
    block = s.split("#### `vibration.eta1_rms_mm`", 1)[1].split("####", 1)[0]
    first = _table_rows(block)[1]
    assert first[0] == f"`{DAMPING}`" and float(first[1]) < -0.9
    assert f"most sensitive: " in stdout and MASS in stdout


def test_worst_runs(campaign: tuple[Path, list[dict[str, Any]], str, str]) -> None:
    d, rows, text, _ = campaign
    s = _section(text, "Worst runs")
    ok = [r for r in rows if r["status"] == "ok"]

    def listed(fig: str) -> list[list[str]]:
        return _table_rows(s.split(f"#### `{fig}`", 1)[1].split("####", 1)[0])[1:]

    want = [r["index"] for r in sorted(ok, key=lambda r: -r["tracking.pos_rms_mm"])[:5]]
    for fig in ("requirements.pos_rms.value",):
        got = listed(fig)
        assert [int(r[0]) for r in got] == want
        for r in got:
            assert r[3] == f"`tools/flexarm campaign rerun {d} {r[0]} --out runs/rerun-{r[0]}`"
        assert got[0][4] == f"[runs/{want[0]:06d}/](runs/{want[0]:06d}/)"   # kept logs linked
        assert all(r[4] == "-" for r in got[1:])
    assert listed("requirements.pos_rms.value")[0][2] == "FAIL"
    settle = listed("requirements.settle_1mm.value")   # never settled is the worst
    assert sorted(int(r[0]) for r in settle[:2]) == list(NEVER_SETTLED)
    assert [r[1] for r in settle[:2]] == ["not settled", "not settled"]
    lo = [r["index"] for r in sorted(ok, key=lambda r: r["requirements.grasp_band.lo"])[:5]]
    assert [int(r[0]) for r in listed("requirements.grasp_band.lo")] == lo
    eta1 = [r["index"] for r in sorted(ok, key=lambda r: -r["vibration.eta1_rms_mm"])[:5]]
    assert [int(r[0]) for r in listed("vibration.eta1_rms_mm")] == eta1   # a key metric
    assert all(r[3].startswith("`tools/flexarm campaign rerun ") for r in listed("vibration.eta1_rms_mm"))
    fg = [r["index"] for r in sorted(ok, key=lambda r: -abs(r["grasp.fg_mean_N"] - 10.0))[:5]]
    assert [int(r[0]) for r in listed("grasp.fg_mean_N")] == fg            # farthest from the nominal
    assert not any(int(r[0]) in FAILED_TO_RUN for r in listed("requirements.pos_rms.value"))


def test_rerun_of_report_replaces_stale_plots(tmp_path: Path) -> None:
    d = tmp_path / "mc"
    make_campaign(d, 60)
    (d / "plots").mkdir()
    (d / "plots" / "hist_gone.png").write_bytes(b"old")
    (d / "plots" / "mine.png").write_bytes(b"user's")
    write_report(d)
    assert not (d / "plots" / "hist_gone.png").exists()
    assert (d / "plots" / "mine.png").exists()


def test_not_a_campaign(tmp_path: Path) -> None:
    r = _front_door(str(tmp_path))
    assert r.returncode == 2
    assert r.stderr.strip() == f"flexarm: error: {tmp_path}: not a campaign directory (no campaign.json)"
    assert "Traceback" not in r.stderr


def test_no_finished_run(tmp_path: Path) -> None:
    d = tmp_path / "mc"
    _campaign_json(d, 10)
    (d / "results.parquet").mkdir()
    r = _front_door(str(d))
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "no finished run" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr
    assert not (d / "report.md").exists()


def test_large_campaign_is_fast(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """10 000 runs: whole columns, scatter capped (and said so)."""
    d = tmp_path / "mc"
    n = 10_000
    _campaign_json(d, n)
    rows = _rows(n, seed=3)
    for i in range(0, n, 2500):
        write_part(d, rows[i:i + 2500], _columns())
    t0 = time.perf_counter()
    write_report(d)
    elapsed = time.perf_counter() - t0
    text = (d / "report.md").read_text()
    assert f"runs shown (at most {MAX_SCATTER_POINTS}" in text
    assert "| runs finished | 10000 of 10000 |" in text
    assert elapsed < 120, f"report of {n} runs took {elapsed:.0f} s"
    assert "pass rate" in capsys.readouterr().out


def test_without_requirements_and_with_every_run_failed(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """No [requirements]: no pass rate, key metrics still ranked; no run that ran: a report that says so."""
    d = tmp_path / "noreq"
    _campaign_json(d, 40)
    rec = json.loads((d / "campaign.json").read_text())
    rec["base_doc"] = {}
    (d / "campaign.json").write_text(json.dumps(rec))
    rows = _rows(40)
    for r in rows:
        r["passed"] = None
        for c in REQ_COLUMNS:
            r.pop(c, None)
    write_part(d, rows, _columns())
    text = write_report(d).read_text()
    assert "no `[requirements]`: no run passes or fails" in text
    assert "#### `tracking.pos_rms_mm`" in _section(text, "Sensitivity")
    assert "#### `tracking.pos_rms_mm`" in _section(text, "Worst runs")
    assert "## Requirement figures against" not in text
    assert "requirements: none" in capsys.readouterr().out

    d = tmp_path / "dead"
    _campaign_json(d, 8)
    write_part(d, [{"index": i, "seed": i, "status": "lost: KilledWorker", "passed": None} for i in range(8)],
               _columns())
    text = write_report(d).read_text()
    assert "| 8 | lost: KilledWorker | 0, 1, 2, 3, 4 |" in text
    assert "**0 %**" in text and "No pair to rank" in text
    assert "0 ran, 8 failed to run" in capsys.readouterr().out
