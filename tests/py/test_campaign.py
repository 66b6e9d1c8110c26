"""Monte Carlo campaigns (flexarm_py/campaign/, docs/campaigns.md): the dispersion file and its
refusals, draws from (seed, index) alone, the same table on a LocalCluster and on a real
`dask scheduler` with two `dask worker` processes, interrupt (SIGINT, SIGKILL) and resume, a
killed worker, failed runs as rows, and `rerun` bit for bit in process and over LCM."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from support.paths import FRONT_DOOR, REPO
from support.front_door import front_door
PAPER_MC = REPO / "config" / "dispersions" / "paper-mc.toml"
VENV_BIN = Path(sys.executable).parent

from flexarm_py.campaign.dispersions import parse_dispersions  # noqa: E402
from flexarm_py.errors import FlexarmError  # noqa: E402

RUNS = 24
DURATION = "2.5"
# The campaigns that are interrupted: 24 runs of 2.5 s take half a second on 2 idle workers,
# less than a signal takes to land; of 20 s, several seconds.
LONG_DURATION = "20"
VOLATILE = ("worker", "wall_s", "realtime_factor")  # where and how fast: not what a run computed




def table(d: Path) -> list[dict[str, Any]]:
    import pyarrow.parquet as pq
    rows: list[dict[str, Any]] = pq.read_table(d / "results.parquet").sort_by("index").to_pylist()
    return [{k: v for k, v in r.items() if k not in VOLATILE} for r in rows]


def own_tracebacks(stderr: str) -> list[str]:
    """The tracebacks on stderr that flexarm's code raised (a frame in flexarm_py or the front door).
    A library's own, e.g. Dask's worker logging a failed heartbeat while the cluster shuts down, is
    not the campaign's: judged by its source, so that such a line cannot fail a good campaign."""
    found = []
    for chunk in stderr.split("Traceback (most recent call last):")[1:]:
        frames = [line for line in chunk.splitlines() if line.strip().startswith('File "')]
        if any("/flexarm_py/" in f or "tools/flexarm" in f for f in frames):
            found.append(chunk[:2000])
    return found


def test_own_tracebacks_tells_flexarms_from_a_librarys() -> None:
    dask = ('Traceback (most recent call last):\n  File "/v/site-packages/distributed/worker.py", line 1, in heartbeat\n'
            '    await x\nOSError: Timed out\n')
    ours = ('Traceback (most recent call last):\n  File "/r/tools/flexarm_py/campaign/engine.py", line 9, in run\n'
            '    f()\nKeyError: 1\n')
    assert own_tracebacks(dask) == [] and len(own_tracebacks(dask + ours)) == 1


def campaign(out: Path, *extra: str, duration: str = DURATION) -> subprocess.CompletedProcess[str]:
    r = front_door("campaign", "run", "--runs", str(RUNS), "--dispersions", str(PAPER_MC), "--duration", duration,
                   "--seed", "7", "--out", str(out), *extra)
    assert r.returncode == 0, r.stderr[-3000:]
    assert not own_tracebacks(r.stderr), r.stderr[-3000:]
    assert r.stdout.splitlines()[-1].startswith("verdict: OK: every run ran"), r.stdout
    return r


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("mc") / "local"
    campaign(out, "--workers", "2")
    return out


