"""The in-process runs of the Python module flexarm_native (plant_sil/native_module.cpp,
tools/flexarm_py/runs/native_sim.py) against `tools/flexarm sim` (the program flexarm_sim and its log):
the same metrics.json but for the wall-clock figure, the same log_digest, the same encoded
messages byte for byte, the same channels decoded bit for bit; refusals with flexarm_sim's
message; the GIL released while a run computes; the overhead of a run, printed (README,
"Performance"). Skipped where the module cannot be built (no pybind11 headers).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import pytest

from support.paths import BUILD_DIR, REPO

from flexarm_py.logs import lcmlog  # noqa: E402
from flexarm_py.errors import FlexarmError  # noqa: E402
from flexarm_py.runs.native_sim import native_module, run_log, run_native, simulate_metrics  # noqa: E402
from flexarm_py.runs.config import resolve  # noqa: E402

PAPER_DIGEST_10S = "6123cfcbda870d5d"  # README, docs/verification.md
WALL_CLOCK_KEYS = ("realtime_factor",)
# name -> (--set overrides, controller, switching, avsc)
CASES: dict[str, tuple[list[str], str | None, str | None, str | None]] = {
    "paper": ([], None, None, None),
    "ei100": (["controller.arm.link3_EI_Nm2=100.0"], None, None, None),  # another design: a gain table
    "smc-sat": ([], "smc", "sat", None),
    "avsc-off": ([], None, None, "off"),
}
DURATION = 3.0


@pytest.fixture(scope="module")
def native() -> ModuleType:
    try:
        return native_module(BUILD_DIR)
    except ImportError as e:
        if Path("/usr/include/pybind11/pybind11.h").exists():
            raise  # pybind11 is there: the release tree must have built it
        pytest.skip(str(e))


def front_door_sim(out: Path, *args: str) -> dict[str, Any]:
    r = subprocess.run([sys.executable, str(REPO / "tools" / "flexarm"), "sim", "--out", str(out), *args],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    metrics: dict[str, Any] = json.loads((out / "metrics.json").read_text())
    return metrics


def sim_args(duration: float, sets: list[str], controller: str | None, switching: str | None,
             avsc: str | None) -> list[str]:
    args = ["--duration", repr(duration)] + [a for s in sets for a in ("--set", s)]
    for flag, value in (("--controller", controller), ("--switching", switching), ("--avsc", avsc)):
        args += [flag, value] if value else []
    return args


def without_wall_clock(m: dict[str, Any], merged: bool) -> dict[str, Any]:
    m = {k: v for k, v in m.items() if k not in WALL_CLOCK_KEYS}
    if merged:  # flexarm_sim read the run directory's config.toml: a path of that directory
        m["configuration"] = {k: v for k, v in m["configuration"].items() if k != "config"}
    return m


@pytest.mark.parametrize("case", list(CASES))
def test_native_run_equals_flexarm_sim(native: ModuleType, tmp_path: Path, case: str) -> None:
    sets, controller, switching, avsc = CASES[case]
    sim = front_door_sim(tmp_path / "sim", *sim_args(DURATION, sets, controller, switching, avsc))
    rc = resolve(BUILD_DIR, None, sets=sets)
    metrics, log = simulate_metrics(rc, DURATION, controller, switching, avsc, build=BUILD_DIR)
    assert metrics["realtime_factor"] > 1.0
    assert without_wall_clock(metrics, rc.merged) == without_wall_clock(sim, rc.merged)
    assert metrics["log_digest"] == sim["log_digest"] == log.digest
    if case == "ei100":
        assert metrics["configuration"]["avsc_gain"] == "gain table avsc_gain.json"
    ref = lcmlog.read_log(tmp_path / "sim" / "sim.lcmlog", BUILD_DIR)
    assert log.digest == ref.digest and log.counts == ref.counts and log.run_info == ref.run_info
    assert list(log.channels) == list(ref.channels)
    for ch, table in ref.channels.items():
        assert list(log.channels[ch]) == list(table), ch
        for k, want in table.items():
            got = log.channels[ch][k]
            assert got.dtype == want.dtype and got.shape == want.shape and np.array_equal(got, want), (ch, k)


def test_the_payloads_are_the_bytes_flexarm_sim_logs(native: ModuleType, tmp_path: Path) -> None:
    front_door_sim(tmp_path / "sim", "--duration", "1.0")
    result = run_native(BUILD_DIR, resolve(BUILD_DIR, None), 1.0)
    logged: dict[str, list[bytes]] = {}
    for ev in lcmlog.events(tmp_path / "sim" / "sim.lcmlog"):
        logged.setdefault(ev.channel, []).append(ev.data)
    assert result["exit_code"] == 0 and result["status"] == "completed" and result["ticks"] == 1000
    assert result["run_info"] == logged.pop(lcmlog.RUN_INFO)[0]
    assert result["channels"][lcmlog.MODE] == b"" and lcmlog.MODE not in logged  # a nominal run: no mode change
    assert {ch for ch, b in result["channels"].items() if b} == set(logged)
    for ch, payloads in logged.items():
        assert result["channels"][ch] == b"".join(payloads), ch


SENSOR_FAULT = """[[faults.sensor]]
channel = "joint_rate[1]"
kind = "nan"
start_s = 0.5
duration_s = 0.1
"""


def test_in_process_a_sensor_fault_goes_through_the_flight_cycle_as_in_the_firmware(
        native: ModuleType, tmp_path: Path) -> None:
    """The in-process hosts run the whole flight cycle: a NaN joint rate for 0.1 s is held for
    hold_ticks, then safe, then a ramped recovery, with the mode events in the log; flexarm_sim and
    flexarm_native agree byte for byte, and their metrics.json `modes` are equal."""
    config = tmp_path / "fault.toml"
    config.write_text(SENSOR_FAULT)
    m = front_door_sim(tmp_path / "sim", "--duration", "1.5", "--config", str(config))
    fw = m["modes"]["firmware"]
    assert fw["hold_ticks"] == 10 and fw["safe_ticks"] == 90 and fw["safe_entries"] == 1, fw  # [safety] defaults
    assert fw["recoveries"] == 1 and fw["recovering_ticks"] == 9 and fw["invalid_samples"] == 100, fw
    assert m["modes"]["events"] == 4, m["modes"]  # hold, safe, recovering, normal
    logged: dict[str, list[bytes]] = {}
    for ev in lcmlog.events(tmp_path / "sim" / "sim.lcmlog"):
        logged.setdefault(ev.channel, []).append(ev.data)
    result = run_native(BUILD_DIR, resolve(BUILD_DIR, config), 1.5)
    for ch in (lcmlog.MODE, lcmlog.COMMAND, lcmlog.TELEMETRY):
        assert result["channels"][ch] == b"".join(logged[ch]), ch
    native_metrics, _ = simulate_metrics(resolve(BUILD_DIR, config), 1.5, build=BUILD_DIR)
    assert native_metrics["modes"] == m["modes"]
    assert native_metrics["log_digest"] == m["log_digest"]


def test_the_paper_run_has_the_paper_digest(native: ModuleType) -> None:
    metrics, _ = simulate_metrics(resolve(BUILD_DIR, None), 10.0, build=BUILD_DIR)
    assert metrics["log_digest"].startswith(PAPER_DIGEST_10S)


def test_a_bad_configuration_is_refused_with_flexarm_sim_s_message(native: ModuleType, tmp_path: Path) -> None:
    rc = resolve(BUILD_DIR, None, sets=["plant.modal_dampin_ratio=0.004"])
    with pytest.raises(FlexarmError) as e:
        simulate_metrics(rc, 1.0, build=BUILD_DIR)
    assert e.value.exit_code == 2
    assert "plant.modal_dampin_ratio" in str(e.value) and "did you mean 'modal_damping_ratio'" in str(e.value)
    cfg = tmp_path / "typo.toml"
    cfg.write_text("[plant]\nmodal_dampin_ratio = 0.004\n")
    r = subprocess.run([str(BUILD_DIR / "plant_sil" / "flexarm_sim"), "--config", str(cfg), "--check-config"],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 2
    with pytest.raises(native.ConfigurationError) as direct:
        native.simulate(cfg.read_text(), None, 1.0, config_name=str(cfg))
    assert r.stderr == f"flexarm sim: error: {direct.value}\n"
    for kwargs in ({"controller": "pid"}, {"switching": "tanh"}, {"avsc": "maybe"}):
        with pytest.raises(ValueError, match=next(iter(kwargs.values()))):
            native.simulate("", None, 1.0, **kwargs)
    with pytest.raises(ValueError, match="--duration"):
        native.simulate("", None, -1.0)
    with pytest.raises(ValueError, match="gain table"):  # another design's table is refused, as with --gain
        native.simulate("[controller.arm]\nlink3_EI_Nm2 = 100.0\n", json.dumps({"design_hash": "0" * 16}), 1.0)


def test_a_missing_module_says_how_to_build_it(tmp_path: Path) -> None:
    code = ("import sys; from pathlib import Path; from flexarm_py.runs.native_sim import native_module\n"
            "try:\n    native_module(Path(sys.argv[1]))\nexcept ImportError as e:\n    print(e)")
    r = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True, timeout=60,
                       cwd=REPO / "tools")
    assert "flexarm_native is not built" in r.stdout and "pybind11-dev" in r.stdout, r.stdout + r.stderr


def test_overhead_of_a_10s_run(native: ModuleType, tmp_path: Path) -> None:
    """Printed, not asserted: the README's "Performance" ratio, overhead / compute of the 10 s
    paper run. Compute: the loop's wall time (flexarm_sim's sim_info.json wall_s, the module's
    wall_s); overhead: the rest, in process (configuration, the bytes to Python, decode, digest,
    metrics) or through flexarm_sim (check, process, log file, read_log, metrics). Best of 5."""
    from flexarm_py.runs.sim import sim_metrics, simulate

    rc = resolve(BUILD_DIR, None)
    run_native(BUILD_DIR, rc, 10.0)  # warm: imports, the module, the provenance
    native_runs = []
    for _ in range(5):
        t0 = time.perf_counter()
        result = run_native(BUILD_DIR, rc, 10.0)
        t1 = time.perf_counter()
        log = run_log(BUILD_DIR, result)
        t2 = time.perf_counter()
        sim_metrics(log, rc, None, 10.0, "unknown", 10.0 / result["wall_s"], json.loads(result["safety"]))
        t3 = time.perf_counter()
        native_runs.append((t3 - t0, result["wall_s"], t1 - t0 - result["wall_s"], t2 - t1, t3 - t2))
    total, loop, call, decode, metrics = min(native_runs)
    print(f"\nnative 10 s run: loop {loop * 1e3:.1f} ms; overhead {(total - loop) * 1e3:.1f} ms (call "
          f"{call * 1e3:.1f}, decode + digest {decode * 1e3:.1f}, metrics {metrics * 1e3:.1f}): "
          f"overhead / compute {(total - loop) / loop:.3f}")
    sub_runs = []
    for i in range(5):
        out = tmp_path / f"sim{i}"
        t0 = time.perf_counter()
        simulate(BUILD_DIR, out, None, None, None, 10.0, None, quiet=True, run_config=rc)
        sub_runs.append((time.perf_counter() - t0, json.loads((out / "sim_info.json").read_text())["wall_s"]))
    total, loop = min(sub_runs)
    print(f"flexarm_sim 10 s run: loop {loop * 1e3:.1f} ms; overhead {(total - loop) * 1e3:.1f} ms: "
          f"overhead / compute {(total - loop) / loop:.2f}")


def test_runs_in_two_threads_overlap(native: ModuleType) -> None:
    """The GIL is released while a run computes: the main thread keeps computing beside a run in
    another thread, and two runs in two threads take clearly less than two runs one after the
    other (best of 5 each, alternated; asserted when 2 cores are idle enough: the machine is shared)."""
    from flexarm_py.runs.config import config_text

    text = config_text(resolve(BUILD_DIR, None))
    codes: list[int] = []

    def one() -> None:
        codes.append(native.simulate(text, None, 10.0)["exit_code"])

    def in_threads(n: int) -> list[threading.Thread]:
        threads = [threading.Thread(target=one) for _ in range(n)]
        for t in threads:
            t.start()
        return threads

    one()
    t0, cpu0 = time.perf_counter(), time.thread_time()
    (beside,) = in_threads(1)
    while beside.is_alive():  # Python bytecode of this thread, which needs the GIL
        sum(range(1000))
    wall, cpu = time.perf_counter() - t0, time.thread_time() - cpu0
    assert cpu > 0.1 * wall, f"the main thread ran {cpu:.3f} s of a {wall:.3f} s run beside it: the GIL is held"
    sequential, threaded = [], []
    for _ in range(5):
        t0 = time.perf_counter()
        one()
        one()
        sequential.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        for t in in_threads(2):
            t.join()
        threaded.append(time.perf_counter() - t0)
    assert codes == [0] * 22
    single, both = min(sequential) / 2, min(threaded)
    print(f"\nbeside a run the main thread computed {cpu / wall:.0%} of the time; one 10 s run {single * 1e3:.0f} ms, "
          f"two in two threads {both * 1e3:.0f} ms: {both / single:.2f}x one run (speed-up {2 * single / both:.2f}x)")
    if (os.cpu_count() or 1) >= 2 and os.getloadavg()[0] < (os.cpu_count() or 1) - 1.5:
        assert both < 1.8 * single
