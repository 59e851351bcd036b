"""The ``[damper]`` table of a scenario: the device between the TMD and its floor.

::

    [damper]
    kind = "ideal"              # default: the variable viscous dashpot of the plant (c_cmd clipped to the
                                #   [tmd] bounds), every run as before

    [damper]
    kind = "mr"                 # an MR damper, Spencer et al. (1997) modified Bouc-Wen model, as its own FMU
    design_stroke = 0.5         # m, the TMD's design stroke amplitude (the published damper's 1.5 cm maps onto it)
    force_ratio = 2.0           # peak force at full voltage over the tuned dashpot's c omega X (-)
    scaled = true               # false: the parameters as given (SI), no scaling to the TMD
    v_max = 2.25                # V, full voltage of the clipped-optimal law (default the damper's u_max)
    step = 5e-5                 # s, the FMU's internal RK4 step, a divisor of simulation.dt (default below)
    [damper.parameters]         # optional: replace values of the published set before scaling (SI units:
    eta = 100.0                 #   alpha_a, alpha_b, c0_a, c0_b, c1_a, c1_b, k0, k1, x0, gamma, beta, A, n, eta, u_max)

Each kind is a registry entry (:data:`DAMPER_KINDS`, :func:`register`, the generic
:class:`scenarios.registry.Registry`) whose dataclass fields are its keys, and that declares the hooks the run
(:mod:`scenarios.run`) calls: the plant exported for the TMD runs, the extra FMU, the wiring of the damping
command, the signals the criteria take the damper's force and power from.

The MR damper in a run (docs/mr_damper.md, "Scenario wiring")
------------------------------------------------------------
* the ideal tuned TMD (``[tmd]``) still defines the damping bounds ``c_min``, ``c_max`` and ``c_nominal`` the
  controllers see (they command a damping as before); the plant FMU of the TMD runs has the same TMD with zero
  viscous damping (``c_min = c_max = 0``), so its only damper is the device;
* the device is :func:`fmu.devices.export_mr_damper` of :meth:`structures.mr_damper.MRDamperParameters.for_tmd`
  (scaled on the tuned damping, the TMD frequency and ``design_stroke``), cached like the plant FMUs; it is
  wired ``plant.stroke -> mr.x``, ``plant.stroke_velocity -> mr.v``, ``mr.F -> plant.f_a`` (factor -1);
* the controller's (and the training probe's) ``c_cmd`` goes to the clipped-optimal law of Dyke et al. (1996)
  (:class:`scenarios.controllers.mr_command.ClippedOptimalVoltage`, inputs ``c_cmd``, ``stroke_velocity``,
  ``F``), whose voltage ``u`` drives ``mr.u``; a controller that outputs a voltage ``u`` itself (kind
  ``mr_voltage``) drives ``mr.u`` directly;
* the criteria take the damper force from the device (``mr.F``) and the dissipated power ``F x stroke
  velocity`` (``-plant.actuator_power``); :attr:`scenarios.ScenarioResult.damping` holds the controller's damping
  command (``ctrl.c_cmd``; the plant's own damping is 0), and each run's extras the voltage and the force.
* with ``identified = true``, ``lq`` and ``smpc`` identify their predictor with the device's measured force as the
  known input (a load cell, :attr:`DamperKind.measured_force`): the departure ``-(F - c_nominal sv)`` from the
  tuned dashpot over each sample interval, in the training record and in the controller's own past inputs; their
  command goes through the clipped-optimal law. They also need ``training.commissioning > 0``: a commissioning run
  at the damping bounds measures the range the device realises behind the law (:mod:`scenarios.commissioning`), and
  their training's dither, designs, gate and command work in that range. Without it their gate predicted through
  the ideal damper's range and ``lq`` lost to the tuned law on 3 of 10 bench draws (``docs/decisions.md``).
  ``paper_smpc`` and ``adaptive_lq``
  are refused (their models take the ideal damper's force departure ``-(c - c_nominal) sv``, which the MR device
  does not apply); [[connections]] into ``plant.c_cmd`` or ``plant.f_a`` are refused (the device owns those inputs).

Default internal step: :func:`structures.mr_damper.recommended_step` at twice the design stroke and its velocity
at the TMD frequency, shortened to a divisor of ``simulation.dt``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, ClassVar

from ._checks import did_you_mean
from .errors import ScenarioError
from .model_needs import identifies_a_model
from .registry import Kind, Registry, check_keys, key, number

__all__ = ["DAMPER_KINDS", "DamperKind", "IdealDamper", "MRDamperKind", "MRDevice", "damper_kinds_lines",
           "parse_damper", "register"]


def _where(path) -> str:
    return f" (scenario {path})" if path is not None else ""


#: The most internal MR damper steps per master step ``damper.step`` may ask for.
_MAX_SUBSTEPS = 100_000


def _path(sc) -> Path | None:
    return getattr(sc, "path", None)


class DamperKind(Kind):
    """Base of the damper kinds (class attributes ``name``, ``keys``, ``summary``; the hooks of :mod:`scenarios.run`)."""

    name: ClassVar[str] = ""
    summary: ClassVar[str] = ""
    key_style: ClassVar[str] = "bounded"
    section: ClassVar[str] = "damper"
    #: Signals the TMD runs record besides :data:`scenarios.recording.TMD_RECORD`.
    record: ClassVar[tuple[str, ...]] = ()
    #: The device's force (N, resisting the stroke) as a load cell measures it, for a device that does not apply
    #: the damping commanded: the output-only models take their known input from it (None: the ideal damper,
    #: whose force departure ``-(c - c_nominal) sv`` is known from the command).
    measured_force: ClassVar[str | None] = None

    def check(self, sc) -> None:
        """What needs the whole scenario (its step, controllers, connections); called when it is built."""

    def adapt_building(self, sc, building):
        """The building of the runs (:class:`scenarios.run.Building`), with this damper resolved."""
        return building

    def plant_cache_key(self) -> dict[str, Any]:
        """What the TMD plant FMU depends on beyond the building and the TMD ({} for the ideal damper)."""
        return {}

    def export(self, sc, building, folder, cache) -> dict[str, Path]:
        """Device FMUs to add to ``fmus`` (by key)."""
        return {}

    def connect(self, m, ctrl: str, fmus, building) -> None:
        """Wire the damping command of component ``ctrl`` (the controller or the training probe) into ``m``."""
        m.connect(f"{ctrl}.c_cmd", "plant.c_cmd")

    def series(self, rec, s: slice) -> dict[str, Any]:
        """The damper's ``force`` (N), ``power`` (W), ``damping`` (N s/m) and ``extra`` series of a TMD run."""
        return {"force": rec["plant.damper_force"][s], "power": rec["plant.damper_power"][s],
                "damping": rec["plant.damping"][s], "extra": {}}

    def describe(self) -> str:
        return self.name


