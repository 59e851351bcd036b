"""Spectral representation of stationary Gaussian vector processes: the machinery of the wind loads.

A zero-mean stationary Gaussian vector process ``x_j(t)``, ``j = 1..n`` (wind speed or force at ``n``
heights), is given by its one-sided cross-spectral matrix

    G_jk(f) = sqrt(G_j(f) G_k(f)) gamma_jk(f)          (units of x squared per Hz, f in Hz)

with auto-spectra ``G_j`` and a coherence ``gamma(f)`` (real or complex Hermitian, positive definite).
It is simulated as a sum of harmonics (the spectral representation, Shinozuka & Jan, J. Sound Vib. 25
(1972) 111; Shinozuka & Deodatis, Appl. Mech. Rev. 44 (1991) 191) on the frequency lines

    f_l = (l + 1/2) df,   l = 0 .. N - 1,   each the midpoint of its cell [l df, (l + 1) df],

    x_j(t) = Re sum_l sqrt(2 P_jl) sum_{m <= j} L_jm(f_l) xi_ml exp(2 pi i f_l t),

where ``P_jl`` is the variance of point ``j`` in cell ``l`` (the exact integral of ``G_j`` over the cell,
when the caller has it in closed form, else ``G_j(f_l) df``), ``L(f_l)`` the lower Cholesky factor of the
coherence at the line, and ``xi_ml`` independent standard complex Gaussian variables (``E|xi|^2 = 1``),
i.e. independent uniform phases per line *and* column with Rayleigh amplitudes. Then
``E[x_j x_k] = sum_l sqrt(P_jl P_kl) Re gamma_jk(f_l)``: the discretised target covariance, and the
process is exactly Gaussian for any number of lines (the random-amplitude form of the spectral
representation; Shinozuka & Deodatis 1991, Sec. 3; Grigoriu, Probab. Eng. Mech. 8 (1993) 75, who shows that
the random-phase form with fixed amplitudes is Gaussian only as N grows).

Line spacing: the double-indexed frequencies of Deodatis (J. Eng. Mech. 122 (1996) 778) make the field ergodic
over its period ``n / df``, but the ``n`` lines of a cell are ``df / n`` apart, closer than a record shorter
than the period resolves (why they are not used: ``docs/decisions.md``, "scenarios: loads"). Here the step is
tied to the record length instead: ``df = 1 / (n_fft dt)`` with
``n_fft >= n_samples`` (a fast FFT length), so ``df <= 1 / T`` and consecutive lines are resolved by the
record. A band of width ``W`` of one record then carries about ``W T`` independent spectral estimates,
as for a record of a genuinely Gaussian process, and Welch coherence estimates of one record scatter
and are biased as the estimation theory for Gaussian records says (``tests/test_scenarios_loads_wind.py``).

Synthesis: with ``t_k = k dt`` and ``f_l = (l + 1/2) / (n_fft dt)``,
``x_j(t_k) = Re[exp(i pi k / n_fft) sum_l A_jl exp(2 pi i l k / n_fft)]``: one inverse FFT of length
``n_fft`` per point, exact at the requested step (no interpolation). The field's period is
``2 n_fft dt`` (at least twice the record). Cost: one Cholesky factor per line, or per group of lines of relative
width ``rho`` (:func:`line_amplitudes`; a single one when the coherence does not depend on frequency), and
``n`` FFTs of length ``n_fft``; memory bounded by chunking.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.fft

from ..errors import ScenarioError

__all__ = ["CHUNK_ELEMENTS", "FrequencyGrid", "frequency_grid", "line_amplitudes", "synthesize", "simulate"]

#: Elements per temporary batch (coherence matrices, FFT buffers): ~32 MB complex.
CHUNK_ELEMENTS = 2_000_000
_CHUNK_ELEMENTS = CHUNK_ELEMENTS


@dataclass(frozen=True)
class FrequencyGrid:
    """Frequency lines ``f_l = (l + 1/2) df``, ``l = 0 .. n_lines - 1``, of a record sampled at ``dt``.

    Attributes
    ----------
    dt : float
        Time step of the record, s.
    n_fft : int
        FFT length; ``df = 1 / (n_fft dt)``.
    n_lines : int
        Number of lines ``N``; the cells cover ``[0, N df]``.
    """

    dt: float
    n_fft: int
    n_lines: int

    @property
    def df(self) -> float:
        """Line spacing (width of a cell), Hz."""
        return 1.0 / (self.n_fft * self.dt)

    @property
    def frequencies(self) -> np.ndarray:
        """The lines ``(l + 1/2) df``, Hz, shape (n_lines,)."""
        return (np.arange(self.n_lines) + 0.5) * self.df

    @property
    def edges(self) -> np.ndarray:
        """Cell edges ``l df``, ``l = 0 .. n_lines``, Hz, shape (n_lines + 1,)."""
        return np.arange(self.n_lines + 1) * self.df

    @property
    def cutoff(self) -> float:
        """Upper edge of the last cell ``N df``, Hz."""
        return self.n_lines * self.df

    @property
    def period(self) -> float:
        """Period of the simulated field ``2 / df``, s."""
        return 2.0 / self.df


def frequency_grid(*, n_samples: int, dt: float, cutoff: float, frequency_step: float | None = None
                   ) -> FrequencyGrid:
    """The lines for a record of ``n_samples`` samples at ``dt`` up to ``cutoff``.

    Parameters
    ----------
    n_samples : int
        Samples of the record (``T = n_samples dt``), at least 2.
    dt : float
        Time step, s.
    cutoff : float
        Highest frequency to represent, Hz, at most the Nyquist frequency ``1 / (2 dt)``; the cells cover
        ``[0, floor(cutoff / df) df]``.
    frequency_step : float, optional
        Largest acceptable line spacing, Hz, at most ``1 / T``; default ``1 / T``. The spacing used is
        ``1 / (n_fft dt)`` with ``n_fft`` the smallest fast FFT length with ``n_fft dt >= max(T,
        1 / frequency_step)``, so it is at most the one asked for.

    Returns
    -------
    FrequencyGrid
    """
    if n_samples < 2:
        raise ScenarioError(f"n_samples: expected at least 2, received {n_samples!r}")
    span = n_samples * dt
    if frequency_step is not None:
        if frequency_step * span > 1.0 + 1e-9:
            raise ScenarioError(f"frequency_step: expected at most 1 / record length = {1.0 / span:g} Hz "
                                f"(lines the record resolves), received {frequency_step!r} Hz")
        span = max(span, 1.0 / frequency_step)
    n_fft = scipy.fft.next_fast_len(int(math.ceil(span / dt - 1e-9)), real=False)
    df = 1.0 / (n_fft * dt)
    if cutoff > 0.5 / dt * (1.0 + 1e-12):
        raise ScenarioError(f"cutoff_frequency: expected at most the Nyquist frequency 1/(2 dt) = "
                            f"{0.5 / dt:g} Hz, received {cutoff!r} Hz")
    n_lines = int(math.floor(cutoff / df * (1.0 + 1e-12)))
    if n_lines < 1:
        raise ScenarioError(f"cutoff_frequency: expected at least one frequency step {df:g} Hz, "
                            f"received {cutoff!r} Hz")
    return FrequencyGrid(dt=float(dt), n_fft=int(n_fft), n_lines=n_lines)


CoherenceSpec = np.ndarray | Callable[[np.ndarray], np.ndarray]


def line_amplitudes(line_variance: np.ndarray, coherence: CoherenceSpec, frequencies: np.ndarray,
                    rng: np.random.Generator, *, group_width: float = 0.0, what: str = "coherence"
                    ) -> np.ndarray:
    """Complex amplitudes ``A_jl = sqrt(2 P_jl) sum_m L_jm(f_l) xi_ml`` of the lines.

    Parameters
    ----------
    line_variance : ndarray, shape (n_lines, n)
        Variance ``P_jl`` carried by line ``l`` at point ``j`` (units of x squared), non-negative.
    coherence : ndarray, shape (n, n), or callable
        The coherence matrix if it does not depend on frequency, else a function of the line frequencies
        (Hz, shape (k,)) returning the matrices, shape (k, n, n); Hermitian positive definite.
    frequencies : ndarray, shape (n_lines,)
        The lines, Hz.
    rng : numpy.random.Generator
        Source of ``xi`` (drawn once, shape (n_lines, n), real then imaginary parts).
    group_width : float
        Relative width ``rho`` of the groups of lines that share one Cholesky factor (taken at the middle
        of the group's lines), dimensionless; 0 (default): one factor per line. Group ``g`` holds the lines
        in ``[f_0 (1 + rho)^g, f_0 (1 + rho)^(g + 1))``, so a group is at most ``rho`` times its lowest
        frequency wide. For a coherence ``exp(-a f)`` (Davenport's, any ``a >= 0``) a line's coherence
        then departs from its own value by at most ``max_a a (rho f / 2) exp(-a f) = rho / (2 e)``
        (0.009 at ``rho = 0.05``); the line powers stay exact.
    what : str
        Names the culprit in the error raised when the coherence is not positive definite.

    Returns
    -------
    ndarray, shape (n_lines, n), complex
    """
    n_lines, n = line_variance.shape
    xi = rng.standard_normal((2, n_lines, n))
    xi = (xi[0] + 1j * xi[1]) * math.sqrt(0.5)  # E|xi|^2 = 1
    amp = np.empty((n_lines, n), dtype=complex)

    def chol(c: np.ndarray) -> np.ndarray:
        try:
            return np.linalg.cholesky(c)
        except np.linalg.LinAlgError:
            raise ScenarioError(f"{what}: expected a positive definite coherence matrix (points far enough "
                                "apart for double precision), received a matrix that is not") from None

    if not callable(coherence):
        L = chol(np.asarray(coherence))
        amp[:] = xi @ L.T  # sum_m L_jm xi_lm
    else:
        starts = _group_starts(frequencies, group_width)  # (G + 1,) line indices, last = n_lines
        centres = 0.5 * (frequencies[starts[:-1]] + frequencies[starts[1:] - 1])
        step = max(1, _CHUNK_ELEMENTS // (n * n))
        for g0 in range(0, centres.size, step):
            L = chol(coherence(centres[g0:g0 + step]))  # (k, n, n)
            first, stop = starts[g0:g0 + L.shape[0]], starts[g0 + 1:g0 + L.shape[0] + 1]
            single = stop - first == 1  # groups of one line: one batched product
            amp[first[single]] = np.einsum("ljm,lm->lj", L[single], xi[first[single]])
            for g in np.flatnonzero(~single):
                sl = slice(first[g], stop[g])
                amp[sl] = xi[sl] @ L[g].T
    amp *= np.sqrt(2.0 * line_variance)
    return amp


def _group_starts(frequencies: np.ndarray, rho: float) -> np.ndarray:
    """First line of each group of lines ``[f_0 (1 + rho)^g, f_0 (1 + rho)^(g + 1))``, and ``n_lines``."""
    n_lines = frequencies.size
    if rho <= 0.0:
        return np.arange(n_lines + 1)
    g = np.floor(np.log(frequencies / frequencies[0]) / math.log1p(rho) + 1e-9).astype(np.int64)
    first = np.flatnonzero(np.diff(g, prepend=-1))
    return np.append(first, n_lines)


def synthesize(amplitudes: np.ndarray, grid: FrequencyGrid, n_samples: int, *,
               chunk_elements: int = _CHUNK_ELEMENTS) -> np.ndarray:
    """``x_j(t_k) = Re sum_l A_jl exp(2 pi i f_l t_k)`` on ``t_k = k dt``, ``k < n_samples``.

    Parameters
    ----------
    amplitudes : ndarray, shape (n_lines, n), complex
        Line amplitudes on ``grid`` (units of x).
    grid : FrequencyGrid
    n_samples : int
        At most ``grid.n_fft``.
    chunk_elements : int
        Complex elements of the FFT buffer (points transformed together: ``chunk_elements // n_fft``, at
        least one); the temporaries are about two such buffers (16 bytes per element).

    Returns
    -------
    ndarray, shape (n_samples, n)
    """
    n_lines, n = amplitudes.shape
    nf = grid.n_fft
    shift = np.exp(1j * np.pi * np.arange(n_samples) / nf)  # exp(i pi df t_k): the half-cell offset
    out = np.empty((n_samples, n))
    chunk = max(1, min(n, chunk_elements // nf))
    buf = np.zeros((chunk, nf), dtype=complex)
    for j0 in range(0, n, chunk):
        js = slice(j0, min(n, j0 + chunk))
        c = js.stop - js.start
        b = buf[:c]
        b[:, n_lines:] = 0.0
        b[:, :n_lines] = amplitudes[:, js].T
        y = scipy.fft.ifft(b, axis=-1, norm="forward", overwrite_x=True)  # sum_l b_l exp(+2 pi i l k / nf)
        out[:, js] = (y[:, :n_samples] * shift).real.T
    return out


def simulate(*, line_variance: np.ndarray, coherence: CoherenceSpec, grid: FrequencyGrid, n_samples: int,
             rng: np.random.Generator, group_width: float = 0.0, what: str = "coherence",
             chunk_elements: int = _CHUNK_ELEMENTS) -> np.ndarray:
    """A record of the Gaussian vector process: :func:`line_amplitudes` then :func:`synthesize` (its
    ``chunk_elements``).

    Returns
    -------
    ndarray, shape (n_samples, n)
        Time first, one column per point (units of the square root of ``line_variance``).
    """
    amp = line_amplitudes(line_variance, coherence, grid.frequencies, rng, group_width=group_width, what=what)
    return synthesize(amp, grid, n_samples, chunk_elements=chunk_elements)
