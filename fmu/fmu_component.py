"""FMI 2.0 / 3.0 Co-Simulation FMUs as master components, through fmpy's ``FMU2Slave`` / ``FMU3Slave``.

Transfers are vectorised: at bind time the connected value references are grouped by FMI type into
preallocated ctypes arrays; one ``fmi2GetReal`` / ``fmi3GetFloat64`` (etc.) call per type moves all of
them, and numpy views of those arrays avoid per-scalar Python work. The raw C functions are called
directly (their status checked here), not fmpy's wrappers.

Lifecycle of one run: extract to a temporary directory, instantiate, (FMI 2: setupExperiment), set
parameters / start values, enter initialisation, exchange, exit initialisation, doStep..., terminate,
freeInstance, free the library, remove the directory. Teardown runs on failures too; after an error
status only ``freeInstance`` is called (as the FMI state machines require), after ``fatal`` nothing.
"""

from __future__ import annotations

import collections
import ctypes
import os
import pathlib
import shutil
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .components import Channel, Component
from .errors import CosimError, TopologyError

__all__ = ["FMUComponent"]

_STATUS = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]

# FMI type -> (type class, FMI 2 function suffix)
_FMI2_TYPES = {"Real": ("Real", "Real"), "Integer": ("Integer", "Integer"),
               "Enumeration": ("Integer", "Integer"), "Boolean": ("Boolean", "Boolean")}
_FMI3_CLASS = {"Float64": "Real", "Float32": "Real", "Boolean": "Boolean", "Enumeration": "Integer",
               **{t: "Integer" for t in ("Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64")}}


def _ctype(fmi_major: int, fmi_type: str):
    if fmi_major == 2:
        return {"Real": ctypes.c_double, "Integer": ctypes.c_int, "Enumeration": ctypes.c_int,
                "Boolean": ctypes.c_int}[fmi_type]
    from fmpy import fmi3

    return getattr(fmi3, "fmi3Int64" if fmi_type == "Enumeration" else f"fmi3{fmi_type}")


def _suffix(fmi_major: int, fmi_type: str) -> str:
    if fmi_major == 2:
        return _FMI2_TYPES[fmi_type][1]
    return "Int64" if fmi_type == "Enumeration" else fmi_type


class _Group:
    """Value references of one FMI type with their positions in the master's vector."""

    __slots__ = ("get", "set", "vrs", "n", "values", "view", "pos", "name")

    def __init__(self, fmu, major: int, fmi_type: str, vrs: Sequence[int], pos: Sequence[int]) -> None:
        suffix = _suffix(major, fmi_type)
        prefix = f"fmi{major}"
        self.name = f"{prefix}Get{suffix}"
        self.get = getattr(fmu.dll, f"{prefix}Get{suffix}")
        self.set = getattr(fmu.dll, f"{prefix}Set{suffix}")
        vr_t = ctypes.c_uint
        self.n = len(vrs)
        self.vrs = (vr_t * self.n)(*vrs)
        self.values = (_ctype(major, fmi_type) * self.n)()
        self.view = np.ctypeslib.as_array(self.values)
        self.pos = np.asarray(pos, dtype=np.intp)


