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
