"""What a scenario needs from the machine that runs it: its files, its FMUs, the memory of its recordings.

A :class:`scenarios.Scenario` is valid or not by its table and its own values alone (its construction reads
no file and asks the host nothing). :func:`check_environment` checks the rest, once, before anything is
built: :func:`scenarios.load` (the loader of files and shipped names), ``masmpc run``,
:func:`scenarios.run_scenario` and :func:`scenarios.sweep` (once per sweep, before its cases) call it.

* **FMUs** (:func:`scenarios.components.check_components`): every ``[[components]]`` FMU and FMU controller
  exists, is an FMI 2.0 / 3.0 co-simulation FMU with a binary for this platform, its parameters and
  variables exist with the right causality;
* **files**: every other file the scenario reads (:meth:`scenarios.Scenario.input_files`) exists and reads;
* **memory** (:func:`check_memory`): the recordings the run keeps (:func:`memory_use`, counted from the
  signals each run records, :mod:`scenarios.recording`) fit into the memory the host has available.
"""

from __future__ import annotations

from dataclasses import dataclass

from masmpc import IdentifiedSDE

from . import recording
from ._checks import available_memory, format_bytes
from .components import check_components, output_count
from .errors import ScenarioError
from .training_spec import LOAD_SAMPLE_SECONDS

__all__ = ["AUTO_WARMUP_BOUND", "MemoryUse", "PlannedRun", "check_environment", "check_input_files", "check_memory",
           "memory_use", "planned_runs"]

#: Bound of the automatic warm-up of a load that is not a ground motion, s (the benchmark's is 299 s).
AUTO_WARMUP_BOUND = 300.0
#: Limit assumed when the system does not report its available memory, bytes.
_UNKNOWN_MEMORY = 8 * 2**30


def check_environment(sc) -> None:
    """Check what ``sc`` needs from this machine (see the module docstring): memory, FMUs, files.

    Parameters
    ----------
    sc : Scenario

    Raises
    ------
    ScenarioError
        Naming the key (``simulation.duration``, ``components[1].fmu``, ...), the expected and the received
        value, and the scenario file.
    """
    check_memory(sc)
    check_components(sc)  # external FMUs and FMU controllers: files, binaries, parameters, variables
    check_input_files(sc)


def check_input_files(sc) -> None:
    """Every file ``sc`` reads besides its own (:meth:`scenarios.Scenario.input_files`) is a readable file."""
    where = f" (scenario {sc.path})" if sc.path is not None else ""
    for path in sc.input_files():
        try:
            with open(path, "rb") as f:
                f.read(1)
        except OSError as exc:
            raise ScenarioError(f"{path}: expected a readable input file of the scenario, got "
                                f"{exc.strerror or exc}{where}") from None


@dataclass(frozen=True)
class PlannedRun:
    """One run the master steps for a scenario, as planned before anything is built.

    Attributes
    ----------
    key : str
        The key of its length (``simulation.duration``, ``training.duration``, ``training.commissioning``).
    warmup : float
        Its warm-up, s (an automatic one counted as :data:`AUTO_WARMUP_BOUND`; 0 for a ground motion).
    seconds : float
        Its length after the warm-up, s.
    steps : float
        Its master steps, ``(warmup + seconds) / dt`` (a float: no huge integer from a tiny step).
    """

    key: str
    warmup: float
    seconds: float
    steps: float


def planned_runs(sc) -> dict[str, PlannedRun]:
    """The runs the master steps for ``sc``, by the key of their length: the evaluated runs
    (``simulation.duration``, one per controller and the uncontrolled one), the training run when a controller
    needs a model (``training.duration``) and the commissioning run before it when one is asked for
    (``training.commissioning``, :mod:`scenarios.commissioning`), each after the same warm-up.
    :func:`scenarios.scenario_checks.check_steps` bounds their steps, :func:`memory_use` counts their rows."""
    auto = 0.0 if sc.load.seismic else AUTO_WARMUP_BOUND
    warmup = auto if sc.warmup is None else float(sc.warmup)
    lengths = [("simulation.duration", sc.duration)]
    if sc.model_needs:
        lengths.append(("training.duration", sc.training.duration))
        if sc.training.commissioning > 0:  # only for an identified controller and a device with a load cell
            lengths.append(("training.commissioning", sc.training.commissioning))
    return {key: PlannedRun(key=key, warmup=warmup, seconds=float(seconds), steps=(warmup + seconds) / sc.dt)
            for key, seconds in lengths}


