"""Tests of the open-loop plant driver and of its front door `tools/flexarm plant`.

Most tests call the C++ driver $FLEXARM_BUILD_DIR/plant_sil/flexarm_plant_open directly
(fast, no build step); the tests marked "front door" go through tools/flexarm, which
builds build/release first. Reference numbers: docs/model.md
§1, §2, §5 and §7.
"""

from __future__ import annotations

import csv
import math
import os
import re
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Sequence

import numpy as np
import pytest

from support.paths import BUILD_DIR
from support.front_door import front_door
DRIVER = BUILD_DIR / "plant_sil" / "flexarm_plant_open"

RATE_HZ = 1000.0
CMD_HEADER = "t,tau1,tau2,tau3,fm1,fm2,uj"
STATE_COLUMNS = [
    "t", "xb", "yb", "thb", "th1", "th2", "th3", "eta1", "eta2", "sj",
    "xb_dot", "yb_dot", "thb_dot", "th1_dot", "th2_dot", "th3_dot", "eta1_dot", "eta2_dot",
    "sj_dot"]
EXTRA_COLUMNS = ["xc", "yc", "thc", "contact_force_N", "energy_J", "work_actuators_J",
                 "work_nonconservative_J", "px", "py", "Lz"]

ZERO_COMMANDS = [(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)]
# A nonzero table within the ranges of docs/model.md §7 (tau within +-5 N m,
# F_m within +-0.5 N, uj within 0..20 N); rows fall between ticks too. uj stays > 0 so the
# hook keeps its grip: releasing it (uj = 0) and re-grabbing with 20 N slams the hook into
# the payload at ~1.3 m/s, and that single impact tick (the contact force jumps from 0 to
# ~80 N inside an RK4 step) alone moves py by 1.3e-9 at h = 5e-4 (an integration error at
# a non-smooth event, 1.8e-12 at h = 2.5e-4), which is not what this table is meant to test.
DRIVEN_COMMANDS = [
    (0.0, 2.0, -1.0, 0.5, 0.3, -0.2, 5.0),
    (0.2005, -3.0, 2.5, -1.0, -0.5, 0.4, 12.0),
    (0.45, 1.5, -4.0, 2.0, 0.1, 0.5, 2.0),
    (0.7, -5.0, 1.0, -0.5, -0.3, -0.5, 20.0),
    (1.0, 4.0, 3.0, 1.0, 0.5, 0.0, 8.0),
    (1.3337, -2.0, -2.0, -2.0, 0.0, 0.2, 15.0),
    (1.65, 0.5, 5.0, -1.5, -0.4, -0.1, 3.0),
]

# Free response: initial modal deflection, no modal damping (docs/model.md §7).
FREE_RESPONSE_TOML = "[plant]\neta0_m = [0.01, 0.002]\nmodal_damping_ratio = 0.0\n"
# "Undamped" (section 7): zeta = 0, bj = 0, cc = 0; disturbances are switched off by flag.
UNDAMPED_TOML = ("[plant]\nmodal_damping_ratio = 0.0\n\n"
                 "[plant.gripper]\nhook_damping_Ns_m = 0.0\ncontact_damping_Ns_m = 0.0\n")

FFT_PEAKS_RAD_S = (37.31, 140.52)     # section 7: "A free-response FFT peaks at 37.31 / 140.52"
FFT_TOL_RAD_S = 0.05
MODAL_RAD_S_WITH_HOOK = (37.3105, 140.4937)  # section 7, eigenvalues with the hook mass
MODAL_TOL_RAD_S = 2e-3


@pytest.fixture(scope="session")
def driver() -> Path:
    if not os.access(DRIVER, os.X_OK):
        if "FLEXARM_BUILD_DIR" in os.environ:
            pytest.fail(f"FLEXARM_BUILD_DIR={BUILD_DIR} has no {DRIVER.name}")
        pytest.skip(f"no {DRIVER} (build first: tools/flexarm test --release-only)")
    return DRIVER


