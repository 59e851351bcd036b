"""What every run of a scenario records: one list of signals for the runs and the memory estimate.

The runs (:mod:`scenarios.runs`, :mod:`scenarios.training_stage`) ask the master for these signals, and
:attr:`scenarios.Scenario.memory_estimate` counts their columns (:func:`channels`), so the two cannot drift
apart. Each recording also keeps its time column.

=============== ============================================================= =====================
run             signals                                                       columns on n floors
=============== ============================================================= =====================
uncontrolled    ``plant.x``, ``plant.a`` (the bare building's floors)         2 n
TMD run         also ``plant.stroke``, ``plant.damping``,                     2 n + 5 + the damper's
                ``plant.damper_force``, ``plant.damper_power``,               extras
                ``plant.a_tmd``; the damper device's extras
                (:attr:`scenarios.damper.DamperKind.record`)
training run    ``sensors.y`` (the 4 sensors), ``plant.damping``              4 + 1
=============== ============================================================= =====================

The external components' Real outputs (``[[components]]``) are added by the master of the uncontrolled and
TMD runs (:meth:`scenarios.components.ScenarioMaster.recorded_outputs`), not by the training run.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

__all__ = ["TRAINING_RECORD", "TMD_RECORD", "UNCONTROLLED_RECORD", "Recording", "channels", "channels_per_run",
           "recording"]

#: Signals of the uncontrolled run (floor displacements, m, and absolute accelerations, m/s^2).
UNCONTROLLED_RECORD: tuple[str, ...] = ("plant.x", "plant.a")
#: Signals of every TMD run (besides the damper device's extras).
TMD_RECORD: tuple[str, ...] = ("plant.x", "plant.a", "plant.stroke", "plant.damping", "plant.damper_force",
                               "plant.damper_power", "plant.a_tmd")
#: Signals of the training run (the measured sensors and the applied damping).
TRAINING_RECORD: tuple[str, ...] = ("sensors.y", "plant.damping")
#: Vector signals: their width by the building's floors (``"floors"``) or the sensors (``"sensors"``).
_VECTOR = {"plant.x": "floors", "plant.a": "floors", "sensors.y": "sensors"}


@dataclass(frozen=True)
class Recording:
    """The signals each run of one scenario records.

    Attributes
    ----------
    uncontrolled, tmd, training : tuple of str
        Master signals (``"<component>.<variable>"``) of the uncontrolled run, of every TMD run (with the
        damper device's extras) and of the training run.
    """

    uncontrolled: tuple[str, ...]
    tmd: tuple[str, ...]
    training: tuple[str, ...]


def recording(damper_record: Sequence[str] = ()) -> Recording:
    """The signals of the runs with a damper device recording ``damper_record`` besides the TMD run's
    (:attr:`scenarios.damper.DamperKind.record`; empty for the ideal dashpot)."""
    return Recording(uncontrolled=UNCONTROLLED_RECORD, tmd=(*TMD_RECORD, *damper_record), training=TRAINING_RECORD)


def channels(signals: Sequence[str], *, n_floors: int, n_sensors: int = 4) -> int:
    """Columns a recording of ``signals`` keeps per sample: each signal's width (``n_floors`` for the floor
    vectors, ``n_sensors`` for the sensors, 1 for a scalar) plus the time column."""
    widths = {"floors": n_floors, "sensors": n_sensors}
    return 1 + sum(widths[_VECTOR[s]] if s in _VECTOR else 1 for s in signals)


def channels_per_run(n_floors: int, damper_record: Sequence[str] = ()) -> dict[str, int]:
    """Columns per sample (time included) of the ``"uncontrolled"``, ``"tmd"`` and ``"training"`` runs on
    ``n_floors`` floors (:func:`channels` of :func:`recording`)."""
    sig = recording(damper_record)
    return {"uncontrolled": channels(sig.uncontrolled, n_floors=n_floors),
            "tmd": channels(sig.tmd, n_floors=n_floors), "training": channels(sig.training, n_floors=n_floors)}
