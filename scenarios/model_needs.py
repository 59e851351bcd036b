"""The models a controller kind needs, declared as types and resolved in one place.

A controller kind lists what its build reads from the training stage as types
(:attr:`scenarios.controllers.ControllerKind.needs`)::

    needs = (PredictorModel,)     # scenarios.training.PredictorModel: the output-only predictor (lq, smpc)
    needs = (IdentifiedSDE,)      # masmpc.IdentifiedSDE: the paper's SDE (paper_smpc)
    needs = (LoadSample,)         # a load record of the scenario's kind (the full-knowledge clipped_lqg)

The training stage (:func:`scenarios.training_stage.train_models`) runs the training run when a listed kind
needs anything, identifies the models of :data:`IDENTIFIED` that are needed and hands them to the builds as
``BuildContext.models[name]`` with the names of :data:`MODEL_NAMES`; a :class:`LoadSample` is the training
run's load record (``BuildContext.load_sample``).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from masmpc import IdentifiedSDE

from .errors import ScenarioError
from .predictor_model import PredictorModel

__all__ = ["IDENTIFIED", "MODEL_NAMES", "LoadSample", "identifies_a_model", "need_names", "needs_of"]


@dataclass(frozen=True)
class LoadSample:
    """A load record of the scenario's kind drawn independently of the evaluation runs (the training run's).

    Attributes
    ----------
    values : ndarray, shape (n, n_floors) or (n,)
        Floor forces, N, or for a ground motion the base acceleration, m/s^2, at ``dt``.
    dt : float
        Sample interval, s.
    ground_motion : bool
        Whether ``values`` is a base acceleration.
    """

    values: np.ndarray
    dt: float
    ground_motion: bool = False


#: The name of each model type in ``BuildContext.models`` / ``ScenarioResult.models`` (and in ``Scenario.needs``).
MODEL_NAMES: dict[type, str] = {IdentifiedSDE: "sde", PredictorModel: "predictor", LoadSample: "load_sample"}
#: The model types identified from the training run's record (a LoadSample is the record's load itself).
IDENTIFIED: tuple[type, ...] = (IdentifiedSDE, PredictorModel)


def needs_of(kinds: Iterable) -> tuple[type, ...]:
    """The model types the controller kinds ``kinds`` need, each once, in the order they are listed.

    Raises
    ------
    ScenarioError
        A kind lists something that is not one of the model types of :data:`MODEL_NAMES`.
    """
    out: list[type] = []
    for kind in kinds:
        for need in kind.needs:
            if need not in MODEL_NAMES:
                names = ", ".join(t.__name__ for t in MODEL_NAMES)
                raise ScenarioError(f"controllers.{getattr(kind, 'label', kind)}: needs must list model types "
                                    f"({names}), got {need!r}")
            if need not in out:
                out.append(need)
    return tuple(out)


def need_names(needs: Iterable[type]) -> tuple[str, ...]:
    """The names of the model types ``needs`` (:data:`MODEL_NAMES`: ``"sde"``, ``"predictor"``, ``"load_sample"``)."""
    return tuple(MODEL_NAMES[t] for t in needs)


def identifies_a_model(kind) -> bool:
    """Whether the controller kind ``kind`` needs a model identified from the training run (:data:`IDENTIFIED`)."""
    return any(t in IDENTIFIED for t in kind.needs)
