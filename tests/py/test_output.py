"""What the front door prints and writes (issue #14, "clean output"): a quiet build, progress
(a bar on a terminal, whole lines otherwise), one line for an output path that cannot be
written (nothing started, nothing left), short runs with an adapted metrics window, no
wake-up latency in lockstep, and strict JSON in every file a run writes.

The build tree is up to date when these run (ctest builds first), so the front door's build is
a no-op here; a build with work is checked through build._step with stand-in commands.
"""

from __future__ import annotations

import io
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from support.netns import netns_problem  # noqa: E402
from support.paths import BUILD_DIR, FRONT_DOOR, REPO
from support.front_door import front_door
SIM = BUILD_DIR / "plant_sil" / "flexarm_sim"

from flexarm_py import cli, exit_codes, progress  # noqa: E402
from flexarm_py.dev import build  # noqa: E402
from flexarm_py.commands import gains as cmd_gains  # noqa: E402
from flexarm_py.errors import FlexarmError  # noqa: E402

_NETNS_PROBLEM = netns_problem()
needs_netns = pytest.mark.skipif(_NETNS_PROBLEM is not None,
                                 reason=f"no private network namespace here: {_NETNS_PROBLEM}")
PROGRESS_LINE = re.compile(r"^flexarm: (sim|run) +(\d+) % \(t = [0-9.]+ of [0-9.]+ s\)$")




def without_verbose() -> dict[str, str]:
    return {"FLEXARM_VERBOSE": ""}


def strict_json(path: Path) -> Any:
    """The file parsed by a strict JSON parser: NaN, Infinity and -Infinity are errors."""
    def refuse(name: str) -> None:
        raise AssertionError(f"{path}: holds {name}, which is not JSON")
    return json.loads(path.read_text(), parse_constant=refuse)


def all_json(d: Path) -> dict[str, Any]:
    files = sorted(d.rglob("*.json"))
    assert files, f"no JSON file in {d}"
    return {str(f.relative_to(d)): strict_json(f) for f in files}


def progress_percents(stderr: str, label: str) -> list[int]:
    return [int(m.group(2)) for m in map(PROGRESS_LINE.match, stderr.splitlines()) if m and m.group(1) == label]


# --- runs shared by several tests -----------------------------------------------------------

@pytest.fixture(scope="module")
def sim_1s(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, subprocess.CompletedProcess[str]]:
    out = tmp_path_factory.mktemp("sim") / "one_second"
    r = front_door("sim", "--duration", "1", "--out", str(out), env=without_verbose())
    assert r.returncode == 0, r.stderr[-3000:]
    return out, r


@pytest.fixture(scope="module")
def run_1s(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, subprocess.CompletedProcess[str]]:
    if _NETNS_PROBLEM is not None:
        pytest.skip(_NETNS_PROBLEM)
    out = tmp_path_factory.mktemp("run") / "one_second"
    r = front_door("run", "--duration", "1", "--out", str(out), env=without_verbose())
    assert r.returncode == 0, r.stderr[-3000:]
    return out, r


# --- 1. the build is quiet ------------------------------------------------------------------

def test_an_up_to_date_build_and_the_commands_run_print_nothing(sim_1s: tuple[Path, Any]) -> None:
    _, r = sim_1s
    assert "+ " not in r.stderr and "cmake" not in r.stderr and "ninja" not in r.stderr, r.stderr
    assert "building" not in r.stderr, r.stderr
    assert r.stdout.splitlines()[0].startswith("case "), r.stdout  # stdout: the result only


def test_verbose_shows_the_build_and_the_command_lines(tmp_path: Path) -> None:
    for argv in (["--verbose", "sim"], ["sim", "--verbose"]):
        out = tmp_path / "-".join(argv).strip("-")
        r = front_door(*argv, "--duration", "0.2", "--out", str(out), env=without_verbose())
        assert r.returncode == 0, r.stderr[-3000:]
        assert "+ cmake --build" in r.stderr and "flexarm_sim --out" in r.stderr, r.stderr
        assert "ninja" in r.stderr  # the build's own output, on stderr
        assert "ninja" not in r.stdout and "+ " not in r.stdout, r.stdout


