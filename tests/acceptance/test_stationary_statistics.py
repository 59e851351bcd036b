"""Stationary runs: after the main job's warm-up the building's response has its stationary statistics.

The reference is random-vibration theory on the plant's own matrices: for independent white floor forces of
two-sided PSD sigma^2 (the ``white_noise`` kind's ``intensity``), the stationary state covariance P solves
A P + P A' + B_w sigma^2 B_w' = 0, and var(x_76) = c' P c (the integral of |H|^2 S over frequency).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.signal import cont2discrete

import structures as st
from scenarios.loads import BuildingGeometry, parse_load
from scenarios.run import Building, warmup_time
from scenarios.scenario import load as load_scenario

SIGMA = 1e5  # N/sqrt(Hz) at every floor, the shipped white-noise scenario's intensity


def _theory_rms_roof(plant, sigma: float) -> float:
    A = plant.A0
    B = plant.B_w
    P = sla.solve_continuous_lyapunov(A, -(sigma**2) * B @ B.T)
    c = np.zeros(plant.n_states)
    i76 = plant.output_index("x_76")
    c[:] = plant.output_matrices()[0][i76]
    return float(np.sqrt(c @ P @ c))


def test_uncontrolled_rms_after_the_warmup_equals_random_vibration_theory():
    """128 independent 600 s runs of the bare building, each after the main job's warm-up, through the
    ``white_noise`` kind's own records: the mean square of x_76 over the 600 s equals theory within 5 %.

    One 600 s record cannot show 5 %: the first mode (0.16 Hz, 1 %) has a correlation time of about 100 s,
    and the mean square over T = 600 s scatters with a relative standard deviation of 0.30-0.37 per record
    (measured; (2 zeta omega T)^-1/2 = 0.29 for a single mode). Over 128 records that is 3.3 % on the mean
    square, 1.7 % on the RMS, so 5 % on the RMS is 3 standard deviations. The same records played from rest
    at t = 0 (same forces, zero initial state: a paired comparison) read low, which the last assertion checks
    (the test can fail)."""
    bare = st.benchmark76.building()
    plant = bare.plant()
    theory = _theory_rms_roof(plant, SIGMA)
    sc = load_scenario("benchmark76-whitenoise")
    b = Building(bare_model=bare, model=None, plant=None, bare_plant=None, geometry=None, tmd_floor=76)
    warm = warmup_time(sc, b)
    dt, duration, n_seeds = 0.1, 600.0, 128
    # modal truncation for speed (checked: modes above 10 change the theoretical x_76 RMS by < 1e-3); exact
    # ZOH discretisation, the white-noise kind's convention (force held over each step)
    small = bare.plant(modes=10)
    assert _theory_rms_roof(small, SIGMA) == pytest.approx(theory, rel=1e-3)
    Ad, Bd, *_ = cont2discrete((small.A0, small.B_w, np.eye(small.n_states), 0), dt, method="zoh")
    c76 = small.output_matrices()[0][small.output_index("x_76")]
    kind = parse_load({"kind": "white_noise", "intensity": SIGMA})
    geo = BuildingGeometry.benchmark76()
    n_warm, n = int(round(warm / dt)), int(round(duration / dt))
    modal = np.empty((n_warm + n, n_seeds, small.n_states))
    for s in range(n_seeds):
        f = kind.generate(geo, duration=(n_warm + n - 1) * dt, dt=dt, rng=np.random.default_rng(s)).force
        modal[:, s] = f @ Bd.T
    x = np.zeros((n_seeds, small.n_states))
    ms_warm, ms_rest = np.zeros(n_seeds), np.zeros(n_seeds)
    for k in range(n_warm + n):
        if k == n_warm:
            x_rest = np.zeros_like(x)
        if k >= n_warm:
            ms_warm += (x @ c76) ** 2
            ms_rest += (x_rest @ c76) ** 2
            x_rest = x_rest @ Ad.T + modal[k]
        x = x @ Ad.T + modal[k]
    rms_warm = float(np.sqrt(np.mean(ms_warm / n)))
    rms_rest = float(np.sqrt(np.mean(ms_rest / n)))
    assert rms_warm == pytest.approx(theory, rel=0.05)
    # from rest the mean square misses about 1 / (2 zeta omega T) of its value (8 %): about 4 % on the RMS
    assert rms_rest < rms_warm * 0.98