@dataclass(frozen=True)
class MemoryUse:
    """What the run of a scenario keeps in memory (float64 arrays kept until the results are written).

    Attributes
    ----------
    nbytes : float
        Bytes of every recording and load record.
    training_nbytes : float
        Bytes of them from the training run.
    runs : int
        Evaluated runs (the uncontrolled one and one per controller).
    steps : float
        Samples of each evaluated run.
    training_steps : float
        Samples of the training run (0: none).
    """

    nbytes: float
    training_nbytes: float
    runs: int
    steps: float
    training_steps: float


def memory_use(sc) -> MemoryUse:
    """:class:`MemoryUse` of ``sc`` (what :attr:`scenarios.Scenario.memory_estimate` reports).

    Rows: ``(warmup + duration) / dt + 1`` per evaluated run (an automatic warm-up counted as
    :data:`AUTO_WARMUP_BOUND`); columns: the signals of each run (:func:`scenarios.recording.recording`,
    with the damper device's extras) plus the external components' Real outputs in every evaluated run, and
    the load (n floor forces or 1 ground acceleration; a streamed load, :meth:`scenarios.loads.LoadKind.held_samples`,
    the samples it holds at once); the training run when a controller needs it: its load likewise, the
    clipped LQG's load sample (:data:`scenarios.training_spec.LOAD_SAMPLE_SECONDS` after the warm-up) and the
    record at the master's step only for the SDE's training (the predictor's record is streamed into statistics
    of a bounded size, :mod:`scenarios.training_record`).
    """
    runs = planned_runs(sc)
    warmup = runs["simulation.duration"].warmup
    steps = runs["simulation.duration"].steps + 1  # rows: the initial one and one per master step
    n = sc.building.n_floors
    signals = recording.recording(sc.damper.record)
    # the load: its columns times the samples its record holds at once (all, unless the kind streams it)
    load_cols = 1 if sc.load.seismic else n
    held = sc.load.held_samples(duration=warmup + sc.duration, dt=sc.dt)
    cols = (recording.channels(signals.uncontrolled, n_floors=n)
            + len(sc.controllers) * recording.channels(signals.tmd, n_floors=n) + (load_cols if held == steps else 0))
    streamed = 0.0 if held == steps else load_cols * held
    if sc.components:  # the external components' outputs, recorded in every evaluated run
        cols += (1 + len(sc.controllers)) * output_count(sc)
    train, train_values = 0.0, 0.0
    if "training.duration" in runs:
        train = runs["training.duration"].steps + 1
        # the record at the master's step only for the SDE's training (the predictor's is streamed into
        # statistics of a bounded size); the training load held at once, and the clipped LQG's load sample
        rec_cols = (recording.channels(signals.training, n_floors=n, n_sensors=len(sc.sensor_names))
                    if IdentifiedSDE in sc.model_needs else 0)
        kind_t = sc.load.training_variant()
        cols_l = 1 if kind_t.seismic else n
        held_t = kind_t.held_samples(duration=warmup + sc.training.duration, dt=sc.dt)
        sample = 0.0 if held_t == train else min(train, (warmup + LOAD_SAMPLE_SECONDS) / sc.dt + 3)
        train_values = train * rec_cols + cols_l * (held_t + sample)
    return MemoryUse(nbytes=8.0 * (steps * cols + streamed + train_values), training_nbytes=8.0 * train_values,
                     runs=1 + len(sc.controllers), steps=steps, training_steps=train)


def _count(n: float) -> str:
    return f"{n:,.0f}" if n < 1e12 else f"{n:.3g}"


def check_memory(sc) -> None:
    """The run's recordings (:func:`memory_use`) fit into the host's available memory
    (:func:`scenarios._checks.available_memory`; 8 GiB assumed when the system does not report it)."""
    est = memory_use(sc)
    avail = available_memory()
    limit = _UNKNOWN_MEMORY if avail is None else avail
    if est.nbytes > limit:
        train = f" and a training run of {_count(est.training_steps)} steps" if est.training_steps else ""
        have = f"the {format_bytes(limit)} of memory available" if avail is not None else (
            f"{format_bytes(limit)} (the system does not report its available memory)")
        key = "training.duration" if 2 * est.training_nbytes > est.nbytes else "simulation.duration"
        raise ScenarioError(f"{key}: the run would keep {format_bytes(est.nbytes)} of recorded arrays "
                            f"({est.runs} runs of {_count(est.steps)} steps at dt = {sc.dt:g} s{train}, float64); "
                            f"expected at most {have} (shorten simulation.duration or training.duration, or "
                            f"raise simulation.dt)")
