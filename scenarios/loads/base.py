"""The load layer's common parts: what a load kind is, what it produces, and the registry of kinds.

A *load kind* is a frozen dataclass registered with :func:`register` (the generic
:class:`scenarios.registry.Registry`). Its dataclass fields are the keys of its ``[load]`` table
(:attr:`LoadKind.keys`), with their units and bounds as :func:`scenarios.registry.key` metadata;
:func:`parse_load` validates a table against them (every error a :class:`~scenarios.ScenarioError` naming
the key, the expected and the received value; checks between keys in the kind's ``from_values``), and the
kind generates a :class:`LoadRecord` on the scenario's time grid (:meth:`LoadKind.generate`). Adding a load
kind touches one module: the kind's own file (plus one import line in ``scenarios/loads/__init__.py``); the
checks the kinds share are public in :mod:`scenarios.loads.keys`.

Two families of load:

* floor forces ``force`` (n_steps, n_floors), N: wind (along or across), white noise at the floors,
  recorded floor forces; applied to the plant's inputs ``F_1..F_n``;
* a base (ground) acceleration ``ground_acceleration`` (n_steps,), m/s^2: earthquakes; applied to the
  plant's input ``a_g`` (the structure's relative motion is forced by ``-M r a_g``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from ..errors import ScenarioError
from ..registry import Kind, Registry, check_keys
from .keys import n_samples, time_grid  # noqa: F401 -- their old import path (scenarios.loads.base)

__all__ = ["BuildingGeometry", "LoadKind", "LoadRecord", "LOAD_KINDS", "register", "load_kind", "parse_load",
           "check_keys"]


@dataclass(frozen=True)
class BuildingGeometry:
    """What a load generator needs to know about the building.

    Attributes
    ----------
    elevations : ndarray, shape (n_floors,)
        Height of each floor above the ground, m, floor 1 first.
    storey_heights : ndarray, shape (n_floors,)
        Height of each storey (floor i minus floor i - 1), m.
    width : float
        Width of the face the wind loads (across the wind direction for along-wind drag; the side the
        vortices shed from for across-wind lift), m (the benchmark: 42 m).
    depth : float
        Plan dimension along the wind, m (the benchmark: 42 m, square).
    floor_masses : ndarray, shape (n_floors,) or None
        Lumped floor masses, kg (for loads given as accelerations of the floors).
    """

    elevations: np.ndarray
    storey_heights: np.ndarray
    width: float = 42.0
    depth: float = 42.0
    floor_masses: np.ndarray | None = None

    @property
    def n_floors(self) -> int:
        return int(np.shape(self.elevations)[0])

    @classmethod
    def benchmark76(cls) -> BuildingGeometry:
        """The 76-storey benchmark: 306.1 m, 42 m x 42 m."""
        import structures as st

        t = st.benchmark76.floor_table()
        return cls(elevations=np.asarray(t["elevation"], dtype=float),
                   storey_heights=np.asarray(t["storey_height"], dtype=float), width=42.0, depth=42.0,
                   floor_masses=np.asarray(t["floor_mass"], dtype=float))


@dataclass(frozen=True)
class LoadRecord:
    """A load on a uniform time grid ``t_k = k dt``, k = 0 .. n_steps - 1; arrays read-only.

    Exactly one of ``force`` and ``ground_acceleration`` is set.

    Attributes
    ----------
    kind : str
        The load kind's scenario name (``"across_wind"``, ...).
    dt : float
        Time step, s.
    force : ndarray, shape (n_steps, n_floors), or None
        Floor forces, N (zero-mean fluctuating part unless the kind says otherwise).
    ground_acceleration : ndarray, shape (n_steps,), or None
        Base acceleration, m/s^2.
    mean_force : ndarray, shape (n_floors,), or None
        Static part of the floor forces, N, when the kind has one (wind drag); ``force`` never includes it
        unless ``include_mean`` was asked for.
    info : dict
        Descriptive figures of the draw (e.g. ``strouhal_frequency_hz``, ``pga_m_s2``), SI units, for logs.

    A reader that does not need the whole array reads :meth:`block` by :meth:`block_span`: a long or
    non-stationary record (:class:`~scenarios.loads.segmented.StreamedLoadRecord`, ``streamed``) then stays
    in memory a few segments at a time, and ``force`` / ``ground_acceleration`` materialise it whole.
    """

    kind: str
    dt: float
    force: np.ndarray | None = None
    ground_acceleration: np.ndarray | None = None
    mean_force: np.ndarray | None = None
    info: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if (self.force is None) == (self.ground_acceleration is None):
            raise ScenarioError(f"load {self.kind!r}: expected exactly one of force and ground_acceleration")
        for name in ("force", "ground_acceleration", "mean_force"):
            a = getattr(self, name)
            if a is not None:
                a.setflags(write=False)

    @property
    def n_steps(self) -> int:
        a = self.force if self.force is not None else self.ground_acceleration
        return int(a.shape[0])

    @property
    def streamed(self) -> bool:
        """False: the arrays are in memory (a long or scheduled wind load is a
        :class:`~scenarios.loads.segmented.StreamedLoadRecord`, computed block by block)."""
        return False

    @property
    def n_columns(self) -> int:
        """Floors of ``force`` (1 for a ground acceleration)."""
        return 1 if self.force is None else int(self.force.shape[1])

    def block_span(self, k: int) -> tuple[int, int]:
        """``(start, stop)`` of the block holding sample ``k`` that :meth:`block` serves without copying: the
        whole record here."""
        return 0, self.n_steps

    def block(self, start: int, stop: int) -> np.ndarray:
        """Samples ``start:stop`` of ``force`` (shape (stop - start, n_floors), N) or of ``ground_acceleration``
        (shape (stop - start,), m/s^2), read-only: what a reader of a record of any length uses."""
        a = self.force if self.force is not None else self.ground_acceleration
        return a[start:stop]

    @property
    def is_seismic(self) -> bool:
        return self.ground_acceleration is not None

    @property
    def time(self) -> np.ndarray:
        """``k dt``, s, shape (n_steps,)."""
        return np.arange(self.n_steps) * self.dt

    def window(self, start: int, stop: int | None = None) -> LoadRecord:
        """The samples ``start:stop`` as a record of its own (time restarts at 0)."""
        f = None if self.force is None else np.array(self.force[start:stop])
        g = None if self.ground_acceleration is None else np.array(self.ground_acceleration[start:stop])
        return LoadRecord(kind=self.kind, dt=self.dt, force=f, ground_acceleration=g,
                          mean_force=self.mean_force, info=dict(self.info))


class LoadKind(Kind):
    """Base of the load kinds (subclasses are frozen dataclasses registered with :func:`register`).

    Class attributes
    ----------------
    name : str
        The ``[load] kind`` value.
    keys : tuple of str
        Every key the kind's ``[load]`` table accepts besides ``kind`` (its key fields; unknown keys are errors).
    seismic : bool
        Whether the kind produces a ground acceleration (else floor forces).
    """

    name: ClassVar[str] = ""
    seismic: ClassVar[bool] = False
    key_style: ClassVar[str] = "bounded"
    section: ClassVar[str] = "load"

    def generate(self, building: BuildingGeometry, *, duration: float, dt: float,
                 rng: np.random.Generator) -> LoadRecord:
        """The load on ``t_k = k dt``, ``k = 0 .. round(duration / dt)`` (so ``round(duration / dt) + 1``
        samples), drawn from ``rng`` (deterministic kinds ignore it)."""
        raise NotImplementedError

    def describe(self) -> str:
        """One line for logs and reports."""
        return self.name

    def check_grid(self, *, dt: float, duration: float) -> None:
        """Refuse keys that cannot work on this time grid (step ``dt`` s, run ``duration`` s), e.g. a band limit
        above the Nyquist frequency, with a :class:`ScenarioError` naming the key. Called when a scenario is
        made, before anything is built or drawn; :meth:`generate` checks the same again. Default: nothing."""

    def check_building(self, *, n_floors: int) -> None:
        """Refuse a load that cannot act on a building of ``n_floors`` floors (e.g. recorded floor forces with
        another column count), with a :class:`ScenarioError` naming the key. Called when a scenario is made,
        beside :meth:`check_grid`. Default: nothing."""

    def held_samples(self, *, duration: float, dt: float) -> float:
        """Samples of the kind's record over ``duration`` s at ``dt`` s that a run holds in memory at once
        (:func:`scenarios.environment.memory_use`): all of them, ``duration / dt + 1`` (a float, as the memory
        estimate counts), unless the kind streams its record in blocks."""
        return duration / dt + 1

    def training_variant(self) -> LoadKind:
        """The load of a training run, which must be stationary and as long as the training asks: the kind
        itself by default; a transient kind (an enveloped earthquake) returns its stationary version."""
        return self


#: Registered load kinds by scenario name.
LOAD_KINDS = Registry("load", section="load", sorted_names=True)

#: Class decorator: make a load kind a frozen dataclass and add it to :data:`LOAD_KINDS` under ``cls.name``.
register = LOAD_KINDS.register


def load_kind(name: str) -> type[LoadKind]:
    """The registered kind ``name``, or a ScenarioError listing the kinds."""
    return LOAD_KINDS.lookup(name)


def parse_load(table: dict[str, Any], *, section: str = "load", base_dir: Path | None = None) -> LoadKind:
    """A ``[load]`` table -> its validated load kind instance; ``base_dir`` resolves relative file paths (the
    scenario file's folder)."""
    return LOAD_KINDS.parse(table, section=section, context={"base_dir": base_dir})
