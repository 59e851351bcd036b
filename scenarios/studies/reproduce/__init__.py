"""``masmpc reproduce``: the seed paper's experiments re-measured on the true systems.

Each experiment is a function ``run_<name>(*, seeds, out, seed, log) -> ExperimentResult`` in a module of
its own, registered in :data:`EXPERIMENTS` and imported when it runs: ``table2`` (Table 2, MASMPC against the
LSTM-MPC, :mod:`~scenarios.studies.reproduce.table2`), ``noise`` (Fig. 6,
:mod:`~scenarios.studies.reproduce.noise`), ``setpoint`` and ``deadtime`` (Fig. 7,
:mod:`~scenarios.studies.reproduce.setpoint`, :mod:`~scenarios.studies.reproduce.deadtime`), ``satmd`` (the
76-storey example, :mod:`~scenarios.studies.reproduce.satmd`). The pieces they share (the systems and their
Table 1 settings, training and identification, prediction under common noise, control of the true system,
seeds and argument checks) are :mod:`~scenarios.studies.reproduce.common`; the result tables
:mod:`~scenarios.studies.reproduce.table`, the figures :mod:`~scenarios.studies.reproduce.figures`.

:func:`reproduce` runs a selection, times each and writes its table (``<out>/<name>.csv``,
``<out>/<name>.md``: our mean ± std over the seeds beside the paper's value and the definition of each
figure) beside its figures and other files (``<out>/<name>_*``: ``noise_errors.png``, ``satmd_seeds.csv``, ...).
An existing ``<name>.csv``, ``<name>.md`` or ``<name>_*`` that the folder's manifest does not list refuses the
command before anything runs; every ``<name>_*`` an experiment wrote is listed when it ends, also when it
fails or is interrupted (so a rerun into the folder accepts it)::

    from scenarios.studies.reproduce import reproduce
    results = reproduce(["table2"], seeds=1, out="repro", log=print)
    print(results["table2"].row("Lotka-Volterra prey: control error (MASMPC)"))
"""

from __future__ import annotations

import importlib
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import replace

from ...errors import ScenarioError
from .table import ExperimentResult, Row, format_csv, format_markdown, write_result

__all__ = ["EXPERIMENTS", "ExperimentResult", "Row", "format_markdown", "reproduce", "write_result"]


def _experiment(name: str) -> Callable[..., ExperimentResult]:
    """``run_<name>`` of the module ``name`` of this package, imported at the first call."""
    def run(**kwargs) -> ExperimentResult:
        module = importlib.import_module(f"{__name__}.{name}")
        return getattr(module, f"run_{name}")(**kwargs)

    run.__name__ = f"run_{name}"
    run.__doc__ = f"Run the ``{name}`` experiment (:func:`scenarios.studies.reproduce.{name}.run_{name}`)."
    return run


def run_satmd(**kwargs) -> ExperimentResult:
    """Run the 76-storey SATMD example (:func:`scenarios.studies.reproduce.satmd.run_satmd`, imported here)."""
    try:
        from .satmd import run_satmd as _run
    except ImportError as exc:
        raise ScenarioError(f"experiment: 'satmd' is not available in this installation "
                            f"(scenarios.studies.reproduce.satmd: {exc})") from exc
    return _run(**kwargs)


#: The experiments by name, in the order ``all`` runs them.
EXPERIMENTS: dict[str, Callable[..., ExperimentResult]] = {
    "table2": _experiment("table2"),
    "noise": _experiment("noise"),
    "setpoint": _experiment("setpoint"),
    "deadtime": _experiment("deadtime"),
    "satmd": run_satmd,
}


def reproduce(names: Sequence[str], *, seeds: int = 5, out, seed: int = 2026, log=None,
              options: dict[str, dict] | None = None) -> dict[str, ExperimentResult]:
    """Run experiments, time each and write its table and figures into ``out``.

    Parameters
    ----------
    names : sequence of str
        Keys of :data:`EXPERIMENTS` (``"all"`` for every one).
    seeds : int
        Seeds per experiment (mean and std over them).
    out : path-like
        Output folder (created).
    seed : int
        Root seed of every draw.
    log : callable, optional
        Progress lines (``print``).
    options : dict, optional
        Extra keyword arguments per experiment, e.g. ``{"table2": {"lstm_epochs": 50}}``.

    Returns
    -------
    dict
        Name -> :class:`ExperimentResult` (``elapsed`` filled in, s).
    """
    names = list(EXPERIMENTS) if list(names) == ["all"] else list(names)
    unknown = [n for n in names if n not in EXPERIMENTS]
    if unknown or not names:
        raise ScenarioError(f"experiment: expected one of {', '.join(EXPERIMENTS)} or all, got "
                            f"{', '.join(map(repr, unknown)) or 'none'}")
    options = dict(options or {})
    bad = [k for k in options if k not in EXPERIMENTS]
    if bad:
        raise ScenarioError(f"options: expected experiment names among {', '.join(EXPERIMENTS)}, got {bad!r}")
    from ...outputs import RunFolder, RunIdentity

    say = log if callable(log) else (lambda _msg: None)
    results = {}
    # one folder object for every command that writes one (scenarios.outputs): lock, manifest, SIGTERM; the
    # experiments may be run into one folder one after another (resume), each replacing only its own files
    ident = RunIdentity(name="reproduce", file=None, sha256="", hashed="fields")
    outputs = [f for name in names for f in (f"{name}.csv", f"{name}.md", f"{name}_*")]
    with RunFolder(out, kind="reproduce", identity=ident, resume=True, outputs=outputs) as folder:
        out = folder.root
        for name in names:
            say(f"{name}: running with {seeds} seed(s)")
            t0 = time.perf_counter()
            try:
                res = EXPERIMENTS[name](seeds=seeds, out=out, seed=seed, log=log, **options.get(name, {}))
            finally:  # its figures and tables, written by the experiment itself (atomically), also when it stopped
                folder.record_written(f"{name}_*")
            elapsed = time.perf_counter() - t0
            if not math.isfinite(res.elapsed):
                res = replace(res, elapsed=elapsed)
            files = {"csv": folder.write_text(f"{name}.csv", format_csv(res)),
                     "md": folder.write_text(f"{name}.md", format_markdown(res))}
            say(f"{name}: done in {elapsed:.1f} s -> {files['md']}")
            results[name] = res
    return results
