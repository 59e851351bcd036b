"""Model-agnostic controllers on an output-only predictor with memory: ``lq`` and ``smpc``.

Both use the :class:`masmpc.varx.LinearPredictor` identified from a training run under a random damping
probe (:mod:`scenarios.training`): its state is made of the last ``p`` output samples ``y = [x_floor,
v_floor, x_tmd, v_tmd]`` (each the mean of the sensors over its sample interval) and the last ``p - 1`` known
inputs, where the input is the damper force's departure from the tuned damper, ``u_k = -(c_k - c_nominal)
sv_k`` (N), ``sv = v_tmd - v_floor`` the stroke velocity of the sample. So the controllers need no observer:
the state is measured.

* ``lq``: the LQ regulator of the predictor (:func:`masmpc.lq.lq_gain`) gives the desired force departure
  ``u* = -K z``; the damper realises it as well as a passive device can,
  ``c = clip(c_nominal - u* / sv, c_min, c_max)`` (the clipped-optimal idea of Dyke et al. 1996 applied to
  a force departure). The weights are unit-free: outputs scaled by their training RMS, the force by
  ``(c_max - c_min) / 2 * RMS(sv)``. The gate chooses the order and the force weight (``rho`` times 1, 3, 10
  or 30) around the kind's ``rho`` (default 0.003, with ``Q`` on the roof displacement alone).
* ``smpc``: :class:`masmpc.predictor_smpc.PredictorSMPC` over a horizon of 3 s or more (default 15 steps
  of the predictor, 3 s at 0.2 s, in 5 move blocks, 20 paths, no weight on the damping), with the bilinear
  damper force per rollout, the damping bounds as decision bounds and a stroke limit
  ``|E stroke| + back_off std(stroke) <= stroke_limit`` (the one thing a clipped LQ cannot give).

When the quality gate rejects the model (:mod:`scenarios.gate`), the kind deploys the passive TMD instead
and reports the fallback in :attr:`Built.info`.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from masmpc import ControlError

from .._checks import check_rollouts
from ..errors import ScenarioError
from ..gate import GATE_SECONDS, predicted_ratios
from ..predictor_model import PredictorModel, spare_weights
from .damping import DampingController, PassiveDamping
from .registry import BuildContext, Built, ControllerKind, key, register
from .shared_keys import departure_weight, increment_weight, predictor_output_weights

__all__ = ["PredictorDamping", "LQ", "PredictorSMPCKind", "clipped_law"]


class PredictorDamping(DampingController):
    """A damping law on an output-only linear predictor whose state is made of measurements.

    Every ``predictor.dt`` (a multiple of the master's step) it appends the measured outputs to its history,
    builds the predictor's state from the last ``p`` outputs and ``p - 1`` applied inputs, asks ``law`` for
    the damping and holds it until the next sample. A sample of the outputs is their mean over the master
    steps of the interval ending at the sample instant (included); the applied input is recorded as
    ``u = -(c - c_nominal) * (w' y)`` with the stroke velocity ``w' y`` of that sample: both as in training
    (:func:`scenarios.training.predictor_data`). With ``force`` (a device that does not apply the damping
    commanded, the MR damper) the applied input is measured instead: once the interval of a command has ended,
    its input becomes ``-(mean F - c_nominal mean w'y)`` over that interval, from the input port ``F`` (the
    damper's force, N, resisting the stroke), as the training record has it
    (:class:`scenarios.training_record.TrainingRecorder`). Until ``p`` samples exist it commands ``c_nominal``.

    Parameters
    ----------
    name : str
    predictor : masmpc.varx.LinearPredictor
    law : callable ``(z, y) -> c``
        The damping (N s/m) from the predictor's state z (n_states,) and the current sample y (ny,).
    sensors : sequence of str
        Input port names, one per predictor output, in its order.
    c_nominal, c_min, c_max : float
        Tuned damping and bounds, N s/m.
    sv_weights : array_like, shape (ny,)
        ``w``: the stroke velocity (m/s) is ``w' y``.
    force : bool
        Take the applied inputs from the measured damper force (port ``F``, N).
    """

    def __init__(self, name: str, predictor, law, *, sensors, c_nominal: float, c_min: float, c_max: float,
                 sv_weights, force: bool = False):
        self.predictor, self.law = predictor, law
        self._sensors = tuple(sensors)
        ny = int(predictor.n_outputs)
        if len(self._sensors) != ny:
            raise ScenarioError(f"sensors: expected {ny} port names (the predictor's outputs), got {self._sensors!r}")
        self.c_nominal, self.c_min, self.c_max = float(c_nominal), float(c_min), float(c_max)
        self.w = np.asarray(sv_weights, dtype=float)
        self.period = float(predictor.dt)
        self._order = int(predictor.order)
        self._memory = self._order  # samples kept: the largest order of the designs it may switch to
        self._keep = np.arange(ny)  # the signals the law reads (all but a failed one)
        self.gain = None  # the lq kind's K (nz,): an exportable law (scenarios.controller_export)
        self.spares: dict[str, tuple] = {}  # signal -> (predictor, law, keep): the design without it
        self._main = (predictor, law, self._keep)  # what a run starts with (a spare replaces it after a fault)
        self.force = bool(force)
        ports = tuple(_port(s) for s in self._sensors) + ((_port("F"),) if self.force else ())
        super().__init__(name, inputs=ports)

    def add_spare(self, signal: str, predictor, law, keep) -> None:
        """The design to go on with when the sensor ``signal`` fails (:meth:`on_fault`): ``predictor`` on the
        signals ``keep`` (indices into ``sensors``, ``signal`` not among them) and its ``law(z, y)`` (``y`` all
        the signals of the sample; it reads ``keep`` only)."""
        keep = np.asarray(keep, dtype=int)
        if self._sensors.index(signal) in keep or int(predictor.n_outputs) != keep.size:
            raise ScenarioError(f"spare {signal!r}: expected a predictor on {keep.size} signals without it, got "
                                f"signals {keep.tolist()} and a predictor of {predictor.n_outputs} outputs")
        self.spares[signal] = (predictor, law, keep)
        self._memory = max(self._memory, int(predictor.order))

    def on_fault(self, fault):
        """Go on with the design without the failed signal when there is one (``training.spare``)."""
        spare = self.spares.get(fault[1])
        if spare is None or not set(spare[2]) <= set(self._keep):
            return None
        self.predictor, self.law, self._keep = spare
        self._order = int(self.predictor.order)
        return (f"the design on {', '.join(self._sensors[i] for i in self._keep)} (order {self._order}) from then "
                f"on")

    @property
    def order(self) -> int:
        """``p``: the samples of memory."""
        return self._order

    @property
    def main_order(self) -> int:
        """The order of the design a run starts with (a spare may replace it after a sensor fault)."""
        return int(getattr(self._main[0], "order", self._order))

    @property
    def sensors(self) -> tuple[str, ...]:
        """The input port names, one per predictor output."""
        return self._sensors

    def reset(self, t):
        self.predictor, self.law, self._keep = self._main
        self._order = int(getattr(self.predictor, "order", self._order))
        self._Y: list[np.ndarray] = []
        self._U: list[float] = []
        self._ybuf: dict[float, np.ndarray] = {}  # measured outputs per master instant since the last sample
        self._window: list[np.ndarray] = []
        self._fbuf: dict[float, float] = {}  # with force: the measured force per instant, the same way
        self._fwindow: list[float] = []
        self._t_last = None
        self._held = self.c_nominal
        self.commands: list[float] = []

    def _sample(self, t, c_of):
        y = np.array([self.u[s] for s in self._sensors])
        f = float(self.u["F"]) if self.force else 0.0
        if not self.on_grid(t):
            self._ybuf[t] = y
            if self.force:
                self._fbuf[t] = f
            return self._held
        if self._t_last == t:  # the same instant again with new inputs: forget its sample
            self._Y.pop()
            self._U.pop()
            self.commands.pop()
        else:  # a new sample instant closes the previous interval
            self._window, self._fwindow = list(self._ybuf.values()), list(self._fbuf.values())
            self._ybuf, self._fbuf = {}, {}
        # the sample: the mean of the outputs over the interval ending now (as in training.predictor_data)
        yb = np.mean(self._window + [y], axis=0)
        k = self._keep
        sv = float(self.w @ yb) if k.size == yb.size else float(self.w[k] @ yb[k])  # never a failed signal
        if self.force and self._U:  # the last command's interval has ended: its input as the device applied it
            self._U[-1] = -(float(np.mean(self._fwindow + [f])) - self.c_nominal * sv)
        self._Y.append(yb)
        if len(self._Y) > self._memory:
            self._Y.pop(0)
        c = float(c_of(yb))
        if not math.isfinite(c):  # the law lost its numbers: no history entry, the base falls back (passive)
            return c
        c = min(max(c, self.c_min), self.c_max)
        self._U.append(-(c - self.c_nominal) * sv)
        if len(self._U) > self._memory:
            self._U.pop(0)
        self._t_last = t
        self._held = c
        self.commands.append(c)
        return c

    def _state(self):
        Y = np.asarray(self._Y[len(self._Y) - self._order:])
        if self._keep.size != Y.shape[1]:
            Y = Y[:, self._keep]
        n_u = self._order - 1  # u_{k-p+1} .. u_{k-1}: u_k is appended after the law has chosen it
        U = np.asarray(self._U[len(self._U) - n_u:] if n_u else [], dtype=float).reshape(n_u, 1)
        return self.predictor.state(Y, U)

    def _law(self, y):
        if len(self._Y) < self._order or len(self._U) < self._order - 1:
            return self.c_nominal
        return self.law(self._state(), y)

    def observe(self, t):
        self._sample(t, lambda y: self.c_before)

    def command(self, t):
        return self._sample(t, self._law)


def _force_connection(ctx: BuildContext) -> tuple[tuple[str, str], ...]:
    """The measured damper force into the controller's ``F`` when the device does not apply the damping commanded."""
    return () if ctx.measured_force is None else ((ctx.measured_force, "ctrl.F"),)


def _port(name):
    from fmu import Port

    return Port(name)


def _model(ctx: BuildContext, label: str):
    model = ctx.model(PredictorModel)
    if model is None:
        raise ScenarioError(f"controllers.{label}: no identified predictor (the training run did not run)")
    return model


def _fallback(ctx: BuildContext, reason: str, model) -> Built:
    """The passive TMD's damping in place of a refused design; the report keeps the model's damping range."""
    return Built(PassiveDamping("ctrl", ctx.plant.c_nominal),
                 info={"fallback": reason, "deployed": "passive", "damping_range": [model.c_min, model.c_max]})


@register
class LQ(ControllerKind):
    """Clipped LQ on the identified output-only predictor (model-agnostic)."""

    name = "lq"
    needs = (PredictorModel,)
    takes_measured_force = True  # with an MR damper its known input is the device's measured force
    summary = "clipped LQ on the output-only predictor identified from a probe run (model-agnostic)"
    Q: tuple[float, ...] = predictor_output_weights()
    rho: float = key(0.003, positive=True, doc="force weight, force scaled by half-range x RMS stroke velocity "
                                               "(the gate tries 1, 3, 10, 30 times it)")

    def design(self, model, rho: float, *, order: int | None = None, predictor=None):
        """The LQ design at force weight ``rho`` on ``predictor`` (default: ``model``'s predictor of ``order``,
        default the deployed order)."""
        from masmpc.lq import lq_gain

        pred = predictor if predictor is not None else (model.predictor if order is None else model.predictor_of(order))
        return lq_gain(pred, Q_outputs=np.asarray(self.Q), R=np.array([rho]), y_scale=model.y_scale,
                       u_scale=np.array([model.u_scale]))

    def build(self, ctx: BuildContext) -> Built:
        model = _model(ctx, self.label)
        p = ctx.plant
        same = dataclasses.replace(self, label="gate") == LQ(label="gate", Q=model.cost)  # the training's design
        decision = model.default_decision if same and model.default_decision is not None else model.gate_lq(self, ctx)
        if decision.rho is None:
            return _fallback(ctx, decision.reason, model)
        K = np.asarray(self.design(model, decision.rho, order=decision.order).K)[0]
        comp = PredictorDamping("ctrl", model.predictor_of(decision.order), clipped_law(K, model.sv_weights, p.c_nominal),
                                sensors=ctx.sensors, c_nominal=p.c_nominal, c_min=model.c_min, c_max=model.c_max,
                                sv_weights=model.sv_weights, force=ctx.measured_force is not None)
        comp.gain = K  # the law is K, w and the clip: exportable as an FMU (scenarios.controller_export)
        info = {"rho": decision.rho, "gate": decision.reason, "order": decision.order,
                "damping_range": [model.c_min, model.c_max]}  # N s/m: the TMD's, or the commissioned device's
        spares = {}
        for signal, sub in model.spares.items():  # the designs on the remaining sensors (training.spare)
            spares[signal] = self._spare(comp, signal, sub, ctx)
        if spares:
            info["spares"] = spares
        return Built(comp, tuple(ctx.sensors), info=info, connections=_force_connection(ctx))

    def _spare(self, comp, signal: str, sub, ctx) -> str:
        """Give ``comp`` the gated design of the spare model ``sub`` (identified without ``signal``); what was done."""
        keep = list(sub.signals)
        kind = dataclasses.replace(self, Q=spare_weights(self.Q, keep, tuple(ctx.sensors)))
        same = dataclasses.replace(kind, label="gate") == LQ(label="gate", Q=kind.Q)
        decision = sub.default_decision if same and sub.default_decision is not None else sub.gate_lq(kind, ctx)
        if decision.rho is None:
            return f"none (the gate refused the design without {signal}: {decision.reason})"
        K = np.asarray(kind.design(sub, decision.rho, order=decision.order).K)[0]
        w = np.zeros(len(ctx.sensors))
        w[keep] = sub.sv_weights
        comp.add_spare(signal, sub.predictor_of(decision.order), clipped_law(K, w, ctx.plant.c_nominal, keep=keep), keep)
        return f"order {decision.order}, rho {decision.rho:g} on {', '.join(ctx.sensors[i] for i in keep)}: {decision.reason}"


def clipped_law(K, w, c_nominal: float, *, keep=None):
    """The lq law ``(z, y) -> c``: ``c_nominal - u* / sv`` with ``u* = -K z`` and ``sv = w' y`` (``c_nominal`` when
    ``|sv| < 1e-9``), on the signals ``keep`` of ``y`` only when given (a failed one is never read)."""
    K, w = np.asarray(K, dtype=float), np.asarray(w, dtype=float)
    k = None if keep is None else np.asarray(keep, dtype=int)

    def law(z, y):
        try:
            with np.errstate(over="ignore", invalid="ignore"):  # no warning: fsum refuses the inf terms, just below
                terms = K * z
            u_star = -math.fsum(terms)  # correctly rounded: the controller FMU computes the same double
        except (ValueError, OverflowError):  # inf - inf or an intermediate overflow: no command (the controller
            return math.nan  # then goes passive, DampingController)
        sv = float(w @ y) if k is None else float(w[k] @ np.asarray(y)[k])
        if abs(sv) < 1e-9:
            return c_nominal
        return c_nominal - u_star / sv

    return law


def _gated_rho(model) -> float:
    """The force weight the gate chose for the default ``lq`` design (its default when the gate refused)."""
    decision = model.default_decision
    return decision.rho if decision is not None and decision.rho is not None else LQ.rho


_SMPC_GATE_STARTS = 8  # windows of 30 s of the SMPC's own check (one SMPC solve per window and sample: 2 x 8 x 150)


@register
class PredictorSMPCKind(ControllerKind):
    """Stochastic MPC on the identified output-only predictor with the bilinear damper and a stroke limit."""

    name = "smpc"
    needs = (PredictorModel,)
    takes_measured_force = True
    summary = "stochastic MPC on the output-only predictor: damper bounds, bilinear force, stroke limit"
    horizon: int = key(15, minimum=1, doc="prediction horizon, predictor steps (15 x 0.2 s = 3 s)")
    control_horizon: int = key(5, minimum=1, doc="free moves (move blocking) over the horizon")
    n_paths: int = key(20, minimum=2, doc="rollouts per solve")
    Q: tuple[float, ...] = predictor_output_weights()
    R_u: float = departure_weight()
    R_du: float = increment_weight()
    stroke_limit: float | None = key(None, unit="m", positive=True, doc="limit of |stroke| (none: unlimited)")
    back_off: float = key(1.0, minimum=0.0, doc="stroke standard deviations kept from the limit")
    terminal: bool = key(True, doc="close the horizon by the LQ cost-to-go")
    terminal_rho: float | None = key(None, positive=True,
                                     doc="its force weight, lq's scaling (none: the weight the gate chose for lq)")

    def check_scenario(self, sc, where: str) -> None:
        """Refuse more free moves than the horizon has steps, and a stroke limit the sensors do not measure (else
        the build fails after the training run)."""
        at = f" (scenario {sc.path})" if getattr(sc, "path", None) is not None else ""
        check_rollouts(where, self.horizon, self.n_paths)
        if self.control_horizon > self.horizon:
            raise ScenarioError(f"{where}.control_horizon: expected at most horizon = {self.horizon}, got "
                                f"{self.control_horizon}{at}")
        if self.stroke_limit is not None and getattr(sc, "stroke_weights", 0) is None:
            raise ScenarioError(f"{where}.stroke_limit: the sensors do not give the stroke; expected stroke, or x_tmd "
                                f"and x_{sc.tmd_floor_name}, among sensors.signals, got {', '.join(sc.sensor_names)}{at}")

    def controller(self, model, predictor, rng):
        """The :class:`masmpc.predictor_smpc.PredictorSMPC` of this kind on ``predictor``, its horizon closed
        by the cost-to-go of the LQ design on the same predictor and output weights (force weight
        ``terminal_rho``, by default the one the gate chose for ``lq``): the horizon (3 s) is half the
        benchmark's first period, and without a terminal cost the plan ignores what its moves leave in the
        structure after it. With a ``stroke_limit`` too (the usual MPC arrangement: the constraint on the
        horizon, the unconstrained cost-to-go after it)."""
        from masmpc.predictor_smpc import PredictorSMPC

        if self.stroke_limit is not None and model.stroke_weights is None:
            raise ScenarioError(f"controllers.{self.label}.stroke_limit: the sensors do not give the stroke; expected "
                                f"stroke, or x_tmd and the TMD floor's x, among sensors.signals")
        limits = [] if self.stroke_limit is None else [(model.stroke_weights, self.stroke_limit)]
        terminal = None
        if self.terminal:
            rho = _gated_rho(model) if self.terminal_rho is None else self.terminal_rho
            terminal = LQ(label="gate", Q=self.Q).design(model, rho, predictor=predictor).terminal_weight()
        return PredictorSMPC(predictor, horizon=self.horizon, control_horizon=self.control_horizon,
                             n_paths=self.n_paths, Q=np.asarray(self.Q), R_u=self.R_u, R_du=self.R_du,
                             decision_bounds=(model.c_min - model.c_nominal, model.c_max - model.c_nominal),
                             bilinear=-model.sv_weights, output_limits=limits, back_off=self.back_off,
                             y_scale=model.y_scale, terminal=terminal, rng=rng)

    def gate(self, model, rng) -> tuple[bool, str]:
        """The SMPC's own cross-fitted check (as the ``lq`` gate does for its designs, see
        :mod:`scenarios.gate`): the SMPC designed on one half-model of the deployed order has its closed
        loop predicted on the other half's model, both directions, on ``_SMPC_GATE_STARTS`` windows of
        ``GATE_SECONDS``; it is deployed if the mean predicted ratio to passive is below ``1 - gate``.
        The default ``lq`` design of the same half is predicted on the same windows and innovations, for the
        record. A design that passed the ``lq`` gate can still make an SMPC worse than passive, hence a check
        of the SMPC itself; it needs the mean of both directions, not each, below ``1 - gate``."""
        p = model.order
        rho = _gated_rho(model)
        seeds = np.random.default_rng(rng).integers(0, 2**31, size=2)
        lq = LQ(label="gate", Q=model.cost)  # the default design of the training, for the record
        pairs = []
        for side in (0, 1):
            def factory(n_starts, side=side, seed=int(seeds[side])):
                ctrls = [self.controller(model, model.halves[p][side], np.random.default_rng(seed + k))
                         for k in range(n_starts)]
                return lambda z: np.array([float(np.asarray(c.step(zk).v).ravel()[0])
                                           for c, zk in zip(ctrls, z, strict=True)])
            K = np.asarray(lq.design(model, rho, predictor=model.halves[p][side]).K)[0]
            r = predicted_ratios([model.halves[p][1 - side]], [(p, K), (p, factory)], model, seed=100 * side,
                                 n_starts=_SMPC_GATE_STARTS, longest=GATE_SECONDS)[0]
            pairs.append((float(r[0]), float(r[1])))
        mean, worst = float(np.mean([sm for _q, sm in pairs])), max(sm for _q, sm in pairs)
        txt = (f"smpc on order {p}: cross-fitted predicted ratios to passive {pairs[0][1]:.3f}, {pairs[1][1]:.3f} "
               f"(the lq design's {pairs[0][0]:.3f}, {pairs[1][0]:.3f} on the same {_SMPC_GATE_STARTS} windows of "
               f"{GATE_SECONDS:g} s)")
        if mean < 1.0 - model.gate:
            return True, f"{txt}, mean {mean:.3f}"
        return False, f"{txt}: mean {mean:.3f}, worst {worst:.3f} (mean below {1.0 - model.gate:g} needed)"

    def build(self, ctx: BuildContext) -> Built:
        model = _model(ctx, self.label)
        if not model.deploy:
            return _fallback(ctx, model.reason, model)
        p = ctx.plant
        try:
            passed, why = self.gate(model, ctx.rng)
        except ControlError as exc:  # the SMPC cannot be solved on a half-model: not deployable
            passed, why = False, f"smpc on a half-model failed: {exc}"
        if not passed:
            return _fallback(ctx, why, model)
        smpc = self.controller(model, model.predictor, ctx.rng)
        steps: list = []

        def law(z, y):
            out = smpc.step(z)
            steps.append(out)
            return p.c_nominal + float(np.asarray(out.v).ravel()[0])

        comp = PredictorDamping("ctrl", model.predictor, law, sensors=ctx.sensors, c_nominal=p.c_nominal,
                                c_min=model.c_min, c_max=model.c_max, sv_weights=model.sv_weights,
                                force=ctx.measured_force is not None)
        comp.steps = steps
        return Built(comp, tuple(ctx.sensors), info={"order": model.predictor.order, "gate": f"{model.reason}; {why}",
                                                     "damping_range": [model.c_min, model.c_max]},
                     connections=_force_connection(ctx))
