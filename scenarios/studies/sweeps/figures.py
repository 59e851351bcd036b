"""Figures of a sweep: J1 and J3 against each varied key, with the confidence bands over the load draws.

One figure per varied key and per combination of the other keys' values: the top row shows the mean of
J1 and J3 over the draws per controller with its t interval as a band
(:func:`scenarios.studies.sweeps.stats.summarize`), the bottom row the paired difference of each controller
against the reference (the passive TMD) with its interval
(:func:`~scenarios.studies.sweeps.stats.paired_differences`); a dashed line marks zero.
Values that are not numbers (e.g. ``building.source``) are placed at equal spacing. Without a varied key
one figure shows the controllers side by side with error bars.

Like :mod:`scenarios.report` it draws on :class:`matplotlib.figure.Figure` objects, never through
``pyplot``: no global matplotlib state changes.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .grid import Grid

__all__ = ["sweep_figures", "write_sweep_figures"]

_SHOWN = ("J1", "J3")


def _colors(labels: Sequence[str]) -> dict[str, tuple[float, float, float]]:
    from matplotlib import colormaps

    cmap = colormaps["tab10"]
    return {s: tuple(float(c) for c in cmap(i % 10)[:3]) for i, s in enumerate(labels)}


def _safe(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.=\-]+", "_", text)


def _axis(values) -> tuple[np.ndarray, list[str] | None]:
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
        return np.asarray(values, dtype=float), None
    return np.arange(len(values), dtype=float), [str(v) for v in values]


def _select(rows, where: dict) -> list[dict]:
    return [r for r in rows if all(r[k] == v for k, v in where.items())]


def _series(ax, rows, key, xs_values, label, metric, color, *, value="mean"):
    x_all, ticks = _axis(xs_values)
    pos = {v: x for v, x in zip(xs_values, x_all, strict=True)}
    pts = sorted(((pos[r[key]], r) for r in rows if r["controller"] == label and r["metric"] == metric
                  and r[value] is not None), key=lambda p: p[0])
    if not pts:
        return False
    x = np.array([p[0] for p in pts])
    y = np.array([p[1][value] for p in pts])
    ax.plot(x, y, "o-", color=color, label=label, lw=1.5, ms=4)
    band = [(p[0], p[1]["ci_low"], p[1]["ci_high"]) for p in pts if p[1]["ci_low"] is not None]
    if band:
        b = np.array(band)
        ax.fill_between(b[:, 0], b[:, 1], b[:, 2], color=color, alpha=0.2, lw=0)
    if ticks is not None:
        ax.set_xticks(x_all, ticks)
    return True


def _figure(nrows: int, size):
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    return fig, fig.subplots(nrows, len(_SHOWN), squeeze=False)


def _vs_key(summary, paired, grid: Grid, key: str, where: dict, reference: str, colors, level: float):
    xs = list(grid.values[grid.keys.index(key)])
    s_rows, p_rows = _select(summary, where), _select(paired, where)
    nrows = 2 if p_rows else 1
    fig, axes = _figure(nrows, (10, 3.6 * nrows))
    for j, metric in enumerate(_SHOWN):
        ax = axes[0, j]
        for label in colors:
            _series(ax, s_rows, key, xs, label, metric, colors[label])
        ax.set(xlabel=key, ylabel=f"{metric} (mean, {100 * level:g} % band)", title=metric)
        ax.grid(alpha=0.3)
        if nrows == 2:
            ax2 = axes[1, j]
            for label in colors:
                if label != reference:
                    _series(ax2, p_rows, key, xs, label, metric, colors[label], value="mean_difference")
            ax2.axhline(0.0, color="k", lw=0.8, ls="--")
            ax2.set(xlabel=key, ylabel=f"{metric} - {metric}({reference})", title=f"{metric}: paired difference "
                    f"against {reference}")
            ax2.grid(alpha=0.3)
    for ax in axes.ravel():
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    held = ", ".join(f"{k} = {v!r}" for k, v in where.items())
    fig.suptitle(f"J1 and J3 against {key}" + (f" ({held})" if held else ""))
    return fig


def _by_controller(summary, paired, reference: str, colors, level: float):
    nrows = 2 if paired else 1
    fig, axes = _figure(nrows, (10, 3.6 * nrows))
    labels = [lab for lab in colors if any(r["controller"] == lab and r["metric"] in _SHOWN for r in summary)]
    for j, metric in enumerate(_SHOWN):
        panels = [(axes[0, j], summary, "mean", labels, metric)]
        if nrows == 2:
            panels.append((axes[1, j], paired, "mean_difference", [lab for lab in labels if lab != reference],
                           f"{metric} - {metric}({reference})"))
        for ax, rows, value, labs, ylabel in panels:
            for i, lab in enumerate(labs):
                r = next((r for r in rows if r["controller"] == lab and r["metric"] == metric), None)
                if r is None or r[value] is None:
                    continue
                err = None if r["ci_low"] is None else [[r[value] - r["ci_low"]], [r["ci_high"] - r[value]]]
                ax.errorbar([i], [r[value]], yerr=err, fmt="o", color=colors[lab], capsize=4)
            ax.set_xticks(range(len(labs)), labs)
            ax.set(ylabel=ylabel, title=metric if value == "mean" else f"{metric}: paired difference")
            ax.grid(alpha=0.3)
            if value != "mean":
                ax.axhline(0.0, color="k", lw=0.8, ls="--")
    fig.suptitle(f"J1 and J3 per controller (mean and {100 * level:g} % interval over the draws)")
    return fig


def sweep_figures(summary: Sequence[dict], paired: Sequence[dict], grid: Grid, *,
                  reference: str = "passive", level: float = 0.95) -> dict[str, object]:
    """The figures of a sweep as ``{file stem: matplotlib.figure.Figure}`` (see the module docstring).

    Parameters
    ----------
    summary, paired : sequence of dict
        Rows of :func:`scenarios.studies.sweeps.stats.summarize` and
        :func:`~scenarios.studies.sweeps.stats.paired_differences`.
    grid : Grid
    reference : str
        The paired differences' reference label.
    level : float
        The intervals' confidence level (for the labels).
    """
    labels = list(dict.fromkeys(r["controller"] for r in summary if r["metric"] in _SHOWN))
    colors = _colors(labels)
    out: dict[str, object] = {}
    if not grid.keys:
        out["J1_J3_by_controller"] = _by_controller(summary, paired, reference, colors, level)
        return out
    for key in grid.keys:
        others = [k for k in grid.keys if k != key]
        combos = list(dict.fromkeys(tuple(r[k] for k in others) for r in summary))
        for combo in combos:
            where = dict(zip(others, combo, strict=True))
            stem = "J1_J3_vs_" + _safe(key) + "".join(f"__{_safe(k)}={_safe(str(v))}" for k, v in where.items())
            out[stem] = _vs_key(summary, paired, grid, key, where, reference, colors, level)
    return out


def write_sweep_figures(out_dir, summary: Sequence[dict], paired: Sequence[dict], grid: Grid, *,
                        reference: str = "passive", level: float = 0.95, dpi: float = 110) -> list[Path]:
    """Write :func:`sweep_figures` as PNG files into ``out_dir``; returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for stem, fig in sweep_figures(summary, paired, grid, reference=reference, level=level).items():
        path = out / f"{stem}.png"
        try:
            fig.savefig(path, dpi=dpi, format="png")
        finally:
            fig.clear()
        paths.append(path)
    return paths
