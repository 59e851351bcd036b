"""The baseline controller kinds: ``passive``, ``groundhook``, the paper's ``paper_smpc`` and the
full-knowledge reference ``clipped_lqg``.

Each kind is a registry entry (:mod:`scenarios.controllers.registry`): its fields are its scenario keys.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from masmpc import SMPC, IdentifiedSDE

from .._checks import check_rollouts
from ..errors import ScenarioError
from ..model_needs import LoadSample
from .damping import GroundhookDamping, PassiveDamping, SMPCDamping
from .registry import BuildContext, Built, ControllerKind, key, register
from .shared_keys import departure_weight, increment_weight, legacy_sensors, sensor_weights

__all__ = ["Passive", "Groundhook", "PaperSMPC", "ClippedLQG"]


@register
class Passive(ControllerKind):
    """The TMD with a constant damping (default its tuned value)."""

    name = "passive"
    summary = "the TMD with a constant damping (default the tuned c_nominal)"
    c: float | None = key(None, unit="N s/m", minimum=0.0, doc="damping (default the tuned value)")

    def build(self, ctx: BuildContext) -> Built:
        c = ctx.plant.c_nominal if self.c is None else self.c
        return Built(PassiveDamping("ctrl", c))


@register
class Groundhook(ControllerKind):
    """On-off velocity groundhook between the damping bounds."""

    name = "groundhook"
    summary = "on-off velocity groundhook between the damping bounds"

    def check_scenario(self, sc, where: str) -> None:
        """The law reads the TMD's velocity and its floor's: refused when they are not measured."""
        need = ("v_tmd", f"v_{sc.tmd_floor_name}")
        if not set(need) <= set(sc.sensor_names):
            raise ScenarioError(f"{where}.kind: 'groundhook' reads {need[0]} and {need[1]}; expected them among "
                                f"sensors.signals, got {', '.join(sc.sensor_names)}")

    def build(self, ctx: BuildContext) -> Built:
        floor, tmd = ctx.sensors[1], ctx.sensors[3]
        return Built(GroundhookDamping("ctrl", c_min=ctx.plant.c_min, c_max=ctx.plant.c_max, floor=floor,
                                       tmd=tmd), (floor, tmd))


@register
class PaperSMPC(ControllerKind):
    """The paper's SMPC on the 4-state SDE of the sensors ``[x_floor, v_floor, x_tmd, v_tmd]``.

    ``R_u`` and ``R_du`` weigh the damping departure scaled by the half-range of the damping bounds
    (``(c_max - c_min) / 2``), so that they are unit-free (a 0.1 means something); ``Q`` weighs the states
    in their SI units, as in the paper (diag(1, 1, 0, 0)).
    """

    name = "paper_smpc"
    needs = (IdentifiedSDE,)
    summary = "the paper's SMPC on the SDE identified from the four sensors (kept for the record)"
    dt: float = key(0.05, unit="s", positive=True, doc="control interval")
    horizon: int = key(10, minimum=1, doc="prediction horizon, control steps")
    n_paths: int = key(20, minimum=1, doc="rollouts per solve")
    Q: tuple[float, ...] = sensor_weights((1.0, 1.0, 0.0, 0.0), "state weights (SI units)")
    R_u: float = departure_weight()
    R_du: float = increment_weight()

    def check_scenario(self, sc, where: str) -> None:
        """The SDE's states are the four signals x_<floor>, v_<floor>, x_tmd, v_tmd; the rollouts per solve bounded."""
        check_rollouts(where, self.horizon, self.n_paths)
        legacy_sensors(sc, where, "paper_smpc", "identifies its SDE on the states x_<floor>, v_<floor>, x_tmd, v_tmd")

    def build(self, ctx: BuildContext) -> Built:
        sde = ctx.model(IdentifiedSDE)
        if sde is None:
            raise ScenarioError(f"controllers.{self.label}: no identified SDE (the training run did not run)")
        p = ctx.plant
        half = 0.5 * (p.c_max - p.c_min)
        if not half > 0:
            raise ScenarioError(f"controllers.{self.label}: expected c_max > c_min, got [{p.c_min}, {p.c_max}]")
        smpc = SMPC(sde, dt=self.dt, horizon=self.horizon, n_paths=self.n_paths, Q=list(self.Q),
                    R_u=self.R_u / half**2, R_du=self.R_du / half**2,
                    u_bounds=(p.c_min - p.c_nominal, p.c_max - p.c_nominal), rng=ctx.rng)
        return Built(SMPCDamping("ctrl", smpc, states=ctx.sensors, c_nominal=p.c_nominal), tuple(ctx.sensors),
                     info={"R_u_physical": self.R_u / half**2, "R_du_physical": self.R_du / half**2})


