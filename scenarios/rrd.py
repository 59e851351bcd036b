"""A rerun 0.41 recording (``.rrd``) of runs of a building: :func:`write_rrd` and :func:`read_rrd_entities`.

- :func:`write_rrd` writes every floor's time series sent in bulk (``send_columns``) on the ``sim_time``
  duration timeline, and a 3D view of the deflected building.
- :func:`read_rrd_entities` reads a recording back: entity path -> number of rows.

Entity paths of :func:`write_rrd` (``<label>`` is a run label; entity paths read back start with
``/``)::

    meta                                static: floor numbers, elevations (m) and units (AnyValues),
                                        a Markdown description of this layout (TextDocument)
    runs/<label>/displacement           Scalars, 76 per row (floors 1..76, m), one row per sample
    runs/<label>/acceleration           Scalars, 76 per row (absolute, m/s^2)
    runs/<label>/roof_displacement      Scalars, 1 per row: floor 76 (m)       (for comparing runs:
    runs/<label>/floor_75_acceleration  Scalars, 1 per row: floor 75 (m/s^2)    a copy of one column;
                                        on a building of n floors: floor n - 1, floor_<n-1>_acceleration)
    runs/<label>/stroke                 Scalars, 1 per row (m), if the run has it
    runs/<label>/damping                Scalars, 1 per row (N s/m), if the run has it
    runs/<label>/force                  Scalars, 76 per row (N), if the run has it
    building/<label>                    LineStrips3D, one strip per 3D frame: base + 76 floors
    building/<label>/floors             Points3D, 76 per 3D frame
    building/<label>/undeformed         static LineStrips3D: the building at rest

One entity per run and quantity with a 76-wide Scalars column (not one entity per floor): 8 entities
per run instead of over 300, and one time column per entity instead of one per floor (a per-floor
layout would repeat the 8-byte time stamps 76 times and roughly double the file). The series
carry static ``SeriesLines`` names (``floor 1`` .. ``floor 76``) and the run's colour; the roof and
floor-75 copies make the cross-run comparison of figure (a) one view in the viewer.

The 3D view puts floor ``i`` at ``(deflection_scale * x_i, y_run, z_i)`` (m, z the floor elevation),
the runs side by side at ``y_run = k * 0.25 * H`` (``H`` the roof elevation, ``k`` the run's index);
frames are decimated to one per ``every`` seconds. A default blueprint (3D view, roof displacement,
floor-75 acceleration and device signals of all runs) is stored with the recording.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ._checks import positive as _positive
from .errors import ScenarioError
from .run_record import RunRecord, check_runs, floor_heights, roof_and_below, run_colors

__all__ = ["TIMELINE", "read_rrd_entities", "write_rrd"]

#: Name of the rerun timeline (a duration, seconds).
TIMELINE = "sim_time"
#: Description stored in the recording (``/meta``, TextDocument).
_LAYOUT = """\
# masmpc run recording

- `runs/<label>/displacement`, `acceleration`, `force`: 76 scalars per row (floors 1..76),
  in m, m/s^2 (absolute) and N; `roof_displacement` (floor 76, m), `floor_75_acceleration` (m/s^2),
  `stroke` (m), `damping` (N s/m): one scalar per row. Timeline `sim_time` (s).
- `building/<label>`: the deflected building, floor i at (scale * x_i, y_run, z_i) m, with the
  displacement scale and the 3D frame interval in `meta`; `undeformed`: the building at rest.
