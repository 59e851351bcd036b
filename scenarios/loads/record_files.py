"""Recorded load files: reading accelerograms and floor forces, and resampling them to the scenario's step.

Files (the kinds of :mod:`scenarios.loads.records` read them):

* accelerograms: CSV (``.csv`` / ``.txt``, two columns, time (s) and acceleration in ``units`` ``"m/s2"``
  (or ``"m/s^2"``) or ``"g"``) or PEER NGA ``.AT2`` (four header lines: database, event / station, units
  "... IN UNITS OF G", and ``NPTS= n, DT= dt SEC``, the older ``n dt NPTS, DT`` form read too; then the ``n``
  values in g, several per line; sample ``i`` at ``i dt``);
* floor forces, one column per floor, floor 1 first: CSV (a time column (s) then one column per floor), or
  ``.npz`` (``numpy.savez``) / MATLAB ``.mat`` (v4-v7, ``scipy.io.loadmat``; v7.3 files are HDF5 and need
  ``save -v7``) with named arrays ``time`` (n,) and ``force`` (n, n_floors), in ``units`` ``"N"`` or ``"kN"``.

CSV files: values separated by commas, semicolons, tabs or spaces; blank lines and lines starting with
``#`` are skipped; the first remaining line may be a header (any non-numeric field). Every row must have
the same number of values, all finite decimal numbers (not ``3_5``, which Python's ``float`` reads as 35);
the time column must increase strictly. Arrays of ``.npz`` / ``.mat`` files must be real numbers (complex
ones are refused, not cast); their shapes are read from the headers before they are loaded. Every record is
bounded: at most :data:`MAX_RECORD_SAMPLES` samples per channel read or processed by the resampling (the
``max_samples`` key of a recorded load raises it). Errors name the file and
the line (CSV, AT2) or the array and index (npz, mat).

Resampling to the scenario grid ``t_k = k dt`` (:func:`resample`), the record's time axis shifted by
``delay`` (s; its first sample must not fall before t = 0; zero before the first and after the last sample,
a record longer than the run is cut):

1. a record with non-uniform time stamps is first interpolated linearly onto its median step;
2. when the scenario step is coarser than the record's (downsampling) the record is low-passed first
   (anti-alias): an 8th-order Butterworth filter at 0.8 times the new Nyquist frequency ``1 / (2 dt)``,
   applied forward and backward (``scipy.signal.sosfiltfilt``: zero phase, -6 dB at the corner, -31 dB at
   the new Nyquist frequency), over the record padded with zeros on both sides (the ground is at rest, the
   load off, outside the record);
3. linear interpolation onto ``t_k``. A record whose samples already lie on the grid (same step, start a
   multiple of ``dt``) is copied without interpolation.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.signal

from fmu.decimal_text import decimal

from ..array_files import array_shapes, load_arrays, real_array
from ..errors import ScenarioError
from .keys import STANDARD_GRAVITY

__all__ = [
    "ACCELERATION_UNITS",
    "FORCE_UNITS",
    "MAX_RECORD_CHANNELS",
    "MAX_RECORD_SAMPLES",
    "check_on_grid",
    "RecordedSeries",
    "Resampled",
    "read_accelerogram",
    "read_floor_forces",
    "resample",
    "work_samples",
]

#: Units of accelerogram files and their factor to m/s^2.
ACCELERATION_UNITS = {"m/s2": 1.0, "m/s^2": 1.0, "g": STANDARD_GRAVITY}
#: Units of floor-force files and their factor to N.
FORCE_UNITS = {"N": 1.0, "kN": 1e3}
_ANTI_ALIAS_ORDER = 8
_ANTI_ALIAS_FRACTION = 0.8  # of the new Nyquist frequency
_UNIFORM_RTOL = 1e-6  # time steps within this fraction of the median are uniform
#: Most samples per channel of a record, read or processed by :func:`resample` (the record at its own step,
#: with the anti-alias filter's zero padding of about 20 scenario steps per record step on each side): 2e6
#: float64 samples are 16 MB per channel (200 Hz for 2.7 h); a larger count is a damaged file (``DT= 1e-9``
#: would filter 2e8 samples per side for 32 s) or a record to cut or decimate first. ``max_samples`` of a
#: recorded load raises it.
MAX_RECORD_SAMPLES = 2_000_000
#: Most channels (floors) of a floor-force array, checked before it is loaded (20 times the default floor bound).
MAX_RECORD_CHANNELS = 10_000


@dataclass(frozen=True, eq=False)
class RecordedSeries:
    """A record read from a file, in SI units.

    Attributes
    ----------
    time : ndarray, shape (n,)
        Sample times, s, strictly increasing.
    values : ndarray, shape (n, n_channels)
        The recorded quantity (m/s^2 for an accelerogram, one channel; N per floor for floor forces).
    source : str
        The file, for messages.
    """

    time: np.ndarray
    values: np.ndarray
    source: str

    def __post_init__(self) -> None:
        self.time.setflags(write=False)
        self.values.setflags(write=False)

    @property
    def n_channels(self) -> int:
        return int(self.values.shape[1])

    @property
    def duration(self) -> float:
        """Last minus first sample time, s."""
        return float(self.time[-1] - self.time[0])


@dataclass(frozen=True, eq=False)
class Resampled:
    """A record on the scenario grid.

    Attributes
    ----------
    values : ndarray, shape (n_steps, n_channels)
        Values at ``t_k = k dt`` (zero outside the record).
    method : str
        What was done (for logs).
    truncated : bool
        Whether the record (after ``delay``) ran past the end of the grid.
    """

    values: np.ndarray
    method: str
    truncated: bool


# ------------------------------------------------------------------------------------- reading
def _err(source: str, where: str, what: str) -> ScenarioError:
    return ScenarioError(f"{source}: {where}: {what}" if where else f"{source}: {what}")


def _read_text(path: Path, source: str) -> list[str]:
    if not path.is_file():
        raise ScenarioError(f"{source}: no such file")
    try:
        return path.read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError as e:
        raise ScenarioError(f"{source}: cannot read ({e.strerror})") from None


_SPLIT = re.compile(r"[,;\s]+")


def _too_many(source: str, where: str, n, max_samples: int) -> ScenarioError:
    return _err(source, where, f"{n} samples, expected at most {max_samples} (load.max_samples; the default "
                               f"MAX_RECORD_SAMPLES bounds the work of reading and resampling a record)")


def _read_csv(path: Path, source: str, *, min_columns: int,
              max_samples: int = MAX_RECORD_SAMPLES) -> tuple[np.ndarray, np.ndarray]:
    """Time column and value columns of a CSV file, with line numbers in every error."""
    rows: list[list[float]] = []
    lines_no: list[int] = []
    header_seen = False
    for no, raw in enumerate(_read_text(path, source), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        fields = [f for f in _SPLIT.split(line) if f]
        try:
            vals = [decimal(f) for f in fields]
        except ValueError:
            if rows or header_seen:
                bad = next(f for f in fields if not _is_float(f))
                raise _err(source, f"line {no}", f"expected numbers, got {bad!r}") from None
            header_seen = True  # the first non-comment line is a header
            continue
        if rows and len(vals) != len(rows[0]):
            raise _err(source, f"line {no}",
                       f"expected {len(rows[0])} values like line {lines_no[0]}, got {len(vals)}")
        if len(vals) < min_columns:
            raise _err(source, f"line {no}", f"expected at least {min_columns} columns (time first), got "
                                             f"{len(vals)}")
        for j, v in enumerate(vals):
            if not math.isfinite(v):
                raise _err(source, f"line {no}, column {j + 1}", f"expected a finite number, got "
                                                                 f"{fields[j]!r}")
        if len(rows) == max_samples:
            raise _too_many(source, f"line {no}", f"more than {max_samples}", max_samples)
        rows.append(vals)
        lines_no.append(no)
    if not rows:
        raise ScenarioError(f"{source}: no data rows (empty file or only header and comments)")
    data = np.array(rows, dtype=float)
    _check_time(data[:, 0], source, lambda i: f"line {lines_no[i]}")
    return data[:, 0], data[:, 1:]


def _is_float(s: str) -> bool:
    try:
        decimal(s)
    except ValueError:
        return False
    return True


def _check_time(t: np.ndarray, source: str, where) -> None:
    """Strictly increasing time; ``where(i)`` names sample i for the message."""
    if t.size < 2:
        raise _err(source, "", f"expected at least 2 samples, got {t.size}")
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        raise _err(source, where(i),
                   f"time {float(t[i]):g} s is not after the previous sample's {float(t[i - 1]):g} s "
                   "(time must increase strictly)")


_NPTS = re.compile(r"NPTS\s*=\s*([0-9]+)", re.IGNORECASE)  # ASCII digits: no "3_5", no Unicode
_DT = re.compile(r"DT\s*=\s*([-+0-9.eE]+)", re.IGNORECASE)


def _read_at2(path: Path, source: str, max_samples: int = MAX_RECORD_SAMPLES) -> tuple[np.ndarray, np.ndarray]:
    """A PEER NGA ``.AT2`` accelerogram: (time, values in g) with line numbers in every error."""
    lines = _read_text(path, source)
    if not any(line.strip() for line in lines):
        raise ScenarioError(f"{source}: empty file (expected a PEER NGA .AT2 record)")
    if len(lines) < 4:
        raise _err(source, "", f"expected 4 header lines then the values (PEER NGA .AT2), got {len(lines)} "
                               "lines")
    units = lines[2].upper()
    if "VELOCITY" in units or "DISPLACEMENT" in units or ("UNITS OF G" not in units and "IN G" not in units):
        raise _err(source, "line 3", f"expected an acceleration time series in units of g, got "
                                     f"{lines[2].strip()!r}")
    head = lines[3]
    m_n, m_dt = _NPTS.search(head), _DT.search(head)
    if m_n and m_dt:
        npts_s, dt_s = m_n.group(1), m_dt.group(1)
    else:  # old format: "  3930   0.01000   NPTS, DT"
        parts = head.replace(",", " ").split()
        if len(parts) >= 2 and "NPTS" in head.upper():
            npts_s, dt_s = parts[0], parts[1]
        else:
            raise _err(source, "line 4", f"expected 'NPTS= n, DT= dt SEC', got {head.strip()!r}")
    try:
        if not re.fullmatch(r"[0-9]+", npts_s):  # int() also reads "3_5" and Unicode digits
            raise ValueError(npts_s)
        npts, dt = int(npts_s), decimal(dt_s)
    except ValueError:
        raise _err(source, "line 4",
                   f"expected an integer NPTS and a number DT, got {head.strip()!r}") from None
    if npts < 2 or not (math.isfinite(dt) and dt > 0):
        raise _err(source, "line 4", f"expected NPTS >= 2 and DT > 0 s, got NPTS={npts}, DT={dt!r}")
    if npts > max_samples:
        raise _too_many(source, "line 4: NPTS", npts, max_samples)
    values: list[float] = []
    for no, raw in enumerate(lines[4:], start=5):
        for tok in raw.split():
            try:
                v = decimal(tok)
            except ValueError:
                raise _err(source, f"line {no}",
                           f"expected numbers (acceleration in g), got {tok!r}") from None
            if not math.isfinite(v):
                raise _err(source, f"line {no}", f"expected a finite number, got {tok!r}")
            values.append(v)
        if len(values) > npts:
            raise _err(source, f"line {no}", f"more values than NPTS = {npts}")
    if len(values) != npts:
        raise _err(source, "", f"expected NPTS = {npts} values, got {len(values)}")
    return np.arange(npts) * dt, np.array(values, dtype=float)[:, None]


#: Largest magnitude of a record's value in SI units (m/s^2, N): far above any load, and small enough that the
#: squares and sums over a record (its RMS, the resampling's filter) stay finite.
_MAX_SI = 1e100


def _in_si(source: str, values: np.ndarray, factor: float, unit: str) -> np.ndarray:
    """``values * factor``, or a ScenarioError if a value overflows or exceeds :data:`_MAX_SI` in SI units."""
    with np.errstate(over="ignore", invalid="ignore"):
        out = values * factor
        bad = ~(np.abs(out) <= _MAX_SI)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise ScenarioError(f"{source}: value {float(values[idx])!r} {unit} at sample {idx[0] + 1} is beyond "
                            f"{_MAX_SI:g} in SI units; expected a physical record")
    return out


def read_accelerogram(path: str | Path, *, units: str | None = None,
                      max_samples: int = MAX_RECORD_SAMPLES) -> RecordedSeries:
    """Read a ground acceleration record (CSV or PEER NGA ``.AT2``; module docstring) in m/s^2.

    Parameters
    ----------
    path : str or Path
        The file; ``.at2`` (any case) is read as PEER NGA, ``.csv`` / ``.txt`` as two columns.
    units : {"m/s2", "g"}, optional
        Units of the acceleration column; required for CSV; for AT2 only ``"g"`` is allowed.
    max_samples : int
        Most samples (:data:`MAX_RECORD_SAMPLES`), checked before they are read.

    Returns
    -------
    RecordedSeries
        ``values`` of shape (n, 1), m/s^2.

    Raises
    ------
    ScenarioError
        On a missing or empty file, a bad line (named), non-increasing time, a non-finite value, or
        missing / wrong ``units``.
    """
    p = Path(path)
    source = str(p)
    suffix = p.suffix.lower()
    if suffix == ".at2":
        if units is not None and units != "g":
            raise ScenarioError(f"units: a PEER NGA .AT2 file is in g, got units = {units!r} for {source}")
        t, v = _read_at2(p, source, max_samples)
        return RecordedSeries(time=t, values=_in_si(source, v, STANDARD_GRAVITY, "g"), source=source)
    if suffix not in (".csv", ".txt"):
        raise ScenarioError(f"file: expected a .csv, .txt or .AT2 accelerogram, got {source}")
    if units is None:
        raise ScenarioError(f"units: required for the CSV accelerogram {source} (\"m/s2\" or \"g\")")
    if units not in ACCELERATION_UNITS:
        raise ScenarioError(f"units: expected \"m/s2\" or \"g\" for {source}, got {units!r}")
    t, v = _read_csv(p, source, min_columns=2, max_samples=max_samples)
    if v.shape[1] != 1:
        raise ScenarioError(f"{source}: expected 2 columns (time, acceleration), got {v.shape[1] + 1}")
    return RecordedSeries(time=t, values=_in_si(source, v, ACCELERATION_UNITS[units], units), source=source)


def _read_arrays(p: Path, source: str, time_variable: str, force_variable: str,
                 max_samples: int = MAX_RECORD_SAMPLES) -> tuple[np.ndarray, np.ndarray]:
    if not p.is_file():
        raise ScenarioError(f"{source}: no such file")
    shapes = array_shapes(p, source)  # from the headers: a small file may unpack to gigabytes
    names = sorted(k for k in shapes if not k.startswith("__"))
    if not names:
        raise ScenarioError(f"{source}: empty file (no arrays)")
    for key, name in (("time_variable", time_variable), ("force_variable", force_variable)):
        if name not in shapes:
            raise ScenarioError(f"{source}: no array {name!r} ({key}); the file holds {', '.join(names)}")
    n_t = math.prod(shapes[time_variable])
    if n_t > max_samples:
        raise _too_many(source, f"array {time_variable!r} of shape {shapes[time_variable]}", n_t, max_samples)
    f_shape = shapes[force_variable]
    if len(f_shape) > 2 or (n_t not in f_shape and math.prod(f_shape) > 0) or \
            math.prod(f_shape) > max(n_t, 1) * MAX_RECORD_CHANNELS:
        raise ScenarioError(f"{source}: array {force_variable!r}: expected shape ({n_t}, n_floors) with at most "
                            f"{MAX_RECORD_CHANNELS} floors, got {f_shape}")
    arrays = load_arrays(p, source, [time_variable, force_variable])
    t = real_array(source, time_variable, arrays[time_variable], "time_variable")
    f = real_array(source, force_variable, arrays[force_variable], "force_variable")
    if t.ndim == 2 and 1 in t.shape:
        t = t.reshape(-1)
    if t.ndim != 1:
        raise ScenarioError(f"{source}: array {time_variable!r}: expected shape (n,), got {t.shape}")
    if t.size == 0 or f.size == 0:
        raise ScenarioError(f"{source}: empty arrays ({time_variable!r} {t.shape}, {force_variable!r} "
                            f"{f.shape})")
    if f.ndim == 1:
        f = f[:, None]
    if f.ndim != 2 or f.shape[0] != t.size:
        hint = " (transpose it: one row per time sample)" if f.ndim == 2 and f.shape[1] == t.size else ""
        raise ScenarioError(f"{source}: array {force_variable!r}: expected shape ({t.size}, n_floors), "
                            f"got {f.shape}{hint}")
    for name, a in ((time_variable, t), (force_variable, f)):
        bad = np.argwhere(~np.isfinite(a))
        if bad.size:
            idx = tuple(int(i) for i in bad[0])
            raise ScenarioError(f"{source}: array {name!r}: expected finite values, got {float(a[idx])} at "
                                f"index {idx}")
    _check_time(t, source, lambda i: f"array {time_variable!r} index {i}")
    return t, f


def read_floor_forces(path: str | Path, *, units: str, time_variable: str = "time",
                      force_variable: str = "force", max_samples: int = MAX_RECORD_SAMPLES) -> RecordedSeries:
    """Read recorded floor forces (CSV, ``.npz`` or MATLAB ``.mat``; module docstring) in N.

    Parameters
    ----------
    path : str or Path
        The file.
    units : {"N", "kN"}
        Units of the forces in the file.
    time_variable, force_variable : str
        Array names in ``.npz`` / ``.mat`` files (time (n,) in s, forces (n, n_floors)).
    max_samples : int
        Most time samples (:data:`MAX_RECORD_SAMPLES`), checked before they are read.

    Returns
    -------
    RecordedSeries
        ``values`` of shape (n, n_floors), N.

    Raises
    ------
    ScenarioError
        On a missing or empty file, a bad line or array (named), non-increasing time, a non-finite value,
        or missing / wrong ``units``.
    """
    p = Path(path)
    source = str(p)
    if units is None:
        raise ScenarioError(f"units: required for the floor forces {source} (\"N\" or \"kN\")")
    if units not in FORCE_UNITS:
        raise ScenarioError(f"units: expected \"N\" or \"kN\" for {source}, got {units!r}")
    suffix = p.suffix.lower()
    if suffix in (".csv", ".txt"):
        t, f = _read_csv(p, source, min_columns=2, max_samples=max_samples)
    elif suffix in (".npz", ".mat"):
        t, f = _read_arrays(p, source, time_variable, force_variable, max_samples)
    else:
        raise ScenarioError(f"file: expected a .csv, .txt, .npz or .mat file of floor forces, got {source}")
    return RecordedSeries(time=t, values=_in_si(source, f, FORCE_UNITS[units], units), source=source)


# ----------------------------------------------------------------------------------- resampling
def work_samples(series: RecordedSeries, *, dt: float, delay: float = 0.0) -> float:
    """Samples per channel :func:`resample` processes for ``series`` at the step ``dt`` (s): the record at its
    median step (after interpolating non-uniform stamps), plus the anti-alias filter's padding (a float: may
    be inf for a record step of 1e-300 s)."""
    t = np.asarray(series.time, dtype=float) + delay
    h = float(np.median(np.diff(t)))
    n = (float(t[-1]) - float(t[0])) / h + 1.0
    n += 2.0 * _filter_pad(h, dt)
    return n if math.isfinite(n) else math.inf


def _filter_pad(h: float, dt: float) -> float:
    """Zero samples padded on each side of a record of step ``h`` (s) before its anti-alias filter for the step
    ``dt`` (s): about 8 periods of the corner, the filter's memory; 0 when no filter is needed (``dt <= h``)."""
    if not dt > h * (1.0 + 1e-9):
        return 0.0
    return 8.0 / (_ANTI_ALIAS_FRACTION * 0.5 / dt * h) + 16.0