@dataclass
class State:
    header: list[str]
    cells: list[list[str]]          # the data rows, as written
    data: dict[str, np.ndarray]     # column name -> values

    def __getitem__(self, column: str) -> np.ndarray:
        return self.data[column]

    def row(self, k: int) -> list[str]:
        return self.cells[k]


def read_state(path: Path) -> State:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, cells = rows[0], rows[1:]
    assert all(len(r) == len(header) for r in cells), f"{path}: ragged rows"
    values = np.array([[float(c) for c in r] for r in cells])
    return State(header, cells, {name: values[:, i] for i, name in enumerate(header)})


def write_commands(path: Path, rows: Sequence[Sequence[float]]) -> Path:
    path.write_text(CMD_HEADER + "\n" + "".join(",".join(repr(float(v)) for v in r) + "\n"
                                                 for r in rows))
    return path


class Runner:
    """Writes inputs into a test's tmp_path and runs the driver (or the front door)."""

    def __init__(self, tmp_path: Path, driver: Path) -> None:
        self.dir = tmp_path
        self.driver = driver
        self.n = 0

    def _next(self, stem: str, suffix: str) -> Path:
        self.n += 1
        return self.dir / f"{stem}{self.n}{suffix}"

    def argv(self, commands: Sequence[Sequence[float]], duration: float,
             config: Optional[str] = None, no_disturbances: bool = False) -> tuple[list[str], Path]:
        cmd = write_commands(self._next("cmd", ".csv"), commands)
        out = self._next("state", ".csv")
        argv = ["--commands", str(cmd), "--duration", repr(duration), "--out", str(out)]
        if config is not None:
            cfg = self._next("config", ".toml")
            cfg.write_text(config)
            argv += ["--config", str(cfg)]
        if no_disturbances:
            argv.append("--no-disturbances")
        return argv, out

    def run(self, commands: Sequence[Sequence[float]], duration: float,
            config: Optional[str] = None, no_disturbances: bool = False) -> Path:
        argv, out = self.argv(commands, duration, config, no_disturbances)
        r = subprocess.run([str(self.driver), *argv], stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True, timeout=60)
        assert r.returncode == 0, f"driver failed (exit {r.returncode}):\n{r.stderr}"
        return out

    def state(self, commands: Sequence[Sequence[float]], duration: float,
              config: Optional[str] = None, no_disturbances: bool = False) -> State:
        return read_state(self.run(commands, duration, config, no_disturbances))


@pytest.fixture
def runner(tmp_path: Path, driver: Path) -> Runner:
    return Runner(tmp_path, driver)




# --- Output format -----------------------------------------------------------------------

_SIGNIFICANT = re.compile(r"^-?(\d+)(?:\.(\d+))?(?:e[+-]\d+)?$")


def _significant_digits(cell: str) -> int:
    m = _SIGNIFICANT.match(cell)
    assert m is not None, f"{cell!r} is not a %g number"
    return len((m.group(1) + (m.group(2) or "")).lstrip("0")) or 1


@pytest.mark.parametrize("duration, ticks", [(0.001, 1), (0.137, 137), (1.0, 1000)])
def test_format_header_rows_time_and_exact_values(runner: Runner, duration: float,
                                                  ticks: int) -> None:
    s = runner.state(DRIVEN_COMMANDS, duration)
    assert s.header[:19] == STATE_COLUMNS
    assert s.header == STATE_COLUMNS + EXTRA_COLUMNS
    assert len(s.cells) == ticks + 1
    # t = k / 1000 exactly as parsed (computed from the integer tick, never accumulated).
    assert [float(r[0]) for r in s.cells] == [k / RATE_HZ for k in range(ticks + 1)]
    # Every cell is %.17g of its double: printing the parsed value again gives the cell.
    for r in s.cells:
        for cell in r:
            assert "%.17g" % float(cell) == cell, f"{cell!r} is not %.17g"
            assert _significant_digits(cell) <= 17
    # ...and 17 digits are really written where needed (not %g's default 6).
    assert max(_significant_digits(c) for r in s.cells for c in r) == 17
    v = s.row(1)[s.header.index("th1")]
    assert _significant_digits(v) == 17
    assert float(v) == float(repr(float(v))) and "%.17g" % float(v) == v


