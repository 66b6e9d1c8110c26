"""Maneuvers (docs/model.md §9): a scenario as [[scenario.segment]] (hold, min_jerk, line,
sinusoid), the mission library config/scenarios/ with its requirements files, checked before it
flies. The Python side's desired pose is the controller's own (logged) one; the paper's circle
written as one sinusoid segment is the built-in scenario bit for bit; every library scenario
passes its requirements in process, over LCM (the in-process log_digest) and over CAN, and
replays bit for bit; bad maneuvers are refused before anything starts, naming the segment and
its time."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from support.front_door import front_door
from support.paths import BUILD_DIR, REPO
from support.sil import flexarm_run, needs_netns

# name -> the duration its requirements file is for
LIBRARY = {"paper": 10.0, "stowage": 8.0, "slew": 9.0, "station_keeping": 10.0, "line_pass": 7.0}


def sim(out: Path, *args: str) -> dict:
    r = front_door("sim", "--out", str(out), *args)
    assert r.returncode in (0, 8), r.stdout + r.stderr
    return json.loads((out / "metrics.json").read_text())


def test_the_library_is_the_documented_one() -> None:
    assert sorted(p.stem for p in (REPO / "config" / "scenarios").glob("*.toml")) == sorted(LIBRARY)
    for name in LIBRARY:
        assert (REPO / "config" / "requirements" / f"{name}.toml").is_file(), name


def verdict(m: dict) -> str:
    req = m["requirements"]
    return f"{'PASS' if req['passed'] else 'FAIL'} ({req['checked'] - len(req['failed'])} of {req['checked']})"


def readme_row(name: str, m: dict, lcm: str, can: str) -> str:
    """The README's row of a library scenario ("Maneuvers: the mission library"): its segments,
    the verdict of its requirements in process, over LCM and over CAN, and the worst segment's
    figures in process (= over LCM: the same log_digest)."""
    import tomllib
    segs = tomllib.loads((REPO / "config" / "scenarios" / f"{name}.toml").read_text())["scenario"]["segment"]
    kinds = ", ".join(f"{g.get('kind', 'hold')} {g['duration_s']:g} s" for g in segs)
    figures = m["maneuver"]["segments"]
    worst = [max(s[k] for s in figures if s["flown"]) for k in ("pos_max_mm", "att_max_mrad", "eta1_rms_mm")]
    return (f"| `{name}` | {kinds} | {LIBRARY[name]:g} | {verdict(m)} | {lcm} | {can} | "
            + " | ".join(f"{x:.3g}" for x in worst) + " |")


@needs_netns
@pytest.mark.parametrize("name", sorted(LIBRARY))
def test_a_library_scenario_passes_its_requirements_in_process_over_lcm_and_over_can(tmp_path: Path,
                                                                                     name: str) -> None:
    """In process, over LCM (the in-process log_digest) and over CAN, each with the scenario's
    requirements file; the README's row is what was measured."""
    req = str(REPO / "config" / "requirements" / f"{name}.toml")
    dur = str(LIBRARY[name])
    m = sim(tmp_path / "sim", "--scenario", name, "--duration", dur, "--requirements", req)
    assert m["requirements"]["passed"] and m["requirements"]["checked"] >= 5, m["requirements"]
    assert all(s["flown"] for s in m["maneuver"]["segments"]), m["maneuver"]
    lcm = flexarm_run(tmp_path / "lcm", "--scenario", name, "--duration", dur, "--requirements", req)
    assert lcm.metrics["log_digest"] == m["log_digest"]
    can = flexarm_run(tmp_path / "can", "--transport", "can", "--scenario", name, "--duration", dur,
                      "--requirements", req)
    assert [s["kind"] for s in can.metrics["maneuver"]["segments"]] == [s["kind"] for s in m["maneuver"]["segments"]]
    row = readme_row(name, m, verdict(lcm.metrics), verdict(can.metrics))
    assert row in (REPO / "README.md").read_text(), f"README.md's row of {name} is not what was measured:\n{row}"
    assert lcm.metrics["requirements"]["passed"] and can.metrics["requirements"]["passed"], row


