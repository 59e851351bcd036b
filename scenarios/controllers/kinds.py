"""The baseline controller kinds: ``passive``, ``groundhook``, the paper's ``paper_smpc`` and the
full-knowledge reference ``clipped_lqg``.

Each kind is a registry entry (:mod:`scenarios.controllers.registry`): its fields are its scenario keys.
"""

from __future__ import annotations

import numpy as np

from masmpc import SMPC, IdentifiedSDE

from ..errors import ScenarioError
from ..model_needs import LoadSample
from .damping import GroundhookDamping, PassiveDamping, SMPCDamping
from .registry import BuildContext, Built, ControllerKind, key, register
from .shared_keys import departure_weight, increment_weight, sensor_weights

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


@register
class ClippedLQG(ControllerKind):
    """The full-knowledge clipped-LQG reference (:mod:`scenarios.controllers.clipped_lqg`): it reads the true
    model and a sample of the load process (the training run's record), so it is a reference, not a
    competitor."""

    name = "clipped_lqg"
    reference = True
    needs = (LoadSample,)
    summary = "full-knowledge reference: reduced true model, load-shaping filters, Kalman filter, clipped LQR"
    dt: float = key(0.1, unit="s", positive=True, doc="control interval")
    modes: int = key(8, minimum=1, doc="building modes of the reduced model")
    rho: float = key(0.03, positive=True, doc="force weight (force scaled by the passive damper's RMS force)")
    model_error: float = key(0.01, minimum=0.0, doc="relative model error added to the sensor noise")
    n_filters: int = key(3, minimum=0, doc="leading load components offered a shaping filter")

    def build(self, ctx: BuildContext) -> Built:
        from .clipped_lqg import ClippedLQGDamping
        from .clipped_lqg_design import design_clipped_lqg

        if ctx.load_sample is None:
            raise ScenarioError(f"controllers.{self.label}: no load sample (the training run did not run)")
        design = design_clipped_lqg(ctx.plant, load_sample=np.asarray(ctx.load_sample), dt_load=ctx.dt,
                                    ground_motion=ctx.ground_motion, control_dt=self.dt, sensors=ctx.sensors,
                                    noise_std=ctx.noise_std, modes=self.modes, rho=self.rho,
                                    model_error=self.model_error, n_filters=self.n_filters)
        return Built(ClippedLQGDamping("ctrl", design), tuple(ctx.sensors), info={"reference": True})
