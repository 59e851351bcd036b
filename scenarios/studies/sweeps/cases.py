"""Cases of a sweep: one grid point x one load draw, run as one task, returned as a few small rows.

Seeds: the ``i``-th draw of a grid point runs with seed ``case_seed(s, i)``, the first 63 bits of
``numpy.random.SeedSequence(s).spawn(n)[i]`` where ``s`` is the grid point's scenario seed (the scenario's
``seed``, or the varied value when ``seed`` is a key). It depends on ``s`` and ``i`` only, not on the
number of draws or on the order in which cases run: a sweep is reproducible, and extending it from 5 to
10 seeds adds 5 cases. Every grid point with the same ``s`` sees the same draws (common random numbers
across the grid as well as across the controllers).

A case is identified by its grid point and its seed (:func:`case_id`), not by its position: resuming,
retrying and extending a sweep look cases up by that id.

Rows (:data:`FIXED_COLUMNS`; one per run of the case: ``"uncontrolled"`` and each controller label)::

    case                  str    the case id
    <key> ...                    the grid point's values, one column per varied key (dotted name)
    seed_index            int    i
    run_seed              int    the scenario seed the case ran with
    controller            str    run label ("uncontrolled" for the building without its TMD)
    kind                  str    controller kind (null for "uncontrolled")
    J1 .. J12             float  the benchmark's criteria (null: not applicable, e.g. for "uncontrolled",
                                 or the run failed); J6 and J12 in W, the others dimensionless
    rms_roof_displacement, peak_roof_displacement         m      floor 76 (the top floor), after ``skip``
    rms_floor75_acceleration, peak_floor75_acceleration   m/s^2  floor 75 (the one below the top), after ``skip``
    rms_stroke, peak_stroke                               m      TMD stroke (null for "uncontrolled")
    fallback              str    the quality gate's fallback to the passive TMD, if it triggered
    wall_time             float  s, the run (its master run and its controller's build)
    case_wall_time        float  s, the whole case (models, FMUs, load, training, every run)
    worker                str    host:pid that ran the case
    error                 str    null, or why the run (or the whole case) failed; its metrics are null

Workers never ship time histories back: a case returns these rows only.
"""

from __future__ import annotations

import hashlib
import json
import os
import socket
import tempfile
import time
from dataclasses import dataclass

import numpy as np

from ...scenario import Scenario, table_with_keys

__all__ = ["CaseSpec", "FIXED_COLUMNS", "METRICS", "CRITERIA", "case_id", "case_rows", "case_seed", "run_case"]

#: The benchmark's criteria in the rows.
CRITERIA = tuple(f"J{i}" for i in range(1, 13))
#: Response statistics in the rows (m, m/s^2).
RESPONSES = ("rms_roof_displacement", "peak_roof_displacement", "rms_floor75_acceleration",
             "peak_floor75_acceleration", "rms_stroke", "peak_stroke")
#: Every per-run number that :mod:`scenarios.studies.sweeps.stats` summarises.
METRICS = CRITERIA + RESPONSES
#: Columns of a row besides the grid keys (which follow ``case``), with their types.
FIXED_COLUMNS: tuple[tuple[str, str], ...] = (
    ("seed_index", "int"), ("run_seed", "int"), ("controller", "str"), ("kind", "str"),
    *((m, "float") for m in METRICS),
    ("fallback", "str"), ("wall_time", "float"), ("case_wall_time", "float"), ("worker", "str"), ("error", "str"),
)
#: Columns that differ between two runs of the same case (time, place): left out of comparisons.
VOLATILE_COLUMNS = ("wall_time", "case_wall_time", "worker")

_ROOF, _FLOOR75 = -1, -2  # columns of the top floor and the one below (floors 76 and 75 of the benchmark)


def case_seed(seed: int, index: int) -> int:
    """The scenario seed of draw ``index`` of a grid point whose scenario seed is ``seed`` (see the module
    docstring): 63 bits of ``SeedSequence(seed).spawn(index + 1)[index]``."""
    ss = np.random.SeedSequence(int(seed), spawn_key=(int(index),))
    return int(ss.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))


def _canonical(v):
    # 10 and 10.0 are the same value of a float key (and 10.0 is rejected by an int key): one id
    if isinstance(v, float) and v.is_integer() and abs(v) < 2**53:
        return int(v)
    return v


