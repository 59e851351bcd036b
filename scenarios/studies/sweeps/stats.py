"""Statistics of a sweep over its load draws: per grid point and controller, and paired against a reference.

Both work on the rows of :mod:`scenarios.studies.sweeps.cases` (a list of dicts) and return rows (lists of
dicts, long format: one row per grid point, controller and metric). Rows with an ``error`` are left out (their
count is reported as ``n_failed``); null metrics (not applicable) are left out.

- :func:`summarize`: over the seeds of a grid point and controller, the mean, the sample standard
  deviation (``ddof = 1``) and the two-sided t confidence interval of the mean,
  ``mean +- t_{(1 + level) / 2, n - 1} s / sqrt(n)`` (Student 1908; e.g. Montgomery & Runger, *Applied
  Statistics and Probability for Engineers*, 2014, section 8.2).
- :func:`paired_differences`: per grid point, each controller minus the reference (the passive TMD by
  default) on the same draws, ``d_s = x_s - x_ref,s``: the mean of the ``d_s``, their standard deviation,
  the t interval of their mean and the two-sided p-value of the paired t test (Montgomery & Runger,
  section 10.4). The draws are shared, so the load's variance cancels in ``d_s``: the interval is much
  narrower than the difference of two unpaired intervals.

With one draw the standard deviation, the interval and the p-value are null (undefined), never NaN.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy import stats as _st

from ...errors import ScenarioError
from .cases import METRICS

__all__ = ["SUMMARY_COLUMNS", "PAIRED_COLUMNS", "paired_differences", "summarize", "t_interval"]

#: Columns of :func:`summarize` after the grid keys.
SUMMARY_COLUMNS = ("controller", "metric", "n", "n_failed", "mean", "std", "ci_low", "ci_high")
#: Columns of :func:`paired_differences` after the grid keys.
PAIRED_COLUMNS = ("controller", "reference", "metric", "n", "mean_reference", "mean", "mean_difference",
                  "std_difference", "ci_low", "ci_high", "relative_difference", "p_value")


def _level(level: float) -> float:
    if isinstance(level, bool) or not isinstance(level, int | float) or not 0 < level < 1:
        raise ScenarioError(f"level: expected a confidence level in (0, 1), got {level!r}")
    return float(level)


def t_interval(values, *, level: float = 0.95) -> dict:
    """``n``, ``mean``, ``std`` (ddof 1) and the t interval ``ci_low``, ``ci_high`` of the mean of
    ``values`` (shape (n,)); ``std`` and the interval are None for n < 2, everything but ``n`` for n = 0."""
    level = _level(level)
    x = np.asarray(values, dtype=float).reshape(-1)
    n = int(x.shape[0])
    out = {"n": n, "mean": None, "std": None, "ci_low": None, "ci_high": None}
    if n == 0:
        return out
    if not np.all(np.isfinite(x)):
        raise ScenarioError(f"values: expected finite numbers, got {x[~np.isfinite(x)][:3].tolist()}")
    mean = float(np.mean(x))
    out["mean"] = mean
    if n >= 2:
        s = float(np.std(x, ddof=1))
        half = float(_st.t.ppf(0.5 + level / 2, n - 1)) * s / math.sqrt(n)
        out.update(std=s, ci_low=mean - half, ci_high=mean + half)
    return out


def _groups(rows: Sequence[dict], keys: Sequence[str]):
    """Rows grouped by (grid point, controller), in first-appearance order."""
    out: dict[tuple, list[dict]] = {}
    for r in rows:
        out.setdefault((tuple(r[k] for k in keys), r["controller"]), []).append(r)
    return out


def _applicable(rows: Sequence[dict], metrics) -> set[tuple[str, str]]:
    """(controller, metric) pairs some row has; a controller whose rows all failed gets the metrics of the
    other controllers (every run but ``"uncontrolled"`` has criteria and a stroke)."""
    ok = {(r["controller"], m) for r in rows for m in metrics if r.get(m) is not None}
    labels = {r["controller"] for r in rows}
    seen = {lab for lab, _ in ok}
    controlled = {m for lab, m in ok if lab != "uncontrolled"}
    for lab in labels - seen - {"uncontrolled"}:
        ok |= {(lab, m) for m in controlled}
    return ok


def _check(rows, keys, metrics):
    if not isinstance(rows, Sequence) or not all(isinstance(r, dict) for r in rows):
        raise ScenarioError("rows: expected a sequence of dicts (the rows of a sweep)")
    need = {*keys, "controller", "error", "run_seed"}
    for i, r in enumerate(rows):
        missing = need - set(r)
        if missing:
            raise ScenarioError(f"rows[{i}]: expected the columns {sorted(need)}, missing {sorted(missing)}")
    bad = [m for m in metrics if m not in METRICS]
    if bad:
        raise ScenarioError(f"metrics: expected names from {', '.join(METRICS)}, got {bad}")


def summarize(rows: Sequence[dict], keys: Sequence[str] = (), *, metrics: Sequence[str] = METRICS,
              level: float = 0.95) -> list[dict]:
    """Mean, standard deviation and t interval over the seeds, per grid point, controller and metric.

    Parameters
    ----------
    rows : sequence of dict
        Rows of a sweep (:mod:`scenarios.studies.sweeps.cases`).
    keys : sequence of str
        The grid keys (columns of ``rows``).
    metrics : sequence of str
        Which per-run numbers (default all of :data:`scenarios.studies.sweeps.cases.METRICS`).
    level : float
        Confidence level of the interval.

    Returns
    -------
    list of dict
        The grid keys, then :data:`SUMMARY_COLUMNS`. A metric appears for a controller if any of its rows
        has it; a group whose draws all failed has ``n = 0`` and null statistics.
    """
    keys = tuple(keys)
    _check(rows, keys, metrics)
    level = _level(level)
    ok = _applicable(rows, metrics)
    out = []
    for (point, label), group in _groups(rows, keys).items():
        good = [r for r in group if r["error"] is None]
        for m in metrics:
            if (label, m) not in ok:
                continue
            vals = [r[m] for r in good if r[m] is not None]
            row = dict(zip(keys, point, strict=True))
            row.update(controller=label, metric=m, n_failed=len(group) - len(good))
            row.update(t_interval(vals, level=level))
            out.append({**{k: row[k] for k in keys}, **{c: row[c] for c in SUMMARY_COLUMNS}})
    return out


def paired_differences(rows: Sequence[dict], keys: Sequence[str] = (), *, reference: str = "passive",
                       metrics: Sequence[str] = METRICS, level: float = 0.95) -> list[dict]:
    """Per grid point, each controller minus ``reference`` over the same draws, with its t interval.

    Parameters
    ----------
    rows, keys, metrics, level
        As :func:`summarize`.
    reference : str
        The run label differences are taken against (default the passive TMD).

    Returns
    -------
    list of dict
        The grid keys, then :data:`PAIRED_COLUMNS`: ``n`` draws where both runs succeeded,
        ``mean_reference`` and ``mean`` (the controller's) over those draws, the mean, standard deviation
        and t interval of the per-draw differences, ``relative_difference = mean_difference /
        mean_reference`` and the paired t test's two-sided ``p_value``. Empty when no row has the
        reference label.
    """
    keys = tuple(keys)
    _check(rows, keys, metrics)
    level = _level(level)
    if not isinstance(reference, str):
        raise ScenarioError(f"reference: expected a run label, got {reference!r}")
    groups = _groups(rows, keys)
    ok = _applicable(rows, metrics)
    out = []
    for (point, label), group in groups.items():
        if label == reference or (point, reference) not in groups:
            continue
        ref = {r["run_seed"]: r for r in groups[(point, reference)] if r["error"] is None}
        for m in metrics:
            if (label, m) not in ok or (reference, m) not in ok:
                continue
            pairs = [(r[m], ref[r["run_seed"]][m]) for r in group
                     if r["error"] is None and r["run_seed"] in ref and r[m] is not None
                     and ref[r["run_seed"]][m] is not None]
            x = np.array([p[0] for p in pairs], dtype=float)
            y = np.array([p[1] for p in pairs], dtype=float)
            d = t_interval(x - y, level=level)
            row = dict(zip(keys, point, strict=True))
            mean_ref = float(np.mean(y)) if len(pairs) else None
            p = None
            if d["std"] is not None and d["std"] > 0:
                tstat = d["mean"] / (d["std"] / math.sqrt(d["n"]))
                p = float(2 * _st.t.sf(abs(tstat), d["n"] - 1))
            row.update(controller=label, reference=reference, metric=m, n=d["n"], mean_reference=mean_ref,
                       mean=float(np.mean(x)) if len(pairs) else None, mean_difference=d["mean"],
                       std_difference=d["std"], ci_low=d["ci_low"], ci_high=d["ci_high"],
                       relative_difference=(d["mean"] / mean_ref if mean_ref not in (None, 0.0) else None),
                       p_value=p)
            out.append(row)
    return out
