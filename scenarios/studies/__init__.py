"""Studies: many runs of the scenarios and what they measure, beside the single run of :mod:`scenarios.run`.

Two subpackages:

:mod:`scenarios.studies.sweeps`
    a scenario over a grid of its keys and several load draws, one Dask task per case (``masmpc sweep``):
    :func:`~scenarios.studies.sweeps.sweep`, :class:`~scenarios.studies.sweeps.SweepResult`.
:mod:`scenarios.studies.reproduce`
    the seed paper's experiments re-measured on the true systems, one module per experiment, and their
    tables and figures (``masmpc reproduce``): :func:`~scenarios.studies.reproduce.reproduce`,
    :data:`~scenarios.studies.reproduce.EXPERIMENTS`.

The old paths ``scenarios.sweeps`` and ``scenarios.reproduce`` (and their submodules) name the same modules
for one release.
"""

from . import reproduce, sweeps

__all__ = ["reproduce", "sweeps"]
