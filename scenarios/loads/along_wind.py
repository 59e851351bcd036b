"""The load kind ``along_wind``: turbulent along-wind drag on the floors (the model of
:mod:`scenarios.loads.wind_field`, whose names this module also exports, their old import path).

Scenario keys: the fields of :class:`WindField` (``mean_speed`` required, m/s at ``reference_height``) and
``include_mean``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, ClassVar

import numpy as np

from ..errors import ScenarioError
from ..registry import key
from .base import BuildingGeometry, LoadKind, LoadRecord, register, time_grid
from .keys import cutoff, generator, vector
from .wind_field import (
    AX_POINT,
    AX_TIME,
    SPECTRA,
    WindField,
    WindLoads,
    along_wind_loads,
    benchmark76_loads,
    simulate_wind_loads,
    tributary_heights,
)

__all__ = [
    "SPECTRA",
    "WindField",
    "WindLoads",
    "AlongWind",
    "along_wind_loads",
    "benchmark76_loads",
    "tributary_heights",
    "AX_TIME",
    "AX_POINT",
]

_MIN_STEPS = 10


@register
@dataclass(frozen=True)
class AlongWind(LoadKind):
    """Load kind ``along_wind``: turbulent along-wind drag on the floors (the model of
    :mod:`scenarios.loads.wind_field`).

    Scenario keys: the fields of :class:`WindField` (``mean_speed`` required, m/s at
    ``reference_height``) and ``include_mean`` (default false).

    Attributes
    ----------
    field : WindField
        The wind climate and drag data.
    include_mean : bool
        Whether ``LoadRecord.force`` includes the drag of the mean wind (``LoadRecord.mean_force``);
        false: ``force`` is the fluctuating drag ``F - 0.5 rho C_D B h Ubar^2`` (its time mean is the small
        quadratic part ``0.5 rho C_D B h <u^2>``, under 10 % of the mean drag at the defaults).
    own_width : bool
        True when the scenario gave ``width``: the drag then acts on ``field.width``; false: on the
        building's face width (``BuildingGeometry.width``), whatever ``field.width`` says.
    """

    name: ClassVar[str] = "along_wind"
    key_style: ClassVar[str] = "interval"

    field: WindField = key(nested=True)
    include_mean: bool = key(False, doc="force includes the mean drag")
    own_width: bool = key(False, internal=True)

    def __post_init__(self) -> None:
        if not isinstance(self.field, WindField):
            raise ScenarioError(f"AlongWind.field: expected a WindField, received {type(self.field).__name__}")
        for name in ("include_mean", "own_width"):
            if not isinstance(getattr(self, name), bool):
                raise ScenarioError(f"AlongWind.{name}: expected a bool, received {getattr(self, name)!r}")

    @classmethod
    def from_values(cls, values: dict[str, Any], *, section: str, context: dict[str, Any]) -> AlongWind:
        """The wind field from its keys (``mean_speed`` required), the drag width the scenario's if given."""
        include_mean = values.pop("include_mean", False)
        return cls(field=WindField(**values), include_mean=include_mean, own_width="width" in values)

    def field_for(self, building: BuildingGeometry) -> WindField:
        """The wind field with the drag width that applies to ``building``."""
        return self.field if self.own_width else replace(self.field, width=float(building.width))

    def generate(self, building: BuildingGeometry, *, duration: float, dt: float,
                 rng: np.random.Generator | int) -> LoadRecord:
        """Drag forces on the floors, N, shape (round(duration / dt) + 1, n_floors), cutoff min(10 Hz, Nyquist).

        ``info``: ``top_mean_speed_m_s``, ``top_turbulence_intensity``, ``frequency_step_hz``,
        ``cutoff_frequency_hz``, ``field_period_s``.
        """
        duration, dt, n = time_grid(duration, dt, min_steps=_MIN_STEPS)
        wf = self.field_for(building)
        z = vector("building.elevations", building.elevations, unit="m")
        trib = tributary_heights(building.storey_heights)
        loads = simulate_wind_loads(wf, z, trib, n_steps=n, dt=dt, f_cut=cutoff(None, dt, "cutoff_frequency"),
                            frequency_step=None, rng=generator(rng), linearised=False)
        mean = loads.mean_force
        force = np.array(loads.force) if self.include_mean else loads.force - mean
        top = int(np.argmax(z))
        return LoadRecord(kind=self.name, dt=dt, force=force, mean_force=np.array(mean), info={
            "top_mean_speed_m_s": float(loads.mean_speed[top]),
            "top_turbulence_intensity": float(wf.sigma_u / loads.mean_speed[top]),
            "frequency_step_hz": loads.frequency_step,
            "cutoff_frequency_hz": loads.cutoff_frequency,
            "field_period_s": loads.period,
        })

    def describe(self) -> str:
        f = self.field
        mean = "with" if self.include_mean else "without"
        return (f"along_wind: {f.mean_speed:g} m/s at {f.reference_height:g} m (alpha {f.profile_exponent:g}), "
                f"{f.spectrum} spectrum, I {f.turbulence_intensity:g}, Davenport C_z {f.coherence_decay:g}, "
                f"C_D {f.drag_coefficient:g}, {mean} the mean drag")
