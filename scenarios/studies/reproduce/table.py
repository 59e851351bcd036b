"""Result tables of the paper's experiments: our mean and spread over seeds beside the paper's printed value.

An experiment (a module of :mod:`scenarios.studies.reproduce`, e.g. ``table2``, ``satmd``) returns an
:class:`ExperimentResult`: its rows (:class:`Row`: a quantity, our mean and standard deviation over the seeds,
the paper's value, the definition used), the figures it wrote and notes (what was chosen where the paper is
ambiguous). :func:`write_result` writes ``<name>.csv`` and ``<name>.md`` atomically (a temporary name in the
same folder, then ``os.replace``).
"""

from __future__ import annotations

import contextlib
import csv
import io
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ...errors import ScenarioError

__all__ = ["ExperimentResult", "Row", "format_markdown", "write_result"]

CSV_COLUMNS = ("quantity", "ours_mean", "ours_std", "ours_text", "n_seeds", "paper", "definition", "before")


@dataclass(frozen=True)
class Row:
    """One line of a result table.

    Attributes
    ----------
    quantity : str
        What is measured, e.g. ``"Lotka-Volterra prey: prediction error (MASMPC)"``.
    ours_mean, ours_std : float or None
        Our mean and sample standard deviation (``ddof = 1``; 0 for one seed) over the seeds, in the
        quantity's unit (the unit is part of ``definition``). None when the cell is only text (``ours_text``);
        over the finite seeds when some diverged (``ours_text`` says how many).
    paper : float, str or None
        The paper's printed value (a number), its claim in words, or None when the paper gives none.
    definition : str
        How the figure is computed (normalisation, time window, what is averaged).
    ours_text : str or None
        A text cell instead of numbers, e.g. ``"skipped: the LSTM baseline needs PyTorch: ..."``.
    n_seeds : int
        Seeds the mean is taken over (0 for a text cell).
    before : str or None
        The same figure from an earlier version of the package, as printed then (``ExperimentResult.before``
        says which version and draws), or None.
    values : tuple of float
        The value of every seed (:meth:`from_samples`; NaN for a diverged one), for per-seed checks.
    """

    quantity: str
    ours_mean: float | None
    ours_std: float | None
    paper: float | str | None
    definition: str
    ours_text: str | None = None
    n_seeds: int = 0
    before: str | None = None
    values: tuple[float, ...] = ()

    def __post_init__(self):
        if self.before is not None and not isinstance(self.before, str):
            raise ScenarioError(f"before of {self.quantity!r}: expected a str or None, got {self.before!r}")
        if not isinstance(self.quantity, str) or not self.quantity:
            raise ScenarioError(f"quantity: expected a non-empty str, got {self.quantity!r}")
        for name in ("ours_mean", "ours_std"):
            v = getattr(self, name)
            if self.ours_text is None or v is not None:
                if not (isinstance(v, int | float | np.floating) and math.isfinite(v)):
                    raise ScenarioError(f"{name} of {self.quantity!r}: expected a finite number (or give "
                                        f"ours_text), got {v!r}")

    @classmethod
    def from_samples(cls, quantity: str, values: Sequence[float], *, paper=None, definition: str) -> Row:
        """Mean and sample standard deviation of one value per seed.

        A seed whose value is NaN or infinite (a diverged prediction, a failed closed loop) is never averaged:
        the statistics are over the finite seeds and the cell says how many diverged (or only that, when none
        is finite).

        Raises
        ------
        ScenarioError
            No values.
        """
        arr = np.asarray(values, dtype=float).reshape(-1)
        if arr.size == 0:
            raise ScenarioError(f"values of {quantity!r}: expected at least one value per seed, got none")
        return replace(cls._from_array(quantity, arr, paper, definition), values=tuple(arr.tolist()))

    @classmethod
    def _from_array(cls, quantity: str, arr: np.ndarray, paper, definition: str) -> Row:
        finite = arr[np.isfinite(arr)]
        if finite.size == 0:
            return cls(quantity, None, None, paper, definition, ours_text=f"not finite on all {arr.size} seeds "
                       "(diverged)", n_seeds=int(arr.size))
        if finite.size < arr.size:  # the finite seeds' statistics, and how many diverged
            std = float(finite.std(ddof=1)) if finite.size > 1 else 0.0
            return cls(quantity, float(finite.mean()), std, paper, definition,
                       ours_text=f"{_num(float(finite.mean()))} ± {_num(std)} over {finite.size} seeds; not finite "
                                 f"(diverged) on {arr.size - finite.size} of {arr.size}", n_seeds=int(finite.size))
        std = float(arr.std(ddof=1)) if arr.size > 1 else 0.0
        return cls(quantity, float(arr.mean()), std, paper, definition, n_seeds=int(arr.size))

    @classmethod
    def text(cls, quantity: str, text: str, *, paper=None, definition: str) -> Row:
        """A row whose cell is text (a skipped part and its reason)."""
        return cls(quantity, None, None, paper, definition, ours_text=text)

    def ours_cell(self) -> str:
        """Our value as printed: ``mean ± std`` (4 significant digits) or the text."""
        if self.ours_text is not None:
            return self.ours_text
        if self.n_seeds == 1:
            return f"{_num(self.ours_mean)} (1 seed)"
        return f"{_num(self.ours_mean)} ± {_num(self.ours_std)}"

    def paper_cell(self) -> str:
        if self.paper is None:
            return "-"
        return self.paper if isinstance(self.paper, str) else _num(float(self.paper))


