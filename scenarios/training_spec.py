"""The ``[training]`` table of a scenario: :class:`TrainingSpec`, the run the models are identified from."""

from __future__ import annotations

from dataclasses import dataclass

from .errors import ScenarioError
from .registry import key as spec_key

__all__ = ["LOAD_SAMPLE_SECONDS", "TrainingSpec", "check_training_load", "with_mean_speed"]

#: The training run's load record the full-knowledge reference fits its load filter to: the warm-up and at most
#: this much of the run after it, s (a filter of the load's spectrum needs minutes, not the hours of a training).
LOAD_SAMPLE_SECONDS = 600.0


@dataclass(frozen=True)
class TrainingSpec:
    """The identification run: the plant under a random damping probe, on its own draw of the load.

    Attributes
    ----------
    duration : float
        Length of the training run after its warm-up, s.
    source : {"probe", "service"}
        ``"probe"``: a dedicated run of random damping levels uniform in ``[c_min, c_max]``; ``"service"``:
        the building in service under the passive TMD with a bounded dither on the damping command, levels
        uniform in ``c_nominal +- dither (c_max - c_min) / 2`` (clipped to the bounds). The dither's extra
        damper force is at most ``dither (c_max - c_min) / 2 |sv|`` (N, ``sv`` the stroke velocity, m/s),
        its extra power at most that times ``|sv|`` (W).
    dither : float
        ``"service"``: the dither amplitude, a fraction in [0, 1] of the damping half-range.
    mean_speed : float or None
        The training run's mean wind speed, m/s, for a wind load (a model trained under one wind and deployed
        under another); None: the load's own.
    probe_hold : float
        Holding time of each random damping level (probe or dither), s.
    window : float
        ``paper_smpc``: length of the windows the record is cut into (the SDE ensemble's paths), s.
    skip : float
        ``paper_smpc``: start of the record left out, s.
    sample_dt : float
        ``lq`` / ``smpc``: sample interval of the output-only predictor, s (their control interval).
    min_order, max_order : int
        ``lq`` / ``smpc``: range of predictor orders (lags); at most five candidate orders spread over it, the
        quality gate chooses among them (:mod:`scenarios.training`).
    validation : float
        Fraction of the training record held out (the end) to choose the ridge weight and to check that the
        known input improves the predictions.
    gate : float
        Quality gate: the deployed controller must be predicted to beat the passive TMD by at least this
        fraction on average over the cross-fitted half-models of the training record; else the passive TMD is deployed
        and the fallback is reported.
    commissioning : float
        ``lq`` / ``smpc`` through a device that does not apply the damping commanded (``[damper] kind = "mr"``): a
        commissioning run of this many seconds at the damping bounds before the training, whose realised range
        replaces the TMD's bounds for the dither, the designs, their gate and their command
        (:mod:`scenarios.commissioning`); 0: none (the TMD's bounds). At least :data:`COMMISSIONING_HOLDS` holds of
        ``probe_hold``, and only for an identified controller.
    spare : tuple of str
        ``lq``: sensor signals (e.g. ``x_76``) the predictor is also identified and gated without, from the same
        record (its statistics hold every subset's): when that sensor fails in service
        (:mod:`scenarios.faults`), ``lq`` switches to the design on the remaining sensors instead of the passive
        TMD. The stroke velocity's signals (``v_<floor>``, ``v_tmd``) cannot be spared (the clip law needs them),
        nor a signal an ``lq``'s ``Q`` weighs (no measured cost would be left).
    """

    duration: float = spec_key(600.0, unit="s", positive=True, doc="the training run, after its warm-up")
    source: str = spec_key("probe", choices=("probe", "service"),
                           doc="probe: random damping levels over the whole range; service: the passive TMD "
                               "with a bounded dither")
    dither: float = spec_key(0.5, minimum=0.0, doc="service: dither amplitude, a fraction (at most 1) of the "
                                                   "damping half-range around c_nominal")
    mean_speed: float | None = spec_key(None, unit="m/s", positive=True,
                                        doc="the training run's mean wind speed (default: the load's)")
    probe_hold: float = spec_key(0.5, unit="s", positive=True, doc="holding time of each random damping level")
    window: float = spec_key(5.0, unit="s", positive=True, doc="paper_smpc: the SDE ensemble's path length")
    skip: float = spec_key(20.0, unit="s", minimum=0.0, doc="paper_smpc: start of the record left out")
    sample_dt: float = spec_key(0.2, unit="s", positive=True, doc="lq / smpc: the predictor's sample interval")
    min_order: int = spec_key(18, minimum=1, doc="lq / smpc: smallest predictor order")
    max_order: int = spec_key(30, minimum=1, doc="lq / smpc: largest predictor order")
    validation: float = spec_key(0.25, positive=True, doc="fraction of the record held out, below 0.9")
    gate: float = spec_key(0.01, minimum=0.0, doc="predicted improvement over the passive TMD required")
    commissioning: float = spec_key(0.0, unit="s", minimum=0.0, doc="lq / smpc through an MR damper: a run at the "
                                    "damping bounds measuring the range the device realises (0: none)")
    spare: tuple[str, ...] = spec_key((), doc="lq: signals the predictor is also identified and gated without (the "
                                              "design on the remaining sensors when that one fails)")


