"""Scenario files: a TOML description of a run of the benchmark building, loaded into a frozen, validated
:class:`Scenario`.

A scenario names the building and its TMD, the load (any registered kind of :mod:`scenarios.loads`), the
time step and run length, the sensors, the controllers to compare (any registered kind of
:mod:`scenarios.controllers`; each run against the uncontrolled building on the same load) and the training
run that identifies the models the controllers need. Shipped scenarios live in ``scenarios/data``
(``masmpc run NAME``); any other file is loaded by path. Every value is in SI units. Unknown keys are errors
(a typo must not be ignored silently), and each error names the key, the expected and the received value.

Example (the shipped ``benchmark76-acrosswind``, shortened)::

    name = "benchmark76-acrosswind"
    seed = 2026
    [building]
    kind = "benchmark76"        # default; or "floor_table", "matrices" (scenarios.buildings)
    source = "rebuilt"          # or "published"
    [tmd]
    mass = 500e3                # kg (or mass_ratio), on floor `floor` (default: the top floor)
    [load]
    kind = "across_wind"        # along_wind, across_wind, white_noise, kanai_tajimi, clough_penzien, ...
    mean_speed = 24.0           # m/s at 10 m; the other keys are the kind's own
    [simulation]
    dt = 0.01                   # s
    duration = 180.0            # s of each evaluated run, after the warm-up
    warmup = "auto"             # s of the same load played before t = 0 (stationary start)
    [[controllers]]
    kind = "passive"
    [[controllers]]
    kind = "lq"

Stationary runs: every run plays ``warmup`` seconds of its load before t = 0, the uncontrolled building on
its own and every TMD run with the passive TMD, so that the criteria, taken from t = 0 (``skip`` = 0 by
default), are not biased by a start from rest. ``"auto"`` is three decay times ``3 / (zeta_1 omega_1)`` of
the bare building's first mode (300 s for the benchmark), and 0 for ground motions (an earthquake starts
from rest).

The building is any kind of :mod:`scenarios.buildings` (the benchmark, a floor table, a matrices file) and
the TMD its own ``[tmd]`` table (:mod:`scenarios.buildings.tmd`); until version 0.2 the TMD's keys were
``building.tmd_mass`` / ``tmd_rule`` / ``tmd_floor``, which are now errors naming the new key.

External FMUs take part in every run through ``[[components]]`` and ``[[connections]]``, and a controller
may be an FMU (``kind = "fmu"``): :mod:`scenarios.components` and :mod:`scenarios.controllers.fmu_kind`.

Until version 0.1 the load was a ``[wind]`` table with ``duration`` and ``skip``; it is now ``[load] kind =
"along_wind"`` with the run keys in ``[simulation]`` (a ``[wind]`` table is an error that says so).
"""

from __future__ import annotations

import copy
import difflib
import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from . import recording
from ._checks import did_you_mean
from .buildings import Benchmark76, BuildingKind, TMDSpec, parse_building, parse_tmd
from .buildings.tmd import LEGACY_KEYS, legacy_key_error
from .component_specs import (
    ComponentSpec,
    ConnectionSpec,
    parse_components,
    parse_connections,
)
from .controllers.registry import CONTROLLER_KINDS, ControllerKind, parse_controller
from .damper import DamperKind, IdealDamper, parse_damper
from .environment import check_environment, memory_use
from .errors import ScenarioError
from .faults import FaultKind, check_faults, parse_faults
from .loads import LoadKind, parse_load
from .model_needs import need_names, needs_of
from .registry import key as spec_key
from .registry import number, parse_spec
from .scenario_checks import MAX_STEPS, check_values
from .scenario_keys import FIELD_KEYS, legacy_changes, set_key
from .sensors import (
    SensorSpec,
    check_sensors,
    legacy_signals,
    parse_sensors,
    signal_weights,
    stroke_weights,
)
from .training_spec import TrainingSpec, check_training_load

