"""The sweep engine: cases as Dask tasks, results written as they finish, resume, statistics, figures.

:func:`sweep` expands the grid (:mod:`scenarios.studies.sweeps.grid`) times the load draws into cases
(:mod:`scenarios.studies.sweeps.cases`), skips those already finished in ``out``
(:mod:`scenarios.studies.sweeps.store`), submits the others to a Dask cluster and records each case as it
completes (``as_completed``). Then it writes ``results.csv`` in grid order, ``summary.csv``, ``paired.csv``
and the figures.

The cluster: a :class:`distributed.LocalCluster` with ``workers`` processes of one thread each (default:
as many as cores, at most one per case) started for the call and closed after it; a Dask scheduler
``scheduler`` ("tcp://host:8786"); or a ``client`` of yours (left open).

Where the FMUs are: plant FMUs are files a worker loads. On a LocalCluster (or with ``fmu_dir``, a
folder every worker can read) they live in one shared folder, ``out/fmu``: one task per distinct
building exports them before the cases that need them run (the cases depend on it), so each is
compiled once. With a remote scheduler nothing says the workers share a file system with this machine,
so each worker exports the FMUs into a cache in its own temporary directory the first time a case of
that building runs there, and its later cases reuse them (``run_scenario(fmu_cache=...)``).

Reproducibility: a case's rows are bit for bit what :func:`scenarios.run_scenario` gives for its scenario
(the grid point's keys and the case's seed) in the same numerical setting. Dask's workers run BLAS on one
thread (``distributed.nanny.pre-spawn-environ``), and the FMU export's discretisation differs in its last
bits with the BLAS thread count (``docs/decisions.md``), so compare with ``run_scenario``
under ``OMP_NUM_THREADS=OPENBLAS_NUM_THREADS=MKL_NUM_THREADS=1`` (test
``test_sweep_equals_run_scenario_case_by_case``). Case order and the number of workers do not matter.

Failures: a case whose run raises is a result (its rows carry the error; the other runs of the case
are complete) and is not rerun on resume unless ``retry_failed``. A case lost to the infrastructure (a
worker that died three times, a lost scheduler, Ctrl-C) leaves no record and is run by the next call with
the same arguments.
"""

from __future__ import annotations

import contextlib
import importlib.util
import json
import logging
import os
import tempfile
import time
import uuid
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from ...errors import ScenarioError
from ...scenario import Scenario, check_environment, read
from .cases import CaseSpec, case_id, case_seed, run_case
from .grid import MAX_CASES, Grid, make_grid
from .stats import PAIRED_COLUMNS, SUMMARY_COLUMNS, paired_differences, summarize
from .store import SweepStore, schema, sweep_folder, write_csv_atomic

__all__ = ["SweepResult", "sweep"]


@dataclass(frozen=True)
class SweepResult:
    """What a sweep produced.

    Attributes
    ----------
    scenario : Scenario
        The base scenario.
    grid : Grid
        The varied keys and their values.
    n_seeds : int
        Load draws per grid point.
    table : pyarrow.Table
        One row per case and run (``"uncontrolled"`` and each controller) of the current grid, in grid
        order, then draw order, then run order; the columns of :mod:`scenarios.studies.sweeps.cases`
        (``table.to_pylist()`` gives dicts, ``table.to_pandas()`` a DataFrame when pandas is installed).
        Cases that did not finish (``lost``) have no rows.
    summary, paired : pyarrow.Table
        :func:`scenarios.studies.sweeps.stats.summarize` and
        :func:`~scenarios.studies.sweeps.stats.paired_differences` of ``table`` (``paired`` is empty without
        the reference run label).
    n_cases : int
        Cases of the grid (points x draws).
    n_run, n_resumed : int
        Cases run by this call, and found finished in ``out``.
    failed : tuple of str
        Ids of the cases with an error in one of their rows.
    lost : tuple of str
        Ids of the cases that did not finish (worker or scheduler lost): rerun with the same arguments.
    out : Path or None
    files : dict of str to Path
    dashboard : str or None
        The Dask dashboard's address, if there was one.
    wall_time : float
        Seconds of the call.
    """

    scenario: Scenario
    grid: Grid
    n_seeds: int
    table: pa.Table
    summary: pa.Table
    paired: pa.Table
    n_cases: int
    n_run: int
    n_resumed: int
    failed: tuple[str, ...] = ()
    lost: tuple[str, ...] = ()
    out: Path | None = None
    files: dict[str, Path] = field(default_factory=dict)
    dashboard: str | None = None
    wall_time: float = 0.0

    @property
    def complete(self) -> bool:
        """Every case finished (some may have failed)."""
        return not self.lost

    @property
    def ok(self) -> bool:
        """Every case finished without an error."""
        return not self.lost and not self.failed

    def rows(self) -> list[dict]:
        """``table`` as a list of dicts."""
        return self.table.to_pylist()