@pytest.fixture(scope="module")
def long_reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The uninterrupted campaign of the interrupted ones."""
    out = tmp_path_factory.mktemp("mc") / "long"
    campaign(out, "--workers", "2", duration=LONG_DURATION)
    return out


# --- the dispersion file ----------------------------------------------------------------------

def test_the_reference_campaign_has_one_ok_row_per_run_with_every_column(reference: Path) -> None:
    rows = table(reference)
    assert [r["index"] for r in rows] == list(range(RUNS))
    assert all(r["status"] == "ok" and isinstance(r["log_digest"], str) for r in rows)
    spec = json.loads((reference / "campaign.json").read_text())
    for col in (*spec["value_columns"], "tracking.pos_rms_mm", "vibration.eta1_rms_mm", "requirements.grasp_band.lo",
                "requirements.settle_1mm.passed", "config_toml"):
        assert col in rows[0], col
    # Every run differs (its draws), and each value lies within its distribution's bounds.
    assert len({r["log_digest"] for r in rows}) == RUNS
    for r in rows:
        assert 0.002 <= r["plant.modal_damping_ratio"] <= 0.01
        assert 18.0 <= r["plant.arm.payload_mass_kg"] <= 22.0
        assert -0.03 <= r["plant.base_pose0[2]"] <= 0.03
        assert f"payload_mass_kg = {r['plant.arm.payload_mass_kg']!r}" in r["config_toml"]


def test_a_run_is_drawn_from_seed_and_index_alone() -> None:
    d = parse_dispersions(PAPER_MC, {})
    forward = [d.draw(7, i) for i in range(10)]
    backward = [d.draw(7, i) for i in reversed(range(10))][::-1]
    assert forward == backward
    assert d.draw(7, 3) != d.draw(8, 3) and d.draw(7, 3) != d.draw(7, 4)
    assert forward[3][1]["plant.sensors.seed"] == forward[3][0]  # the noise seed is the run's


BAD_FILES = [
    ('[dispersions."plant.arm.payload_mas_kg"]\ndist = "uniform"\nlow = 1\nhigh = 2\n', "did you mean 'plant.arm.payload_mass_kg'?"),
    ('[dispersions."plant.arm"]\ndist = "uniform"\nlow = 1\nhigh = 2\n', "plant.arm is a table, not a value"),
    ('[dispersions."plant.modal_damping_ratio"]\ndist = "gauss"\nmean = 1\nsigma = 1\n', "'gauss' is not one of uniform, normal, choice"),
    ('[dispersions."plant.modal_damping_ratio"]\ndist = "uniform"\nlow = 0.001\n', "uniform needs high"),
    ('[dispersions."plant.modal_damping_ratio"]\ndist = "uniform"\nlow = 0.01\nhigh = 0.001\n', "low must be < high"),
    ('[dispersions."plant.modal_damping_ratio"]\ndist = "normal"\nmean = 0.005\nsigma = 0.0\n', "sigma: must be > 0"),
    ('[dispersions."plant.modal_damping_ratio"]\ndist = "uniform"\nlow = 0.001\nhigh = 0.01\nlwo = 1\n', "did you mean 'low'?"),
    ('[dispersions."plant.eta0_m"]\ndist = "uniform"\nlow = [0.0, 0.0, 0.0]\nhigh = 0.01\n', "an array of 2 numbers"),
    ('[dispersions."plant.substeps"]\ndist = "uniform"\nlow = 1\nhigh = 4\n', "is an integer, not a real number"),
    ('[dispersions."plant.disturbances.enabled"]\ndist = "choice"\nvalues = [true, 1]\n', "is not of plant.disturbances.enabled's type"),
    ('[dispersions."plant.base_pose0[3]"]\ndist = "uniform"\nlow = 0\nhigh = 1\n', "has 3 components (0..2)"),
    ('[dispersions."plant.modal_damping_ratio"]\ndist = "uniform"\nlow = "a"\nhigh = 1\n', "expected a finite number"),
    ('[dispersions."plant.modal_damping_ratio"]\ndist = "choice"\nvalues = [0.1, 0.2]\nweights = [1]\n', "weights: expected 2"),
    ('[set]\n"plant.modal_damping_ratio" = 0.1\n[dispersions."plant.modal_damping_ratio"]\ndist = "uniform"\nlow = 0.01\nhigh = 0.02\n', "also in [set]"),
    ('[dispersion."plant.modal_damping_ratio"]\ndist = "uniform"\n', "unknown table [dispersion]"),
    ('[campaign]\nduration_s = -1\n[dispersions."plant.modal_damping_ratio"]\ndist = "uniform"\nlow = 0.001\nhigh = 0.01\n', "duration_s must be"),
    ('[dispersions."plant.modal_damping_ratio"]\ndist = "normal"\nmean = 0.005\nsigma = 0.001\nlow = 0.001\n', "needs both low and high"),
    ('[requirements]\nx = { metric = "pos_err_mm" }\n[dispersions."plant.modal_damping_ratio"]\ndist = "uniform"\nlow = 0.001\nhigh = 0.01\n', "requirements.x: give min, max or both"),
    ("[campaign\n", "not valid TOML"),
    ('[campaign]\nduration = 2\n[dispersions."plant.modal_damping_ratio"]\ndist = "uniform"\nlow = 0.001\nhigh = 0.01\n', "did you mean 'duration_s'?"),
    ('[campaign]\npass_rate_min = 90\n[dispersions."plant.modal_damping_ratio"]\ndist = "uniform"\nlow = 0.001\nhigh = 0.01\n', "not a percentage"),
    ("", "nothing to disperse"),
]


@pytest.mark.parametrize("text,why", BAD_FILES)
def test_a_bad_dispersion_file_is_refused_naming_the_entry(tmp_path: Path, text: str, why: str) -> None:
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(FlexarmError) as e:
        parse_dispersions(f, {})
    assert why in str(e.value), str(e.value)
    assert e.value.exit_code == 2  # bad configuration, as the exit-code table says


def test_a_bad_dispersion_file_ends_the_front_door_with_exit_2(tmp_path: Path) -> None:
    f = tmp_path / "bad.toml"
    f.write_text(next(t for t, why in BAD_FILES if "'duration_s'?" in why))  # an unknown [campaign] key
    out = tmp_path / "mc"
    r = front_door("campaign", "run", "--runs", "2", "--dispersions", str(f), "--out", str(out), timeout=300)
    assert r.returncode == 2 and "did you mean 'duration_s'?" in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert not out.exists()


def test_a_criterion_without_requirements_is_refused(tmp_path: Path) -> None:
    f = tmp_path / "c.toml"
    f.write_text('[campaign]\npass_rate_min = 0.9\n[dispersions."plant.modal_damping_ratio"]\ndist = "uniform"\n'
                 'low = 0.001\nhigh = 0.01\n')
    r = front_door("campaign", "run", "--runs", "2", "--dispersions", str(f), "--out", str(tmp_path / "mc"),
                   timeout=300)
    assert r.returncode == 2 and "give [requirements]" in r.stderr, r.stderr


@pytest.mark.parametrize("text,why", [
    ('[dispersions."plant.modal_damping_ratio"]\ndist = "uniform"\nlow = 0.001\nhigh = 2.0\n',
     "reaches 2.0, which is refused"),
    ('[dispersions."plant.arm.payload_mass_kg"]\ndist = "normal"\nmean = 20.0\nsigma = 5.0\n',
     "an untruncated normal is checked at mean +- 6 sigma"),
])
def test_a_distribution_that_reaches_out_of_range_is_refused_before_any_run(tmp_path: Path, text: str,
                                                                            why: str) -> None:
    f = tmp_path / "range.toml"
    f.write_text(text)
    out = tmp_path / "mc"
    r = front_door("campaign", "run", "--runs", "2", "--dispersions", str(f), "--out", str(out), timeout=300)
    assert r.returncode == 2 and why in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert not out.exists()


# --- the verdict: exit codes of a campaign ------------------------------------------------------

def _wilson_low(k: int, n: int) -> float:
    """The lower root of (k/n - p)^2 = z^2 p (1 - p) / n: the Wilson bound, from its definition."""
    import numpy as np
    z2, ph = 1.959963984540054 ** 2, k / n
    roots = np.roots([1 + z2 / n, -(2 * ph + z2 / n), ph * ph])
    return float(min(roots.real))


def _judged_copy(reference: Path, to: Path, campaign_table: str, rows: Any = None) -> Path:
    """reference copied to `to`, its dispersion file's [campaign] table replaced (and its table's
    rows, if given): what `resume` judges, with nothing left to run."""
    import shutil

    import pyarrow as pa
    import pyarrow.parquet as pq
    shutil.copytree(reference, to)
    spec = json.loads((to / "campaign.json").read_text())
    text = spec["dispersions_toml"]
    head, sep, rest = text.partition("[campaign]\n")
    rest = rest[rest.index("\n[") + 1:] if "\n[" in rest else ""
    spec["dispersions_toml"] = head + campaign_table + rest if sep else campaign_table + text
    (to / "campaign.json").write_text(json.dumps(spec))
    if rows is not None:
        parts = sorted((to / "results.parquet").glob("part-*.parquet"))
        t = pq.read_table(parts[0])
        pq.write_table(pa.Table.from_pylist(rows(t.to_pylist()), schema=t.schema), parts[0])
    return to


def test_the_pass_rate_criterion_decides_exit_0_or_8(reference: Path, tmp_path: Path) -> None:
    rows = table(reference)
    k = sum(bool(r["passed"]) for r in rows)
    lo = _wilson_low(k, len(rows))
    assert 0.05 < lo < 0.95, (k, lo)  # both sides of the bound can be asked for
    for margin, code, words in ((-0.01, 0, "met"), (0.01, 8, "FAILED")):
        d = _judged_copy(reference, tmp_path / f"m{code}", f"[campaign]\npass_rate_min = {lo + margin:.6f}\n")
        r = front_door("campaign", "resume", str(d))
        assert r.returncode == code, r.stdout + r.stderr[-2000:]
        last = r.stdout.splitlines()
        assert f"the lower end of the 95 % Wilson interval is {100 * lo:.1f} %: {words}" in last[-2], last
        assert last[-1] == ("verdict: OK: every run ran, the criterion is met (exit 0)" if code == 0 else
                            "verdict: FAIL: the pass-rate criterion failed (exit 8)"), last
        status = json.loads((d / "status.json").read_text())
        assert status["exit_code"] == code and status["reason"] == last[-1], status


def test_runs_that_failed_to_run_end_the_campaign_with_exit_10(reference: Path, tmp_path: Path) -> None:
    def lose_two(rs: list[dict[str, Any]]) -> list[dict[str, Any]]:
        for r in rs[:2]:
            r["status"] = "lost: KilledWorker: a worker died on every try"
        return rs
    d = _judged_copy(reference, tmp_path / "lost", "[campaign]\npass_rate_min = 0.01\n", rows=lose_two)
    r = front_door("campaign", "resume", str(d))
    assert r.returncode == 10, r.stdout + r.stderr[-2000:]
    assert r.stdout.splitlines()[-1] == f"verdict: RUNS LOST: 2 of {RUNS} runs failed to run (exit 10)", r.stdout
    assert json.loads((d / "status.json").read_text())["exit_code"] == 10


# --- the same table on any cluster ------------------------------------------------------------

def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port


def test_a_real_dask_scheduler_with_two_workers_gives_the_same_table(reference: Path, tmp_path: Path) -> None:
    port = _free_port()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}  # the venv's flexarm.pth is enough
    procs = [subprocess.Popen([str(VENV_BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        time.sleep(2.0)
        for _ in range(2):
            procs.append(subprocess.Popen([str(VENV_BIN / "dask"), "worker", f"tcp://127.0.0.1:{port}", "--nthreads",
                                           "1", "--no-dashboard"], env=env, stdout=subprocess.DEVNULL,
                                          stderr=subprocess.DEVNULL))
        time.sleep(3.0)
        out = tmp_path / "remote"
        r = campaign(out, "--scheduler", f"tcp://127.0.0.1:{port}")
        assert "on 2 Dask worker(s)" in r.stderr, r.stderr
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            p.wait(timeout=30)
    assert table(out) == table(reference)


def documented_cluster_commands() -> list[str]:
    """The shell lines of docs/campaigns.md's "More than one machine" recipe, as written."""
    text = (REPO / "docs" / "campaigns.md").read_text()
    section = text[text.index("## More than one machine"):]
    block = section[section.index("```sh\n") + 6:]
    block = block[:block.index("```")]
    return [line for line in block.splitlines() if line.strip() and not line.lstrip().startswith("#")]


