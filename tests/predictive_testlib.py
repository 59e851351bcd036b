"""Scenarios of the model-agnostic controllers on the true plant, shared by their acceptance tests."""

import numpy as np

from scenarios.controllers import parse_controller
from scenarios.loads import parse_load
from scenarios.scenario import Scenario, SensorSpec, TrainingSpec

ACROSS = {"kind": "across_wind", "lift_coefficient": 0.04}  # the shipped scenario's load: 0.125 m bare roof RMS
WHITE = {"kind": "white_noise", "intensity": 1e5}
STROKE_LIMIT = 0.6  # m: the shipped load's passive peak strokes are 0.42-0.56 m, the lq's 0.53-0.8 m


#: The shipped across-wind scenario's training: an hour of service under the passive TMD, dither 0.3.
SERVICE = {"source": "service", "duration": 3600.0, "dither": 0.3}


def scenario(load, seed, controllers, *, training=600.0, service: bool = False):
    """Passive plus ``controllers`` (tables), 60 s warm-up, 100 s evaluated; trained on a ``training`` s probe
    run, or (``service``) as the shipped across-wind scenario is (:data:`SERVICE`)."""
    ctrls = tuple(parse_controller(i, t, n_sensors=4) for i, t in enumerate([{"kind": "passive"}, *controllers]))
    spec = dict(SERVICE) if service else {"duration": training}
    return Scenario(name="t", load=parse_load(load), controllers=ctrls, seed=seed, duration=100.0, warmup=60.0,
                    sensors=SensorSpec(noise_std=(1e-4,) * 4),
                    training=TrainingSpec(**spec, sample_dt=0.2, min_order=18, max_order=30))


def ratios(res, label):
    """RMS x_76 and a_75 ratios to passive and the peak |stroke| after the first 20 s (m)."""
    p, r = res.responses["passive"], res.responses[label]
    rms = lambda a: float(np.sqrt(np.mean(a**2)))  # noqa: E731
    k = int(round(20.0 / 0.01))
    return (rms(r.displacement[:, 75]) / rms(p.displacement[:, 75]),
            rms(r.acceleration[:, 74]) / rms(p.acceleration[:, 74]), float(np.max(np.abs(r.stroke[k:]))))