def test_initial_row_is_the_paper_start(runner: Runner) -> None:
    s = runner.state(DRIVEN_COMMANDS, 0.01)
    for name, want in zip(("xc", "yc", "thc"), (2.6, 4.0, 0.1)):
        assert abs(s[name][0] - want) <= 1e-12, f"{name}(0) = {s[name][0]!r}, want {want}"
    # Base at [1.5, 0, 0], eta = 0, sj = 1, at rest, nothing accumulated yet.
    assert (s["xb"][0], s["yb"][0], s["thb"][0]) == (1.5, 0.0, 0.0)
    assert (s["eta1"][0], s["eta2"][0], s["sj"][0]) == (0.0, 0.0, 1.0)
    for name in STATE_COLUMNS[10:] + EXTRA_COLUMNS[3:]:
        assert s[name][0] == 0.0, name
    # The elbow branch of section 5 (the 7-digit values are close, not the exact IK).
    th0 = np.array([s["th1"][0], s["th2"][0], s["th3"][0]])
    assert np.allclose(th0, [2.972021, -1.697440, -1.174582], atol=1e-6)


# --- Physics -----------------------------------------------------------------------------

def _dominant_peaks(x: np.ndarray, dt: float, count: int, min_separation_rad_s: float
                    ) -> list[float]:
    """Frequencies [rad/s] of the `count` largest spectral peaks of x, at least
    min_separation apart (so a peak's window sidelobes are not taken for another peak):
    Hann window, zero padding to >= 64x, parabolic interpolation of log |X| at the bin."""
    x = x - x.mean()
    nfft = 1 << int(math.ceil(math.log2(64 * len(x))))
    mag = np.abs(np.fft.rfft(x * np.hanning(len(x)), nfft))
    omega = 2.0 * np.pi * np.fft.rfftfreq(nfft, dt)
    i = np.arange(1, len(mag) - 1)
    local = i[(mag[i] > mag[i - 1]) & (mag[i] >= mag[i + 1]) & (omega[i] > 1.0)]
    chosen: list[int] = []
    for j in local[np.argsort(-mag[local])]:
        if all(abs(omega[j] - omega[c]) > min_separation_rad_s for c in chosen):
            chosen.append(int(j))
            if len(chosen) == count:
                break
    peaks = []
    for j in chosen:
        a, b, c = np.log(mag[j - 1:j + 2])
        offset = 0.5 * (a - c) / (a - 2.0 * b + c)
        peaks.append(float(omega[j] + offset * (omega[1] - omega[0])))
    return sorted(peaks)


def test_free_response_fft_peaks(runner: Runner) -> None:
    s = runner.state(ZERO_COMMANDS, 10.0, config=FREE_RESPONSE_TOML, no_disturbances=True)
    assert len(s.cells) == 10001
    assert s["eta1"][0] == 0.01 and s["eta2"][0] == 0.002
    measured = {}
    for name in ("eta1", "eta2"):
        peaks = _dominant_peaks(s[name], 1.0 / RATE_HZ, count=2, min_separation_rad_s=10.0)
        measured[name] = peaks
        for got, want in zip(peaks, FFT_PEAKS_RAD_S):
            assert abs(got - want) <= FFT_TOL_RAD_S, f"{name}: peaks {peaks}, want {FFT_PEAKS_RAD_S}"
        # Tighter: the modal frequencies with the hook mass (section 7, eigenvalues).
        for got, want in zip(peaks, MODAL_RAD_S_WITH_HOOK):
            assert abs(got - want) <= MODAL_TOL_RAD_S, \
                f"{name}: peaks {peaks}, want {MODAL_RAD_S_WITH_HOOK} +- {MODAL_TOL_RAD_S}"
    print(f"free-response FFT peaks [rad/s]: {measured}")


