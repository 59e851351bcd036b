"""The results folder of a sweep, written as cases finish, so that an interrupted sweep can resume.

Layout of ``DIR``::

    sweep.json              the base scenario (its TOML table), the varied keys and values, the seeds
    results.parquet/        a pyarrow (Parquet) dataset, one file per finished case:
        case-<id>.parquet   its rows; written to a hidden temporary name, then renamed (atomic)
    results.csv             the same rows: appended per finished case, rewritten (atomically, in grid order)
                            when the sweep ends or resumes
    summary.csv, paired.csv statistics of the current grid (:mod:`scenarios.studies.sweeps.stats`)
    figures/                J1 and J3 against each varied key (:mod:`scenarios.studies.sweeps.figures`)
    fmu/                    the plant FMUs (``run_scenario(fmu_cache=...)``)

``pyarrow.parquet.read_table("DIR/results.parquet")`` reads every finished case (files starting with ``.``
are skipped by pyarrow). A case file is the record that the case finished: resuming runs the grid's
cases that have none, ``retry_failed`` also those with an error. A rerun of a case replaces its file.

The folder belongs to one base scenario and one set of varied keys (``sweep.json``); more seeds or more
values of the same keys extend it (the results files then hold every case run in the folder, the summary
and figures the current grid).
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import threading
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from ...errors import ScenarioError
from ...outputs import MANIFEST, remove_run
from .cases import FIXED_COLUMNS

__all__ = ["SweepStore", "schema", "write_csv_atomic"]

_ARROW = {"int": pa.int64(), "float": pa.float64(), "str": pa.string(), "bool": pa.bool_()}


def schema(key_types: dict[str, str]) -> pa.Schema:
    """The rows' schema: ``case``, the grid keys (their types ``"int"`` ...), then the fixed columns."""
    fields = [pa.field("case", pa.string())]
    fields += [pa.field(k, _ARROW[t]) for k, t in key_types.items()]
    fields += [pa.field(name, _ARROW[t]) for name, t in FIXED_COLUMNS]
    return pa.schema(fields)


def _canon(table) -> str:
    return json.dumps(table, sort_keys=True, default=str)


def _tmp(path: Path) -> Path:
    return path.with_name(f".{path.name}.{os.getpid()}-{threading.get_ident()}.tmp")


def _remove_sweep(out: Path) -> None:
    """Remove the files a sweep wrote into ``out`` (its cases, CSV files, figures and sweep.json; not the FMU
    cache ``fmu/``, which is keyed by content and stays valid), then its subfolders if empty."""
    parts, figs = out / "results.parquet", out / "figures"
    doomed = [out / n for n in ("results.csv", "summary.csv", "paired.csv")]
    if parts.is_dir():
        doomed += [p for p in parts.iterdir() if p.name.startswith(("case-", ".case-"))]
    if figs.is_dir():
        doomed += list(figs.glob("J1_J3_vs_*.png"))
    doomed += [p for p in out.iterdir() if p.name.startswith(".") and p.name.endswith(".tmp")]
    for p in doomed:
        if p.is_file():
            p.unlink()
    (out / "sweep.json").unlink()
    for d in (parts, figs):
        with contextlib.suppress(OSError):  # absent or holding other files: kept
            d.rmdir()


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)  # round-trips exactly
    return str(v)


def _csv_text(rows, columns, *, header: bool) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    if header:
        w.writerow(columns)
    for r in rows:
        w.writerow([_cell(r.get(c)) for c in columns])
    return buf.getvalue()


def write_csv_atomic(path: Path, rows, columns) -> Path:
    """Write ``rows`` (dicts) as CSV with ``columns`` to a temporary file, then rename it to ``path``."""
    tmp = _tmp(path)
    tmp.write_text(_csv_text(rows, columns, header=True))
    os.replace(tmp, path)
    return path


class SweepStore:
    """The results folder of one sweep (see the module docstring).

    Parameters
    ----------
    out : path-like
        The folder (created).
    manifest : dict
        ``{"scenario": table, "keys": [...], "values": {...}, "seeds": ...}`` of this call.
    key_types : dict of str to str
        Column type per grid key.
    overwrite : bool
        Remove the results of the sweep (or run) found in ``out`` first, instead of resuming it (or refusing
        a sweep of another scenario or other keys, or a run's folder).
    """

    def __init__(self, out, manifest: dict, key_types: dict[str, str], *, overwrite: bool = False):
        self.out = Path(out)
        if self.out.exists() and not self.out.is_dir():
            raise ScenarioError(f"out: expected a folder, got the file {self.out}")
        self.parts = self.out / "results.parquet"
        self.csv = self.out / "results.csv"
        self.schema = schema(key_types)
        self.columns = self.schema.names
        path = self.out / "sweep.json"
        if (self.out / MANIFEST).is_file():  # a run's folder (scenarios.outputs)
            if not overwrite:
                raise ScenarioError(f"out: {self.out} holds a run (its {MANIFEST}), not a sweep; choose another "
                                    "folder or add --overwrite (overwrite=True) to remove that run's files first")
            remove_run(self.out)
        if path.is_file() and overwrite:
            _remove_sweep(self.out)
        if path.is_file():
            old = json.loads(path.read_text())
            if _canon(old.get("scenario")) != _canon(manifest["scenario"]):
                raise ScenarioError(f"out: {self.out} holds a sweep of another scenario (its sweep.json differs "
                                    f"from this scenario's table); choose another folder or add --overwrite "
                                    "(overwrite=True) to remove that sweep's results first")
            if list(old.get("keys", [])) != list(manifest["keys"]):
                raise ScenarioError(f"out: {self.out} holds a sweep over the keys {old.get('keys')}, this one "
                                    f"varies {manifest['keys']}; choose another folder or add --overwrite "
                                    "(overwrite=True) to remove that sweep's results first")
        self.parts.mkdir(parents=True, exist_ok=True)
        tmp = _tmp(path)
        tmp.write_text(json.dumps(manifest, indent=1, sort_keys=True))
        os.replace(tmp, path)

    def _file(self, case: str) -> Path:
        return self.parts / f"case-{case}.parquet"

    def finished(self) -> dict[str, list[dict]]:
        """Rows of every case with a file, by case id."""
        out = {}
        for f in sorted(self.parts.glob("case-*.parquet")):
            rows = pq.read_table(f).to_pylist()
            out[f.stem[len("case-"):]] = rows
        return out

    def add(self, case: str, rows: list[dict]) -> None:
        """Record a finished case: its Parquet file (atomic), then its rows appended to results.csv."""
        table = pa.Table.from_pylist(rows, schema=self.schema)
        path = self._file(case)
        tmp = _tmp(path)
        pq.write_table(table, tmp)
        os.replace(tmp, path)
        header = not self.csv.is_file() or self.csv.stat().st_size == 0
        with open(self.csv, "a", newline="") as fh:  # one write per case
            fh.write(_csv_text(rows, self.columns, header=header))

    def rewrite_csv(self, rows: list[dict]) -> Path:
        """results.csv from ``rows`` (every finished case, in grid order), atomically."""
        return write_csv_atomic(self.csv, rows, self.columns)
