"""`flexarm bench`: the Google Benchmark suite and callgrind instruction counts."""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import re
import subprocess
from pathlib import Path
from typing import Any

COST_STEPS = 2000  # steps counted under callgrind (counts are per step)


def register(subparsers: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    p = subparsers.add_parser(
        "bench", help="run the benchmarks (timing and callgrind instruction counts)",
        description="Runs the Google Benchmark suite (controller step, plant tick, in-process closed-loop "
                    "tick) with repetitions and counts instructions per controller step and per plant tick "
                    "with callgrind (repeatable, unlike seconds). Prints a table; --out writes JSON.")
    p.add_argument("--out", type=Path, help="JSON file to write (keys controller_step_us_median, ...)")
    p.add_argument("--repetitions", type=int, default=5, help="benchmark repetitions (default 5)")
    p.add_argument("--no-callgrind", action="store_true", help="skip the instruction counts")
    p.add_argument("--no-sil", action="store_true",
                   help="skip the lockstep SIL runs (LCM and CAN: round trip, real-time factor, bus load) and "
                        "the LCM ping-pong they are compared with")
    p.add_argument("--sil-runs", type=int, default=3, help="10 s lockstep SIL runs per transport to take the median of (3)")
    p.add_argument("--readme", action="store_true",
                   help="rewrite the README's performance table (between the bench markers) from this run")
    p.set_defaults(func=run, needs_venv=True)


def instructions_per_step(cost_bin: Path, what: str) -> float:
    out = subprocess.run(["valgrind", "--tool=callgrind", "--instr-atstart=no", "--callgrind-out-file=/dev/null",
                          str(cost_bin), what, str(COST_STEPS)], capture_output=True, text=True)
    m = re.search(r"Collected : (\d+)", out.stderr)
    if out.returncode != 0 or not m:
        from ..errors import ConfigError, FlexarmError
        raise FlexarmError(f"callgrind run of {cost_bin.name} {what} failed:\n{out.stderr[-2000:]}")
    return int(m.group(1)) / COST_STEPS


def machine() -> dict[str, Any]:
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "kernel": platform.release(), "python": platform.python_version()}


def google_benchmark(build: Path, repetitions: int) -> dict[str, Any]:
    """The suite's JSON report, aggregates only."""
    from ..errors import ConfigError, FlexarmError
    from ..proc import log

    bench = build / "tests" / "bench" / "flexarm_bench"
    log(f"running {bench.name} ({repetitions} repetitions)")
    proc = subprocess.run([str(bench), "--benchmark_format=json", f"--benchmark_repetitions={repetitions}",
                           "--benchmark_report_aggregates_only=true"], capture_output=True, text=True)
    if proc.returncode != 0:
        raise FlexarmError(f"{bench.name} failed:\n{proc.stderr[-2000:]}")
    data: dict[str, Any] = json.loads(proc.stdout)
    return data


def timing_result(data: dict[str, Any]) -> dict[str, Any]:
    """The median CPU times in us (None where a benchmark is missing)."""
    medians: dict[str, float] = {}
    for b in data["benchmarks"]:
        if b.get("aggregate_name") == "median":
            scale = {"ns": 1e-3, "us": 1.0, "ms": 1e3}[b["time_unit"]]
            medians[b["run_name"]] = b["cpu_time"] * scale
    return {
        "controller_step_us_median": medians.get("BM_ControllerStep"),
        "plant_tick_us_median": medians.get("BM_PlantTick"),
        "inproc_tick_us_median": medians.get("BM_InProcessTick"),
        "inproc_rtf": 1000.0 / medians["BM_InProcessTick"] if "BM_InProcessTick" in medians else None,
        "flight_cycle_us_median": medians.get("BM_FlightCycle"),
        "plant_fmu_dostep_us_median": medians.get("BM_PlantFmuDoStep"),
        "controller_fmu_dostep_us_median": medians.get("BM_ControllerFmuDoStep"),
    }


