"""Stage 3 of the run (:mod:`scenarios.run`): the load, and the master wiring every run shares.

:func:`draw_scenario_load` draws the scenario's load (:mod:`scenarios.loads`) for the warm-up plus the run;
:func:`scenario_master` is the co-simulation master of one run (the plant FMU, the load played by
:class:`LoadPlayback`, the scenario's ``[[components]]``), :func:`add_sensors` and
:func:`connect_measurements` wire the sensors. :func:`run_seeds` gives every random draw of a run its own
generator from the scenario's seed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fmu import FMUComponent, Master, Port, PythonComponent

from . import components
from .errors import ScenarioError
from .fmu_cache import PlantFMUs
from .loads import LoadRecord
from .sensors import Sensors

__all__ = ["LoadPlayback", "Loaded", "RunSeeds", "add_sensors", "connect_measurements", "sensor_noise", "draw_load",
           "draw_scenario_load", "run_seeds", "scenario_master"]


@dataclass(frozen=True)
class RunSeeds:
    """The generators' seeds of one scenario run, each its own stream of ``SeedSequence(seed)``.

    Attributes
    ----------
    load, training_load, probe, sensors, identify, controllers, commissioning : numpy.random.SeedSequence
        The evaluated runs' load, the training run's load, its damping probe, the sensor noise (restarted
        for every run: all controllers see the same sensor noise draws), the identification (spawned into
        the SDE's and the predictor's), the controllers (spawned one per controller) and the commissioning run
        (:mod:`scenarios.commissioning`: spawned into its load and its probe). The seventh child leaves the first
        six as they were.
    """

    load: np.random.SeedSequence
    training_load: np.random.SeedSequence
    probe: np.random.SeedSequence
    sensors: np.random.SeedSequence
    identify: np.random.SeedSequence
    controllers: np.random.SeedSequence
    commissioning: np.random.SeedSequence


def run_seeds(seed: int) -> RunSeeds:
    """The :class:`RunSeeds` of the scenario seed ``seed`` (fresh sequences: spawning from them is
    reproducible call after call)."""
    return RunSeeds(*np.random.SeedSequence(seed).spawn(7))


class LoadPlayback(PythonComponent):
    """Plays a load record: floor forces ``force[k]`` (N) on the vector port ``F``, or the ground
    acceleration ``a_g[k]`` (m/s^2) on ``a_g``, at t_k = k dt.

    An in-memory record is played from its array; a streamed one (``load.streamed``, a long or scheduled wind
    load, :class:`scenarios.loads.segmented.StreamedLoadRecord`) block by block (``load.block_span`` /
    ``load.block``), the previous block released before the next is read, so the playback holds about one
    segment of the record whatever its length.
    """

    def __init__(self, name: str, load: LoadRecord):
        self.dt = load.dt
        self.load = load
        self.n_steps = load.n_steps
        self.port = "a_g" if load.is_seismic else "F"
        if load.streamed:
            self.data, self.k0, self.k1 = None, 0, 0
        else:
            self.data = np.asarray(load.ground_acceleration if load.is_seismic else load.force)
            self.k0, self.k1 = 0, self.n_steps
        out = (Port("a_g", unit="m/s2"),) if load.is_seismic else (Port("F", size=load.n_columns, unit="N"),)
        super().__init__(name, outputs=out)

    def _row(self, k: int):
        if not self.k0 <= k < self.k1:
            self.data = None  # the old block goes before the next is drawn
            self.k0, self.k1 = self.load.block_span(k)
            self.data = self.load.block(self.k0, self.k1)
        return self.data[k - self.k0]

    def initialize(self, t):
        self.y[self.port] = self._row(0)

    def do_step(self, t, h):
        k = min(int(round((t + h) / self.dt)), self.n_steps - 1)
        self.y[self.port] = self._row(k)


def scenario_master(sc, plant_fmu: Path, load: LoadRecord) -> Master:
    """The master of one run of ``sc``: the plant FMU ``plant_fmu`` (``"plant"``) driven by ``load``
    (``"load"``), with the scenario's ``[[components]]`` and ``[[connections]]`` (:mod:`scenarios.components`)."""
    m = Master(step=sc.dt, scheme="jacobi")
    if sc.connections:
        m = components.master(sc, step=sc.dt, scheme="jacobi")
    m.add(FMUComponent("plant", plant_fmu))
    m.add(LoadPlayback("load", load))
    if load.is_seismic:
        m.connect("load.a_g", "plant.a_g")
    else:
        m.connect("load.F", "plant.F")
    return m


