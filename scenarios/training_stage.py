"""Stage 4 of the run (:mod:`scenarios.run`): the training run and the models the controllers need.

The controller kinds declare what they need as types (:mod:`scenarios.model_needs`); this stage resolves
them, the one place that does. When a listed kind needs anything, the training run plays the TMD plant
under a random damping probe (:class:`scenarios.controllers.RandomDampingProbe`) on its own draw of the load
(the load kind's :meth:`~scenarios.loads.LoadKind.training_variant`), after the same warm-up as the runs,
recording the sensors and the applied damping (:data:`scenarios.recording.TRAINING_RECORD`). From its record
:mod:`scenarios.training` identifies the :class:`masmpc.IdentifiedSDE` (``paper_smpc``) and the
:class:`scenarios.training.PredictorModel` (``lq``, ``smpc``) with its quality gate; its load record is the
:class:`scenarios.model_needs.LoadSample` (the full-knowledge ``clipped_lqg``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from masmpc import IdentifiedSDE

from . import recording
from .commissioning import DampingBounds, commission, probe_run
from .model_needs import MODEL_NAMES, LoadSample
from .predictor_identification import predictor_model
from .run_master import Loaded, add_sensors, run_seeds
from .training import PredictorModel, candidate_orders, train_sde
from .training_record import TrainingRecorder
from .training_spec import LOAD_SAMPLE_SECONDS, with_mean_speed

__all__ = ["LOAD_SAMPLE_SECONDS", "Trained", "train_models", "training_levels", "training_load_kind"]


@dataclass(frozen=True, eq=False)
class Trained:
    """The output of :func:`train_models`.

    Attributes
    ----------
    loaded : scenarios.run_master.Loaded
        The previous stage's output (the assembly, the FMUs, the evaluation load).
    models : dict of str to object
        The identified models by name (:data:`scenarios.model_needs.MODEL_NAMES`: ``"sde"``,
        ``"predictor"``); empty when no listed controller needs one.
    load_sample : LoadSample or None
        The training run's load record (None without a training run).
    """

    loaded: Loaded
    models: dict[str, Any] = field(default_factory=dict)
    load_sample: LoadSample | None = None

    @property
    def assembly(self):
        return self.loaded.assembly

    def summary(self) -> list[str]:
        """The run log's lines about the identified models (the SDE's terms)."""
        if "sde" not in self.models:
            return []
        return ["  identified SDE:\n    " + str(self.models["sde"]).replace("\n", "\n    ")]


def training_levels(spec, plant) -> tuple[float, float]:
    """The range of the training run's damping levels, N s/m: the damping bounds for ``source = "probe"``,
    ``c_nominal +- dither (c_max - c_min) / 2`` clipped to the bounds for ``"service"``."""
    if spec.source == "probe":
        return float(plant.c_min), float(plant.c_max)
    half = 0.5 * spec.dither * (plant.c_max - plant.c_min)
    return max(float(plant.c_min), plant.c_nominal - half), min(float(plant.c_max), plant.c_nominal + half)


def training_load_kind(sc):
    """The training run's load kind: the scenario load's training variant, at ``training.mean_speed`` when set."""
    kind = sc.load.training_variant()
    if sc.training.mean_speed is not None:
        kind = with_mean_speed(kind, sc.training.mean_speed)
    return kind


def train_models(loaded: Loaded, *, log: Callable[[str], None] = lambda _msg: None) -> Trained:
    """Stage 4: the training run and the models of the listed controllers' needs (see the module docstring);
    no run at all when no controller needs anything.

    Parameters
    ----------
    loaded : scenarios.run_master.Loaded
    log : callable, optional
        Receives progress lines (the identified SDE's terms last, :meth:`Trained.summary`).

    Returns
    -------
    Trained
    """
    a = loaded.assembly
    sc, b, fmus = a.scenario, a.building, loaded.plant.fmus
    needs = sc.model_needs
    if not needs:
        return Trained(loaded=loaded)
    tr, seeds, plant = sc.training, run_seeds(sc.seed), b.plant
    bounds = DampingBounds(c_nominal=float(plant.c_nominal), c_min=float(plant.c_min), c_max=float(plant.c_max))
    if tr.commissioning > 0:  # check_training_load: only for the predictor, through a device with a load cell
        bounds = commission(sc, a, fmus, load_kind=training_load_kind(sc), seconds=tr.commissioning,
                            seed=seeds.commissioning, log=log)
    lo, hi = training_levels(tr, bounds)
    run = probe_run(sc, a, fmus, load_kind=training_load_kind(sc), seconds=tr.duration, load_seed=seeds.training_load,
                    probe_seed=seeds.probe, c_min=lo, c_max=hi)
    m, load = run.master, run.load
    add_sensors(sc, m, seeds.sensors)
    recorder = None
    if PredictorModel in needs:  # the predictor's samples and statistics, streamed (scenarios.training_record)
        force = sc.damper.measured_force
        every = int(round(tr.sample_dt / sc.dt))
        recorder = TrainingRecorder("recorder", n_sensors=len(sc.sensor_names), start=a.warmup, dt=sc.dt,
                                    every=every, n_samples=int(round(tr.duration / sc.dt)) // every - 1,
                                    orders=candidate_orders(tr), c_nominal=plant.c_nominal,
                                    sv_weights=sc.signal_weights.sv, force=force is not None)
        m.add(recorder)
        m.connect("sensors.y", "recorder.y")
        if force is None:
            m.connect("plant.damping", "recorder.c")
        else:  # a device that does not apply the damping commanded: its measured force is the known input
            m.connect(force, "recorder.F")
    # the whole record at the master's step only for the SDE (paper_smpc); the predictor's is streamed
    signals = list(recording.TRAINING_RECORD) if IdentifiedSDE in needs else []
    rec = m.run(stop_time=a.warmup + tr.duration, record=signals, every=sc.dt, **run.quiet)
    what = ("a random damping probe" if tr.source == "probe" else
            f"the passive TMD in service with a dither of +-{tr.dither:g} of the damping half-range")
    log(f"  training: {tr.duration:g} s under {what} (after {a.warmup:g} s warm-up)")
    models: dict[str, Any] = {}
    id_seeds = seeds.identify.spawn(2)
    if IdentifiedSDE in needs:
        y, c = rec["sensors.y"][a.k0:], rec["plant.damping"][a.k0:]
        models[MODEL_NAMES[IdentifiedSDE]] = train_sde(y, c, dt=sc.dt, spec=tr, c_nominal=plant.c_nominal,
                                                       rng=np.random.default_rng(id_seeds[0]), log=log)
    if recorder is not None:
        record, names = recorder.record(), sc.sensor_names
        args = dict(spec=tr, orders=candidate_orders(tr), c_nominal=plant.c_nominal, c_min=bounds.c_min,
                    c_max=bounds.c_max, sensors=names, log=log, weights=sc.signal_weights)
        pm = predictor_model(record, **args)
        spares = {s: predictor_model(record, outputs=[i for i, n in enumerate(names) if n != s], **args)
                  for s in tr.spare}  # the same record's statistics: no second pass over the data
        models[MODEL_NAMES[PredictorModel]] = dataclasses.replace(pm, spares=spares) if spares else pm
    # the whole record of a training of at most LOAD_SAMPLE_SECONDS (drawn for its length plus two steps)
    n_sample = a.k0 + int(round(min(tr.duration, LOAD_SAMPLE_SECONDS) / sc.dt)) + 3
    sample = LoadSample(values=load.block(0, min(n_sample, load.n_steps)), dt=load.dt,
                        ground_motion=bool(load.is_seismic))
    out = Trained(loaded=loaded, models=models, load_sample=sample)
    for line in out.summary():
        log(line)
    return out
