"""Linear stochastic predictors with memory (VARX / ARX in innovations form) and their companion form.

A :class:`LinearPredictor` of order p, ny outputs and nu known inputs is the one-step predictor::

    y_{k+1} = sum_{i=0}^{p-1} A_i y_{k-i} + sum_{i=0}^{p-1} B_i u_{k-i} + e_{k+1},   e ~ N(0, Sigma)

with ``u_k`` applied over ``[t_k, t_{k+1})`` (so ``B_0`` acts within one sample) and ``e`` the innovation
(white, ``Sigma = noise_cov``). Its companion form is a state-space model whose state is made of past
measurements and inputs only::

    z_k = [y_k, y_{k-1}, ..., y_{k-p+1}, u_{k-1}, ..., u_{k-p+1}]      (newest first, nz = p ny + (p-1) nu)
    z_{k+1} = F z_k + G u_k + E e_{k+1},   y_k = H z_k

It is an innovations model: when the predictor is the steady-state Kalman predictor of the data (which a
long enough VARX approximates; Ljung, *System Identification*, 2nd ed., 1999, sections 4.3 and 5.2), its
state is known exactly at every instant, so a controller needs no observer (an LQ on ``z`` is an LQG).

Array convention: time first (``(n_steps, n_channels)``), ensembles ``(n_paths, n_steps, n_channels)``;
past windows are given oldest first (``y_past[-1] = y_k``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .errors import IdentificationError, check_keys

__all__ = ["LinearPredictor"]


def _frozen(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def _check_names(name: str, names, n: int, default: str) -> tuple[str, ...]:
    if names is None:
        return tuple(f"{default}{i + 1}" for i in range(n))
    names = tuple(str(s) for s in names)
    if len(names) != n:
        raise IdentificationError(f"{name}: expected {n} names, got {len(names)}: {names!r}")
    if len(set(names)) != n:
        raise IdentificationError(f"{name}: expected distinct names, got {names!r}")
    return names


def _check_scale(name: str, s, n: int):
    if s is None:
        return None
    arr = np.asarray(s, dtype=float)
    if arr.shape != (n,) or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise IdentificationError(f"{name}: expected {n} finite values > 0, got {np.asarray(s)!r}")
    return _frozen(arr)


#: The keys of :meth:`LinearPredictor.to_dict`, the only ones :meth:`LinearPredictor.from_dict` reads.
_DICT_KEYS = ("kind", "version", "dt", "A", "B", "noise_cov", "output_names", "input_names", "y_scale", "u_scale")
_REQUIRED_KEYS = ("kind", "dt", "A", "B", "noise_cov")


def _dict_array(key: str, v) -> np.ndarray:
    """A dict's nested lists of numbers as a float array, or an IdentificationError naming ``key``."""
    if not _nested_numbers(v):
        raise IdentificationError(f"{key}: expected nested lists of numbers, got {type(v).__name__} {str(v)[:60]}")
    try:
        return np.array(v, dtype=float)
    except (ValueError, OverflowError):  # ragged lists; an integer beyond float
        raise IdentificationError(f"{key}: expected a rectangular array of numbers, got {str(v)[:60]}") from None


def _nested_numbers(v) -> bool:
    """Nested lists of numbers (not bools, strings, objects or null), as JSON holds an array."""
    if isinstance(v, list | tuple):
        return all(_nested_numbers(x) for x in v)
    if isinstance(v, np.ndarray):
        return v.dtype.kind in "iuf"
    return isinstance(v, int | float | np.integer | np.floating) and not isinstance(v, bool)