#: Registered damper kinds by scenario name.
DAMPER_KINDS = Registry("damper", section="damper", default="ideal")

#: Class decorator: make a damper kind a frozen dataclass and add it to :data:`DAMPER_KINDS` under ``cls.name``.
register = DAMPER_KINDS.register


@register
@dataclass(frozen=True)
class IdealDamper(DamperKind):
    """The plant's variable viscous dashpot (today's runs, bit-identical)."""

    name: ClassVar[str] = "ideal"
    summary: ClassVar[str] = "the variable viscous dashpot of the plant FMU (c_cmd clipped to the [tmd] bounds)"


@dataclass(frozen=True)
class MRDevice:
    """The MR damper of one scenario's building, resolved.

    Attributes
    ----------
    params : structures.mr_damper.MRDamperParameters
        The damper's parameters (SI).
    step : float
        The FMU's internal RK4 step, s (a divisor of ``simulation.dt``).
    v_max : float
        Full voltage of the clipped-optimal law, V.
    plant : structures.Plant
        The TMD plant without viscous damping (``c_min = c_max = 0``), exported for the TMD runs.
    """

    params: Any
    step: float
    v_max: float
    plant: Any


_PARAMETER_NAMES = ("alpha_a", "alpha_b", "c0_a", "c0_b", "c1_a", "c1_b", "k0", "k1", "x0", "gamma", "beta", "A",
                    "n", "eta", "u_max")


def _parameters(where: str, pars, meta=None, context=None) -> tuple[tuple[str, float], ...]:
    """``[damper.parameters]``: values of the published set by name (SI units)."""
    if not isinstance(pars, dict):
        raise ScenarioError(f"{where}: expected a table of name = value (SI), got {pars!r}")
    out = []
    for k, v in pars.items():
        if k not in _PARAMETER_NAMES:
            raise ScenarioError(f"{where}.{k}: unknown parameter{did_you_mean(k, _PARAMETER_NAMES)}; expected one of "
                                f"{', '.join(_PARAMETER_NAMES)}")
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise ScenarioError(f"{where}.{k}: expected a finite number (SI units), got {v!r}")
        out.append((k, float(v)))
    return tuple(out)


