"""One simulation run of a building for the report: :class:`RunRecord` (label, time, floor displacements and
accelerations, optionally the TMD stroke, the damping command and the wind forces), the checks shared by the
figures (:mod:`scenarios.report`) and the recording (:mod:`scenarios.rrd`), and the runs' colours.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ._checks import check_finite as _finite
from ._checks import float_array as _array
from ._checks import readonly as _readonly
from .criteria import N_FLOORS
from .errors import ScenarioError

__all__ = ["RunRecord", "check_runs", "floor_heights", "roof_and_below", "run_colors"]

#: Run labels become entity paths and legend entries: keep them to one path component.
_LABEL_RE = re.compile(r"^[A-Za-z0-9_.\-]+$")


# ---------------------------------------------------------------------------------------- checks
def _n_floors(runs: Sequence[RunRecord]) -> int:
    """The runs' common number of floors (the benchmark's 76 without runs)."""
    counts = sorted({r.n_floors for r in runs})
    if len(counts) > 1:
        raise ScenarioError(f"runs must be of one building, got runs of {counts} floors")
    return counts[0] if counts else N_FLOORS


def roof_and_below(n: int) -> tuple[int, int]:
    """Column indices of the top floor (the displacement shown) and of the floor below it (the acceleration
    shown: the benchmark's floor 75 under its device floor 76), the top itself on a one-storey building."""
    return n - 1, max(n - 2, 0)


def check_runs(runs) -> tuple[RunRecord, ...]:
    """``runs`` as a tuple: a non-empty sequence of :class:`RunRecord` with distinct labels (else ScenarioError
    naming the offending entry)."""
    if isinstance(runs, RunRecord) or not isinstance(runs, Sequence) or len(runs) == 0:
        raise ScenarioError(
            f"runs must be a non-empty sequence of RunRecord, got {type(runs).__name__}"
            + (f" of length {len(runs)}" if isinstance(runs, Sequence) else "")
        )
    for i, r in enumerate(runs):
        if not isinstance(r, RunRecord):
            raise ScenarioError(f"runs[{i}] must be a RunRecord, got {type(r).__name__}")
    labels = [r.label for r in runs]
    dup = sorted({s for s in labels if labels.count(s) > 1})
    if dup:
        raise ScenarioError(f"runs must have distinct labels, got {dup} more than once in {labels}")
    return tuple(runs)


def floor_heights(heights, runs: Sequence[RunRecord] = ()) -> np.ndarray:
    """The floor elevations (m), shape (n_floors,), of the runs' building: ``heights`` checked positive and
    strictly increasing, or the benchmark's when None (only for 76-floor runs)."""
    n = _n_floors(runs)
    if heights is None:
        if n != N_FLOORS:
            raise ScenarioError(f"heights: expected the {n} floor elevations (m) of the runs' building (the "
                                f"default is the benchmark's {N_FLOORS}), got None")
        from structures import benchmark76

        return np.asarray(benchmark76.floor_table()["elevation"], dtype=float)
    h = _array("heights", heights)
    if h.shape != (n,):
        raise ScenarioError(f"heights must have shape ({n},) (floor elevations, m), got {h.shape}")
    _finite("heights", h)
    if not (h[0] > 0 and np.all(np.diff(h) > 0)):
        raise ScenarioError(
            f"heights must be positive and strictly increasing (floor elevations, m), got {h[0]} m at "
            f"floor 1 and a smallest step of {np.min(np.diff(h))} m"
        )
    return h


# ---------------------------------------------------------------------------------------- record
@dataclass(frozen=True, eq=False, kw_only=True)
class RunRecord:
    """One simulation run of the 76-storey building, in SI units (validated, stored read-only).

    Parameters
    ----------
    label : str
        Name of the run (``"uncontrolled"``, ``"smpc"``, ...): letters, digits, ``_``, ``.`` and
        ``-`` only (it becomes a rerun entity path component and a legend entry).
    time : array_like, shape (n,)
        Sample times, s, strictly increasing.
    displacement : array_like, shape (n, 76)
        Floor displacements ``x_1..x_76``, m; column ``i - 1`` is floor ``i``.
    acceleration : array_like, shape (n, 76)
        Absolute floor accelerations ``a_1..a_76``, m/s^2.
    stroke : array_like, shape (n,), optional
        TMD stroke (TMD minus floor 76), m. None for a run without a TMD.
    damping : array_like, shape (n,), optional
        Damping command applied to the semi-active damper, N s/m. None without a TMD.
    force : array_like, shape (n, 76), optional
        Wind force on each floor, N.
    n_floors : int
        Floors of the building (the columns above), 76 (the benchmark) by default.

    Raises
    ------
    ScenarioError
        If the label is not a non-empty string of the characters above, a shape is not as above, a
        value is not finite, or ``time`` is not strictly increasing.
    """

    label: str
    time: np.ndarray
    displacement: np.ndarray
    acceleration: np.ndarray
    stroke: np.ndarray | None = None
    damping: np.ndarray | None = None
    force: np.ndarray | None = None
    n_floors: int = N_FLOORS

    def __post_init__(self) -> None:
        nf = self.n_floors
        if isinstance(nf, bool) or not isinstance(nf, int | np.integer) or nf < 1:
            raise ScenarioError(f"n_floors must be an integer >= 1, got {nf!r}")
        if not isinstance(self.label, str) or not _LABEL_RE.match(self.label):
            raise ScenarioError(
                "label must be a non-empty string of letters, digits, '_', '.' or '-' (it becomes an "
                f"entity path component), got {self.label!r}"
            )
        where = f"RunRecord {self.label!r}: "
        t = _array(where + "time", self.time)
        if t.ndim != 1 or t.size < 1:
            raise ScenarioError(f"{where}time must have shape (n,) with n >= 1 (s), got {t.shape}")
        _finite(where + "time", t)
        if t.size > 1 and not np.all(np.diff(t) > 0):
            k = int(np.argmin(np.diff(t)))
            raise ScenarioError(
                f"{where}time must be strictly increasing (s), got {t[k]:.6g} then {t[k + 1]:.6g} at samples "
                f"{k} and {k + 1}"
            )
        n = t.size
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        set_("time", _readonly(t))
        for name, unit, optional in (
            ("displacement", "m", False), ("acceleration", "m/s^2", False), ("force", "N", True),
        ):
            value = getattr(self, name)
            if value is None and optional:
                continue
            arr = _array(where + name, value)
            if arr.shape != (n, nf):
                raise ScenarioError(
                    f"{where}{name} must have shape ({n}, {nf}) ({unit}, one row per time sample, "
                    f"one column per floor), got {arr.shape}"
                )
            _finite(where + name, arr)
            set_(name, _readonly(arr))
        for name, unit in (("stroke", "m"), ("damping", "N s/m")):
            value = getattr(self, name)
            if value is None:
                continue
            arr = _array(where + name, value)
            if arr.shape != (n,):
                raise ScenarioError(f"{where}{name} must have shape ({n},) ({unit}), got {arr.shape}")
            _finite(where + name, arr)
            set_(name, _readonly(arr))

    @property
    def n_samples(self) -> int:
        """Number of time samples ``n``."""
        return self.time.size

    @classmethod
    def from_plant_response(cls, label: str, resp) -> RunRecord:
        """The record of a simulation of the 76-storey building.

        Parameters
        ----------
        label : str
            Name of the run.
        resp : structures.PlantResponse
            A simulation of ``structures.benchmark76.building()`` or ``with_tmd()`` (e.g.
            ``with_tmd().plant().discretize(0.01).simulate(w, c)``).

        Returns
        -------
        RunRecord
            At the ``n_steps + 1`` output times: outputs ``x_1..x_76``, ``a_1..a_76`` and, with a
            TMD, ``stroke`` and ``damping`` (the damping actually applied, after clipping); the
            floor forces of each step, the last row repeated for ``t_N`` (as the plant's outputs do).

        Raises
        ------
        ScenarioError
            If ``resp`` is not a PlantResponse of a plant with floors 1..76.
        """
        from structures import PlantResponse

        if not isinstance(resp, PlantResponse):
            raise ScenarioError(f"resp must be a structures.PlantResponse, got {type(resp).__name__}")
        plant = resp.plant
        floors = tuple(str(i) for i in range(1, N_FLOORS + 1))
        if plant.n_floors != N_FLOORS or tuple(plant.floor_names) != floors:
            raise ScenarioError(
                f"resp must come from a plant with floors 1..{N_FLOORS} (the benchmark building), got "
                f"{plant.n_floors} floors named {plant.floor_names[0]!r}..{plant.floor_names[-1]!r}"
            )
        names = [f"x_{f}" for f in floors] + [f"a_{f}" for f in floors]
        if plant.has_tmd:
            names += ["stroke", "damping"]
        y = resp.select(names)
        w = np.asarray(resp.forces, dtype=float)
        extra = {}
        if plant.has_tmd:
            extra = {"stroke": y[:, 2 * N_FLOORS], "damping": y[:, 2 * N_FLOORS + 1]}
        return cls(
            label=label, time=resp.time, displacement=y[:, :N_FLOORS],
            acceleration=y[:, N_FLOORS:2 * N_FLOORS], force=np.concatenate([w, w[-1:]]), **extra,
        )


def run_colors(runs: Sequence[RunRecord], extra: Sequence[str] = ()) -> dict[str, tuple[float, float, float]]:
    """One tab10 colour per run, by position (the same in figures and recording), then per ``extra``
    label (criteria of a run not passed)."""
    from matplotlib import colormaps

    cmap = colormaps["tab10"]
    labels = [r.label for r in runs] + list(extra)
    return {s: tuple(float(c) for c in cmap(i % 10)[:3]) for i, s in enumerate(labels)}
