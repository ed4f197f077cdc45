"""Small helpers over fmpy's FMI 2.0 bindings shared by the master, the tools and the tests."""
from __future__ import annotations

from collections.abc import Callable
from ctypes import byref

from fmpy.fmi2 import (
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)

STATUS_NAMES = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")

#: ``log(instance, status, category, message)``
LogFunction = Callable[[str, int, str, str], None]


def make_callbacks(log: LogFunction) -> fmi2CallbackFunctions:
    """FMI 2.0 callbacks whose logger hands each (formatted) FMU message to ``log``.

    Keep the returned object alive as long as the FMU instance: it owns the C function pointers.
    """
    from fmpy import calloc, free

    def logger(env, instance, status, category, message):  # noqa: ARG001 (C signature)
        log(
            (instance or b"").decode("utf-8", "replace"),
            int(status),
            (category or b"").decode("utf-8", "replace"),
            (message or b"").decode("utf-8", "replace"),
        )

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    from fmpy.logging import addLoggerProxy

    addLoggerProxy(byref(callbacks))
    return callbacks
