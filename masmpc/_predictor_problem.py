"""The sample-average problem of :class:`masmpc.PredictorSMPC` by Markov parameters (internal).

With the stacked outputs ``Y = [y_{k+1}; ..; y_{k+N}]`` (N ny, P) of the P paths and the stacked inputs
``U`` (N nu, P)::

    Y = H F^(1..N) z_k  +  Nz xi  +  M U,

``M`` the lower block-Toeplitz matrix of the Markov parameters ``H F^l G`` and ``Nz`` the one of the noise
responses ``H F^l E root`` (``root root' = noise_cov``) on the standard normal increments ``xi``. The input
is ``U = v`` or, bilinear, ``U = diag(v) S`` with ``S = a + T diag(v) S`` (``T`` strictly lower, ``a`` the
decision-free part of ``w' y``). The decisions are the move blocks ``x`` scaled by the half-range of the
decision bounds: ``v = B x``. Shapes: N the horizon, ny outputs, nu decisions, nl output limits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ._smpc_checks import psd_eigh
from .errors import ControlError


@dataclass(frozen=True)
class Instant:
    """The decision-free parts of the problem at one state and one draw of increments.

    Attributes
    ----------
    y0 : ndarray, shape (ny,)
        The outputs at the state (``H z``).
    base : ndarray, shape (N ny, P)
        Free plus noise response of the paths at k+1..k+N.
    a : ndarray, shape (N nu, P), or None
        Decision-free part of the bilinear signals ``w' y_i`` at i = 0..N-1 (None: ``u = v``).
    base_T : ndarray, shape (nt, P), or None
        Free plus noise part of the terminal cost rows.
    lin_R : ndarray, shape (N nu,)
        Linear term of the increment penalty (from the last decision issued).
    const_R : float
        Its constant term.
    """

    y0: np.ndarray
    base: np.ndarray
    a: np.ndarray | None
    base_T: np.ndarray | None
    lin_R: np.ndarray
    const_R: float


@dataclass(frozen=True)
class PlanPrediction:
    """The prediction under given scaled block decisions: cost, output-limit values and derivatives.

    Attributes
    ----------
    x : ndarray, shape (n,)
        The scaled block decisions (n = n_blocks nu).
    v : ndarray, shape (N nu,)
        The decisions at every step.
    Y : ndarray, shape (N ny, P)
        Predicted outputs of the paths.
    cost : float
        Sample-average cost (unscaled).
    finite : bool
        Cost and limit values are finite (else the prediction diverges).
    lim : ndarray, shape (2, nl N)
        ``+E[s'y] + back_off std[s'y]`` (row 0) and ``-E[s'y] + back_off std[s'y]`` (row 1).
    grad : ndarray, shape (n,), or None
        d cost / dx.
    hess : ndarray, shape (n, n), or None
        Gauss-Newton Hessian of the cost w.r.t. x.
    jac : ndarray, shape (2, nl N, n), or None
        d lim / dx.
    """

    x: np.ndarray
    v: np.ndarray
    Y: np.ndarray
    cost: float
    finite: bool
    lim: np.ndarray
    grad: np.ndarray | None = None
    hess: np.ndarray | None = None
    jac: np.ndarray | None = None


class MarkovProblem:
    """Everything of the problem that does not depend on the measured state (built once per controller).

    Parameters
    ----------
    F, G, E, H : ndarray
        The predictor's matrices, shapes (nz, nz), (nz, nu), (nz, ny), (ny, nz).
    root : ndarray, shape (ny, ny)
        A factor of the innovations' covariance.
    horizon : int
    blocks : ndarray of int, shape (n_blocks,)
        Lengths of the move blocks.
    Q, y_scale : ndarray, shape (ny,)
    R_u, R_du, lo, hi : ndarray, shape (nu,)
    W : ndarray, shape (nu, ny), or None
        Bilinear input weights.
    S_lim : ndarray, shape (nl, ny)
    limits : ndarray, shape (nl,)
    back_off : float
    terminal : array_like, shape (nz, nz), or None
        Terminal weight (checked here).
    """

    def __init__(self, *, F, G, E, H, root, horizon: int, blocks, Q, y_scale, R_u, R_du, lo, hi, W, S_lim, limits,
                 back_off: float, terminal):
        N, ny, nz = horizon, H.shape[0], F.shape[0]
        nu = G.shape[1]
        self.horizon, self.ny, self.nu, self.nz = N, ny, nu, nz
        self.blocks, self.W, self.limits, self.back_off = blocks, W, limits, back_off
        rows = np.empty((N + 1, ny, nz))  # H F^j, j = 0..N
        rows[0] = H
        with np.errstate(over="ignore", invalid="ignore"):
            for j in range(N):
                rows[j + 1] = rows[j] @ F
        if not np.all(np.isfinite(rows)):
            raise ControlError(f"model: the free response H F^j overflows within the horizon of {N} steps "
                               f"(spectral radius of F {np.max(np.abs(np.linalg.eigvals(F))):.3g}); the "
                               "prediction diverges")
        self._free = rows.reshape((N + 1) * ny, nz)
        markov = rows[:N] @ G  # (N, ny, nu): M_{l+1} = H F^l G
        noise_markov = rows[:N] @ E @ root  # (N, ny, ny): H F^l E root
        lag = np.subtract.outer(np.arange(N), np.arange(N))  # row block j-1 (y_{k+j}), column block i
        low = lag >= 0
        self._M = np.where(low[:, None, :, None], markov[np.clip(lag, 0, None)].transpose(0, 2, 1, 3), 0.0)
        self._M = self._M.reshape(N * ny, N * nu)  # y_{k+1..k+N} = ... + M u_{k..k+N-1}
        self._Nz = np.where(low[:, None, :, None], noise_markov[np.clip(lag, 0, None)].transpose(0, 2, 1, 3), 0.0)
        self._Nz = self._Nz.reshape(N * ny, N * ny)  # noise responses = Nz @ standard increments
        if W is not None:
            # s_i = W y_i (i = 0..N-1); T: strictly lower, s = a + T diag(v) s
            WM = np.einsum("rc,jcn->jrn", W, self._M.reshape(N, ny, N * nu)).reshape(N * nu, N * nu)
            self._T = np.zeros((N * nu, N * nu))
            self._T[nu:] = WM[:-nu]
        self._q = np.tile(Q / y_scale**2, N)  # (N ny,) weights of the stacked outputs
        self._LT = None
        if terminal is not None:
            self._LT, self._MT, self._NT = _terminal_rows(terminal, F, G, E @ root, N)
        nl = limits.size
        self._sel = np.einsum("jk,lc->ljkc", np.eye(N), S_lim).reshape(nl * N, N * ny)
        # decisions: x (n_blocks nu,) scaled by the half-range; v = B x
        span = hi - lo
        self.half = np.where(np.isfinite(span) & (span > 0), 0.5 * span, 1.0)
        expand = np.repeat(np.eye(blocks.size), blocks, axis=0)  # (N, n_blocks)
        self.B = np.kron(expand, np.diag(self.half))  # (N nu, n_blocks nu)
        self._expand = expand
        self.x_lo, self.x_hi = np.tile(lo / self.half, blocks.size), np.tile(hi / self.half, blocks.size)
        wu = np.tile(R_u / self.half**2, N)
        wdu = np.tile(R_du / self.half**2, N)
        D = np.eye(N * nu) - np.eye(N * nu, k=-nu)
        self._D, self._wdu = D, wdu
        self._Rq = np.diag(wu) + D.T @ (wdu[:, None] * D)  # cost_R = v'Rq v - 2 (D' wdu o off)' v + const
        self._Lr = np.repeat(limits, N)  # (nl N,) the limit of every row of lim

    # ------------------------------------------------------------------ one instant
    def at(self, z, xi, last) -> Instant:
        """Decision-free parts at the state z (nz,) with increments xi (N, P, ny); ``last`` (nu,) the last
        decision issued."""
        N, ny, P = self.horizon, self.ny, xi.shape[1]
        with np.errstate(over="ignore", invalid="ignore"):
            free = self._free @ z  # (N+1) ny
            noise = self._Nz @ xi.transpose(0, 2, 1).reshape(N * ny, P)  # (N ny, P)
            base = np.empty(((N + 1) * ny, P))
            base[:ny] = free[:ny, None]
            base[ny:] = free[ny:, None] + noise
            a = None
            if self.W is not None:  # s = W y at instants 0..N-1, per path
                a = np.einsum("rc,jcp->jrp", self.W, base[:N * ny].reshape(N, ny, P)).reshape(N * self.nu, P)
        if not (np.all(np.isfinite(base)) and (a is None or np.all(np.isfinite(a)))):
            raise ControlError(f"z: the free or noise response of the model is not finite from this state "
                               f"(|z| max {np.abs(z).max():.3g}); the prediction diverges")
        base_T = None
        if self._LT is not None:
            base_T = self._LT @ z
            base_T = base_T[:, None] + self._NT @ xi.transpose(0, 2, 1).reshape(N * ny, P)
        off = np.zeros(N * self.nu)
        off[:self.nu] = last
        return Instant(y0=free[:ny], base=base[ny:], a=a, base_T=base_T, lin_R=-2.0 * self._D.T @ (self._wdu * off),
                       const_R=float(np.sum(self._wdu[:self.nu] * last**2)))

    def evaluate(self, x, inst: Instant, *, derivatives: bool, hessian: bool = False) -> PlanPrediction:
        """Cost, limits (2, nl N) and, if asked, their derivatives w.r.t. the scaled block decisions x."""
        N, nu = self.horizon, self.nu
        P = inst.base.shape[1]
        v = self.B @ x
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            if self.W is not None:
                Tv = self._T * v[None, :]
                Im = np.eye(N * nu) - Tv
                S = sla.solve_triangular(Im, inst.a, lower=True, unit_diagonal=True, check_finite=False)
                U = v[:, None] * S
            else:
                S = None
                U = np.broadcast_to(v[:, None], (N * nu, P))
            Y = inst.base + self._M @ U  # (N ny, P)
            qY = self._q[:, None] * Y
            cost = float(np.sum(Y * qY)) / P + float(v @ self._Rq @ v + inst.lin_R @ v) + inst.const_R
            YT = None
            if self._LT is not None:
                YT = inst.base_T + self._MT @ U  # (nt, P): terminal cost rows
                cost += float(np.sum(YT * YT)) / P
            C = self._sel @ Y  # (nl N, P)
            mean = C.mean(axis=1)
            dev = C - mean[:, None]
            sd = np.sqrt(np.sum(dev * dev, axis=1) / (P - 1)) if P > 1 else np.zeros_like(mean)
        finite = bool(np.isfinite(cost) and np.all(np.isfinite(C)))
        kappa = self.back_off
        lim = np.stack([mean + kappa * sd, -mean + kappa * sd], axis=0)  # (2, nl N)
        if not derivatives or not finite:
            return PlanPrediction(x=x, v=v, Y=Y, cost=cost, finite=finite, lim=lim)
        if self.W is not None:
            K = sla.solve_triangular(Im, self._T, lower=True, unit_diagonal=True, check_finite=False)
            dU = np.eye(N * nu) + v[:, None] * K  # dU^p/dv = dU diag(S^p)
            Gm = self._M @ dU  # dY^p/dv = Gm diag(S^p)
            grad_v = 2.0 / P * np.sum((Gm.T @ qY) * S, axis=1)
            GT = None if YT is None else self._MT @ dU
            if GT is not None:
                grad_v += 2.0 / P * np.sum((GT.T @ YT) * S, axis=1)
            Sm = S.mean(axis=1)
        else:
            Gm = self._M
            grad_v = 2.0 / P * (Gm.T @ qY.sum(axis=1))
            GT = None if YT is None else self._MT
            if GT is not None:
                grad_v += 2.0 / P * (GT.T @ YT.sum(axis=1))
            Sm = np.ones(N * nu)
        grad_v += 2.0 * self._Rq @ v + inst.lin_R
        grad = self.B.T @ grad_v
        hess = None
        if hessian:
            GqG = Gm.T @ (self._q[:, None] * Gm)
            if GT is not None:
                GqG = GqG + GT.T @ GT
            Hv = GqG * ((S @ S.T) / P) if S is not None else GqG.copy()
            Hv = 2.0 * (Hv + self._Rq)
            hess = self.B.T @ Hv @ self.B
        if lim.shape[1]:
            Sg = self._sel @ Gm  # (nl N, N nu)
            dmean = Sg * Sm[None, :]
            if S is not None and P > 1 and kappa > 0:
                dsd = Sg * (dev @ S.T) / ((P - 1) * np.maximum(sd, 1e-300)[:, None])
            else:  # u = v: the spread does not depend on the decisions
                dsd = np.zeros_like(Sg)
            jac = np.stack([dmean + kappa * dsd, -dmean + kappa * dsd], axis=0) @ self.B  # (2, nl N, n)
        else:
            jac = np.zeros((2, 0, x.size))
        return PlanPrediction(x=x, v=v, Y=Y, cost=cost, finite=finite, lim=lim, grad=grad, hess=hess, jac=jac)

    # ------------------------------------------------------------------ limits, moments, decisions
    def constraint_values(self, lim) -> np.ndarray:
        """Relative limit values ``(lim - limit) / limit`` (2 nl N,), <= 0 when met."""
        Lr = np.tile(self._Lr, 2)
        return (lim.reshape(-1) - Lr) / Lr

    def constraint_rows(self, pred: PlanPrediction) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`constraint_values` and their Jacobian (2 nl N, n)."""
        Lr = np.tile(self._Lr, 2)
        return (pred.lim.reshape(-1) - Lr) / Lr, pred.jac.reshape(Lr.size, -1) / Lr[:, None]

    def violation(self, lim) -> float:
        """Largest relative violation max((lim - limit) / limit, 0)."""
        if lim.shape[1] == 0:
            return 0.0
        Lr = self._Lr
        return float(max(0.0, np.max((lim - Lr[None]) / Lr[None])))

    def abs_violation(self, lim) -> float:
        """Largest violation max(lim - limit, 0) in the unit of ``s'y``."""
        if lim.shape[1] == 0:
            return 0.0
        Lr = self._Lr
        return float(max(0.0, np.max(lim - Lr[None])))

    def moments(self, inst: Instant, Y) -> tuple[np.ndarray, np.ndarray]:
        """Sample mean and std (ddof 1) of the outputs at k..k+N, each (N + 1, ny) (row 0: ``y0``, std 0)."""
        N, ny, P = self.horizon, self.ny, Y.shape[1]
        Yr = Y.reshape(N, ny, P)
        mean = np.concatenate([inst.y0[None], Yr.mean(axis=2)])
        std = np.concatenate([np.zeros((1, ny)), Yr.std(axis=2, ddof=1) if P > 1 else np.zeros((N, ny))])
        return mean, std

    def to_x(self, plan) -> np.ndarray:
        """Scaled block decisions from a per-step plan (N, nu): the mean over each block."""
        blocks = (self._expand.T @ plan) / self.blocks[:, None]
        return (blocks / self.half).reshape(-1)


