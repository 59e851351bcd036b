"""A cheap closed loop for the mechanism tests of the predictive controllers and their quality gate.

The numpy :class:`structures.DiscretePlant` (the same exact-ZOH stepper the exported FMU runs in C) plays
the part of the plant FMU in a :class:`fmu.Master`; the load records, the training's probe, the sensors and
the controllers are the package's own (``scenarios.loads`` kinds, :func:`scenarios.training.train_predictor`,
:class:`scenarios.controllers.Sensors` and the components the controller kinds build). What the FMU run adds
on top (the FMI layer, the C code) is checked by the acceptance tests that run the FMU.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fmu import Master, Port, PythonComponent
from scenarios.controllers import BuildContext, Sensors, parse_controller
from scenarios.loads import BuildingGeometry
from scenarios.training import train_predictor

SENSORS = ("x_76", "v_76", "x_tmd", "v_tmd")
NOISE = 1e-4  # sensor noise std (m, m/s): the shipped scenarios'
DT = 0.01  # master step, s


class NumpyPlant(PythonComponent):
    """The discretised plant under a floor-force record: ``c_cmd`` in (N s/m), the sensed outputs and the
    applied ``damping`` out; ``force[k]`` (N, shape (n, 76)) is held over step k from ``t0 + k dt``."""

    def __init__(self, name, disc, force, *, x0, t0, outputs=SENSORS):
        self.disc, self.force, self.x0, self.t0 = disc, np.asarray(force, dtype=float), np.asarray(x0), float(t0)
        C = disc.plant.output_matrices()[0]
        self.C = C[[disc.plant.output_index(s) for s in outputs]]
        self.names = tuple(outputs)
        super().__init__(name, inputs=(Port("c_cmd", unit="N.s/m"),),
                         outputs=(*(Port(s) for s in outputs), Port("damping", unit="N.s/m")))

    def _write(self):
        for s, v in zip(self.names, self.C @ self.x, strict=True):
            self.y[s] = float(v)

    def initialize(self, t):
        self.x = self.x0.copy()
        self.y["damping"] = self.disc.plant.c_nominal
        self._write()

    def do_step(self, t, h):
        k = int(round((t - self.t0) / self.disc.dt))
        c = min(max(float(self.u["c_cmd"]), self.disc.plant.c_min), self.disc.plant.c_max)
        self.x = self.disc.step(self.x, self.force[k], c)
        self.y["damping"] = c
        self._write()


@dataclass(frozen=True)
class Draw:
    """One independent draw: the trained model and the passive and controlled evaluation runs."""

    model: object  # scenarios.training.PredictorModel
    ratio_x76: float  # RMS x_76 controlled / passive over the evaluated window
    info: dict


def training_record(disc, kind, rng, *, warmup, duration, hold=0.5):
    """The training run in numpy: the plant under a random damping probe (levels uniform in the bounds, held
    ``hold`` s) after ``warmup`` s under the tuned damper; sensors with white noise. Returns (y, c) from the
    end of the warm-up (as :func:`scenarios.run.run_scenario` hands them to the training)."""
    p = disc.plant
    n_w, n = int(round(warmup / DT)), int(round(duration / DT))
    force = kind.generate(BuildingGeometry.benchmark76(), duration=(n_w + n + 1) * DT, dt=DT, rng=rng).force
    per = int(round(hold / DT))
    c = np.concatenate([np.full(n_w, p.c_nominal), np.repeat(rng.uniform(p.c_min, p.c_max, n // per + 1), per)[:n]])
    resp = disc.simulate(force[:n_w + n], c)
    y = resp.select(list(SENSORS))[:-1] + NOISE * rng.standard_normal((n_w + n, len(SENSORS)))
    return y[n_w:], c[n_w:]


def run_draw(disc, kind, seed, spec, controller=None, *, warmup=60.0, duration=100.0, history=10.0):
    """Train on one draw, then run passive and the controller (default ``lq``) on a fresh load draw.

    The controlled run starts ``history`` s before the switch-on, from the passive run's state, so that the
    controller's memory is full at the switch-on; both runs are compared over ``duration`` s after it.
    """
    p = disc.plant
    g_train, g_load, g_sensors = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(3))
    y, c = training_record(disc, kind, g_train, warmup=warmup, duration=spec.duration, hold=spec.probe_hold)
    pm = train_predictor(y, c, dt=DT, spec=spec, plant=p, sensors=SENSORS, rng=0, log=lambda _m: None)
    n_w, n = int(round(warmup / DT)), int(round(duration / DT))
    force = kind.generate(BuildingGeometry.benchmark76(), duration=(n_w + n + 1) * DT, dt=DT, rng=g_load).force
    passive = disc.simulate(force[:n_w + n], p.c_nominal)
    x76 = passive["x_76"]
    k0 = n_w - int(round(history / DT))
    kind_c = parse_controller(1, controller or {"kind": "lq"}, n_sensors=len(SENSORS))
    built = kind_c.build(BuildContext(plant=p, sensors=SENSORS, noise_std=(NOISE,) * len(SENSORS), dt=DT,
                                      models={"predictor": pm}, rng=np.random.default_rng(seed)))
    m = Master(step=DT, scheme="jacobi")
    m.add(NumpyPlant("plant", disc, force[k0:], x0=passive.states[k0], t0=k0 * DT))
    comp = m.add(built.component)
    comp.switch_on(n_w * DT, p.c_nominal)
    m.add(Sensors("sensors", len(SENSORS), noise_std=NOISE, seed=g_sensors))
    for i, s in enumerate(SENSORS, start=1):
        m.connect(f"plant.{s}", f"sensors.x[{i}]")
    for port in built.ports:
        m.connect(f"sensors.y[{SENSORS.index(port) + 1}]", f"{comp.name}.{port}")
    m.connect(f"{comp.name}.c_cmd", "plant.c_cmd")
    rec = m.run(start_time=k0 * DT, stop_time=(n_w + n) * DT, record=["plant.x_76"], every=DT)
    t = rec.time
    on = t >= n_w * DT - 1e-9
    rms = lambda a: float(np.sqrt(np.mean(np.square(a))))  # noqa: E731
    return Draw(model=pm, ratio_x76=rms(rec["plant.x_76"][on]) / rms(x76[n_w:n_w + on.sum()]), info=built.info)
