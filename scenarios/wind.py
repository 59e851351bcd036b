"""Deprecated home of the along-wind loads: a re-export of :mod:`scenarios.loads.along_wind`.

The along-wind model moved into the load layer (``scenarios/loads/along_wind.py``, with the spectral
machinery in ``scenarios/loads/spectral.py``); this module keeps the old imports working meanwhile.
"""

from .loads.along_wind import (
    AX_POINT,
    AX_TIME,
    SPECTRA,
    WindField,
    WindLoads,
    along_wind_loads,
    benchmark76_loads,
    tributary_heights,
)

__all__ = [
    "SPECTRA",
    "WindField",
    "WindLoads",
    "along_wind_loads",
    "benchmark76_loads",
    "tributary_heights",
    "AX_TIME",
    "AX_POINT",
]
