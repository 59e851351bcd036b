"""The controller kind ``fmu``: an external co-simulation FMU commands the damper.

::

    [[controllers]]
    kind = "fmu"
    label = "team_b"                  # optional, default "fmu"
    fmu = "controllers/team_b.fmu"    # relative to the scenario file
    output = "c"                      # the FMU output that is the damping command, N s/m (default "c_cmd")
    inputs = { v_floor = "v_76" }     # FMU input = sensor signal; default: the inputs named like a sensor
    parameters = { g = 2.0e5 }        # optional start values of the FMU's parameters
    step = 0.01                       # optional own step of the FMU, s (a divisor of simulation.dt)

The sensor signals are the scenario's (``x_<tmd floor>``, ``v_<tmd floor>``, ``x_tmd``, ``v_tmd``, with the
sensors' noise and delay). Every FMU input must be fed: named in ``inputs`` or named like a sensor signal;
an input fed by nothing is refused before the run (a controller from another team with an input left at
its start value is a wiring mistake more often than not; give the intended constant as a parameter).

In the run the FMU is the component ``ctrl_fmu``, stepped by the master from t = 0 like every other
component (it sees the measurements of the warm-up); the component ``ctrl`` passes its output on as the
damping command from the end of the warm-up and the passive TMD's ``c_nominal`` before, exactly as the
built-in controllers switch on. Its run is compared in the criteria table like the built-in ones: an FMU
whose output is the constant ``c_nominal`` gives the ``passive`` row exactly (tests).
"""

from __future__ import annotations

import dataclasses
from dataclasses import field
from pathlib import Path

from fmu import Port

from ..errors import ScenarioError
from . import kinds, predictive  # noqa: F401 -- the built-in kinds register first (listed before this one)
from .damping import DampingController
from .registry import BuildContext, Built, ControllerKind, key, register

__all__ = ["FMUCommand", "FMUController"]


class FMUCommand(DampingController):
    """Passes the input ``cmd`` (the FMU's command, N s/m) on as ``c_cmd`` once switched on (before:
    ``c_before``, see :meth:`switch_on`)."""

    def __init__(self, name: str):
        super().__init__(name, inputs=(Port("cmd"),))

    def command(self, t: float) -> float:
        return float(self.u["cmd"])


@register
class FMUController(ControllerKind):
    """An external co-simulation FMU whose output is the damping command (see the module docstring)."""

    name = "fmu"
    summary = "an external co-simulation FMU whose output is the damping command"
    fmu: str = key("", doc="the FMU file, relative to the scenario file (required)")
    output: str = key("c_cmd", doc="the FMU output that is the damping command, N s/m")
    inputs: tuple[tuple[str, str], ...] = field(default=(), metadata={
        "table": str, "doc": "FMU input = sensor signal (default: the inputs named like a sensor signal)"})
    parameters: tuple[tuple[str, object], ...] = field(default=(), metadata={
        "table": "scalar", "doc": "start values of the FMU's parameters, by name"})
    step: float | None = key(None, unit="s", positive=True, doc="the FMU's own step (default simulation.dt)")

    def with_base_dir(self, base: Path | None) -> FMUController:
        """The kind with ``fmu`` made absolute against ``base`` (the scenario file's folder)."""
        if not self.fmu:
            return self
        file = Path(self.fmu)
        if not file.is_absolute() and base is not None:
            file = Path(base) / file
        return dataclasses.replace(self, fmu=str(file.absolute()))

    def wiring(self, sensors: tuple[str, ...], comp) -> tuple[tuple[str, str], ...]:
        """``(FMU input, sensor signal)`` for every input of the FMU component ``comp``."""
        given = dict(self.inputs)
        ins = [n for n, c in comp.channels.items() if c.causality == "input"]
        return tuple((n, given.get(n, n)) for n in ins)

    def check_scenario(self, sc, where: str) -> None:
        """Check the FMU, its output, its inputs and their sensor signals (from :func:`scenarios.check_environment`)."""
        from ..component_checks import causality, fmu_variables
        from ..component_specs import spec_error

        path = sc.path
        if not self.fmu:
            raise spec_error(path, f"{where}.fmu", "expected the path of an .fmu file (required for kind 'fmu')", self.fmu)
        comp = fmu_variables(Path(self.fmu), key=where, name="ctrl_fmu", path=path, step=self.step,
                             parameters=dict(self.parameters), dt=sc.dt)
        causality(comp, self.output, "output", key=f"{where}.output", path=path, value=self.output)
        if len(comp.resolve(self.output)[0]) != 1:
            raise spec_error(path, f"{where}.output", "expected a scalar output", self.output)
        if comp.channels[comp.resolve(self.output)[0][0]].type != "Real":
            raise spec_error(path, f"{where}.output", "expected a Real output (the damping command, N s/m)", self.output)
        ins = {n for n, c in comp.channels.items() if c.causality == "input"}
        for name in sorted(ins):
            if comp.channels[name].type != "Real":
                raise spec_error(path, f"{where}.inputs", f"expected Real inputs (sensor signals), {name!r} is "
                           f"{comp.channels[name].type}", name)
        for name, signal in self.inputs:
            if name not in ins:
                raise spec_error(path, f"{where}.inputs.{name}", f"expected an input of {Path(self.fmu).name} "
                           f"({', '.join(sorted(ins)) or 'none'})", name)
            if signal not in sc.sensor_names:
                raise spec_error(path, f"{where}.inputs.{name}", f"expected a sensor signal "
                           f"({', '.join(sc.sensor_names)})", signal)
        for name, signal in self.wiring(sc.sensor_names, comp):
            if signal not in sc.sensor_names:
                raise spec_error(path, f"{where}.inputs", f"expected every input of {Path(self.fmu).name} fed by a "
                           f"sensor signal ({', '.join(sc.sensor_names)}): map input {name!r} in inputs", name)

    def build(self, ctx: BuildContext) -> Built:
        from fmu import FMUComponent

        if not self.fmu:
            raise ScenarioError(f"controllers.{self.label}.fmu: expected the path of an .fmu file, got ''")
        fmu = FMUComponent("ctrl_fmu", self.fmu, step=self.step, parameters=dict(self.parameters))
        wires = [(f"sensors.y[{ctx.sensor_index(signal) + 1}]", f"ctrl_fmu.{name}")
                 for name, signal in self.wiring(ctx.sensors, fmu)]
        wires.append((f"ctrl_fmu.{self.output}", "ctrl.cmd"))
        return Built(FMUCommand("ctrl"), components=(fmu,), connections=tuple(wires),
                     info={"fmu": self.fmu, "output": self.output, "inputs": dict(wires[:-1])})