@register
@dataclass(frozen=True)
class MRDamperKind(DamperKind):
    """An MR damper (Spencer et al. 1997) as its own FMU, commanded by the clipped-optimal law (module docstring).

    Attributes
    ----------
    design_stroke : float
        Design stroke amplitude of the TMD, m (``for_tmd``'s ``stroke``).
    force_ratio : float
        Peak force at full voltage over the tuned dashpot's ``c omega X``, -.
    scaled : bool
        Scale the parameters to the TMD (``for_tmd``); False: use them as given.
    parameters : tuple of (str, float)
        Values replacing those of the published set (SI units), before scaling.
    v_max : float or None
        Full voltage of the law, V (None: the damper's ``u_max``).
    step : float or None
        Internal RK4 step of the FMU, s (None: the default of the module docstring).
    identified : bool
        Let ``lq`` and ``smpc`` run through the device, their predictor identified with its measured force as the
        known input, in the range a commissioning run measures (``training.commissioning``, required with them).
        Off by default: an opt-in to the model-agnostic controllers on a device they did not design.
    """

    design_stroke: float = key(0.5, unit="m", positive=True, doc="the TMD's design stroke amplitude")
    force_ratio: float = key(2.0, positive=True, doc="peak force at full voltage over the tuned c omega X")
    scaled: bool = key(True, doc="scale the parameters to the TMD")
    parameters: tuple[tuple[str, float], ...] = key((), parse=_parameters,
                                                    doc="values replacing the published set's (SI)")
    v_max: float | None = key(None, unit="V", positive=True, doc="full voltage of the law (default u_max)")
    step: float | None = key(None, unit="s", positive=True, doc="the FMU's RK4 step, a divisor of simulation.dt")
    identified: bool = key(False, doc="allow lq and smpc on the device's measured force (with training.commissioning)")

    name: ClassVar[str] = "mr"
    summary: ClassVar[str] = ("MR damper (Spencer et al. 1997 Bouc-Wen) as its own FMU, damping commands mapped to "
                              "its voltage by the clipped-optimal law (Dyke et al. 1996)")
    record: ClassVar[tuple[str, ...]] = ("mr.F", "mr.u", "ctrl.c_cmd", "plant.actuator_power",
                                         "plant.stroke_velocity")
    measured_force: ClassVar[str | None] = "mr.F"

    def __post_init__(self) -> None:  # what the parser checks, again for a kind built in Python
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in ("design_stroke", "force_ratio") or (f.name in ("v_max", "step") and v is not None):
                number(f"damper.{f.name}", v, f.metadata, style="bounded")
        if not isinstance(self.scaled, bool):
            raise ScenarioError(f"damper.scaled: expected true or false, got {self.scaled!r}")
        if not (isinstance(self.parameters, tuple) and all(isinstance(p, tuple) and len(p) == 2 and p[0] in
                                                            _PARAMETER_NAMES for p in self.parameters)):
            raise ScenarioError(f"damper.parameters: expected ((name, value), ...) with names of "
                                f"{', '.join(_PARAMETER_NAMES)}, got {self.parameters!r}")

    @classmethod
    def from_values(cls, values: dict[str, Any], *, section: str, context: dict[str, Any]) -> MRDamperKind:
        kind = cls(**values)
        kind.base_parameters()  # the overrides make a valid damper
        return kind

    # ---- parameters ---------------------------------------------------------------------------------
    def base_parameters(self, *, path=None):
        """The published set with :attr:`parameters` replaced (before scaling)."""
        from structures import StructureError
        from structures.mr_damper import MRDamperParameters

        base = MRDamperParameters.spencer1997()
        if not self.parameters:
            return base
        try:
            return dataclasses.replace(base, **dict(self.parameters))
        except StructureError as exc:
            names = ", ".join(f"damper.parameters.{k} = {v!r}" for k, v in self.parameters)
            raise ScenarioError(f"{names}: not a valid MR damper: {exc}{_where(path)}") from None

    def check(self, sc) -> None:
        path = _path(sc)
        if self.step is not None:
            r = sc.dt / self.step
            if abs(r - round(r)) > 1e-9 * r or round(r) < 1:
                raise ScenarioError(f"damper.step: expected a divisor of simulation.dt = {sc.dt:g} s, got "
                                    f"{self.step!r}{_where(path)}")
            if round(r) > _MAX_SUBSTEPS:  # a run would take hours (10^5 RK4 steps of the model per master step)
                raise ScenarioError(f"damper.step: expected at least simulation.dt / {_MAX_SUBSTEPS} = "
                                    f"{sc.dt / _MAX_SUBSTEPS:g} s, got {self.step!r}{_where(path)}")
        u_max = self.base_parameters(path=path).u_max
        if self.v_max is not None and self.v_max > u_max:
            raise ScenarioError(f"damper.v_max: expected at most the damper's u_max = {u_max:g} V, got "
                                f"{self.v_max!r}{_where(path)}")
        for i, c in enumerate(sc.controllers):
            if not identifies_a_model(c):  # scenarios.model_needs
                continue
            if not getattr(c, "takes_measured_force", False):
                raise ScenarioError(f"controllers[{i}].kind: the kind {c.kind!r} needs an identified model whose known "
                                    f"input is the ideal damper's force; not supported with [damper] kind = 'mr' "
                                    f"(use passive, groundhook, clipped_lqg, mr_voltage or fmu), got {c.kind!r}"
                                    f"{_where(path)}")
            if not self.identified:
                raise ScenarioError(f"controllers[{i}].kind: {c.kind!r} through the MR damper needs damper.identified "
                                    f"= true (its predictor on the damper's measured force) and training.commissioning "
                                    f"> 0 (the range the damper realises, which its gate predicts through), or use "
                                    f"passive, groundhook, clipped_lqg, mr_voltage or fmu; got {c.kind!r}{_where(path)}")
            if not sc.training.commissioning > 0:
                raise ScenarioError(f"training.commissioning: {c.kind!r} through the MR damper designs and gates on the "
                                    f"damping range the damper realises, measured by a commissioning run at the bounds: "
                                    f"expected a duration > 0 s (e.g. 120), got {sc.training.commissioning!r} (without "
                                    f"it the gate predicts an ideal damper's range and lost to the tuned law on 3 of 10 "
                                    f"bench draws){_where(path)}")
        for spec in sc.components:
            if spec.name in ("mr", "law"):
                raise ScenarioError(f"{spec.key}.name: with [damper] kind = 'mr' the runs have the components 'mr' "
                                    f"(the damper FMU) and 'law' (its clipped-optimal law): expected another name, "
                                    f"got {spec.name!r}{_where(path)}")
        for con in sc.connections:
            if con.dst in ("plant.c_cmd", "plant.f_a"):
                raise ScenarioError(f"{con.key}.to: with [damper] kind = 'mr' the MR damper drives plant.f_a and "
                                    f"plant.c_cmd has no damper; connect to mr.u or ctrl's command path instead, got "
                                    f"{con.dst!r}{_where(path)}")

    def resolve(self, sc, building) -> MRDevice:
        """The damper on ``building`` (its tuned ideal TMD sets the scaling): parameters, step, v_max, plant."""
        import structures as st
        from structures.mr_damper import MRDamperParameters, recommended_step

        base = self.base_parameters(path=_path(sc))
        tuned = building.model.tmd.device
        f = tuned.frequency_hz
        params = base
        if self.scaled:
            try:
                params = MRDamperParameters.for_tmd(damping=tuned.damping, stroke=self.design_stroke, frequency_hz=f,
                                                    force_ratio=self.force_ratio, base=base)
            except st.StructureError as exc:
                raise ScenarioError(f"damper: cannot scale the MR damper to the TMD: {exc}{_where(_path(sc))}") \
                    from None
        step = self.step
        if step is None:
            x = 2.0 * self.design_stroke
            rec = recommended_step(params, velocity=x * 2.0 * math.pi * f, stroke=x)
            step = sc.dt / math.ceil(sc.dt / rec * (1 - 1e-12))
        free = dataclasses.replace(tuned, damping=0.0, c_min=0.0, c_max=0.0)
        plant = st.attach_tmd(building.bare_model, free, dof=building.tmd_floor).plant()
        v_max = params.u_max if self.v_max is None else self.v_max
        return MRDevice(params=params, step=float(step), v_max=float(v_max), plant=plant)

    # ---- the hooks of scenarios.run -----------------------------------------------------------------------
    def adapt_building(self, sc, building):
        return dataclasses.replace(building, damper=self.resolve(sc, building))

    def cache_key(self) -> dict[str, Any]:
        return {"kind": self.name, **{k: getattr(self, k) for k in self.keys if k != "parameters"},
                "parameters": [list(p) for p in self.parameters]}

    def plant_cache_key(self) -> dict[str, Any]:
        return {"damper": "mr"}  # the TMD plant without viscous damping (the same for every MR damper)

    def export(self, sc, building, folder, cache) -> dict[str, Path]:
        from importlib.metadata import version

        from fmu.devices import export_mr_damper

        dev = building.damper
        key = {"model": "mr_damper", "params": dataclasses.asdict(dev.params), "step": dev.step,
               "fmi_version": sc.fmi_version, "package": version("masmpc")}

        def write(path):
            return export_mr_damper(path, params=dev.params, fmi_version=sc.fmi_version, step=dev.step)

        if cache is None:
            with folder.writing("fmu/mr_damper.fmu", atomic=True) as path:
                write(path)
            return {"mr": folder.root / "fmu" / "mr_damper.fmu"}
        from .fmu_cache import cached_fmu

        return {"mr": cached_fmu(Path(cache), "mr_damper", key, write)}  # the plant FMUs' protocol, digest checked

    def connect(self, m, ctrl: str, fmus, building) -> None:
        from fmu import FMUComponent

        from .controllers.mr_command import ClippedOptimalVoltage

        dev = building.damper
        m.add(FMUComponent("mr", fmus["mr"]))
        m.connect("plant.stroke", "mr.x")
        m.connect("plant.stroke_velocity", "mr.v")
        m.connect("mr.F", "plant.f_a", factor=-1.0)  # the damper resists the stroke: -F on the TMD
        comp = m.components[ctrl]
        ch = comp.channels.get("u")
        if ch is not None and ch.causality == "output":  # a controller commanding the voltage itself
            m.connect(f"{ctrl}.u", "mr.u")
            return
        m.add(ClippedOptimalVoltage("law", v_max=dev.v_max))
        m.connect(f"{ctrl}.c_cmd", "law.c_cmd")
        m.connect("plant.stroke_velocity", "law.stroke_velocity")
        m.connect("mr.F", "law.F")
        m.connect("law.u", "mr.u")

    def series(self, rec, s: slice) -> dict[str, Any]:
        force = rec["mr.F"][s]
        return {"force": force, "power": -rec["plant.actuator_power"][s], "damping": rec["ctrl.c_cmd"][s],
                "extra": {"voltage": rec["mr.u"][s], "device_force": force,
                          "stroke_velocity": rec["plant.stroke_velocity"][s]}}

    def describe(self) -> str:
        return (f"MR damper (design stroke {self.design_stroke:g} m, force ratio {self.force_ratio:g}"
                f"{'' if self.scaled else ', unscaled'})")


