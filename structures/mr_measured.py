"""The MR damper model against measured force: a test record of the prototype damper and the error norm.

Spencer et al. (1997) identified their parameters (:meth:`MRDamperParameters.spencer1997`) on a prototype
damper tested at Washington University in 1994-1996. S. Dyke published tests of that damper on
DesignSafe-CI: "Prototype MR Damper Characterization Tests Using White Noise", NEES-2012-1158,
DOI 10.4231/D3V11VM6X (broadband displacement and a voltage switched between 0 and 2.25 V, sampled at
3004.8 Hz, anti-alias filtered at 100 Hz). ``structures/data/mr_damper_nees_ransim_u.csv`` is the first
1.22 s (3669 samples) of its test ``ransim_u`` in engineering units, verbatim from the converted file of the
public repository Abhay3757/PSO-Optimized-Dual-Attention-LSTM-for-MR-Damper-Force-Prediction
(``Dataset/ransim_u_converted.csv``, columns ``t`` s, ``A`` actuator acceleration, ``D`` cm, ``Y`` V,
``fs`` Hz (first row only), ``V`` cm/s, ``F`` N); :func:`nees_prototype_record` converts it to SI.

This is not the test the parameters were identified on (2.5 Hz sinusoids at constant voltage), so it checks
the model and the recalled parameter values on motion and commands they were not fitted to.
:func:`compare_with_record` gives Spencer et al.'s error norm ``E_t`` (the RMS force error over the RMS of
the measured force's departure from its mean), with and without the mean offset of the force;
:func:`parameter_sensitivity` gives ``E_t`` with each parameter moved by a factor, which shows the
parameters the record checks (``python bench/bench_mr_damper.py`` prints both; the figures are in
docs/decisions.md, structures).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from importlib import resources

import numpy as np

from .errors import StructureError
from .mr_damper import MRDamper, MRDamperParameters, MRDamperState

__all__ = ["MeasuredMRRecord", "MRComparison", "nees_prototype_record", "compare_with_record", "parameter_sensitivity"]

_NEES_FILE = "mr_damper_nees_ransim_u.csv"
_NEES_SOURCE = ("S. Dyke, Prototype MR Damper Characterization Tests Using White Noise, NEES-2012-1158, "
                "DesignSafe-CI, DOI 10.4231/D3V11VM6X; test ransim_u, first 1.22 s")
_CM = 0.01  # m per cm


@dataclass(frozen=True)
class MeasuredMRRecord:
    """A measured MR damper test (time first; arrays of shape (n_samples,)).

    Attributes
    ----------
    time : ndarray
        Sample times, s.
    stroke : ndarray
        Damper displacement, m.
    velocity : ndarray
        Damper velocity (the test's own computed velocity), m/s.
    command : ndarray
        Voltage to the damper's current driver, V (it overshoots the 0 / 2.25 V levels when switched).
    force : ndarray
        Measured force, N.
    dt : float
        Sample interval, s.
    source : str
        Where the record comes from.
    """

    time: np.ndarray
    stroke: np.ndarray
    velocity: np.ndarray
    command: np.ndarray
    force: np.ndarray
    dt: float
    source: str

    def __post_init__(self) -> None:
        n = None
        for name in ("time", "stroke", "velocity", "command", "force"):
            arr = np.array(getattr(self, name), dtype=float)
            if arr.ndim != 1 or (n is not None and arr.shape[0] != n) or not np.isfinite(arr).all():
                raise StructureError(f"MeasuredMRRecord.{name} must be a finite 1-D array as long as the others, "
                                     f"got shape {arr.shape}")
            n = arr.shape[0]
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise StructureError(f"MeasuredMRRecord.dt must be a positive number of seconds, got {self.dt!r}")


def nees_prototype_record() -> MeasuredMRRecord:
    """The shipped excerpt of the NEES test ``ransim_u`` of the Spencer et al. prototype damper, in SI."""
    with resources.files("structures").joinpath("data", _NEES_FILE).open() as fh:
        table = np.genfromtxt(fh, delimiter=",", names=True, usecols=(0, 2, 3, 5, 6))
    first = resources.files("structures").joinpath("data", _NEES_FILE).read_text().splitlines()[1].split(",")
    fs = float(first[4])  # Hz, given in the first data row only
    return MeasuredMRRecord(time=table["t"], stroke=_CM * table["D"], velocity=_CM * table["V"],
                            command=table["Y"], force=table["F"], dt=1.0 / fs, source=_NEES_SOURCE)


@dataclass(frozen=True)
class MRComparison:
    """The model's force on a measured record and its errors (after ``skip``).

    Attributes
    ----------
    force_model : ndarray, shape (n_samples,)
        The model's force at every sample of the record, N.
    error_norm : float
        Spencer et al.'s ``E_t``: ``sqrt(sum (F_meas - F_model)^2 / sum (F_meas - mean F_meas)^2)``, -.
    error_norm_offset : float
        The same with the mean force error taken out (a constant offset between the model's accumulator
        force and the load cell's zero), -.
    offset : float
        Mean of ``F_model - F_meas``, N.
    peak_measured, peak_model : float
        Largest ``|F|``, N.
    skip : float
        Start of the record left out (the model's start from an assumed state), s.
    """

    force_model: np.ndarray
    error_norm: float
    error_norm_offset: float
    offset: float
    peak_measured: float
    peak_model: float
    skip: float


def compare_with_record(params: MRDamperParameters, record: MeasuredMRRecord, *, skip: float = 0.1,
                        substeps: int = 16) -> MRComparison:
    """Run the model on a record's measured stroke, velocity and command and compare with its force.

    Parameters
    ----------
    params : MRDamperParameters
        The model (commands above ``params.u_max`` are clipped to it, as in :class:`MRDamper`).
    record : MeasuredMRRecord
        The measured test (:func:`nees_prototype_record`).
    skip : float
        Start left out of the errors, s: the model starts with ``y`` at the measured stroke, ``z = 0`` and the
        filtered command at the first command, and forgets that start within a few ms (``1 / eta`` = 5 ms).
    substeps : int
        RK4 internal steps per sample (16 at 3004.8 Hz is 2.1e-5 s, below :func:`recommended_step` for the
        record's 0.24 m/s).
    """
    if not isinstance(params, MRDamperParameters):
        raise StructureError(f"params must be MRDamperParameters, got {type(params).__name__}")
    if not isinstance(record, MeasuredMRRecord):
        raise StructureError(f"record must be a MeasuredMRRecord, got {type(record).__name__}")
    if isinstance(substeps, bool) or not isinstance(substeps, int | np.integer) or substeps < 1:
        raise StructureError(f"substeps must be a positive integer, got {substeps!r}")
    duration = record.dt * (record.time.size - 1)
    if isinstance(skip, bool) or not isinstance(skip, int | float) or not (0.0 <= skip < 0.9 * duration):
        raise StructureError(f"skip must be in [0, {0.9 * duration:.3g}) s (90 % of the record), got {skip!r}")
    model = MRDamper(params, step=record.dt / int(substeps))
    start = MRDamperState(y=[record.stroke[0]], z=[0.0], u=[float(np.clip(record.command[0], 0.0, params.u_max))])
    f_model = model.simulate(record.stroke, record.velocity, record.command, dt=record.dt, state=start).force[:, 0]
    k = int(round(skip / record.dt))
    meas, err = record.force[k:], f_model[k:] - record.force[k:]
    spread = float(np.sum((meas - meas.mean()) ** 2))
    return MRComparison(force_model=f_model, error_norm=math.sqrt(float(np.sum(err ** 2)) / spread),
                        error_norm_offset=math.sqrt(float(np.sum((err - err.mean()) ** 2)) / spread),
                        offset=float(err.mean()), peak_measured=float(np.max(np.abs(meas))),
                        peak_model=float(np.max(np.abs(f_model[k:]))), skip=float(skip))


def parameter_sensitivity(params: MRDamperParameters, record: MeasuredMRRecord, *, factor: float = 0.2,
                          skip: float = 0.1) -> dict[str, tuple[float, float]]:
    """``E_t`` with each parameter (but ``n`` and ``u_max``) scaled by ``1 - factor`` and ``1 + factor``.

    Returns
    -------
    dict of str to (float, float)
        Parameter name to the two error norms, -.
    """
    if isinstance(factor, bool) or not isinstance(factor, int | float) or not (0.0 < factor < 1.0):
        raise StructureError(f"factor must be in (0, 1), got {factor!r}")
    out = {}
    for name in ("alpha_a", "alpha_b", "c0_a", "c0_b", "c1_a", "c1_b", "k0", "k1", "x0", "gamma", "beta", "A",
                 "eta"):
        base = getattr(params, name)
        out[name] = tuple(compare_with_record(replace(params, **{name: base * s}), record, skip=skip).error_norm
                          for s in (1.0 - factor, 1.0 + factor))
    return out