# --------------------------------------------------------------------------- arguments
def _scenario(scenario) -> Scenario:
    if isinstance(scenario, Scenario):
        sc = scenario
    elif isinstance(scenario, str | os.PathLike):
        sc = read(scenario)  # its environment is checked per grid point (_cases)
    else:
        raise ScenarioError(f"scenario: expected a Scenario, a shipped name or a TOML path, got "
                            f"{type(scenario).__name__}")
    if sc.table is None:
        raise ScenarioError("scenario: expected a scenario with its TOML table (loaded from a file; replace() "
                            "of an object drops it), got one without")
    return sc


def _seed_plan(seeds) -> tuple[int, tuple[int, ...] | None]:
    """(number of draws, explicit seeds or None)."""
    if isinstance(seeds, bool):
        raise ScenarioError(f"seeds: expected a number of draws >= 1 or a sequence of seeds, got {seeds!r}")
    if isinstance(seeds, int):
        if seeds < 1:
            raise ScenarioError(f"seeds: expected a number of draws >= 1, got {seeds}")
        return seeds, None
    if isinstance(seeds, np.ndarray):
        seeds = seeds.tolist()
    if isinstance(seeds, Sequence) and not isinstance(seeds, str) and seeds:
        vals = [int(s) if isinstance(s, np.integer) else s for s in seeds]
        if not all(isinstance(s, int) and not isinstance(s, bool) and 0 <= s < 2**63 for s in vals):
            raise ScenarioError(f"seeds: expected integer seeds in [0, 2**63), got {vals!r}")
        if len(set(vals)) != len(vals):
            raise ScenarioError(f"seeds: expected distinct seeds, got {vals!r}")
        return len(vals), tuple(vals)
    raise ScenarioError(f"seeds: expected a number of draws >= 1 or a sequence of seeds, got {seeds!r}")


def _cases(sc: Scenario, grid: Grid, n: int, explicit, fmu_cache) -> tuple[list[CaseSpec], dict[str, Scenario]]:
    labels = (("uncontrolled", None), *((c.label, c.kind) for c in sc.controllers))
    path = None if sc.path is None else str(sc.path)
    cases, point_sc = [], {}
    for point in grid.points:
        psc = sc.with_keys(dict(point)) if point else sc
        check_environment(psc)  # files, FMUs, memory: once per point of the sweep, never per case
        plabels = (("uncontrolled", None), *((c.label, c.kind) for c in psc.controllers)) if point else labels
        for i in range(n):
            run_seed = explicit[i] if explicit is not None else case_seed(psc.seed, i)
            cid = case_id(point, run_seed)
            cases.append(CaseSpec(case=cid, table=sc.table, path=path, point=point, seed_index=i,
                                  run_seed=run_seed, labels=plabels, fmu_cache=fmu_cache))
            point_sc[cid] = psc
    return cases, point_sc


# --------------------------------------------------------------------------- FMUs
def _building_key(psc: Scenario) -> str:
    from ...fmu_cache import fmu_cache_key

    return json.dumps([fmu_cache_key(psc, "tmd"), fmu_cache_key(psc, "bare")], sort_keys=True)


def prepare_fmus(table: dict, path: str | None, point: tuple, fmu_cache: str) -> str | None:
    """Export the plant FMUs of a grid point into ``fmu_cache`` (a task the point's cases depend on).
    Returns None, or the error (the cases then fail with it themselves)."""
    from ...assembly import build_building
    from ...fmu_cache import plant_fmus

    try:
        spec = CaseSpec(case="", table=table, path=path, point=point, seed_index=0, run_seed=0, labels=())
        sc = spec.scenario()
        plant_fmus(sc, build_building(sc), Path(fmu_cache), fmu_cache)
        return None
    except Exception as exc:  # noqa: BLE001 -- the cases report it
        return f"{type(exc).__name__}: {exc}"