def parse_damper(table, *, section: str = "damper", path=None) -> DamperKind:
    """A ``[damper]`` table -> its kind (``kind = "ideal"`` by default; unknown kinds and keys refused); the
    errors end with the scenario file ``path``."""
    where = _where(path)
    if not isinstance(table, dict):
        raise ScenarioError(f"{section}: expected a table, got {type(table).__name__}{where}")
    kind = table.get("kind", "ideal")
    cls = DAMPER_KINDS.lookup(kind, key=f"{section}.kind", where=where)
    rest = {k: v for k, v in table.items() if k != "kind"}
    try:
        check_keys(section, rest, cls.keys)
    except ScenarioError as exc:
        raise ScenarioError(f"{exc} (kind {kind!r}){where}") from None
    try:
        return Registry.build(cls, rest, section=section)
    except ScenarioError as exc:
        raise ScenarioError(f"{exc}{where}") from None


def check_damper(sc) -> None:
    """``sc.damper`` is a damper kind and fits the scenario (called by ``Scenario.__post_init__``)."""
    if not isinstance(sc.damper, DamperKind):
        raise ScenarioError(f"damper: expected a damper kind (scenarios.damper.parse_damper), got "
                            f"{type(sc.damper).__name__}{_where(_path(sc))}")
    sc.damper.check(sc)


def damper_kinds_lines() -> list[str]:
    """The damper kinds and their keys (``masmpc scenarios --kinds``)."""
    return DAMPER_KINDS.kinds_lines("damper kinds ([damper] kind = ..., default ideal):")