def add_sensors(sc, m: Master, seed, *, faults: bool = False, t_faults: float = 0.0) -> None:
    """Add the scenario's sensors (``"sensors"``: noise and delay of ``[sensors]``, generator from ``seed``)
    reading the plant's measured outputs; with ``faults`` the scenario's ``[[faults]]`` too, their starts
    counted from ``t_faults`` (s: the end of the warm-up)."""
    names = sc.sensor_names
    hits = tuple((names.index(f.signal), f) for f in sc.faults) if faults else ()
    m.add(Sensors("sensors", len(names), noise_std=sc.sensors.noise(len(names)), delay=sc.sensors.delay,
                  seed=np.random.default_rng(seed), faults=hits, t_faults=t_faults,
                  models=sc.sensors.model_list(names), dt=sc.dt))
    for i, s in enumerate(names, start=1):
        m.connect(f"plant.{s}", f"sensors.x[{i}]")


def sensor_noise(sc, seed, n_instants: int) -> np.ndarray:
    """The noise draws of :func:`add_sensors`' component over ``n_instants`` exchange instants from the start,
    shape (n_instants, n_sensors), in the signals' units (the same generator, the same order: one draw of every
    signal per instant). Only for sensors without models (``sc.sensors.additive``): the others' readings are not
    the true values plus a noise."""
    if not sc.sensors.additive:
        raise ScenarioError("sensors.models: the readings of modelled sensors are not the true values plus a noise "
                            "(no noise record replays them)")
    std = sc.sensors.noise(len(sc.sensor_names))
    # one array of draws in C order is the generator's stream drawn n_sensors at a time (the same doubles)
    return np.random.default_rng(seed).standard_normal((int(n_instants), std.size)) * std


def connect_measurements(sc, m: Master, ctrl: str, ports) -> None:
    """Connect the sensors' outputs to the input ``ports`` (sensor signal names) of the component ``ctrl``."""
    for port in ports:
        m.connect(f"sensors.y[{sc.sensor_names.index(port) + 1}]", f"{ctrl}.{port}")


def draw_load(sc, building, duration: float, seed, *, kind=None) -> LoadRecord:
    """The scenario's load (or the load kind ``kind``, e.g. its training variant) over ``duration`` s (plus two
    steps of margin for the playback)."""
    return (sc.load if kind is None else kind).generate(building.geometry, duration=duration + 2 * sc.dt, dt=sc.dt,
                            rng=np.random.default_rng(seed))


@dataclass(frozen=True, eq=False)
class Loaded:
    """The output of :func:`draw_scenario_load`: the plant FMUs and the load record of the evaluated runs."""

    plant: PlantFMUs
    load: LoadRecord

    @property
    def assembly(self):
        return self.plant.assembly

    def summary(self) -> list[str]:
        """The run log's line about the load."""
        a = self.assembly
        return [f"  load: {a.scenario.load.describe()}; {a.warmup:g} s warm-up + {a.scenario.duration:g} s"]


def draw_scenario_load(plant: PlantFMUs, *, log: Callable[[str], None] = lambda _msg: None) -> Loaded:
    """Stage 3: the load of every evaluated run (the warm-up plus the run), from the scenario's seed; ``log``
    receives :meth:`Loaded.summary`."""
    a = plant.assembly
    sc = a.scenario
    out = Loaded(plant=plant, load=draw_load(sc, a.building, a.stop_time, run_seeds(sc.seed).load))
    for line in out.summary():
        log(line)
    return out