#: The fewest random holds at the bounds a commissioning run may have (each bound is then held by some of them).
COMMISSIONING_HOLDS = 20


def check_training_load(sc) -> None:
    """``training.mean_speed`` only for a load kind with a mean speed; a dither for a service training of the
    predictor."""
    if sc.training.source == "service" and sc.training.dither == 0 and "predictor" in sc.needs:
        raise ScenarioError("training.dither: expected > 0 with source = 'service' (the damper's effect is identified "
                            "from the dither: without it the known input is zero), got 0")
    names = sc.sensor_names
    for i, sig in enumerate(sc.training.spare):
        if sig not in names:
            raise ScenarioError(f"training.spare[{i}]: expected one of the measured signals {', '.join(names)}, got "
                                f"{sig!r}")
    if "predictor" in sc.needs:
        sv = sc.signal_weights.sv  # a ScenarioError when the sensors give no stroke velocity or cost
        for i, sig in enumerate(sc.training.spare):
            if sig not in names or sv[names.index(sig)] != 0:
                spareable = [n for n, w in zip(names, sv, strict=True) if w == 0]
                raise ScenarioError(f"training.spare[{i}]: expected one of {', '.join(spareable)} (the signals "
                                    f"{', '.join(n for n, w in zip(names, sv, strict=True) if w != 0)} make the "
                                    f"stroke velocity of the clip law and cannot be spared), got {sig!r}")
    from .predictor_model import spare_weights

    for ctrl in sc.controllers:  # each spare design's cost, as the training will make it (spare_weights)
        Q = getattr(ctrl, "Q", None) if ctrl.name == "lq" else None
        hit = []
        for sig in sc.training.spare if Q is not None else ():
            try:
                spare_weights(Q, [i for i, n in enumerate(names) if n != sig], names)
            except ScenarioError:
                hit.append(sig)
        if hit:
            raise ScenarioError(f"training.spare: controllers.{ctrl.label}.Q weighs {', '.join(hit)}: a design without "
                                f"it has no measured cost; expected signals its Q does not weigh, got "
                                f"{list(sc.training.spare)!r}")
    if len(set(sc.training.spare)) != len(sc.training.spare):
        raise ScenarioError(f"training.spare: expected distinct signals, got {list(sc.training.spare)!r}")
    if sc.training.commissioning > 0 and "predictor" not in sc.needs:
        raise ScenarioError(f"training.commissioning: measures the damping range for the identified controllers (lq, "
                            f"smpc), and the scenario lists none; expected 0, got {sc.training.commissioning!r}")
    holds = sc.training.commissioning / sc.training.probe_hold
    if 0 < holds < COMMISSIONING_HOLDS:  # a bound held by none of them: P = 2^(1 - holds), 2e-6 at 20
        raise ScenarioError(f"training.commissioning: expected at least {COMMISSIONING_HOLDS} holds of training.probe_hold "
                            f"= {sc.training.probe_hold:g} s ({COMMISSIONING_HOLDS * sc.training.probe_hold:g} s), got "
                            f"{sc.training.commissioning!r}")
    if sc.training.commissioning > 0 and sc.damper.measured_force is None:
        raise ScenarioError(f"training.commissioning: measures the range a device with a load cell realises "
                            f"([damper] kind = 'mr'); the damper kind {sc.damper.name!r} applies the damping commanded: "
                            f"expected 0, got {sc.training.commissioning!r}")
    if sc.training.mean_speed is not None and with_mean_speed(sc.load, 10.0) is None:
        raise ScenarioError(f"training.mean_speed: expected a wind load with a mean speed, got load kind "
                            f"{sc.load.name!r}")


def with_mean_speed(kind, speed: float):
    """The load kind ``kind`` at the mean wind speed ``speed`` (m/s): its own ``mean_speed`` key or its wind
    field's (``along_wind``); None for a kind without one."""
    import dataclasses

    if hasattr(kind, "mean_speed"):
        return dataclasses.replace(kind, mean_speed=float(speed))
    field = getattr(kind, "field", None)
    if field is not None and hasattr(field, "mean_speed"):
        return dataclasses.replace(kind, field=dataclasses.replace(field, mean_speed=float(speed)))
    return None