def _terminal_rows(value, F, G, Eroot, N: int):
    """Factor the terminal weight T = L L' into extra cost rows yT = L' z_N = base_T + M_T u (weight 1).

    Returns the free part (nt, nz), the input part (nt, N nu) and the noise part (nt, N ny).
    """
    nz = F.shape[0]
    try:
        T = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        T = None
    if T is None or T.shape != (nz, nz) or not np.all(np.isfinite(T)):
        raise ControlError(f"terminal: expected a finite ({nz}, {nz}) array, got "
                           f"{getattr(T, 'shape', type(value).__name__)}")
    lam, vec = psd_eigh(T, "terminal", rtol=1e-8, atol=1e-12)
    keep = lam > 1e-12 * max(lam.max(), 1e-300)
    Lt = (vec[:, keep] * np.sqrt(lam[keep])).T  # (nt, nz): Lt' Lt = T
    powers = [np.eye(nz)]
    for _ in range(N):
        powers.append(powers[-1] @ F)
    # column block i (input / increment at k+i) reaches z_N through F^(N-1-i)
    MT = np.concatenate([Lt @ powers[N - 1 - i] @ G for i in range(N)], axis=1)  # (nt, N nu)
    NT = np.concatenate([Lt @ powers[N - 1 - i] @ Eroot for i in range(N)], axis=1)  # (nt, N ny)
    return Lt @ powers[N], MT, NT
