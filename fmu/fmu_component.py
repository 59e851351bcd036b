"""FMI 2.0 / 3.0 Co-Simulation FMUs as master components, through fmpy's ``FMU2Slave`` / ``FMU3Slave``.

Transfers are vectorised: at bind time the connected value references are grouped by FMI type into
preallocated ctypes arrays; one ``fmi2GetReal`` / ``fmi3GetFloat64`` (etc.) call per type moves all of
them, and numpy views of those arrays avoid per-scalar Python work. The raw C functions are called
directly (their status checked here), not fmpy's wrappers, through prototypes without ``argtypes`` and
with every argument prebuilt as a ctypes object (:mod:`fmu.fmi_calls`). When
an FMU's Real inputs all come, in order, from one contiguous run of another component's reads, the
``fmi2SetReal`` / ``fmi3SetFloat64`` call reads them in place from that component's array (no copy).

Logging (FMI 2): the FMU's printf-style messages are formatted by fmpy's native logger proxy, which
keeps *one* process-wide target. So every FMU gets the same module-level dispatcher as its logger and
its own ``componentEnvironment`` (a number), and the dispatcher hands each message to the component
that number belongs to (falling back on the instance name when an FMU passes no environment). The
last messages are in :attr:`FMUComponent.log` and in the reason of a failure's :class:`CosimError`.

Termination: ``fmi2DoStep`` returning ``fmi2Discard`` with ``fmi2GetBooleanStatus(fmi2Terminated)``
true, or ``fmi3DoStep`` setting ``terminateSimulation`` (status OK, Warning or Discard), raises
:class:`fmu.components.StopRequest` with the FMU's last successful time; the master ends the run
normally. A discard without termination is a failure (steps are not retried).

Array variables (FMI 3 ``<Dimension>``) are not supported: they are not channels, and naming one
raises a :class:`TopologyError` that says it is an array and gives its shape.

Lifecycle of one run: extract to a temporary directory, instantiate, (FMI 2: setupExperiment), set
parameters / start values, enter initialisation, exchange, exit initialisation, doStep..., terminate,
freeInstance, free the library, remove the directory. Teardown runs on failures too; after an error
status only ``freeInstance`` is called (as the FMI state machines require), after ``fatal`` nothing.
"""

from __future__ import annotations

import collections
import ctypes
import functools
import os
import pathlib
import shutil
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .components import Channel, Component, Op, Part, StopRequest
from .errors import CosimError, TopologyError
from .fmi_calls import (
    FMI2_TYPES,
    FMI3_CLASS,
    STATUS_NAMES,
    TypeGroup,
    drop_fmi2_logs,
    fmi2_logger_callbacks,
    raw_function,
    route_fmi2_logs,
)

__all__ = ["FMUComponent"]

