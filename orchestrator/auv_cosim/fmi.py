"""Small helpers over fmpy's FMI 2.0 bindings shared by the master, the tools and the tests."""
from __future__ import annotations

import atexit
import hashlib
import os
import shutil
from collections.abc import Callable
from ctypes import byref
from pathlib import Path

from fmpy.fmi2 import (
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)

STATUS_NAMES = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")

#: ``log(instance, status, category, message)``
LogFunction = Callable[[str, int, str, str], None]

# fmpy's native proxy, which formats the FMU's variadic message, keeps one Python logger for the whole
# process: the last one installed receives every FMU's messages. Messages are therefore routed here by the
# instance name the FMU reports with each message.
_SINKS: dict[str, LogFunction] = {}


def _route(env, instance, status, category, message):  # noqa: ARG001 (C signature)
    name = (instance or b"").decode("utf-8", "replace")
    sink = _SINKS.get(name)
    if sink is not None:
        sink(name, int(status), (category or b"").decode("utf-8", "replace"),
             (message or b"").decode("utf-8", "replace"))


def make_callbacks(instance: str, log: LogFunction) -> fmi2CallbackFunctions:
    """FMI 2.0 callbacks for the FMU instance named ``instance``: its messages go to ``log``.

    Keep the returned object alive as long as the FMU instance: it owns the C function pointers. Instance
    names must be unique among the FMU instances alive in the process.
    """
    from fmpy import calloc, free
    from fmpy.logging import addLoggerProxy

    _SINKS[instance] = log
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(_route)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    addLoggerProxy(byref(callbacks))
    return callbacks


def forget_instance(instance: str) -> None:
    """Stop routing messages to a freed instance."""
    _SINKS.pop(instance, None)


# FMUs unpacked in this process, by the SHA-256 of the file. pythonfmu FMUs import their Python packages from
# the first copy unpacked in a process (one interpreter for all of them), so that copy must outlive every later
# instance: it cannot be deleted when its instance is freed. Unpacking every FMU anew for each run therefore
# left about 0.9 MB per FMU and run in the temporary folder (2.7 MB a run of the paper's system; a study of
# 1000 runs, 2.7 GB). Each distinct FMU is now unpacked once per process and removed when the process exits.
_UNPACKED: dict[str, str] = {}


def file_sha256(path: str | Path) -> str:
    """SHA-256 of a file's bytes, as hex."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def unpack_once(fmu: str | Path) -> str:
    """The folder ``fmu`` is unpacked in, unpacking it only if no FMU with the same bytes was unpacked in this
    process before (instances of one FMU then share one unpacked copy, and one shared library)."""
    from fmpy import extract

    key = file_sha256(fmu)
    folder = _UNPACKED.get(key)
    if folder is None or not os.path.isdir(folder):
        if not _UNPACKED:
            atexit.register(_remove_unpacked)
        folder = _UNPACKED[key] = extract(str(fmu))
    return folder


def _remove_unpacked() -> None:
    for folder in _UNPACKED.values():
        shutil.rmtree(folder, ignore_errors=True)