def _run_case_after(spec: CaseSpec, _ready=None) -> list[dict]:
    return run_case(spec)


# --------------------------------------------------------------------------- engine
def _open_client(client, workers, n_todo: int):
    """(client, cluster to close or None, whether to close the client, whether the cluster is local): ``client``
    (the caller's, or the one of a remote scheduler :func:`sweep` connected, left open here), else a
    LocalCluster of ``workers`` processes started for the call."""
    from distributed import Client, LocalCluster

    if client is not None:
        local = isinstance(getattr(client, "cluster", None), LocalCluster)
        return client, None, False, local
    n = workers or max(1, min(os.cpu_count() or 1, n_todo))
    # ":0": a free port (other clusters on this machine may hold 8787); a dashboard needs bokeh
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                           silence_logs=logging.ERROR)
    return Client(cluster), cluster, True, True


def _dashboard(client) -> str | None:
    if importlib.util.find_spec("bokeh") is None:
        return None
    try:
        return client.dashboard_link
    except Exception:  # noqa: BLE001 -- no dashboard
        return None


def _execute(todo: list[CaseSpec], point_sc, *, client, workers, cache: str, shared: bool,
             record: Callable[[CaseSpec, list[dict]], None], bar, log) -> tuple[list[str], str | None]:
    """Run ``todo`` on the cluster; ``record`` each finished case. Returns (lost case ids, dashboard)."""
    from distributed import as_completed

    cl, cluster, close, local = _open_client(client, workers, len(todo))
    dash = _dashboard(cl)
    lost: list[str] = []
    futures = {}
    try:
        n_workers = len(cl.scheduler_info().get("workers", {}))
        log(f"sweep: {len(todo)} cases on {n_workers} Dask worker(s)"
            + (f"; dashboard {dash}" if dash else ""))
        cache = cache if (local or shared) else None  # None: each worker's own temporary folder
        token = uuid.uuid4().hex[:8]
        ready = {}
        if cache is not None:
            for spec in todo:
                bkey = _building_key(point_sc[spec.case])
                if bkey not in ready:
                    ready[bkey] = cl.submit(prepare_fmus, spec.table, spec.path, spec.point, cache,
                                            key=f"fmus-{len(ready)}-{token}", pure=False, priority=10)
        for spec in todo:
            s = replace(spec, fmu_cache=cache)
            dep = ready.get(_building_key(point_sc[spec.case])) if cache is not None else None
            futures[cl.submit(_run_case_after, s, dep, key=f"case-{spec.case}-{token}", pure=False)] = spec
        pending = set(futures)
        try:
            for fut in as_completed(list(futures)):
                spec = futures[fut]
                pending.discard(fut)
                try:
                    rows = fut.result()
                except Exception as exc:  # noqa: BLE001 -- infrastructure: the case stays missing
                    lost.append(spec.case)
                    log(f"sweep: case {spec.case} lost ({type(exc).__name__}: {exc}); rerun to complete it")
                    continue
                record(spec, rows)
                bar.update(1)
        except KeyboardInterrupt:
            raise
        except Exception as exc:  # noqa: BLE001 -- a lost scheduler: what finished is recorded
            log(f"sweep: the cluster failed ({type(exc).__name__}: {exc}); {len(pending)} cases not finished")
            lost += [futures[f].case for f in pending]
    finally:
        for f in futures:
            if not f.done():
                f.cancel()
        if close:
            try:
                cl.close(timeout=10)
            finally:
                if cluster is not None:
                    cluster.close(timeout=10)
    return lost, dash


def _failed(rows: list[dict]) -> bool:
    return any(r.get("error") is not None for r in rows)


