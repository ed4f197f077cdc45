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


def _instantiate_copy(path: Path, folder: str, name: str) -> list[str]:
    """Instantiate the FMU unpacked in ``folder``; return what it logged, with ``"instantiated"`` last if it
    was (the instance is freed again)."""
    from auv_cosim.fmi import make_callbacks

    md = read_model_description(str(path))
    messages: list[str] = []
    callbacks = make_callbacks(name, lambda inst, status, cat, msg: messages.append(msg))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=name)
    try:
        fmu.instantiate(callbacks=callbacks, loggingOn=True)
    except Exception:
        return messages
    fmu.freeInstance()
    return [*messages, "instantiated"]


def load_after_an_edited_copy(path: Path) -> str:
    """Load the FMU from a folder whose auvsim_vehicle was edited, then an unedited copy in the same process;
    return what happened to each (the second must refuse to mix the two)."""
    first = extract(str(path))
    with open(Path(first) / "resources" / "auvsim_vehicle" / "dynamics.py", "a", encoding="utf-8") as f:
        f.write("\n# edited after unpacking\n")
    one = _instantiate_copy(path, first, "edited")
    two = _instantiate_copy(path, extract(str(path)), "unedited")
    return repr({"edited": one[-1], "unedited": " ".join(two)})


def load_three_copies(path: Path) -> str:
    """Load three unpacked copies of the FMU in one process; return which folders the entry checks hashed
    and whether pythonfmu's builder was imported."""
    import sys

    folders = [str(extract(str(path))) for _ in range(3)]
    results = [_instantiate_copy(path, folder, f"copy{i}")[-1] for i, folder in enumerate(folders)]
    helpers = [m for name, m in sys.modules.items() if name.startswith("_auvsim_entry_")]
    hashed = sorted(str(Path(folder).relative_to(folders[0])) if folder.startswith(folders[0]) else folder
                    for helper in helpers for folder in helper._DIGESTS)
    import pythonfmu  # only now: the copy the FMUs loaded (imported before, it would be the installed one)

    return repr({"results": results, "helpers": len(helpers), "hashed": hashed,
                 "builder imported": "pythonfmu.builder" in sys.modules,
                 "pythonfmu from the FMU": pythonfmu.__file__.startswith(folders[0]),
                 "FmuBuilder": pythonfmu.FmuBuilder.__module__})
