"""The main job: run a scenario of the benchmark building through FMUs and the co-simulation master.

:func:`run_scenario` is a pipeline of stages, each a plain function of one input object to one output
object (frozen dataclasses), each in the module of its job; a sweep or a study can run any prefix of it:

===== ============================================== ============================ ===========================
stage function                                       input -> output              module
===== ============================================== ============================ ===========================
1     :func:`~scenarios.assembly.assemble`           Scenario -> Assembly         :mod:`scenarios.assembly`
2     :func:`~scenarios.fmu_cache.export_fmus`       FMURequest -> PlantFMUs      :mod:`scenarios.fmu_cache`
3     :func:`~scenarios.run_master.draw_scenario_load` PlantFMUs -> Loaded        :mod:`scenarios.run_master`
4     :func:`~scenarios.training_stage.train_models` Loaded -> Trained            :mod:`scenarios.training_stage`
5     :func:`~scenarios.runs.run_one` per            RunRequest -> RunResult      :mod:`scenarios.runs`
      :func:`~scenarios.runs.run_requests`
6     :func:`~scenarios.evaluation.evaluate`         Evaluation -> ScenarioResult :mod:`scenarios.evaluation`
7     :func:`~scenarios.result_files.write_outputs`  OutputRequest -> ScenarioResult :mod:`scenarios.result_files`
===== ============================================== ============================ ===========================

1. **assembly**: the scenario's building kind bare and with its semi-active TMD (``[tmd]``), the damper
   device, the warm-up;
2. **plant FMUs**: both plants exported as standard co-simulation FMUs (:func:`fmu.export_plant`), into
   the run's folder or a cache;
3. **load**: the scenario's load kind draws floor forces or a ground acceleration for the warm-up plus the
   run (played into the FMU by :class:`~scenarios.run_master.LoadPlayback`);
4. **training and models**, if a listed controller needs a model (:mod:`scenarios.model_needs`): the
   training run under a random damping probe, the SDE and / or the predictor identified from it;
5. **runs**: the uncontrolled building and one run per controller on the same load, each stationary when
   the evaluation starts (the warm-up plays first, the controllers switch on at its end);
6. **criteria**: J1..J12 of every controlled run against the uncontrolled one, and the seismic criteria
   for ground motions;
7. **outputs**: criteria, results, the identified models, figures, a rerun recording, SSP systems.

A run whose component fails keeps what was recorded up to the failure (its ``error`` in
``ScenarioResult.runs[label]``); the other runs go on.

A study that needs only a prefix, e.g. the runs without criteria or files (the FMUs from a cache)::

    check_environment(sc)                       # scenarios.environment: files, FMUs, memory
    a = assemble(sc)
    trained = train_models(draw_scenario_load(export_fmus(FMURequest(a, cache="fmu-cache"))))
    runs = run_all(trained)                     # scenarios.runs: {label: RunResult}
    result = evaluate(Evaluation(ScenarioResult(scenario=sc, runs=runs, time=runs["uncontrolled"].time),
                                 a.building))
"""

from __future__ import annotations

import contextlib
import dataclasses
import time
from collections.abc import Callable

import numpy as np

from . import components
from .assembly import Building, assemble, build_building, warmup_time
from .controllers import BuildContext, RandomDampingProbe
from .environment import check_environment
from .errors import ScenarioError
from .evaluation import Evaluation, evaluate
from .fmu_cache import FMURequest, export_fmus, fmu_cache_key, plant_fmu_names
from .outputs import RunFolder
from .result import RunResult, ScenarioResult
from .result_files import OutputRequest, write_incomplete, write_outputs
from .run_master import draw_load, draw_scenario_load
from .runs import run_one, run_requests
from .scenario import Scenario
from .training_stage import train_models

__all__ = ["BuildContext", "Building", "RandomDampingProbe", "RunResult", "ScenarioResult", "StageClock",
           "build_building", "draw_load", "fmu_cache_key", "plant_fmu_names", "run_scenario", "warmup_time"]



class StageClock:
    """Wall-clock seconds per named stage: ``with clock("load"): ...`` records ``timings["load"]`` when the
    block ends (or fails); ``when=False`` records nothing."""

    def __init__(self) -> None:
        self.timings: dict[str, float] = {}

    @contextlib.contextmanager
    def __call__(self, name: str, *, when: bool = True):
        t0 = time.perf_counter()
        try:
            yield
        finally:
            if when:
                self.timings[name] = time.perf_counter() - t0


