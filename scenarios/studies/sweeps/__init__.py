"""Studies, not single runs: a scenario over a grid of its keys and several load draws, on Dask.

:func:`sweep` (the ``masmpc sweep`` command) runs every case (grid point x load draw) as one Dask task,
writes its rows as it finishes (:mod:`~scenarios.studies.sweeps.store`: ``results.parquet``,
``results.csv``), resumes an interrupted sweep, and summarises the draws
(:mod:`~scenarios.studies.sweeps.stats`: mean, standard deviation and t interval per grid point and
controller; paired differences against the passive TMD) with figures of J1 and J3 against each varied key
(:mod:`~scenarios.studies.sweeps.figures`).

Modules: :mod:`~scenarios.studies.sweeps.grid` (``--vary KEY=VALUES``),
:mod:`~scenarios.studies.sweeps.cases` (one case: seeds, rows), :mod:`~scenarios.studies.sweeps.engine`
(the cluster, resume), :mod:`~scenarios.studies.sweeps.store`, :mod:`~scenarios.studies.sweeps.stats`,
:mod:`~scenarios.studies.sweeps.figures`.
"""

from .cases import CaseSpec, case_id, case_seed, run_case
from .engine import SweepResult, sweep
from .figures import sweep_figures, write_sweep_figures
from .grid import Grid, make_grid, parse_values, parse_vary
from .stats import paired_differences, summarize, t_interval

__all__ = [
    "CaseSpec",
    "Grid",
    "SweepResult",
    "case_id",
    "case_seed",
    "make_grid",
    "paired_differences",
    "parse_values",
    "parse_vary",
    "run_case",
    "summarize",
    "sweep",
    "sweep_figures",
    "t_interval",
    "write_sweep_figures",
]
