"""Co-simulation stepper: exact ZOH at the nominal damping, implicit rank-one coupling of the rest.

With ``A_n = A0 - c_n b_e h'`` (the state matrix at the nominal damping ``c_n``) the plant is

    x' = A_n x + B_w w + b_e f_a + b_g a_g + b_e df,      df = -(c - c_n) h' x,

where ``df`` is the part of the damper force that departs from the nominal and ``a_g`` the ground
acceleration (see :mod:`structures.plant`). Over one step the forces ``w`` and ``f_a``, the ground
acceleration ``a_g`` and the command ``c`` are held (zero-order hold) and ``df`` is taken linear in
time (first-order hold) between its values at both ends of the step. With

    Phi = e^{A_n dt},  Gamma_w = int_0^dt e^{A_n s} ds B_w,  g0 = int_0^dt e^{A_n s} ds b_e,
    g1 = int_0^dt e^{A_n (dt - s)} (s / dt) ds b_e,  Gamma_g = int_0^dt e^{A_n s} ds b_g,

one step is

    y       = Phi x_k + Gamma_w w_k + g0 f_a + Gamma_g a_g + (g0 - g1) df_k
    x_{k+1} = y - dc g1 (h' y) / (1 + dc h' g1),        dc = c_k - c_n,

which is the first-order-hold update with ``df_{k+1} = -dc h' x_{k+1}`` solved exactly by
Sherman-Morrison (a scalar division). It is exact (to round-off) at ``c = c_n`` for any step, and
second-order accurate in ``dt`` otherwise; the trapezoid-like treatment of the damper keeps it stable
for any step and any damping in ``[c_min, c_max]``. The arithmetic is matrices times vectors and a
few scalars, the same in numpy and in the C of the exported FMU. ``Gamma_g`` comes from its own
matrix exponential, so that ``Phi``, ``Gamma_w``, ``g0`` and ``g1`` (and every result without a
ground acceleration) do not depend on it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg as sla

from .errors import StructureError

if TYPE_CHECKING:  # pragma: no cover
    from .plant import Plant

__all__ = ["DiscretePlant", "PlantResponse"]


@dataclass(frozen=True, eq=False)
class PlantResponse:
    """Result of :meth:`DiscretePlant.simulate`; outputs are evaluated on demand.

    Attributes
    ----------
    plant : Plant
    time : ndarray, shape (n_steps + 1,)
        s, ``t_k = k dt``.
    states : ndarray, shape (n_steps + 1, n_states)
    forces : ndarray, shape (n_steps, n_floors)
        Floor forces of each step, N.
    damping : ndarray, shape (n_steps,)
        Damping actually applied in each step (after clipping), N s/m.
    active_force : ndarray, shape (n_steps,)
        Active force of each step, N.
    ground_acceleration : ndarray, shape (n_steps,)
        Ground acceleration of each step, m/s^2 (states and displacement outputs are relative to
        the ground, acceleration outputs absolute).

    Outputs at ``t_k`` use the state at ``t_k`` and the inputs of step k (the last row uses the last
    inputs): ``resp["x_76"]`` evaluates one output, shape (n_steps + 1,); :attr:`outputs` all of them.
    """

    plant: Plant
    time: np.ndarray
    states: np.ndarray
    forces: np.ndarray
    damping: np.ndarray
    active_force: np.ndarray
    ground_acceleration: np.ndarray

    @property
    def output_names(self) -> tuple[str, ...]:
        return self.plant.output_names

    def _inputs(self):
        tail = lambda a: np.concatenate([a, a[-1:]], axis=0)  # noqa: E731
        return (tail(self.forces), tail(self.damping), tail(self.active_force),
                tail(self.ground_acceleration))

    def select(self, names) -> np.ndarray:
        """The named outputs over time, shape (n_steps + 1, len(names))."""
        w, c, f_a, a_g = self._inputs()
        return self.plant.outputs(self.states, w, c, f_a, a_g, names=names)

    def __getitem__(self, name: str) -> np.ndarray:
        """One output over time, shape (n_steps + 1,)."""
        return self.select([name])[:, 0]

    @cached_property
    def outputs(self) -> np.ndarray:
        """All outputs, shape (n_steps + 1, n_outputs), in the order of :attr:`output_names`."""
        w, c, f_a, a_g = self._inputs()
        return self.plant.outputs(self.states, w, c, f_a, a_g)


@dataclass(frozen=True, eq=False)
class DiscretePlant:
    """Stepper of a :class:`Plant` at a fixed step (see the module docstring for the scheme).

    Attributes
    ----------
    plant : Plant
    dt : float
        Step, s.
    c_nominal : float
        Damping at which the step is exact, N s/m.
    Phi : ndarray, shape (n_states, n_states)
    Gamma_w : ndarray, shape (n_states, n_floors)
        State change per N of floor force held over a step, m/N and m/(N s).
    Gamma_g : ndarray, shape (n_states,)
        State change per m/s^2 of ground acceleration held over a step (s^2 and s for physical
        coordinates).
    g0, g1, h : ndarray, shape (n_states,)
    hg1 : float
        ``h' g1``, s (stroke velocity per unit force pair after one step, m/s per N).
    """

    plant: Plant
    dt: float
    c_nominal: float
    Phi: np.ndarray
    Gamma_w: np.ndarray
    Gamma_g: np.ndarray
    g0: np.ndarray
    g1: np.ndarray
    h: np.ndarray
    hg1: float

    @classmethod
    def from_plant(cls, plant: Plant, dt: float, *, c_nominal: float | None = None) -> DiscretePlant:
        """Discretise ``plant`` at step ``dt`` (s) around ``c_nominal`` (N s/m, default the TMD's nominal)."""
        if isinstance(dt, bool) or not isinstance(dt, int | float | np.floating) or not np.isfinite(dt) or dt <= 0:
            raise StructureError(f"dt must be a positive finite number of seconds, got {dt!r}")
        dt = float(dt)
        c_n = plant.c_nominal if c_nominal is None else float(c_nominal)
        if not np.isfinite(c_n) or c_n < 0:
            raise StructureError(f"c_nominal must be non-negative and finite, got {c_nominal!r}")
        nx, nw = plant.n_states, plant.n_floors
        A = plant.A(c_n)
        B = np.column_stack([plant.B_w, plant.b_e])
        nu = nw + 1
        big = np.zeros((nx + nu + 1, nx + nu + 1))
        big[:nx, :nx] = A * dt
        big[:nx, nx:nx + nu] = B * dt
        big[nx + nu - 1, nx + nu] = 1.0  # the b_e input ramps: u(s) = u_k + r s / dt
        E = sla.expm(big)
        Phi = E[:nx, :nx]
        Gamma = E[:nx, nx:nx + nu]
        g1 = E[:nx, nx + nu]
        h = plant.h.copy()
        hg1 = float(h @ g1)
        for c in (plant.c_min, plant.c_max):
            if np.isfinite(c) and 1.0 + (c - c_n) * hg1 <= 0.0:
                raise StructureError(
                    f"step dt={dt} s cannot carry damping {c} N s/m around c_nominal={c_n} N s/m "
                    f"(1 + dc h'g1 = {1.0 + (c - c_n) * hg1:.3g} <= 0); use a smaller step or a "
                    "c_nominal inside the bounds"
                )
        # the ground input in its own exponential: the one above stays as it was, to the bit
        gbig = np.zeros((nx + 1, nx + 1))
        gbig[:nx, :nx] = A * dt
        gbig[:nx, nx] = plant.b_g * dt
        Gamma_g = sla.expm(gbig)[:nx, nx]
        arrays = [Phi, Gamma[:, :nw], Gamma_g, Gamma[:, nw], g1, h]
        for a in arrays:
            a.setflags(write=False)
        return cls(plant=plant, dt=dt, c_nominal=c_n, Phi=Phi, Gamma_w=Gamma[:, :nw], Gamma_g=Gamma_g,
                   g0=Gamma[:, nw], g1=g1, h=h, hg1=hg1)

    @property
    def n_states(self) -> int:
        return self.Phi.shape[0]

    def step(self, x, w, c, f_a=0.0, a_g=0.0) -> np.ndarray:
        """Advance one step, vectorised over leading axes.

        Parameters
        ----------
        x : array_like, shape (..., n_states)
            State at the start of the step (m and m/s for physical coordinates).
        w : array_like, shape (..., n_floors)
            Floor forces held over the step, N.
        c : array_like, shape (...)
            Damping command, N s/m (finite; clipped to ``[c_min, c_max]``).
        f_a : array_like, shape (...)
            Active force, N.
        a_g : array_like, shape (...)
            Ground acceleration held over the step, m/s^2.

        Returns
        -------
        ndarray, shape (..., n_states)

        Raises
        ------
        StructureError
            If an argument holds NaN or inf (the message names it and the first bad index, as
            :meth:`simulate` does; an infinite damping command is rejected, not clipped), if ``x`` or
            ``w`` has the wrong last axis or the leading axes do not broadcast, or if finite inputs
            overflow to a non-finite state.
        """
        # Only c is checked up front (clipping would turn an infinite command into c_max). NaN or inf in
        # x, w, f_a or a_g always reaches the new state (NaN propagates, inf * 0 is NaN), so the sum of the
        # result, one reduction, stands for their checks; the arguments are searched only when it is not
        # finite (their cost: bench/bench_plant.py).
        c = self._clip(c)
        x = np.asarray(x, dtype=float)
        w = np.asarray(w, dtype=float)
        if x.ndim < 1 or x.shape[-1] != self.n_states:
            raise StructureError(f"x must have shape (..., {self.n_states}), got {x.shape}")
        if w.ndim < 1 or w.shape[-1] != self.Gamma_w.shape[1]:
            raise StructureError(f"w must have shape (..., {self.Gamma_w.shape[1]}), got {w.shape}")
        f_a = np.asarray(f_a, dtype=float)
        a_g = np.asarray(a_g, dtype=float)
        try:
            out = self._advance(x, w, c, f_a, a_g)
        except ValueError:
            raise StructureError(f"x, w, c, f_a, a_g: leading axes must broadcast, got shapes {x.shape}, "
                                 f"{w.shape}, {np.shape(c)}, {f_a.shape}, {a_g.shape}") from None
        if not math.isfinite(out.sum()) and not np.isfinite(out).all():  # the sum may overflow: look again
            for name, arr, what in (("x", x, "state"), ("w", w, "floor force (N)"),
                                    ("f_a", f_a, "active force (N)"),
                                    ("a_g", a_g, "ground acceleration (m/s^2)")):
                if not np.isfinite(arr).all():
                    _raise_not_finite(name, arr, what)
            raise StructureError(f"x: finite inputs gave a non-finite state after one step of {self.dt} s "
                                 f"(overflow; largest |x| = {np.abs(x).max():.3g})")
        return out

    def _clip(self, c):
        """The damping applied for command ``c`` (N s/m): a float for a number, else an array; NaN and inf
        raise (StructureError naming ``c`` and the first bad index)."""
        lo, hi = self.plant.c_min, self.plant.c_max
        if isinstance(c, float | int) and not isinstance(c, bool):  # the co-simulation case, without numpy
            if not math.isfinite(c):
                _raise_not_finite("c", np.asarray(c, dtype=float), "damping command (N s/m)")
            return min(max(float(c), lo), hi)
        arr = np.asarray(c, dtype=float)
        if not np.isfinite(arr).all():
            _raise_not_finite("c", arr, "damping command (N s/m)")
        return np.clip(arr, lo, hi)

    def _advance(self, x, w, c, f_a, a_g) -> np.ndarray:
        """The arithmetic of :meth:`step` without checks: ``c`` from :meth:`_clip`, the rest float arrays."""
        dc = c - self.c_nominal
        df = -dc * (x @ self.h)
        y = x @ self.Phi.T + w @ self.Gamma_w.T
        y = y + np.multiply.outer(f_a, self.g0) + np.multiply.outer(df, self.g0 - self.g1)
        if a_g.any():
            y = y + np.multiply.outer(a_g, self.Gamma_g)
        s = (y @ self.h) / (1.0 + dc * self.hg1)
        return y - np.multiply.outer(dc * s, self.g1)

    def simulate(self, w, c, *, f_a=0.0, a_g=0.0, x0=None) -> PlantResponse:
        """Step through a whole record.

        Parameters
        ----------
        w : array_like, shape (n_steps, n_floors)
            Floor forces per step, N.
        c : float or array_like, shape (n_steps,)
            Damping command per step, N s/m (clipped).
        f_a : float or array_like, shape (n_steps,)
            Active force per step, N.
        a_g : float or array_like, shape (n_steps,)
            Ground acceleration per step, m/s^2.
        x0 : array_like, shape (n_states,), optional
            Initial state relative to the ground (zero by default).

        Returns
        -------
        PlantResponse

        Raises
        ------
        StructureError
            If a record has the wrong shape or holds NaN or inf (the message names it).
        """
        p = self.plant
        w = p.check_forces(w)
        n = w.shape[0]
        c = p.clip_damping(p.check_series("c", c, n))
        f_a = p.check_series("f_a", f_a, n)
        a_g = p.check_series("a_g", a_g, n)
        x = np.zeros(self.n_states) if x0 is None else np.array(x0, dtype=float)
        if x.shape != (self.n_states,) or not np.all(np.isfinite(x)):
            raise StructureError(f"x0 must be a finite vector of shape ({self.n_states},), got {x.shape}")
        # Everything that does not depend on the state is computed for all steps at once. Each row
        # of Xa is [x_k, alpha_k, beta_k] with alpha_k = -dc_k h'x_k and beta_k = -dc_k h'x_{k+1}, so
        # that x_{k+1} = [Phi, g0 - g1, g1] @ Xa[k] + U[k] is one matrix-vector product; h'x_{k+1}
        # is the Sherman-Morrison scalar s of the step, carried to the next step.
        U = w @ self.Gamma_w.T
        if np.any(f_a):
            U += np.multiply.outer(f_a, self.g0)
        if np.any(a_g):
            U += np.multiply.outer(a_g, self.Gamma_g)
        dc = c - self.c_nominal
        den = 1.0 + dc * self.hg1
        nx = self.n_states
        gd = self.g0 - self.g1
        Pa = np.column_stack([self.Phi, gd, self.g1])
        hPa = np.concatenate([self.h @ self.Phi, [self.h @ gd, 0.0]])
        hU = U @ self.h
        Xa = np.zeros((n + 1, nx + 2))
        Xa[0, :nx] = x
        s = float(self.h @ x)
        for k in range(n):
            row = Xa[k]
            dck = dc[k]
            row[nx] = -dck * s
            s = (hPa @ row + hU[k]) / den[k]
            row[nx + 1] = -dck * s
            nxt = Xa[k + 1, :nx]
            np.dot(Pa, row, out=nxt)
            nxt += U[k]
        X = Xa[:, :nx]  # a row-strided view: BLAS-compatible, no 100 MB copy for long runs
        return PlantResponse(p, np.arange(n + 1) * self.dt, X, w, c, f_a, a_g)


def _raise_not_finite(name: str, arr: np.ndarray, what: str):
    """Raise the StructureError of a non-finite argument of :meth:`DiscretePlant.step` (first bad index)."""
    flat = np.flatnonzero(~np.isfinite(arr))[0]
    where = "" if arr.ndim == 0 else (f" at index {flat}" if arr.ndim == 1 else
                                      f" at index {tuple(int(i) for i in np.unravel_index(flat, arr.shape))}")
    raise StructureError(f"{name} must be a finite {what}, got {float(arr.ravel()[flat])!r}{where}")
