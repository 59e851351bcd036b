"""The registry of controller kinds: each kind declares its scenario keys and builds its component.

A controller kind is a frozen dataclass derived from :class:`ControllerKind`, registered with
:func:`register`. Its dataclass fields *are* its scenario keys (besides ``kind``): :func:`parse_controller`
validates a ``[[controllers]]`` table against them from the fields' types and ``metadata`` (unit, bounds),
so adding a controller kind touches one module, the kind's own. :meth:`ControllerKind.build` receives a
:class:`BuildContext` (the plant, the sensors, the identified models) and returns a :class:`Built`: the
co-simulation component that outputs ``c_cmd`` and the sensor signals it reads.

Field metadata understood by the parser: ``unit`` (str), ``minimum`` (inclusive), ``positive`` (bool,
strictly > 0), ``length`` (for tuples: the number of entries; ``"sensors"`` means one per sensor signal),
``doc`` (one line for ``masmpc scenarios --keys``).
"""

from __future__ import annotations

import math
import types
import typing
from dataclasses import MISSING, dataclass, field, fields
from typing import Any, ClassVar

import numpy as np

from .._checks import did_you_mean, registered_kind
from ..errors import ScenarioError

__all__ = ["Built", "BuildContext", "ControllerKind", "CONTROLLER_KINDS", "register", "parse_controller",
           "key", "kind_keys"]


@dataclass(frozen=True)
class BuildContext:
    """What a controller kind may use to build its component.

    Attributes
    ----------
    plant : structures.Plant
        The plant with its semi-active TMD (the true model: only full-knowledge references may look at more
        than its damping bounds and ``c_nominal``).
    sensors : tuple of str
        The measured plant outputs, in the order of the sensors' vector (e.g. ``("x_76", "v_76", "x_tmd",
        "v_tmd")``).
    noise_std : tuple of float
        Sensor noise standard deviations, in the sensors' units.
    dt : float
        The master's step, s.
    models : dict
        Identified models by name (``"sde"``: :class:`masmpc.IdentifiedSDE`; ``"predictor"``: a
        :class:`scenarios.training.PredictorModel`), present when a listed kind asked for them.
    load_sample : ndarray or None
        A load record of the scenario's kind drawn independently of the evaluation runs (the training run's
        load), shape (n, n_floors) N, at ``dt``; for full-knowledge references.
    ground_motion : bool
        Whether the load is a base acceleration (``load_sample`` is then (n,) m/s^2).
    floor_masses : ndarray or None
        Lumped floor masses, kg (for the equivalent floor forces of a ground acceleration).
    rng : numpy.random.Generator
        The controller's own generator.
    """

    plant: Any
    sensors: tuple[str, ...]
    noise_std: tuple[float, ...]
    dt: float
    models: dict[str, Any] = field(default_factory=dict)
    load_sample: np.ndarray | None = None
    ground_motion: bool = False
    floor_masses: np.ndarray | None = None
    rng: np.random.Generator | None = None

    def sensor_index(self, name: str) -> int:
        return self.sensors.index(name)


@dataclass(frozen=True)
class Built:
    """A built controller.

    Attributes
    ----------
    component : fmu.PythonComponent
        Outputs ``c_cmd`` (N s/m).
    ports : tuple of str
        Its input ports, each one of the sensor signals (connected from the sensors' outputs).
    info : dict
        Descriptive facts for the report (e.g. a fallback that triggered and why).
    components : tuple
        Further components of the controller added to the run (e.g. the FMU of a kind ``fmu``).
    connections : tuple of (str, str)
        Their connections ``(src, dst)``, made after the sensors (``"sensors.y[i]"`` sources add them).
    """

    component: Any
    ports: tuple[str, ...] = ()
    info: dict[str, Any] = field(default_factory=dict)
    components: tuple[Any, ...] = ()
    connections: tuple[tuple[str, str], ...] = ()

    @property
    def uses_sensors(self) -> bool:
        """Whether the run needs the sensors (the component reads ports, or a connection reads them)."""
        return bool(self.ports) or any(src.startswith("sensors.") for src, _ in self.connections)


def key(default=MISSING, *, unit: str = "", minimum: float | None = None, positive: bool = False,
        length: int | str | None = None, choices: tuple | None = None, doc: str = ""):
    """A controller field that is a scenario key (a dataclass field with parser metadata)."""
    meta = {"unit": unit, "minimum": minimum, "positive": positive, "length": length, "choices": choices,
            "doc": doc}
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class ControllerKind:
    """Base of the controller kinds.

    Class attributes
    ----------------
    name : str
        The ``kind`` value in scenario files.
    needs : tuple of type
        The models the kind needs, as types (:mod:`scenarios.model_needs`): the training stage provides them.
    reference : bool
        A full-knowledge reference (it reads the true model): labelled so in tables.
    summary : str
        One line for ``masmpc scenarios``.
    """

    label: str = ""
    name: ClassVar[str] = ""
    needs: ClassVar[tuple[type, ...]] = ()
    reference: ClassVar[bool] = False
    summary: ClassVar[str] = ""

    @property
    def kind(self) -> str:
        return self.name

    @property
    def control_dt(self) -> float | None:
        """The kind's control interval, s, if it has one (checked against the master's step)."""
        return getattr(self, "dt", None)

    def build(self, ctx: BuildContext) -> Built:
        raise NotImplementedError


#: Registered controller kinds by scenario name, in registration order.
CONTROLLER_KINDS: dict[str, type[ControllerKind]] = {}


