"""The raw FMI calls of :class:`fmu.fmu_component.FMUComponent`: typed value-reference groups, C functions
without argument conversion, and the FMI 2 log dispatcher.

- :class:`TypeGroup` -- the value references of one FMI type in a preallocated ctypes array with a numpy
  view, and the prebuilt argument tuple of its get / set functions.
- :func:`raw_function` -- a C function of the FMU's library as a prototype without ``argtypes`` (every
  argument passed as a prebuilt ctypes object; returns the status).
- :func:`ctype_of`, :func:`function_suffix`, :data:`FMI2_TYPES`, :data:`FMI3_CLASS`,
  :data:`STATUS_NAMES` -- the FMI types as ctypes and function names.
- FMI 2 logging: fmpy's native logger proxy keeps *one* process-wide target, so every FMU gets the same
  dispatcher as its logger and its own ``componentEnvironment`` (a number, :func:`route_fmi2_logs`); the
  dispatcher hands each message to the component that number belongs to (falling back on the instance
  name when an FMU passes no environment). :func:`fmi2_logger_callbacks` builds the callbacks. fmpy's own
  logging is kept: a message no component of ours claims is passed on to fmpy's printer, and when the last
  route ends (the run's FMUs are freed) fmpy's process-wide target is set back to fmpy's printer, so that
  ``fmpy.simulate_fmu`` after a run prints an FMU's messages as it does without us.
"""

from __future__ import annotations

import ctypes
import itertools
import weakref
from collections.abc import Sequence

import numpy as np

__all__ = ["STATUS_NAMES", "FMI2_TYPES", "FMI3_CLASS", "ctype_of", "function_suffix", "raw_function", "TypeGroup",
           "route_fmi2_logs", "drop_fmi2_logs", "fmi2_logger_callbacks"]

STATUS_NAMES = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]

# FMI type -> (type class, FMI 2 function suffix)
FMI2_TYPES = {"Real": ("Real", "Real"), "Integer": ("Integer", "Integer"),
               "Enumeration": ("Integer", "Integer"), "Boolean": ("Boolean", "Boolean")}
FMI3_CLASS = {"Float64": "Real", "Float32": "Real", "Boolean": "Boolean", "Enumeration": "Integer",
               **{t: "Integer" for t in ("Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64")}}


def ctype_of(fmi_major: int, fmi_type: str):
    if fmi_major == 2:
        return {"Real": ctypes.c_double, "Integer": ctypes.c_int, "Enumeration": ctypes.c_int,
                "Boolean": ctypes.c_int}[fmi_type]
    from fmpy import fmi3

    return getattr(fmi3, "fmi3Int64" if fmi_type == "Enumeration" else f"fmi3{fmi_type}")


def function_suffix(fmi_major: int, fmi_type: str) -> str:
    if fmi_major == 2:
        return FMI2_TYPES[fmi_type][1]
    return "Int64" if fmi_type == "Enumeration" else fmi_type


_RAW = ctypes.CFUNCTYPE(ctypes.c_int)  # int f(...): no argtypes, every argument passed as a ctypes object


def raw_function(dll, name: str):
    """The C function ``name`` of ``dll`` as a prototype without argument conversion (returns the status)."""
    return _RAW(ctypes.cast(getattr(dll, name), ctypes.c_void_p).value)


class TypeGroup:
    """Value references of one FMI type with their positions in the master's vector.

    ``args`` is the prebuilt argument tuple of the get/set functions: (instance, vrs, nvr, values) for
    FMI 2, with nValues appended for FMI 3.
    """

    __slots__ = ("get", "set", "vrs", "n", "values", "view", "pos", "name", "args", "ctype", "major")

    def __init__(self, fmu, major: int, fmi_type: str, vrs: Sequence[int], pos: Sequence[int]) -> None:
        suffix = function_suffix(major, fmi_type)
        prefix = f"fmi{major}"
        self.name = f"{prefix}Get{suffix}"
        self.get = raw_function(fmu.dll, f"{prefix}Get{suffix}")
        self.set = raw_function(fmu.dll, f"{prefix}Set{suffix}")
        self.major = major
        self.n = len(vrs)
        self.vrs = (ctypes.c_uint * self.n)(*vrs)
        self.ctype = ctype_of(major, fmi_type)
        self.values = (self.ctype * self.n)()
        self.view = np.ctypeslib.as_array(self.values)
        self.pos = np.asarray(pos, dtype=np.intp)
        self.args = self.make_args(ctypes.c_void_p(fmu.component), self.values)

    def make_args(self, inst: ctypes.c_void_p, values) -> tuple:
        n = ctypes.c_size_t(self.n)
        return (inst, self.vrs, n, values) if self.major == 2 else (inst, self.vrs, n, values, n)


