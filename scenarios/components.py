"""External FMUs in scenarios: ``[[components]]``, ``[[connections]]``, their checks and the master of a run.

The specs and their parsing are :mod:`scenarios.component_specs`, the checks that open the FMUs and the
wiring checks :mod:`scenarios.component_checks`; this module holds the master of one run
(:class:`ScenarioMaster`) and re-exports the others' public names.

A scenario may add any co-simulation FMU (a load generator, a damper or actuator model, a filter, a sensor
model) to its runs and wire it to the built-in components::

    [[components]]
    name = "lag"                       # a name of letters, digits and _ (not a built-in one)
    fmu = "fmus/first_order.fmu"       # relative to the scenario file
    step = 0.01                        # optional: its own step, s, a divisor of simulation.dt
    [components.parameters]            # optional: start values of its parameters, by variable name
    tau = 0.5

    [[connections]]
    from = "ctrl.c_cmd"                # component.variable
    to = "lag.u"
    [[connections]]
    from = "lag.y"
    to = "plant.c_cmd"                 # replaces the built-in ctrl.c_cmd -> plant.c_cmd

Built-in components and the variables a connection may name (signals are ``name`` for a scalar or a
whole vector, ``name_i`` / ``name[i]`` for one element, as in :meth:`fmu.Master.connect`):

============ ====================================================== ==========================================
component    outputs (``from``)                                     inputs (``to``)
============ ====================================================== ==========================================
``plant``    the plant's outputs: ``x_<floor>``, ``v_<floor>``,     ``F`` / ``F_<floor>`` (N), ``c_cmd``
             ``a_<floor>``, ``x_tmd``, ``v_tmd``, ``a_tmd``,         (N s/m), ``f_a`` (N), ``a_g`` (m/s2)
             ``stroke``, ``stroke_velocity``, ``damping``,
             ``damper_force``, ``damper_power``, ``actuator_power``
``load``     ``F`` / ``F[i]`` (N; ``a_g`` in m/s2 for ground        --
             motions): the scenario's load record
``sensors``  ``y`` / ``y[i]``: the measured signals (noise and       ``x`` / ``x[i]``: the true signals
             delay applied), in the order ``x_<tmd floor>``,
             ``v_<tmd floor>``, ``x_tmd``, ``v_tmd``
``ctrl``     ``c_cmd`` (N s/m): the damping command of the run's      --
             controller (of the random damping probe in the
             training run)
============ ====================================================== ==========================================

Rules (what a structural engineer adding a device between the controller and the building expects):

* **A connection into an input the scenario already drives replaces that driver**, channel by channel:
  ``lag.y -> plant.c_cmd`` replaces ``ctrl.c_cmd -> plant.c_cmd``; ``wind.F -> plant.F`` replaces the
  load playback, ``gust.y -> plant.F_12`` only floor 12's force. Two ``[[connections]]`` into the same
  input are refused. Inputs of built-in components other than ``plant`` and ``sensors`` cannot be
  driven, and a connection between two built-in components is refused (that wiring is the scenario's own).
* **Every run takes part**: the uncontrolled run, the training run and every controller's run get the
  components. A connection is made in a run when both its ends exist there (the uncontrolled building
  has no ``ctrl`` and its plant no ``c_cmd`` or TMD outputs; a controller without measurements has no
  ``sensors``); a component with no connection made in a run is left out of that run. So a wind-load
  FMU drives every run, and a filter on the damping command acts in every TMD run, the training run
  included (the identification then sees the device the controllers will command).
* **Checks before the run**, each a :class:`~scenarios.ScenarioError` naming the scenario file, the key
  (``components[1].fmu``, ``connections[0].to``) and the value: when the scenario is built, the specs'
  own values (:func:`check_component_specs`: names, an FMU or a factory); when its environment is checked
  (:func:`check_components`, from :func:`scenarios.environment.check_environment`: ``scenarios.load``,
  ``masmpc run``, ``run_scenario``, so ``masmpc run`` exits 2 before it builds anything) the FMU file exists, is an FMI 2.0 / 3.0 co-simulation FMU with a binary for this
  platform, every parameter exists and is a parameter of the right type, the step divides
  ``simulation.dt``, every connection names known components, the FMUs' variables exist with the right
  causality; at the start of :func:`scenarios.run_scenario`, before the output folder is touched
  (:func:`check_wiring`, the plant's variables depend on the building), the plant's variables and the
  sizes and units of both ends (the master converts no units).
* **The record**: each controller run's info (``results.json``, ``controllers.<label>``) lists the
  components that took part with their FMU file and its SHA-256, the connections made and the built-in
  connections they replaced (:meth:`ScenarioMaster.wiring_info`). Every run records the components' Real
  outputs (:meth:`ScenarioMaster.recorded_outputs`): ``ScenarioResult.components[<run>]["<name>.<variable>"]``
  from t = 0, their RMS and peak in ``results.json`` (``components``), and the run's manifest lists each FMU
  file with its SHA-256 (``run.json``, ``inputs``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from fmu import Master, split_signal
from fmu.errors import TopologyError

from ._checks import file_digest
from .component_checks import (
    check_components,
    check_wiring,
    fmu_variables,
    output_count,
    real_outputs,
)
from .component_specs import (
    BUILTIN,
    ComponentSpec,
    ConnectionSpec,
    check_component_specs,
    keys_text,
    parse_components,
    parse_connections,
)

__all__ = ["BUILTIN", "ComponentSpec", "ConnectionSpec", "ScenarioMaster", "check_component_specs",
           "check_components", "check_wiring", "fmu_variables", "keys_text", "master", "output_count",
           "parse_components", "parse_connections", "real_outputs"]



class ScenarioMaster(Master):
    """The master of one run of a scenario with ``[[components]]`` / ``[[connections]]``.

    The run's built-in wiring (``connect`` calls before the run) skips the input channels that a scenario
    connection drives (the scenario's connection replaces that driver); at :meth:`run` the components taking
    part in this run are added and the scenario's connections made (see the module notes: a connection is
    made when both ends exist in this run; ``ctrl`` is the training run's ``probe`` there).

    Parameters
    ----------
    step : float
        Macro step, s.
    scheme : {"jacobi", "gauss-seidel"}
    components : sequence of ComponentSpec
    connections : sequence of ConnectionSpec

    Attributes
    ----------
    replaced : list of str
        The built-in connections (or their channels) replaced, ``"src -> dst"``.
    made, skipped : list of str
        The scenario's connections made in this run and those whose ends do not exist in it (after
        :meth:`run`).
    """

    def __init__(self, step: float, *, scheme="jacobi", components: Sequence[ComponentSpec] = (),
                 connections: Sequence[ConnectionSpec] = ()) -> None:
        super().__init__(step, scheme=scheme)
        self._specs = tuple(components)
        self._user = tuple(connections)
        self._external = {s.name: s.make() for s in self._specs}
        self._wired = False
        self.replaced: list[str] = []
        self.made: list[str] = []
        self.skipped: list[str] = []

    def _taken(self, comp) -> set[str]:
        """Channels of ``comp`` (a component of this master) that a scenario connection drives."""
        out: set[str] = set()
        for con in self._user:
            if con.dst_component == comp.name:
                try:
                    out.update(comp.resolve(con.dst_variable)[0])
                except TopologyError:
                    continue  # not in this run (e.g. c_cmd of the bare building)
        return out

    def connect(self, src: str, dst: str, *, factor: float = 1.0, offset: float = 0.0):
        if self._wired or not self._user:
            return super().connect(src, dst, factor=factor, offset=offset)
        dc, dv = self._split(dst)
        taken = self._taken(dc)
        d_ch, _ = dc.resolve(dv)
        if not taken & set(d_ch):
            return super().connect(src, dst, factor=factor, offset=offset)
        sc_, sv = self._split(src)
        s_ch, _ = sc_.resolve(sv)
        kept = None
        for a, b in zip(s_ch, d_ch, strict=False):
            if b in taken:
                self.replaced.append(f"{sc_.name}.{a} -> {dc.name}.{b}")
            else:
                kept = super().connect(f"{sc_.name}.{a}", f"{dc.name}.{b}", factor=factor, offset=offset)
        return kept

    def wire(self) -> None:
        """Add this run's components and make the scenario's connections (once; :meth:`run` calls it). After it,
        :attr:`components` and :attr:`connections` are the run's whole system (e.g. for an SSP export)."""
        if self._wired:
            return
        self._wired = True
        present = self.components
        alias = {"ctrl": "probe"} if "ctrl" not in present and "probe" in present else {}

        def end(signal: str):
            comp, var = split_signal(signal)
            comp = alias.get(comp, comp)
            c = present.get(comp, self._external.get(comp))
            if c is None:
                return None
            try:
                c.resolve(var)
            except TopologyError:
                return None
            return f"{comp}.{var}"

        todo = []
        for con in self._user:
            a, b = end(con.src), end(con.dst)
            if a is None or b is None:
                self.skipped.append(f"{con.src} -> {con.dst}")
            else:
                todo.append((a, b))
        users = {split_signal(s)[0] for pair in todo for s in pair}
        for spec in self._specs:
            if spec.name in users:
                self.add(self._external[spec.name])
        for a, b in todo:
            super().connect(a, b)
            self.made.append(f"{a} -> {b}")

    def run(self, stop_time: float, *, record_outputs: bool = True, **kwargs):
        """Wire (:meth:`wire`) and run; a run that records adds :meth:`recorded_outputs` to what it records
        (unless ``record_outputs`` is False: the training run)."""
        self.wire()
        if record_outputs and kwargs.get("record") is not None:
            asked = list(kwargs["record"])
            kwargs["record"] = asked + [s for s in self.recorded_outputs() if s not in asked]
        return super().run(stop_time, **kwargs)

    def recorded_outputs(self) -> list[str]:
        """The Real outputs of the external components in this run (an FMU's variables, a Python component's
        ports element by element), as master signals ``<name>.<variable>`` (after :meth:`wire`)."""
        return [f"{spec.name}.{n}" for spec in self._specs if (comp := self.components.get(spec.name)) is not None
                for n in real_outputs(comp)]

    def wiring_info(self) -> dict[str, Any]:
        """What this run's wiring was (for the report, ``results.json``): the components that took part with
        their FMU file and its SHA-256, the connections made, the built-in connections they replaced."""

        used = {}
        for spec in self._specs:
            if spec.name in self.components:
                fmu = None if spec.fmu is None else {"file": str(spec.fmu), "sha256": file_digest(spec.fmu)}
                used[spec.name] = fmu or {"python": repr(spec.factory)}
        return {"components": used, "connections": list(self.made), "replaced": list(self.replaced)}


def master(sc, *, step: float, scheme="jacobi") -> Master:
    """The master of one run of ``sc``: a :class:`ScenarioMaster` when it has components or connections,
    else a plain :class:`fmu.Master`."""
    if not sc.components and not sc.connections:
        return Master(step=step, scheme=scheme)
    return ScenarioMaster(step, scheme=scheme, components=sc.components, connections=sc.connections)
