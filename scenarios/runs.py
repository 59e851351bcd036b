"""Stage 5 of the run (:mod:`scenarios.run`): the uncontrolled run and one run per controller.

Every run is stepped by :class:`fmu.Master` (load -> plant -> sensors -> controller -> plant) on the same
load record, plays the warm-up first (the TMD runs with the passive TMD) and records the signals of
:mod:`scenarios.recording`; the controllers switch on at the end of the warm-up, so each run is stationary
when the evaluation starts. :func:`run_requests` lists the runs (``"uncontrolled"`` first, then the
controllers in the scenario's order, each with its own generator), :func:`run_one` runs one into a
:class:`RunResult`. A controller that cannot be built, or whose run fails, gives a :class:`RunResult` with
its ``error`` and what was recorded up to the failure; the other runs go on.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from . import components, recording
from .controller_export import controller_design
from .controllers import BuildContext, PassiveDamping
from .criteria import BenchmarkResponses
from .damper import IdealDamper
from .errors import ScenarioError
from .result import RunResult
from .run_master import add_sensors, connect_measurements, run_seeds, scenario_master
from .training_stage import Trained

__all__ = ["ControllerRun", "RunRequest", "RunResult", "record_controller", "record_responses", "run_all", "run_one",
           "run_requests"]


@dataclass(frozen=True, eq=False)
class RunRequest:
    """One run to do (:func:`run_one`): the training stage's output, the controller kind (None: the
    uncontrolled building) and the controller's seed."""

    trained: Trained
    kind: Any = None
    seed: np.random.SeedSequence | None = None

    @property
    def label(self) -> str:
        return "uncontrolled" if self.kind is None else self.kind.label

    def describe(self, run: RunResult, seconds: float) -> str:
        """The run log's line about the finished ``run`` (which took ``seconds`` of wall-clock time)."""
        if not run.built:
            return f"  {run.label}: FAILED to build: {run.error.removeprefix('could not build the controller: ')}"
        note = f" (FAILED: {run.error})" if run.error is not None else ""
        if isinstance(run.info.get("reference"), str):
            note += f" [reference: {run.info['reference']}]"
        if "fallback" in run.info:
            note += f" [quality gate: passive TMD deployed; {run.info['fallback']}]"
        for t, what, detail in run.info.get("adaptation", ()):
            if what != "launch":
                note += f"\n    adaptation at {t:g} s: {what}: {detail}"
        return f"  {run.label}: {self.trained.assembly.stop_time:g} s in {seconds:.1f} s{note}"


def run_requests(trained: Trained) -> tuple[RunRequest, ...]:
    """The runs of the scenario: the uncontrolled one, then one per controller with its own generator."""
    sc = trained.assembly.scenario
    seeds = run_seeds(sc.seed).controllers.spawn(len(sc.controllers))
    return (RunRequest(trained), *(RunRequest(trained, kind, s) for kind, s in zip(sc.controllers, seeds,
                                                                                    strict=True)))


def run_all(trained: Trained) -> dict[str, RunResult]:
    """Stage 5: every run of :func:`run_requests`, by label."""
    return {req.label: run_one(req) for req in run_requests(trained)}


def run_one(req: RunRequest) -> RunResult:
    """One run (see the module docstring)."""
    return _uncontrolled(req.trained) if req.kind is None else _controlled(req)


def record_responses(rec, k0: int, n: int, dt: float, *, with_tmd: bool, n_floors: int = 76, damper=None):
    """The floor responses of a run's record ``rec`` from sample ``k0`` (t = 0), at most ``n`` samples, and
    for a TMD run (``with_tmd``) its extras: ``damping`` (N s/m), ``a_tmd`` (m/s^2) and the damper device's
    series (``damper``: the scenario's :class:`scenarios.damper.DamperKind`, default the ideal dashpot).

    Returns
    -------
    responses : BenchmarkResponses
    extras : dict of str to ndarray
        Empty without the TMD.

    Raises
    ------
    ScenarioError
        The run recorded fewer than 2 samples after its warm-up.
    """
    k = min(n, rec.time.shape[0] - k0)
    if k < 2:
        raise ScenarioError("the run recorded fewer than 2 samples after its warm-up")
    s = slice(k0, k0 + k)
    dev = (damper or IdealDamper()).series(rec, s) if with_tmd else {}  # the damper's force, power, damping
    resp = BenchmarkResponses(displacement=rec["plant.x"][s], acceleration=rec["plant.a"][s],
                              stroke=rec["plant.stroke"][s] if with_tmd else None,
                              force=dev["force"] if with_tmd else None,
                              power=dev["power"] if with_tmd else None, dt=dt, n_floors=n_floors)
    extra = {"damping": dev["damping"], "a_tmd": rec["plant.a_tmd"][s], **dev["extra"]} if with_tmd else {}
    return resp, extra


def _component_series(sc, rec, a) -> dict[str, np.ndarray]:
    """The external components' recorded outputs (:meth:`scenarios.components.ScenarioMaster.recorded_outputs`)
    from t = 0, by signal."""
    prefixes = tuple(f"{c.name}." for c in sc.components)
    if not prefixes:
        return {}
    k = max(0, min(a.n_samples, rec.time.shape[0] - a.k0))
    return {name: np.asarray(rec[name])[a.k0:a.k0 + k] for name in rec.names if name.startswith(prefixes)}