def test_the_python_desired_pose_is_the_controllers_own(tmp_path: Path) -> None:
    from flexarm_py.analysis.metrics import desired_pose
    from flexarm_py.logs.lcmlog import read_log

    for name in ("stowage", "slew", "line_pass"):
        sim(tmp_path / name, "--scenario", name, "--duration", str(LIBRARY[name]))
        log = read_log(tmp_path / name / "sim.lcmlog", BUILD_DIR)
        tm = log.channels["FLEXARM_TELEMETRY"]
        diff = np.abs(desired_pose(log, tm["t_s"]) - tm["xc_des"]).max()
        assert diff < 1e-12, (name, diff)
        moved = np.ptp(tm["xc_des"], axis=0)
        assert moved.max() > 0.3, (name, moved)  # the maneuver moved the target


def test_the_papers_circle_as_one_sinusoid_segment_is_the_built_in_scenario_bit_for_bit(tmp_path: Path) -> None:
    a = sim(tmp_path / "builtin", "--duration", "3")
    b = sim(tmp_path / "segment", "--duration", "3", "--scenario", "paper")
    assert a["log_digest"] == b["log_digest"], (a["log_digest"], b["log_digest"])
    assert "maneuver" in b and "maneuver" not in a


def test_a_maneuver_replays_bit_for_bit(tmp_path: Path) -> None:
    sim(tmp_path / "run", "--scenario", "stowage", "--duration", "3")
    r = front_door("replay", str(tmp_path / "run"), "--json", str(tmp_path / "replay.json"))
    assert r.returncode == 0, r.stdout + r.stderr
    res = json.loads((tmp_path / "replay.json").read_text())
    assert res["identical"] is True and res["mismatching_commands"] == 0 and res["commands"] == 3000, res


BAD = {
    "unknown kind": ('kind = "spline"\nduration_s = 1.0', "scenario.segment[0]", "kind"),
    "zero duration": ('kind = "hold"\nduration_s = 0.0', "scenario.segment[0]", "duration_s"),
    "too fast": ('kind = "min_jerk"\nto = [1.9, 3.3, 0.1]\nduration_s = 1.0', "segment[0] (min_jerk from t = 0 s)",
                 "peak speed"),
    "too sharp a ramp": ('kind = "line"\nto = [2.6, 3.6, 0.1]\nduration_s = 3.0\nblend_s = 0.05',
                         "segment[0] (line from t = 0 s)", "peak acceleration"),
    "blend too long": ('kind = "line"\nto = [2.6, 3.9, 0.1]\nduration_s = 2.0\nblend_s = 1.5',
                       "segment[0] (line from t = 0 s)", "at most half"),
    "turning too fast": ('kind = "min_jerk"\nto = [2.6, 4.0, 1.1]\nduration_s = 1.0',
                         "segment[0] (min_jerk from t = 0 s)", "peak angular rate"),
    "stretched": ('kind = "min_jerk"\nto = [9.0, 4.0, 0.1]\nduration_s = 40.0', "segment[0] (min_jerk from t = 0 s)",
                  "within reach_margin_rad of the arm's stretched or folded limit"),
    "folded": ('kind = "min_jerk"\nto = [2.6, 4.0, 1.1472]\nduration_s = 5.0', "segment[0] (min_jerk from t = 0 s)",
               "reach_margin_rad"),
    "sinusoid elsewhere": ('kind = "sinusoid"\ncenter = [2.0, 4.0, 0.0]\namplitude = [0.1, 0.1, 0.1]\n'
                           'omega_rad_s = 2.0\nduration_s = 2.0', "segment[0] (sinusoid from t = 0 s)",
                           "not where the maneuver is"),
    "bad target": ('kind = "min_jerk"\nto = [2.6, 4.0]\nduration_s = 4.0', "scenario.segment[0].to", "3"),
    "out of reach": ('kind = "hold"\nduration_s = 1.0', "segment[0] (hold from t = 0 s)", "out of the arm's reach"),
}
EXTRA = {"out of reach": "start_pose = [9.0, 4.0, 0.1]\n[scenario.limits]\nreach_margin_rad = 0.0\n"}