def case_id(point, run_seed: int) -> str:
    """A stable id of the case ``point`` (``((key, value), ...)``) with scenario seed ``run_seed``."""
    text = json.dumps({"point": {k: _canonical(v) for k, v in point}, "seed": int(run_seed)}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class CaseSpec:
    """What a worker needs to run one case (plain, picklable values; the scenario as its TOML table).

    Attributes
    ----------
    case : str
        The case id.
    table : dict
        The sweep's base scenario table (``Scenario.table``).
    path : str or None
        Where the scenario was read (relative files in it are resolved from there).
    point : tuple of (str, value)
        The grid point.
    seed_index, run_seed : int
        Draw index and the scenario seed the case runs with.
    labels : tuple of (str, str or None)
        The runs of the case as (label, kind): ``("uncontrolled", None)`` and the controllers; for the rows of
        a case that fails as a whole.
    fmu_cache : str or None
        Folder of the plant FMUs (see ``run_scenario(fmu_cache=...)``); None: a folder in the worker's
        temporary directory, shared by the cases that run there.
    """

    case: str
    table: dict
    path: str | None
    point: tuple
    seed_index: int
    run_seed: int
    labels: tuple[tuple[str, str | None], ...]
    fmu_cache: str | None = None

    def scenario(self) -> Scenario:
        """The case's scenario: the base table with the point's keys and the case's seed."""
        from pathlib import Path

        return table_with_keys(self.table, {**dict(self.point), "seed": self.run_seed},
                               path=None if self.path is None else Path(self.path))  # validated once


def _worker_cache() -> str:
    return os.path.join(tempfile.gettempdir(), f"masmpc-fmu-cache-{os.getuid()}")


def _rms_peak(x: np.ndarray) -> tuple[float, float]:
    return float(np.sqrt(np.mean(x * x))), float(np.max(np.abs(x)))


def case_rows(spec: CaseSpec, result, *, case_wall_time: float, worker: str = "") -> list[dict]:
    """The rows of a finished case from its :class:`scenarios.ScenarioResult` (see the module docstring)."""
    sc = result.scenario
    kinds = {c.label: c.kind for c in sc.controllers}
    k0 = int(round(sc.skip / sc.dt))
    rows = []
    for label in ("uncontrolled", *sc.labels):
        err = result.errors.get(label)
        row = _blank(spec, label, kinds.get(label), case_wall_time, worker)
        row["wall_time"] = result.timings.get(f"run {label}")
        info = result.info.get(label, {})
        if "fallback" in info:
            row["fallback"] = str(info["fallback"])
        resp = result.responses.get(label)
        if err is None and label != "uncontrolled" and label not in result.criteria:
            err = "no criteria: the run ended before the evaluation window"
        if err is None and resp is None:
            err = "no responses recorded"
        if err is not None:
            row["error"] = str(err)
            rows.append(row)
            continue
        if label != "uncontrolled":
            for j, v in result.criteria[label].criteria.items():
                row[j] = None if v is None else float(v)
        row["rms_roof_displacement"], row["peak_roof_displacement"] = _rms_peak(resp.displacement[k0:, _ROOF])
        row["rms_floor75_acceleration"], row["peak_floor75_acceleration"] = _rms_peak(
            resp.acceleration[k0:, _FLOOR75])
        if resp.stroke is not None:
            row["rms_stroke"], row["peak_stroke"] = _rms_peak(resp.stroke[k0:])
        rows.append(row)
    return rows


def _blank(spec: CaseSpec, label: str, kind, case_wall_time, worker) -> dict:
    row: dict = {"case": spec.case, **dict(spec.point)}
    row.update({name: None for name, _ in FIXED_COLUMNS})
    row.update(seed_index=spec.seed_index, run_seed=spec.run_seed, controller=label, kind=kind,
               case_wall_time=case_wall_time, worker=worker)
    return row


def run_case(spec: CaseSpec) -> list[dict]:
    """Run one case (on a worker): its scenario through :func:`scenarios.run_scenario` (nothing written but
    the FMUs, reused from ``spec.fmu_cache``), then its rows. A case that raises as a whole gives one row
    per run label, each with the error; it never raises itself."""
    from ...run import run_scenario

    t0 = time.perf_counter()
    worker = f"{socket.gethostname()}:{os.getpid()}"
    try:
        sc = spec.scenario()
        with tempfile.TemporaryDirectory(prefix="masmpc-case-") as tmp:
            result = run_scenario(sc, tmp, write=False, fmu_cache=spec.fmu_cache or _worker_cache(),
                                  environment_checked=True)  # by the sweep, per point
        return case_rows(spec, result, case_wall_time=time.perf_counter() - t0, worker=worker)
    except Exception as exc:  # noqa: BLE001 -- a failing case is a result, the others go on
        wall = time.perf_counter() - t0
        rows = [_blank(spec, label, kind, wall, worker) for label, kind in spec.labels]
        for row in rows:
            row["error"] = f"{type(exc).__name__}: {exc}"
        return rows
