"""The FMUs of `tools/flexarm fmu` (docs/fmi.md), checked by independent importers: FMPy's
validate_fmu and fmu-manipulation-toolbox's `fmutool -check` find nothing wrong in any of the
four; the shared libraries sit where the standard puts them and export every function of the
standard's headers; FMPy's simulate_fmu runs the plant alone equal to `tools/flexarm plant` on
the same table, bit for bit; a co-simulation stepped by FMPy's own FMU2Slave / FMU3Slave classes
(flexarm_py/fmu/master.py) gives every command of `tools/flexarm sim`, bit for bit, for 10 s, in
both versions, and a configured FMU equals the configured sim; misuse through FMPy is an error
status with the FMU's message."""

from __future__ import annotations

import json
import re
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

from support.front_door import front_door
from support.paths import BUILD_DIR, REPO

VERSIONS = (3, 2)
UNITS = ("plant", "controller")
PLATFORM = {3: "x86_64-linux", 2: "linux64"}
COMMAND = ("tau_Nm[0]", "tau_Nm[1]", "tau_Nm[2]", "fm_N[0]", "fm_N[1]", "uj_N")


@pytest.fixture(scope="module")
def fmus(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("fmu") / "fmus"
    r = front_door("fmu", "--out", str(out))
    assert r.returncode == 0, r.stdout + r.stderr
    return out


def fmu(out: Path, version: int, unit: str) -> Path:
    return out / f"fmi{version}" / f"flexarm_{unit}.fmu"


def sim_commands(out: Path, *args: str, duration: float = 10.0) -> tuple[np.ndarray, np.ndarray]:
    from flexarm_py.logs.lcmlog import read_log

    r = front_door("sim", "--duration", str(duration), "--out", str(out), *args)
    assert r.returncode == 0, r.stdout + r.stderr
    log = read_log(out / "sim.lcmlog", BUILD_DIR)
    c, s = log.channels["FLEXARM_COMMAND"], log.channels["FLEXARM_SAMPLE"]
    commands = np.column_stack([c["tau_Nm"], c["fm_N"], c["uj_N"]])
    samples = np.column_stack([s[f] if s[f].ndim > 1 else s[f] for f in (
        "base_pose", "base_rate", "joint_angle", "joint_rate", "modal_coord", "modal_rate", "grip_force_N",
        "hook_pos_m", "hook_rate_mps")])
    return commands, samples


def test_the_front_door_writes_four_fmus_and_says_which_configuration(fmus: Path) -> None:
    info = json.loads((fmus / "fmu.json").read_text())
    assert set(info) >= {"fmus", "configuration", "avsc_design_hash", "version"}, info
    assert sorted(info["fmus"]) == sorted(f"fmi{v}/flexarm_{u}.fmu" for v in VERSIONS for u in UNITS)
    for v in VERSIONS:
        for u in UNITS:
            with zipfile.ZipFile(fmu(fmus, v, u)) as z:
                names = set(z.namelist())
                assert {"modelDescription.xml", f"binaries/{PLATFORM[v]}/flexarm_{u}.so", "resources/config.toml",
                        "resources/flexarm_fmu.json"} <= names, names
                carried = json.loads(z.read("resources/flexarm_fmu.json"))
                assert carried["avsc_design_hash"] == info["avsc_design_hash"], carried


def test_fmpy_and_fmutool_find_no_problem_in_any_of_the_four(fmus: Path) -> None:
    from fmpy.validation import validate_fmu

    fmutool = REPO / ".venv" / "bin" / "fmutool"
    for v in VERSIONS:
        for u in UNITS:
            path = fmu(fmus, v, u)
            assert validate_fmu(str(path)) == [], path
            r = subprocess.run([str(fmutool), "-input", str(path), "-check"], capture_output=True, text=True)
            text = r.stdout + r.stderr
            assert r.returncode == 0 and f"compliant with FMI-{v}.0" in text and "No semantic error" in text, text


def header_functions(version: int) -> set[str]:
    import fmpy

    header = Path(fmpy.__file__).parent / "c-code" / f"fmi{version}Functions.h"
    return set(re.findall(rf"FMI{version}_Export\s+fmi{version}\w+TYPE\s+(fmi{version}\w+);", header.read_text()))


def test_each_library_is_where_the_standard_puts_it_and_exports_every_function(fmus: Path, tmp_path: Path) -> None:
    for v in VERSIONS:
        want = header_functions(v)
        assert len(want) > 40, want  # the header was read
        for u in UNITS:
            with zipfile.ZipFile(fmu(fmus, v, u)) as z:
                z.extractall(tmp_path / f"{v}{u}")
            lib = tmp_path / f"{v}{u}" / "binaries" / PLATFORM[v] / f"flexarm_{u}.so"
            nm = subprocess.run(["nm", "-D", "--defined-only", str(lib)], capture_output=True, text=True, check=True)
            exported = {line.split()[-1] for line in nm.stdout.splitlines() if line.strip()}
            assert want <= exported, sorted(want - exported)
            other = sorted(s for s in exported if s.startswith("fmi") and s not in want)
            assert other == [], other


def test_the_plant_alone_in_fmpy_is_flexarm_plant_on_the_same_table(fmus: Path, tmp_path: Path) -> None:
    from fmpy import simulate_fmu

    table = tmp_path / "const.csv"
    values = [1.5, -0.5, 0.25, 0.1, -0.2, 10.0]
    table.write_text("t,tau1,tau2,tau3,fm1,fm2,uj\n0," + ",".join(map(str, values)) + "\n")
    r = front_door("plant", "--commands", str(table), "--duration", "1", "--out", str(tmp_path / "state.csv"))
    assert r.returncode == 0, r.stderr
    ref = np.genfromtxt(tmp_path / "state.csv", delimiter=",", names=True)
    q_names = ["xb", "yb", "thb", "th1", "th2", "th3", "eta1", "eta2", "sj"]
    inputs = np.array([(0.0, *values), (1.0, *values)], dtype=[("time", np.float64)] + [(n, np.float64) for n in COMMAND])
    for v in VERSIONS:
        res = simulate_fmu(str(fmu(fmus, v, "plant")), stop_time=1.0, input=inputs, output_interval=1e-3,
                           output=[f"truth.q[{i}]" for i in range(9)] + [f"truth.qd[{i}]" for i in range(9)] +
                           ["truth.contact_force_N"])
        assert len(res) == len(ref) == 1001
        for i, n in enumerate(q_names):
            assert np.array_equal(res[f"truth.q[{i}]"], ref[n]), (v, n)
            assert np.array_equal(res[f"truth.qd[{i}]"], ref[f"{n}_dot"]), (v, n)
        assert np.array_equal(res["truth.contact_force_N"], ref["contact_force_N"]), v


def test_the_fmpy_stepped_pair_is_flexarm_sim_bit_for_bit_for_10_s(fmus: Path, tmp_path: Path) -> None:
    from flexarm_py.fmu.master import cosimulate

    commands, samples = sim_commands(tmp_path / "sim")
    for v in VERSIONS:
        r = cosimulate(fmu(fmus, v, "plant"), fmu(fmus, v, "controller"), v, 10.0, tmp_path / f"co{v}")
        assert r["ticks"] == len(commands) == 10000
        assert np.array_equal(r["samples"], samples), v
        bad = np.flatnonzero((r["commands"] != commands).any(axis=1))
        assert bad.size == 0, (v, bad[:5])
        assert (r["modes"] == 0).all(), v
        print(f"FMI {v}.0: 10 s co-simulated by FMPy's slaves in {r['wall_s']:.2f} s "
              f"(real-time factor {10.0 / r['wall_s']:.1f}, the Python master included)")


def test_a_configured_fmu_is_the_configured_sim(tmp_path: Path) -> None:
    """--set a heavier payload: the FMUs carry it (another token, other commands), equal to the
    configured sim; the default plant FMU with the payload mass set as its parameter too."""
    from flexarm_py.fmu.master import cosimulate

    heavy = "plant.arm.payload_mass_kg=30.0"
    out = tmp_path / "heavy"
    r = front_door("fmu", "--out", str(out), "--set", heavy)
    assert r.returncode == 0, r.stdout + r.stderr
    default = tmp_path / "default"
    assert front_door("fmu", "--out", str(default)).returncode == 0
    commands, _ = sim_commands(tmp_path / "sim", "--set", heavy, duration=2.0)
    for v in VERSIONS:
        got = cosimulate(fmu(out, v, "plant"), fmu(out, v, "controller"), v, 2.0, tmp_path / f"co{v}")
        assert np.array_equal(got["commands"], commands), v
        by_parameter = cosimulate(fmu(default, v, "plant"), fmu(default, v, "controller"), v, 2.0,
                                  tmp_path / f"par{v}", plant_parameters={"plant.arm.payload_mass_kg": 30.0})
        assert np.array_equal(by_parameter["commands"], commands), v
    plain, _ = sim_commands(tmp_path / "plain", duration=2.0)
    assert not np.array_equal(plain, commands)  # the payload changed the run


def test_a_bad_configuration_builds_nothing_and_names_the_key(tmp_path: Path) -> None:
    out = tmp_path / "bad"
    r = front_door("fmu", "--out", str(out), "--set", "plant.arm.payload_mass_kg=-3.0")
    assert r.returncode == 2, r.stdout + r.stderr
    assert "payload_mass_kg" in r.stderr, r.stderr
    assert not (out / "fmi3").exists()


def test_the_controller_alone_refuses_nan_samples_as_the_flight_software_does(fmus: Path) -> None:
    """simulate_fmu of the controller with its inputs from a table: the sample of tick 0, then
    joint_angle[1] NaN from 0.1 s: the cycle's monitor holds, then goes safe (mode 2)."""
    from fmpy import simulate_fmu

    from fmpy import read_model_description

    md = read_model_description(str(fmu(fmus, 3, "controller")))
    names = [v.name for v in md.modelVariables if v.causality == "input"]
    assert len(names) == 19 and names[0] == "base_pose[0]" and names[-1] == "hook_rate_mps", names
    plant = simulate_fmu(str(fmu(fmus, 3, "plant")), stop_time=0.0, output=names)
    first = [float(plant[n][0]) for n in names]
    nan = list(first)
    nan[names.index("joint_angle[1]")] = float("nan")
    rows = [(0.0, *first), (0.0999, *first), (0.1, *nan), (0.3, *nan)]
    table = np.array(rows, dtype=[("time", np.float64)] + [(n, np.float64) for n in names])
    for v in VERSIONS:
        res = simulate_fmu(str(fmu(fmus, v, "controller")), stop_time=0.3, input=table, output_interval=1e-3,
                           output=["mode", "tau_Nm[0]", "uj_N"])
        mode = res["mode"]
        assert mode[50] in (0, 1) and mode[-1] == 2, (v, mode[::20])  # safe at the end
        # Row 0 is before the first doStep (no command yet: zeros, docs/fmi.md); then the squeeze holds.
        assert res["uj_N"][0] == 0.0 and np.isfinite(res["tau_Nm[0]"]).all() and (res["uj_N"][1:] > 0).all(), v


def test_misuse_through_fmpy_is_an_error_status_with_the_fmus_message(fmus: Path, tmp_path: Path,
                                                                     capfd: pytest.CaptureFixture[str]) -> None:
    """FMPy raises on the error status; its default logger prints the FMU's message."""
    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    for v in VERSIONS:
        path = fmu(fmus, v, "plant")
        md = read_model_description(str(path))
        cls = FMU3Slave if v == 3 else FMU2Slave
        s = cls(guid=md.guid, unzipDirectory=extract(str(path), unzipdir=str(tmp_path / f"m{v}")),
                modelIdentifier="flexarm_plant", instanceName="misuse")
        s.instantiate(loggingOn=False)
        if v == 3:
            s.enterInitializationMode(startTime=0.0)
        else:
            s.setupExperiment(startTime=0.0)
            s.enterInitializationMode()
        s.exitInitializationMode()
        with pytest.raises(FMICallException):
            s.doStep(currentCommunicationPoint=0.0, communicationStepSize=1.5e-3)
        with pytest.raises(FMICallException):
            (s.getFloat64 if v == 3 else s.getReal)([9999])
        s.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)  # still usable
        s.terminate()
        s.freeInstance()
        text = capfd.readouterr().out
        assert "not a whole number of plant steps" in text and "unknown value reference 9999" in text, text


def test_the_variables_tables_of_docs_fmi_md_are_the_generated_ones() -> None:
    from flexarm_py.fmu.package import UNITS as units, docs_marker, variables_markdown

    text = (REPO / "docs" / "fmi.md").read_text()
    for unit in units:
        begin, end = docs_marker(unit)
        shown = text.split(begin, 1)[1].split(end, 1)[0].strip()
        assert shown == variables_markdown(BUILD_DIR, unit).strip(), f"{unit}: run tools/flexarm fmu --out DIR --docs"
        assert shown.count("\n| `") >= (60 if unit == "plant" else 40), shown[:200]