def sweep(scenario, vary: Mapping[str, Any] | Sequence[str] | None = None, *, seeds=1, client=None,
          out=None, workers: int | None = None, scheduler: str | None = None, retry_failed: bool = False,
          reference: str = "passive", fmu_dir=None, figures: bool = True, level: float = 0.95,
          progress: bool = False, log: Callable[[str], None] | None = None, overwrite: bool = False,
          max_cases: int = MAX_CASES) -> SweepResult:
    """Run every controller of ``scenario`` over a grid of scenario keys and several load draws on Dask.

    Parameters
    ----------
    scenario : Scenario, str or path
        A scenario loaded from a file, a shipped name or a TOML path.
    vary : dict of str to values, or sequence of "KEY=VALUES", optional
        Dotted scenario keys and their values (a sequence, or a list / range string as in ``--vary``; see
        :mod:`scenarios.studies.sweeps.grid`); several keys make a full grid. None: only the draws.
    seeds : int or sequence of int
        Load draws per grid point: N seeds spawned from the point's scenario seed
        (:func:`scenarios.studies.sweeps.cases.case_seed`), or the scenario seeds themselves.
    client : distributed.Client, optional
        Run on this client's cluster (left open).
    out : path-like, optional
        Results folder (:mod:`scenarios.studies.sweeps.store`): written as cases finish; a call with the same
        arguments runs only the cases it lacks. None: nothing written (FMUs in a temporary folder).
    workers : int, optional
        Worker processes of the LocalCluster started for the call (default: cores, at most one per case).
    scheduler : str, optional
        Address of a running Dask scheduler instead of a LocalCluster.
    retry_failed : bool
        Also rerun the cases of ``out`` that finished with an error.
    reference : str
        Run label the paired differences are taken against.
    fmu_dir : path-like, optional
        A folder every worker can read for the plant FMUs (default ``out/fmu``, on a LocalCluster; each
        worker's own temporary folder with a remote scheduler).
    figures : bool
        Write the figures (with ``out``).
    level : float
        Confidence level of the intervals.
    progress : bool
        Show a progress bar (tqdm, on stderr): cases done / total and the time left.
    log : callable, optional
        Receives progress lines (default: silent).
    overwrite : bool
        Remove the results found in ``out`` first (a sweep's cases, CSV files, figures and sweep.json, or a
        run's files; the FMU cache ``out/fmu`` stays) and start afresh, instead of resuming (or refusing a
        folder of another sweep or of a run).

    max_cases : int
        The largest number of cases (grid points x load draws) the call accepts (default
        :data:`scenarios.studies.sweeps.grid.MAX_CASES`); checked before the grid is expanded or anything runs.

    Returns
    -------
    SweepResult

    Raises
    ------
    ScenarioError
        Bad arguments (before anything runs): the grid (unknown key, bad value, zero step, ...), ``seeds``,
        more than ``max_cases`` cases, ``workers``, ``client`` together with ``workers`` or ``scheduler``, a
        ``reference`` that is not a run label of the scenario, an ``fmu_dir`` that is a file, an ``out`` folder
        of another sweep or of a run (without ``overwrite``).
    KeyboardInterrupt
        Ctrl-C: the finished cases are recorded; call again with the same arguments to resume.
    """
    t_start = time.perf_counter()
    log = log or (lambda _msg: None)
    sc = _scenario(scenario)
    n, explicit = _seed_plan(seeds)
    grid = make_grid(sc, vary, n_seeds=n, max_cases=max_cases)  # the case count first, then each point
    if explicit is not None and "seed" in grid.keys:
        raise ScenarioError("seeds: explicit seeds and a varied 'seed' key exclude each other; give a number of "
                            "draws")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ScenarioError(f"workers: expected a number of worker processes >= 1, got {workers!r}")
    given = [name for name, v in (("client", client), ("workers", workers), ("scheduler", scheduler))
             if v is not None]
    if len(given) > 1:
        raise ScenarioError(f"{' and '.join(given)}: expected at most one of client, workers, scheduler")
    runs = ("uncontrolled", *sc.labels)
    if not isinstance(reference, str) or reference not in runs:  # else paired.csv would be empty
        raise ScenarioError(f"reference: expected a run label of the scenario ({', '.join(runs)}), got "
                            f"{reference!r} (--reference)")
    if fmu_dir is not None and Path(fmu_dir).exists() and not Path(fmu_dir).is_dir():
        raise ScenarioError(f"fmu_dir (--fmu-dir): expected a folder for the plant FMUs, got the file {fmu_dir}")
    if not isinstance(overwrite, bool):
        raise ScenarioError(f"overwrite: expected True or False, got {overwrite!r}")
    key_types = {k: grid.value_type(k) for k in grid.keys}

    if scheduler is not None:
        _check_scheduler(scheduler)
    manifest = {"scenario": sc.table, "path": None if sc.path is None else str(sc.path),
                "keys": list(grid.keys), "values": {k: list(v) for k, v in zip(grid.keys, grid.values, strict=True)},
                "seeds": n if explicit is None else list(explicit)}
    tmp = None
    if fmu_dir is not None:
        cache = str(Path(fmu_dir).resolve())  # absolute: the workers' working folder may differ
    elif out is not None:
        out = Path(out)
        cache = str(out.resolve() / "fmu")  # out/fmu itself is checked to be no link once the folder is ours
    else:
        tmp = tempfile.TemporaryDirectory(prefix="masmpc-sweep-")
        cache = str(Path(tmp.name) / "fmu")
    try:
        cases, point_sc = _cases(sc, grid, n, explicit, cache)  # every point's checks: before any folder
        remote = _connect(scheduler) if scheduler is not None else None  # unreachable: refused, nothing written
    except BaseException:
        if tmp is not None:
            tmp.cleanup()
        raise
    with contextlib.ExitStack() as stack:
        if remote is not None:
            stack.callback(remote.close, timeout=10)
        if tmp is not None:
            stack.callback(tmp.cleanup)
        folder = None
        if out is not None:
            folder = stack.enter_context(sweep_folder(out, manifest, key_types, name=sc.name, overwrite=overwrite))
            if fmu_dir is None:
                folder.path("fmu")  # refused when it is a symbolic link (the workers would write through it)
        return _sweep_in(folder, sc=sc, grid=grid, n=n, cases=cases, point_sc=point_sc, cache=cache,
                         manifest=manifest, key_types=key_types, client=remote if remote is not None else client,
                         workers=workers, shared=fmu_dir is not None, retry_failed=retry_failed,
                         reference=reference, figures=figures, level=level, progress=progress, log=log,
                         t_start=t_start)


