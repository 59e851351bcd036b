"""The results folder of a sweep, written as cases finish, so that an interrupted sweep can resume.

The folder is a :class:`scenarios.outputs.RunFolder` of kind ``"sweep"`` (lock, manifest ``run.json``
listing every file below, atomic writes, SIGINT / SIGTERM marking it ``interrupted``). Layout of ``DIR``::

    run.json                the manifest (scenarios.outputs): the sweep's identity, status, its files
    sweep.json              the base scenario (its TOML table), the varied keys and values, the seeds
    results.parquet/        a pyarrow (Parquet) dataset, one file per finished case:
        case-<id>.parquet   its rows; written to a hidden temporary name, then renamed (atomic)
    results.csv             the same rows: appended per finished case, rewritten (atomically, in grid order)
                            when the sweep ends or resumes
    summary.csv, paired.csv statistics of the current grid (:mod:`scenarios.studies.sweeps.stats`)
    figures/                J1 and J3 against each varied key (:mod:`scenarios.studies.sweeps.figures`)
    fmu/                    the plant FMUs (``run_scenario(fmu_cache=...)``; a cache keyed and checked by
                            content, written by the workers, not listed in the manifest and never removed)

``pyarrow.parquet.read_table("DIR/results.parquet")`` reads every finished case (files starting with ``.``
are skipped by pyarrow). A case file the manifest lists and that exists is the record that the case finished
(the cases to run are listed in one manifest write before they start, :meth:`SweepStore.expect`; each file is
renamed into place when its case finishes): resuming runs the grid's cases that have none, ``retry_failed``
also those with an error. A rerun of a case replaces its file. Resuming checks ``sweep.json`` and reads every
finished case file first, once (:func:`check_resume`): garbage is refused in one line naming the file, before
anything is written.

The folder belongs to one base scenario and one set of varied keys (``sweep.json``, and the identity in
``run.json``); more seeds or more values of the same keys extend it (the results files then hold every case
run in the folder, the summary and figures the current grid).
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from ...errors import ScenarioError
from ...outputs import RunFolder, listed_file, table_identity
from .cases import FIXED_COLUMNS

__all__ = ["SweepStore", "check_resume", "schema", "sweep_folder", "write_csv_atomic"]

_ARROW = {"int": pa.int64(), "float": pa.float64(), "str": pa.string(), "bool": pa.bool_()}
_CASE_DIR = "results.parquet"


def schema(key_types: dict[str, str]) -> pa.Schema:
    """The rows' schema: ``case``, the grid keys (their types ``"int"`` ...), then the fixed columns."""
    fields = [pa.field("case", pa.string())]
    fields += [pa.field(k, _ARROW[t]) for k, t in key_types.items()]
    fields += [pa.field(name, _ARROW[t]) for name, t in FIXED_COLUMNS]
    return pa.schema(fields)


def _case_names(root: Path, files) -> list[str]:
    """The listed case files among the manifest's names ``files`` that exist in ``root`` (a listed file that
    does not: a case listed before it ran, not finished)."""
    return sorted(n for n in files if n.startswith(f"{_CASE_DIR}/case-") and n.endswith(".parquet")
                  and ((root / n).exists() or (root / n).is_symlink()))


def _case_id(name: str) -> str:
    return name[len(f"{_CASE_DIR}/case-"):-len(".parquet")]


def _read_case(root: Path, name: str, sch: pa.Schema) -> list[dict]:
    """The rows of the listed case file ``name``, or a :class:`ScenarioError` naming it."""
    path = listed_file(root, name, what=f"{root / 'run.json'}: files")
    try:
        table = pq.read_table(path)
        names = table.schema.names
        rows = table.to_pylist() if names == sch.names else None  # decoding the strings may fail too
    except (OSError, ValueError, pa.ArrowException) as exc:
        raise ScenarioError(f"{path}: expected a finished case's Parquet file, got an unreadable one "
                            f"({' '.join(str(exc).split())[:200]}); remove it (its case is then run again) or "
                            "add --overwrite to start the sweep afresh") from None
    if rows is None:
        raise ScenarioError(f"{path}: expected a case's rows with the columns {sch.names}, got {names}; "
                            "remove it (its case is then run again) or add --overwrite to start the sweep afresh")
    return rows