__all__ = ["Scenario", "SensorSpec", "SimulationSpec", "TrainingSpec", "check_environment", "load", "parse",
           "parse_table", "read", "shipped", "sensor_names", "table_with_keys"]


def sensor_names(floor) -> tuple[str, str, str, str]:
    """The four measured signals of a scenario without ``sensors.signals`` (TMD on ``floor``): its floor's
    displacement and velocity, the TMD's (:func:`scenarios.sensors.legacy_signals`)."""
    return legacy_signals(str(floor))


def _where(section: str, key: str) -> str:
    return f"{section}.{key}" if section else key


def _number(section, key, value, *, unit="", positive=True, minimum=None, integer=False):
    where = _where(section, key)
    ok_type = isinstance(value, int) if integer else isinstance(value, int | float)
    if isinstance(value, bool) or not ok_type:
        kind = "an integer" if integer else "a number"
        raise ScenarioError(f"{where}: expected {kind}{' in ' + unit if unit else ''}, got {value!r}")
    v = int(value) if integer else float(value)
    if not math.isfinite(v) or (positive and v <= 0) or (minimum is not None and v < minimum):
        bound = "> 0" if positive else (f">= {minimum:g}" if minimum is not None else "finite")
        raise ScenarioError(f"{where}: expected a finite number {bound}{' ' + unit if unit else ''}, got {value!r}")
    return v


def _check_keys(section: str, table: dict, allowed) -> None:
    if not isinstance(table, dict):
        raise ScenarioError(f"{section or 'scenario'}: expected a table, got {type(table).__name__}")
    for key in table:
        if key not in allowed:
            raise ScenarioError(f"{_where(section, key)}: unknown key{did_you_mean(key, allowed)}; expected one of "
                                f"{', '.join(allowed)}")


def _warmup(where: str, value, meta=None, context=None) -> float | None:
    if value == "auto":
        return None
    try:
        return number(where, value, {"unit": "s", "minimum": 0.0})
    except ScenarioError:
        raise ScenarioError(f"{where}: expected 'auto' or a number of seconds >= 0, got {value!r}") from None


def _fmi_version(where: str, value, meta=None, context=None) -> str:
    if value not in ("2.0", "3.0"):
        raise ScenarioError(f"{where}: expected '2.0' or '3.0', got {value!r}")
    return value


@dataclass(frozen=True)
class SimulationSpec:
    """The ``[simulation]`` keys (their defaults are those of :class:`Scenario`'s fields of the same names).

    Attributes
    ----------
    dt : float
        The master's and the FMUs' step, s.
    duration : float
        Length of each evaluated run after its warm-up, s.
    skip : float
        Start of the evaluated run left out of the criteria, s.
    warmup : float or None
        Warm-up before each run, s (None: ``'auto'``).
    fmi_version : {"2.0", "3.0"}
        FMI version of the exported plant FMUs.
    max_steps : int
        The most master steps a run (warm-up included) or the training run may take
        (:func:`scenarios.scenario_checks.check_steps`); raise it for a longer run.
    """

    dt: float = spec_key(0.01, unit="s", positive=True, doc="the master's and the FMUs' step")
    duration: float = spec_key(300.0, unit="s", positive=True, doc="each evaluated run, after its warm-up")
    skip: float = spec_key(0.0, unit="s", minimum=0.0, doc="start left out of the criteria")
    warmup: float | None = spec_key(None, unit="s", parse=_warmup, doc="'auto' (None) or seconds before each run")
    fmi_version: str = spec_key("2.0", parse=_fmi_version, doc="'2.0' or '3.0'")
    max_steps: int = spec_key(MAX_STEPS, minimum=1, doc="the most master steps of a run, warm-up included")