class FMUComponent(Component):
    """An FMI 2.0 or 3.0 Co-Simulation FMU as a component.

    Parameters
    ----------
    name : str
        Component name (no ``.``).
    path : path-like
        The ``.fmu`` file.
    step : float, optional
        Own communication step h, s, a divisor of the master's macro step; ``None``: the macro step.
    parameters : mapping, optional
        Variable name -> value (float, int or bool; or ``(value, unit)`` with the variable's own
        unit, no conversion), set before initialisation: parameters and start values of inputs or
        states alike.

    Attributes
    ----------
    model_description : fmpy.model_description.ModelDescription
    fmi_version : {"2.0", "3.0"}
    channels, feedthrough : see :class:`fmu.components.Component`. Output dependencies come from
        ``ModelStructure`` (no ``dependencies`` attribute = depends on every input).

    Raises
    ------
    TopologyError
        Not a Co-Simulation FMU, FMI 1.0, unknown parameter name, or a value of the wrong type.
    """

    def __init__(
        self,
        name: str,
        path: str | os.PathLike,
        *,
        step: float | None = None,
        parameters: Mapping[str, Any] | None = None,
    ) -> None:
        from fmpy import read_model_description

        super().__init__(name, step=step)
        self.path = pathlib.Path(path).absolute()
        if not self.path.is_file():
            raise TopologyError(f"FMU file not found: {self.path}", component=name)
        try:
            md = read_model_description(str(self.path), validate=False)
        except Exception as exc:  # noqa: BLE001 -- fmpy raises bare Exception on bad files
            raise TopologyError(f"cannot read the model description of {self.path}: {exc}",
                                component=name) from exc
        if md.fmiVersion not in ("2.0", "3.0"):
            raise TopologyError(f"only FMI 2.0 and 3.0 are supported, {self.path.name} is FMI {md.fmiVersion}",
                                component=name)
        if md.coSimulation is None:
            raise TopologyError(f"{self.path.name} has no Co-Simulation interface", component=name)
        self.model_description = md
        self.fmi_version = md.fmiVersion
        self._major = int(md.fmiVersion[0])
        self._vars = {}
        for v in md.modelVariables:
            if self._major == 3 and getattr(v, "dimensions", None):
                continue  # array variables are not connectable here
            self._vars[v.name] = v
            if self._major == 2:
                cls = _FMI2_TYPES.get(v.type, (v.type, None))[0]
            else:
                cls = _FMI3_CLASS.get(v.type, v.type)
            unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None)
            causality = v.causality if v.causality in ("input", "output", "parameter", "local") else "other"
            self.channels[v.name] = Channel(v.name, causality, cls, unit)
        inputs = frozenset(n for n, c in self.channels.items() if c.causality == "input")
        for u in md.outputs:
            deps = inputs if u.dependencies is None else frozenset(
                d.name for d in u.dependencies if d.name in inputs)
            self.feedthrough[u.variable.name] = deps
        self.parameters: dict[str, Any] = {}
        for k, value in (parameters or {}).items():
            self.parameters[k] = self._check_value(k, value)
        self._fmu = None
        self._unzip: str | None = None
        self._log: collections.deque[str] = collections.deque(maxlen=20)
        self._fatal = False
        self._initialized = False
        self._in_groups: list[_Group] = []
        self._read_groups: list[_Group] = []
        self._bind([], [])

    def _check_value(self, k: str, value: Any) -> Any:
        var = self._vars.get(k)
        if var is None:
            import difflib

            close = difflib.get_close_matches(k, list(self._vars), n=3)
            raise TopologyError(f"{self.path.name} has no variable {k!r}" +
                                (f"; close matches: {', '.join(close)}" if close else ""), component=self.name)
        if isinstance(value, tuple):
            value, unit = value
            if unit != self.channels[k].unit:
                raise TopologyError(f"parameter {k!r}: unit {unit!r} given, the variable's unit is "
                                    f"{self.channels[k].unit!r} (no conversion)", component=self.name)
        cls = self.channels[k].type
        ok = {"Real": isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool),
              "Integer": isinstance(value, int | np.integer) and not isinstance(value, bool),
              "Boolean": isinstance(value, bool | np.bool_)}.get(cls, isinstance(value, str))
        if not ok:
            raise TopologyError(f"parameter {k!r} is {cls} ({var.type}); got {type(value).__name__} {value!r}",
                                component=self.name)
        return value

    # ---- status and logging ------------------------------------------------------------------
    def _fail(self, function: str, status: int, t: float | None) -> None:
        label = _STATUS[status] if 0 <= status < len(_STATUS) else str(status)
        if status == 4:
            self._fatal = True
        log = f"; FMU log: {' | '.join(self._log)}" if self._log else ""
        raise CosimError(f"{function} returned fmi{self._major}{label}{log}", component=self.name, time=t)

    def _logger2(self, env, instance, status, category, message) -> None:
        self._log.append(f"[{_STATUS[status] if 0 <= status < 6 else status}] "
                         f"{(message or b'').decode(errors='replace')}")

    def _logger3(self, env, status, category, message) -> None:
        self._log.append(f"[{_STATUS[status] if 0 <= status < 6 else status}] "
                         f"{(message or b'').decode(errors='replace')}")

    # ---- protocol ------------------------------------------------------------------------------
    def _groups(self, names: Sequence[str]) -> list[tuple[str, list[int], list[int]]]:
        by_type: dict[str, tuple[list[int], list[int]]] = {}
        for i, n in enumerate(names):
            v = self._vars[n]
            if self.channels[n].type not in ("Real", "Integer", "Boolean"):
                raise TopologyError(f"variable {n!r} of type {v.type} cannot be transferred", component=self.name)
            vrs, pos = by_type.setdefault(v.type, ([], []))
            vrs.append(v.valueReference)
            pos.append(i)
        return [(t, vrs, pos) for t, (vrs, pos) in by_type.items()]

    def _bind(self, inputs: Sequence[str], reads: Sequence[str]) -> None:
        self._bound = (list(inputs), list(reads))
        self._n_in, self._n_read = len(inputs), len(reads)
        self._in_plan = self._groups(inputs)
        self._read_plan = self._groups(reads)

    def _setup(self, start_time: float, stop_time: float) -> None:
        import fmpy
        from fmpy.fmi2 import FMU2Slave
        from fmpy.fmi3 import FMU3Slave

        md = self.model_description
        self._log.clear()
        self._fatal = False
        self._initialized = False
        self._unzip = fmpy.extract(str(self.path))
        kw = dict(guid=md.guid, unzipDirectory=self._unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName=self.name)
        t = start_time
        try:
            if self._major == 2:
                from fmpy import calloc, free
                from fmpy.fmi2 import (
                    fmi2CallbackAllocateMemoryTYPE,
                    fmi2CallbackFreeMemoryTYPE,
                    fmi2CallbackFunctions,
                    fmi2CallbackLoggerTYPE,
                )

                fmu = self._fmu = FMU2Slave(**kw)
                cb = fmi2CallbackFunctions()
                cb.logger = fmi2CallbackLoggerTYPE(self._logger2)
                cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
                cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
                try:
                    from fmpy.logging import addLoggerProxy

                    addLoggerProxy(ctypes.byref(cb))  # formats the FMU's printf-style messages
                except Exception:  # noqa: BLE001,S110 -- raw messages are still logged
                    pass
                self._callbacks = cb
                fmu.instantiate(callbacks=cb)
                fmu.setupExperiment(startTime=start_time, stopTime=stop_time)
                self._apply_parameters()
                fmu.enterInitializationMode()
            else:
                fmu = self._fmu = FMU3Slave(**kw)
                fmu.instantiate(logMessage=self._logger3)
                self._apply_parameters()
                fmu.enterInitializationMode(startTime=start_time, stopTime=stop_time)
        except CosimError:
            raise
        except Exception as exc:  # noqa: BLE001 -- fmpy raises bare Exception / FMICallException
            status = getattr(exc, "status", None)
            if status == 4:
                self._fatal = True
            log = f"; FMU log: {' | '.join(self._log)}" if self._log else ""
            raise CosimError(f"initialisation failed: {exc}{log}", component=self.name, time=t) from exc
        self._make_groups()

    def _apply_parameters(self) -> None:
        fmu = self._fmu
        for k, value in self.parameters.items():
            if isinstance(value, tuple):
                value = value[0]
            v = self._vars[k]
            if self._major == 2:
                setter = {"Real": fmu.setReal, "Integer": fmu.setInteger, "Enumeration": fmu.setInteger,
                          "Boolean": fmu.setBoolean, "String": fmu.setString}[v.type]
            else:
                setter = getattr(fmu, "setInt64" if v.type == "Enumeration" else f"set{v.type}")
            setter([v.valueReference], [value])

    def _make_groups(self) -> None:
        fmu = self._fmu
        self._in_groups = [_Group(fmu, self._major, t, vrs, pos) for t, vrs, pos in self._in_plan]
        self._read_groups = [_Group(fmu, self._major, t, vrs, pos) for t, vrs, pos in self._read_plan]
        # a single float64 read group in natural order: return its numpy view directly
        g = self._read_groups
        self._read_direct = (len(g) == 1 and g[0].view.dtype == np.float64
                             and np.array_equal(g[0].pos, np.arange(self._n_read)))
        self._read_buf = np.zeros(self._n_read)
        gi = self._in_groups
        self._in_direct = len(gi) == 1 and np.array_equal(gi[0].pos, np.arange(self._n_in))
        self._inst = fmu.component
        if self._major == 2:
            self._dostep = fmu.dll.fmi2DoStep
        else:
            self._dostep = fmu.dll.fmi3DoStep
            from fmpy.fmi3 import fmi3Boolean, fmi3Float64

            self._flags = [fmi3Boolean() for _ in range(3)]
            self._last = fmi3Float64()
            self._flag_refs = [ctypes.byref(f) for f in self._flags] + [ctypes.byref(self._last)]

    def _exit_init(self) -> None:
        fmu = self._fmu
        try:
            fmu.exitInitializationMode()
            if self._major == 3:
                pass  # FMI 3 Co-Simulation enters Step Mode on exitInitializationMode
        except Exception as exc:  # noqa: BLE001
            status = getattr(exc, "status", 3)
            self._fail("exitInitializationMode", status, None)
        self._initialized = True

    def _set(self, values: np.ndarray) -> None:
        inst = self._inst
        for g in self._in_groups:
            if self._in_direct:
                g.view[:] = values
            else:
                g.view[:] = values[g.pos]
            st = g.set(inst, g.vrs, g.n, g.values) if self._major == 2 else g.set(inst, g.vrs, g.n, g.values, g.n)
            if st > 1:
                self._fail(g.name.replace("Get", "Set"), st, None)

    def _get(self, t: float) -> np.ndarray:
        inst = self._inst
        for g in self._read_groups:
            st = g.get(inst, g.vrs, g.n, g.values) if self._major == 2 else g.get(inst, g.vrs, g.n, g.values, g.n)
            if st > 1:
                self._fail(g.name, st, t)
        if self._read_direct:
            return self._read_groups[0].view
        buf = self._read_buf
        for g in self._read_groups:
            buf[g.pos] = g.view
        return buf

    def _do_step(self, t: float, h: float) -> None:
        self._advance_n(t, h, 1)

    def _advance(self, t: float, H: float) -> None:
        self._advance_n(t, self._h, self._n_sub)

    def _advance_n(self, t: float, h: float, n: int) -> None:
        do = self._dostep
        inst = self._inst
        if self._major == 2:
            for j in range(n):
                st = do(inst, t + j * h, h, 1)
                if st > 1:
                    self._fail("fmi2DoStep", st, t + j * h)
        else:
            r = self._flag_refs
            terminate = self._flags[1]
            for j in range(n):
                st = do(inst, t + j * h, h, True, r[0], r[1], r[2], r[3])
                if st > 1:
                    self._fail("fmi3DoStep", st, t + j * h)
                if terminate.value:
                    raise CosimError("the FMU requested termination (fmi3DoStep terminateSimulation)",
                                     component=self.name, time=t + j * h)

    def _teardown(self, *, failed: bool) -> None:
        fmu, self._fmu = self._fmu, None
        self._in_groups = self._read_groups = []
        try:
            if fmu is not None and not self._fatal and getattr(fmu, "component", None):
                try:
                    if not failed and self._initialized:
                        fmu.terminate()
                finally:
                    fmu.freeInstance()
            if fmu is not None:
                fmu.freeLibrary()
        finally:
            unzip, self._unzip = self._unzip, None
            if unzip:
                shutil.rmtree(unzip, ignore_errors=True)

    # ---- state for rollback ----------------------------------------------------------------------
    def _require_instance(self):
        if self._fmu is None:
            raise CosimError("the FMU is not instantiated (state access is only possible during a run)",
                             component=self.name)
        return self._fmu

    def get_state(self) -> bytes:
        """Serialized FMU state (``fmi?GetFMUstate`` + ``SerializeFMUstate``), during a run.

        Returns
        -------
        bytes
            Opaque state, restorable with :meth:`set_state` on this FMU.

        Raises
        ------
        CosimError
            Not running, or the FMU cannot get/serialize its state.
        """
        fmu = self._require_instance()
        try:
            s = fmu.getFMUState()
            try:
                return fmu.serializeFMUState(s)
            finally:
                fmu.freeFMUState(s)
        except Exception as exc:  # noqa: BLE001
            raise CosimError(f"getting the FMU state failed: {exc}", component=self.name) from exc

    def set_state(self, state: bytes) -> None:
        """Restore a state returned by :meth:`get_state`; raises CosimError on failure."""
        fmu = self._require_instance()
        try:
            if self._major == 2:
                s = fmu.deSerializeFMUstate(state)
            else:
                s = fmu.deserializeFMUState(state)
            try:
                fmu.setFMUState(s)
            finally:
                fmu.freeFMUState(s)
        except Exception as exc:  # noqa: BLE001
            raise CosimError(f"restoring the FMU state failed: {exc}", component=self.name) from exc
