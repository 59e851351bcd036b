"""Load-shaping filters: a linear model of a multichannel load fitted from a sample or a spectrum.

A full-knowledge controller (the clipped LQG of :mod:`scenarios.controllers.clipped_lqg`) needs the load as
the output of a linear system driven by white noise, so that the Kalman filter can estimate the load's own
state and the regulator can act on it. :func:`fit_load_shaping` builds such a model for any multichannel
load ``p(t)`` (shape ``(n, m)``; for the building the modal forces of the retained modes, N):

1. **Principal components.** The channels are scaled by ``weights`` (e.g. the modal flexibility
   ``1 / omega_j^2``, so that the ranking follows the quasi-static response they cause) and rotated to the
   eigenvectors of their zero-lag covariance: ``p = G s`` with uncorrelated components ``s_j`` ordered by
   variance (``G = diag(1 / weights) V``).
2. **One model per component.** The one-sided PSD ``G_j(f)`` of each of the first ``n_filters``
   components (Welch, Hann window; or ``v_j' S(f) v_j`` from a given cross-spectral matrix) is averaged in
   logarithmically spaced frequency bins (40 per decade) over ``band`` and fitted in log scale by the
   second-order filter

       H(s) = g (s + a) / (s^2 + 2 zeta omega_0 s + omega_0^2),     G_model(f) = 2 |H(i 2 pi f)|^2,

   driven by white noise of unit two-sided intensity (``E xi(t) xi(t')  = delta(t - t')``, i.e. a PSD of 1
   per Hz on both sides). With ``a -> 0`` it is a band-pass (an across-wind / vortex-shedding peak at
   ``omega_0`` of bandwidth ``2 zeta omega_0``, as in the narrow-band lift spectra of Kareem, J. Struct. Eng.
   110 (1984) 1427, and Vickery & Clark, J. Struct. Div. 98 (1972) 1); with ``a`` large it is a low-pass
   (an along-wind, von Karman-like decay). The fit compares ``ln(G + floor)``, ``floor`` 20 dB below the
   peak bin, so that it follows the spectrum where it has power (a Vickery-Clark peak has Gaussian tails that
   no second-order filter follows eleven decades down), weighs each bin by the number of Welch lines it
   averages (at most 16), and admits only filters whose poles lie within a factor 3 of the band (a pole far
   outside it is not identified by the data and makes the model stiff). The gain is then corrected so that
   the model's variance in the band equals the data's (the log-scale fit is biased low by the scatter of
   the estimate).
3. **White or filtered: the decision.** Each fitted component is compared with a constant (white) level by
   the Bayesian information criterion on the residuals of the log-binned spectrum,
   ``BIC = n_bins ln(RSS / n_bins) + k ln(n_bins)`` (k = 4 for the filter, 1 for the constant); the
   lower wins (a component without an admissible filter fit is white). The components after the first
   ``n_filters`` are white. A white component has the
   intensity ``W_j = mean_band(G_j) / 2`` (two-sided, units of the component squared per Hz), so white
   floor forces need no shaping state at all.

The result, :class:`LoadShaping`, is a state-space model ``z' = A z + B xi``, ``p = C z + D xi`` with
``xi`` white of unit intensity (one channel per component); its states are those of the filters.

Approximations (stated): cross-spectra between components at non-zero frequency are ignored (PCA makes
them uncorrelated at lag zero only), a component's spectrum is represented by one second-order filter, and
spectra are fitted only inside ``band``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.optimize as sopt
import scipy.signal as ssig

from ..errors import ScenarioError

__all__ = ["ComponentFit", "LoadShaping", "fit_load_shaping"]

_BINS_PER_DECADE = 40  # logarithmic frequency bins of the fitted spectrum (6 % wide)
_LINES_CAP = 16.0  # a bin weighs as many Welch lines as it holds, at most 16 (see _fit_filter)
_FLOOR = 1e-2  # spectra are compared in log(G + floor) with floor = 1e-2 of the peak bin (20 dB below it)


@dataclass(frozen=True)
class ComponentFit:
    """The model of one principal component of the load.

    Attributes
    ----------
    kind : {"filter", "white"}
        A second-order shaping filter, or white noise.
    variance : float
        Zero-lag variance of the component in the data (component units squared).
    omega_0, zeta, gain, zero : float
        Filter parameters of ``H(s) = gain (s + zero) / (s^2 + 2 zeta omega_0 s + omega_0^2)``: natural
        frequency omega_0 (rad/s), damping ratio zeta (-), gain (component units, so that ``|H(i w)|^2``
        is the component's two-sided PSD per Hz under unit white noise), zero (rad/s). NaN for a white
        component.
    intensity : float
        Two-sided intensity of the white noise that drives the component: W (component units squared per
        Hz) for a white component, 1 for a filter (unit white noise).
    bic_filter, bic_white : float
        The two information criteria of the decision (``bic_filter`` is NaN when no filter was fitted).
    """

    kind: str
    variance: float
    omega_0: float
    zeta: float
    gain: float
    zero: float
    intensity: float
    bic_filter: float
    bic_white: float

    def psd(self, f) -> np.ndarray:
        """The model's one-sided PSD at frequencies ``f`` (Hz), shape of ``f``, component units^2 per Hz."""
        f = np.asarray(f, dtype=float)
        if self.kind == "white":
            return np.full(f.shape, 2.0 * self.intensity)
        return 2.0 * _h2(2 * np.pi * f, self.omega_0, self.zeta, self.gain, self.zero)

    @property
    def peak_hz(self) -> float:
        """Natural frequency of the filter, Hz (NaN for white)."""
        return self.omega_0 / (2 * np.pi)


@dataclass(frozen=True, eq=False)
class LoadShaping:
    """A linear model of a multichannel load: ``z' = A z + B xi``, ``p = C z + D xi``.

    ``xi`` is white noise of unit two-sided intensity, one channel per principal component; ``z`` the states
    of the shaping filters (two per filtered component).

    Attributes
    ----------
    A : ndarray, shape (n_z, n_z)
        1/s, 1/s^2.
    B : ndarray, shape (n_z, n_c)
    C : ndarray, shape (m, n_z)
        Maps the filter states to the load channels (load units).
    D : ndarray, shape (m, n_c)
        The white components' direct contribution (load units times s^1/2).
    directions : ndarray, shape (m, n_c)
        ``G``: the load is ``p = G s`` in terms of the components ``s``.
    components : tuple of ComponentFit
        Per component, in order of decreasing (weighted) variance.
    band : tuple of float
        Fitted frequency band, Hz.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    directions: np.ndarray
    components: tuple[ComponentFit, ...]
    band: tuple[float, float]

    @property
    def n_states(self) -> int:
        return self.A.shape[0]

    @property
    def n_channels(self) -> int:
        return self.C.shape[0]

    @property
    def white(self) -> bool:
        """True if every component is white (no shaping state)."""
        return self.n_states == 0

    def describe(self) -> str:
        """One line per component: white or filter with its peak, damping and share of the variance."""
        total = sum(c.variance for c in self.components) or 1.0
        lines = [f"load model: {len(self.components)} components, {self.n_states} filter states, band "
                 f"{self.band[0]:.3g}-{self.band[1]:.3g} Hz"]
        for j, c in enumerate(self.components, start=1):
            share = f"{100 * c.variance / total:5.1f} % of the weighted variance"
            if c.kind == "white":
                lines.append(f"  s{j}: white, {share}")
            else:
                lines.append(f"  s{j}: filter at {c.peak_hz:.4g} Hz, zeta {c.zeta:.3g}, zero {c.zero:.3g} rad/s, "
                             f"{share} (BIC {c.bic_filter:.1f} vs white {c.bic_white:.1f})")
        return "\n".join(lines)


def _h2(w, w0, zeta, g, a):
    """|H(i w)|^2 of the second-order shaping filter."""
    return g * g * (w * w + a * a) / ((w0 * w0 - w * w) ** 2 + (2 * zeta * w0 * w) ** 2)


def _log_bins(f: np.ndarray, G: np.ndarray, band: tuple[float, float]):
    """Average ``G`` (n_f, n_c) over log-spaced bins inside ``band``.

    Returns the bin centres (n_b,) Hz, the bin means (n_b, n_c), the number of lines per bin (n_b,) and the
    lines inside the band ``f`` (n_in,), ``G`` (n_in, n_c).
    """
    inside = (f >= band[0]) & (f <= band[1])
    f, G = f[inside], G[inside]
    nb = max(8, int(math.ceil(_BINS_PER_DECADE * math.log10(band[1] / band[0]))))
    edges = np.geomspace(band[0], band[1] * (1 + 1e-12), nb + 1)
    idx = np.searchsorted(edges, f, side="right") - 1
    counts = np.bincount(idx, minlength=nb)
    keep = counts > 0
    sums = np.zeros((nb, G.shape[1]))
    np.add.at(sums, idx, G)
    fc = np.bincount(idx, weights=f, minlength=nb)
    return fc[keep] / counts[keep], sums[keep] / counts[keep][:, None], counts[keep].astype(float), f, G


def _pole_range(w0: float, zeta: float) -> tuple[float, float]:
    """Smallest and largest pole magnitude of ``s^2 + 2 zeta w0 s + w0^2``, rad/s."""
    if zeta <= 1.0:
        return w0, w0
    r = math.sqrt(zeta * zeta - 1.0)
    return w0 * (zeta - r), w0 * (zeta + r)


def _fit_filter(fb: np.ndarray, Gb: np.ndarray, nw: np.ndarray):
    """Weighted least-squares fit of ln(2 |H|^2 + floor) to ln(Gb + floor) over the bins; returns
    (params, rss) or None.

    ``floor`` is ``_FLOOR`` times the largest bin: the fit follows the spectrum where it has power and
    ignores its shape more than 20 dB below the peak (in plain log scale a narrow-band spectrum with
    Gaussian tails, as Vickery and Clark's, is fitted by a near-undamped filter whose steep skirts follow the
    tails eleven decades down, at the expense of the peak's width, the part that drives the response).

    The bin of ``nw`` Welch lines has a log-mean whose variance is about ``1 / nw`` of one line's, so the
    residuals are weighted by ``sqrt(min(nw, _LINES_CAP))``: near-homoscedastic residuals, which the BIC of
    the caller assumes (unweighted, the scatter of the one-line bins at low frequency decides the fit),
    capped so that the wide high-frequency bins, which hold hundreds of
    lines, do not alone decide the fit of a spectrum that no second-order filter follows everywhere (a
    Clough-Penzien ground motion). Admissible fits have both poles inside the band widened by 3 on each
    side (the bounds of ``omega_0``): a pole outside the fitted band is not identified by the data (an
    overdamped fit with a pole far above the band, nearly cancelled by its zero, is a white spectrum with a
    tilt, and its fast pole makes the model stiff). None when no start gives an admissible fit.
    """
    w = 2 * np.pi * fb
    floor = _FLOOR * float(Gb.max())
    lg = np.log(Gb + floor)
    sw = np.sqrt(np.minimum(nw, _LINES_CAP))
    w_lo, w_hi = w[0], w[-1]
    peak = w[np.argmax(Gb * fb)]  # the peak of the spectrum in a log-frequency sense

    def resid(th):
        w0, zeta, g, a = np.exp(th)
        return sw * (np.log(2 * _h2(w, w0, zeta, g, a) + floor) - lg)

    lo = np.log([w_lo / 3, 1e-3, 1e-30, w_lo * 1e-3])
    hi = np.log([w_hi * 3, 10.0, 1e30, w_hi * 1e3])
    best = None
    for w0 in (peak, math.sqrt(w_lo * w_hi)):
        for zeta in (0.05, 0.3, 1.0):
            for a in (w_lo * 1e-2, w0):
                g = math.sqrt(0.5 * Gb.max() / (_h2(w0, w0, zeta, 1.0, a)))
                th0 = np.clip(np.log([w0, zeta, g, a]), lo + 1e-9, hi - 1e-9)
                sol = sopt.least_squares(resid, th0, bounds=(lo, hi), method="trf", x_scale="jac")
                par = np.exp(sol.x)
                p_lo, p_hi = _pole_range(float(par[0]), float(par[1]))
                if not (w_lo / 3 * (1 - 1e-9) <= p_lo and p_hi <= 3 * w_hi * (1 + 1e-9)):
                    continue
                rss = float(sol.fun @ sol.fun)
                if best is None or rss < best[1]:
                    best = (par, rss)
    return best


def fit_load_shaping(sample=None, dt: float | None = None, *, psd=None, weights=None,
                     n_filters: int | None = 3, band: tuple[float, float] | None = None,
                     nperseg: int | None = None) -> LoadShaping:
    """Fit a white-noise-driven linear model to a multichannel load (see the module docstring).

    Parameters
    ----------
    sample : array_like, shape (n, m), optional
        A load record, time first (load units, e.g. N), sampled every ``dt``.
    dt : float, optional
        Sample interval of ``sample``, s.
    psd : tuple (freq, S), optional
        Instead of a sample: frequencies ``freq`` (Hz, shape (n_f,), increasing) and the one-sided
        cross-spectral matrix ``S`` (shape (n_f, m, m), load units^2 per Hz) of the load.
    weights : array_like, shape (m,), optional
        Positive channel weights for ranking the components (default ones).
    n_filters : int or None
        How many leading components are offered a shaping filter (the BIC decides whether they get one);
        None: all of them.
    band : tuple of float, optional
        Frequency band of the fit, Hz (default from four frequency lines of the estimate up to 0.9 of
        the Nyquist frequency, or the range of ``freq``).
    nperseg : int, optional
        Welch segment length, samples (default the power of two nearest ``n / 4``: 7 half-overlapping
        segments, so that the resolution ``1 / (nperseg dt)`` resolves narrow-band peaks).

    Returns
    -------
    LoadShaping

    Raises
    ------
    ScenarioError
        On a missing or malformed sample / spectrum, non-positive weights or a bad band.
    """
    if (sample is None) == (psd is None):
        raise ScenarioError("sample, psd: expected exactly one of a load sample or a cross-spectrum, got "
                            f"{'both' if sample is not None else 'neither'}")
    if sample is not None:
        x = np.asarray(sample, dtype=float)
        if x.ndim != 2 or x.shape[0] < 64 or x.shape[1] < 1:
            raise ScenarioError(f"sample: expected a load record of shape (n >= 64, m >= 1), got {x.shape}")
        if not np.all(np.isfinite(x)):
            raise ScenarioError("sample: expected finite values, got NaN or inf")
        if dt is None or isinstance(dt, bool) or not (isinstance(dt, int | float) and math.isfinite(dt) and dt > 0):
            raise ScenarioError(f"dt: expected the sample interval > 0 s, got {dt!r}")
        m = x.shape[1]
    else:
        try:
            freq, S = (np.asarray(a, dtype=float) for a in psd)
        except (TypeError, ValueError):
            raise ScenarioError("psd: expected a pair (freq (n_f,), S (n_f, m, m))") from None
        if freq.ndim != 1 or S.ndim != 3 or S.shape[0] != freq.size or S.shape[1] != S.shape[2] or freq.size < 8:
            raise ScenarioError(f"psd: expected freq (n_f >= 8,) and S (n_f, m, m), got {freq.shape} and {S.shape}")
        if not (np.all(np.isfinite(S)) and np.all(np.isfinite(freq)) and np.all(np.diff(freq) > 0)):
            raise ScenarioError("psd: expected finite values and increasing frequencies")
        m = S.shape[1]
    wts = np.ones(m) if weights is None else np.asarray(weights, dtype=float)
    if wts.shape != (m,) or not np.all(np.isfinite(wts)) or np.any(wts <= 0):
        raise ScenarioError(f"weights: expected {m} finite values > 0, got {np.asarray(weights).tolist()}")
    if n_filters is not None and (isinstance(n_filters, bool) or not isinstance(n_filters, int | np.integer)
                                  or n_filters < 0):
        raise ScenarioError(f"n_filters: expected an integer >= 0 or None, got {n_filters!r}")

    # principal components of the weighted channels
    if sample is not None:
        xw = (x - x.mean(axis=0)) * wts
        cov = xw.T @ xw / (x.shape[0] - 1)
    else:
        Sw = S * np.multiply.outer(wts, wts)
        cov = np.trapezoid(Sw, freq, axis=0)
    lam, V = np.linalg.eigh(0.5 * (cov + cov.T))
    order = np.argsort(lam)[::-1]
    lam, V = np.maximum(lam[order], 0.0), V[:, order]
    G = V / wts[:, None]  # p = G s
    if sample is not None:
        s = xw @ V
        seg = int(2 ** round(math.log2(max(x.shape[0] / 4, 64)))) if nperseg is None else nperseg
        if isinstance(seg, bool) or not isinstance(seg, int | np.integer) or not 16 <= seg <= x.shape[0]:
            raise ScenarioError(f"nperseg: expected an integer in [16, {x.shape[0]}], got {nperseg!r}")
        f, Gs = ssig.welch(s, fs=1.0 / dt, window="hann", nperseg=int(seg), axis=0, detrend="constant")
        default_band = (4 * f[1], 0.9 * 0.5 / dt)
    else:
        f = freq
        Gs = np.einsum("fij,ik,jk->fk", Sw, V, V).real
        default_band = (max(f[0], f[-1] * 1e-4) if f[0] > 0 else f[1], f[-1])
    bd = default_band if band is None else tuple(float(b) for b in band)
    if len(bd) != 2 or not (0 < bd[0] < bd[1]) or not all(map(math.isfinite, bd)):
        raise ScenarioError(f"band: expected (f_lo, f_hi) with 0 < f_lo < f_hi Hz, got {band!r}")
    fb, Gb, nw, f_in, G_in = _log_bins(f, Gs, bd)
    if fb.size < 8:
        raise ScenarioError(f"band: expected a band holding at least 8 frequency lines, got {bd} Hz with "
                            f"{fb.size} bins")
    n_fit = m if n_filters is None else min(int(n_filters), m)
    comps = []
    nb = fb.size
    blocks_A, blocks_B, cols_C, cols_D = [], [], [], []
    for j in range(m):
        level = float(np.mean(G_in[:, j]))  # arithmetic mean of the one-sided PSD over the band
        lg = np.log(Gb[:, j] + _FLOOR * max(float(Gb[:, j].max()), np.finfo(float).tiny))
        ww = np.minimum(nw, _LINES_CAP)
        rss_w = float(ww @ (lg - (ww @ lg) / ww.sum()) ** 2)  # weighted as in _fit_filter
        bic_w = nb * math.log(max(rss_w, 1e-300) / nb) + 1 * math.log(nb)
        bic_f = math.nan
        if j < n_fit and level > 0:
            fit = _fit_filter(fb, Gb[:, j], nw)
            if fit is not None:
                (w0, zeta, g, a), rss_f = fit
                bic_f = nb * math.log(max(rss_f, 1e-300) / nb) + 4 * math.log(nb)
        if not math.isnan(bic_f) and bic_f < bic_w:
            # variance in the band: the model's equals the data's
            model = 2 * _h2(2 * np.pi * f_in, w0, zeta, 1.0, a)
            g = math.sqrt(level / float(np.mean(model)))
            comps.append(ComponentFit("filter", float(lam[j]), w0, zeta, g, a, 1.0, bic_f, bic_w))
            blocks_A.append(np.array([[0.0, 1.0], [-w0 * w0, -2 * zeta * w0]]))
            blocks_B.append(np.array([0.0, 1.0]))
            cols_C.append((j, g * np.array([a, 1.0])))
        else:
            comps.append(ComponentFit("white", float(lam[j]), math.nan, math.nan, math.nan, math.nan, 0.5 * level,
                                      bic_f, bic_w))
            cols_D.append((j, math.sqrt(0.5 * level)))
    nz = 2 * len(blocks_A)
    A, B, Cz, D = np.zeros((nz, nz)), np.zeros((nz, m)), np.zeros((m, nz)), np.zeros((m, m))
    for i, (blk, b, (j, c)) in enumerate(zip(blocks_A, blocks_B, cols_C, strict=True)):
        sl = slice(2 * i, 2 * i + 2)
        A[sl, sl], B[sl, j] = blk, b
        Cz[:, sl] = np.outer(G[:, j], c)
    for j, d in cols_D:
        D[:, j] = G[:, j] * d
    return LoadShaping(A=A, B=B, C=Cz, D=D, directions=G, components=tuple(comps), band=(bd[0], bd[1]))