def test_the_documented_cluster_procedure_works_as_written(tmp_path: Path) -> None:
    """The three lines of the docs, run as written in a private network namespace (so 0.0.0.0 and
    port 8786 are the namespace's loopback alone), SCHEDULER standing for the scheduler's host, from a
    directory that shows the checkout's entries (so the campaign's mc/ lands in tmp_path)."""
    scheduler, worker, client = documented_cluster_commands()
    assert scheduler.startswith(".venv/bin/dask scheduler") and worker.startswith(".venv/bin/dask worker"), \
        (scheduler, worker)
    assert client.startswith("tools/flexarm campaign run --scheduler tcp://SCHEDULER:8786"), client
    for entry in (".venv", "tools", "config", "build", "firmware", "plant_sil", "lcm_types", "CMakeLists.txt",
                  "VERSION", "requirements.txt"):
        (tmp_path / entry).symlink_to(REPO / entry)
    # The placeholder SCHEDULER is the scheduler's host: here, the namespace's loopback.
    line = {k: c.replace("SCHEDULER", "127.0.0.1") for k, c in (("s", scheduler), ("w", worker), ("c", client))}
    script = f"""set -u
ip link set lo up
{line['s']} > scheduler.log 2>&1 &
for i in $(seq 100); do (exec 3<>/dev/tcp/127.0.0.1/8786) 2>/dev/null && break; sleep 0.1; done
{line['w']} > worker.log 2>&1 &
sleep 4
{line['c']}
rc=$?
kill %1 %2; wait
exit $rc
"""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    r = subprocess.run(["unshare", "-n", "bash", "-c", script], cwd=tmp_path, capture_output=True, text=True,
                       timeout=900, env=env)
    logs = "".join((tmp_path / f).read_text()[-1500:] for f in ("scheduler.log", "worker.log") if (tmp_path / f).exists())
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:] + logs
    assert not own_tracebacks(r.stderr), r.stderr[-3000:]
    assert r.stdout.splitlines()[-1].startswith("verdict: OK: every run ran"), r.stdout
    runs = int(client.split("--runs")[1].split()[0])
    rows = table(tmp_path / "mc")
    assert len(rows) == runs and all(x["status"] == "ok" for x in rows)