def check_on_grid(series: RecordedSeries, *, dt: float, delay: float = 0.0,
                  max_samples: int = MAX_RECORD_SAMPLES) -> None:
    """What :func:`resample` refuses, checked without resampling: a record that starts before t = 0 after
    ``delay``, or whose resampling would process more than ``max_samples`` samples per channel."""
    t0 = float(series.time[0]) + delay
    if t0 < -1e-9 * dt:
        raise ScenarioError(f"{series.source}: the record starts at {t0:g} s after the delay of {delay:g} s; "
                            "expected >= 0 (increase delay)")
    work = work_samples(series, dt=dt, delay=delay)
    if work > max_samples:
        h = float(np.median(np.diff(series.time)))
        raise ScenarioError(f"{series.source}: resampling its {series.time.size} samples at {h:g} s to the step "
                            f"{dt:g} s processes {work:.4g} samples per channel, expected at most {max_samples} "
                            "(load.max_samples; the record's step is far finer than the scenario's: decimate it "
                            "first)")


def resample(series: RecordedSeries, *, dt: float, n_steps: int, delay: float = 0.0,
             max_samples: int = MAX_RECORD_SAMPLES) -> Resampled:
    """The record on ``t_k = k dt``, ``k = 0 .. n_steps - 1`` (method in the module docstring).

    Parameters
    ----------
    series : RecordedSeries
        The record.
    dt : float
        Scenario step, s.
    n_steps : int
        Number of samples of the grid.
    delay : float
        Shift of the record's time axis, s.
    max_samples : int
        Most samples per channel to process (:func:`check_on_grid`).

    Raises
    ------
    ScenarioError
        If the shifted record starts before t = 0, or its resampling would exceed ``max_samples``.
    """
    check_on_grid(series, dt=dt, delay=delay, max_samples=max_samples)
    t = np.asarray(series.time, dtype=float) + delay
    v = np.asarray(series.values, dtype=float)
    steps = np.diff(t)
    h = float(np.median(steps))
    notes = []
    if np.max(np.abs(steps - h)) > _UNIFORM_RTOL * h:
        m = int(math.floor((t[-1] - t[0]) / h + 1e-9)) + 1
        tu = t[0] + h * np.arange(m)
        v = _interp(t, v, tu)
        t = tu
        notes.append(f"non-uniform time stamps interpolated linearly to their median step {h:g} s")
    if dt > h * (1.0 + 1e-9):
        fc = _ANTI_ALIAS_FRACTION * 0.5 / dt
        sos = scipy.signal.butter(_ANTI_ALIAS_ORDER, fc, fs=1.0 / h, output="sos")
        pad = int(math.ceil(_filter_pad(h, dt)))
        v = np.concatenate([np.zeros((pad, v.shape[1])), v, np.zeros((pad, v.shape[1]))])
        v = scipy.signal.sosfiltfilt(sos, v, axis=0, padtype=None)
        t = t[0] + h * np.arange(-pad, t.size + pad)
        notes.append(f"anti-alias low-pass (Butterworth order {_ANTI_ALIAS_ORDER}, zero-phase, {fc:g} Hz)")
    tk = np.arange(n_steps) * dt
    start = t[0] / dt
    aligned = abs(h - dt) <= 1e-9 * dt and abs(start - round(start)) <= 1e-6 and not notes
    if aligned:
        out = np.zeros((n_steps, v.shape[1]))
        i0 = int(round(start))
        stop = min(n_steps, i0 + t.size)
        if stop > i0:
            out[i0:stop] = v[: stop - i0]
        notes.append("on the grid as recorded")
    else:
        out = _interp(t, v, tk)
        notes.append(f"linear interpolation from {h:g} s to {dt:g} s")
    truncated = bool(t[-1] > tk[-1] + 1e-9 * dt)
    if not np.all(np.isfinite(out)):  # values near 1e308 overflow in the filter or the interpolation
        raise ScenarioError(f"{series.source}: its values (largest {float(np.max(np.abs(series.values))):.4g}) "
                            "overflow when resampled; expected a physical record")
    return Resampled(values=out, method="; ".join(notes), truncated=truncated)


def _interp(t: np.ndarray, v: np.ndarray, tq: np.ndarray) -> np.ndarray:
    """Linear interpolation of every column of ``v`` (n, c) at ``tq``; zero outside ``[t[0], t[-1]]``."""
    i = np.clip(np.searchsorted(t, tq, side="right") - 1, 0, t.size - 2)
    w = ((tq - t[i]) / (t[i + 1] - t[i]))[:, None]
    out = (1.0 - w) * v[i] + w * v[i + 1]
    tol = 1e-9 * float(np.min(np.diff(t)))
    out[(tq < t[0] - tol) | (tq > t[-1] + tol)] = 0.0
    return out

