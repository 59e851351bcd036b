"""scenarios: what an engineer runs: scenarios, loads, controllers as components, criteria, CLI, plots.

Scenario files (:mod:`scenarios.scenario`), the main job (:func:`run_scenario`, :mod:`scenarios.run`),
loads on the building (:mod:`scenarios.loads`: along- and across-wind, white noise at the floors,
earthquakes, recorded records), training runs and the models they identify (:mod:`scenarios.training`),
controllers as co-simulation components and their registry (:mod:`scenarios.controllers`), the benchmark's
evaluation criteria (:mod:`scenarios.criteria`) and the ``masmpc`` command line (:mod:`scenarios.cli`).
"""

from . import buildings, components, controllers, criteria, loads, sweeps, training
from .components import ComponentSpec, ConnectionSpec
from .constraints import ConstraintCheck, check_constraints
from .controllers import (
    CONTROLLER_KINDS,
    ControllerKind,
    GroundhookDamping,
    PassiveDamping,
    PredictorDamping,
    RandomDampingProbe,
    Sensors,
    SMPCDamping,
)
from .criteria import (
    BenchmarkCriteria,
    BenchmarkResponses,
    benchmark_criteria,
    responses_from,
)
from .criteria_floors import CriteriaFloors
from .damper import DAMPER_KINDS, DamperKind, IdealDamper, MRDamperKind, parse_damper
from .environment import check_environment
from .errors import ScenarioError
from .loads import LOAD_KINDS, BuildingGeometry, LoadKind, LoadRecord
from .loads.across_wind import AcrossWind
from .loads.along_wind import AlongWind, WindField, WindLoads, along_wind_loads, benchmark76_loads
from .loads.ground_motion import CloughPenzien, KanaiTajimi
from .loads.records import Accelerogram, RecordedForces, read_accelerogram, read_floor_forces
from .loads.white_noise import WhiteNoise
from .run import RunResult, ScenarioResult, run_scenario
from .scenario import Scenario, SensorSpec, TrainingSpec, load, shipped
from .seismic_criteria import SeismicCriteria, SeismicResponses, seismic_criteria, seismic_responses_from
from .ssp_export import SSPRunResult, run_ssp, write_run_systems
from .sweeps import SweepResult, sweep
from .view import serve_web, viewer_command

__all__ = [
    "CONTROLLER_KINDS",
    "LOAD_KINDS",
    "BuildingGeometry",
    "ControllerKind",
    "LoadKind",
    "LoadRecord",
    "PredictorDamping",
    "Scenario",
    "ScenarioResult",
    "RunResult",
    "check_environment",
    "SensorSpec",
    "TrainingSpec",
    "load",
    "run_scenario",
    "shipped",
    "BenchmarkCriteria",
    "BenchmarkResponses",
    "GroundhookDamping",
    "PassiveDamping",
    "RandomDampingProbe",
    "SMPCDamping",
    "ScenarioError",
    "Sensors",
    "WindField",
    "WindLoads",
    "along_wind_loads",
    "benchmark76_loads",
    "benchmark_criteria",
    "check_constraints",
    "ConstraintCheck",
    "CriteriaFloors",
    "controllers",
    "criteria",
    "loads",
    "responses_from",
    "seismic_criteria",
    "sweep",
    "sweeps",
    "SweepResult",
    "training",
    "AcrossWind",
    "AlongWind",
    "Accelerogram",
    "CloughPenzien",
    "KanaiTajimi",
    "RecordedForces",
    "SeismicCriteria",
    "SeismicResponses",
    "WhiteNoise",
    "read_accelerogram",
    "read_floor_forces",
    "seismic_responses_from",
    "buildings",
    "components",
    "ComponentSpec",
    "ConnectionSpec",
    "SSPRunResult",
    "run_ssp",
    "write_run_systems",
    "serve_web",
    "viewer_command",
    "DAMPER_KINDS",
    "DamperKind",
    "IdealDamper",
    "MRDamperKind",
    "parse_damper",
]