def fmu_cosim(build: Path, duration_s: float = 10.0) -> dict[str, Any]:
    """The FMPy-stepped co-simulation of the paper's FMUs (flexarm_py/fmu/master.py): its real-time
    factor, the Python master's overhead included."""
    import tempfile

    from ..fmu.master import cosimulate
    from ..fmu.package import build_fmus, fmu_path
    from ..proc import log
    from ..runs.config import resolve

    log(f"co-simulating the FMUs for {duration_s:g} s (FMPy's FMU3Slave / FMU2Slave)")
    out: dict[str, Any] = {}
    with tempfile.TemporaryDirectory(prefix="flexarm-bench-fmu-") as tmp:
        build_fmus(build, resolve(build, None), Path(tmp), "bench", "")
        for v in (3, 2):
            r = cosimulate(fmu_path(Path(tmp), v, "plant"), fmu_path(Path(tmp), v, "controller"), v, duration_s,
                           Path(tmp) / f"co{v}")
            out[f"fmu{v}_cosim_rtf"] = duration_s / r["wall_s"]
    return out


def add_instruction_counts(build: Path, result: dict[str, Any]) -> None:
    from ..proc import log

    cost = build / "tests" / "bench" / "flexarm_cost"
    log("counting instructions with callgrind")
    result["controller_step_instructions"] = instructions_per_step(cost, "controller")
    result["plant_tick_instructions"] = instructions_per_step(cost, "plant")


PINGPONG_ROUND_TRIPS = 10000


def lcm_pingpong(build: Path, round_trips: int = PINGPONG_ROUND_TRIPS) -> dict[str, Any]:
    """The ceiling of a lockstep pair over LCM: tests/bench/lcm_pingpong.cpp's two processes, pinned
    as `flexarm run` pins plant (CPU 0) and firmware (CPU 1) on 2 or more CPUs, with the SIL's
    liblcm, URL and message sizes, in a private network namespace. Its JSON line."""
    from ..errors import FlexarmError
    from ..supervisor.network import LCM_URL
    from ..runs.sil import netns_prefix

    exe = build / "tests" / "bench" / "flexarm_lcm_pingpong"
    pin = (os.cpu_count() or 1) >= 2
    pong = f"{exe} pong --url '{LCM_URL}'" + (" --cpu 0" if pin else "")
    ping = f"{exe} ping --url '{LCM_URL}' --count {round_trips}" + (" --cpu 1" if pin else "")
    script = ("ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo && "
              f"({pong} & {ping}; s=$?; wait; exit $s)")
    r = subprocess.run([*netns_prefix(None), "sh", "-c", script], capture_output=True, text=True, timeout=300)
    if r.returncode != 0 or not r.stdout.strip():
        raise FlexarmError(f"the LCM ping-pong failed (exit {r.returncode}):\n{r.stderr[-2000:]}")
    result: dict[str, Any] = json.loads(r.stdout.strip().splitlines()[-1])
    return result