def _uncontrolled(trained: Trained) -> RunResult:
    a = trained.assembly
    sc = a.scenario
    m = scenario_master(sc, trained.loaded.plant.fmus["bare"], trained.loaded.load)
    rec = m.run(stop_time=a.stop_time, record=list(recording.recording().uncontrolled), every=sc.dt)
    resp, _ = record_responses(rec, a.k0, a.n_samples, sc.dt, with_tmd=False, n_floors=sc.n_floors)
    return RunResult(label="uncontrolled", responses=resp, time=rec.time[a.k0:a.k0 + a.n_samples] - a.warmup,
                     components=_component_series(sc, rec, a))


@dataclass(frozen=True, eq=False)
class ControllerRun:
    """What :func:`record_controller` runs: the assembly's scenario and building, the FMUs, the load, the
    controller kind, its build context, the warm-up (s) and the sensors' seed."""

    scenario: Any
    building: Any
    fmus: dict
    load: Any
    kind: Any
    context: BuildContext
    warmup: float
    sensor_seed: Any


def record_controller(run: ControllerRun):
    """Build the controller of ``run`` and record its run (the TMD run's signals of
    :func:`scenarios.recording.recording`, a failure returned in the record). Returns ``(record, info,
    component)``: the master's recording, the build's info with the run's wiring, the controller component."""
    sc, b = run.scenario, run.building
    built = run.kind.build(run.context)
    m = scenario_master(sc, run.fmus["tmd"], run.load)
    comp = built.component
    comp.switch_on(run.warmup, b.plant.c_nominal)
    m.add(comp)
    for extra in built.components:  # e.g. the FMU of a controller of kind "fmu"
        m.add(extra)
    if built.uses_sensors:
        add_sensors(sc, m, run.sensor_seed, faults=True, t_faults=run.warmup)
        connect_measurements(sc, m, comp.name, built.ports)
        if hasattr(comp, "guard"):  # a damping controller: a failed sensor makes it passive (scenarios.faults)
            comp.guard(max(1, int(round(sc.sensors.flat_seconds / sc.dt))))
    sc.damper.connect(m, comp.name, run.fmus, b)  # ctrl.c_cmd -> plant.c_cmd (or the MR damper's law)
    for src, dst in built.connections:  # after the damper's: a connection may read its force (mr.F)
        m.connect(src, dst)
    rec = m.run(stop_time=run.warmup + sc.duration, record=list(recording.recording(sc.damper.record).tmd),
                every=sc.dt, on_error="return")
    info = {**built.info, **m.wiring_info()} if isinstance(m, components.ScenarioMaster) else built.info
    design = controller_design(comp, provenance={"kind": run.kind.name, "label": run.kind.label,
                                                 **{k: built.info[k] for k in ("order", "rho") if k in built.info}})
    if design is not None:  # an exportable law (masmpc export-controller, the SSP's closed loop)
        info = {**info, "design": design.to_dict()}
    if sc.faults or getattr(comp, "faults", None):  # what was injected, and what the controller's guard detected
        # and did (t after the warm-up; also a non-finite command of the law without any injected fault)
        info = {**info, "faults": {"injected": [f.describe() for f in sc.faults],
                                   "detected": [[round(f[0] - run.warmup, 9), *f[1:]]
                                                for f in getattr(comp, "faults", [])]}}
    events = getattr(comp, "events", None)  # a controller's run-time events (adaptive_lq: launches, swaps, ...)
    if events is not None:
        info = {**info, "adaptation": [list(e) for e in events]}
    return rec, info, comp


def _controlled(req: RunRequest) -> RunResult:
    t, a = req.trained, req.trained.assembly
    sc, b, label = a.scenario, a.building, req.kind.label
    sample = None if t.load_sample is None else t.load_sample.values
    ctx = BuildContext(plant=b.plant, sensors=sc.sensor_names, noise_std=sc.reading_noise, dt=sc.dt,
                       models=t.models, load_sample=sample, ground_motion=sc.load.seismic,
                       floor_masses=b.geometry.floor_masses, rng=np.random.default_rng(req.seed),
                       building_kind=sc.building, building=b, evaluation_load=t.loaded.load, warmup=a.warmup,
                       duration=sc.duration, measured_force=sc.damper.measured_force)
    run = ControllerRun(scenario=sc, building=b, fmus=t.loaded.plant.fmus, load=t.loaded.load, kind=req.kind,
                        context=ctx, warmup=a.warmup, sensor_seed=run_seeds(sc.seed).sensors)
    try:
        rec, info, comp = record_controller(run)
    except Exception as exc:  # noqa: BLE001 -- a controller that cannot be built fails its run, not the job
        why = str(exc) if isinstance(exc, ScenarioError) else f"{type(exc).__name__}: {exc}"
        return RunResult(label=label, error=f"could not build the controller: {why}", built=False)
    error = None if getattr(rec, "error", None) is None else str(rec.error)
    try:
        resp, extra = record_responses(rec, a.k0, a.n_samples, sc.dt, with_tmd=True, n_floors=sc.n_floors,
                                       damper=sc.damper)
    except ScenarioError as exc:
        return RunResult(label=label, info=info, error=f"{error or ''} {exc}".strip())
    # for --ssp: a constant command (the passive TMD at its tuned damping, warm-up included), else the record
    constant = isinstance(comp, PassiveDamping) and comp.c == b.plant.c_nominal
    return RunResult(label=label, responses=resp, time=rec.time[a.k0:a.k0 + resp.displacement.shape[0]] - a.warmup,
                     damping=extra.pop("damping"), a_tmd=extra.pop("a_tmd"),
                     command=comp.c if constant else rec["plant.damping"], device=extra,
                     components=_component_series(sc, rec, a), info=info, error=error)
