"""Step 0 of the quality gate (:func:`scenarios.training.input_informative`) over many records: the known
input must lower the held-out one-step prediction error of some output by 10 % before any design is tried.

The records are the cheapest that show it: two lightly damped oscillators driven by white noise stand for
the building's top floor and the TMD (outputs ``[x_floor, v_floor, x_tmd, v_tmd]``), under a random damping
probe. Without coupling the damping has no effect on them, and the input must be found uninformative on
every record; the control: the same records where the damper's force departure ``-(c - c_nominal) sv``
accelerates the second oscillator (a 30 t "TMD"), found informative on every record (the test can fail).
"""

import numpy as np
import pytest
from scipy.linalg import expm

from masmpc.varx import identify_varx
from scenarios.scenario import TrainingSpec
from scenarios.training import SV_WEIGHTS, input_informative, predictor_data

C_NOM, C_MIN, C_MAX = 69.5e3, 0.0, 208.6e3
DT, N, SEEDS = 0.01, 40000, range(32)  # 400 s per record
SPEC = TrainingSpec(duration=400.0, sample_dt=0.2, min_order=20, max_order=20)
OSCILLATORS = ((0.15, 0.03, 0.1), (0.16, 0.04, 0.5))  # Hz, damping ratio, noise amplitude (m/s^2 sqrt(s))


def _records(mass):
    """Records of every seed at once: y (N, seeds, 4) and the probe's damping c (N, seeds); ``mass`` (kg) of
    the second oscillator on which the damper's force departure acts (None: no coupling)."""
    rngs = [np.random.default_rng(s) for s in SEEDS]
    amp = np.array([a for *_, a in OSCILLATORS])
    e = np.stack([r.standard_normal((N, 2)) for r in rngs], axis=1) * amp * np.sqrt(DT)
    c = np.stack([np.repeat(r.uniform(C_MIN, C_MAX, size=N // 50 + 1), 50)[:N] for r in rngs], axis=1)
    Ad = np.stack([expm(np.array([[0.0, 1.0], [-(2 * np.pi * f) ** 2, -4 * np.pi * f * z]]) * DT)
                   for f, z, _ in OSCILLATORS])  # (2, 2, 2): exact steps of each oscillator
    x = np.zeros((len(SEEDS), 2, 2))  # seed, oscillator, (position, velocity)
    y = np.empty((N, len(SEEDS), 4))
    for k in range(N):
        sv = x[:, 1, 1] - x[:, 0, 1]
        x = np.einsum("jab,sjb->sja", Ad, x)
        x[:, :, 1] += e[k]
        if mass is not None:
            x[:, 1, 1] -= (c[k] - C_NOM) * sv * DT / mass
        y[k] = x.reshape(len(SEEDS), 4)
    return y, c


def _informative(mass):
    y, c = _records(mass)
    every = int(round(SPEC.sample_dt / DT))
    out = []
    for s in range(len(SEEDS)):
        ys, us = predictor_data(y[:, s], c[:, s], c_nominal=C_NOM, sv_weights=SV_WEIGHTS, every=every)
        fit = identify_varx(ys, us, SPEC.sample_dt, orders=[SPEC.min_order], validation=SPEC.validation,
                            output_names=("x_76", "v_76", "x_tmd", "v_tmd"), input_names=("u",))
        out.append(input_informative(ys, us, {SPEC.min_order: fit}, SPEC)[0])
    return np.array(out)


@pytest.mark.filterwarnings("ignore")
def test_an_input_without_effect_is_never_found_informative():
    # measured over the 32 records: the best per-output ratio of held-out errors with / without the input
    # 0.987-1.023 (mean 1.006, std 0.008); the 0.9 threshold is 13 standard deviations below the mean
    assert not np.any(_informative(None))


@pytest.mark.filterwarnings("ignore")
def test_an_input_that_acts_is_always_found_informative():
    # the control, a 30 t oscillator: measured 0.14-0.70 (mean 0.42, std 0.16), every record below 0.9 by
    # 1.3 standard deviations or more (with 50 t: 0.58-0.88, the detection's edge)
    assert np.all(_informative(3e4))