"""


# ---------------------------------------------------------------------------------------- rerun
def _frames(time: np.ndarray, every: float) -> np.ndarray:
    """Indices of the 3D frames: the first sample in each ``every``-long bin from ``time[0]``."""
    bins = np.floor((time - time[0]) / every + 1e-9)  # tolerance: t = k * every hit exactly
    return np.unique(bins, return_index=True)[1]


def _rgb8(c) -> tuple[int, int, int]:
    return tuple(int(round(255 * v)) for v in c)


def _blueprint(runs: Sequence[RunRecord], below_leaf: str = "floor_75_acceleration"):
    import rerun.blueprint as rrb

    ts = lambda name, leaf: rrb.TimeSeriesView(  # noqa: E731
        name=name, origin="runs", contents=[f"+ runs/{r.label}/{leaf}" for r in runs]
    )
    device = [f"+ runs/{r.label}/{leaf}" for r in runs for leaf, v in (("stroke", r.stroke),
              ("damping", r.damping)) if v is not None]
    right = [ts("roof displacement [m]", "roof_displacement"),
             ts(f"{below_leaf.replace('_', ' ').replace(' acceleration', '')} acceleration [m/s²]", below_leaf)]
    if device:
        right.append(rrb.TimeSeriesView(name="device", origin="runs", contents=device))
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(name="deflected building", origin="building"),
            rrb.Vertical(*right),
            column_shares=[1, 1],
        ),
        collapse_panels=False,
    )


def write_rrd(
    path,
    runs: Sequence[RunRecord],
    *,
    heights=None,
    recording_id: str | None = None,
    application_id: str = "masmpc",
    deflection_scale: float = 100.0,
    every: float = 0.1,
    blueprint: bool = True,
) -> Path:
    """Write the runs to a rerun recording file (entity layout in the module docstring).

    Parameters
    ----------
    path : str or Path
        The ``.rrd`` file (parent directories are created; an existing file is overwritten).
    runs : sequence of RunRecord
        With distinct labels.

    Other Parameters
    ----------------
    heights : array_like, shape (76,), optional
        Floor elevations, m; default ``structures.benchmark76.floor_table()["elevation"]``.
    recording_id : str, optional
        Recording id (files with the same application and recording id merge in the viewer);
        default a random one.
    application_id : str
        Application id of the recording.
    deflection_scale : float
        Factor on the displacements in the 3D view (-): the roof moves decimetres on a 306 m tower,
        so the default 100 makes the deflected shape visible.
    every : float
        Interval between 3D frames, s (default 0.1 s, i.e. 10 Hz); the time series keep every
        sample.
    blueprint : bool
        Store a default viewer layout with the recording.

    Returns
    -------
    Path
        ``path``, complete and closed.

    Raises
    ------
    ScenarioError
        If ``path`` does not end in ``.rrd``, ``runs`` is not a non-empty sequence of RunRecord with
        distinct labels, ``heights`` is not 76 increasing elevations, ``deflection_scale`` or
        ``every`` is not positive, or an id is not a non-empty string.
    """
    import rerun as rr

    path = Path(path)
    if path.suffix != ".rrd":
        raise ScenarioError(f"path must end in '.rrd', got {str(path)!r}")
    runs = check_runs(runs)
    h = floor_heights(heights, runs)
    nf = h.size
    top, below = roof_and_below(nf)
    below_leaf = f"floor_{below + 1}_acceleration"  # floor_75_acceleration on the benchmark
    scale = _positive("deflection_scale", deflection_scale, "-")
    every = _positive("every", every, "s")
    for name, value, optional in (("application_id", application_id, False),
                                  ("recording_id", recording_id, True)):
        if not (value is None and optional) and (not isinstance(value, str) or not value):
            raise ScenarioError(f"{name} must be a non-empty string, got {value!r}")
    if not isinstance(blueprint, bool):
        raise ScenarioError(f"blueprint must be True or False, got {blueprint!r}")
    path.parent.mkdir(parents=True, exist_ok=True)
    colors = {k: _rgb8(v) for k, v in run_colors(runs).items()}
    spacing = 0.25 * float(h[-1])
    floor_names = [f"floor {i}" for i in range(1, nf + 1)]

    rec = rr.RecordingStream(application_id, recording_id=recording_id)
    try:
        rec.save(path, default_blueprint=_blueprint(runs, below_leaf) if blueprint else None)
        rec.log("meta", rr.AnyValues(
            floor=np.arange(1, nf + 1), elevation_m=h,
            units=["displacement m", "acceleration m/s^2", "stroke m", "damping N s/m", "force N",
                   "sim_time s"],
            runs=[r.label for r in runs], deflection_scale=scale, frame_interval_s=every,
        ), static=True)
        rec.log("meta", rr.TextDocument(_LAYOUT, media_type="text/markdown"), static=True)
        for k, r in enumerate(runs):
            base = f"runs/{r.label}"
            col = colors[r.label]
            index = [rr.TimeColumn(TIMELINE, duration=r.time)]
            n = r.n_samples
            wide = [("displacement", r.displacement), ("acceleration", r.acceleration), ("force", r.force)]
            for leaf, table in wide:
                if table is None:
                    continue
                rec.log(f"{base}/{leaf}", rr.SeriesLines(names=floor_names), static=True)
                rec.send_columns(f"{base}/{leaf}", indexes=index, columns=rr.Scalars.columns(
                    scalars=np.ascontiguousarray(table).reshape(-1)).partition(np.full(n, nf)))
            single = [("roof_displacement", r.displacement[:, top]), (below_leaf, r.acceleration[:, below]),
                      ("stroke", r.stroke), ("damping", r.damping)]
            for leaf, series in single:
                if series is None:
                    continue
                rec.log(f"{base}/{leaf}", rr.SeriesLines(names=[r.label], colors=[col]), static=True)
                rec.send_columns(f"{base}/{leaf}", indexes=index, columns=rr.Scalars.columns(scalars=series))

            # 3D: (scale * x_i, y_k, z_i), base point first so the strip stands on the ground
            y = k * spacing
            idx = _frames(r.time, every)
            m = idx.size
            pts = np.zeros((m, nf + 1, 3), dtype=np.float32)
            pts[:, 1:, 0] = scale * r.displacement[idx]
            pts[:, :, 1] = y
            pts[:, 1:, 2] = h
            index3 = [rr.TimeColumn(TIMELINE, duration=r.time[idx])]
            rec.log(f"building/{r.label}", rr.LineStrips3D.from_fields(
                colors=[col], labels=[r.label], radii=[0.5]), static=True)
            rec.send_columns(f"building/{r.label}", indexes=index3,
                             columns=rr.LineStrips3D.columns(strips=list(pts)))
            rec.log(f"building/{r.label}/floors", rr.Points3D.from_fields(colors=[col], radii=[1.0]),
                    static=True)
            rec.send_columns(f"building/{r.label}/floors", indexes=index3, columns=rr.Points3D.columns(
                positions=pts[:, 1:].reshape(-1, 3)).partition(np.full(m, nf)))
            rest = np.column_stack([np.zeros(nf + 1), np.full(nf + 1, y), np.r_[0.0, h]])
            rec.log(f"building/{r.label}/undeformed", rr.LineStrips3D(
                [rest], colors=[(160, 160, 160)], radii=[0.2]), static=True)
        rec.flush()
    finally:
        rec.disconnect()  # closes the file sink: footer written, file complete on return
    return path


def read_rrd_entities(path, *, static: bool = False) -> dict[str, int]:
    """Entity path -> number of rows of the first recording in a ``.rrd`` file.

    Parameters
    ----------
    path : str or Path
        A file written by :func:`write_rrd` (or any rerun 0.41 recording).

    Other Parameters
    ----------------
    static : bool
        False (default): count the rows on the timelines (one per sample or 3D frame); an entity
        with static data only maps to 0. True: count the static rows instead, as stored (one per
        static log call; the viewer shows the latest), e.g. to find the ``/meta`` entity.

    Returns
    -------
    dict of str to int
        Keys are rerun's entity paths, with a leading ``/`` (``"/runs/smpc/displacement"``);
        they include rerun's own ``/__properties``.

    Raises
    ------
    ScenarioError
        If ``path`` is not an existing file, or rerun cannot read a recording from it.
    """
    from rerun.chunk import RrdReader

    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"path must be an existing .rrd file, got {str(path)!r}")
    if not isinstance(static, bool):
        raise ScenarioError(f"static must be True or False, got {static!r}")
    try:
        chunks = RrdReader(path).stream().to_chunks()
    except (ValueError, OSError, RuntimeError) as exc:
        raise ScenarioError(f"path must be a rerun recording (.rrd), got {str(path)!r}: {exc}") from None
    out: dict[str, int] = {}
    for ch in chunks:
        out.setdefault(ch.entity_path, 0)
        if ch.is_static == static:
            out[ch.entity_path] += ch.num_rows
    return out