def test_momentum_conserved_when_driven_with_disturbances(runner: Runner) -> None:
    s = runner.state(DRIVEN_COMMANDS, 2.0)
    assert len(s.cells) == 2001
    # Not vacuous: the arm really moves and the inputs really do work.
    assert np.max(np.abs(s["th1_dot"])) > 0.05
    assert np.max(np.abs(s["xb_dot"])) > 1e-5
    assert np.max(np.abs(s["work_actuators_J"])) > 0.01
    for name in ("px", "py", "Lz"):
        drift = float(np.max(np.abs(s[name] - s[name][0])))
        assert drift < 1e-9, f"{name} drifts by {drift:.3g}"


def test_energy_equals_work_of_the_inputs_undamped(runner: Runner) -> None:
    s = runner.state(DRIVEN_COMMANDS, 2.0, config=UNDAMPED_TOML, no_disturbances=True)
    energy, work = s["energy_J"], s["work_actuators_J"]
    assert energy[0] == 0.0 and work[0] == 0.0
    assert np.max(energy) > 0.1  # not vacuous
    assert np.max(s["contact_force_N"]) > 1.0  # the contact spring takes part
    residual = np.max(np.abs(energy - energy[0] - work))
    assert residual < 1e-3 * np.max(energy), \
        f"|E - E0 - W| reaches {residual:.3g} J, max E = {np.max(energy):.3g} J"
    # Nothing non-conservative is left in the undamped plant.
    assert np.max(np.abs(s["work_nonconservative_J"])) < 1e-12


# --- Command hold semantics --------------------------------------------------------------

def _step_at(t: float) -> list[tuple[float, ...]]:
    return [(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), (t, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0)]


def _first_differing_row(a: State, b: State) -> Optional[int]:
    assert len(a.cells) == len(b.cells)
    for k, (ra, rb) in enumerate(zip(a.cells, b.cells)):
        if ra != rb:
            return k
    return None


def test_command_row_holds_from_the_first_tick_at_or_after_its_time(runner: Runner) -> None:
    between = runner.run(_step_at(0.0105), 0.03)
    on_tick = runner.run(_step_at(0.011), 0.03)
    # The row at 0.0105 is first in force at t_11 = 0.011, exactly like a row at 0.011.
    assert between.read_bytes() == on_tick.read_bytes()

    no_step = read_state(runner.run(ZERO_COMMANDS, 0.03))
    s11 = read_state(on_tick)
    s10 = read_state(runner.run(_step_at(0.010), 0.03))
    # Row k is the state at t_k: a step acting over [t_k, t_k+1) first shows in row k + 1.
    assert _first_differing_row(no_step, s11) == 12
    assert _first_differing_row(no_step, s10) == 11
    assert _first_differing_row(s10, s11) == 11
    col = s10.header.index("th1_dot")
    assert s10.row(11)[col] != s11.row(11)[col]
    assert all(s10.row(k) != s11.row(k) for k in range(11, len(s10.cells)))


def test_no_disturbances_changes_the_trajectory(runner: Runner) -> None:
    with_d = runner.state(ZERO_COMMANDS, 1.0)
    without = runner.state(ZERO_COMMANDS, 1.0, no_disturbances=True)
    for name in ("th1_dot", "th2_dot", "th3_dot"):
        assert np.max(np.abs(with_d[name] - without[name])) > 1e-6, name
        # Without disturbances and inputs the plant stays at rest exactly.
        assert np.all(without[name] == 0.0), name


# --- Bad inputs --------------------------------------------------------------------------

