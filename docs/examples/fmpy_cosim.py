"""Co-simulate flexarm's plant FMU and controller FMU with FMPy's own FMU3Slave (docs/fmi.md):
the stepping rule of a Gauss-Seidel master, controller first. Standalone: FMPy and numpy only.

    .venv/bin/python docs/examples/fmpy_cosim.py fmus/fmi3 10
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Slave


def instantiate(path: Path, name: str, unzipped: list[str]) -> tuple[FMU3Slave, dict[str, int], float]:
    md = read_model_description(str(path))
    unzipped.append(extract(str(path)))
    s = FMU3Slave(guid=md.guid, unzipDirectory=unzipped[-1],
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    s.instantiate()
    s.enterInitializationMode(startTime=0.0)
    s.exitInitializationMode()
    return s, {v.name: v.valueReference for v in md.modelVariables}, float(md.defaultExperiment.stepSize)


def main(folder: Path, duration_s: float) -> int:
    unzipped: list[str] = []
    plant, pv, h = instantiate(folder / "flexarm_plant.fmu", "plant", unzipped)
    ctrl, cv, _ = instantiate(folder / "flexarm_controller.fmu", "controller", unzipped)
    sample = [n for n, vr in sorted(cv.items(), key=lambda kv: kv[1]) if 1 <= vr <= 19]
    command = ["tau_Nm[0]", "tau_Nm[1]", "tau_Nm[2]", "fm_N[0]", "fm_N[1]", "uj_N"]
    worst_mm = 0.0
    for k in range(round(duration_s / h)):
        t = k * h
        ctrl.setFloat64([cv[n] for n in sample], plant.getFloat64([pv[n] for n in sample]))  # the sample of t_k
        ctrl.doStep(currentCommunicationPoint=t, communicationStepSize=h)                   # command k
        plant.setFloat64([pv[n] for n in command], ctrl.getFloat64([cv[n] for n in command]))
        plant.doStep(currentCommunicationPoint=t, communicationStepSize=h)                  # to t_k+1
        if t >= 2.0:  # after the transient, as flexarm's metrics window
            ex, ey = plant.getFloat64([pv["truth.payload_error[0]"], pv["truth.payload_error[1]"]])
            worst_mm = max(worst_mm, 1000 * (ex * ex + ey * ey) ** 0.5)
    mode = ctrl.getInt32([cv["mode"]])[0]
    print(f"{duration_s:g} s co-simulated; payload position error after 2 s at most {worst_mm:.3f} mm; mode {mode}")
    for s in (plant, ctrl):
        s.terminate()
        s.freeInstance()
    for d in unzipped:
        shutil.rmtree(d, ignore_errors=True)
    return 0 if mode == 0 else 1


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    sys.exit(main(Path(sys.argv[1]), float(sys.argv[2])))
