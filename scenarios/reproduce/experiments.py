"""Old path of the paper's Lotka-Volterra and Lorenz experiments, kept for one release.

They are now one module per experiment in :mod:`scenarios.studies.reproduce` (``table2``, ``noise``,
``setpoint``, ``deadtime``) with their shared pieces in :mod:`scenarios.studies.reproduce.common`; this
module re-exports the public names the old ``experiments`` module had. Import from the new modules.
"""

from ..studies.reproduce.common import (  # noqa: F401
    NOISE_PERCENT,
    PREDICTION_PATHS,
    PROBE_HOLD,
    SETUPS,
    TRAIN_DT,
    TRAIN_PATHS,
    TRAIN_STEPS,
    SystemSetup,
    Training,
    common_noise_paths,
    control_true_system,
    diffusion_ratio,
    support_score,
    train,
)
from ..studies.reproduce.deadtime import DEADTIME, run_deadtime  # noqa: F401
from ..studies.reproduce.noise import NOISE_LEVELS, run_noise  # noqa: F401
from ..studies.reproduce.setpoint import SETPOINT_END, SETPOINT_START, run_setpoint, setpoint_schedule  # noqa: F401
from ..studies.reproduce.table2 import (  # noqa: F401
    LSTM_EPOCHS,
    LSTM_MISSING,
    PAPER_TABLE2,
    lstm_unavailable,
    run_table2,
)

__all__ = ["LSTM_EPOCHS", "NOISE_LEVELS", "PAPER_TABLE2", "SETUPS", "SystemSetup", "run_deadtime", "run_noise",
           "run_setpoint", "run_table2", "setpoint_schedule"]