def _check_scheduler(address) -> None:
    """A Dask scheduler address (``tcp://host:port``, ``tls://``, ``ws://``, ``wss://``, ``ucx://``, or an
    ``inproc://`` address of this process), or a :class:`ScenarioError` naming it."""
    from distributed.comm.addressing import get_address_host_port, parse_address

    expected = "expected a Dask scheduler address such as tcp://host:8786"
    if not isinstance(address, str) or not address.strip():
        raise ScenarioError(f"scheduler: {expected}, got {address!r}")
    try:
        scheme, rest = parse_address(address)
        if scheme == "inproc" and rest:
            return
        _host, port = get_address_host_port(address)
    except (ValueError, TypeError) as exc:
        raise ScenarioError(f"scheduler: {expected}, got {address!r} ({exc})") from None
    if scheme not in ("tcp", "tls", "ws", "wss", "ucx") or not 1 <= int(port) <= 65535:
        raise ScenarioError(f"scheduler: {expected} (scheme tcp, tls, ws, wss or ucx; port 1..65535), got "
                            f"{address!r}")


#: Seconds to reach a remote scheduler before the sweep is refused.
CONNECT_TIMEOUT = 20.0


def _connect(address: str):
    """A client of the Dask scheduler at ``address`` (checked), or a :class:`ScenarioError` when it cannot be
    reached within :data:`CONNECT_TIMEOUT`."""
    from distributed import Client

    try:
        return Client(address, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError, ValueError) as exc:
        raise ScenarioError(f"scheduler: cannot reach the Dask scheduler {address!r} within {CONNECT_TIMEOUT:g} s "
                            f"({type(exc).__name__}: {' '.join(str(exc).split())[:200]}); is it running?") from None


