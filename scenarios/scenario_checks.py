"""The checks of a scenario's own values (what ``Scenario.__post_init__`` runs after the types): the name,
the seed, the run's times and their steps, the controllers' labels and intervals, the training run the
controllers' model needs ask for (:mod:`scenarios.model_needs`), the damper, the load kind's time grid, the
components' specs and the controller kinds' own checks. Pure: the table and its values only
(:func:`scenarios.environment.check_environment` checks the machine)."""

from __future__ import annotations

import math
import re
import unicodedata

from masmpc import IdentifiedSDE

from .component_specs import check_component_specs, check_controller_kinds
from .damper import check_damper
from .environment import planned_runs
from .errors import ScenarioError
from .physical_ranges import check_physical_ranges
from .predictor_model import PredictorModel
from .scenario_keys import FIELD_KEYS

__all__ = ["MAX_DESCRIPTION", "MAX_STEPS", "NAME", "check_description", "check_steps", "check_values", "multiple"]

#: The default bound on the master steps of one run, warm-up included (``simulation.max_steps``): nine times
#: the longest shipped scenario's (the 3-hour storm: 1.11 million); docs/decisions.md argues it.
MAX_STEPS = 10_000_000


def multiple(where: str, value: float, dt: float, what: str) -> None:
    """``value`` (s) is a whole number >= 1 of steps ``dt`` (s), or a ScenarioError naming ``where`` and ``what``."""
    k = value / dt
    if not math.isfinite(k) or abs(k - round(k)) > 1e-9 * max(1.0, k) or round(k) < 1:
        raise ScenarioError(f"{where}: expected a multiple of {what} = {dt:g} s, got {value:g}")


#: A scenario's name (it names the output files).
NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}")


#: The longest description accepted, characters (it heads criteria.txt and the listing of masmpc scenarios).
MAX_DESCRIPTION = 1000


def check_description(text) -> None:
    """``description`` is one line of printable text of at most :data:`MAX_DESCRIPTION` characters, or a
    ScenarioError naming the first character that is not (a control, format or line-separator character: an
    escape sequence or a bidirectional override would reach the terminal and criteria.txt raw)."""
    if not isinstance(text, str):
        raise ScenarioError(f"description: expected a string, got {text!r}")
    if len(text) > MAX_DESCRIPTION:
        raise ScenarioError(f"description: expected at most {MAX_DESCRIPTION} characters (one line), got "
                            f"{len(text):,}")
    for i, ch in enumerate(text):
        if unicodedata.category(ch) in ("Cc", "Cf", "Zl", "Zp"):
            raise ScenarioError(f"description: expected one line of printable text (it is written to criteria.txt "
                                f"and listed by masmpc scenarios), got the control character U+{ord(ch):04X} at "
                                f"position {i + 1}")


