"""Deterministic cost budget: instructions per controller step and per plant tick, counted
by callgrind over 2000 steps of the paper scenario (repeatable, unlike seconds). The budgets
were set from the measurement (g++ 12 -O3) with ~7 % headroom: a change that makes the loop
materially more expensive fails here. Raised for the core's own sin, cos and pow
(docs/determinism.md): 11.7 k -> 13.0 k instructions per controller step, 28.2 k -> 31.8 k per
plant tick (the plant shares the arm model's kinematics); then for scalar Eigen
(EIGEN_DONT_VECTORIZE, the arithmetic of the Cortex-M7: docs/target.md): 13.0 k -> 14.0 k and
31.8 k -> 34.9 k. The flight cycle (the step with the safety layer around it, as every host runs
it): 15.1 k measured, 16.3 k."""

from __future__ import annotations

import re
import shutil
import subprocess

import pytest

from support.paths import BUILD_DIR
COST = BUILD_DIR / "tests" / "bench" / "flexarm_cost"
STEPS = 2000
BUDGET = {"controller": 15_000, "cycle": 16_300, "plant": 37_500}


def instructions_per_step(what: str) -> float:
    r = subprocess.run(["valgrind", "--tool=callgrind", "--instr-atstart=no", "--callgrind-out-file=/dev/null",
                        str(COST), what, str(STEPS)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    m = re.search(r"Collected : (\d+)", r.stderr)
    assert m, r.stderr[-2000:]
    return int(m.group(1)) / STEPS


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind not installed")
@pytest.mark.parametrize("what", sorted(BUDGET))
def test_instruction_budget(what: str) -> None:
    n = instructions_per_step(what)
    assert n <= BUDGET[what], f"{what}: {n:.0f} instructions per step, budget {BUDGET[what]}"
    assert n >= 0.5 * BUDGET[what], f"{what}: {n:.0f} instructions: is the loop still being measured?"


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind not installed")
def test_counts_are_repeatable() -> None:
    assert instructions_per_step("controller") == instructions_per_step("controller")


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind not installed")
def test_the_flight_cycle_costs_the_step_and_under_a_tenth_more() -> None:
    """Issue 11's bound, on the component every host runs: the flight cycle (sample monitor, mode
    manager, the controller step, output check, core/cycle/flight_cycle.hpp) costs the step plus
    less than 10 % of it."""
    cycle, step = instructions_per_step("cycle"), instructions_per_step("controller")
    print(f"cycle {cycle:.0f} instructions = the step's {step:.0f} + {100 * (cycle - step) / step:.1f} %")
    assert step + 50 < cycle < 1.10 * step, (cycle, step)


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind not installed")
def test_an_fmus_dostep_costs_at_most_a_fifth_more_than_what_it_wraps() -> None:
    """Issue 21's bound, in instructions (repeatable, unlike seconds; `tools/flexarm bench` has the
    times): the plant FMU's doStep of one control period, its inputs set through the FMI 3.0 C
    interface, at most 1.2x the plant tick; the controller FMU's, its 19 sample inputs set, at most
    1.2x the flight cycle."""
    plant, plant_fmu = instructions_per_step("plant"), instructions_per_step("plant_fmu")
    cycle, controller_fmu = instructions_per_step("cycle"), instructions_per_step("controller_fmu")
    print(f"plant FMU doStep {plant_fmu:.0f} = {plant_fmu / plant:.3f}x the plant tick's {plant:.0f}; controller FMU "
          f"doStep {controller_fmu:.0f} = {controller_fmu / cycle:.3f}x the cycle's {cycle:.0f} instructions")
    assert plant < plant_fmu <= 1.2 * plant, (plant_fmu, plant)
    assert cycle < controller_fmu <= 1.2 * cycle, (controller_fmu, cycle)
