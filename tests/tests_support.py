"""Helpers for tests that need more than the fixtures in conftest.py."""
from __future__ import annotations

from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave


def instantiate_many(path: Path, n: int) -> int:
    """Instantiate, initialize, step and free the FMU ``n`` times from one unzipped folder; return the count."""
    md = read_model_description(str(path))
    folder = extract(str(path))
    done = 0
    for i in range(n):
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier,
                        instanceName=f"instance{i}")
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        fmu.doStep(0.0, 0.01)
        fmu.terminate()
        fmu.freeInstance()
        done += 1
    return done


def fail_initialization_many(path: Path, n: int, parameter: str, value) -> int:
    """Instantiate the FMU ``n`` times with an invalid parameter, so that initialization raises in Python;
    return how many times initialization failed. The garbage collector runs after each instance."""
    import gc

    from fmpy.fmi1 import FMICallException

    md = read_model_description(str(path))
    folder = extract(str(path))
    variable = next(v for v in md.modelVariables if v.name == parameter)
    failed = 0
    for i in range(n):
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier,
                        instanceName=f"bad{i}")
        fmu.instantiate()
        setter = {"Real": fmu.setReal, "Integer": fmu.setInteger, "String": fmu.setString}[variable.type]
        setter([variable.valueReference], [value])
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        try:
            fmu.exitInitializationMode()
        except FMICallException:
            failed += 1
        fmu.freeInstance()
        gc.collect()
    return failed


def reload_after_the_first_copy_is_deleted(path: Path) -> str:
    """Run an FMU from one unpacked folder, delete the folder, then instantiate, initialize and step a second
    unpacked copy in the same process; return its error messages, or "stepped" and where its package came from."""
    import shutil
    import sys

    from auv_cosim.fmi import make_callbacks

    md = read_model_description(str(path))
    first = extract(str(path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=first, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="first")
    fmu.instantiate()
    fmu.freeInstance()
    shutil.rmtree(first)
    messages: list[str] = []
    callbacks = make_callbacks("second", lambda inst, status, cat, msg: messages.append(msg))
    folder = extract(str(path))
    second = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier,
                       instanceName="second")
    try:
        second.instantiate(callbacks=callbacks)
        second.setupExperiment(startTime=0.0)
        second.enterInitializationMode()
        second.exitInitializationMode()  # reads the vehicle's parameter file from the package folder
        second.doStep(0.0, 0.01)
    except Exception as exc:
        return f"{exc}: " + " ".join(messages)
    second.terminate()
    second.freeInstance()
    origin = sys.modules["auvsim_vehicle"].__file__
    return "stepped, from the second copy" if origin.startswith(str(folder)) else f"stepped, from {origin}"