@dataclass(frozen=True)
class Scenario:
    """A validated scenario of the benchmark building (SI units; see the module docstring).

    Construction validates the table and the scenario's own values only (no FMU is opened, the host is not
    asked); :func:`scenarios.environment.check_environment` checks its files, FMUs and memory (called by
    :func:`load`, ``masmpc run``, :func:`scenarios.run_scenario` and the sweeps).

    Attributes
    ----------
    name, description : str
    load : scenarios.loads.LoadKind
        The load kind with its parameters.
    controllers : tuple of ControllerKind
    seed : int
        Fixes every random draw (loads, probe, sensors, identification, controllers).
    building : scenarios.buildings.BuildingKind
        The building (``[building]``; the benchmark by default). ``source`` is its benchmark matrices.
    tmd : scenarios.buildings.TMDSpec
        The TMD (``[tmd]``); ``tmd_floor`` (the top floor by default; the sensors follow it), ``tmd_mass``
        (kg) and ``tmd_rule`` read it.
    duration : float
        Length of each evaluated run, s (after the warm-up).
    skip : float
        Start of each run left out of the criteria, s (0: the runs start stationary).
    warmup : float or None
        Load played before t = 0, s; None: automatic (see the module docstring).
    dt : float
        Master and FMU step, s.
    fmi_version : {"2.0", "3.0"}
    max_steps : int
        The most master steps of a run, warm-up included (``simulation.max_steps``).
    sensors : SensorSpec
    training : TrainingSpec
    components : tuple of scenarios.components.ComponentSpec
        External FMUs taking part in every run (``[[components]]``, :mod:`scenarios.components`).
    connections : tuple of scenarios.components.ConnectionSpec
        Their wiring (``[[connections]]``); a connection into a driven input replaces its driver.
    damper : scenarios.damper.DamperKind
        The device between the TMD and its floor (``[damper]``, :mod:`scenarios.damper`; the ideal dashpot by
        default, or an MR damper).
    faults : tuple of scenarios.faults.FaultKind
        Sensor faults injected into the controlled runs (``[[faults]]``, :mod:`scenarios.faults`).
    path : Path or None
        The file it was read from.
    table : dict or None
        The scenario as a TOML table (what :meth:`with_keys` edits), kept in step by :meth:`replace` for
        the fields that have a key.
    """

    name: str
    load: LoadKind
    controllers: tuple[ControllerKind, ...]
    description: str = ""
    seed: int = 0
    building: BuildingKind = field(default_factory=Benchmark76)
    tmd: TMDSpec = field(default_factory=TMDSpec)
    duration: float = 300.0
    skip: float = 0.0
    warmup: float | None = None
    dt: float = 0.01
    fmi_version: str = "2.0"
    max_steps: int = MAX_STEPS
    sensors: SensorSpec = field(default_factory=SensorSpec)
    training: TrainingSpec = field(default_factory=TrainingSpec)
    components: tuple[ComponentSpec, ...] = ()
    connections: tuple[ConnectionSpec, ...] = ()
    damper: DamperKind = field(default_factory=IdealDamper)
    faults: tuple[FaultKind, ...] = ()
    path: Path | None = None
    table: dict | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        _check_types(self)
        self._check_sensors()
        check_training_load(self)
        check_values(self)  # scenarios.scenario_checks
        check_faults(self)

    def _check_sensors(self) -> None:
        """``[sensors]`` against the building's outputs and the step (:func:`scenarios.sensors.check_sensors`)."""
        fl = [str(f) for f in self.building.floor_names]
        outputs = [f"{q}_{f}" for q in "xva" for f in fl] + ["x_tmd", "v_tmd", "a_tmd", "stroke", "stroke_velocity"]
        check_sensors(self.sensors, names=self.sensor_names, outputs=outputs, dt=self.dt,
                      feedthrough=("a_tmd", f"a_{self.tmd_floor_name}"))
        n = len(self.sensor_names)
        if self.sensors.noise_std and len(self.sensors.noise_std) != n:
            raise ScenarioError(f"sensors.noise_std: expected {n} values (one per signal), got "
                                f"{len(self.sensors.noise_std)}")

    @property
    def memory_estimate(self) -> int:
        """Bytes the run keeps in memory (``run_scenario``): the recording of every run, the training run
        included, and the load records, float64 (what :func:`scenarios.environment.check_environment`
        checks against the available memory).

        Rows: ``(warmup + duration) / dt + 1`` per evaluated run (an automatic warm-up counted as 300 s, the
        bound of the benchmark's 299 s); columns: the signals each run records (:mod:`scenarios.recording`:
        on n floors 2 n for the uncontrolled run, 152 for the benchmark; 2 n + 5 for each TMD run plus a damper
        device's extras and the external FMU components' Real outputs; 5 for the training run), each plus its
        time column, and n floor forces (or 1 ground acceleration) per load sample
        (:func:`scenarios.environment.memory_use`).
        """
        return int(min(memory_use(self).nbytes, 2.0**62))

    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(c.label for c in self.controllers)

    def input_files(self) -> tuple[Path, ...]:
        """The files the scenario reads besides its own, each once: the building's file, the load's record, the
        external components' FMUs and the FMU controllers' FMUs, in that order (relative names resolved against
        the scenario file's folder). The run's manifest (``run.json``) records each with its SHA-256."""
        base = Path(self.path).parent if self.path is not None else Path.cwd()
        found: list[Path] = []
        for obj, attr in ((self.building, "file"), (self.load, "file"), *((c, "fmu") for c in self.components),
                          *((c, "fmu") for c in self.controllers)):
            value = getattr(obj, attr, None)
            if value is None or value == "" or callable(value):
                continue
            path = Path(value)
            path = path if path.is_absolute() else base / path
            if path not in found:
                found.append(path)
        return tuple(found)

    @property
    def source(self) -> str | None:
        """The benchmark's matrices (``building.source``), None for another building kind."""
        return getattr(self.building, "source", None)

    @property
    def tmd_floor(self) -> int:
        """Floor the TMD acts on (``tmd.floor``, default the top floor)."""
        return self.tmd.floor_of(self.building)

    @property
    def tmd_rule(self) -> str:
        return self.tmd.rule

    @property
    def tmd_mass(self) -> float:
        """TMD mass, kg (``tmd.mass``, from ``tmd.mass_ratio``, or the building kind's default)."""
        return self.tmd.mass_on(self.building)

    @property
    def n_floors(self) -> int:
        return self.building.n_floors

    @property
    def sensor_names(self) -> tuple[str, ...]:
        """The measured plant outputs, in the sensors' order (``sensors.signals``, or the TMD floor's ``x``, ``v``
        and the TMD's)."""
        return self.sensors.names(self.tmd_floor_name)

    @property
    def tmd_floor_name(self) -> str:
        """The name on the plant of the floor the TMD acts on (``"76"``)."""
        return str(self.building.floor_names[self.tmd_floor - 1])

    @property
    def reading_noise(self) -> tuple[float, ...]:
        """The white noise of each sensor reading per exchange instant, signal units (``noise_std`` plus the models'
        noise densities over the master's band, :meth:`scenarios.sensors.SensorSpec.white_std`): what a Kalman
        filter on the readings takes as their noise."""
        return tuple(float(v) for v in self.sensors.white_std(self.sensor_names, self.dt))

    @property
    def signal_weights(self):
        """How the output-only controllers read the sensors (:func:`scenarios.sensors.signal_weights`; a
        ScenarioError when the sensors do not give the stroke velocity or a cost)."""
        return signal_weights(self.sensor_names, self.tmd_floor_name)

    @property
    def stroke_weights(self):
        """``w`` with ``w' y`` the stroke (m) from the sensors, or None (:func:`scenarios.sensors.stroke_weights`)."""
        return stroke_weights(self.sensor_names, self.tmd_floor_name)

    @property
    def model_needs(self) -> tuple[type, ...]:
        """The model types the listed controllers need, each once (:mod:`scenarios.model_needs`)."""
        return needs_of(self.controllers)

    @property
    def needs(self) -> tuple[str, ...]:
        """The names of :attr:`model_needs` (``"sde"``, ``"predictor"``, ``"load_sample"``)."""
        return need_names(self.model_needs)

    def replace(self, **changes) -> Scenario:
        """A copy with some fields changed (e.g. a shorter ``duration`` for a quick look), re-validated."""
        from dataclasses import replace

        table = self.table
        if table is not None:
            table = copy.deepcopy(table)
            for name, value in changes.items():
                where = FIELD_KEYS.get(name)
                if where is None:
                    table = None  # a changed object (load, controllers, ...) has no single key
                    break
                set_key(table, where, value)
                if name == "tmd_mass":
                    table.get("tmd", {}).pop("mass_ratio", None)
        changes = legacy_changes(self, changes)
        return replace(self, **changes, table=table)  # re-validated by __post_init__

    def with_keys(self, changes: dict[str, Any]) -> Scenario:
        """A copy with scenario keys changed, in dotted form, re-parsed and validated like a file.

        Keys are ``section.key`` (``load.mean_speed``, ``tmd.mass``, ``simulation.duration``,
        ``training.duration``), top-level keys (``seed``) or ``controllers.<label>.<key>`` (e.g.
        ``controllers.smpc.horizon``; the label is the controller's ``label``, by default its kind) or
        ``components.<name>.<key>`` (e.g. ``components.lag.parameters.tau``).
        """
        if self.table is None:
            raise ScenarioError("with_keys: this scenario has no table (it was built in Python or a replace() "
                                "changed an object); load it from a file or use replace()")
        return table_with_keys(self.table, changes, path=self.path)