def check_resume(root: Path, resumed, sch: pa.Schema) -> dict[str, list[dict]]:
    """Check a sweep folder before it is continued (the ``check`` of its :class:`RunFolder`): ``sweep.json``
    readable, every finished case file readable with the rows' columns. Returns the rows of each finished case
    by case id (``{}`` for a new folder, ``resumed`` None). That ``sweep.json`` is of this sweep needs no check:
    the folder is continued only when its identity (the scenario and the varied keys) is this sweep's."""
    if resumed is None:
        return {}
    path = listed_file(root, "sweep.json", what="sweep.json")
    try:
        old = json.loads(path.read_text(encoding="utf-8"))
        if not isinstance(old, dict):
            raise ValueError(f"a JSON {type(old).__name__}, not an object")
        if not isinstance(old.get("keys", []), list):
            raise ValueError(f"keys: expected a list of the varied keys, got {old.get('keys')!r}")
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise ScenarioError(f"{path}: expected the sweep's record (a JSON object with its scenario and keys), got "
                            f"an unreadable file ({' '.join(str(exc).split())[:200]}); add --overwrite to start "
                            "the sweep afresh") from None
    return {_case_id(n): _read_case(root, n, sch) for n in _case_names(root, (n for n, _ in resumed.files))}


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


class SweepFolder(RunFolder):
    """The :class:`RunFolder` of a sweep (:func:`sweep_folder`); ``finished``: the rows of the cases found
    finished when it was entered, read once by :func:`check_resume`."""

    def __init__(self, out, *, identity, overwrite: bool, sch: pa.Schema):
        super().__init__(out, kind="sweep", identity=identity, overwrite=overwrite, resume=not overwrite,
                         check=self._check_resume)
        self._schema = sch
        self.finished: dict[str, list[dict]] = {}

    def _check_resume(self, root: Path, resumed) -> None:
        self.finished = check_resume(root, resumed, self._schema)


def sweep_folder(out, manifest: dict, key_types: dict[str, str], *, name: str, overwrite: bool = False) -> SweepFolder:
    """The :class:`RunFolder` of a sweep (kind ``"sweep"``): identified by its base scenario and varied keys
    (more seeds or values continue it), resumed unless ``overwrite``, checked by :func:`check_resume`."""
    ident = table_identity(name, {"scenario": manifest["scenario"], "keys": list(manifest["keys"])},
                           file=manifest.get("path"))
    return SweepFolder(out, identity=ident, overwrite=overwrite, sch=schema(key_types))


def write_csv_atomic(folder: RunFolder, name: str, rows, columns) -> Path:
    """Write ``rows`` (dicts) as CSV with ``columns`` to the file ``name`` of ``folder``, atomically."""
    return folder.write_text(name, _csv_text(rows, columns, header=True))


class SweepStore:
    """The results of one sweep in its folder (see the module docstring).

    Parameters
    ----------
    folder : SweepFolder
        The sweep's folder (:func:`sweep_folder`), entered.
    manifest : dict
        ``{"scenario": table, "keys": [...], "values": {...}, "seeds": ...}`` of this call (``sweep.json``).
    key_types : dict of str to str
        Column type per grid key.
    """

    def __init__(self, folder: RunFolder, manifest: dict, key_types: dict[str, str]):
        self.folder = folder
        self.out = folder.root
        self.parts = folder.path(_CASE_DIR)
        self.parts.mkdir(exist_ok=True)
        self.csv = self.out / "results.csv"
        self.schema = schema(key_types)
        self.columns = self.schema.names
        folder.write_text("sweep.json", json.dumps(manifest, indent=1, sort_keys=True))

    def finished(self) -> dict[str, list[dict]]:
        """Rows of every case with a listed file that exists, by case id (those found when the folder was
        entered as :func:`check_resume` read them, the others read now)."""
        known = self.folder.finished
        return {_case_id(n): known[_case_id(n)] if _case_id(n) in known else _read_case(self.out, n, self.schema)
                for n in _case_names(self.out, self.folder.files)}

    def expect(self, cases) -> None:
        """List the files of the cases about to run, in one manifest write (:meth:`RunFolder.expect`): a finished
        case then costs no manifest write."""
        self.folder.expect(f"{_CASE_DIR}/case-{c}.parquet" for c in cases)

    def add(self, case: str, rows: list[dict]) -> None:
        """Record a finished case: its Parquet file (atomic), then its rows appended to results.csv."""
        table = pa.Table.from_pylist(rows, schema=self.schema)
        with self.folder.writing(f"{_CASE_DIR}/case-{case}.parquet") as tmp:
            pq.write_table(table, tmp)
        csv_path = self.folder.record("results.csv")
        header = not csv_path.is_file() or csv_path.stat().st_size == 0
        with open(csv_path, "a", newline="") as fh:  # one write per case
            fh.write(_csv_text(rows, self.columns, header=header))

    def rewrite_csv(self, rows: list[dict]) -> Path:
        """results.csv from ``rows`` (every finished case, in grid order), atomically."""
        return write_csv_atomic(self.folder, "results.csv", rows, self.columns)