GOOD_CMD = CMD_HEADER + "\n0,0,0,0,0,0,0\n0.5,1,0,0,0,0,0\n"


@dataclass(frozen=True)
class Bad:
    commands: Optional[str] = GOOD_CMD    # None: the file does not exist
    duration: str = "0.1"
    config: Optional[str] = None          # TOML text; "MISSING": a path that does not exist
    message: str = ""                     # regex expected on stderr


BAD_INPUTS = {
    "missing commands file": Bad(commands=None, message=r"cmd\.csv: cannot open"),
    "missing config file": Bad(config="MISSING", message=r"cannot open configuration file"),
    "empty file": Bad(commands="", message=r"empty file"),
    "header only": Bad(commands=CMD_HEADER + "\n", message=r"no command rows"),
    "wrong header": Bad(commands="t,tau1,tau2,tau3,fm1,fm2\n0,0,0,0,0,0\n",
                        message=r":1: header must be exactly 't,tau1,tau2,tau3,fm1,fm2,uj'"),
    "header with spaces": Bad(commands="t, tau1, tau2, tau3, fm1, fm2, uj\n0,0,0,0,0,0,0\n",
                              message=r":1: header must be exactly"),
    "non-numeric cell": Bad(commands=CMD_HEADER + "\n0,0,abc,0,0,0,0\n",
                            message=r":2: value 3 'abc' is not a finite number"),
    "empty cell": Bad(commands=CMD_HEADER + "\n0,0,0,0,0,0,\n",
                      message=r":2: value 7 '' is not a finite number"),
    "nan cell": Bad(commands=CMD_HEADER + "\n0,nan,0,0,0,0,0\n", message=r"not a finite number"),
    "t not starting at 0": Bad(commands=CMD_HEADER + "\n0.001,0,0,0,0,0,0\n",
                               message=r":2: the first row must have t = 0"),
    "t repeated": Bad(commands=CMD_HEADER + "\n0,0,0,0,0,0,0\n0.1,0,0,0,0,0,0\n0.1,1,0,0,0,0,0\n",
                      message=r":4: t must be strictly increasing"),
    "t decreasing": Bad(commands=CMD_HEADER + "\n0,0,0,0,0,0,0\n0.2,0,0,0,0,0,0\n0.1,0,0,0,0,0,0\n",
                        message=r":4: t must be strictly increasing"),
    "too few columns": Bad(commands=CMD_HEADER + "\n0,0,0,0,0,0\n",
                           message=r":2: expected 7 values, got 6"),
    "too many columns": Bad(commands=CMD_HEADER + "\n0,0,0,0,0,0,0,0\n",
                            message=r":2: expected 7 values, got 8"),
    "negative duration": Bad(duration="-1", message=r"--duration needs a positive number"),
    "zero duration": Bad(duration="0", message=r"--duration needs a positive number"),
    "non-numeric duration": Bad(duration="ten", message=r"--duration needs a positive number"),
    "unknown config key": Bad(config="[plant]\nfoo = 1\n", message=r"plant\.foo: unknown key"),
    "unknown config section": Bad(config="[bogus]\nx = 1\n", message=r"bogus: unknown section"),
    "bad value type": Bad(config="[plant]\nsubsteps = \"two\"\n",
                          message=r"plant\.substeps: expected an integer"),
    "bad array length": Bad(config="[plant]\neta0_m = [0.01]\n",
                            message=r"plant\.eta0_m: expected an array of 2 numbers"),
    "TOML syntax error": Bad(config="[plant\nsubsteps = 2\n", message=r"config\.toml:1:7: invalid TOML"),
}


