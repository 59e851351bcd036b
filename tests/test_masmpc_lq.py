"""lq_gain: the LQR on a predictor's companion form equals python-control's dlqr and stabilises it."""

import control
import numpy as np
import pytest

from masmpc.errors import ControlError
from masmpc.lq import LQDesign, lq_gain
from masmpc.predictor import LinearPredictor

# an ARX(2) with 2 outputs and 1 input (spectral radius 0.78); the same as in test_masmpc_varx
A2 = np.array([[[1.5, 0.1], [0.0, 1.2]], [[-0.7, 0.0], [0.05, -0.5]]])
B2 = np.array([[[1.0], [0.5]], [[0.3], [0.0]]])


def _model(**kw):
    args = dict(A=A2, B=B2, noise_cov=np.diag([0.01, 0.02]), dt=0.1, y_scale=[2.0, 3.0], u_scale=[0.5])
    args.update(kw)
    return LinearPredictor(**args)


def test_gain_equals_dlqr_on_the_physical_weights():
    m = _model()
    d = lq_gain(m, Q_outputs=[1.0, 0.5], R=0.1)
    assert isinstance(d, LQDesign) and d.K.shape == (1, m.n_states)
    # the same cost written in physical units: y / y_scale and u / u_scale
    Qz = m.H.T @ np.diag([1.0 / 2.0 ** 2, 0.5 / 3.0 ** 2]) @ m.H
    Ru = np.array([[0.1 / 0.5 ** 2]])
    K, S, _ = control.dlqr(m.F, m.G, Qz, Ru)
    # two Riccati solvers on a 5-state problem: agreement to ~1e-12 relative, 1e-9 leaves room
    np.testing.assert_allclose(d.K, K, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(d.P, S, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(d.Q_z, Qz, rtol=1e-14)
    np.testing.assert_allclose(d.R_u, Ru, rtol=1e-14)
    np.testing.assert_allclose(np.sort(np.abs(d.closed_loop_poles)), np.sort(np.abs(np.linalg.eigvals(
        m.F - m.G @ K))), atol=1e-9)
    assert d.closed_loop_spectral_radius < 1
    z = np.arange(m.n_states, dtype=float)
    np.testing.assert_allclose(d.command(z), -K @ z, rtol=1e-9)


def test_weights_are_unit_free():
    # the same system in other units (outputs in mm, the input in kN) gives the same scaled design
    m = _model()
    k_mm = 1e3
    m2 = LinearPredictor(A=A2, B=B2 * k_mm / 1e-3, noise_cov=m.noise_cov * k_mm ** 2, dt=0.1,
                         y_scale=m.y_scale * k_mm, u_scale=m.u_scale * 1e-3)
    d1 = lq_gain(m, Q_outputs=1.0, R=0.3)
    d2 = lq_gain(m2, Q_outputs=1.0, R=0.3)
    np.testing.assert_allclose(d2.closed_loop_poles.real.sum(), d1.closed_loop_poles.real.sum(), rtol=1e-9)
    # u[kN] = 1e-3 u[N], z's outputs in mm: K2 = 1e-3 K1 / 1e3 on output entries, 1e-3 K1 / 1e-3 on inputs
    Dz = np.concatenate([np.full(4, k_mm), np.full(1, 1e-3)])
    np.testing.assert_allclose(d2.K, d1.K * 1e-3 / Dz, rtol=1e-8)


def test_lq_reduces_the_output_variance_on_the_predictor():
    m = _model()
    d = lq_gain(m, Q_outputs=[1.0, 1.0], R=0.01)
    rng = np.random.default_rng(0)
    n = 5000  # 500 s of samples; the variance ratio's sampling error is a few %
    L = np.linalg.cholesky(m.noise_cov)
    e = rng.standard_normal((n, 2)) @ L.T
    z_open = np.zeros(m.n_states)
    z_cl = np.zeros(m.n_states)
    y_open = np.empty((n, 2))
    y_cl = np.empty((n, 2))
    for k in range(n):
        z_open = m.F @ z_open + m.E @ e[k]
        z_cl = m.F @ z_cl + m.G @ d.command(z_cl) + m.E @ e[k]
        y_open[k], y_cl[k] = m.H @ z_open, m.H @ z_cl
    # cheap control (R = 0.01) can cancel most of the open-loop dynamics: the closed-loop variance of the
    # scaled outputs is near the innovations' (measured 0.29 of the open loop); 0.5 is a loose bound
    ratio = np.sum(y_cl.var(axis=0) / m.y_scale ** 2) / np.sum(y_open.var(axis=0) / m.y_scale ** 2)
    assert ratio < 0.5


@pytest.mark.parametrize("kwargs, match", [
    (dict(Q_outputs=[1.0, 1.0, 1.0], R=1.0), r"Q_outputs: expected finite values of shape \(2,\)"),
    (dict(Q_outputs=[-1.0, 1.0], R=1.0), r"Q_outputs: expected positive semidefinite"),
    (dict(Q_outputs=1.0, R=0.0), r"R: expected positive definite"),
    (dict(Q_outputs=1.0, R=1.0, u_scale=[-1.0]), r"u_scale: expected 1 finite values > 0"),
])
def test_lq_gain_rejects_bad_weights(kwargs, match):
    with pytest.raises(ControlError, match=match):
        lq_gain(_model(), **kwargs)


def test_lq_gain_needs_scales_and_an_input():
    with pytest.raises(ControlError, match=r"y_scale: the predictor has none stored"):
        lq_gain(_model(y_scale=None), Q_outputs=1.0, R=1.0)
    d = lq_gain(_model(y_scale=None), Q_outputs=1.0, R=1.0, y_scale=[2.0, 3.0])
    np.testing.assert_array_equal(d.y_scale, [2.0, 3.0])
    out_only = LinearPredictor(A=A2, B=np.zeros((2, 2, 0)), noise_cov=np.eye(2), dt=0.1, y_scale=[1.0, 1.0])
    with pytest.raises(ControlError, match=r"n_controls = 0"):
        lq_gain(out_only, Q_outputs=1.0, R=np.zeros((0, 0)))
    with pytest.raises(ControlError, match=r"predictor: expected a LinearPredictor"):
        lq_gain(object(), Q_outputs=1.0, R=1.0)