def scenario_file(tmp_path: Path, body: str, extra: str = "") -> Path:
    f = tmp_path / "bad.toml"
    f.write_text(f"[scenario]\n{extra}[[scenario.segment]]\n{body}\n")
    return f


@pytest.mark.parametrize("case", sorted(BAD))
def test_a_bad_maneuver_is_refused_before_anything_starts_naming_the_segment(tmp_path: Path, case: str) -> None:
    body, where, what = BAD[case]
    f = scenario_file(tmp_path, body, EXTRA.get(case, ""))
    out = tmp_path / "out"
    r = front_door("sim", "--scenario", str(f), "--duration", "1", "--out", str(out))
    assert r.returncode == 2, (case, r.returncode, r.stderr[-2000:])
    assert where in r.stderr and what in r.stderr, (case, r.stderr[-2000:])
    assert not (out / "sim.lcmlog").exists()


def test_more_refusals_of_the_scenario_as_a_whole(tmp_path: Path) -> None:
    cases = [
        ("[scenario]\ntraj_omega_rad_s = 1.0\n[[scenario.segment]]\nkind = \"hold\"\n", "exclude each other"),
        ("[scenario]\nstart_pose = [2.6, 4.0, 0.1]\n", "only with [[scenario.segment]]"),
        ("[scenario]\n" + "".join("[[scenario.segment]]\nkind = \"hold\"\nduration_s = 0.1\n" for _ in range(17)),
         "at most 16 segments"),
        ("[scenario]\n[[scenario.segment]]\nkind = \"sinusoid\"\ncenter = [2.5, 4.0, 0.0]\n"
         "amplitude = [0.1, 0.1, 0.1]\nomega_rad_s = 2.0\nduration_s = 0.5\n"
         "[[scenario.segment]]\nkind = \"hold\"\nduration_s = 1.0\n", "ends moving"),
    ]
    for i, (text, what) in enumerate(cases):
        f = tmp_path / f"s{i}.toml"
        f.write_text(text)
        r = front_door("sim", "--scenario", str(f), "--duration", "1", "--out", str(tmp_path / f"o{i}"))
        assert r.returncode == 2 and what in r.stderr, (text, r.stderr[-2000:])
    r = front_door("sim", "--scenario", "stowge", "--duration", "1", "--out", str(tmp_path / "typo"))
    assert r.returncode == 2 and "did you mean 'stowage'" in r.stderr, r.stderr


def test_segment_requirements_are_refused_when_malformed_and_judged_per_window(tmp_path: Path) -> None:
    from flexarm_py.analysis.requirements import parse_requirements
    from flexarm_py.errors import ConfigError

    for bad, what in (({"metric": "pos_err_mm", "segment": "curve", "max": 1.0}, "neither a kind"),
                      ({"metric": "pos_err_mm", "from_end_s": 0.5, "max": 1.0}, "give the segment"),
                      ({"metric": "tracking.pos_rms_mm", "segment": "hold", "max": 1.0}, "apply to the series"),
                      ({"metric": "pos_err_mm", "segment": 0, "after_s": 1.0, "max": 1.0}, "not both")):
        with pytest.raises(ConfigError, match=what):
            parse_requirements({"r": bad})
    req = tmp_path / "req.toml"
    req.write_text('[requirements]\nheld_tight = { metric = "pos_err_mm", segment = 2, max = 1e-6 }\n'
                   'moving = { metric = "pos_err_mm", segment = "min_jerk", max = 1.0 }\n')
    out = tmp_path / "run"
    r = front_door("sim", "--scenario", "stowage", "--duration", "8", "--requirements", str(req), "--out", str(out))
    assert r.returncode == 8 and "held_tight" in r.stderr + r.stdout, r.stdout + r.stderr
    res = json.loads((out / "metrics.json").read_text())["requirements"]["results"]
    assert res["held_tight"]["verdict"] == "FAIL" and res["held_tight"]["windows"] == [[5.0, 8.0 - 1e-12]], res
    assert res["moving"]["verdict"] == "PASS" and res["moving"]["windows"] == [[1.0, 5.0 - 1e-12]], res
