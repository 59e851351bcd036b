"""The ``[[components]]`` and ``[[connections]]`` entries of a scenario: their specs, their parsing and the
checks of their own values (:mod:`scenarios.components` describes the feature).

These checks are pure (the table and its values): :func:`check_component_specs` runs when a
:class:`scenarios.Scenario` is built; the checks that open the FMUs are :mod:`scenarios.component_checks`.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fmu import SignalEnds

from .errors import ScenarioError

__all__ = ["BUILTIN", "NAME_PATTERN", "RESERVED", "ComponentSpec", "ConnectionSpec", "check_component_specs",
           "check_controller_kinds", "keys_text", "parse_components", "parse_connections", "spec_error"]

#: The built-in components a connection may name.
BUILTIN = ("plant", "load", "sensors", "ctrl")
#: Further names the runs use (the training run's probe, the FMU of a controller of kind ``fmu``).
RESERVED = (*BUILTIN, "probe", "ctrl_fmu")
NAME_PATTERN = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,63}")
_SIGNAL = re.compile(r"([A-Za-z][A-Za-z0-9_]*)\.(\S+)")


def _where(path: Path | None) -> str:
    return f" (scenario {path})" if path is not None else ""


def spec_error(path: Path | None, key: str, what: str, value) -> ScenarioError:
    return ScenarioError(f"{key}: {what}, got {value!r}{_where(path)}")


@dataclass(frozen=True)
class ComponentSpec:
    """One ``[[components]]`` entry: an FMU (or, from Python, any component) taking part in every run.

    Attributes
    ----------
    name : str
        Component name in the master (letters, digits, ``_``; not a built-in name).
    fmu : Path or None
        The FMU file (absolute: relative names are resolved against the scenario file's folder).
    parameters : tuple of (str, value)
        Start values of the FMU's parameters by variable name (float, int or bool), set before
        initialisation through :class:`fmu.FMUComponent`'s ``parameters``.
    step : float or None
        The component's own communication step, s (a divisor of ``simulation.dt``); None: the master's.
    factory : callable or None
        Instead of ``fmu`` (Python only, not in files): ``factory(name)`` returns a fresh
        :class:`fmu.components.Component` for each run, e.g. a :class:`fmu.PythonComponent` twin of an FMU.
    index : int
        Position in ``[[components]]`` (for messages).
    """

    name: str
    fmu: Path | None = None
    parameters: tuple[tuple[str, Any], ...] = ()
    step: float | None = None
    factory: Callable[[str], Any] | None = field(default=None, compare=False)
    index: int = 0

    @property
    def key(self) -> str:
        return f"components[{self.index}]"

    def make(self):
        """A fresh component for one run (an :class:`fmu.FMUComponent`, or ``factory(name)``)."""
        if self.factory is not None:
            return self.factory(self.name)
        from fmu import FMUComponent

        return FMUComponent(self.name, self.fmu, step=self.step, parameters=dict(self.parameters))


@dataclass(frozen=True)
class ConnectionSpec(SignalEnds):
    """One ``[[connections]]`` entry ``src -> dst`` (``"component.variable"`` each).

    Attributes
    ----------
    src, dst : str
        The ``from`` and ``to`` signals (their parts: ``src_component``, ``src_variable``, ... of
        :class:`fmu.SignalEnds`).
    index : int
        Position in ``[[connections]]`` (for messages).
    """

    src: str
    dst: str
    index: int = 0

    @property
    def key(self) -> str:
        return f"connections[{self.index}]"


# --------------------------------------------------------------------------- parsing
def _scalar_value(path, key, value):
    if isinstance(value, bool | int | float) and not (isinstance(value, float) and not math.isfinite(value)):
        return value
    raise spec_error(path, key, "expected a finite number or true/false", value)


def _tables(value, section: str, allowed: tuple[str, ...], *, path, what: str, unknown: str):
    """``(index, key, table)`` of a TOML array of tables ``[[section]]``, each a table of the ``allowed`` keys."""
    if not isinstance(value, list):
        raise spec_error(path, section, f"expected an array of tables [[{section}]]", value)
    for i, t in enumerate(value):
        key = f"{section}[{i}]"
        if not isinstance(t, dict):
            raise spec_error(path, key, f"expected {what}", t)
        for k in t:
            if k not in allowed:
                raise spec_error(path, f"{key}.{k}", unknown, k)
        yield i, key, t


def parse_components(value, *, base_dir: Path | None, path: Path | None = None) -> tuple[ComponentSpec, ...]:
    """The ``[[components]]`` array of tables -> specs (FMU paths resolved against ``base_dir``)."""
    out = []
    for i, key, t in _tables(value, "components", ("name", "fmu", "parameters", "step"), path=path,
                             what="a table with name and fmu",
                             unknown="unknown key; expected one of name, fmu, parameters, step"):
        name = t.get("name")
        if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name):
            raise spec_error(path, f"{key}.name", "expected a name of letters, digits and _ starting with a letter", name)
        if name in RESERVED:
            raise spec_error(path, f"{key}.name", f"expected a name that is not one of the built-in {', '.join(RESERVED)}",
                       name)
        if name in {c.name for c in out}:
            raise spec_error(path, f"{key}.name", "expected a name not used by another component", name)
        fmu = t.get("fmu")
        if not isinstance(fmu, str) or not fmu:
            raise spec_error(path, f"{key}.fmu", "expected the path of an .fmu file", fmu)
        file = Path(fmu)
        if not file.is_absolute() and base_dir is not None:
            file = Path(base_dir) / file
        params = t.get("parameters", {})
        if not isinstance(params, dict):
            raise spec_error(path, f"{key}.parameters", "expected a table of parameter = value", params)
        pars = tuple((str(k), _scalar_value(path, f"{key}.parameters.{k}", v)) for k, v in params.items())
        step = t.get("step")
        if step is not None and (isinstance(step, bool) or not isinstance(step, int | float)
                                 or not (math.isfinite(step) and step > 0)):
            raise spec_error(path, f"{key}.step", "expected a step > 0 s", step)
        out.append(ComponentSpec(name=name, fmu=file.absolute(), parameters=pars,
                                 step=None if step is None else float(step), index=i))
    return tuple(out)


def parse_connections(value, *, path: Path | None = None) -> tuple[ConnectionSpec, ...]:
    """The ``[[connections]]`` array of tables (``from``, ``to``) -> specs (syntax only)."""
    out = []
    for i, key, t in _tables(value, "connections", ("from", "to"), path=path, what="a table with from and to",
                             unknown="unknown key; expected from and to"):
        ends = []
        for k in ("from", "to"):
            v = t.get(k)
            if not isinstance(v, str) or not _SIGNAL.fullmatch(v):
                raise spec_error(path, f"{key}.{k}", "expected 'component.variable'", v)
            ends.append(v)
        out.append(ConnectionSpec(src=ends[0], dst=ends[1], index=i))
    return tuple(out)


def check_component_specs(sc) -> None:
    """The scenario's components and connections are tuples of specs, each component with a distinct name of
    letters, digits and ``_`` that is not a built-in one, and either an FMU file or (from Python) a factory.
    Called when the scenario is built (the FMUs themselves: :func:`scenarios.component_checks.check_components`).

    Raises
    ------
    ScenarioError
        Naming the scenario file, the key and the value.
    """
    path = getattr(sc, "path", None)
    for name, tp in (("components", ComponentSpec), ("connections", ConnectionSpec)):
        value = getattr(sc, name)
        if not (isinstance(value, tuple) and all(isinstance(v, tp) for v in value)):
            raise spec_error(path, name, f"expected a tuple of scenarios.components.{tp.__name__}", value)
    names = [c.name for c in sc.components]
    for spec in sc.components:
        if not isinstance(spec.name, str) or not NAME_PATTERN.fullmatch(spec.name) or spec.name in RESERVED \
                or names.count(spec.name) > 1:
            raise spec_error(path, f"{spec.key}.name", "expected a distinct name of letters, digits and _ that is "
                             f"not a built-in one ({', '.join(RESERVED)})", spec.name)
        if (spec.fmu is None) == (spec.factory is None):
            raise spec_error(path, spec.key, "expected either an fmu file or (from Python) a factory", spec)


def check_controller_kinds(sc, *, reading_files: bool) -> None:
    """Call the controller kinds' ``check_scenario(sc, "controllers[i]")`` hooks (a kind's checks against the
    whole scenario): those of the kinds that name no file (``reading_files=False``: pure, when the scenario
    is built), or of those that name one (an FMU controller's ``fmu``, opened by its hook: from
    :func:`scenarios.environment.check_environment`)."""
    for i, ctrl in enumerate(sc.controllers):
        check = getattr(ctrl, "check_scenario", None)
        if check is not None and (getattr(ctrl, "fmu", None) is not None) == reading_files:
            check(sc, f"controllers[{i}]")


def keys_text() -> str:
    """The ``[[components]]`` and ``[[connections]]`` keys and the built-in signals (``masmpc scenarios --keys``)."""
    return "\n".join([
        "external FMUs ([[components]], each taking part in every run where a connection of it can be made):",
        "  name                 component name (letters, digits, _; not plant, load, sensors, ctrl, probe, ctrl_fmu)",
        "  fmu                  the .fmu file (FMI 2.0 / 3.0 co-simulation), relative to the scenario file",
        "  parameters           table: start values of the FMU's parameters by variable name",
        "  step [s]             the FMU's own step, a divisor of simulation.dt (default simulation.dt)",
        "connections ([[connections]]; a connection into a driven input replaces its driver):",
        "  from                 component.variable, an output: an FMU's, plant.<output> (x_<floor>, v_<floor>,",
        "                       a_<floor>, x_tmd, v_tmd, a_tmd, stroke, damping, damper_force, ...), load.F /",
        "                       load.F[i] (load.a_g for ground motions), sensors.y / sensors.y[i], ctrl.c_cmd",
        "  to                   component.variable, an input: an FMU's, plant.F / plant.F_<floor>, plant.c_cmd,",
        "                       plant.f_a, plant.a_g, sensors.x / sensors.x[i]",
    ])
