"""The commissioning run of a semi-active device: the damping range it realises, measured before the training.

An ideal dashpot applies any damping inside the TMD's ``[c_min, c_max]``. A device that does not apply the
damping commanded (an MR damper behind the clipped-optimal law, :class:`scenarios.damper.MRDamperKind`) realises
a narrower range, and which range depends on the law's switching in the closed loop as much as on the device's
steady loops (``docs/decisions.md``, "The MR damper's range from a commissioning run"). The identified
controllers predict through the range they are given (their gate clips to it), so it must be the realised one.

:func:`commission` measures it as a commissioning engineer would. After the warm-up, on a load draw of its own (the
training's wind), it runs ``training.commissioning`` seconds of random holds (``training.probe_hold``) at the two
bounds through the device. The realised range is the equivalent damping ``sum(F sv) / sum(sv^2)`` (N s/m) over the
steps commanded at each bound, from the device's measured force ``F`` (its load cell) and the stroke velocity
``sv``. The stroke velocity is the plant's, as the commissioning's own instrumentation gives it, not the scenario's
sensors' reading: a reading's white noise would only add its variance to the mean of ``sv^2``. The range then
replaces the TMD's bounds for the training's dither, the identified designs, their gate and their command
(:class:`DampingBounds`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from . import components
from .controllers import RandomDampingProbe
from .errors import ScenarioError
from .run_master import draw_load, scenario_master

__all__ = ["DampingBounds", "ProbeRun", "commission", "probe_run"]


@dataclass(frozen=True)
class DampingBounds:
    """The damping the identified controllers work with, N s/m.

    Attributes
    ----------
    c_nominal : float
        The tuned damping (the passive TMD's).
    c_min, c_max : float
        The range: the TMD's bounds, or the device's realised range (:func:`commission`).
    measured : bool
        Whether the range was measured by a commissioning run.
    """

    c_nominal: float
    c_min: float
    c_max: float
    measured: bool = False


@dataclass(frozen=True, eq=False)
class ProbeRun:
    """A master set up for a run of the plant under a random damping probe (:func:`probe_run`).

    Attributes
    ----------
    master : fmu.Master or scenarios.components.ScenarioMaster
        The plant, the run's load and the probe ``probe`` driving the damper (``probe.c_cmd``).
    load : scenarios.loads.Load
        The load drawn for the run (its warm-up and ``seconds``).
    quiet : dict
        The keywords of ``master.run`` that leave the external components' outputs unrecorded.
    """

    master: object
    load: object
    quiet: dict


def probe_run(sc, assembly, fmus, *, load_kind, seconds: float, load_seed, probe_seed, c_min: float, c_max: float,
              bounds_only: bool = False) -> ProbeRun:
    """The master of a run under a random damping probe after the warm-up (the commissioning run's and the
    training run's): its own draw of ``load_kind``, the probe's holds of ``training.probe_hold`` in
    ``[c_min, c_max]`` (only the two bounds with ``bounds_only``) from the switch-on at the end of the warm-up, the
    tuned damping before it, connected to the plant through the scenario's damper.

    Parameters
    ----------
    sc : scenarios.Scenario
    assembly : scenarios.assembly.Assembly
    fmus : dict
        The plant (and device) FMUs.
    load_kind : scenarios.loads.LoadKind
    seconds : float
        Length of the run after the warm-up, s.
    load_seed, probe_seed : numpy.random.SeedSequence
        The load draw's and the probe's streams.
    c_min, c_max : float
        The probe's range, N s/m.
    bounds_only : bool, optional

    Returns
    -------
    ProbeRun
    """
    b = assembly.building
    load = draw_load(sc, b, assembly.warmup + seconds, load_seed, kind=load_kind)
    m = scenario_master(sc, fmus["tmd"], load)
    probe = RandomDampingProbe("probe", c_min=c_min, c_max=c_max, hold=sc.training.probe_hold,
                               seed=np.random.default_rng(probe_seed), bounds_only=bounds_only)
    probe.switch_on(assembly.warmup, b.plant.c_nominal)
    m.add(probe)
    sc.damper.connect(m, "probe", fmus, b)  # probe.c_cmd -> plant.c_cmd (or the MR damper's law)
    quiet = {"record_outputs": False} if isinstance(m, components.ScenarioMaster) else {}  # no component outputs
    return ProbeRun(master=m, load=load, quiet=quiet)


def commission(sc, assembly, fmus, *, load_kind, seconds: float, seed: np.random.SeedSequence,
               log: Callable[[str], None] = lambda _msg: None) -> DampingBounds:
    """The device's realised damping range, from a commissioning run at its bounds (module docstring).

    Parameters
    ----------
    sc : scenarios.Scenario
    assembly : scenarios.assembly.Assembly
        The run's building, warm-up and plant.
    fmus : dict
        The plant (and device) FMUs.
    load_kind : scenarios.loads.LoadKind
        The commissioning run's load kind (the training's).
    seconds : float
        Length of the commissioning after the warm-up, s.
    seed : numpy.random.SeedSequence
        Spawned into the run's load draw and its probe.
    log : callable, optional

    Returns
    -------
    DampingBounds
        ``measured`` True, ``c_min < c_max`` inside the TMD's bounds.

    Raises
    ------
    ScenarioError
        The device has no measured force, or the run did not command both bounds while the stroke moved.
    """
    plant = assembly.building.plant
    force = sc.damper.measured_force
    if force is None:
        raise ScenarioError(f"training.commissioning: the damper kind {sc.damper.name!r} has no measured force to "
                            f"commission (it applies the damping commanded)")
    load_seed, probe_seed = seed.spawn(2)
    lo, hi = float(plant.c_min), float(plant.c_max)
    run = probe_run(sc, assembly, fmus, load_kind=load_kind, seconds=seconds, load_seed=load_seed,
                    probe_seed=probe_seed, c_min=lo, c_max=hi, bounds_only=True)
    rec = run.master.run(stop_time=assembly.warmup + seconds, record=["probe.c_cmd", force, "plant.stroke_velocity"],
                         every=sc.dt, **run.quiet)
    k0 = assembly.k0
    c = np.asarray(rec["probe.c_cmd"])[k0:].reshape(-1)
    F = np.asarray(rec[force])[k0:].reshape(-1)
    sv = np.asarray(rec["plant.stroke_velocity"])[k0:].reshape(-1)
    realised = []
    for level in (lo, hi):
        at = c == level
        ss = float(sv[at] @ sv[at])
        if not at.any() or not ss > 0.0:
            raise ScenarioError(f"training.commissioning: {seconds:g} s did not command the damping bound "
                                f"{level:g} N s/m while the stroke moved; expected a longer commissioning")
        realised.append(float(F[at] @ sv[at]) / ss)
    c_lo, c_hi = max(lo, min(realised)), min(hi, max(realised))
    if not c_lo < c_hi:
        raise ScenarioError(f"training.commissioning: the device realised the same damping {c_lo:g} N s/m at both "
                            f"bounds; it cannot be controlled")
    log(f"  commissioning: {seconds:g} s of random holds at the damping bounds: the device realised "
        f"[{c_lo / 1e3:.1f}, {c_hi / 1e3:.1f}] kN s/m ({c_lo / plant.c_nominal:.2f}, {c_hi / plant.c_nominal:.2f} x "
        f"tuned) for the commanded [{lo / 1e3:.1f}, {hi / 1e3:.1f}]: the identified controllers' range")
    return DampingBounds(c_nominal=float(plant.c_nominal), c_min=c_lo, c_max=c_hi, measured=True)