def _scheduler_without_flexarm(port: int) -> subprocess.Popen[bytes]:
    """A scheduler whose Python cannot import flexarm (the checkout's tools/ taken off its path):
    what a scheduler started from another environment is to the campaign."""
    code = ("import sys; sys.path[:] = [p for p in sys.path if not p.endswith('/tools')]; "
            f"sys.argv = ['dask-scheduler', '--host', '127.0.0.1', '--port', '{port}', '--no-dashboard']; "
            "from distributed.cli.dask_scheduler import main; main()")
    return subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def _worker(port: int, env: dict[str, str]) -> subprocess.Popen[bytes]:
    return subprocess.Popen([str(VENV_BIN / "dask"), "worker", f"tcp://127.0.0.1:{port}", "--nthreads", "1",
                             "--no-dashboard"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


@pytest.mark.parametrize("broken", ["scheduler", "worker"])
def test_a_cluster_that_cannot_run_the_campaign_is_refused_before_any_run(tmp_path: Path, broken: str) -> None:
    """A scheduler that cannot import flexarm (the task graph names its functions: every run would be
    lost), or a worker of another commit (a checkout one commit behind): exit 2, nothing written."""
    port = _free_port()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    if broken == "scheduler":
        procs = [_scheduler_without_flexarm(port)]
        why = "the scheduler (host"
        what = "cannot import flexarm (ModuleNotFoundError"
    else:
        old = tmp_path / "old-checkout"
        subprocess.run(["git", "clone", "-q", "--shared", str(REPO), str(old)], check=True)
        subprocess.run(["git", "-C", str(old), "checkout", "-q", "HEAD~1"], check=True)
        env = {**env, "PYTHONPATH": str(old / "tools")}  # before the venv's flexarm.pth: the old flexarm
        procs = [subprocess.Popen([str(VENV_BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                                   "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
        why = "worker tcp://127.0.0.1:"
        what = f"in {old}, the client's is"
    try:
        time.sleep(2.0)
        procs.append(_worker(port, env))
        time.sleep(4.0)
        out = tmp_path / "mc"
        r = front_door("campaign", "run", "--runs", "4", "--dispersions", str(PAPER_MC), "--duration", DURATION,
                       "--out", str(out), "--scheduler", f"tcp://127.0.0.1:{port}")
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            p.wait(timeout=30)
    assert r.returncode == 2, r.stderr[-3000:]
    assert "the Dask cluster cannot run this campaign (nothing was run)" in r.stderr, r.stderr
    assert why in r.stderr and what in r.stderr, r.stderr
    assert ".venv/bin/dask worker tcp://SCHEDULER:8786" in r.stderr  # how to start them
    assert not out.exists() and not own_tracebacks(r.stderr)


# --- interrupted, resumed, a worker lost ------------------------------------------------------

def _start(out: Path, *extra: str) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, str(FRONT_DOOR), "campaign", "run", "--runs", str(RUNS), "--dispersions",
                             str(PAPER_MC), "--duration", LONG_DURATION, "--seed", "7", "--out", str(out), "--workers", "2",
                             "--batch", "2", *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)


def _wait_for_parts(out: Path, n: int, timeout: float = 300) -> None:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if len(list((out / "results.parquet").glob("part-*.parquet"))) >= n:
            return
        time.sleep(0.02)
    raise AssertionError(f"no {n} parts in {timeout} s")


@pytest.mark.parametrize("how", ["SIGINT", "SIGKILL"])
def test_an_interrupted_campaign_resumes_to_the_uninterrupted_table(long_reference: Path, tmp_path: Path,
                                                                    how: str) -> None:
    out = tmp_path / "mc"
    p = _start(out)
    _wait_for_parts(out, 2)
    if how == "SIGINT":
        os.killpg(p.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the client and its cluster's processes
        _, err = p.communicate(timeout=120)
        assert p.returncode == 6, err[-2000:]
        # flexarm's one line, not a KeyboardInterrupt traceback of Dask's workers or nannies
        assert "flexarm: interrupted" in err and "Traceback" not in err and "KeyboardInterrupt" not in err, err
    else:
        os.killpg(p.pid, signal.SIGKILL)  # the client and its LocalCluster's processes
        p.communicate(timeout=60)
    done = len(table(out))
    assert 0 < done < RUNS, done
    r = front_door("campaign", "resume", str(out), "--workers", "2")
    assert r.returncode == 0, r.stderr[-3000:]
    assert table(out) == table(long_reference)


def test_a_killed_worker_loses_no_run(long_reference: Path, tmp_path: Path) -> None:
    import psutil
    out = tmp_path / "mc"
    p = _start(out)
    _wait_for_parts(out, 1)
    client = psutil.Process(p.pid)
    workers = [c for c in client.children(recursive=True) if "dask" in " ".join(c.cmdline()) or
               "multiprocessing" in " ".join(c.cmdline())]
    assert workers, [c.cmdline() for c in client.children(recursive=True)]
    workers[-1].kill()
    _, err = p.communicate(timeout=600)
    assert p.returncode == 0, err[-3000:]
    assert "flexarm: campaign: worker" in err and "was lost" in err, err[-3000:]  # one line, no traceback
    assert not own_tracebacks(err), err[-3000:]
    assert table(out) == table(long_reference)


def test_a_run_that_fails_is_a_row_with_its_reason_not_the_end_of_the_campaign(tmp_path: Path) -> None:
    f = tmp_path / "combined.toml"
    # Each end is valid alone (the check before the campaign passes), but a stiff contact with one
    # RK4 step per tick is refused by the plant: those runs fail, as rows, and the others run.
    f.write_text('[dispersions."plant.gripper.contact_stiffness_N_m"]\ndist = "choice"\nvalues = [1.0e4, 2.5e5]\n'
                 '[dispersions."plant.substeps"]\ndist = "choice"\nvalues = [2, 1]\n')
    out = tmp_path / "mc"
    r = front_door("campaign", "run", "--runs", "8", "--dispersions", str(f), "--duration", DURATION, "--out",
                   str(out), "--workers", "2", "--seed", "7")
    assert r.returncode == 10, r.stderr[-3000:]  # RUNS_LOST: the campaign ran, some of its runs did not
    rows = table(out)
    assert len(rows) == 8
    bad = [x for x in rows if x["status"] != "ok"]
    combined = [x["index"] for x in rows if x["plant.substeps"] == 1 and x["plant.gripper.contact_stiffness_N_m"] > 1e5]
    assert combined and [x["index"] for x in bad] == combined, rows
    assert all("RK4 step" in x["status"] and x["tracking.pos_rms_mm"] is None for x in bad), [x["status"] for x in bad]
    assert all((out / "runs" / f"{x['index']:06d}").is_dir() for x in bad)  # failing runs keep what they left
    assert r.stdout.splitlines()[-1] == f"verdict: RUNS LOST: {len(bad)} of 8 runs failed to run (exit 10)", r.stdout


def test_a_campaign_whose_every_run_fails_is_not_a_cluster_fault(tmp_path: Path) -> None:
    """The cluster check runs the base configuration undispersed: a draw that fails is the
    campaign's result (exit 10, rows with their reasons), never "the cluster cannot run it" (2)."""
    f = tmp_path / "all-fail.toml"
    f.write_text('[dispersions."plant.gripper.contact_stiffness_N_m"]\ndist = "choice"\nvalues = [2.5e5]\n'
                 '[dispersions."plant.substeps"]\ndist = "choice"\nvalues = [1]\n')
    out = tmp_path / "mc"
    r = front_door("campaign", "run", "--runs", "2", "--dispersions", str(f), "--duration", DURATION, "--out",
                   str(out), "--workers", "1")
    assert r.returncode == 10, r.stderr[-3000:]
    assert r.stdout.splitlines()[-1] == "verdict: RUNS LOST: 2 of 2 runs failed to run (exit 10)", r.stdout
    assert all("RK4 step" in x["status"] for x in table(out))


# --- rerun ------------------------------------------------------------------------------------

@pytest.mark.parametrize("transport", ["inproc", "lcm"])
def test_rerun_reproduces_a_run_bit_for_bit(reference: Path, tmp_path: Path, transport: str) -> None:
    index = 13
    out = tmp_path / f"rerun-{transport}"
    r = front_door("campaign", "rerun", str(reference), str(index), "--transport", transport, "--out", str(out))
    assert r.returncode == 0, r.stdout + r.stderr[-3000:]
    m = json.loads((out / "metrics.json").read_text())
    assert m["log_digest"] == table(reference)[index]["log_digest"]
    assert f"identical to the campaign's run {index}" in r.stdout


def test_a_campaign_over_lcm_runs_the_full_sil_per_run_with_the_in_process_digests(reference: Path,
                                                                                   tmp_path: Path) -> None:
    out = tmp_path / "lcm"
    r = front_door("campaign", "run", "--runs", "2", "--dispersions", str(PAPER_MC), "--duration", DURATION,
                   "--seed", "7", "--out", str(out), "--workers", "2", "--transport", "lcm")
    assert r.returncode == 0, r.stderr[-3000:]
    rows = table(out)
    assert [x["status"] for x in rows] == ["ok", "ok"]
    assert [x["log_digest"] for x in rows] == [x["log_digest"] for x in table(reference)[:2]]
    assert all(x["timing.deadline_misses"] == 0 for x in rows)  # the SIL's own figures are there too