@dataclass(frozen=True, eq=False)
class LinearPredictor:
    """A VARX(p) one-step predictor ``y_{k+1} = sum A_i y_{k-i} + sum B_i u_{k-i} + e_{k+1}``.

    Parameters
    ----------
    A : array_like, shape (p, ny, ny)
        Output lag matrices, ``A[i]`` multiplies ``y_{k-i}`` (1 for outputs in their own unit).
    B : array_like, shape (p, ny, nu)
        Input lag matrices, ``B[i]`` multiplies ``u_{k-i}`` (output unit per input unit); nu may be 0.
    noise_cov : array_like, shape (ny, ny)
        Covariance of the innovation ``e`` (output units squared), symmetric positive semidefinite.
    dt : float
        Sampling interval, s.
    output_names, input_names : sequence of str, optional
        Signal names (default ``y1..``, ``u1..``).
    y_scale : array_like, shape (ny,), optional
        A typical size of each output (e.g. its training RMS), in the output's unit; used to make weights
        unit-free (:func:`masmpc.lq.lq_gain`).
    u_scale : array_like, shape (nu,), optional
        The same for the inputs.

    Notes
    -----
    The protocol used by the controllers: ``n_outputs``, ``n_controls``, ``n_states``, ``order``, the
    companion matrices ``F, G, E, H``, :meth:`state`, :meth:`predict`, :meth:`simulate`,
    :meth:`impulse_response`, :meth:`noise_impulse_response`, ``spectral_radius``, :meth:`to_statespace`,
    :meth:`to_dict` / :meth:`from_dict`.
    """

    A: np.ndarray
    B: np.ndarray
    noise_cov: np.ndarray
    dt: float
    output_names: tuple[str, ...] | None = None
    input_names: tuple[str, ...] | None = None
    y_scale: np.ndarray | None = None
    u_scale: np.ndarray | None = None

    def __post_init__(self):
        try:
            A = np.array(self.A, dtype=float)
            B = np.array(self.B, dtype=float)
            S = np.array(self.noise_cov, dtype=float)
        except (TypeError, ValueError):
            raise IdentificationError("A, B, noise_cov: expected numeric arrays") from None
        if A.ndim != 3 or A.shape[0] < 1 or A.shape[1] < 1 or A.shape[1] != A.shape[2]:
            raise IdentificationError(f"A: expected shape (p, ny, ny) with p, ny >= 1, got {A.shape}")
        p, ny = A.shape[:2]
        if B.ndim != 3 or B.shape[:2] != (p, ny):
            raise IdentificationError(f"B: expected shape ({p}, {ny}, nu), got {B.shape}")
        if S.shape != (ny, ny):
            raise IdentificationError(f"noise_cov: expected shape ({ny}, {ny}), got {S.shape}")
        for name, arr in (("A", A), ("B", B), ("noise_cov", S)):
            if not np.all(np.isfinite(arr)):
                raise IdentificationError(f"{name}: expected finite values, got NaN or inf")
        if not np.allclose(S, S.T, rtol=1e-10, atol=1e-14 * max(float(np.abs(S).max()), 1e-300)):
            raise IdentificationError("noise_cov: expected a symmetric matrix, got an asymmetric one")
        S = 0.5 * (S + S.T)
        lam = np.linalg.eigvalsh(S)
        if lam.min() < -1e-10 * max(lam.max(), 0.0):
            raise IdentificationError(f"noise_cov: expected positive semidefinite, smallest eigenvalue "
                                      f"{lam.min():.3g}")
        dt = self.dt
        if not (isinstance(dt, int | float | np.integer | np.floating) and math.isfinite(dt) and dt > 0):
            raise IdentificationError(f"dt: expected a finite number > 0 (s), got {dt!r}")
        nu = B.shape[2]
        object.__setattr__(self, "A", _frozen(A))
        object.__setattr__(self, "B", _frozen(B))
        object.__setattr__(self, "noise_cov", _frozen(S))
        object.__setattr__(self, "dt", float(dt))
        object.__setattr__(self, "output_names", _check_names("output_names", self.output_names, ny, "y"))
        object.__setattr__(self, "input_names", _check_names("input_names", self.input_names, nu, "u"))
        object.__setattr__(self, "y_scale", _check_scale("y_scale", self.y_scale, ny))
        object.__setattr__(self, "u_scale", _check_scale("u_scale", self.u_scale, nu))

    # ------------------------------------------------------------------ sizes
    @property
    def order(self) -> int:
        """Number of lags p."""
        return int(self.A.shape[0])

    @property
    def n_outputs(self) -> int:
        """ny."""
        return int(self.A.shape[1])

    @property
    def n_controls(self) -> int:
        """nu (known inputs)."""
        return int(self.B.shape[2])

    @property
    def n_states(self) -> int:
        """nz = p ny + (p - 1) nu, the size of the companion state."""
        p, ny, nu = self.order, self.n_outputs, self.n_controls
        return p * ny + (p - 1) * nu

    @property
    def state_names(self) -> tuple[str, ...]:
        """Names of the companion state's entries (``y1[k]``, ``y1[k-1]``, ..., ``u1[k-1]``, ...)."""
        p = self.order
        lag = ["k"] + [f"k-{i}" for i in range(1, p)]
        return (tuple(f"{n}[{lag[i]}]" for i in range(p) for n in self.output_names)
                + tuple(f"{n}[{lag[i]}]" for i in range(1, p) for n in self.input_names))

    # ------------------------------------------------------------------ companion form
    @cached_property
    def F(self) -> np.ndarray:
        """Companion state matrix, shape (nz, nz)."""
        p, ny, nu = self.order, self.n_outputs, self.n_controls
        nz = self.n_states
        F = np.zeros((nz, nz))
        F[:ny, :p * ny] = self.A.transpose(1, 0, 2).reshape(ny, p * ny)
        if p > 1:
            F[:ny, p * ny:] = self.B[1:].transpose(1, 0, 2).reshape(ny, (p - 1) * nu)
            F[ny:p * ny, :(p - 1) * ny] = np.eye((p - 1) * ny)
            if nu and p > 2:
                o = p * ny
                F[o + nu:, o:o + (p - 2) * nu] = np.eye((p - 2) * nu)
        return _frozen(F)

    @cached_property
    def G(self) -> np.ndarray:
        """Companion input matrix, shape (nz, nu)."""
        p, ny, nu = self.order, self.n_outputs, self.n_controls
        G = np.zeros((self.n_states, nu))
        G[:ny] = self.B[0]
        if p > 1:
            G[p * ny:p * ny + nu] = np.eye(nu)
        return _frozen(G)

    @cached_property
    def E(self) -> np.ndarray:
        """Companion innovation matrix, shape (nz, ny): ``e_{k+1}`` enters the newest output block."""
        E = np.zeros((self.n_states, self.n_outputs))
        E[:self.n_outputs] = np.eye(self.n_outputs)
        return _frozen(E)

    @cached_property
    def H(self) -> np.ndarray:
        """Companion output matrix, shape (ny, nz): ``y_k = H z_k``."""
        H = np.zeros((self.n_outputs, self.n_states))
        H[:, :self.n_outputs] = np.eye(self.n_outputs)
        return _frozen(H)

    @cached_property
    def spectral_radius(self) -> float:
        """Largest modulus of the eigenvalues of F (< 1: the predictor is stable)."""
        return float(np.abs(np.linalg.eigvals(self.F)).max())

    @cached_property
    def _noise_factor(self) -> np.ndarray:
        """L with ``L L^T = noise_cov`` (symmetric square root, so a singular covariance works)."""
        lam, V = np.linalg.eigh(self.noise_cov)
        return _frozen(V * np.sqrt(np.maximum(lam, 0.0)))

    @cached_property
    def _A_flat(self) -> np.ndarray:
        # (p ny, ny): a window of outputs (oldest first, flattened) times this gives the A-part of y_{k+1}
        p, ny = self.order, self.n_outputs
        return _frozen(self.A[::-1].transpose(0, 2, 1).reshape(p * ny, ny))

    @cached_property
    def _B_flat(self) -> np.ndarray:
        p, ny, nu = self.order, self.n_outputs, self.n_controls
        return _frozen(self.B[::-1].transpose(0, 2, 1).reshape(p * nu, ny))

    # ------------------------------------------------------------------ windows and state
    def _check_past(self, y_past, u_past):
        p, ny, nu = self.order, self.n_outputs, self.n_controls
        try:
            y = np.asarray(y_past, dtype=float)
            u = np.asarray(u_past, dtype=float)
        except (TypeError, ValueError):
            raise IdentificationError("y_past, u_past: expected numeric arrays") from None
        if y.shape != (p, ny):
            raise IdentificationError(f"y_past: expected shape ({p}, {ny}) (oldest first, last = y_k), "
                                      f"got {y.shape}")
        if u.size == 0 and (p - 1) * nu == 0:
            u = np.zeros((p - 1, nu))
        if u.shape != (p - 1, nu):
            raise IdentificationError(f"u_past: expected shape ({p - 1}, {nu}) (oldest first, last = "
                                      f"u_(k-1)), got {u.shape}")
        if not (np.all(np.isfinite(y)) and np.all(np.isfinite(u))):
            raise IdentificationError("y_past, u_past: expected finite values, got NaN or inf")
        return y, u

    def _check_future(self, u_future) -> np.ndarray:
        nu = self.n_controls
        try:
            u = np.asarray(u_future, dtype=float)
        except (TypeError, ValueError):
            raise IdentificationError("u_future: expected a numeric array of shape (h, nu)") from None
        if u.ndim != 2 or u.shape[1] != nu or u.shape[0] < 1:
            raise IdentificationError(f"u_future: expected shape (h >= 1, {nu}), got {u.shape}")
        if not np.all(np.isfinite(u)):
            raise IdentificationError("u_future: expected finite values, got NaN or inf")
        return u

    def state(self, y_past, u_past) -> np.ndarray:
        """The companion state ``z_k`` from the past window.

        Parameters
        ----------
        y_past : array_like, shape (p, ny)
            ``y_{k-p+1} .. y_k``, oldest first.
        u_past : array_like, shape (p - 1, nu)
            ``u_{k-p+1} .. u_{k-1}``, oldest first (an empty ``(0, nu)`` array for p = 1).

        Returns
        -------
        ndarray, shape (nz,)
        """
        y, u = self._check_past(y_past, u_past)
        return np.concatenate([y[::-1].ravel(), u[::-1].ravel()])

    def split_state(self, z) -> tuple[np.ndarray, np.ndarray]:
        """Inverse of :meth:`state`: ``(y_past (p, ny), u_past (p - 1, nu))``, oldest first."""
        z = np.asarray(z, dtype=float)
        if z.shape != (self.n_states,):
            raise IdentificationError(f"z: expected shape ({self.n_states},), got {z.shape}")
        p, ny, nu = self.order, self.n_outputs, self.n_controls
        y = z[:p * ny].reshape(p, ny)[::-1].copy()
        u = z[p * ny:].reshape(p - 1, nu)[::-1].copy()
        return y, u

    # ------------------------------------------------------------------ rollouts
    def _rollout(self, y_win: np.ndarray, u_all: np.ndarray, noise: np.ndarray | None) -> np.ndarray:
        """Vectorised ARX recursion.

        ``y_win (n, p, ny)`` past outputs oldest first; ``u_all (m, p - 1 + h, nu)`` (m = 1 or n) the past
        and future inputs oldest first; ``noise (n, h, ny)`` innovations or None. Returns ``(n, h, ny)``:
        ``y_{k+1} .. y_{k+h}``.
        """
        p, ny, nu = self.order, self.n_outputs, self.n_controls
        n = y_win.shape[0]
        h = u_all.shape[1] - (p - 1)
        Y = np.empty((n, p + h, ny))
        Y[:, :p] = y_win
        if nu:
            win = np.lib.stride_tricks.sliding_window_view(u_all, p, axis=1)  # (m, h, nu, p)
            forced = win.transpose(0, 1, 3, 2).reshape(u_all.shape[0], h, p * nu) @ self._B_flat
        else:
            forced = np.zeros((1, h, ny))
        if noise is not None:
            forced = forced + noise
        Af = self._A_flat
        for j in range(h):
            Y[:, p + j] = Y[:, j:j + p].reshape(n, p * ny) @ Af + forced[:, j]
        return Y[:, p:]

    def predict(self, y_past, u_past, u_future) -> np.ndarray:
        """Mean multi-step prediction ``E[y_{k+1..k+h}]`` for a known future input.

        Parameters
        ----------
        y_past : array_like, shape (p, ny)
            Oldest first, ``y_past[-1] = y_k``.
        u_past : array_like, shape (p - 1, nu)
            Oldest first, ``u_past[-1] = u_{k-1}``.
        u_future : array_like, shape (h, nu)
            ``u_k .. u_{k+h-1}``.

        Returns
        -------
        ndarray, shape (h, ny)
        """
        y, u = self._check_past(y_past, u_past)
        uf = self._check_future(u_future)
        return self._rollout(y[None], np.concatenate([u, uf])[None], None)[0]

    def simulate(self, y_past, u_past, u_future, *, n_paths: int, rng=None, antithetic: bool = False
                 ) -> np.ndarray:
        """Sample paths of ``y_{k+1..k+h}`` with innovations drawn from ``N(0, noise_cov)``.

        Parameters
        ----------
        y_past, u_past, u_future
            As in :meth:`predict`; ``u_future`` may also be ``(n_paths, h, nu)`` (one input per path).
        n_paths : int
        rng : numpy.random.Generator or int, optional
        antithetic : bool
            Pair each draw with its negative (n_paths must be even).

        Returns
        -------
        ndarray, shape (n_paths, h, ny)
        """
        if not (isinstance(n_paths, int | np.integer) and n_paths >= 1):
            raise IdentificationError(f"n_paths: expected an integer >= 1, got {n_paths!r}")
        if antithetic and n_paths % 2:
            raise IdentificationError(f"n_paths: expected an even number with antithetic=True, got {n_paths}")
        y, u = self._check_past(y_past, u_past)
        uf = np.asarray(u_future, dtype=float)
        if uf.ndim == 3:
            if uf.shape[0] != n_paths:
                raise IdentificationError(f"u_future: expected shape ({n_paths}, h, {self.n_controls}), "
                                          f"got {uf.shape}")
            self._check_future(uf.reshape(-1, uf.shape[-1]))
            u_all = np.concatenate([np.broadcast_to(u, (n_paths, *u.shape)), uf], axis=1)
        else:
            uf = self._check_future(uf)
            u_all = np.concatenate([u, uf])[None]
        h = u_all.shape[1] - (self.order - 1)
        rng = np.random.default_rng(rng)
        m = n_paths // 2 if antithetic else n_paths
        xi = rng.standard_normal((m, h, self.n_outputs))
        if antithetic:
            xi = np.concatenate([xi, -xi])
        noise = xi @ self._noise_factor.T
        return self._rollout(np.broadcast_to(y, (n_paths, *y.shape)), u_all, noise)

    def impulse_response(self, h: int) -> np.ndarray:
        """Markov parameters of the input: ``M[j] = H F^j G``, the response of ``y_{k+1+j}`` to ``u_k``.

        Returns
        -------
        ndarray, shape (h, ny, nu)
        """
        h = self._check_h(h)
        p, ny, nu = self.order, self.n_outputs, self.n_controls
        if nu == 0:
            return np.zeros((h, ny, 0))
        u_all = np.zeros((nu, p - 1 + h, nu))
        u_all[np.arange(nu), p - 1, np.arange(nu)] = 1.0
        out = self._rollout(np.zeros((nu, p, ny)), u_all, None)  # (nu, h, ny)
        return out.transpose(1, 2, 0)

    def noise_impulse_response(self, h: int) -> np.ndarray:
        """Markov parameters of the innovation: ``N[j] = H F^j E``, the response of ``y_{k+1+j}`` to
        ``e_{k+1}`` (``N[0] = I``).

        Returns
        -------
        ndarray, shape (h, ny, ny)
        """
        h = self._check_h(h)
        p, ny, nu = self.order, self.n_outputs, self.n_controls
        noise = np.zeros((ny, h, ny))
        noise[np.arange(ny), 0, np.arange(ny)] = 1.0
        out = self._rollout(np.zeros((ny, p, ny)), np.zeros((1, p - 1 + h, nu)), noise)
        return out.transpose(1, 2, 0)

    @staticmethod
    def _check_h(h) -> int:
        if not (isinstance(h, int | np.integer) and h >= 1):
            raise IdentificationError(f"h: expected an integer number of steps >= 1, got {h!r}")
        return int(h)

    # ------------------------------------------------------------------ conversions
    def to_statespace(self):
        """The companion form as a discrete ``control.StateSpace`` (sampling time ``dt``).

        Inputs ``[u..., e_<output>...]`` (the input ``e`` at step k is the innovation ``e_{k+1}`` of
        ``y_{k+1}``), outputs ``y`` (named after the outputs), states named as :attr:`state_names`.
        """
        import control

        ny, nu = self.n_outputs, self.n_controls
        return control.ss(np.array(self.F), np.hstack([self.G, self.E]), np.array(self.H),
                          np.zeros((ny, nu + ny)), self.dt,
                          inputs=list(self.input_names) + [f"e_{n}" for n in self.output_names],
                          outputs=list(self.output_names), states=list(self.state_names))

    def to_dict(self) -> dict:
        """A JSON-able description (lists of floats); :meth:`from_dict` reads it back."""
        return {
            "kind": "LinearPredictor", "version": 1, "dt": self.dt,
            "A": self.A.tolist(), "B": self.B.tolist(), "noise_cov": self.noise_cov.tolist(),
            "output_names": list(self.output_names), "input_names": list(self.input_names),
            "y_scale": None if self.y_scale is None else self.y_scale.tolist(),
            "u_scale": None if self.u_scale is None else self.u_scale.tolist(),
        }

    @classmethod
    def from_dict(cls, d: dict) -> LinearPredictor:
        """Inverse of :meth:`to_dict`."""
        if not isinstance(d, dict) or d.get("kind") != "LinearPredictor":
            raise IdentificationError(f"d: expected a dict with kind 'LinearPredictor', got "
                                      f"{type(d).__name__} {d.get('kind') if isinstance(d, dict) else ''!r}")
        check_keys(d, _REQUIRED_KEYS, "", optional=tuple(k for k in _DICT_KEYS if k not in _REQUIRED_KEYS))
        version = d.get("version", 1)
        if isinstance(version, bool) or version != 1:
            raise IdentificationError(f"version: expected 1 (the format this masmpc reads and writes), got "
                                      f"{version!r}")
        arrays = {k: _dict_array(k, d[k]) for k in ("A", "B", "noise_cov")}
        scales = {k: None if d.get(k) is None else _dict_array(k, d[k]) for k in ("y_scale", "u_scale")}
        for k in ("output_names", "input_names"):
            names = d.get(k)
            if names is not None and not (isinstance(names, list | tuple) and all(isinstance(n, str) for n in names)):
                raise IdentificationError(f"{k}: expected a list of names (str), got {names!r}")
        if isinstance(d["dt"], bool) or not isinstance(d["dt"], int | float):
            raise IdentificationError(f"dt: expected a number of seconds, got {d['dt']!r}")
        nu = len(d.get("input_names") or [])
        B = arrays["B"]
        if B.size == 0 and arrays["A"].ndim >= 2:
            B = np.zeros((*arrays["A"].shape[:2], nu))
        return cls(A=arrays["A"], B=B, noise_cov=arrays["noise_cov"], dt=d["dt"], output_names=d.get("output_names"),
                   input_names=d.get("input_names"), **scales)

    def __repr__(self) -> str:
        return (f"LinearPredictor(order={self.order}, n_outputs={self.n_outputs}, n_controls={self.n_controls}, "
                f"dt={self.dt:g} s, spectral_radius={self.spectral_radius:.4f})")
