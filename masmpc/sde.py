"""The identified SDE: drift, diffusion, their Jacobians, simulation and JSON (result of :func:`identify_sde`)."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import IdentificationError, check_keys
from .library import Library, Term

__all__ = ["IdentifiedSDE"]


# --------------------------------------------------------------------------- the result
@dataclass(frozen=True, eq=False)
class IdentifiedSDE:
    """An identified SDE ``dX = f(X, u) dt + g(X, u) dB`` with ``Gamma = g g^T``.

    Attributes
    ----------
    library : Library
        The bound library; coefficients below are over its K terms (unselected terms are 0).
    drift_coef, drift_std, drift_pip : ndarray, shape (m, K)
        Posterior mean, posterior std and inclusion probability of the drift coefficients.
    diffusion_coef, diffusion_std, diffusion_pip : ndarray, shape (n_pairs, K)
        The same for the entries ``Gamma_ij``, ``i <= j``, in the order of ``pairs``.
    pairs : tuple of (int, int)
    dt : float
        Sampling interval of the training data.
    lag : int
        Increment lag used (1 = one-step Ito targets).
    noise_std : ndarray, shape (m,)
        Measurement-noise standard deviation used for the correction (0 = none).
    dropped_terms : tuple of str
        Library terms removed before sampling because they duplicate an earlier column on the data (e.g.
        ``|x1|`` when x1 > 0 throughout) or vanish on it.
    rhat_max : ndarray, shape (m + n_pairs,)
        Largest split R-hat of the selected coefficients, per regression (drift first).
    sigma2 : ndarray, shape (m + n_pairs,)
        Posterior mean residual variance per regression.
    timings : dict
        Seconds spent in the stages ``library``, ``statistics``, ``sampling``.
    diffusion_limit : ndarray, shape (m,), optional
        Under measurement noise: the smallest constant ``Gamma_ii`` these data resolve from zero (the value that
        is two of its own Cramer-Rao standard errors in the spectral likelihood of the one-step residuals, the
        drift taken as known: :func:`masmpc.kramers_moyal.spectral_diffusion`); None for data without noise.
        :attr:`diffusion_identified` compares the estimate with it.

    Construction checks every value (shapes, finite coefficients, ranges of the standard deviations and
    probabilities, ``dt``, ``lag``, and a constant diffusion's ``Gamma_ii`` against the least an estimate can
    give) and raises :class:`IdentificationError` naming the field; :meth:`load` checks the file's keys and
    types first.
    """

    library: Library
    drift_coef: np.ndarray
    drift_std: np.ndarray
    drift_pip: np.ndarray
    diffusion_coef: np.ndarray
    diffusion_std: np.ndarray
    diffusion_pip: np.ndarray
    pairs: tuple[tuple[int, int], ...]
    dt: float
    lag: int = 1
    noise_std: np.ndarray | None = None
    dropped_terms: tuple[str, ...] = ()
    rhat_max: np.ndarray | None = None
    sigma2: np.ndarray | None = None
    timings: dict = field(default_factory=dict)
    diffusion_limit: np.ndarray | None = None

    def __post_init__(self):
        if not isinstance(self.library, Library) or self.library.n_states is None:
            raise IdentificationError(f"library: expected a bound masmpc.Library, got {self.library!r}")
        m = self.n_states
        K = self.library.n_terms
        object.__setattr__(self, "pairs", _check_pairs(self.pairs, m))
        P = len(self.pairs)
        for name, rows in (("drift_coef", m), ("drift_std", m), ("drift_pip", m),
                           ("diffusion_coef", P), ("diffusion_std", P), ("diffusion_pip", P)):
            object.__setattr__(self, name, _check_values(name, getattr(self, name), (rows, K)))
        for name, length in (("noise_std", m), ("rhat_max", m + P), ("sigma2", m + P), ("diffusion_limit", m)):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, _check_values(name, getattr(self, name), (length,)))
        dt = self.dt
        if isinstance(dt, bool) or not isinstance(dt, int | float | np.integer | np.floating) \
                or not math.isfinite(dt) or dt <= 0:
            raise IdentificationError(f"dt: expected a finite number > 0 (the sampling interval), got {dt!r}")
        object.__setattr__(self, "dt", float(dt))
        if isinstance(self.lag, bool) or not isinstance(self.lag, int | np.integer) or self.lag < 1:
            raise IdentificationError(f"lag: expected an integer >= 1, got {self.lag!r}")
        object.__setattr__(self, "lag", int(self.lag))
        if not all(isinstance(t, str) for t in self.dropped_terms):
            raise IdentificationError(f"dropped_terms: expected term names (str), got {self.dropped_terms!r}")
        object.__setattr__(self, "dropped_terms", tuple(self.dropped_terms))
        if not isinstance(self.timings, dict):
            raise IdentificationError(f"timings: expected a dict of seconds, got {self.timings!r}")
        cols_f = np.flatnonzero(np.any(self.drift_coef != 0, axis=0))
        cols_g = np.flatnonzero(np.any(self.diffusion_coef != 0, axis=0))
        object.__setattr__(self, "_drift_cols", cols_f)
        object.__setattr__(self, "_diff_cols", cols_g)
        object.__setattr__(self, "_drift_lib", self.library.select(cols_f) if cols_f.size else None)
        object.__setattr__(self, "_diff_lib", self.library.select(cols_g) if cols_g.size else None)
        # the constant term by its powers, not its name (a name is only printed)
        const = [i for i, t in enumerate(self.library.terms) if not any(t.abs_pow + t.sgn_pow + t.u_pow)]
        object.__setattr__(self, "_const_diffusion", bool(cols_g.size == 0 or
                                                          (cols_g.size == 1 and cols_g[0] in const)))
        self._check_constant_diffusion()

    # ------------------------------------------------------------------ properties
    @property
    def n_states(self) -> int:
        return int(self.library.n_states)

    @property
    def n_controls(self) -> int:
        return int(self.library.n_controls)

    @property
    def constant_diffusion(self) -> bool:
        """True when ``Gamma`` has no state- or control-dependent term (the SMPC then factors it once)."""
        return bool(self._const_diffusion)

    @property
    def drift_terms(self) -> tuple[dict[str, float], ...]:
        """Per equation, the selected drift terms and their coefficients."""
        names = self.library.names
        return tuple({names[k]: float(row[k]) for k in np.flatnonzero(row)} for row in self.drift_coef)

    @property
    def diffusion_terms(self) -> dict[tuple[int, int], dict[str, float]]:
        """Per pair (i, j), the selected terms of ``Gamma_ij`` and their coefficients."""
        names = self.library.names
        return {p: {names[k]: float(row[k]) for k in np.flatnonzero(row)}
                for p, row in zip(self.pairs, self.diffusion_coef, strict=True)}

    # ------------------------------------------------------------------ evaluation
    @property
    def diffusion_identified(self) -> np.ndarray:
        """Whether each state's constant variance rate ``Gamma_ii`` is resolved from zero: its constant
        coefficient above :attr:`diffusion_limit`, for a diagonal entry that has only the constant term; True for
        a state-dependent entry and everywhere when there is no limit (noise-free data), shape (m,)."""
        out = np.ones(self.n_states, dtype=bool)
        const = self.library.constant_index
        if self.diffusion_limit is None or const is None:
            return out
        for p, (i, j) in enumerate(self.pairs):
            if i == j and self.library.constant_only(self.diffusion_coef[p]):
                out[i] = self.diffusion_coef[p, const] > self.diffusion_limit[i]
        return out

    def _inputs(self, x, u):
        x = np.asarray(x, dtype=float)
        if x.ndim < 1 or x.shape[-1] != self.n_states:
            raise IdentificationError(f"x: expected shape (..., {self.n_states}), got {x.shape}")
        if self.n_controls:
            if u is None:
                u = np.zeros(x.shape[:-1] + (self.n_controls,))
            u = np.asarray(u, dtype=float)
            if u.ndim < 1 or u.shape[-1] != self.n_controls:
                raise IdentificationError(f"u: expected shape (..., {self.n_controls}), got {u.shape}")
        else:
            u = None
        return x, u

    def drift(self, x, u=None) -> np.ndarray:
        """Identified drift ``f(x, u)``.

        Parameters
        ----------
        x : array_like, shape (..., m)
        u : array_like, shape (..., q), optional
            Default zero (no control).

        Returns
        -------
        ndarray, shape (..., m)
        """
        x, u = self._inputs(x, u)
        if self._drift_lib is None:
            lead = x.shape[:-1] if u is None else np.broadcast_shapes(x.shape[:-1], u.shape[:-1])
            return np.zeros(lead + (self.n_states,))
        phi = self._drift_lib.evaluate(x, u)
        return phi @ self.drift_coef[:, self._drift_cols].T

    def drift_jacobian(self, x, u=None) -> tuple[np.ndarray, np.ndarray]:
        """Jacobians of the drift, ``df/dx`` of shape (..., m, m) and ``df/du`` of shape (..., m, q)."""
        return self.drift_and_jacobian(x, u)[1:]

    def drift_and_jacobian(self, x, u=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``f(x, u)`` (..., m), ``df/dx`` (..., m, m) and ``df/du`` (..., m, q) from one library pass."""
        x, u = self._inputs(x, u)
        if self._drift_lib is None:
            lead = x.shape[:-1] if u is None else np.broadcast_shapes(x.shape[:-1], u.shape[:-1])
            m, q = self.n_states, self.n_controls
            return np.zeros(lead + (m,)), np.zeros(lead + (m, m)), np.zeros(lead + (m, q))
        phi, jx, ju = self._drift_lib.evaluate_with_jacobian(x, u)
        c = self.drift_coef[:, self._drift_cols]
        return phi @ c.T, np.matmul(c, jx), np.matmul(c, ju)

    def _gamma_raw(self, x, u):
        m = self.n_states
        lead = x.shape[:-1] if u is None else np.broadcast_shapes(x.shape[:-1], u.shape[:-1])
        if self._diff_lib is None:
            vals = np.zeros(lead + (len(self.pairs),))
        else:
            vals = self._diff_lib.evaluate(x, u) @ self.diffusion_coef[:, self._diff_cols].T
        gam = np.zeros(lead + (m, m))
        for p, (i, j) in enumerate(self.pairs):
            gam[..., i, j] = vals[..., p]
            gam[..., j, i] = vals[..., p]
        return gam

    @staticmethod
    def _project_psd(gam):
        lam, vec = np.linalg.eigh(gam)
        lam = np.maximum(lam, 0.0)
        return (vec * lam[..., None, :]) @ np.swapaxes(vec, -1, -2), (vec * np.sqrt(lam)[..., None, :])

    def diffusion(self, x, u=None) -> np.ndarray:
        """Identified diffusion covariance ``Gamma(x, u)``, projected onto the positive semi-definite cone.

        Parameters
        ----------
        x : array_like, shape (..., m)
        u : array_like, shape (..., q), optional

        Returns
        -------
        ndarray, shape (..., m, m)
            Symmetric and positive semi-definite (negative eigenvalues of the regression are set to 0).
        """
        x, u = self._inputs(x, u)
        return self._project_psd(self._gamma_raw(x, u))[0]

    def _noise_factor(self, x, u):
        """A matrix S with S S^T = Gamma (the PSD projection), shape (..., m, m)."""
        if self._const_diffusion:
            m = self.n_states
            S = self._project_psd(self._gamma_raw(np.zeros((1, m)), None if u is None else
                                                  np.zeros((1, self.n_controls))))[1][0]
            return S
        return self._project_psd(self._gamma_raw(x, u))[1]

    def simulate(self, x0, n_steps: int, dt: float | None = None, n_paths: int = 1, *, u=None,
                 rng=None) -> np.ndarray:
        """Euler-Maruyama ensemble of the identified SDE (Eq. 11), vectorised over paths.

        Parameters
        ----------
        x0 : array_like, shape (m,) or (n_paths, m)
        n_steps : int
        dt : float, optional
            Default: the training sampling interval.
        n_paths : int
        u : array_like, shape (n_paths or 1, n_steps, q), optional
            Control held over each step; default zero.
        rng : numpy.random.Generator or int, optional

        Returns
        -------
        ndarray, shape (n_paths, n_steps + 1, m)
        """
        dt = self.dt if dt is None else dt
        if not (np.isscalar(dt) and np.isfinite(dt) and dt > 0):
            raise IdentificationError(f"dt: expected a finite number > 0, got {dt!r}")
        for name, val in (("n_steps", n_steps), ("n_paths", n_paths)):
            if not (isinstance(val, int | np.integer) and val >= 1):
                raise IdentificationError(f"{name}: expected an integer >= 1, got {val!r}")
        m, q = self.n_states, self.n_controls
        x0 = np.asarray(x0, dtype=float)
        if x0.shape not in ((m,), (n_paths, m)) or not np.all(np.isfinite(x0)):
            raise IdentificationError(f"x0: expected finite values of shape ({m},) or ({n_paths}, {m}), "
                                      f"got shape {x0.shape}")
        if q:
            us = np.zeros((1, n_steps, q)) if u is None else np.asarray(u, dtype=float)
            if us.ndim != 3 or us.shape[1:] != (n_steps, q) or us.shape[0] not in (1, n_paths):
                raise IdentificationError(f"u: expected shape ({n_paths} or 1, {n_steps}, {q}), got {us.shape}")
            us = np.broadcast_to(us, (n_paths, n_steps, q))
        elif u is not None:
            raise IdentificationError("u: the identified model has no control inputs, got u")
        rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        out = np.empty((n_paths, n_steps + 1, m))
        out[:, 0] = x0
        xk = out[:, 0].copy()
        sq = math.sqrt(dt)
        for k in range(n_steps):
            uk = us[:, k] if q else None
            S = self._noise_factor(xk, uk)
            xi = rng.standard_normal((n_paths, m))
            dW = xi @ S.T if S.ndim == 2 else np.einsum("pij,pj->pi", S, xi)
            xk = xk + self.drift(xk, uk) * dt + dW * sq
            out[:, k + 1] = xk
        return out

    # ------------------------------------------------------------------ printing and I/O
    def __str__(self) -> str:
        names = self.library.names
        lines = ["Identified SDE  dX = f(X, u) dt + g(X, u) dB,  Gamma = g g^T"]

        def fmt(coef, std, pip):
            sel = np.flatnonzero(coef)
            if sel.size == 0:
                return "0"
            parts = []
            for n_, k in enumerate(sel):
                sign = "-" if coef[k] < 0 else ("+" if n_ else "")
                term = "" if names[k] == "1" else f" {names[k]}"
                parts.append(f"{sign} {abs(coef[k]):.6g}(+-{std[k]:.2g}){term} [PIP {pip[k]:.2f}]".strip())
            return " ".join(parts)

        for i in range(self.n_states):
            lines.append(f"  f{i + 1} = dx{i + 1}/dt = "
                         + fmt(self.drift_coef[i], self.drift_std[i], self.drift_pip[i]))
        resolved = self.diffusion_identified
        for p, (i, j) in enumerate(self.pairs):
            line = f"  Gamma{i + 1}{j + 1} = " + fmt(self.diffusion_coef[p], self.diffusion_std[p],
                                                   self.diffusion_pip[p])
            if i == j and self.diffusion_limit is not None and self.library.constant_only(self.diffusion_coef[p]):
                line += (f"  (resolved: these data resolve Gamma{i + 1}{i + 1} from 0 above "
                         f"{self.diffusion_limit[i]:.3g})" if resolved[i] else
                         f"  NOT IDENTIFIABLE from these data: below {self.diffusion_limit[i]:.3g}, the smallest "
                         f"Gamma{i + 1}{i + 1} they resolve from 0 under the measurement noise")
            lines.append(line)
        if self.dropped_terms:
            lines.append(f"  ({len(self.dropped_terms)} library terms duplicated others on the data and were "
                         "dropped)")
        if self.noise_std is not None and np.any(self.noise_std > 0):
            lines.append(f"  measurement noise std {np.array2string(self.noise_std, precision=4)}, lag "
                         f"{self.lag}")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        return {
            "format": "masmpc.IdentifiedSDE", "version": 1,
            "library": self.library.to_dict(),
            "drift_coef": self.drift_coef.tolist(), "drift_std": self.drift_std.tolist(),
            "drift_pip": self.drift_pip.tolist(),
            "diffusion_coef": self.diffusion_coef.tolist(), "diffusion_std": self.diffusion_std.tolist(),
            "diffusion_pip": self.diffusion_pip.tolist(),
            "pairs": [list(p) for p in self.pairs], "dt": self.dt, "lag": self.lag,
            "noise_std": None if self.noise_std is None else np.asarray(self.noise_std).tolist(),
            "dropped_terms": list(self.dropped_terms),
            "rhat_max": None if self.rhat_max is None else np.asarray(self.rhat_max).tolist(),
            "sigma2": None if self.sigma2 is None else np.asarray(self.sigma2).tolist(),
            "timings": dict(self.timings),
        } | ({} if self.diffusion_limit is None else {"diffusion_limit": np.asarray(self.diffusion_limit).tolist()})

    @classmethod
    def from_dict(cls, d: dict) -> IdentifiedSDE:
        """Read the dict of :meth:`to_dict` back (exactly: ``from_dict(sde.to_dict())`` equals ``sde``).

        Everything is checked before use: every key of :meth:`to_dict` present and no other, the types and
        shapes of the values; then the constructor's checks: finite coefficients (NaN is allowed in
        ``rhat_max`` only), standard deviations and ``noise_std`` >= 0, inclusion probabilities in [0, 1],
        ``dt`` > 0, ``lag`` >= 1, and, for a constant diffusion, variance rates ``Gamma_ii`` >= 0.

        Raises
        ------
        IdentificationError
            Naming the key (``library.terms[3].abs_pow`` for a nested one), what was expected and what was
            received.
        """
        if not isinstance(d, dict):
            raise IdentificationError(f"sde: expected a JSON object written by IdentifiedSDE.save, got a "
                                      f"{type(d).__name__}")
        if d.get("format") != "masmpc.IdentifiedSDE":
            raise IdentificationError(f"format: expected 'masmpc.IdentifiedSDE', got {d.get('format')!r}")
        check_keys(d, _SDE_KEYS, "", optional=("diffusion_limit",))  # optional: files of earlier versions
        if isinstance(d["version"], bool) or d["version"] != 1:
            raise IdentificationError(f"version: expected 1, got {d['version']!r}")
        library = _read_library(d["library"])
        m, K = library.n_states, library.n_terms
        pairs = _read_pairs(d["pairs"], m)
        P = len(pairs)
        arrays = {key: _read_array(d[key], key, (rows, K)) for key, rows in (
            ("drift_coef", m), ("drift_std", m), ("drift_pip", m),
            ("diffusion_coef", P), ("diffusion_std", P), ("diffusion_pip", P))}
        for key, length in (("noise_std", m), ("rhat_max", m + P), ("sigma2", m + P), ("diffusion_limit", m)):
            arrays[key] = None if d.get(key) is None else _read_array(d[key], key, (length,))
        dropped = d["dropped_terms"]
        if not (isinstance(dropped, list) and all(isinstance(t, str) for t in dropped)):
            raise IdentificationError(f"dropped_terms: expected a list of term names (str), got {dropped!r}")
        timings = d["timings"]
        if not (isinstance(timings, dict) and all(_is_number(v) for v in timings.values())):
            raise IdentificationError(f"timings: expected an object of seconds (numbers), got {timings!r}")
        if not _is_number(d["dt"]):
            raise IdentificationError(f"dt: expected a number, got {d['dt']!r}")
        if isinstance(d["lag"], bool) or not isinstance(d["lag"], int):
            raise IdentificationError(f"lag: expected an integer, got {d['lag']!r}")
        return cls(library=library, pairs=pairs, dt=float(d["dt"]), lag=d["lag"], dropped_terms=tuple(dropped),
                   timings=dict(timings), **arrays)

    def _check_constant_diffusion(self) -> None:
        """A constant diffusion's variance rates ``Gamma_ii`` are not below what an estimate can give.

        The estimate of a constant ``Gamma_ii`` is a shrunk mean of the targets ``r_i^2 / T - 2 s_i^2 / T``
        (:func:`masmpc.kramers_moyal.second_moments`, ``T = lag dt``, ``s = noise_std``), so it is at least
        ``-2 s_i^2 / T``: 0 without measurement noise; slightly negative for a state without process noise
        (a displacement) once the noise correction is on. Below that bound the model is not an estimate
        (e.g. a tampered file), and ``diffusion`` would project it to no noise at all without a word. A
        state-dependent ``Gamma_ii`` is not checked: it may dip below 0 away from the data (projected onto
        the PSD cone there), as may the eigenvalues of a constant ``Gamma`` with a valid diagonal.
        """
        if not self._const_diffusion or self._diff_lib is None:
            return
        gam = self._gamma_raw(np.zeros((1, self.n_states)),
                              np.zeros((1, self.n_controls)) if self.n_controls else None)[0]
        s2 = np.zeros(self.n_states) if self.noise_std is None else self.noise_std ** 2
        bound = -2.0 * s2 / (self.lag * self.dt) + 0.0  # + 0.0: no "-0" in the message
        bad = np.flatnonzero(np.diag(gam) < bound * (1.0 + 1e-9))  # 1e-9: round-off of the shrunk mean
        if bad.size:
            i = int(bad[0])
            raise IdentificationError(
                f"diffusion_coef: expected the constant variance rate Gamma{i + 1}{i + 1} >= -2 noise_std^2 / "
                f"(lag dt) = {float(bound[i]):.6g} (0 without measurement noise), got "
                f"{float(gam[i, i])!r} (pair ({i}, {i})): no estimate gives a variance rate that negative")

    def save(self, path) -> None:
        """Write the model to a JSON file."""
        Path(path).write_text(json.dumps(self.to_dict(), indent=1))

    @classmethod
    def load(cls, path) -> IdentifiedSDE:
        """Read a model written by :meth:`save`, checked as :meth:`from_dict` describes.

        Raises
        ------
        IdentificationError
            If the file is not UTF-8 JSON or does not describe a valid model (the message names the key).
        OSError
            If the file cannot be read.
        """
        try:
            d = json.loads(Path(path).read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise IdentificationError(f"path: expected a UTF-8 JSON file written by IdentifiedSDE.save, got "
                                      f"{path} ({exc})") from None
        return cls.from_dict(d)


# --------------------------------------------------------------------------- checks of values and of sde.json
_SDE_KEYS = ("format", "version", "library", "drift_coef", "drift_std", "drift_pip", "diffusion_coef",
             "diffusion_std", "diffusion_pip", "pairs", "dt", "lag", "noise_std", "dropped_terms", "rhat_max",
             "sigma2", "timings")
#: Highest degree a model file may give its library or a term: twice the paper's 6. Higher powers of a
#: state scaled to unit RMS reach 1e12 at 10 sigma (x^12) and overflow to inf near 1e25 (x^24 at 10 sigma)
#: in the drift, its Jacobian and the identifier's regression matrix.
MAX_DEGREE = 12
_LIBRARY_KEYS = ("families", "degree", "control_degree", "normalize", "n_states", "n_controls", "terms")
_TERM_KEYS = ("name", "abs_pow", "sgn_pow", "u_pow")
# allowed range of each array field: (lo, hi, NaN allowed); every other array field is any finite value
_RANGES = {"drift_std": (0.0, np.inf, False), "diffusion_std": (0.0, np.inf, False),
           "drift_pip": (0.0, 1.0, False), "diffusion_pip": (0.0, 1.0, False),
           "noise_std": (0.0, np.inf, False), "sigma2": (0.0, np.inf, False),
           "diffusion_limit": (0.0, np.inf, False),
           "rhat_max": (0.0, np.inf, True)}  # R-hat is NaN for a regression that selected nothing


def _is_number(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _check_values(name: str, value, shape: tuple[int, ...]) -> np.ndarray:
    """A float array of ``shape`` within the range of ``name`` (finite unless noted in ``_RANGES``)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise IdentificationError(f"{name}: expected an array of numbers of shape {shape}, got "
                                  f"{type(value).__name__}") from None
    if arr.shape != shape:
        raise IdentificationError(f"{name}: expected shape {shape}, got {arr.shape}")
    lo, hi, nan_ok = _RANGES.get(name, (-np.inf, np.inf, False))
    bad = ~(np.isfinite(arr) & (arr >= lo) & (arr <= hi))
    if nan_ok:
        bad &= ~np.isnan(arr)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        kind = {-np.inf: "finite values", 0.0: "finite values >= 0"}[lo] if np.isinf(hi) else \
            f"values in [{lo:g}, {hi:g}]"
        raise IdentificationError(f"{name}: expected {kind}{' or NaN' if nan_ok else ''}, got "
                                  f"{float(arr[idx])!r} at index {idx[0] if len(idx) == 1 else idx}")
    return arr


def _check_pairs(pairs, m: int) -> tuple[tuple[int, int], ...]:
    """The diffusion pairs: distinct (i, j) with 0 <= i <= j < m."""
    try:
        out = tuple((i, j) for i, j in pairs)
    except (TypeError, ValueError):
        raise IdentificationError(f"pairs: expected (i, j) index pairs, got {pairs!r}") from None
    if not all(isinstance(v, int | np.integer) and not isinstance(v, bool) for p in out for v in p):
        raise IdentificationError(f"pairs: expected integer indices, got {list(pairs)!r}")
    out = tuple((int(i), int(j)) for i, j in out)
    for i, j in out:
        if not 0 <= i <= j < m:
            raise IdentificationError(f"pairs: expected (i, j) with 0 <= i <= j < {m}, got ({i}, {j})")
    if len(set(out)) != len(out):
        raise IdentificationError(f"pairs: expected distinct pairs, got {[list(p) for p in out]}")
    return out


def _read_array(value, key: str, shape: tuple[int, ...]) -> np.ndarray:
    """Nested JSON lists of numbers (not bools, not null) of exactly ``shape``, as a float array."""

    def walk(v, level: int, where: str):
        if level == len(shape):
            if not _is_number(v):
                raise IdentificationError(f"{key}{where}: expected a number, got {v!r}")
            return
        if not isinstance(v, list) or len(v) != shape[level]:
            got = f"a list of {len(v)}" if isinstance(v, list) else repr(v) if not isinstance(v, dict) else "an object"
            raise IdentificationError(f"{key}{where}: expected a list of {shape[level]} (the array has shape "
                                      f"{shape}), got {got}")
        for n, item in enumerate(v):
            walk(item, level + 1, f"{where}[{n}]")

    walk(value, 0, "")
    return np.array(value, dtype=float)


def _read_int(value, key: str, minimum: int, maximum: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum or (
            maximum is not None and value > maximum):
        bound = f">= {minimum}" if maximum is None else f"in [{minimum}, {maximum}]"
        raise IdentificationError(f"{key}: expected an integer {bound}, got {value!r}")
    return value


def _read_pairs(value, m: int) -> tuple[tuple[int, int], ...]:
    if not isinstance(value, list) or not all(isinstance(p, list) and len(p) == 2 for p in value):
        raise IdentificationError(f"pairs: expected a list of [i, j] index pairs, got {value!r}")
    for n, p in enumerate(value):
        for v in p:
            _read_int(v, f"pairs[{n}]", 0)
    return _check_pairs(value, m)


def _read_library(d) -> Library:
    """The ``library`` object of sde.json, every key and term checked before :class:`Library` sees it."""
    if not isinstance(d, dict):
        raise IdentificationError(f"library: expected an object (Library.to_dict), got {d!r}")
    check_keys(d, _LIBRARY_KEYS, "library.")
    fams = d["families"]
    if not (isinstance(fams, list) and all(isinstance(f, str) for f in fams)):
        raise IdentificationError(f"library.families: expected a list of family names (str), got {fams!r}")
    if not isinstance(d["normalize"], bool):
        raise IdentificationError(f"library.normalize: expected true or false, got {d['normalize']!r}")
    degree = _read_int(d["degree"], "library.degree", 0, MAX_DEGREE)
    control_degree = _read_int(d["control_degree"], "library.control_degree", 0, MAX_DEGREE)
    m = _read_int(d["n_states"], "library.n_states", 1)
    q = _read_int(d["n_controls"], "library.n_controls", 0)
    terms = d["terms"]
    if not isinstance(terms, list) or not terms:
        raise IdentificationError(f"library.terms: expected a non-empty list of terms, got {terms!r}")
    read = []
    for n, t in enumerate(terms):
        where = f"library.terms[{n}]"
        if not isinstance(t, dict):
            raise IdentificationError(f"{where}: expected an object (Term.to_dict), got {t!r}")
        check_keys(t, _TERM_KEYS, where + ".")
        if not isinstance(t["name"], str):
            raise IdentificationError(f"{where}.name: expected a str, got {t['name']!r}")
        powers = {}
        for key, length, top in (("abs_pow", m, None), ("sgn_pow", m, 1), ("u_pow", q, None)):
            v = t[key]
            if not (isinstance(v, list) and len(v) == length
                    and all(isinstance(e, int) and not isinstance(e, bool) and 0 <= e <= (top or e) for e in v)):
                kind = "0 or 1" if top else "integers >= 0"
                raise IdentificationError(f"{where}.{key}: expected a list of {length} {kind}, got {v!r}")
            powers[key] = tuple(v)
        term = Term(t["name"], **powers)
        if term.degree > MAX_DEGREE:
            raise IdentificationError(f"{where}: expected a term of total degree at most {MAX_DEGREE}, got "
                                      f"{term.degree} (abs_pow {list(term.abs_pow)}, u_pow {list(term.u_pow)})")
        read.append(term)
    try:
        return Library(families=tuple(fams), degree=degree, control_degree=control_degree,
                       normalize=d["normalize"], n_states=m, n_controls=q, terms=tuple(read))
    except IdentificationError as exc:  # its messages name the field: put it under library.
        raise IdentificationError(f"library.{exc}") from None