def check_values(sc) -> None:
    """The scenario's own values and their consistency (pure: no file, FMU or host is asked).

    Raises
    ------
    ScenarioError
        Naming the key, the expected and the received value.
    """
    if not isinstance(sc.name, str) or not NAME.fullmatch(sc.name):
        raise ScenarioError(f"name: expected letters, digits, '.', '_' or '-' (it names the output files), starting "
                            f"with a letter or digit, at most 100 characters, got {sc.name!r}")
    check_description(sc.description)
    if isinstance(sc.seed, bool) or not isinstance(sc.seed, int) or sc.seed < 0:
        raise ScenarioError(f"seed: expected an integer >= 0, got {sc.seed!r}")
    check_physical_ranges(sc)  # a wind speed, PGA or mass that can only be a typo (1e300 m/s)
    sc.tmd.check(sc.building)  # the floor range, a TMD mass
    for name, unit in (("duration", "s"), ("dt", "s"), ("skip", "s")):
        v = getattr(sc, name)
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v < 0 or (
                name != "skip" and v == 0):
            raise ScenarioError(f"{FIELD_KEYS[name]}: expected a finite number {'>= 0' if name == 'skip' else '> 0'} "
                                f"{unit}, got {v!r}")
    if sc.warmup is not None and not (math.isfinite(sc.warmup) and sc.warmup >= 0):
        raise ScenarioError(f"simulation.warmup: expected 'auto' or a finite number >= 0 s, got {sc.warmup!r}")
    if sc.skip >= sc.duration:
        raise ScenarioError(f"simulation.skip: expected less than simulation.duration = {sc.duration:g} s, got "
                            f"{sc.skip:g}")
    if sc.dt > sc.duration / 10:
        raise ScenarioError(f"simulation.dt: expected at most a tenth of simulation.duration = {sc.duration:g} s, "
                            f"got {sc.dt:g}")
    multiple("simulation.duration", sc.duration, sc.dt, "simulation.dt")
    check_steps(sc)
    if sc.warmup:
        multiple("simulation.warmup", sc.warmup, sc.dt, "simulation.dt")
    elif sc.warmup is None and not sc.load.seismic and abs(1 / sc.dt - round(1 / sc.dt)) > 1e-9 / sc.dt:
        # the automatic warm-up is a whole number of seconds (scenarios.run.warmup_time)
        raise ScenarioError(f"simulation.dt: expected a step that divides 1 s with simulation.warmup = 'auto' (a "
                            f"whole number of seconds), got {sc.dt:g}; give the warm-up in seconds")
    labels = [c.label for c in sc.controllers]
    bad = [lab for lab in labels if not (isinstance(lab, str) and lab.isidentifier())]
    if bad:  # labels name files (figures, SSP systems): also for a scenario built in Python
        raise ScenarioError(f"controllers: expected labels of letters, digits and _, got {bad[0]!r}")
    dup = {x for x in labels if labels.count(x) > 1}
    if dup:
        raise ScenarioError(f"controllers: labels must be distinct, got {sorted(dup)} twice (set 'label')")
    if "uncontrolled" in labels:
        raise ScenarioError("controllers: 'uncontrolled' is reserved for the building without its TMD")
    check_damper(sc)  # [damper]: its step against dt, the controllers and connections it supports
    t = sc.training
    for c in sc.controllers:
        if c.control_dt is not None:
            multiple(f"controllers.{c.label}.{c.control_dt_key}", c.control_dt, sc.dt, "simulation.dt")
    needs = sc.model_needs
    if needs:  # the training run is stepped by the master like the others
        multiple("training.duration", t.duration, sc.dt, "simulation.dt")
    if PredictorModel in needs:
        multiple("training.sample_dt", t.sample_dt, sc.dt, "simulation.dt")
        multiple("training.probe_hold", t.probe_hold, sc.dt, "simulation.dt")
        # the quality gate fits every order on each half of the record: a half's fitted part needs the lags of
        # max_order plus 2.2 rows per regressor (max_order lags of 4 outputs and 1 input) plus the lag history
        n_half = 0.5 * t.duration * (1 - t.validation) / t.sample_dt
        need = t.max_order + 2.2 * 5 * t.max_order + 10
        if n_half < need:
            least = 2 * need * t.sample_dt / (1 - t.validation)
            raise ScenarioError(f"training.duration: expected at least {least:g} s (each half of the record fits "
                                f"{t.max_order} lags of 4 outputs and 1 input on its held-in part), got "
                                f"{t.duration:g} s")
    if IdentifiedSDE in needs:
        if t.window < 2 * sc.dt:
            raise ScenarioError(f"training.window: expected at least 2 steps of simulation.dt = {sc.dt:g} s, got "
                                f"{t.window:g} s")
        multiple("training.window", t.window, sc.dt, "simulation.dt")
        if t.probe_hold < sc.dt:
            raise ScenarioError(f"training.probe_hold: expected at least one step of simulation.dt = {sc.dt:g} s, "
                                f"got {t.probe_hold:g} s")
        if t.skip + 2 * t.window > t.duration:
            raise ScenarioError(f"training.duration: expected room for at least 2 windows of {t.window:g} s after "
                                f"{t.skip:g} s, got {t.duration:g} s")
    # the load kind's own time-grid checks (e.g. a cutoff above the Nyquist frequency of dt), without drawing it
    sc.load.check_grid(dt=sc.dt, duration=sc.duration)
    sc.load.check_building(n_floors=sc.building.n_floors)  # e.g. a recorded-forces file's column count
    check_component_specs(sc)  # [[components]]: names, an FMU or a factory (their FMUs: check_environment)
    check_controller_kinds(sc, reading_files=False)  # the kinds' own checks (an FMU controller's: check_environment)


def check_steps(sc) -> None:
    """The master steps of each run (:func:`scenarios.environment.planned_runs`: the evaluated runs, the training
    run and the commissioning run, each with its warm-up; an automatic warm-up counted as 300 s) are at most
    ``simulation.max_steps``, or a ScenarioError naming the key, the count and the limit. Pure, before the memory
    estimate (which depends on the host): a machine with the memory for a run of a billion steps would still take
    days on it."""
    limit = sc.max_steps
    if isinstance(limit, bool) or not isinstance(limit, int) or limit < 1:
        raise ScenarioError(f"simulation.max_steps: expected an integer >= 1, got {limit!r}")
    for run in planned_runs(sc).values():
        if run.steps > limit:
            raise ScenarioError(f"{run.key}: the run would take {run.steps:,.0f} master steps ((warm-up "
                                f"{run.warmup:g} s + {run.seconds:g} s) / simulation.dt = {sc.dt:g} s); expected at "
                                f"most simulation.max_steps = {limit:,} (raise simulation.max_steps if you mean a run "
                                f"this long)")