def table_with_keys(table: dict, changes: dict[str, Any], *, path: Path | None = None) -> Scenario:
    """The scenario of the TOML table ``table`` with the dotted keys ``changes`` set (see
    :meth:`Scenario.with_keys`), parsed and validated once."""
    table = copy.deepcopy(table)
    for k, v in changes.items():
        if not isinstance(k, str) or not k:
            raise ScenarioError(f"with_keys: expected dotted scenario keys, got {k!r}")
        set_key(table, k, v)
    return parse_table(table, path=path)


# --------------------------------------------------------------------------- parsing
_TOP = ("name", "description", "seed", "building", "tmd", "load", "simulation", "sensors", "training",
        "controllers", "components", "connections", "damper", "faults")


def _parse_building(t: dict, *, base_dir: Path | None, where: str = "") -> dict:
    if isinstance(t, dict):
        for key in LEGACY_KEYS:
            if key in t:
                raise legacy_key_error(key, where)
    return {"building": parse_building(t, base_dir=base_dir)}


def _parse_simulation(t: dict) -> dict:
    """The given ``[simulation]`` keys, checked (:class:`SimulationSpec`), as Scenario fields."""
    return parse_spec(SimulationSpec, t, section="simulation")


def _parse_sensors(t: dict) -> SensorSpec:
    return parse_sensors(t)