def _design_model_value(where: str, value, meta=None, context=None):
    """``design_model`` as given (a list becomes a tuple); checked by :class:`ClippedLQG` with its label."""
    if isinstance(value, list):
        return tuple(tuple(z) if isinstance(z, list) else z for z in value)
    return value


@register
class ClippedLQG(ControllerKind):
    """The clipped-LQG reference (:mod:`scenarios.controllers.clipped_lqg`): a reduced model, load-shaping
    filters, a Kalman filter and a clipped LQR, designed on a model of the building and a sample of the load.

    Which reference it is (``Built.info["reference"]``):

    * ``"full knowledge"`` (the default): designed on the true model, its load filter fitted to the training
      run's load record;
    * ``"oracle"`` (``load = "evaluation"``): the true model, the filter fitted to the evaluated run's own load
      over the evaluated window (with ``refit_every``: a design per window of that length, each fitted to its
      window's load, switched at the boundaries, windows from the end of the warm-up;
      :class:`scenarios.controllers.clipped_lqg.ScheduledClippedLQGDamping`; a window is at least
      ``16 / f1`` long, ``f1`` the design model's first frequency in Hz, since the load fit's band starts at
      16 / window Hz);
    * ``"design model"`` (``design_model`` given, training load): designed on a model that differs from the
      building (:mod:`scenarios.controllers.design_model`: factors per zone of floors, or a matrices file),
      with the scenario's TMD; it runs on the true plant. With ``load = "evaluation"``:
      ``"design model, oracle load"``.

    It reads more than the sensors (a model, a load record), so it is a reference, not a competitor.
    """

    name = "clipped_lqg"
    reference = True
    needs = (LoadSample,)
    summary = ("reference: reduced model (true or design_model), load-shaping filters (training or evaluation "
               "load), Kalman filter, clipped LQR")
    dt: float = key(0.1, unit="s", positive=True, doc="control interval")
    modes: int = key(8, minimum=1, doc="building modes of the reduced model")
    rho: float = key(0.03, positive=True, doc="force weight (force scaled by the passive damper's RMS force)")
    model_error: float = key(0.01, minimum=0.0, doc="relative model error added to the sensor noise")
    n_filters: int = key(3, minimum=0, doc="leading load components offered a shaping filter")
    design_model: tuple | str | None = key(None, parse=_design_model_value,
                                           doc="[[first, last, stiffness_factor, mass_factor], ...] or a .npz "
                                               "(M, K, C); none: the true model")
    load: str = key("training", choices=("training", "evaluation"),
                    doc="load the filter is fitted to: training record, or the evaluated run's (oracle)")
    refit_every: float | None = key(None, unit="s", positive=True,
                                    doc="with load = 'evaluation': a design per window of this length (>= 16 / f1)")

    def __post_init__(self) -> None:
        from .design_model import check_design_model

        where = f"controllers.{self.label or self.name}"
        object.__setattr__(self, "design_model", check_design_model(f"{where}.design_model", self.design_model))
        if self.load not in ("training", "evaluation"):
            raise ScenarioError(f"{where}.load: expected 'training' or 'evaluation', got {self.load!r}")
        if self.refit_every is not None and self.load != "evaluation":
            raise ScenarioError(f"{where}.refit_every: expected only with load = 'evaluation' (the oracle "
                                f"re-fitted to each window's load), got load = {self.load!r}")

    @property
    def reference_label(self) -> str:
        """``"full knowledge"``, ``"oracle"``, ``"design model"`` or ``"design model, oracle load"``."""
        if self.design_model is None:
            return "oracle" if self.load == "evaluation" else "full knowledge"
        return "design model, oracle load" if self.load == "evaluation" else "design model"

    def with_base_dir(self, base) -> ClippedLQG:
        """The kind with a ``design_model`` file made absolute against ``base`` (the scenario file's folder)."""
        from pathlib import Path

        if not isinstance(self.design_model, str) or Path(self.design_model).is_absolute() or base is None:
            return self
        return dataclasses.replace(self, design_model=str((Path(base) / self.design_model).absolute()))

    def check_scenario(self, sc, where: str) -> None:
        """The design model against the building (floors, storeys, the file) and ``refit_every`` against the
        control interval and the evaluated duration."""
        from .design_model import check_zones_on

        at = f"controllers.{self.label}"
        if self.modes > sc.building.n_floors:  # the reduced model's modes are the building's (reduce_plant)
            raise ScenarioError(f"{at}.modes: expected at most the building's {sc.building.n_floors} modes (one per "
                                f"floor), got {self.modes}")
        check_zones_on(f"{at}.design_model", self.design_model, sc.building)
        if self.refit_every is not None:
            k, n = self.refit_every / self.dt, sc.duration / self.refit_every
            if abs(k - round(k)) > 1e-9 * max(1.0, k) or abs(n - round(n)) > 1e-9 * max(1.0, n):
                raise ScenarioError(f"{at}.refit_every: expected a multiple of dt = {self.dt:g} s that divides "
                                    f"simulation.duration = {sc.duration:g} s, got {self.refit_every:g} s")

    def build(self, ctx: BuildContext) -> Built:
        from .clipped_lqg import ClippedLQGDamping, ScheduledClippedLQGDamping
        from .clipped_lqg_design import design_clipped_lqg, reduce_plant
        from .design_model import describe_design_model, design_structure, load_windows

        where = f"controllers.{self.label}"
        if self.load == "training":
            if ctx.load_sample is None:
                raise ScenarioError(f"{where}: no load sample (the training run did not run)")
            samples, dt_load = [np.asarray(ctx.load_sample)], ctx.dt
        else:
            if ctx.evaluation_load is None or ctx.duration is None:
                raise ScenarioError(f"{where}.load: 'evaluation' (the oracle) fits the evaluated run's load, but the "
                                    f"build context has none (BuildContext.evaluation_load and duration are None)")
            samples = load_windows(ctx.evaluation_load, start=ctx.warmup, duration=ctx.duration,
                                   every=self.refit_every, where=where)
            dt_load = float(ctx.evaluation_load.dt)
        info: dict = {"reference": self.reference_label, "design_model": describe_design_model(self.design_model),
                      "load": self.load}
        plant = ctx.plant
        if self.design_model is not None:
            model = design_structure(self.design_model, kind=ctx.building_kind, building=ctx.building,
                                     where=f"{where}.design_model")
            plant = model.plant()
            info["design_f1_hz"] = float(model.without_tmd().frequencies_hz(1)[0])
        if self.refit_every is not None:  # the load fit's band starts at 16 / window Hz (clipped_lqg_design)
            red = reduce_plant(plant, 1)  # f1: the first mode's Rayleigh quotient with the TMD's spring, Hz
            f1 = math.sqrt(red.K[0, 0] / red.M[0, 0]) / (2 * math.pi)
            if 16.0 / self.refit_every > f1:
                raise ScenarioError(f"{where}.refit_every: expected windows of at least {math.ceil(16.0 / f1)} s "
                                    f"(the load fit's band starts at 16 / window Hz; the first mode is at {f1:.4g} "
                                    f"Hz), got {self.refit_every:g} s")
        designs = [design_clipped_lqg(plant, load_sample=s, dt_load=dt_load, ground_motion=ctx.ground_motion,
                                      control_dt=self.dt, sensors=ctx.sensors, noise_std=ctx.noise_std,
                                      modes=self.modes, rho=self.rho, model_error=self.model_error,
                                      n_filters=self.n_filters) for s in samples]
        if self.refit_every is None:
            comp = ClippedLQGDamping("ctrl", designs[0])
        else:
            comp = ScheduledClippedLQGDamping("ctrl", designs, every=self.refit_every)
            info.update(refit_every_s=self.refit_every, designs=len(designs))
        return Built(comp, tuple(ctx.sensors), info=info)