def register(cls: type[ControllerKind]) -> type[ControllerKind]:
    """Class decorator: make ``cls`` a frozen dataclass (its annotated fields are its scenario keys) and add
    it to :data:`CONTROLLER_KINDS` under ``cls.name``."""
    if not cls.name or cls.name in CONTROLLER_KINDS:
        raise ValueError(f"controller kind name {cls.name!r} missing or registered twice")
    if "__dataclass_fields__" not in cls.__dict__ or "__dataclass_params__" not in cls.__dict__:
        cls = dataclass(frozen=True)(cls)
    CONTROLLER_KINDS[cls.name] = cls
    return cls


def kind_keys(cls: type[ControllerKind]) -> tuple[str, ...]:
    """The scenario keys of a kind: ``kind``, ``label`` and its fields."""
    return ("kind", *(f.name for f in fields(cls)))


def _type_of(cls, f) -> Any:
    hints = typing.get_type_hints(cls)
    return hints[f.name]


def _scalar(where: str, value, tp, meta) -> Any:
    unit = meta.get("unit") or ""
    if tp is bool:
        if not isinstance(value, bool):
            raise ScenarioError(f"{where}: expected true or false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ScenarioError(f"{where}: expected a string, got {value!r}")
        choices = meta.get("choices")
        if choices and value not in choices:
            raise ScenarioError(f"{where}: expected one of {', '.join(map(repr, choices))}, got {value!r}")
        return value
    integer = tp is int
    ok = isinstance(value, int) if integer else isinstance(value, int | float)
    if isinstance(value, bool) or not ok:
        what = "an integer" if integer else "a number"
        raise ScenarioError(f"{where}: expected {what}{' in ' + unit if unit else ''}, got {value!r}")
    v = int(value) if integer else float(value)
    lo, pos = meta.get("minimum"), meta.get("positive")
    if not math.isfinite(v) or (pos and v <= 0) or (lo is not None and v < lo):
        bound = "> 0" if pos else (f">= {lo:g}" if lo is not None else "finite")
        raise ScenarioError(f"{where}: expected a finite number {bound}{' ' + unit if unit else ''}, got {value!r}")
    return v


def _table(where: str, value, item) -> tuple[tuple[str, Any], ...]:
    """A TOML table ``name = value`` as ``((name, value), ...)``; ``item`` is ``str`` or ``"scalar"`` (a number
    or true/false)."""
    if not isinstance(value, dict):
        raise ScenarioError(f"{where}: expected a table of name = value, got {value!r}")
    out = []
    for k, v in value.items():
        ok = isinstance(v, str) if item is str else (isinstance(v, bool | int | float) and (
            not isinstance(v, float) or math.isfinite(v)))
        if not ok:
            what = "a string" if item is str else "a finite number or true/false"
            raise ScenarioError(f"{where}.{k}: expected {what}, got {v!r}")
        out.append((str(k), v))
    return tuple(out)


def _value(where: str, value, tp, meta, n_sensors: int) -> Any:
    if meta.get("table") is not None:  # a table of name = value (e.g. the inputs of a controller FMU)
        return _table(where, value, meta["table"])
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            return None
        return _value(where, value, args[0], meta, n_sensors)
    if origin is tuple:
        (item, *_rest) = typing.get_args(tp)
        n = meta.get("length")
        n = n_sensors if n == "sensors" else n
        if isinstance(value, int | float) and not isinstance(value, bool) and n is not None:
            value = [value] * n
        if not isinstance(value, list) or (n is not None and len(value) != n):
            count = f"{n} numbers" if n is not None else "a list"
            raise ScenarioError(f"{where}: expected a number or {count}, got {value!r}")
        return tuple(_scalar(f"{where}[{i}]", v, item, meta) for i, v in enumerate(value))
    return _scalar(where, value, tp, meta)


def parse_controller(i: int, table: dict, *, n_sensors: int) -> ControllerKind:
    """A ``[[controllers]]`` table -> its validated controller kind instance.

    ``n_sensors`` is the number of measured signals (for per-sensor weight lists).
    """
    section = f"controllers[{i}]"
    names = ", ".join(CONTROLLER_KINDS)
    if not isinstance(table, dict) or "kind" not in table:
        raise ScenarioError(f"{section}: expected a table with a 'kind' ({names})")
    kind = table["kind"]
    cls = registered_kind(CONTROLLER_KINDS, kind, key=f"{section}.kind")
    allowed = kind_keys(cls)
    for k in table:
        if k not in allowed:
            raise ScenarioError(f"{section}.{k}: unknown key for kind {kind!r}{did_you_mean(k, allowed)}; expected "
                                f"one of {', '.join(allowed)}")
    label = table.get("label", kind)
    if not isinstance(label, str) or not label.isidentifier():
        raise ScenarioError(f"{section}.label: expected a name of letters, digits and _, got {label!r}")
    args: dict[str, Any] = {"label": label}
    for f in fields(cls):
        if f.name == "label" or f.name not in table:
            continue
        args[f.name] = _value(f"{section}.{f.name}", table[f.name], _type_of(cls, f), f.metadata, n_sensors)
    for f in fields(cls):
        n = f.metadata.get("length")
        if n == "sensors" and f.name not in args and f.default is not MISSING and f.default is not None:
            default = tuple(f.default)
            if len(default) != n_sensors:  # a default written for 4 sensors, scenario with other sensors
                raise ScenarioError(f"{section}.{f.name}: required here ({n_sensors} values, one per sensor)")
    return cls(**args)