def add_sil_medians(build: Path, transport: str, runs: int, result: dict[str, Any]) -> None:
    """Medians over `runs` 10 s lockstep SIL runs over one transport (CAN: the bus load too)."""
    import statistics
    import tempfile

    from ..runs.sil import sil_run
    from ..proc import log

    rtf, p50, p99, load_max, load_mean, ceiling, ratio = [], [], [], [], [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(runs):
            if transport == "lcm":  # the ceiling in the same minute as the run it is compared with
                log(f"LCM ping-pong between two pinned processes (the lockstep ceiling), run {i + 1}/{runs}")
                ceiling.append(float(lcm_pingpong(build)["rate_hz"]))
            m = sil_run(build, Path(tmp) / f"r{i}", controller=None, switching=None, avsc=None,
                        clock="lockstep", duration=10.0, config=None, netns=None, peer_timeout=None,
                        quiet=True, transport=transport)
            tp = m["transport"]
            rtf.append(m["realtime_factor"])
            if ceiling:  # lockstep ticks per second (a 1 kHz run) over round trips per second
                ratio.append(m["realtime_factor"] * 1000.0 / ceiling[-1])
            p50.append(tp["rtt_us_p50"])
            p99.append(tp["rtt_us_p99"])
            if transport == "can":
                load_max.append(tp["bus_load_max_pct"])
                load_mean.append(tp["bus_load_mean_pct"])
    result[f"{transport}_lockstep_rtf"] = statistics.median(rtf)
    result[f"{transport}_rtt_us_p50"] = statistics.median(p50)
    result[f"{transport}_rtt_us_p99"] = statistics.median(p99)
    if ceiling:
        result["lcm_pingpong_rate_hz"] = statistics.median(ceiling)
        result["lcm_lockstep_ceiling_ratio"] = statistics.median(ratio)
    if load_max:
        result["can_bus_load_max_pct"] = max(load_max)
        result["can_bus_load_mean_pct"] = statistics.median(load_mean)


def print_table(result: dict[str, Any]) -> None:
    rows = [("controller step", "controller_step_us_median", "controller_step_instructions", "<= 3 us"),
            ("plant tick (2 RK4 substeps)", "plant_tick_us_median", "plant_tick_instructions", "<= 6 us"),
            ("in-process closed-loop tick", "inproc_tick_us_median", None, "<= 10 us")]
    print(f"{'benchmark':<30} {'median [us]':>12} {'instructions':>13}  target")
    for label, key, ikey, target in rows:
        instr = f"{result[ikey]:13.0f}" if ikey and ikey in result else f"{'':>13}"
        print(f"{label:<30} {result[key]:12.2f} {instr}  {target}")
    print(f"in-process real-time factor: {result['inproc_rtf']:.0f}x (target >= 100x)")
    if result.get("plant_fmu_dostep_us_median") is not None:
        print(f"plant FMU doStep (FMI 3.0): {result['plant_fmu_dostep_us_median']:.2f} us = "
              f"{result['plant_fmu_dostep_us_median'] / result['plant_tick_us_median']:.2f}x the plant tick (<= 1.2x); "
              f"controller FMU doStep: {result['controller_fmu_dostep_us_median']:.2f} us = "
              f"{result['controller_fmu_dostep_us_median'] / result['flight_cycle_us_median']:.2f}x the flight cycle "
              f"(<= 1.2x); FMPy co-simulation {result['fmu3_cosim_rtf']:.1f}x (FMI 3.0), "
              f"{result['fmu2_cosim_rtf']:.1f}x (FMI 2.0) real time")
    if "lcm_lockstep_rtf" in result:
        print(f"lockstep SIL over LCM: {result['lcm_lockstep_rtf']:.1f}x real time (target >= 15x); sample->command "
              f"round trip p50 {result['lcm_rtt_us_p50']:.1f} us, p99 {result['lcm_rtt_us_p99']:.1f} us")
        print(f"  of its ceiling (a bare LCM ping-pong, {result['lcm_pingpong_rate_hz']:.0f} round trips/s, the same "
              f"minute): {result['lcm_lockstep_ceiling_ratio']:.2f} (aim 0.85)")
    if "can_lockstep_rtf" in result:
        print(f"lockstep SIL over CAN FD: {result['can_lockstep_rtf']:.1f}x real time (target >= 5x); SYNC answer->command "
              f"p50 {result['can_rtt_us_p50']:.1f} us, p99 {result['can_rtt_us_p99']:.1f} us; measured bus load "
              f"max {result['can_bus_load_max_pct']:.1f} %, mean {result['can_bus_load_mean_pct']:.1f} % (limit 60 %)")
    print(f"machine: {result['machine']['cpu']}, {result['machine']['cores']} cores")


def run(args: argparse.Namespace) -> int:
    from ..dev.build import ensure_built
    from ..errors import ConfigError, FlexarmError

    if args.repetitions < 1:
        raise ConfigError("--repetitions must be >= 1")
    if args.out:
        from ..out_path import check_writable_file
        check_writable_file(args.out)  # now, not after minutes of benchmarks
    build = ensure_built("release")
    data = google_benchmark(build, args.repetitions)
    result = timing_result(data)
    if result["plant_fmu_dostep_us_median"] is not None:
        result.update(fmu_cosim(build))
    if not args.no_callgrind:
        add_instruction_counts(build, result)
    if not args.no_sil:
        for transport in ("lcm", "can"):
            add_sil_medians(build, transport, args.sil_runs, result)
    result["machine"] = machine()
    result["repetitions"] = args.repetitions
    result["benchmark_context"] = data.get("context", {})
    print_table(result)
    if args.out:
        from ..out_path import write_json_atomic
        args.out.parent.mkdir(parents=True, exist_ok=True)
        write_json_atomic(args.out, result)
    if args.readme:
        update_readme(result)
    return 0


BEGIN, END = "<!-- bench:begin (generated by tools/flexarm bench --readme) -->", "<!-- bench:end -->"


def readme_table(r: dict[str, Any]) -> str:
    def us(key: str) -> str:
        return f"{r[key]:.2f} us" if r.get(key) is not None else "n/a"

    def instr(key: str) -> str:
        return f"{r[key] / 1000:.1f} k" if r.get(key) is not None else ""

    m = r["machine"]
    lines = [
        BEGIN,
        f"`tools/flexarm bench` on {datetime.date.today().isoformat()}: {m['cpu']}, {m['cores']} cores, "
        f"Linux {m['kernel']} (medians of {r.get('repetitions', 5)} repetitions; instruction counts from callgrind)",
        "",
        "| benchmark | median | instructions | target |",
        "|---|---|---|---|",
        f"| controller step (model + laws + AVSC + grasp) | {us('controller_step_us_median')} | "
        f"{instr('controller_step_instructions')} | <= 3 us |",
        f"| plant tick (2 RK4 substeps, 9 coordinates) | {us('plant_tick_us_median')} | "
        f"{instr('plant_tick_instructions')} | <= 6 us |",
        f"| in-process closed-loop tick | {us('inproc_tick_us_median')} ({r['inproc_rtf']:.0f}x real time) | | "
        "<= 10 us (>= 100x) |",
    ]
    if r.get("plant_fmu_dostep_us_median") is not None:
        lines += [f"| plant FMU doStep of one control period (FMI 3.0 C interface, its 6 inputs set) | "
                  f"{us('plant_fmu_dostep_us_median')} "
                  f"({r['plant_fmu_dostep_us_median'] / r['plant_tick_us_median']:.2f}x the plant tick) | | <= 1.2x |",
                  f"| controller FMU doStep (FMI 3.0, its 19 sample inputs set) | "
                  f"{us('controller_fmu_dostep_us_median')} "
                  f"({r['controller_fmu_dostep_us_median'] / r['flight_cycle_us_median']:.2f}x the flight cycle, "
                  f"{us('flight_cycle_us_median')}) | | <= 1.2x |",
                  f"| FMPy co-simulation of the two FMUs (FMU3Slave / FMU2Slave, Python master included) | "
                  f"{r['fmu3_cosim_rtf']:.1f}x / {r['fmu2_cosim_rtf']:.1f}x real time | | |"]
    if "lcm_lockstep_rtf" in r:
        lines += [f"| lockstep SIL over LCM, logging included | {r['lcm_lockstep_rtf']:.1f}x real time | | >= 15x |",
                  f"| LCM sample -> command round trip (plant's view) | p50 {r['lcm_rtt_us_p50']:.1f} us, "
                  f"p99 {r['lcm_rtt_us_p99']:.1f} us | | |"]
    if "lcm_lockstep_ceiling_ratio" in r:
        lines += [f"| lockstep LCM / its ceiling (a bare LCM ping-pong of two pinned processes, "
                  f"{r['lcm_pingpong_rate_hz']:.0f} round trips/s, the same minute) | "
                  f"{r['lcm_lockstep_ceiling_ratio']:.2f} | | 0.85 (aim) |"]
    if "can_lockstep_rtf" in r:
        lines += [f"| lockstep SIL over CAN FD (udp_multicast), logging included | {r['can_lockstep_rtf']:.1f}x real time | | "
                  ">= 5x |",
                  f"| CAN: node frames sent -> command frame complete (plant's view) | p50 {r['can_rtt_us_p50']:.1f} us, "
                  f"p99 {r['can_rtt_us_p99']:.1f} us | | |",
                  f"| CAN FD bus load measured per SYNC period (worst-case stuffing) | max {r['can_bus_load_max_pct']:.1f} %, "
                  f"mean {r['can_bus_load_mean_pct']:.1f} % | | < 60 % |"]
    ratios = []
    if "lcm_lockstep_rtf" in r:
        ratios.append(f"in-process / lockstep LCM: {r['inproc_rtf'] / r['lcm_lockstep_rtf']:.1f}x")
    if "can_lockstep_rtf" in r and "lcm_lockstep_rtf" in r:
        ratios.append(f"lockstep LCM / lockstep CAN: {r['lcm_lockstep_rtf'] / r['can_lockstep_rtf']:.2f}x")
    lines += ["", f"Ratios {'; '.join(ratios)}." if ratios else "", END]
    return "\n".join(lines)


def update_readme(r: dict[str, Any]) -> None:
    from ..errors import ConfigError, FlexarmError
    from ..paths import REPO

    path = REPO / "README.md"
    text = path.read_text()
    if BEGIN not in text or END not in text:
        raise FlexarmError(f"{path}: bench markers not found")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    path.write_text(head + readme_table(r) + tail)
    print(f"updated {path}")