def _sweep_in(folder, *, sc, grid, n, cases, point_sc, cache, manifest, key_types, client, workers, shared,
              retry_failed, reference, figures, level, progress, log, t_start) -> SweepResult:
    """The sweep once its folder (or None) is ours: skip the finished cases, run the others, write the tables."""
    out = None if folder is None else folder.root
    if folder is not None:
        store = SweepStore(folder, manifest, key_types)
        finished = store.finished()
    else:
        store, finished = None, {}
    wanted = {c.case for c in cases}
    todo = [c for c in cases if c.case not in finished or (retry_failed and _failed(finished[c.case]))]
    n_resumed = len(cases) - len(todo)
    rows_by_case: dict[str, list[dict]] = {c: r for c, r in finished.items()}
    if store is not None and finished:
        store.rewrite_csv(_ordered(cases, rows_by_case, extra=finished))  # drops a line cut by a kill
        log(f"sweep: {n_resumed} of {len(cases)} cases found finished in {out}")

    from tqdm import tqdm

    bar = tqdm(total=len(cases), initial=n_resumed, unit="case", desc=f"sweep {sc.name}", disable=not progress,
               dynamic_ncols=True, smoothing=0.05)
    if progress:
        plain_log = log

        def log(msg: str) -> None:  # lines above the bar, not through it
            with tqdm.external_write_mode():
                plain_log(msg)

    def record(spec: CaseSpec, rows: list[dict]) -> None:
        rows_by_case[spec.case] = rows
        if store is not None:
            store.add(spec.case, rows)
        if _failed(rows):
            errs = sorted({r["error"] for r in rows if r["error"]})
            log(f"sweep: case {spec.case} ({_describe(spec)}) had an error: {errs[0]}")

    lost: list[str] = []
    dash = None
    try:
        if todo:
            if store is not None:
                store.expect(c.case for c in todo)  # one manifest write for every case file to come
            lost, dash = _execute(todo, point_sc, client=client, workers=workers, cache=cache, shared=shared,
                                  record=record, bar=bar, log=log)
    finally:
        bar.close()
        if store is not None:
            store.rewrite_csv(_ordered(cases, rows_by_case, extra=rows_by_case))

    rows = _ordered(cases, rows_by_case)
    sch = schema(key_types)
    table = pa.Table.from_pylist(rows, schema=sch)
    summary_rows = summarize(rows, grid.keys, level=level)
    paired_rows = paired_differences(rows, grid.keys, reference=reference, level=level)
    summary = _stats_table(summary_rows, grid.keys, key_types, SUMMARY_COLUMNS)
    paired = _stats_table(paired_rows, grid.keys, key_types, PAIRED_COLUMNS)
    files: dict[str, Path] = {}
    if folder is not None:
        files["results"] = store.parts
        files["results_csv"] = store.csv
        files["summary"] = write_csv_atomic(folder, "summary.csv", summary_rows, summary.schema.names)
        files["paired"] = write_csv_atomic(folder, "paired.csv", paired_rows, paired.schema.names)
        files["manifest"] = out / "sweep.json"
        if figures and summary_rows:
            from .figures import write_sweep_figures

            with folder.writing_folder("figures") as tmp_dir:
                written = write_sweep_figures(tmp_dir, summary_rows, paired_rows, grid, reference=reference,
                                              level=level)
            for path in written:
                files[f"figure {path.stem}"] = out / "figures" / path.name
    failed = tuple(c.case for c in cases if c.case in rows_by_case and _failed(rows_by_case[c.case]))
    return SweepResult(scenario=sc, grid=grid, n_seeds=n, table=table, summary=summary, paired=paired,
                       n_cases=len(cases), n_run=len(todo) - len(lost), n_resumed=n_resumed, failed=failed,
                       lost=tuple(c for c in lost if c in wanted), out=out, files=files, dashboard=dash,
                       wall_time=time.perf_counter() - t_start)


def _describe(spec: CaseSpec) -> str:
    return ", ".join([*(f"{k}={v!r}" for k, v in spec.point), f"seed #{spec.seed_index}"])


def _ordered(cases: list[CaseSpec], rows_by_case: dict[str, list[dict]], extra=None) -> list[dict]:
    """Rows of ``cases`` in grid order (then those of ``extra`` cases outside the grid)."""
    out = []
    for c in cases:
        out += rows_by_case.get(c.case, [])
    if extra:
        ids = {c.case for c in cases}
        for cid in sorted(extra):
            if cid not in ids:
                out += extra[cid]
    return out


_STAT_TYPES = {"controller": pa.string(), "reference": pa.string(), "metric": pa.string(), "n": pa.int64(),
               "n_failed": pa.int64()}


def _stats_table(rows, keys, key_types, columns) -> pa.Table:
    key_schema = schema(key_types)
    fields = [key_schema.field(k) for k in keys]
    fields += [pa.field(c, _STAT_TYPES.get(c, pa.float64())) for c in columns]
    return pa.Table.from_pylist(rows, schema=pa.schema(fields))