def test_a_step_with_work_says_one_line_and_a_failing_one_shows_its_output(
        capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("FLEXARM_VERBOSE", raising=False)
    announce = build._Announce("release")
    build._step(["sh", "-c", "echo '[0/2] Re-checking globbed directories...'; echo 'ninja: no work to do.'"],
                announce, work=False)
    assert capsys.readouterr() == ("", ""), "nothing to build: nothing said"
    build._step(["sh", "-c", "echo '[1/2] Building CXX object a.o'; echo '[2/2] Linking b'"], announce, work=False)
    build._step(["sh", "-c", "echo '[1/1] Linking c'"], announce, work=False)
    out, err = capsys.readouterr()
    assert out == "" and err == "flexarm: building build/release ...\n", err
    with pytest.raises(FlexarmError, match="build of build/release failed"):
        build._step(["sh", "-c", "echo '[1/1] Building d.o'; echo 'd.cpp:1: error: boom' >&2; exit 3"],
                    build._Announce("release"), work=False)
    out, err = capsys.readouterr()
    assert out == "" and "flexarm: building build/release ..." in err and "d.cpp:1: error: boom" in err, err


# --- 2. progress ----------------------------------------------------------------------------

def test_progress_without_a_terminal_is_one_whole_line_per_ten_percent(sim_1s: tuple[Path, Any]) -> None:
    _, r = sim_1s
    assert "\r" not in r.stderr
    assert progress_percents(r.stderr, "sim") == list(range(10, 101, 10)), r.stderr


def test_progress_on_a_terminal_is_a_bar_with_its_eta() -> None:
    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True
    screen = Terminal()
    view = progress.ProgressView("run", 20.0, screen)
    for done in range(0, 20001, 200):
        view.update(done, 20000)
    view.close()
    text = screen.getvalue()
    assert "\r" in text and "flexarm: run" in text and "100%" in text, text
    assert re.search(r"\d\d:\d\d<\d\d:\d\d", text), f"no elapsed<remaining: {text!r}"


def test_a_campaigns_progress_is_the_same_display_with_runs_rate_eta_and_failures(
        monkeypatch: pytest.MonkeyPatch) -> None:
    from flexarm_py.campaign.engine import Progress

    screen = io.StringIO()
    monkeypatch.setattr(sys, "stderr", screen)
    p = Progress(40, 8)  # resumed: 8 of 40 done before
    for _ in range(8):
        p.add(4, 1)
    p.close()
    lines = screen.getvalue().splitlines()
    assert [int(x.split()[2]) for x in lines] == list(range(30, 101, 10)), lines  # from where it resumed
    assert re.fullmatch(r"flexarm: campaign 100 % \(40/40 runs, [0-9.]+ runs/s, ETA 0 s, 8 failed\)", lines[-1]), lines


def test_progress_lines_are_parsed_and_anything_else_ignored() -> None:
    assert progress.parse("progress 5 10\n") == (5, 10)
    for bad in ("progress 11 10", "progress 1 0", "progress -1 10", "progress x 10", "sim:  10 %", "progress 1"):
        assert progress.parse(bad) is None, bad


def test_by_hand_the_sim_prints_whole_lines_and_with_a_pipe_machine_lines(tmp_path: Path) -> None:
    r = subprocess.run([str(SIM), "--out", str(tmp_path), "--duration", "0.5"], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0, r.stderr
    assert "\r" not in r.stderr and len(re.findall(r"^sim: +\d+ % \(t = [0-9.]+ s\)$", r.stderr, re.M)) == 10, r.stderr
    r = subprocess.run([str(SIM), "--out", str(tmp_path), "--duration", "0.5", "--progress-fd", "1"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    lines = r.stdout.splitlines()
    done = [d for d in map(progress.parse, lines) if d is not None]
    assert len(done) == len(lines) == 101 and done == sorted(done), r.stdout
    assert done[0] == (0, 500) and done[-1] == (500, 500), r.stdout


@needs_netns
def test_run_shows_the_plant_s_progress(run_1s: tuple[Path, Any]) -> None:
    _, r = run_1s
    assert "\r" not in r.stderr and "plant:" not in r.stderr
    assert progress_percents(r.stderr, "run") == list(range(10, 101, 10)), r.stderr


# --- 3. an output path that cannot be written ------------------------------------------------

def _read_only_dir(tmp_path: Path) -> Path:
    """A directory on a read-only file system (permission bits do not stop root)."""
    ro = tmp_path / "ro"
    ro.mkdir()
    if os.geteuid() != 0:
        ro.chmod(0o555)
    return ro


BAD_OUT = ("/proc/flexarm/out", "under_a_file/out", "read_only/out")
COMMANDS = {
    "sim": lambda out: ["sim", "--duration", "1", "--out", out],
    "run": lambda out: ["run", "--duration", "1", "--out", out],
    "compare": lambda out: ["compare", "--duration", "1", "--out", out],
    "gains": lambda out: ["gains", "--out", f"{out}/gains.json"],
    "can export": lambda out: ["can", "export", str(REPO), "--out", f"{out}/frames.blf"],
}


@pytest.mark.parametrize("where", BAD_OUT)
@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_an_unwritable_out_is_one_line_with_exit_io_and_leaves_nothing(tmp_path: Path, command: str,
                                                                        where: str) -> None:
    argv = COMMANDS[command]
    if where == "under_a_file/out":
        (tmp_path / "under_a_file").write_text("a regular file\n")
        out = str(tmp_path / where)
    elif where == "read_only/out":
        out = str(_read_only_dir(tmp_path) / "out")
        if os.geteuid() == 0:  # root: a read-only mount, in a mount namespace of its own
            if shutil.which("unshare") is None:
                pytest.skip("no unshare for a read-only mount")
            ro = str(tmp_path / "ro")
            script = f'mount -t tmpfs -o ro none "{ro}" || exit 99; exec "$@"'
            r = subprocess.run(["unshare", "-m", "sh", "-c", script, "sh", sys.executable, str(FRONT_DOOR),
                                *argv(out)], capture_output=True, text=True, timeout=300)
            if r.returncode == 99:
                pytest.skip(f"no read-only mount here: {r.stderr.strip()}")
            _check_refused(r, out, "Read-only file system")
            return
    else:
        out = where
    r = front_door(*argv(out))
    _check_refused(r, out, None)


def _check_refused(r: subprocess.CompletedProcess[str], out: str, why: str | None) -> None:
    assert r.returncode == exit_codes.IO, (r.returncode, r.stderr)
    assert "Traceback" not in r.stderr, r.stderr
    errors = [ln for ln in r.stderr.splitlines() if ln.startswith("flexarm: error:")]
    assert len(errors) == 1 and out in errors[0], r.stderr
    assert re.search(r": (No such file or directory|Not a directory|Read-only file system|Permission denied)$",
                     errors[0]), errors[0]
    if why is not None:
        assert errors[0].endswith(why), errors[0]
    assert "SIL" not in r.stderr and "%" not in r.stderr, "nothing started"
    assert not Path(out).exists(), "nothing left behind"


def test_an_oserror_no_command_caught_is_one_line_naming_the_path(
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    def fails(args: Any) -> int:
        raise PermissionError(13, "Permission denied", "/some/where/gains.json")
    monkeypatch.setattr(cmd_gains, "run", fails)
    assert cli.main(["gains", "--out", "x.json"]) == exit_codes.IO
    assert capsys.readouterr().err == "flexarm: error: /some/where/gains.json: Permission denied\n"


# --- 4., 5. short runs, lockstep latency ----------------------------------------------------

def test_a_one_second_sim_has_its_window_and_strict_json(sim_1s: tuple[Path, Any]) -> None:
    out, r = sim_1s
    m = strict_json(out / "metrics.json")
    assert m["window_s"] == [0.5, 1.0] and m["ticks"] == 1000, m["window_s"]
    assert m["grasp"]["fg_min_after_1s_N"] is None  # "after 1 s" of a 1 s run: no sample
    assert "over [0.5 s, T]" in r.stdout, r.stdout


def test_the_window_of_a_four_second_run_and_longer_is_unchanged() -> None:
    from flexarm_py.analysis.metrics import window_start
    assert [window_start(t) for t in (0.2, 1.0, 3.0, 4.0, 10.0, 20.0)] == [0.1, 0.5, 1.5, 2.0, 2.0, 2.0]


def test_a_run_shorter_than_the_settling_says_not_settled(tmp_path: Path) -> None:
    out = tmp_path / "short"
    r = front_door("sim", "--duration", "0.3", "--out", str(out), env=without_verbose())
    assert r.returncode == 0, r.stderr[-3000:]
    assert strict_json(out / "metrics.json")["tracking"]["t_settle_1mm_s"] is None
    row = next(ln for ln in r.stdout.splitlines() if ln.startswith("this run"))
    assert "not settled" in row and "nan" not in r.stdout, r.stdout


def test_durations_below_the_shortest_are_refused(tmp_path: Path) -> None:
    r = front_door("sim", "--duration", "0.1", "--out", str(tmp_path / "x"))
    assert r.returncode != 0 and "--duration must be in [0.2," in r.stderr, r.stderr
    assert not (tmp_path / "x").exists()


@needs_netns
def test_a_one_second_lockstep_run_has_no_wake_up_latency(run_1s: tuple[Path, Any]) -> None:
    out, r = run_1s
    m = strict_json(out / "metrics.json")
    assert m["window_s"] == [0.5, 1.0], m["window_s"]
    timing = m["timing"]
    assert [timing[k] for k in ("wake_latency_us_p50", "wake_latency_us_p99", "wake_latency_us_max")] == [None] * 3
    assert timing["exec_us_p50"] > 0
    assert "wake-up latency n/a in lockstep" in r.stdout and "over [0.5 s, T]" in r.stdout, r.stdout
    md = (out / "report.md").read_text()
    assert "| timing | wake_latency_us_p99 | n/a | µs |" in md
    assert "n/a in lockstep" in md and "Windowed figures are over [0.5 s, T]" in md
    assert (out / "plots" / "timing.png").stat().st_size > 10_000


# --- 6. strict JSON everywhere ---------------------------------------------------------------

def test_every_json_of_a_sim_run_is_strict(sim_1s: tuple[Path, Any], tmp_path: Path) -> None:
    out, _ = sim_1s
    files = all_json(out)
    assert {"metrics.json", "status.json", "sim_info.json"} <= set(files), sorted(files)
    cmp_dir = tmp_path / "cmp"
    r = front_door("sim", "--compare", "--duration", "0.3", "--out", str(cmp_dir), env=without_verbose())
    assert r.returncode == 0, r.stderr[-3000:]
    assert "compare.json" in all_json(cmp_dir)
    gains = tmp_path / "gains.json"
    assert front_door("gains", "--out", str(gains)).returncode == 0
    strict_json(gains)
    replay = tmp_path / "replay.json"
    r = front_door("replay", str(out), "--json", str(replay))
    assert r.returncode == 0, r.stderr[-3000:]
    strict_json(replay)


@needs_netns
def test_every_json_of_an_lcm_run_is_strict(run_1s: tuple[Path, Any]) -> None:
    files = all_json(run_1s[0])
    assert {"metrics.json", "status.json", "supervisor.json", "sil_spec.json", "plant_stats.json",
            "firmware_stats.json"} <= set(files), sorted(files)


@needs_netns
def test_every_json_of_a_failing_run_is_strict(tmp_path: Path) -> None:
    faults = tmp_path / "kill.toml"
    faults.write_text('[[faults.process]]\ntarget = "firmware"\nkind = "kill"\nat_s = 0.5\n')
    out = tmp_path / "failed"
    r = front_door("run", "--duration", "1", "--out", str(out), "--faults", str(faults), "--peer-timeout", "0.3",
                   env=without_verbose())
    assert r.returncode == exit_codes.PEER_LOST, r.stderr[-3000:]
    files = all_json(out)
    assert files["status.json"]["status"] == "failed", files["status.json"]
    assert {"status.json", "supervisor.json", "sil_spec.json"} <= set(files), sorted(files)


def test_a_payload_that_never_settles_is_null_in_strict_json(tmp_path: Path) -> None:
    from flexarm_py.out_path import write_json_atomic
    path = write_json_atomic(tmp_path / "m.json", {"tracking": {"t_settle_1mm_s": float("nan")},
                                                   "x": [float("inf"), 1.0]})
    assert strict_json(path) == {"tracking": {"t_settle_1mm_s": None}, "x": [None, 1.0]}