def _num(v: float) -> str:
    return f"{v:.4g}"


@dataclass(frozen=True)
class ExperimentResult:
    """What one experiment measured.

    Attributes
    ----------
    name : str
        The experiment's name (``table2``, ``noise``, ...): the stem of its files.
    rows : tuple of Row
    figures : tuple of Path
        Figures written (``<out>/<name>_*.png``).
    notes : tuple of str
        Choices made where the paper is ambiguous, what is skipped and why, caveats.
    seeds : int
        Seeds every row is averaged over.
    before : str or None
        Which earlier version and draws the rows' ``before`` cells come from (the column's header), or None.
    elapsed : float
        Wall time of the experiment, s (filled by the runner that times it; NaN when not timed).
    """

    name: str
    rows: tuple[Row, ...]
    figures: tuple[Path, ...] = ()
    notes: tuple[str, ...] = ()
    seeds: int = 1
    before: str | None = None
    elapsed: float = field(default=math.nan)

    def __post_init__(self):
        if self.before is not None and not isinstance(self.before, str):
            raise ScenarioError(f"before: expected a str (the origin of the before column) or None, got "
                                f"{self.before!r}")
        if not (isinstance(self.name, str) and self.name.replace("_", "").isalnum()):
            raise ScenarioError(f"name: expected letters, digits and '_' (a file stem), got {self.name!r}")
        object.__setattr__(self, "rows", tuple(self.rows))
        object.__setattr__(self, "figures", tuple(Path(p) for p in self.figures))
        object.__setattr__(self, "notes", tuple(self.notes))
        bad = [r for r in self.rows if not isinstance(r, Row)]
        if bad:
            raise ScenarioError(f"rows: expected Row objects, got {type(bad[0]).__name__}")

    def row(self, quantity: str) -> Row:
        """The row of ``quantity`` (exact match)."""
        for r in self.rows:
            if r.quantity == quantity:
                return r
        raise ScenarioError(f"quantity: no row {quantity!r} in {self.name}; rows are "
                            f"{', '.join(repr(r.quantity) for r in self.rows)}")


def _cell(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def format_markdown(result: ExperimentResult) -> str:
    """The experiment's table in Markdown: quantity, ours (mean ± std over the seeds), before (when the result has
    a ``before`` label), paper, definition."""
    timing = f"{result.elapsed:.1f} s" if math.isfinite(result.elapsed) else "not timed"
    lines = [f"# {result.name}", "",
             f"Seeds: {result.seeds}; wall time: {timing}. Ours: mean ± sample standard deviation over the seeds."]
    if result.before is not None:
        lines += ["", f"Before: {result.before}."]
        lines += ["", "| quantity | ours | before | paper | definition |", "|---|---|---|---|---|"]
    else:
        lines += ["", "| quantity | ours | paper | definition |", "|---|---|---|---|"]
    for r in result.rows:
        before = f" {_cell(r.before or '-')} |" if result.before is not None else ""
        lines.append(f"| {_cell(r.quantity)} | {_cell(r.ours_cell())} |{before} {_cell(r.paper_cell())} | "
                     f"{_cell(r.definition)} |")
    if result.notes:
        lines += ["", "## Notes", ""] + [f"- {' '.join(n.split())}" for n in result.notes]
    if result.figures:
        lines += ["", "## Figures", ""] + [f"- ![{p.stem}]({p.name})" for p in result.figures]
    return "\n".join(lines) + "\n"


def format_csv(result: ExperimentResult) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for r in result.rows:
        w.writerow([r.quantity, "" if r.ours_mean is None else repr(float(r.ours_mean)),
                    "" if r.ours_std is None else repr(float(r.ours_std)), r.ours_text or "", r.n_seeds,
                    "" if r.paper is None else r.paper, r.definition, r.before or ""])
    return buf.getvalue()


def atomic_write_text(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary name in the same folder and ``os.replace``."""
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.tmp-{os.getpid()}{path.suffix}")
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
    return path


def write_result(result: ExperimentResult, out) -> dict[str, Path]:
    """Write ``<out>/<name>.csv`` and ``<out>/<name>.md``; returns ``{"csv": path, "md": path}``."""
    if not isinstance(result, ExperimentResult):
        raise ScenarioError(f"result: expected an ExperimentResult, got {type(result).__name__}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    return {"csv": atomic_write_text(out / f"{result.name}.csv", format_csv(result)),
            "md": atomic_write_text(out / f"{result.name}.md", format_markdown(result))}