def _parse_training(t: dict) -> TrainingSpec:
    args = parse_spec(TrainingSpec, t, section="training")
    if "validation" in args and not args["validation"] < 0.9:
        raise ScenarioError(f"training.validation: expected a fraction in (0, 0.9), got {t['validation']!r}")
    out = TrainingSpec(**args)
    if not out.dither <= 1.0:
        raise ScenarioError(f"training.dither: expected a fraction of the damping half-range in [0, 1], got "
                            f"{t['dither']!r}")
    if out.min_order > out.max_order:
        raise ScenarioError(f"training.max_order: expected >= min_order = {out.min_order}, got {out.max_order}")
    return out


_CHOICES = {"fmi_version": ("2.0", "3.0")}


def _check_types(sc: Scenario) -> None:
    # what the parsers guarantee, checked again for a Scenario built or replaced in Python
    for name, tp, what in (("load", LoadKind, "a load kind (scenarios.loads.parse_load)"),
                           ("building", BuildingKind, "a building kind (scenarios.buildings.parse_building)"),
                           ("tmd", TMDSpec, "a TMDSpec (scenarios.buildings.parse_tmd)"),
                           ("sensors", SensorSpec, "a SensorSpec"), ("training", TrainingSpec, "a TrainingSpec")):
        if not isinstance(getattr(sc, name), tp):
            raise ScenarioError(f"{name}: expected {what}, got {type(getattr(sc, name)).__name__}")
    if not (isinstance(sc.controllers, tuple) and sc.controllers
            and all(isinstance(c, ControllerKind) for c in sc.controllers)):
        raise ScenarioError(f"controllers: expected a non-empty tuple of controller kinds "
                            f"(scenarios.controllers.parse_controller), got {sc.controllers!r}")
    for name, choices in _CHOICES.items():
        if getattr(sc, name) not in choices:
            raise ScenarioError(f"{FIELD_KEYS[name]}: expected one of {', '.join(map(repr, choices))}, got "
                                f"{getattr(sc, name)!r}")
    if sc.warmup is not None and (isinstance(sc.warmup, bool) or not isinstance(sc.warmup, int | float)):
        raise ScenarioError(f"simulation.warmup: expected None ('auto') or a number of seconds, got {sc.warmup!r}")
    if not isinstance(sc.description, str):
        raise ScenarioError(f"description: expected a string, got {sc.description!r}")


