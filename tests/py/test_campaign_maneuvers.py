"""Campaigns over maneuvers (docs/campaigns.md, "Maneuvers"): the scenario chosen per run among
the library's, a segment's key dispersed, each run's configuration carrying what was drawn, the
report grouped by scenario with the table's own counts and figures, a run rerun bit for bit, and
the refusals of what cannot fly (a key a chosen scenario does not write, a factor on a per-run
scenario, a draw that breaks a maneuver's limits in one of the scenarios)."""

from __future__ import annotations

import json
import re
import tomllib
from pathlib import Path
from typing import Any

import pytest

from support.front_door import front_door
from support.paths import REPO

from flexarm_py.campaign.dispersions import parse_dispersions  # noqa: E402
from flexarm_py.errors import FlexarmError  # noqa: E402
from flexarm_py.report.markdown import fmt  # noqa: E402

MANEUVERS_MC = REPO / "config" / "dispersions" / "maneuvers-mc.toml"
CHOICES = ("stowage", "slew", "line_pass")
RUNS = 9


def rows(d: Path) -> list[dict[str, Any]]:
    import pyarrow.parquet as pq
    out: list[dict[str, Any]] = pq.read_table(d / "results.parquet").sort_by("index").to_pylist()
    return out


@pytest.fixture(scope="module")
def campaign(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("mcm") / "mc"
    r = front_door("campaign", "run", "--runs", str(RUNS), "--dispersions", str(MANEUVERS_MC), "--seed", "3",
                   "--workers", "1", "--out", str(out))
    assert r.returncode == 0, r.stdout + r.stderr[-3000:]
    return out


def test_each_run_flies_its_drawn_scenario_and_segment(campaign: Path) -> None:
    table = rows(campaign)
    assert len(table) == RUNS and all(r["status"] == "ok" for r in table), [r["status"] for r in table]
    assert {r["scenario"] for r in table} <= set(CHOICES) and len({r["scenario"] for r in table}) >= 2
    for r in table:
        scenario = tomllib.loads(r["config_toml"])["scenario"]
        library = tomllib.loads((REPO / "config" / "scenarios" / f"{r['scenario']}.toml").read_text())["scenario"]
        assert scenario["name"] == library["name"], (scenario, library)
        assert len(scenario["segment"]) == len(library["segment"])
        drawn = r["scenario.segment[1].duration_s"]
        assert 4.0 <= drawn <= 6.0 and scenario["segment"][1]["duration_s"] == drawn
        assert [s["kind"] for s in scenario["segment"]] == [s.get("kind", "hold") for s in library["segment"]]
    # Different draws fly differently: no two runs share a digest.
    assert len({r["log_digest"] for r in table}) == RUNS


def test_the_report_groups_the_runs_by_scenario(campaign: Path) -> None:
    r = front_door("campaign", "report", str(campaign))
    assert r.returncode == 0, r.stderr
    text = (campaign / "report.md").read_text()
    section = text.split("## By scenario", 1)[1].split("\n## ", 1)[0]
    lines = [ln for ln in section.splitlines() if ln.startswith("| `")]
    table = rows(campaign)
    by_name = {name: [r for r in table if r["scenario"] == name] for name in {r["scenario"] for r in table}}
    assert len(lines) == len(by_name), section
    header = next(ln for ln in section.splitlines() if ln.startswith("| scenario"))
    columns = [c.strip() for c in header.strip("|").split("|")]
    settled = columns.index(next(c for c in columns if c.startswith("settled:")))
    for line in lines:
        cells = [c.strip() for c in line.strip("|").split("|")]
        name = cells[0].strip("`")
        mine = by_name[name]
        assert int(cells[1]) == len(mine) and int(cells[2]) == len(mine), (cells, len(mine))
        passed = sum(1 for r in mine if r["passed"])
        assert cells[3] == f"{fmt(100 * passed / len(mine))} %", cells
        values = sorted(r["requirements.settled.value"] for r in mine)
        median, worst = (float(x) for x in cells[settled].split(" / "))
        import numpy as np
        assert median == pytest.approx(float(np.median(values)), rel=1e-3) and worst == pytest.approx(values[-1], rel=1e-3)
    assert "scenario " in r.stdout and "pass rate" in r.stdout


def test_a_run_of_a_maneuver_campaign_reruns_bit_for_bit(campaign: Path, tmp_path: Path) -> None:
    index = 4
    out = tmp_path / "rerun"
    r = front_door("campaign", "rerun", str(campaign), str(index), "--out", str(out))
    assert r.returncode == 0, r.stdout + r.stderr[-3000:]
    assert json.loads((out / "metrics.json").read_text())["log_digest"] == rows(campaign)[index]["log_digest"]
    assert (out / "arm.gif").is_file() and (out / "plots" / "filmstrip.png").is_file()  # the rerun drawn
    assert json.loads((out / "metrics.json").read_text())["maneuver"]["segments"][1]["end_s"] == pytest.approx(
        rows(campaign)[index]["scenario.segment[1].duration_s"] + (1.0 if rows(campaign)[index]["scenario"] == "stowage"
                                                                    else 0.5))


def test_a_base_scenario_disperses_its_own_segments(tmp_path: Path) -> None:
    """`campaign run --scenario stowage` with the target's x dispersed: the nominal is the file's."""
    f = tmp_path / "d.toml"
    f.write_text('[dispersions."scenario.segment[1].to[0]"]\ndist = "uniform"\nlow = 1.85\nhigh = 1.95\n')
    out = tmp_path / "mc"
    r = front_door("campaign", "run", "--runs", "3", "--dispersions", str(f), "--scenario", "stowage", "--duration",
                   "6", "--workers", "1", "--out", str(out))
    assert r.returncode == 0, r.stdout + r.stderr[-3000:]
    spec = json.loads((out / "campaign.json").read_text())
    assert spec["nominal"]["scenario.segment[1].to[0]"] == 1.9 and spec["nominal"]["scenario"] == "stowage"
    for row in rows(out):
        to = tomllib.loads(row["config_toml"])["scenario"]["segment"][1]["to"]
        assert to[0] == row["scenario.segment[1].to[0]"] and to[1:] == [3.3, 0.1], to


CHOICE = '[dispersions.scenario]\ndist = "choice"\nvalues = ["stowage", "slew"]\n'
BAD = [
    ('[dispersions.scenario]\ndist = "uniform"\nlow = 0\nhigh = 1\n', 'the scenario is chosen (dist = "choice"'),
    ('[dispersions.scenario]\ndist = "choice"\nvalues = ["stowage", "stowge"]\n', "did you mean 'stowage'?"),
    ('[dispersions.scenario]\ndist = "choice"\nvalues = [1, 2]\n', "is not a scenario name or file"),
    (CHOICE + '[dispersions."scenario.segment[3].duration_s"]\ndist = "uniform"\nlow = 1.0\nhigh = 2.0\n',
     "not a key of the configuration; did you mean 'scenario.segment[2].duration_s'?"),
    ('[dispersions.scenario]\ndist = "choice"\nvalues = ["stowage", "station_keeping"]\n'
     '[dispersions."scenario.segment[1].duration_s"]\ndist = "uniform"\nlow = 4.0\nhigh = 5.0\n',
     "scenario station_keeping: scenario.segment[1].duration_s: the scenario has 1 segment(s) (0..0)"),
    (CHOICE + '[dispersions."scenario.segment[1].blend_s"]\ndist = "uniform"\nlow = 0.1\nhigh = 0.2\n',
     "not a key of the configuration"),
    (CHOICE + '[dispersions."scenario.segment[1].duration_s"]\ndist = "uniform"\nlow = 0.9\nhigh = 1.1\n'
     'relative = true\n', "relative = true with the scenario chosen per run"),
    ('[dispersions."scenario.segment[0].duration_s"]\ndist = "uniform"\nlow = 1.0\nhigh = 2.0\n',
     "not a key of the configuration"),  # the paper's circle has no segment
]


@pytest.mark.parametrize("text,why", BAD)
def test_a_maneuver_dispersion_that_cannot_fly_is_refused_naming_it(tmp_path: Path, text: str, why: str) -> None:
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(FlexarmError) as e:
        parse_dispersions(f, {})
    assert why in str(e.value), str(e.value)
    assert e.value.exit_code == 2


def test_a_draw_too_fast_for_one_scenario_is_refused_before_any_run(tmp_path: Path) -> None:
    """A 1.5 s move breaks [scenario.limits] speed_mps (0.5) in either scenario (the line's 0.8 m
    at 0.8 m/s, the stowage's 0.99 m at 15/8 x 0.99 / 1.5 = 1.24 m/s at its peak), though 5 s
    does not: refused by the programs' own reader, naming the scenario, with nothing run."""
    f = tmp_path / "fast.toml"
    f.write_text('[dispersions.scenario]\ndist = "choice"\nvalues = ["line_pass", "stowage"]\n'
                 '[dispersions."scenario.segment[1].duration_s"]\ndist = "uniform"\nlow = 1.5\nhigh = 5.0\n')
    out = tmp_path / "mc"
    r = front_door("campaign", "run", "--runs", "2", "--dispersions", str(f), "--workers", "1", "--out", str(out))
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert re.search(r'dispersions\."scenario\.segment\[1\]\.duration_s" reaches 1\.5 in scenario \w+', r.stderr), r.stderr
    assert "peak speed" in r.stderr and not out.exists(), r.stderr
