"""Linear-quadratic regulator on the companion form of a linear predictor (an LQG with a known state).

The state ``z_k`` of a :class:`masmpc.predictor.LinearPredictor` is made of measured outputs and applied
inputs, so it is known exactly at every instant and the certainty-equivalent LQG on the innovations model
is an LQR on ``z`` (the innovation is white and independent of ``z_k``; Astrom, *Introduction to Stochastic
Control Theory*, 1970, ch. 8; Ljung 1999, section 4.3). :func:`lq_gain` minimises::

    J = E sum_k ( ys_k^T Q ys_k + us_k^T R us_k ),   ys_k = y_k / y_scale,   us_k = u_k / u_scale

i.e. the weights act on **scaled** signals: each output divided by ``y_scale`` (by default the
predictor's ``y_scale``, the training RMS from :func:`masmpc.varx.identify_varx`) and each input by
``u_scale`` (by default the predictor's ``u_scale``, its training RMS; pass e.g. the half-range of an
actuator force instead). ``Q = 1, R = 0.1`` then means "a unit of typical output is worth ten units of
typical input", whatever the physical units. The Riccati equation is solved by
:func:`scipy.linalg.solve_discrete_are` on the state scaled the same way (well conditioned), and the gain
is returned in physical units: ``u = -K z``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_discrete_are

from .errors import ControlError
from .predictor import LinearPredictor

__all__ = ["LQDesign", "lq_gain"]


@dataclass(frozen=True, eq=False)
class LQDesign:
    """A discrete LQ state feedback ``u_k = -K z_k`` on a predictor's companion state.

    Attributes
    ----------
    K : ndarray, shape (nu, nz)
        Gain in physical units (input unit per state-entry unit).
    P : ndarray, shape (nz, nz)
        Solution of the discrete algebraic Riccati equation for the physical state: the optimal
        cost-to-go of the deterministic problem is ``z^T P z`` (dimensionless: the cost is on scaled signals).
    Q_z : ndarray, shape (nz, nz)
        The state weight ``H^T diag(1/y_scale) Q diag(1/y_scale) H`` in physical units.
    R_u : ndarray, shape (nu, nu)
        The input weight ``diag(1/u_scale) R diag(1/u_scale)`` in physical units.
    Q_outputs : ndarray, shape (ny, ny)
        Weight on the scaled outputs, as given.
    R : ndarray, shape (nu, nu)
        Weight on the scaled inputs, as given.
    y_scale : ndarray, shape (ny,)
        Output scales used (output units).
    u_scale : ndarray, shape (nu,)
        Input scales used (input units).
    closed_loop_poles : ndarray of complex, shape (nz,)
        Eigenvalues of ``F - G K``.
    closed_loop_spectral_radius : float
        Their largest modulus (< 1: stable).
    open_loop_spectral_radius : float
        That of ``F``.
    """

    K: np.ndarray
    P: np.ndarray
    Q_z: np.ndarray
    R_u: np.ndarray
    Q_outputs: np.ndarray
    R: np.ndarray
    y_scale: np.ndarray
    u_scale: np.ndarray
    closed_loop_poles: np.ndarray
    closed_loop_spectral_radius: float
    open_loop_spectral_radius: float

    def terminal_weight(self) -> np.ndarray:
        """``P - Q_z``, shape (nz, nz): the cost-to-go from the state after the last stage of a finite horizon
        (whose own output cost the horizon already counts), for a terminal cost ``z_N' (P - Q_z) z_N``
        (:class:`masmpc.predictor_smpc.PredictorSMPC`'s ``terminal``). Positive semi-definite:
        ``(F - G K)' P (F - G K) + K' R_u K``."""
        T = self.P - self.Q_z
        return 0.5 * (T + T.T)

    def command(self, z) -> np.ndarray:
        """``u = -K z`` for a companion state ``z`` of shape (nz,); returns shape (nu,).

        Raises
        ------
        ControlError
            ``z`` of another shape, not numbers, or with a NaN or infinite entry (never a NaN command), or a
            command that overflows.
        """
        try:
            z = np.asarray(z, dtype=float)
        except (TypeError, ValueError):
            raise ControlError(f"z: expected a companion state of {self.K.shape[1]} numbers, got "
                               f"{type(z).__name__}") from None
        if z.shape != (self.K.shape[1],):
            raise ControlError(f"z: expected shape ({self.K.shape[1]},), got {z.shape}")
        bad = np.flatnonzero(~np.isfinite(z))
        if bad.size:
            raise ControlError(f"z: expected finite values (the measured outputs and applied inputs of the "
                               f"companion state), got {float(z[bad[0]])!r} at entry {int(bad[0])}")
        with np.errstate(over="ignore", invalid="ignore"):
            u = -(self.K @ z)
        if not np.all(np.isfinite(u)):
            raise ControlError(f"z: the command -K z overflows (largest |z| entry {np.max(np.abs(z)):.3g}); "
                               f"expected a state of the predictor's scale")
        return u


def _weight(name: str, W, n: int) -> np.ndarray:
    try:
        W = np.asarray(W, dtype=float)
    except (TypeError, ValueError):
        raise ControlError(f"{name}: expected a number, ({n},) or ({n}, {n}) array") from None
    if W.ndim == 0:
        W = np.full(n, float(W))
    if W.shape == (n,):
        W = np.diag(W)
    if W.shape != (n, n) or not np.all(np.isfinite(W)):
        raise ControlError(f"{name}: expected finite values of shape ({n},) or ({n}, {n}), got {W.shape}")
    if not np.allclose(W, W.T):
        raise ControlError(f"{name}: expected a symmetric matrix")
    return 0.5 * (W + W.T)


def _scale(name: str, given, default, n: int) -> np.ndarray:
    s = default if given is None else given
    if s is None:
        raise ControlError(f"{name}: the predictor has none stored; expected {n} positive scales")
    s = np.asarray(s, dtype=float)
    if s.ndim == 0:
        s = np.full(n, float(s))
    if s.shape != (n,) or not np.all(np.isfinite(s)) or np.any(s <= 0):
        raise ControlError(f"{name}: expected {n} finite values > 0, got {s!r}")
    return s


def lq_gain(predictor: LinearPredictor, *, Q_outputs, R, y_scale=None, u_scale=None) -> LQDesign:
    """Infinite-horizon discrete LQR on the predictor's companion form, weights on scaled signals.

    Parameters
    ----------
    predictor : LinearPredictor
        Any object with ``F, G, H`` and the sizes of the protocol; the scales default to its ``y_scale``
        and ``u_scale``.
    Q_outputs : float or array_like, shape (ny,) or (ny, ny)
        Weight on the scaled outputs ``y / y_scale`` (positive semidefinite).
    R : float or array_like, shape (nu,) or (nu, nu)
        Weight on the scaled inputs ``u / u_scale`` (positive definite).
    y_scale : float or array_like, shape (ny,), optional
        Output scales (output units); default ``predictor.y_scale``.
    u_scale : float or array_like, shape (nu,), optional
        Input scales (input units), e.g. the actuator's half-range; default ``predictor.u_scale``.

    Returns
    -------
    LQDesign

    Raises
    ------
    ControlError
        On bad weights or scales, a predictor without inputs, or a Riccati equation without a stabilising
        solution (e.g. an uncontrollable unstable mode).
    """
    for attr in ("F", "G", "H", "n_outputs", "n_controls", "n_states", "order"):
        if not hasattr(predictor, attr):
            raise ControlError(f"predictor: expected a LinearPredictor (missing {attr!r}), got "
                               f"{type(predictor).__name__}")
    ny, nu, p = predictor.n_outputs, predictor.n_controls, predictor.order
    if nu < 1:
        raise ControlError("predictor: expected at least one input to control, got n_controls = 0")
    Q = _weight("Q_outputs", Q_outputs, ny)
    Rw = _weight("R", R, nu)
    if np.linalg.eigvalsh(Q).min() < -1e-12 * max(float(np.abs(Q).max()), 1.0):
        raise ControlError("Q_outputs: expected positive semidefinite")
    if np.linalg.eigvalsh(Rw).min() <= 0:
        raise ControlError("R: expected positive definite")
    ys = _scale("y_scale", y_scale, getattr(predictor, "y_scale", None), ny)
    us = _scale("u_scale", u_scale, getattr(predictor, "u_scale", None), nu)
    F, G, H = (np.asarray(predictor.F), np.asarray(predictor.G), np.asarray(predictor.H))
    # scaled state z_s = z / D: output blocks by y_scale, input blocks by u_scale
    Dz = np.concatenate([np.tile(ys, p), np.tile(us, p - 1)])
    Fs = F * Dz[None, :] / Dz[:, None]
    Gs = G * us[None, :] / Dz[:, None]
    Hs = H * Dz[None, :] / ys[:, None]
    Qs = Hs.T @ Q @ Hs
    try:
        Ps = solve_discrete_are(Fs, Gs, Qs, Rw)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ControlError(f"predictor: the Riccati equation has no stabilising solution ({exc})") from None
    Ps = 0.5 * (Ps + Ps.T)
    Ks = np.linalg.solve(Rw + Gs.T @ Ps @ Gs, Gs.T @ Ps @ Fs)
    K = Ks * us[:, None] / Dz[None, :]
    P = Ps / np.outer(Dz, Dz)
    poles = np.linalg.eigvals(F - G @ K)
    rho_cl = float(np.abs(poles).max())
    if not np.all(np.isfinite(K)) or rho_cl >= 1.0:
        raise ControlError(f"predictor: the LQ closed loop is not stable (spectral radius {rho_cl:.6g}); "
                           "expected a stabilisable predictor")
    Qz = H.T @ (Q / np.outer(ys, ys)) @ H
    return LQDesign(K=K, P=P, Q_z=Qz, R_u=Rw / np.outer(us, us), Q_outputs=Q, R=Rw, y_scale=ys, u_scale=us,
                    closed_loop_poles=poles, closed_loop_spectral_radius=rho_cl,
                    open_loop_spectral_radius=float(np.abs(np.linalg.eigvals(F)).max()))
