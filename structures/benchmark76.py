"""The 76-storey wind-excited benchmark building (Yang, Agrawal, Samali, Wu, J. Eng. Mech. 130(4), 2004).

The building is a 76-element Euler-Bernoulli cantilever (fixed base, a translation and a rotation per
node) with consistent element mass plus the lumped floor masses on the translations, no rotary
inertia; the rotations are condensed out statically. Its data ship in ``structures/data``:

- ``floors.csv``: per floor the storey height (m), the element's bending stiffness EI (kN m^2), the
  element's distributed mass (t/m) and the lumped floor mass (t);
- ``damping_ratios.csv``: the 76 modal damping ratios of the published model (1 % in modes 1-5);
- ``B76_inp.mat``: the published matrices M76 (t), K76 (kN/m), C76 (kN s/m);
- ``modes.csv``: the published model's modal table.

Everything returned here is in SI (kg, N/m, N s/m). Rebuilt from the floor table, K and M equal the
published ones to about 1e-15 relative and C (classical damping with the ratios of
``damping_ratios.csv``) to about 5e-15.

Known discrepancy: the benchmark's text gives a total mass of 153,000 t; these matrices hold about
2.109e5 t (``r' M r``). The TMD is therefore sized against the first mode's modal mass, top-normalised
(about 37,661 t): a 500 t TMD is a 1.33 % mass ratio.
"""

from __future__ import annotations

import csv
from functools import cache
from importlib import resources
from typing import Literal

import numpy as np

from .builders import cantilever
from .damping import ModalDamping
from .errors import StructureError
from .model import StructuralModel
from .tmd import SemiActiveTMD, attach_tmd

__all__ = ["building", "tmd", "with_tmd", "floor_table", "TMD_MASS", "N_FLOORS", "TONNE", "KN"]

#: kg per tonne and N per kN: the benchmark's data are in t, kN/m and kN s/m.
TONNE = 1000.0
KN = 1000.0
#: Number of floors.
N_FLOORS = 76
#: The benchmark's TMD mass on floor 76, kg.
TMD_MASS = 500.0 * TONNE


def _data(name: str):
    return resources.files("structures").joinpath("data", name)


@cache
def floor_table() -> dict[str, np.ndarray]:
    """The per-floor table in SI units.

    Returns
    -------
    dict of ndarray, each shape (76,)
        ``storey_height`` (m), ``elevation`` (m), ``EI`` (N m^2), ``mass_per_length`` (kg/m),
        ``floor_mass`` (kg), ``damping_ratio`` (-, per mode).
    """
    with _data("floors.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    with _data("damping_ratios.csv").open() as fh:
        zeta = [float(r["damping_ratio"]) for r in csv.DictReader(fh)]
    col = lambda key, scale=1.0: np.array([float(r[key]) * scale for r in rows])  # noqa: E731
    table = {
        "storey_height": col("storey_height_m"),
        "elevation": col("elevation_m"),
        "EI": col("EI_element_below_kN_m2", KN),
        "mass_per_length": col("distributed_mass_element_below_t_per_m", TONNE),
        "floor_mass": col("lumped_floor_mass_t", TONNE),
        "damping_ratio": np.array(zeta),
    }
    for v in table.values():
        v.setflags(write=False)
    return table


@cache
def _published() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    import scipy.io

    with _data("B76_inp.mat").open("rb") as fh:
        d = scipy.io.loadmat(fh)
    return d["M76"] * TONNE, d["C76"] * KN, d["K76"] * KN


def building(source: Literal["rebuilt", "published"] = "rebuilt") -> StructuralModel:
    """The 76-DOF benchmark building, SI units, floor 1 at the bottom.

    Parameters
    ----------
    source : {"rebuilt", "published"}
        ``"rebuilt"``: cantilever builder from the floor table with classical modal damping from the
        published ratios; ``"published"``: the published matrices of ``B76_inp.mat``.
    """
    t = floor_table()
    labels = tuple(f"floor_{i + 1}" for i in range(N_FLOORS))
    if source == "rebuilt":
        return cantilever(
            t["storey_height"], t["EI"], t["mass_per_length"], t["floor_mass"],
            damping=ModalDamping(t["damping_ratio"]), labels=labels,
            source="benchmark76 rebuilt (76-element cantilever, floors.csv)",
        )
    if source == "published":
        M, C, K = _published()
        return StructuralModel(M, C, K, labels, t["elevation"], None, "benchmark76 published (B76_inp.mat)")
    raise StructureError(f"source must be 'rebuilt' or 'published', got {source!r}")


def tmd(
    model: StructuralModel | None = None,
    *,
    mass: float = TMD_MASS,
    rule: Literal["den_hartog", "warburton"] = "den_hartog",
    c_min: float = 0.0,
    c_max: float | None = None,
    c_max_factor: float = 3.0,
) -> SemiActiveTMD:
    """The benchmark's semi-active TMD: 500 t on floor 76 tuned to mode 1.

    Den Hartog gives about 0.158 Hz, 7 % and 69.5 kN s/m; the damping range defaults to
    ``[0, 3 x optimum]`` (``c_min``, ``c_max`` in N s/m).
    """
    model = building() if model is None else model
    return SemiActiveTMD.tuned(
        model, mass=mass, rule=rule, mode=1, dof=N_FLOORS, c_min=c_min, c_max=c_max,
        c_max_factor=c_max_factor,
    )


def with_tmd(source: Literal["rebuilt", "published"] = "rebuilt", **tmd_options) -> StructuralModel:
    """The 77-DOF benchmark: building plus the semi-active TMD on floor 76 (options of :func:`tmd`)."""
    b = building(source)
    return attach_tmd(b, tmd(b, **tmd_options), dof=N_FLOORS)
