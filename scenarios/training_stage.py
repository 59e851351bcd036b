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

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from masmpc import IdentifiedSDE

from . import components, recording
from .controllers import RandomDampingProbe
from .model_needs import MODEL_NAMES, LoadSample
from .run_master import Loaded, add_sensors, draw_load, run_seeds, scenario_master
from .training import PredictorModel, train_predictor, train_sde

__all__ = ["Trained", "train_models"]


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
    load = draw_load(sc, b, a.warmup + tr.duration, seeds.training_load, kind=sc.load.training_variant())
    m = scenario_master(sc, fmus["tmd"], load)
    probe = RandomDampingProbe("probe", c_min=plant.c_min, c_max=plant.c_max, hold=tr.probe_hold,
                               seed=np.random.default_rng(seeds.probe))
    probe.switch_on(a.warmup, plant.c_nominal)
    m.add(probe)
    sc.damper.connect(m, "probe", fmus, b)  # probe.c_cmd -> plant.c_cmd (or the MR damper's law)
    add_sensors(sc, m, seeds.sensors)
    quiet = {"record_outputs": False} if isinstance(m, components.ScenarioMaster) else {}  # no component outputs
    rec = m.run(stop_time=a.warmup + tr.duration, record=list(recording.TRAINING_RECORD), every=sc.dt, **quiet)
    y, c = rec["sensors.y"][a.k0:], rec["plant.damping"][a.k0:]
    log(f"  training: {tr.duration:g} s under a random damping probe (after {a.warmup:g} s warm-up)")
    models: dict[str, Any] = {}
    id_seeds = seeds.identify.spawn(2)
    if IdentifiedSDE in needs:
        models[MODEL_NAMES[IdentifiedSDE]] = train_sde(y, c, dt=sc.dt, spec=tr, c_nominal=plant.c_nominal,
                                                       rng=np.random.default_rng(id_seeds[0]), log=log)
    if PredictorModel in needs:
        models[MODEL_NAMES[PredictorModel]] = train_predictor(y, c, dt=sc.dt, spec=tr, plant=plant,
                                                              sensors=sc.sensor_names,
                                                              rng=np.random.default_rng(id_seeds[1]), log=log)
    sample = LoadSample(values=load.ground_acceleration if load.is_seismic else load.force, dt=load.dt,
                        ground_motion=bool(load.is_seismic))
    out = Trained(loaded=loaded, models=models, load_sample=sample)
    for line in out.summary():
        log(line)
    return out