#: Columns recorded per sample (time included) of each run of the benchmark (:mod:`scenarios.recording`).
_CHANNELS = recording.channels_per_run(76)


def parse(text: str | bytes, *, path: Path | None = None) -> Scenario:
    """A :class:`Scenario` from TOML text or its UTF-8 bytes (``path``: where it was read, for messages and
    relative files). Parsing validates the table and its values and builds nothing (no model, FMU or array;
    :func:`scenarios.environment.check_environment` checks the files, FMUs and memory)."""
    where = f" in {path}" if path else ""
    if isinstance(text, bytes | bytearray):
        try:
            text = bytes(text).decode("utf-8")
        except UnicodeDecodeError as exc:
            raise ScenarioError(f"scenario{where}: expected UTF-8 text, got an undecodable byte at offset "
                                f"{exc.start}") from None
    if not isinstance(text, str):
        raise ScenarioError(f"scenario{where}: expected TOML text (str or bytes), got {type(text).__name__}")
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"scenario{where}: not valid TOML ({exc})") from None
    return parse_table(doc, path=path)


def parse_table(doc: dict, *, path: Path | None = None) -> Scenario:
    """A :class:`Scenario` from a parsed TOML table (see :func:`parse`)."""
    where = f" in {path}" if path else ""
    if not isinstance(doc, dict):
        raise ScenarioError(f"scenario{where}: expected a table, got {type(doc).__name__}")
    doc = copy.deepcopy(doc)
    _check_integers("", doc)
    table = copy.deepcopy(doc)
    if "wind" in doc:
        raise ScenarioError(f"wind: the [wind] table is now [load] with kind = \"along_wind\" (its keys are the "
                            f"same) and duration / skip in [simulation]{where}")
    _check_keys("", doc, _TOP)
    if not isinstance(doc.get("name"), str) or not doc["name"]:
        raise ScenarioError(f"name: expected a non-empty string{where}, got {doc.get('name')!r}")
    args: dict[str, Any] = {"name": doc["name"], "path": path, "table": table}
    if "description" in doc:
        if not isinstance(doc["description"], str):
            raise ScenarioError(f"description: expected a string, got {doc['description']!r}")
        args["description"] = doc["description"]
    if "seed" in doc:
        args["seed"] = _number("", "seed", doc["seed"], integer=True, positive=False, minimum=0)
    base_dir = None if path is None else Path(path).parent
    args.update(_parse_building(doc.get("building", {}), base_dir=base_dir, where=where))
    args["tmd"] = parse_tmd(doc.get("tmd", {}))
    if "load" not in doc:
        raise ScenarioError(f"load: required table with a kind ({', '.join(_load_kinds())}){where}")
    _check_kind("load", doc["load"], _load_kinds())
    args["load"] = parse_load(doc["load"], base_dir=None if path is None else Path(path).parent)
    args.update(_parse_simulation(doc.get("simulation", {})))
    args["sensors"] = _parse_sensors(doc.get("sensors", {}))
    args["training"] = _parse_training(doc.get("training", {}))
    ctrl = doc.get("controllers", [])
    if not isinstance(ctrl, list) or not ctrl:
        raise ScenarioError(f"controllers: expected at least one [[controllers]] table (kinds: "
                            f"{', '.join(CONTROLLER_KINDS)})")
    for i, c in enumerate(ctrl):
        _check_kind(f"controllers[{i}]", c, list(CONTROLLER_KINDS))
    signals = args["sensors"].signals
    args["controllers"] = tuple(parse_controller(i, c, n_sensors=len(signals) or 4, signals=signals)
                                for i, c in enumerate(ctrl))
    base = None if path is None else Path(path).parent  # files named in the scenario are relative to it
    args["controllers"] = tuple(c.with_base_dir(base) if hasattr(c, "with_base_dir") else c for c in args["controllers"])
    args["components"] = parse_components(doc.get("components", []), base_dir=base, path=path)
    args["connections"] = parse_connections(doc.get("connections", []), path=path)
    args["damper"] = parse_damper(doc.get("damper", {}), path=path)
    args["faults"] = parse_faults(doc.get("faults", []), path=path)
    return Scenario(**args)  # __post_init__ checks the whole


