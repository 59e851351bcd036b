"""Figures of the reproduced experiments (matplotlib, Agg), each written atomically to ``<out>/<name>_*.png``.

- :func:`table2_figure`: per system, the prediction (true path, identified SDE and LSTM under the same noise)
  and the control stage on the true system (the paper's Figs. 3 and 5).
- :func:`noise_figure`: support errors and prediction / control errors against the noise level (Fig. 6).
- :func:`closed_loop_figure`: states against the set point and the command (Fig. 7).
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

import numpy as np

__all__ = ["closed_loop_figure", "noise_figure", "pyplot", "save_figure", "table2_figure"]


def pyplot():
    """``matplotlib.pyplot``, imported on first use, with the Agg backend selected (a failure to switch is
    ignored)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: Path) -> Path:
    """Write ``fig`` as a PNG (110 dpi) to ``path`` atomically (a temporary file beside it, then renamed), close
    the figure and return ``path``."""
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.tmp-{os.getpid()}{path.suffix}")
    try:
        fig.savefig(tmp, dpi=110, format="png")
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        pyplot().close(fig)
    return path


def table2_figure(setup, run: dict, lstm_run: dict | None, path) -> Path:
    """Prediction (left) and control (right) of one seed, one row per state."""
    plt = pyplot()
    m = len(setup.states)
    fig, axes = plt.subplots(m, 2, figsize=(12, 2.4 * m), squeeze=False, constrained_layout=True)
    true_p, id_p = run["true_paths"][0], run["id_paths"][0]
    t = np.arange(true_p.shape[0]) * setup.prediction_dt
    res = run["closed_loop"]
    for i, st in enumerate(setup.states):
        ax = axes[i, 0]
        ax.plot(t, true_p[:, i], color="k", lw=0.9, label="true system")
        ax.plot(t, id_p[:, i], color="C0", lw=0.9, ls="--", label="identified SDE (same noise)")
        if lstm_run is not None:
            ax.plot(lstm_run["pred_t"], lstm_run["pred_paths"][0][:, i], color="C3", lw=0.9, ls=":", label="LSTM")
        ax.set_ylabel(st)
        ax = axes[i, 1]
        ax.plot(res.t, res.x[:, i], color="C0", lw=0.9, label="MASMPC on the true system")
        if lstm_run is not None:
            lr = lstm_run["closed_loop"]
            ax.plot(lr.t, lr.x[:, i], color="C3", lw=0.9, label="LSTM-MPC")
        ax.axhline(setup.reference[i], color="k", ls=":", lw=0.8, label="reference")
        ax.axvspan(0, setup.settle_time, color="0.9", zorder=-1)
    axes[0, 0].set_title(f"{setup.label}: prediction from X(0) (seed 0)")
    axes[0, 1].set_title("control stage (grey: left out of the control error)")
    axes[-1, 0].set_xlabel("t (s)")
    axes[-1, 1].set_xlabel("t from the start of control (s)")
    axes[0, 0].legend(fontsize=7, loc="upper right")
    axes[0, 1].legend(fontsize=7, loc="upper right")
    return save_figure(fig, path)


def noise_figure(setup, results: dict, path) -> Path:
    """FP/FN, relative prediction error and control error against the noise level (mean +- std over the seeds
    whose value is finite)."""
    plt = pyplot()
    levels = np.array(sorted(results))
    fig, axes = plt.subplots(1, 3, figsize=(14, 3.6), constrained_layout=True)

    def stat(key, i=None):
        vals = [[r[key] if i is None else r[key][i] for r in results[p]] for p in levels]
        with np.errstate(invalid="ignore"):  # a level where every seed diverged has no point
            return (np.array([np.nanmean(v) if np.isfinite(v).any() else np.nan for v in vals]),
                    np.array([np.nanstd(v) if np.isfinite(v).any() else np.nan for v in vals]))

    for key, label in (("fp", "false positives"), ("fn", "false negatives")):
        mu, sd = stat(key)
        axes[0].errorbar(levels, mu, yerr=sd, marker="o", capsize=3, label=label)
    axes[0].set_ylabel("drift terms")
    axes[0].set_title("support found")
    for col, key, title in ((1, "pred", "relative prediction error"), (2, "ctrl", "control error |x - r|")):
        for i, st in enumerate(setup.states):
            mu, sd = stat(key, i)
            axes[col].errorbar(levels, mu, yerr=sd, marker="o", capsize=3, label=st)
        axes[col].set_title(title)
        axes[col].set_yscale("log")
    for ax in axes:
        ax.axvline(15.0, color="k", ls=":", lw=0.8)
        ax.set_xlabel("measurement noise (% of the state's std)")
        ax.legend(fontsize=8)
    fig.suptitle(f"{setup.label}: noise study (dotted: the paper's 15 % claim), mean +- std over seeds")
    return save_figure(fig, path)


def closed_loop_figure(setup, runs: dict, path, *, title: str) -> Path:
    """States and set point (one panel per state) and the command, for one or more closed-loop runs."""
    plt = pyplot()
    m = len(setup.states)
    fig, axes = plt.subplots(m + 1, 1, figsize=(10, 2.2 * (m + 1)), sharex=True, constrained_layout=True)
    for n, (label, res) in enumerate(runs.items()):
        for i in range(m):
            axes[i].plot(res.t, res.x[:, i], color=f"C{n}", lw=0.9, label=label)
            if n == 0:
                axes[i].step(res.t[:-1], res.reference[:, i], where="post", color="k", ls=":", lw=0.9,
                             label="set point")
        axes[m].step(res.t[:-1], res.u[:, 0], where="post", color=f"C{n}", lw=0.8, label=label)
    for i, st in enumerate(setup.states):
        axes[i].set_ylabel(st)
    axes[m].set_ylabel("u (acting)")
    axes[m].set_xlabel("t (s)")
    axes[0].legend(fontsize=8)
    axes[0].set_title(title)
    return save_figure(fig, path)
