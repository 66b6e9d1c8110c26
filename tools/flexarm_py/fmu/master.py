"""A small Gauss-Seidel co-simulation master of the plant FMU and the controller FMU, on FMPy's
own FMU2Slave / FMU3Slave (docs/fmi.md "Stepping"): each control period, the plant's sample of
t_k goes to the controller, the controller's doStep(t_k, h) gives command k, the command goes
to the plant, the plant's doStep(t_k, h) advances to t_k+1. The tests hold its commands to
`flexarm sim`'s, bit for bit; `flexarm fmu --cosim` runs it."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Callable, Optional

import numpy as np

SAMPLE_CHANNELS = 19
COMMAND = ("tau_Nm[0]", "tau_Nm[1]", "tau_Nm[2]", "fm_N[0]", "fm_N[1]", "uj_N")


def _slave(fmu: Path, version: int, name: str, tmp: Path) -> tuple[Any, Any]:
    from fmpy import extract, read_model_description

    md = read_model_description(str(fmu))
    unzip = extract(str(fmu), unzipdir=str(tmp / name))
    if version == 3:
        from fmpy.fmi3 import FMU3Slave
        s: Any = FMU3Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                           instanceName=name)
        s.instantiate()
        s.enterInitializationMode(startTime=0.0)
    else:
        from fmpy.fmi2 import FMU2Slave
        s = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName=name)
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
    return s, md


def cosimulate(plant_fmu: Path, controller_fmu: Path, version: int, duration_s: float, tmp: Path,
               plant_parameters: Optional[dict[str, float]] = None,
               progress: Optional[Callable[[int, int], None]] = None) -> dict[str, Any]:
    """Runs the pair for duration_s; the commands (ticks x 6), the samples (ticks x 19), the
    controller's modes and the wall time."""
    plant, pmd = _slave(plant_fmu, version, "plant", tmp)
    ctrl, cmd = _slave(controller_fmu, version, "controller", tmp)
    pvr = {v.name: v.valueReference for v in pmd.modelVariables}
    cvr = {v.name: v.valueReference for v in cmd.modelVariables}
    for name, value in (plant_parameters or {}).items():
        (plant.setFloat64 if version == 3 else plant.setReal)([pvr[name]], [value])
    plant.exitInitializationMode()
    ctrl.exitInitializationMode()
    get_p = plant.getFloat64 if version == 3 else plant.getReal
    set_c = ctrl.setFloat64 if version == 3 else ctrl.setReal
    get_c = ctrl.getFloat64 if version == 3 else ctrl.getReal
    set_p = plant.setFloat64 if version == 3 else plant.setReal
    get_mode = ctrl.getInt32 if version == 3 else ctrl.getInteger
    sample_vr = [v.valueReference for v in pmd.modelVariables if v.causality == "output"][:SAMPLE_CHANNELS]
    ctrl_in = [cvr[v.name] for v in pmd.modelVariables if v.valueReference in sample_vr]
    cmd_out = [cvr[n] for n in COMMAND]
    cmd_in = [pvr[n] for n in COMMAND]
    h = float(pmd.defaultExperiment.stepSize)
    n = int(round(duration_s / h))
    commands = np.zeros((n, 6))
    samples = np.zeros((n, SAMPLE_CHANNELS))
    modes = np.zeros(n, dtype=np.int32)
    t0 = time.perf_counter()
    for k in range(n):
        t = k * h
        y = get_p(sample_vr)
        samples[k] = y
        set_c(ctrl_in, y)
        ctrl.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        u = get_c(cmd_out)
        commands[k] = u
        modes[k] = get_mode([cvr["mode"]])[0]
        set_p(cmd_in, u)
        plant.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        if progress is not None and k % 1000 == 0:
            progress(k, n)
    wall = time.perf_counter() - t0
    for s in (plant, ctrl):
        s.terminate()
        s.freeInstance()
    return {"commands": commands, "samples": samples, "modes": modes, "wall_s": wall, "ticks": n, "step_s": h}
