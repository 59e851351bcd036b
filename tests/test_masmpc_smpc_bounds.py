"""SMPC construction refuses command and increment bounds that leave no room (both solvers)."""

import numpy as np
import pytest
from masmpc_testlib import oscillator_sde as _sde

from masmpc import SMPC, ControlError


@pytest.mark.parametrize("solver", ["sqp", "slsqp"])
@pytest.mark.parametrize(("q", "kwargs", "match"), [
    (1, {"u_bounds": (0.5, 0.5)}, r"u_bounds: expected lo < hi for every command .*lo = 0\.5, hi = 0\.5 at index 0"),
    (2, {"u_bounds": ([-1.0, 0.3], [1.0, 0.3])}, r"u_bounds: .*lo = 0\.3, hi = 0\.3 at index 1"),
    (1, {"u_bounds": (np.inf, np.inf)}, r"u_bounds: .*lo = inf, hi = inf at index 0"),
    (1, {"u_bounds": (-np.inf, -np.inf)}, r"u_bounds: .*lo = -inf, hi = -inf at index 0"),
    (1, {"du_bounds": (0.0, 0.0)}, r"du_bounds: expected lo < hi for every increment .*lo = 0\.0, hi = 0\.0"),
    (2, {"du_bounds": ([-0.1, -0.2], [0.1, -0.2])}, r"du_bounds: .*at index 1"),
], ids=["fixed", "fixed-second", "plus-inf", "minus-inf", "du-zero", "du-fixed-second"])
def test_smpc_bounds_without_room_are_refused_at_construction(solver, q, kwargs, match):
    # refused at construction, not left to the solvers (SLSQP fails at the first step when every variable is fixed)
    with pytest.raises(ControlError, match=match):
        SMPC(_sde(q), dt=0.1, horizon=4, n_paths=4, solver=solver, rng=0, **kwargs)


def test_smpc_bounds_with_room_still_solve():
    # the narrowest range still works under both solvers and keeps the command inside it
    for solver in ("sqp", "slsqp"):
        ctrl = SMPC(_sde(), dt=0.1, horizon=4, n_paths=4, solver=solver, u_bounds=(0.5, 0.5 + 1e-9), rng=0)
        u = ctrl.step([0.1, 0.0], [0.0, 0.0]).u
        assert 0.5 <= u[0] <= 0.5 + 1e-9