_INT64 = (-(2**63), 2**63 - 1)


def _check_integers(where: str, value) -> None:
    """TOML integers are 64-bit: a larger one (Python's parser keeps it) is refused, naming its key."""
    if isinstance(value, dict):
        for k, v in value.items():
            _check_integers(_where(where, str(k)), v)
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _check_integers(f"{where}[{i}]", v)
    elif isinstance(value, int) and not isinstance(value, bool) and not _INT64[0] <= value <= _INT64[1]:
        raise ScenarioError(f"{where}: expected a 64-bit integer (TOML), got {value}")


def _check_kind(section: str, table, kinds) -> None:
    if isinstance(table, dict) and "kind" in table and not isinstance(table["kind"], str):
        raise ScenarioError(f"{section}.kind: expected a string, one of {', '.join(kinds)}, got {table['kind']!r}")


def _load_kinds() -> list[str]:
    from .loads import LOAD_KINDS

    return sorted(LOAD_KINDS)


def shipped() -> tuple[str, ...]:
    """Names of the scenarios shipped with the package."""
    return tuple(sorted(p.name[:-5] for p in resources.files("scenarios").joinpath("data").iterdir()
                        if p.name.endswith(".toml")))


def load(name_or_path) -> Scenario:
    """Load a shipped scenario by name (see :func:`shipped`) or a TOML file by path, and check what it needs
    from this machine (:func:`scenarios.environment.check_environment`: its files, FMUs and memory)."""
    sc = read(name_or_path)
    check_environment(sc)
    return sc


def read(name_or_path) -> Scenario:
    """Read a shipped scenario by name (see :func:`shipped`) or a TOML file by path, validated by its table
    and values only (:func:`load` also checks the machine; call
    :func:`scenarios.environment.check_environment` before running a scenario read so)."""
    text_name = str(name_or_path)
    if text_name in shipped():
        res = resources.files("scenarios").joinpath("data", f"{text_name}.toml")
        return parse(res.read_text(), path=Path(str(res)))
    path = Path(text_name)
    if not path.is_file():
        close = difflib.get_close_matches(text_name, shipped(), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ScenarioError(f"scenario: expected a shipped name ({', '.join(shipped())}) or a TOML file, got "
                            f"{text_name!r}{hint}")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ScenarioError(f"scenario {path}: cannot read ({exc.strerror or exc})") from None
    return parse(data, path=path)