# ---- FMI 2 logging: one dispatcher for every FMU (fmpy's proxy keeps a single target) -------------
_ROUTES: dict[int, weakref.ref] = {}
_ENV_IDS = itertools.count(1)


def route_fmi2_logs(component) -> int:
    """A new environment number whose log messages go to ``component._record_log(status, message)``.

    The component is held weakly; :func:`drop_fmi2_logs` ends the route.
    """
    env_id = next(_ENV_IDS)
    _ROUTES[env_id] = weakref.ref(component)
    return env_id


def drop_fmi2_logs(env_id: int) -> None:
    """End the route of ``env_id`` (nothing if there is none); after the last one, fmpy's logger is restored."""
    _ROUTES.pop(env_id, None)
    for key in [k for k, ref in _ROUTES.items() if ref() is None]:
        del _ROUTES[key]
    if not _ROUTES and _DISPATCH2 is not None:
        _restore_fmpy_logger()


_DISPATCH2 = None  # the fmi2CallbackLoggerTYPE of _dispatch2, made on first use, never freed
_FMPY_TARGET: list = []  # fmpy's printer as the proxy's target, set back by _restore_fmpy_logger (kept alive)


def _fmpy_print(env, instance, status, category, message) -> None:
    """fmpy's default FMI 2 logger (prints ``[STATUS] message``)."""
    from fmpy.fmi1 import printLogMessage

    printLogMessage(env, instance, status, category, message)


def _restore_fmpy_logger() -> None:
    """Point fmpy's native logger proxy (one target per process) back at fmpy's printer, which is where
    ``fmpy.fmi2.defaultCallbacks`` (the callbacks of an FMU fmpy instantiates without a logger) leads."""
    try:
        from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
        from fmpy.logging import addLoggerProxy

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(_fmpy_print)
        addLoggerProxy(ctypes.byref(cb))  # the target is now the printer; cb keeps its callback alive
        _FMPY_TARGET[:] = [cb]
    except Exception:  # noqa: BLE001,S110 -- no proxy library: fmpy's defaults never went through it
        pass


def _dispatch2(env, instance, status, category, message) -> None:
    ref = _ROUTES.get(env or 0)
    comp = None if ref is None else ref()
    if comp is None:  # an FMU that does not pass its environment back: match the instance name
        name = (instance or b"").decode(errors="replace")
        live = [c for c in (r() for r in list(_ROUTES.values())) if c is not None and c.name == name]
        comp = live[0] if len(live) == 1 else None
    if comp is not None:
        comp._record_log(status, message)
    else:  # not an FMU of ours (one fmpy runs itself meanwhile): fmpy's own printer, as without us
        _fmpy_print(env, instance, status, category, message)


def fmi2_logger_callbacks(env_id: int):
    """fmi2CallbackFunctions whose logger is the dispatcher and whose environment is ``env_id``."""
    global _DISPATCH2
    from fmpy import calloc, free
    from fmpy.fmi2 import (
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
    )

    if _DISPATCH2 is None:
        _DISPATCH2 = fmi2CallbackLoggerTYPE(_dispatch2)
    cb = fmi2CallbackFunctions()
    cb.logger = _DISPATCH2
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    cb.componentEnvironment = ctypes.c_void_p(env_id)
    try:
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(ctypes.byref(cb))  # formats the FMU's printf-style messages, then calls _DISPATCH2
    except Exception:  # noqa: BLE001,S110 -- raw (unformatted) messages are still logged
        pass
    return cb