def _bad_argv(tmp_path: Path, case: Bad) -> list[str]:
    cmd = tmp_path / "cmd.csv"
    if case.commands is not None:
        cmd.write_text(case.commands)
    argv = ["--commands", str(cmd), "--duration", case.duration, "--out",
            str(tmp_path / "state.csv")]
    if case.config == "MISSING":
        argv += ["--config", str(tmp_path / "missing.toml")]
    elif case.config is not None:
        (tmp_path / "config.toml").write_text(case.config)
        argv += ["--config", str(tmp_path / "config.toml")]
    return argv


@pytest.mark.parametrize("case", BAD_INPUTS.values(), ids=BAD_INPUTS.keys())
def test_bad_input_fails_with_a_message(tmp_path: Path, driver: Path, case: Bad) -> None:
    r = subprocess.run([str(driver), *_bad_argv(tmp_path, case)], stdout=subprocess.PIPE,
                       stderr=subprocess.PIPE, text=True, timeout=60)
    assert r.returncode != 0
    assert "flexarm plant: error:" in r.stderr
    assert re.search(case.message, r.stderr), r.stderr
    assert "Traceback" not in r.stderr and "terminate called" not in r.stderr


# --- Front door: tools/flexarm plant -----------------------------------------------------

def test_front_door_help_documents_the_formats() -> None:
    r = front_door("plant", "--help")
    assert r.returncode == 0, r.stderr
    text = r.stdout
    for needle in ("--commands", "--duration", "--out", "--config", "--no-disturbances",
                   CMD_HEADER, ",".join(STATE_COLUMNS + EXTRA_COLUMNS), "%.17g",
                   "t <= t_k", "strictly increasing"):
        assert needle in text, f"`flexarm plant --help` does not mention {needle!r}"
    top = front_door("--help")
    assert top.returncode == 0 and re.search(r"^\s+plant\s", top.stdout, re.M), top.stdout


def test_front_door_runs_the_driver(runner: Runner) -> None:
    argv, out = runner.argv(DRIVEN_COMMANDS, 0.2)
    r = front_door("plant", *argv)
    assert r.returncode == 0, r.stderr
    assert r.stdout == ""  # build output goes to stderr; the driver prints nothing
    direct = runner.run(DRIVEN_COMMANDS, 0.2)
    assert out.read_bytes() == direct.read_bytes()

    argv, out = runner.argv(ZERO_COMMANDS, 0.05, config=FREE_RESPONSE_TOML, no_disturbances=True)
    assert front_door("plant", *argv).returncode == 0
    assert out.read_bytes() == runner.run(ZERO_COMMANDS, 0.05, config=FREE_RESPONSE_TOML,
                                          no_disturbances=True).read_bytes()


def test_front_door_missing_input_fails_before_building(tmp_path: Path) -> None:
    for missing in ("commands", "config"):
        cmd = tmp_path / "cmd.csv"
        if missing == "config":
            cmd.write_text(GOOD_CMD)
        argv = ["plant", "--commands", str(cmd), "--duration", "1", "--out",
                str(tmp_path / "state.csv")]
        if missing == "config":
            argv += ["--config", str(tmp_path / "nope.toml")]
        r = front_door(*argv)
        assert r.returncode == 2, r.stderr  # bad usage: the exit-code table's 2
        assert f"no such {'configuration' if missing == 'config' else 'commands'} file" in r.stderr
        assert "cmake" not in r.stderr and "Traceback" not in r.stderr
        assert not (tmp_path / "state.csv").exists()


def test_front_door_passes_driver_errors_through(tmp_path: Path, driver: Path) -> None:
    argv = _bad_argv(tmp_path, BAD_INPUTS["wrong header"])
    r = front_door("plant", *argv)
    assert r.returncode == 2
    assert "flexarm plant: error:" in r.stderr and "header must be exactly" in r.stderr
    assert "Traceback" not in r.stderr
    r = front_door("plant", *_bad_argv(tmp_path, BAD_INPUTS["negative duration"]))
    assert r.returncode == 2 and "positive number of seconds" in r.stderr
    assert "Traceback" not in r.stderr
