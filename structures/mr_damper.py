"""Magnetorheological (MR) damper: the phenomenological model of Spencer, Dyke, Sain and Carlson (1997).

Model
-----
B. F. Spencer Jr., S. J. Dyke, M. K. Sain and J. D. Carlson, "Phenomenological model for
magnetorheological dampers", J. Eng. Mech. 123(3), 230-238 (1997), the "modified Bouc-Wen" model
(their Fig. 5 / Eqs. 7-14). With ``x`` the stroke of the damper (m), ``y`` the internal displacement
of the model (m), ``z`` the evolutionary (hysteretic) variable (m), ``u`` the filtered command (V) and
``v`` the command voltage (V):

    F  = c1 y' + k1 (x - x0)                                            force of the damper, N
    y' = (alpha z + c0 x' + k0 (x - y)) / (c0 + c1)
    z' = -gamma |x' - y'| z |z|^(n-1) - beta (x' - y') |z|^n + A (x' - y')
    u' = -eta (u - v)                                                   first-order command filter
    alpha = alpha_a + alpha_b u,   c1 = c1_a + c1_b u,   c0 = c0_a + c0_b u.

``F`` is the force the damper *resists* with: positive for a positive stroke velocity at large
velocity; on the two bodies it connects (TMD and floor, stroke = TMD minus floor) it acts as ``-F``
on the TMD and ``+F`` on the floor. In the plant of :mod:`structures.plant` that is the active-force
input ``f_a = -F`` with the semi-active damping set to zero (``c_min = c_max = 0``).

Parameters
----------
:meth:`MRDamperParameters.spencer1997` is the set Spencer et al. (1997) identified for their
prototype damper (their Table 1, "parameters for the generalized model"), there in N, cm, s and V and
converted here: N/cm x 100 = N/m, N s/cm x 100 = N s/m, cm^-2 x 1e4 = m^-2, cm x 0.01 = m.
Their sources and what is and is not validated: docs/mr_damper.md.

Integrator
----------
Classical fourth-order Runge-Kutta on the states ``(y, z, u)`` with a fixed internal step ``h``; within a
communication step the stroke moves linearly with the given stroke velocity (``x(t_k + s) = x_k + v_k s``,
``x' = v_k``) and the command is held. The model is stiff where the hysteretic variable saturates: the
Jacobian of ``z'`` has eigenvalues up to about ``lambda = (gamma + beta) n z_max^(n-1) |x' - y'| + A alpha
/ (c0 + c1)`` with ``z_max = (A / (gamma + beta))^(1/n)`` (about 2.4e4 1/s for the Spencer damper at 2.25 V
and 0.24 m/s), and RK4 is stable for ``h lambda < 2.78`` on the real axis. :func:`recommended_step` gives
``h = 1.2 / lambda_bound``; the loops converge as h^4 (tests/test_structures_mr_damper.py).

Scaling to a large damper
-------------------------
:meth:`MRDamperParameters.scaled` is the similarity transform of the model: with a force factor
``s_F`` and a displacement factor ``s_x``, if ``(x, y, z, F)`` solve the model for a stroke history
``x(t)``, then ``(s_x x, s_x y, s_x z, s_F F)`` solve the scaled model for ``s_x x(t)`` when every
stiffness, damping and ``alpha`` is multiplied by ``s_F / s_x``, ``x0`` by ``s_x`` and ``gamma``,
``beta`` by ``s_x^-n`` (``A``, ``n``, ``eta`` and the voltages unchanged). The time scale, hence the
command filter and the hysteresis' dependence on frequency, is kept. :meth:`MRDamperParameters.for_tmd`
picks the factors for a TMD: ``s_x`` maps the TMD's design stroke amplitude onto the 1.5 cm of
Spencer's tests, and ``s_F`` makes the peak force at full voltage, for a harmonic stroke at the TMD's
frequency and design amplitude, ``force_ratio`` (default 2) times the tuned viscous damper's peak
force ``c omega X`` (``python bench/bench_mr_damper.py`` prints the force range). At the low velocities of
a TMD the range saturates at moderate voltage: once the Bouc-Wen element no longer yields, ``y`` follows the
stroke and the force is the roll-off dashpot's, ``F ~ c1 x' + k1 (x - x0)``, with ``c1`` nearly independent
of the voltage; a property of the Spencer model (made for earthquake velocities), not of the scaling.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np

from .errors import StructureError

#: Up to this many dampers :meth:`MRDamper.simulate` runs them one by one on Python floats (cheaper than a numpy
#: step for small ensembles, docs/decisions.md); the arithmetic is the same IEEE double arithmetic in the same order.
_FLOAT_PATH_MAX = 8

__all__ = ["MRDamperParameters", "MRDamperState", "MRDamperResponse", "MRDamper", "HarmonicLoops",
           "recommended_step", "harmonic_loops"]

#: The test conditions of Spencer et al. (1997): sinusoid of 2.5 Hz and 1.5 cm amplitude, constant voltages (V).
SPENCER_TEST_FREQUENCY_HZ = 2.5
SPENCER_TEST_AMPLITUDE_M = 0.015
SPENCER_TEST_VOLTAGES_V = (0.0, 0.75, 1.5, 2.25)


@dataclass(frozen=True, kw_only=True)
class MRDamperParameters:
    """Parameters of the modified Bouc-Wen model (see the module docstring), SI units.

    Attributes
    ----------
    alpha_a : float
        Hysteretic stiffness at 0 V, N/m.
    alpha_b : float
        Its slope with the filtered voltage, N/(m V).
    c0_a, c0_b : float
        Viscous damping at large velocity, N s/m, and its slope, N s/(m V).
    c1_a, c1_b : float
        Viscous damping at low velocity (the roll-off), N s/m, and its slope, N s/(m V).
    k0 : float
        Stiffness at large velocity, N/m.
    k1 : float
        Accumulator stiffness, N/m.
    x0 : float
        Initial displacement of the accumulator spring ``k1``, m.
    gamma, beta : float
        Shape of the hysteresis, m^-n.
    A : float
        Scale of the hysteresis, -.
    n : float
        Exponent of the hysteresis, -, ``>= 1``.
    eta : float
        Bandwidth of the command filter, 1/s.
    u_max : float
        Largest command, V: commands are clipped to ``[0, u_max]``.
    """

    alpha_a: float
    alpha_b: float
    c0_a: float
    c0_b: float
    c1_a: float
    c1_b: float
    k0: float
    k1: float
    x0: float
    gamma: float
    beta: float
    A: float
    n: float
    eta: float
    u_max: float

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, int | float | np.integer | np.floating) \
                    or not math.isfinite(v):
                raise StructureError(f"MRDamperParameters.{f.name} must be a finite number, got {v!r}")
            object.__setattr__(self, f.name, float(v))
        for name in ("c0_a", "c1_a", "eta", "A"):
            if getattr(self, name) <= 0:
                raise StructureError(f"MRDamperParameters.{name} must be positive, got {getattr(self, name)!r}")
        for name in ("alpha_a", "k0", "k1", "gamma", "u_max"):
            if getattr(self, name) < 0:
                raise StructureError(f"MRDamperParameters.{name} must be non-negative, got {getattr(self, name)!r}")
        if self.n < 1:
            raise StructureError(f"MRDamperParameters.n must be >= 1, got {self.n!r}")
        if self.gamma + self.beta <= 0:
            raise StructureError("MRDamperParameters: gamma + beta must be positive (a bounded hysteresis), got "
                                 f"gamma={self.gamma!r}, beta={self.beta!r}")
        for u in (0.0, self.u_max):
            for name, a, b in (("alpha", self.alpha_a, self.alpha_b), ("c0", self.c0_a, self.c0_b),
                               ("c1", self.c1_a, self.c1_b)):
                if a + b * u < (0.0 if name == "alpha" else 1e-300):
                    raise StructureError(f"MRDamperParameters: {name} = {name}_a + {name}_b u must be "
                                         f"{'non-negative' if name == 'alpha' else 'positive'} on [0, u_max], "
                                         f"got {a + b * u!r} at u = {u!r} V")

    @classmethod
    def spencer1997(cls) -> MRDamperParameters:
        """The prototype damper of Spencer et al. (1997), Table 1, converted to SI.

        Printed (N, cm, s, V): c0a 21.0 N s/cm, c0b 3.50 N s/(cm V), k0 46.9 N/cm, c1a 283 N s/cm,
        c1b 2.95 N s/(cm V), k1 5.00 N/cm, x0 14.3 cm, alpha_a 140 N/cm, alpha_b 695 N/(cm V),
        gamma = beta = 363 cm^-2, A 301, n 2, eta 190 s^-1; tested up to 2.25 V (``u_max``).
        """
        return cls(alpha_a=140.0e2, alpha_b=695.0e2, c0_a=21.0e2, c0_b=3.50e2, c1_a=283.0e2, c1_b=2.95e2,
                   k0=46.9e2, k1=5.00e2, x0=14.3e-2, gamma=363.0e4, beta=363.0e4, A=301.0, n=2.0,
                   eta=190.0, u_max=2.25)

    def scaled(self, *, force: float, stroke: float) -> MRDamperParameters:
        """The similar damper with forces ``force`` times and displacements ``stroke`` times this one's.

        Parameters
        ----------
        force : float
            Force factor ``s_F``, -, positive.
        stroke : float
            Displacement factor ``s_x``, -, positive.
        """
        for name, v in (("force", force), ("stroke", stroke)):
            if isinstance(v, bool) or not isinstance(v, int | float | np.integer | np.floating) \
                    or not math.isfinite(v) or v <= 0:
                raise StructureError(f"scaled: {name} must be a positive finite factor, got {v!r}")
        r = force / stroke
        g = stroke ** (-self.n)
        return replace(self, alpha_a=self.alpha_a * r, alpha_b=self.alpha_b * r, c0_a=self.c0_a * r,
                       c0_b=self.c0_b * r, c1_a=self.c1_a * r, c1_b=self.c1_b * r, k0=self.k0 * r,
                       k1=self.k1 * r, x0=self.x0 * stroke, gamma=self.gamma * g, beta=self.beta * g)

    @classmethod
    def for_tmd(cls, *, damping: float, stroke: float, frequency_hz: float, force_ratio: float = 2.0,
                base: MRDamperParameters | None = None) -> MRDamperParameters:
        """A scaled Spencer damper whose force range covers a tuned TMD damper (module docstring).

        Parameters
        ----------
        damping : float
            The tuned (nominal) damping of the TMD, N s/m.
        stroke : float
            Design stroke amplitude of the TMD, m.
        frequency_hz : float
            TMD frequency, Hz.
        force_ratio : float, default 2.0
            Peak force at full voltage over the tuned damper's peak force ``damping * 2 pi f * stroke``.
        base : MRDamperParameters, optional
            The damper to scale (default :meth:`spencer1997`).
        """
        for name, v in (("damping", damping), ("stroke", stroke), ("frequency_hz", frequency_hz),
                        ("force_ratio", force_ratio)):
            if isinstance(v, bool) or not isinstance(v, int | float | np.integer | np.floating) \
                    or not math.isfinite(v) or v <= 0:
                raise StructureError(f"for_tmd: {name} must be a positive finite number, got {v!r}")
        base = cls.spencer1997() if base is None else base
        s_x = stroke / SPENCER_TEST_AMPLITUDE_M
        loops = harmonic_loops(base, amplitude=SPENCER_TEST_AMPLITUDE_M, frequency_hz=frequency_hz,
                               voltages=(base.u_max,), cycles=2, points_per_cycle=None)
        peak = float(loops.peak_force[0])
        target = force_ratio * damping * 2.0 * math.pi * frequency_hz * stroke
        return base.scaled(force=target / peak, stroke=s_x)


def recommended_step(params: MRDamperParameters, *, velocity: float, stroke: float = 0.0) -> float:
    """Internal RK4 step for strokes of velocity up to ``velocity`` (m/s) and amplitude ``stroke`` (m), s.

    ``1.2 / lambda_bound`` with ``lambda_bound = (|gamma| + |beta|) n z_max^(n-1) w + (A alpha + k0) / (c0 + c1)``,
    the larger at zero and full voltage, where ``w = velocity + (alpha z_max + k0 stroke) / (c0 + c1)``
    bounds the relative velocity ``|x' - y'|`` and ``z_max = (A / (gamma + beta))^(1/n)`` (module docstring).
    RK4 is stable up to ``h lambda = 2.78``; 1.2 leaves a margin for the bound's approximations.
    """
    for name, val, unit in (("velocity", velocity, "m/s"), ("stroke", stroke, "m")):
        if isinstance(val, bool) or not isinstance(val, int | float | np.floating) or not math.isfinite(val) \
                or val < 0:
            raise StructureError(f"recommended_step: {name} must be a non-negative finite number ({unit}), got {val!r}")
    p = params
    z_max = (p.A / (p.gamma + p.beta)) ** (1.0 / p.n)
    lam = 0.0
    for u in (0.0, p.u_max):
        a, c = p.alpha_a + p.alpha_b * u, (p.c0_a + p.c0_b * u) + (p.c1_a + p.c1_b * u)
        w = velocity + (a * z_max + p.k0 * stroke) / c
        lam = max(lam, (abs(p.gamma) + abs(p.beta)) * p.n * z_max ** (p.n - 1) * w + p.A * a / c + p.k0 / c)
    return 1.2 / max(lam, p.eta)


@dataclass(frozen=True)
class MRDamperState:
    """States of an ensemble of dampers, each of shape (n_dampers,).

    Attributes
    ----------
    y : ndarray
        Internal displacement, m.
    z : ndarray
        Evolutionary variable, m.
    u : ndarray
        Filtered command, V.
    """

    y: np.ndarray
    z: np.ndarray
    u: np.ndarray

    def __post_init__(self) -> None:
        shape = None
        for name in ("y", "z", "u"):
            arr = np.array(getattr(self, name), dtype=float)  # a read-only copy
            if arr.ndim != 1 or (shape is not None and arr.shape != shape):
                raise StructureError(f"MRDamperState.{name} must be 1-D of one length with the others, "
                                     f"got shape {arr.shape}")
            shape = arr.shape
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)


@dataclass(frozen=True)
class MRDamperResponse:
    """A simulated history (time first, ensemble last; arrays of shape (n_steps, n_dampers)).

    Attributes
    ----------
    time : ndarray, shape (n_steps,)
        Time of each sample, s.
    force : ndarray
        Damper force ``F`` at each sample (from the state and the inputs of that sample), N.
    y, z, u : ndarray
        States at each sample (m, m, V).
    final : MRDamperState
        State after the last step.
    """

    time: np.ndarray
    force: np.ndarray
    y: np.ndarray
    z: np.ndarray
    u: np.ndarray
    final: MRDamperState

    def __post_init__(self) -> None:
        for name in ("time", "force", "y", "z", "u"):
            getattr(self, name).setflags(write=False)


class MRDamper:
    """The MR damper model with its RK4 integrator, vectorised over an ensemble of dampers.

    Parameters
    ----------
    params : MRDamperParameters
    step : float
        Internal RK4 step h, s (see :func:`recommended_step`). Communication steps given to
        :meth:`advance` and :meth:`simulate` must be integer multiples of it (to 1e-9 relative).

    Notes
    -----
    The exported FMU (:func:`fmu.devices.export_mr_damper`) does the same arithmetic in the same order.
    """

    def __init__(self, params: MRDamperParameters, *, step: float) -> None:
        if not isinstance(params, MRDamperParameters):
            raise StructureError(f"params must be MRDamperParameters, got {type(params).__name__}")
        if isinstance(step, bool) or not isinstance(step, int | float | np.floating) or not math.isfinite(step) \
                or step <= 0:
            raise StructureError(f"step must be a positive finite number of seconds, got {step!r}")
        self.params = params
        self.step = float(step)

    def __repr__(self) -> str:
        return f"MRDamper(step={self.step!r})"

    # ---- model -----------------------------------------------------------------------------------
    def initial_state(self, n_dampers: int = 1) -> MRDamperState:
        """All states zero (the damper at rest, no command), shape (n_dampers,)."""
        if isinstance(n_dampers, bool) or not isinstance(n_dampers, int | np.integer) or n_dampers < 1:
            raise StructureError(f"n_dampers must be a positive integer, got {n_dampers!r}")
        z = np.zeros(int(n_dampers))
        return MRDamperState(z.copy(), z.copy(), z.copy())

    def _rates(self, y, z, u, x, xd, cmd):
        """Rates of (y, z, u); arguments are floats (one damper, fast) or arrays of one shape (an ensemble)."""
        p = self.params
        a = p.alpha_a + p.alpha_b * u
        c0 = p.c0_a + p.c0_b * u
        c1 = p.c1_a + p.c1_b * u
        yd = (a * z + c0 * xd + p.k0 * (x - y)) / (c0 + c1)
        vr = xd - yd
        az = abs(z)
        azn1 = az ** (p.n - 1.0)
        zd = -p.gamma * abs(vr) * z * azn1 - p.beta * vr * (azn1 * az) + p.A * vr
        ud = -p.eta * (u - cmd)
        return yd, zd, ud

    def force(self, state: MRDamperState, x, v) -> np.ndarray:
        """Damper force ``F = c1 y' + k1 (x - x0)`` (N, shape (n_dampers,)) for stroke ``x`` (m) and stroke
        velocity ``v`` (m/s), scalars or shape (n_dampers,)."""
        x = np.asarray(x, dtype=float)
        v = np.asarray(v, dtype=float)
        return np.asarray(self._force(state.y, state.z, state.u, x, v), dtype=float)

    def _force(self, y, z, u, x, v):
        p = self.params
        a = p.alpha_a + p.alpha_b * u
        c0 = p.c0_a + p.c0_b * u
        c1 = p.c1_a + p.c1_b * u
        yd = (a * z + c0 * v + p.k0 * (x - y)) / (c0 + c1)
        return c1 * yd + p.k1 * (x - p.x0)

    def _n_sub(self, h: float) -> int:
        ratio = h / self.step
        n = round(ratio)
        if n < 1 or abs(ratio - n) > 1e-9 * max(ratio, 1.0):
            raise StructureError(f"communication step {h!r} s is not an integer multiple of the internal step "
                                 f"{self.step!r} s (ratio {ratio:.12g})")
        return int(n)

    def _advance(self, y, z, u, x, v, cmd, n_sub: int):
        """``n_sub`` RK4 steps; floats or arrays as in :meth:`_rates`; ``cmd`` clipped by :meth:`_clip`."""
        h = self.step
        h2 = 0.5 * h
        for j in range(n_sub):
            xj = x + v * (j * h)
            xm = xj + v * h2
            xe = xj + v * h
            a1, b1, c1 = self._rates(y, z, u, xj, v, cmd)
            a2, b2, c2 = self._rates(y + h2 * a1, z + h2 * b1, u + h2 * c1, xm, v, cmd)
            a3, b3, c3 = self._rates(y + h2 * a2, z + h2 * b2, u + h2 * c2, xm, v, cmd)
            a4, b4, c4 = self._rates(y + h * a3, z + h * b3, u + h * c3, xe, v, cmd)
            y = y + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            z = z + (h / 6.0) * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
            u = u + (h / 6.0) * (c1 + 2.0 * c2 + 2.0 * c3 + c4)
        return y, z, u

    def _clip(self, cmd):
        """The command applied, V: clipped to ``[0, u_max]`` (float or array, as given)."""
        if isinstance(cmd, float):
            return min(max(cmd, 0.0), self.params.u_max)
        return np.clip(cmd, 0.0, self.params.u_max)

    def advance(self, state: MRDamperState, x, v, u, dt: float) -> MRDamperState:
        """Advance by ``dt`` (an integer multiple of :attr:`step`), stroke moving as ``x + v s``, ``u`` held.

        ``x`` (m), ``v`` (m/s), ``u`` (V, clipped to ``[0, u_max]``) are scalars or shape (n_dampers,).
        """
        n_sub = self._n_sub(float(dt))
        x, v, u = (self._as_input(name, a, state.y.shape[0]) for name, a in (("x", x), ("v", v), ("u", u)))
        if state.y.shape == (1,):  # one damper: Python floats, the same IEEE arithmetic
            try:
                out = self._advance(float(state.y[0]), float(state.z[0]), float(state.u[0]), float(x[0]),
                                    float(v[0]), self._clip(float(u[0])), n_sub)
            except OverflowError:  # a float power overflowed (numpy would give inf)
                out = (math.inf,) * 3
            y, z, uf = (np.array([w]) for w in out)
        else:
            y, z, uf = self._advance(state.y, state.z, state.u, x, v, self._clip(u), n_sub)
        if not (np.isfinite(y).all() and np.isfinite(z).all() and np.isfinite(uf).all()):
            raise StructureError(f"the MR damper state became non-finite within a step of {dt!r} s (internal step "
                                 f"{self.step!r} s too large for this motion? see recommended_step)")
        return MRDamperState(y, z, uf)

    @staticmethod
    def _as_input(name: str, a, n: int) -> np.ndarray:
        arr = np.asarray(a, dtype=float)
        if arr.ndim == 0:
            arr = np.full(n, float(arr))
        if arr.shape != (n,):
            raise StructureError(f"{name} must be a scalar or of shape ({n},), got shape {arr.shape}")
        if not np.isfinite(arr).all():
            bad = int(np.flatnonzero(~np.isfinite(arr))[0])
            raise StructureError(f"{name} must be finite, got {float(arr[bad])!r} at index {bad}")
        return arr

    def _run(self, y, z, uf, xs, vs, us, n_sub: int, out):
        """The sample loop of :meth:`simulate`: fills ``out[0..3]`` (force, y, z, u) row by row; final state."""
        force, ys, zs, ufs = out[0], out[1], out[2], out[3]
        try:
            for k in range(len(xs)):
                force[k] = self._force(y, z, uf, xs[k], vs[k])
                ys[k], zs[k], ufs[k] = y, z, uf
                y, z, uf = self._advance(y, z, uf, xs[k], vs[k], us[k], n_sub)
        except OverflowError:  # a float power overflowed (Python floats raise where numpy gives inf)
            return math.inf, math.inf, math.inf
        return y, z, uf

    def simulate(self, x, v, u, *, dt: float, state: MRDamperState | None = None) -> MRDamperResponse:
        """Force history for sampled stroke, stroke velocity and command (the FMU's semantics).

        Sample k gives ``F_k`` from the state at ``t_k`` and ``x_k``, ``v_k``; the step from ``t_k`` to
        ``t_k + dt`` moves the stroke as ``x_k + v_k s`` with ``u_k`` held.

        Parameters
        ----------
        x, v, u : array_like, shape (n_steps,) or (n_steps, n_dampers)
            Stroke (m), stroke velocity (m/s), command (V); a 1-D array is one damper (output shape
            (n_steps, 1)); the three are broadcast to a common shape.
        dt : float
            Sample interval, s, an integer multiple of :attr:`step`.
        state : MRDamperState, optional
            Initial state (default :meth:`initial_state`).
        """
        try:
            xs, vs, us = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (x, v, u)))
        except ValueError:
            raise StructureError(f"x, v, u must broadcast to one shape, got {np.shape(x)}, {np.shape(v)}, "
                                 f"{np.shape(u)}") from None
        if xs.ndim == 1:
            xs, vs, us = xs[:, None], vs[:, None], us[:, None]
        if xs.ndim != 2 or xs.shape[0] < 1:
            raise StructureError(f"x, v, u must have shape (n_steps,) or (n_steps, n_dampers), got {xs.shape}")
        for name, arr in (("x", xs), ("v", vs), ("u", us)):
            if not np.isfinite(arr).all():
                k = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
                raise StructureError(f"{name} must be finite, got {float(arr[k])!r} at index {k}")
        n_steps, n = xs.shape
        n_sub = self._n_sub(float(dt))
        st = self.initial_state(n) if state is None else state
        if st.y.shape != (n,):
            raise StructureError(f"state must hold {n} dampers, got shape {st.y.shape}")
        out = np.empty((4, n_steps, n))
        if n <= _FLOAT_PATH_MAX:  # a few dampers: one by one on Python floats (see _FLOAT_PATH_MAX)
            finals = [self._run(float(st.y[j]), float(st.z[j]), float(st.u[j]), xs[:, j].tolist(), vs[:, j].tolist(),
                                self._clip(us[:, j]).tolist(), n_sub, out[:, :, j]) for j in range(n)]
            y, z, uf = (np.array(w, dtype=float) for w in zip(*finals, strict=True))
        else:
            y, z, uf = (np.asarray(w, dtype=float) for w in
                        self._run(st.y, st.z, st.u, xs, vs, self._clip(us), n_sub, out))
        if not (np.isfinite(out).all() and np.isfinite(y).all() and np.isfinite(z).all()):
            raise StructureError(f"the MR damper state became non-finite (internal step {self.step!r} s too large "
                                 "for this motion? see recommended_step)")
        return MRDamperResponse(np.arange(n_steps) * float(dt), out[0], out[1], out[2], out[3],
                                MRDamperState(y, z, uf))


@dataclass(frozen=True)
class HarmonicLoops:
    """Force loops under a harmonic stroke at constant voltages (ensemble axis = voltage).

    Attributes
    ----------
    voltages : ndarray, shape (n_v,)
        Command voltages, V (held from t = 0; the filter starts at 0 V).
    time : ndarray, shape (n_t,)
        Time of the last cycle's samples, s.
    x, v : ndarray, shape (n_t,)
        Stroke (m) and stroke velocity (m/s) of the last cycle.
    force : ndarray, shape (n_t, n_v)
        Damper force over the last cycle, N.
    peak_force : ndarray, shape (n_v,)
        ``max |F|`` over the last cycle, N.
    step : float
        Internal step used, s.
    """

    voltages: np.ndarray
    time: np.ndarray
    x: np.ndarray
    v: np.ndarray
    force: np.ndarray
    peak_force: np.ndarray
    step: float

    def __post_init__(self) -> None:
        for name in ("voltages", "time", "x", "v", "force", "peak_force"):
            getattr(self, name).setflags(write=False)

    def force_at(self, *, x: float | None = None, v: float | None = None, branch: str = "up") -> np.ndarray:
        """Force (N, shape (n_v,)) where the loop passes stroke ``x`` (m) or velocity ``v`` (m/s).

        ``branch="up"``: on the half cycle with positive velocity (for ``x``) or increasing velocity
        (for ``v``); ``"down"`` the other one. Linear interpolation between samples.
        """
        if (x is None) == (v is None):
            raise StructureError("force_at: give exactly one of x and v")
        if branch not in ("up", "down"):
            raise StructureError(f"force_at: branch must be 'up' or 'down', got {branch!r}")
        if x is not None:
            sel = self.v > 0 if branch == "up" else self.v < 0
            key, target = self.x, x
        else:
            acc = np.gradient(self.v)
            sel = acc > 0 if branch == "up" else acc < 0
            key, target = self.v, v
        idx = np.flatnonzero(sel)
        order = np.argsort(key[idx])
        k, f = key[idx][order], self.force[idx][order]
        if not (k[0] <= target <= k[-1]):
            raise StructureError(f"force_at: {target!r} is outside the loop's range [{k[0]!r}, {k[-1]!r}]")
        return np.array([np.interp(target, k, f[:, j]) for j in range(f.shape[1])])


def harmonic_loops(params: MRDamperParameters, *, amplitude: float = SPENCER_TEST_AMPLITUDE_M,
                   frequency_hz: float = SPENCER_TEST_FREQUENCY_HZ, voltages=SPENCER_TEST_VOLTAGES_V,
                   cycles: int = 2, step: float | None = None,
                   points_per_cycle: int | None = None) -> HarmonicLoops:
    """Simulate ``x = amplitude sin(2 pi f t)`` at constant voltages; the last cycle's loops.

    Parameters
    ----------
    params : MRDamperParameters
    amplitude : float, default 0.015
        Stroke amplitude, m (Spencer et al.'s 1.5 cm).
    frequency_hz : float, default 2.5
        Hz (Spencer et al.'s 2.5 Hz).
    voltages : sequence of float, default (0, 0.75, 1.5, 2.25)
        Constant command voltages, V (one ensemble member each).
    cycles : int, default 2
        Cycles simulated from rest; the last is returned (the first settles the hysteresis and the filter).
    step : float, optional
        Internal RK4 step, s; default :func:`recommended_step` at the peak velocity, rounded so that a
        cycle holds an integer number of steps.
    points_per_cycle : int, optional
        Samples per cycle (the communication step); default one per internal step.
    """
    for name, val in (("amplitude", amplitude), ("frequency_hz", frequency_hz)):
        if isinstance(val, bool) or not isinstance(val, int | float | np.floating) or not math.isfinite(val) \
                or val <= 0:
            raise StructureError(f"harmonic_loops: {name} must be a positive finite number, got {val!r}")
    if isinstance(cycles, bool) or not isinstance(cycles, int) or cycles < 1:
        raise StructureError(f"harmonic_loops: cycles must be a positive integer, got {cycles!r}")
    volts = np.atleast_1d(np.asarray(voltages, dtype=float))
    if volts.ndim != 1 or not np.isfinite(volts).all():
        raise StructureError(f"harmonic_loops: voltages must be a 1-D sequence of finite numbers, got {voltages!r}")
    w = 2.0 * math.pi * frequency_hz
    period = 1.0 / frequency_hz
    if step is None:
        step = recommended_step(params, velocity=amplitude * w, stroke=amplitude)
    if isinstance(step, bool) or not isinstance(step, int | float | np.floating) or not math.isfinite(step) \
            or step <= 0:
        raise StructureError(f"harmonic_loops: step must be a positive finite number of seconds, got {step!r}")
    n_int = max(int(math.ceil(period / step * (1.0 - 1e-12))), 8)  # (1 - 1e-12): step = period / k gives k
    if points_per_cycle is None:
        points_per_cycle = n_int
    if isinstance(points_per_cycle, bool) or not isinstance(points_per_cycle, int | np.integer) \
            or points_per_cycle < 8:
        raise StructureError(f"harmonic_loops: points_per_cycle must be an integer >= 8, got {points_per_cycle!r}")
    points_per_cycle = int(points_per_cycle)
    if n_int % points_per_cycle:
        n_int = int(math.ceil(n_int / points_per_cycle)) * points_per_cycle
    h = period / n_int
    dt = period / points_per_cycle
    t = np.arange(cycles * points_per_cycle) * dt
    x = amplitude * np.sin(w * t)
    v = amplitude * w * np.cos(w * t)
    model = MRDamper(params, step=h)
    res = model.simulate(x[:, None], v[:, None], np.broadcast_to(volts, (t.size, volts.size)), dt=dt)
    last = slice((cycles - 1) * points_per_cycle, None)
    f = res.force[last]
    return HarmonicLoops(volts, t[last], x[last], v[last], f, np.abs(f).max(axis=0), h)