_N_LOG = 3  # log messages quoted in a failure's reason (all of the last 20 are in FMUComponent.log)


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
    log : tuple of str
        The FMU's last log messages (property).

    Raises
    ------
    TopologyError
        Not a Co-Simulation FMU, FMI 1.0, unknown parameter name, a value of the wrong type, or an
        FMI 3 array variable named as a parameter.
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
        self._arrays: dict[str, tuple[int, ...] | None] = {}
        for v in md.modelVariables:
            if self._major == 3 and getattr(v, "dimensions", None):
                self._arrays[v.name] = getattr(v, "shape", None) or None  # not supported: named in errors
                continue
            self._vars[v.name] = v
            if self._major == 2:
                cls = FMI2_TYPES.get(v.type, (v.type, None))[0]
            else:
                cls = FMI3_CLASS.get(v.type, v.type)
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
        self._in_groups: list[TypeGroup] = []
        self._read_groups: list[TypeGroup] = []
        self._bind([], [])

    def _array_error(self, name: str) -> TopologyError:
        shape = self._arrays[name]
        what = f"shape {shape}" if shape else "shape unknown"
        return TopologyError(f"{self.path.name}: {name!r} is an FMI 3 array variable ({what}); array "
                             "variables are not supported (they cannot be connected, recorded or set)",
                             component=self.name)

    def resolve(self, signal: str) -> tuple[tuple[str, ...], bool]:
        """As :meth:`fmu.components.Component.resolve`; an array variable raises a TopologyError naming it."""
        if signal not in self.channels:
            base = signal.split("[", 1)[0]
            if base in self._arrays:
                raise self._array_error(base)
        return super().resolve(signal)

    @property
    def log(self) -> tuple[str, ...]:
        """The FMU's last log messages (at most 20, oldest first, ``"[Status] text"``) of the current or last run."""
        return tuple(self._log)

    def _check_value(self, k: str, value: Any) -> Any:
        if k in self._arrays:
            raise self._array_error(k)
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
    def _log_tail(self) -> str:
        tail = list(self._log)[-_N_LOG:]
        return f"; FMU log: {' | '.join(tail)}" if tail else ""

    def _fail(self, function: str, status: int, t: float | None) -> None:
        label = STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else str(status)
        if status == 4:
            self._fatal = True
        raise CosimError(f"{function} returned fmi{self._major}{label}{self._log_tail()}", component=self.name,
                         time=t)

    def _record_log(self, status, message) -> None:
        self._log.append(f"[{STATUS_NAMES[status] if 0 <= status < 6 else status}] "
                         f"{(message or b'').decode(errors='replace')}")

    def _logger3(self, env, status, category, message) -> None:
        self._record_log(status, message)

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
                fmu = self._fmu = FMU2Slave(**kw)
                self._env_id = route_fmi2_logs(self)
                cb = self._callbacks = fmi2_logger_callbacks(self._env_id)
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
        self._in_groups = [TypeGroup(fmu, self._major, t, vrs, pos) for t, vrs, pos in self._in_plan]
        self._read_groups = [TypeGroup(fmu, self._major, t, vrs, pos) for t, vrs, pos in self._read_plan]
        # a single float64 read group in natural order: return its numpy view directly
        g = self._read_groups
        self._read_direct = (len(g) == 1 and g[0].view.dtype == np.float64
                             and np.array_equal(g[0].pos, np.arange(self._n_read)))
        self._read_buf = np.zeros(self._n_read)
        gi = self._in_groups
        self._in_direct = len(gi) == 1 and np.array_equal(gi[0].pos, np.arange(self._n_in))
        self._inst = ctypes.c_void_p(fmu.component)
        self._tc, self._hc = ctypes.c_double(0.0), ctypes.c_double(0.0)
        self._dostep = raw_function(fmu.dll, f"fmi{self._major}DoStep")
        if self._major == 3:
            self._flags = [ctypes.c_bool() for _ in range(3)]
            self._last = ctypes.c_double()
            self._flag_refs = tuple(ctypes.byref(f) for f in self._flags) + (ctypes.byref(self._last),)
            self._true = ctypes.c_bool(True)

    def _ops(self, clock: ctypes.c_double, clock1: ctypes.c_double, H: float) -> tuple[Op, Op]:
        """As :meth:`fmu.components.Component._ops`. An FMI 2 step of one sub-step and a read of one
        float64 group are ``functools.partial`` objects of the C functions on the master's clock: the
        master's loop calls C directly, and only a status above OK goes to Python (``slow``)."""
        h, n = self._h, self._n_sub
        self._hc.value = h
        if n == 1 and self._major == 2:
            after = self._after2

            def slow_step(st: int) -> None:
                if st > 1:
                    after(st, clock.value, h)
            step: Op = (functools.partial(self._dostep, self._inst, clock, self._hc, 1), slow_step)
        elif n == 1:
            do, inst, hc, after3 = self._dostep, self._inst, self._hc, self._after3
            e, term, early, last = self._flag_refs
            terminate, true = self._flags[1], self._true

            def step3() -> None:
                st = do(inst, clock, hc, true, e, term, early, last)
                if st > 1 or terminate.value:
                    after3(st, clock.value, h)
            step = (step3, None)
        else:
            advance_n = self._advance_n

            def step_n() -> None:
                advance_n(clock.value, h, n)
            step = (step_n, None)
        if self._read_direct:
            g, fail = self._read_groups[0], self._fail

            def slow_read(st: int) -> None:
                if st > 1:
                    fail(g.name, st, clock1.value)
            read: Op = (functools.partial(g.get, *g.args), slow_read)
        else:
            get = self._get

            def read_groups() -> None:
                get(clock1.value)
            read = (read_groups, None)
        return step, read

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

    def _feeder(self, parts: Sequence[Part]) -> Op:
        groups = self._in_groups
        fail = self._fail
        calls = []  # (set function, its args, its name)
        if (self._in_direct and len(parts) == 1 and groups[0].ctype is ctypes.c_double
                and isinstance(parts[0][2], slice) and parts[0][2] == slice(0, self._n_in)
                and isinstance(parts[0][1], slice)
                and parts[0][0].dtype == np.float64 and parts[0][0].flags.c_contiguous):
            # zero copy: the set call reads the source's own array (kept alive by the closure)
            g, (src, sp, _) = groups[0], parts[0]
            where = (ctypes.c_double * g.n).from_address(src.ctypes.data + 8 * sp.start)
            calls.append((g.set, g.make_args(self._inst, where), g.name.replace("Get", "Set"), src))
            moves = []
        elif self._in_direct:
            g = groups[0]
            moves = [(g.view, src, sp, dp) for src, sp, dp in parts]
            calls.append((g.set, g.args, g.name.replace("Get", "Set"), None))
        else:
            vin = np.zeros(self._n_in)
            moves = [(vin, src, sp, dp) for src, sp, dp in parts]
            moves += [(g.view, vin, g.pos, slice(None)) for g in groups]
            calls += [(g.set, g.args, g.name.replace("Get", "Set"), None) for g in groups]

        if not moves and len(calls) == 1:  # one C call reading the source array in place
            setter, args, name, keep = calls[0]
            self._keep = keep  # the source array stays alive for the run (args hold a bare address)

            def slow_set(st: int) -> None:
                if st > 1:
                    fail(name, st, None)
            return functools.partial(setter, *args), slow_set

        def feed() -> None:
            for dst, src, sp, dp in moves:
                dst[dp] = src[sp]
            for setter, args, name, _keep in calls:
                st = setter(*args)
                if st > 1:
                    fail(name, st, None)
        return feed, None

    def _get(self, t: float) -> np.ndarray:
        for g in self._read_groups:
            st = g.get(*g.args)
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
        tc, hc = self._tc, self._hc
        hc.value = h
        if self._major == 2:
            for j in range(n):
                tc.value = t + j * h
                st = do(inst, tc, hc, 1)
                if st > 1:
                    self._after2(st, t + j * h, h)
        else:
            e, term, early, last = self._flag_refs
            terminate = self._flags[1]
            true = self._true
            for j in range(n):
                tc.value = t + j * h
                st = do(inst, tc, hc, true, e, term, early, last)
                if st > 1 or terminate.value:
                    self._after3(st, t + j * h, h)

    def _after2(self, st: int, t: float, h: float) -> None:
        """fmi2DoStep from t returned ``st`` > OK+Warning: StopRequest on a termination, else CosimError."""
        if st == 2:
            self._discarded2(t, h)
        self._fail("fmi2DoStep", st, t)

    def _after3(self, st: int, t: float, h: float) -> None:
        """fmi3DoStep from t returned ``st`` or set terminateSimulation: StopRequest, CosimError or nothing."""
        terminate = self._flags[1].value
        if st > 2 or (st == 2 and not terminate):
            self._fail("fmi3DoStep", st, t)
        if terminate:
            # the last successful time, clamped to the step (an FMU that leaves it unset ends the run at t)
            reached = min(max(self._last.value, t), t + h)
            raise StopRequest(f"fmi3DoStep returned fmi3{STATUS_NAMES[st]} with terminateSimulation{self._log_tail()}",
                              component=self.name, time=reached)

    def _discarded2(self, t: float, h: float) -> None:
        """After fmi2Discard from the step at t: raise StopRequest if the FMU terminated; else return."""
        dll = self._fmu.dll
        flag, when = ctypes.c_int(0), ctypes.c_double(t)
        try:  # fmi2StatusKind: 2 = fmi2LastSuccessfulTime, 3 = fmi2Terminated
            st = raw_function(dll, "fmi2GetBooleanStatus")(self._inst, ctypes.c_int(3), ctypes.byref(flag))
        except AttributeError:  # not exported: cannot tell a termination, so it is a failure
            return
        if st > 1 or not flag.value:
            return
        try:
            if raw_function(dll, "fmi2GetRealStatus")(self._inst, ctypes.c_int(2), ctypes.byref(when)) > 1:
                when.value = t
        except AttributeError:
            when.value = t
        raise StopRequest(f"fmi2DoStep returned fmi2Discard and fmi2Terminated is true{self._log_tail()}",
                          component=self.name, time=min(max(when.value, t), t + h))

    def _teardown(self, *, failed: bool) -> None:
        fmu, self._fmu = self._fmu, None
        self._in_groups = self._read_groups = []
        self._keep = None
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
            drop_fmi2_logs(getattr(self, "_env_id", 0))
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
