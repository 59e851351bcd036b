"""Figures (matplotlib) and a rerun recording (``.rrd``) of runs of the 76-storey benchmark building.

One :class:`RunRecord` holds one simulation run: a label (``"uncontrolled"``, ``"passive"``,
``"groundhook"``, ``"smpc"``, ...), its time vector and its floor displacements and absolute
accelerations, optionally the TMD stroke, the damping command and the wind forces. Build one from
arrays or from a simulation with :meth:`RunRecord.from_plant_response`.

- :func:`write_figures` writes PNG figures (time histories, RMS/peak profiles over height, the device
  signals, the criteria J1..J4, J7..J10). It draws on :class:`matplotlib.figure.Figure` objects with
  the Agg canvas, never through ``pyplot``: importing or calling this module changes no global
  matplotlib state (backend, open figures).
- :func:`write_rrd` and :func:`read_rrd_entities` (the rerun recording) live in :mod:`scenarios.rrd` and
  are re-exported here; :class:`RunRecord` in :mod:`scenarios.run_record`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from ._checks import non_negative as _non_negative
from ._checks import positive as _positive
from .criteria import BenchmarkCriteria
from .errors import ScenarioError
from .rrd import TIMELINE, read_rrd_entities, write_rrd
from .run_record import RunRecord, check_runs, floor_heights, roof_and_below, run_colors

__all__ = [
    "DEVICE_WINDOW",
    "FIGURE_NAMES",
    "RunRecord",
    "TIMELINE",
    "command_statistics",
    "read_rrd_entities",
    "write_figures",
    "write_rrd",
]

#: File stems of :func:`write_figures`, in the order they are returned (device and criteria only
#: when there is something to show).
FIGURE_NAMES = ("time_histories", "profiles", "device", "criteria")
#: Criteria shown by the bar chart (the dimensionless response ratios; J5/J11 and J6/J12 are device
#: quantities with other scales).
_BAR_CRITERIA = ("J1", "J2", "J3", "J4", "J7", "J8", "J9", "J10")

DEVICE_WINDOW = 20.0  # s: the device figure's readable window (the last seconds of the runs)


def command_statistics(runs: Sequence[RunRecord]) -> list[str]:
    """One line per run with a damping command: the time at the smallest and the largest damping any of the
    runs commands (the device's bounds when a law reaches them; 0.1 % of the range counts as at it), the
    switching rate (changes of more than 1 % of the range per second) and the mean (kN s/m); a constant
    command is said so."""
    vals = [np.asarray(r.damping, dtype=float) for r in runs]
    lo, hi = min(float(v.min()) for v in vals), max(float(v.max()) for v in vals)
    span = hi - lo
    lines = []
    for r, v in zip(runs, vals, strict=True):
        if span <= 0 or np.ptp(v) <= 1e-9 * max(span, abs(hi)):
            lines.append(f"{r.label[:12]:<12s} constant {v[0] / 1e3:.1f} kN s/m")
            continue
        dt = float(np.mean(np.diff(r.time))) if r.time.size > 1 else 1.0
        at_lo, at_hi = np.mean(v <= lo + 1e-3 * span), np.mean(v >= hi - 1e-3 * span)
        rate = np.count_nonzero(np.abs(np.diff(v)) > 1e-2 * span) / max(dt * (v.size - 1), dt)
        lines.append(f"{r.label[:12]:<12s} at min {100 * at_lo:4.1f} %, at max {100 * at_hi:4.1f} %, "
                     f"{rate:5.2f} switches/s, mean {np.mean(v) / 1e3:.1f} kN s/m")
    return lines


def _new_figure(nrows: int, ncols: int, size: tuple[float, float]):
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False)
    return fig, axes


def _save(fig, path: Path, dpi: float) -> Path:
    try:
        fig.savefig(path, dpi=dpi, format="png")
    finally:
        fig.clear()  # the Figure is not registered with pyplot; clearing frees its artists now
    return path


def write_figures(
    out_dir,
    runs: Sequence[RunRecord],
    *,
    criteria: Mapping[str, BenchmarkCriteria] | None = None,
    heights=None,
    skip: float = 0.0,
    dpi: float = 120,
) -> list[Path]:
    """Write PNG figures of the runs to ``out_dir`` (created if missing).

    Files (stems in :data:`FIGURE_NAMES`), in this order:

    - ``time_histories.png``: roof (floor 76) displacement and floor-75 acceleration over time,
      all runs overlaid;
    - ``profiles.png``: RMS and peak displacement and acceleration of every floor over the floor
      elevation, all runs (after ``skip``);
    - ``device.png``: damping command and stroke over time of the runs that have them (only when
      one does): the whole run beside its last :data:`DEVICE_WINDOW` seconds (a switching command reads as
      a solid block over minutes), and per run the command's statistics (:func:`command_statistics`);
    - ``criteria.png``: grouped bars of J1..J4 and J7..J10 per controlled run, with the
      uncontrolled level 1 marked (only with ``criteria``).

    Parameters
    ----------
    out_dir : str or Path
        Directory for the files; existing files of the same names are overwritten.
    runs : sequence of RunRecord
        With distinct labels; colours follow the order.

    Other Parameters
    ----------------
    criteria : mapping of str to BenchmarkCriteria, optional
        Criteria of each controlled run, by label (e.g. ``{"smpc": benchmark_criteria(...)}``).
    heights : array_like, shape (76,), optional
        Floor elevations, m; default ``structures.benchmark76.floor_table()["elevation"]``.
    skip : float
        Seconds at the start of each run left out of the RMS and peak profiles (the run starts
        from rest); the time histories show everything.
    dpi : float
        Resolution of the PNG files, dots per inch.

    Returns
    -------
    list of Path
        The files written.

    Raises
    ------
    ScenarioError
        If ``runs`` is not a non-empty sequence of RunRecord with distinct labels, ``criteria`` is
        not a non-empty mapping of labels to BenchmarkCriteria, ``heights`` is not 76 increasing
        elevations, ``skip`` leaves no sample of a run, or ``dpi`` is not positive.
    """
    runs = check_runs(runs)
    h = floor_heights(heights, runs)
    top, below = roof_and_below(h.size)
    skip = _non_negative("skip", skip, "s")
    dpi = _positive("dpi", dpi, "dots per inch")
    if criteria is not None:
        if not isinstance(criteria, Mapping) or len(criteria) == 0:
            raise ScenarioError(
                f"criteria must be a non-empty mapping of run label to BenchmarkCriteria, got "
                f"{type(criteria).__name__}" + (" (empty)" if isinstance(criteria, Mapping) else "")
            )
        for k, v in criteria.items():
            if not isinstance(v, BenchmarkCriteria):
                raise ScenarioError(f"criteria[{k!r}] must be a BenchmarkCriteria, got {type(v).__name__}")
    windows = {}
    for r in runs:
        keep = r.time >= r.time[0] + skip - 1e-9  # tolerance: skip given as a multiple of dt
        if not keep.any():
            raise ScenarioError(
                f"skip must leave at least one sample of run {r.label!r}: expected less than "
                f"{r.time[-1] - r.time[0]:.6g} s, got {skip:g} s"
            )
        windows[r.label] = keep
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    colors = run_colors(runs)
    paths = []

    # (a) time histories
    fig, ax = _new_figure(2, 1, (9.0, 6.0))
    for r in runs:
        ax[0, 0].plot(r.time, r.displacement[:, top], lw=0.8, color=colors[r.label], label=r.label)
        ax[1, 0].plot(r.time, r.acceleration[:, below], lw=0.8, color=colors[r.label], label=r.label)
    ax[0, 0].set(title=f"Roof (floor {top + 1}) displacement", ylabel=f"displacement x_{top + 1} [m]")
    ax[1, 0].set(title=f"Floor {below + 1} absolute acceleration", xlabel="time [s]",
                 ylabel=f"acceleration a_{below + 1} [m/s²]")
    for a in ax[:, 0]:
        a.grid(True, alpha=0.3)
        a.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize="small")
    paths.append(_save(fig, out / f"{FIGURE_NAMES[0]}.png", dpi))

    # (b) RMS and peak profiles over height
    fig, ax = _new_figure(2, 2, (9.0, 8.0))
    panels = (
        (ax[0, 0], "displacement", "rms", "RMS displacement [m]"),
        (ax[0, 1], "displacement", "peak", "peak displacement [m]"),
        (ax[1, 0], "acceleration", "rms", "RMS acceleration [m/s²]"),
        (ax[1, 1], "acceleration", "peak", "peak acceleration [m/s²]"),
    )
    for a, kind, stat, xlabel in panels:
        for r in runs:
            v = getattr(r, kind)[windows[r.label]]
            prof = np.sqrt(np.mean(v**2, axis=0)) if stat == "rms" else np.max(np.abs(v), axis=0)
            a.plot(prof, h, marker=".", ms=3, lw=1.0, color=colors[r.label], label=r.label)
        a.set(xlabel=xlabel, ylabel="floor elevation [m]", title=f"{stat.upper() if stat == 'rms' else 'Peak'} "
              f"{kind}")
        a.set_xlim(left=0)
        a.grid(True, alpha=0.3)
        a.legend(loc="lower right", fontsize="small")
    fig.suptitle(f"Response profiles over height (first {skip:g} s left out)")
    paths.append(_save(fig, out / f"{FIGURE_NAMES[1]}.png", dpi))

    # (c) device signals: the whole run, a window one can read, the command's statistics
    dev = [r for r in runs if r.damping is not None or r.stroke is not None]
    if dev:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(13.0, 8.0), layout="constrained")
        grid = fig.add_gridspec(3, 2, height_ratios=(1.0, 1.0, 0.32), width_ratios=(1.0, 1.0))
        ax = np.array([[fig.add_subplot(grid[i, j]) for j in range(2)] for i in range(2)])
        t_end = max(float(r.time[-1]) for r in dev)
        t_win = max(0.0, t_end - DEVICE_WINDOW)
        for r in dev:
            win = r.time >= t_win - 1e-9
            for row, sig in ((0, r.damping), (1, r.stroke)):
                if sig is None:
                    continue
                ax[row, 0].plot(r.time, sig, lw=0.5, alpha=0.8, color=colors[r.label], label=r.label)
                ax[row, 1].plot(r.time[win], sig[win], lw=1.0, color=colors[r.label], label=r.label,
                                drawstyle="steps-post" if row == 0 else "default")
        ax[0, 0].set(title="Damping command of the semi-active TMD", ylabel="damping c [N s/m]")
        ax[0, 1].set(title=f"the last {t_end - t_win:g} s")
        ax[1, 0].set(title="TMD stroke (TMD minus its floor)", xlabel="time [s]", ylabel="stroke [m]")
        ax[1, 1].set(title=f"the last {t_end - t_win:g} s", xlabel="time [s]")
        for a in ax.ravel():
            a.grid(True, alpha=0.3)
        ax[0, 0].axvspan(t_win, t_end, color="0.85", zorder=0)
        ax[1, 0].axvspan(t_win, t_end, color="0.85", zorder=0)
        if ax[0, 1].get_lines():
            ax[0, 1].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
        text = fig.add_subplot(grid[2, :])
        text.axis("off")
        stats = [r for r in dev if r.damping is not None]
        if stats:
            text.text(0.0, 1.0, f"damping command over the whole run (0 to {t_end:g} s)\n"
                      + "\n".join(command_statistics(stats)), va="top", ha="left", fontsize="small",
                      family="monospace", transform=text.transAxes)
        paths.append(_save(fig, out / f"{FIGURE_NAMES[2]}.png", dpi))

    # (d) criteria
    if criteria is not None:
        fig, ax = _new_figure(1, 1, (9.0, 4.5))
        a = ax[0, 0]
        labels = list(criteria)
        width = 0.8 / len(labels)
        x = np.arange(len(_BAR_CRITERIA))
        palette = run_colors(runs, extra=[s for s in labels if s not in colors])
        for j, lab in enumerate(labels):
            vals = [getattr(criteria[lab], k) for k in _BAR_CRITERIA]
            a.bar(x - 0.4 + (j + 0.5) * width, vals, width, label=lab, color=palette.get(lab))
        a.axhline(1.0, color="k", lw=0.8, ls="--", label="uncontrolled")
        top = max([1.0] + [getattr(criteria[lab], k) for lab in labels for k in _BAR_CRITERIA])
        a.set_ylim(0.0, 1.25 * top)  # head room for the legend above the uncontrolled line
        a.set_xticks(x, _BAR_CRITERIA)
        a.set(ylabel="ratio to uncontrolled [-]", title="Benchmark criteria (RMS: J1-J4, peak: J7-J10)")
        a.grid(True, axis="y", alpha=0.3)
        a.legend(fontsize="small", ncols=min(len(labels) + 1, 5))
        paths.append(_save(fig, out / f"{FIGURE_NAMES[3]}.png", dpi))
    return paths