def _check_request(sc, *, write: bool, rrd_every, ssp: bool, environment_checked: bool) -> Building | None:
    """The arguments of :func:`run_scenario`, the environment and the connections' plant variables, before
    the output folder is touched (bad input); the building the wiring check built (None without connections),
    for stage 1 to reuse."""
    if not isinstance(sc, Scenario):
        raise ScenarioError(f"sc: expected a scenarios.Scenario (see scenarios.load), got {type(sc).__name__}")
    if not (isinstance(rrd_every, int | float) and rrd_every > 0 and np.isfinite(rrd_every)):
        raise ScenarioError(f"rrd_every: expected a sample interval > 0 s, got {rrd_every!r}")
    if ssp and not write:
        raise ScenarioError("ssp: the SSP systems are written into out_dir: expected write=True, got write=False")
    if ssp and sc.connections:
        raise ScenarioError(f"ssp: writing the runs of a scenario with [[components]] as SSP systems is not supported "
                            f"yet (its external FMUs and {len(sc.connections)} connections would be left out); "
                            "run it without --ssp")
    if ssp and sc.damper.name != "ideal":
        raise ScenarioError(f"ssp: writing the runs of a scenario with [damper] kind = {sc.damper.name!r} as SSP "
                            "systems is not supported yet (the device FMU and its law would be left out); run it "
                            "without --ssp")
    if not environment_checked:
        check_environment(sc)
    if not sc.connections:
        return None
    building = build_building(sc)
    components.check_wiring(sc, building)
    return building


def _run_folder(sc, out_dir, *, overwrite: bool, used: bool):
    """The run's folder (lock, manifest) whenever anything is written into it, results or FMUs (``used``); with
    ``write=False`` and an FMU cache nothing is written into ``out_dir`` (a context yielding None)."""
    return RunFolder(out_dir, scenario=sc, overwrite=overwrite) if used else contextlib.nullcontext()


def run_scenario(sc: Scenario, out_dir, *, log: Callable[[str], None] | None = None, write: bool = True,
                 figures: bool = True, rrd: bool = True, rrd_every: float = 0.05, fmu_cache=None,
                 overwrite: bool = False, ssp: bool = False, environment_checked: bool = False) -> ScenarioResult:
    """Run the uncontrolled building and every controller of ``sc`` (the stages of the module docstring).

    Parameters
    ----------
    sc : Scenario
    out_dir : path-like
        Folder of the run (:mod:`scenarios.outputs`, :mod:`scenarios.result_files`; ``run.json`` written last).
    log : callable, optional
        Receives progress lines (default: silent).
    write, figures, rrd, ssp : bool
        Write the result files (the FMUs always are), the figures, the rerun recording, the SSP systems.
    rrd_every : float
        Sample interval of the rerun recording, s (the criteria always use every step).
    fmu_cache : path-like, optional
        A folder of plant FMUs to reuse (:mod:`scenarios.fmu_cache`); default: exported into ``out_dir/fmu``.
    overwrite : bool
        Remove the files of another run in ``out_dir`` (only those) first instead of refusing.
    environment_checked : bool
        The caller ran :func:`scenarios.environment.check_environment` on ``sc`` already (a sweep's case).

    Raises
    ------
    ScenarioError
        Bad arguments or environment, or ``out_dir`` holds another run (without ``overwrite``) or is locked.
    KeyboardInterrupt
        What the run has is written, marked incomplete (``run.json``: ``interrupted``; any other exception too).
    """
    log = log or (lambda _msg: None)
    if out_dir is None and (write or fmu_cache is None):
        raise ScenarioError(f"out_dir: expected a folder for the run's {'files' if write else 'FMUs'} (or "
                            f"write=False with an fmu_cache folder), got None")
    wired = _check_request(sc, write=write, rrd_every=rrd_every, ssp=ssp, environment_checked=environment_checked)
    clock, assembled = StageClock(), None
    result = ScenarioResult(scenario=sc, timings=clock.timings)  # filled stage by stage
    with _run_folder(sc, out_dir, overwrite=overwrite, used=write or fmu_cache is None) as folder:
        try:
            with clock("models and FMUs"):
                plant = export_fmus(FMURequest(assembled := assemble(sc, building=wired), folder=folder, cache=fmu_cache), log=log)
            with clock("load"):
                loaded = draw_scenario_load(plant, log=log)
            with clock("training and identification", when=bool(sc.model_needs)):
                trained = train_models(loaded, log=log)
            result = dataclasses.replace(result, warmup=assembled.warmup, models=trained.models)
            for request in run_requests(trained):
                with clock(f"run {request.label}"):
                    run = run_one(request)
                result = result.with_run(run)
                log(request.describe(run, clock.timings[f"run {request.label}"]))
            result = evaluate(Evaluation(result, assembled.building))
            if write:
                result = write_outputs(OutputRequest(result, folder, plant.fmus, loaded.load, figures, rrd, ssp, rrd_every),
                                       log=log)
        except BaseException as exc:
            if write and (result.responses or result.models):  # what the run has, marked incomplete
                write_incomplete(Evaluation(result, getattr(assembled, "building", None)), folder, exc, rrd_every)
            raise
        if folder is not None and result.errors:
            folder.fail("; ".join(f"run {label}: {err}" for label, err in result.errors.items()))
    return result
