"""The first-order plant of a structural model with a semi-active TMD, forced at its floors and its base.

State ``x = [q, qdot]`` (generalised coordinates: physical DOFs, or the first r building modes plus
the physical TMD DOF under modal truncation), relative to the ground. With ``e' q`` the stroke (TMD
minus floor) and ``a_g`` the ground acceleration (m/s^2),

    M q'' + C0 q' + K q = B_w w - M r a_g + e (f_a - c(t) e' q'),

i.e. ``x' = (A0 + c(t) N) x + B_w w + b_e f_a + b_g a_g`` with the rank-one ``N = -b_e h'``,
``b_e = [0; M^-1 e]``, ``h = [0; e]`` (``h' x`` is the stroke velocity) and ``b_g = [0; -r]``.
``C0`` is the damping without the semi-active damper.

Base excitation (e.g. Chopra, Dynamics of Structures, 4th ed., chapters 9 and 13): every DOF of a
:class:`structures.StructuralModel` is a translation along the one horizontal axis of the model
(condensed rotations are gone, the TMD moves along the same axis), so a unit ground displacement
moves every DOF rigidly by 1 m: the influence vector is ``1`` in physical coordinates. The elastic
and damping forces act on the motion relative to the ground (the usual convention: the damping is
that of the relative velocities), the inertia on the absolute acceleration, which gives the
effective force ``-M 1 a_g``. In generalised coordinates (``u = T q``) it is ``-T' M 1 a_g
= -M_q r a_g`` with ``r = M_q^-1 T' M 1`` the generalised coordinates of the rigid motion: ``r = 1``
for physical coordinates (exactly, no inverse taken), and under modal truncation (mass-normalised
building modes ``Phi`` plus the TMD DOF) ``r = [Phi' M 1; 1]``, the modal participation factors and
the TMD's own row. Displacements and velocities are relative to the ground; accelerations are
absolute, ``T q'' + 1 a_g``. In physical coordinates ``M^-1 (M 1) = 1`` cancels the ground term of
``q''``, so absolute accelerations have no direct feedthrough of ``a_g``; under modal truncation they
keep ``(1 - T r) a_g``, the rigid motion the kept modes do not represent (the truncated modes follow
the ground quasi-statically).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg as sla

from ._checks import as_finite_vector, clip_damping
from .errors import StructureError
from .stepper import DiscretePlant

if TYPE_CHECKING:  # pragma: no cover
    import control

    from .model import StructuralModel

__all__ = ["Plant", "OUTPUT_UNITS"]

#: Unit of each output family (prefix before ``_<floor>``, or the whole name).
OUTPUT_UNITS = {
    "x": "m", "v": "m/s", "a": "m/s2", "x_tmd": "m", "v_tmd": "m/s", "a_tmd": "m/s2",
    "stroke": "m", "stroke_velocity": "m/s", "damping": "N.s/m", "damper_force": "N",
    "damper_power": "W", "actuator_power": "W",
}


@dataclass(frozen=True, eq=False)
class Plant:
    """Plant matrices in generalised coordinates and the map back to physical DOFs.

    Use :meth:`StructuralModel.plant` to build one. Inputs: ``w`` (one force per floor, N),
    ``f_a`` (active force between TMD and floor, N; positive pushes the TMD in +x and the floor in -x),
    ``a_g`` (ground acceleration, m/s^2; see the module docstring) and the damping command ``c``
    (N s/m, clipped to ``[c_min, c_max]``). Displacement and velocity outputs are relative to the
    ground, acceleration outputs absolute.

    Attributes
    ----------
    M, K, C0 : ndarray, shape (n_q, n_q)
        Generalised mass (kg), stiffness (N/m) and damping without the semi-active damper (N s/m).
    T : ndarray, shape (n_dof, n_q)
        Physical DOFs ``= T q``.
    e : ndarray, shape (n_q,)
        Damper direction: ``e' q`` is the stroke (m); zero when there is no TMD.
    Bw : ndarray, shape (n_q, n_floors)
        Generalised force of the floor forces.
    r : ndarray, shape (n_q,)
        Influence vector of the ground motion in generalised coordinates (``-M r a_g`` is the
        effective force): ones in physical coordinates (-), ``[Phi' M 1; 1]`` under modal truncation
        (participation factors, kg^0.5, and 1 for the TMD DOF).
    c_min, c_max, c_nominal : float
        Damping bounds and nominal damping, N s/m (all zero without a TMD).
    floor_names : tuple of str
        Suffix of each floor's signals (``"1"``.. ``"76"``).
    """

    M: np.ndarray
    K: np.ndarray
    C0: np.ndarray
    T: np.ndarray
    e: np.ndarray
    Bw: np.ndarray
    r: np.ndarray
    c_min: float
    c_max: float
    c_nominal: float
    floor_names: tuple[str, ...]
    floor_index: int | None
    tmd_index: int | None
    modes: int | None

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_model(cls, model: StructuralModel, *, modes: int | None = None) -> Plant:
        """Build the plant of ``model`` (see :meth:`StructuralModel.plant`)."""
        n = model.n_dof
        att = model.tmd
        if att is None:
            floors = np.arange(n)
            e_phys = np.zeros(n)
            C0 = model.C
            c_min = c_max = c_nom = 0.0
        else:
            floors = np.array([i for i in range(n) if i != att.dof_index])
            e_phys = att.direction_vector(n)
            dev = att.device
            C0 = model.C - dev.damping * np.outer(e_phys, e_phys)
            c_min, c_max, c_nom = dev.c_min, dev.c_max, dev.damping
        Lw = np.zeros((n, floors.size))
        Lw[floors, np.arange(floors.size)] = 1.0
        if modes is None:
            T = np.eye(n)
        else:
            if isinstance(modes, bool) or not isinstance(modes, int | np.integer) or not (
                1 <= modes <= floors.size
            ):
                raise StructureError(
                    f"modes must be an integer between 1 and {floors.size}, got {modes!r}"
                )
            bare = model.without_tmd()  # modes of the building alone
            _, phi = sla.eigh(bare.K, bare.M, subset_by_index=[0, int(modes) - 1])
            T = np.zeros((n, int(modes) + (att is not None)))
            T[np.ix_(floors, np.arange(modes))] = phi
            if att is not None:
                T[att.dof_index, -1] = 1.0
        sym = lambda A: 0.5 * (A + A.T)  # noqa: E731
        labels = model.dof_labels
        names = tuple(
            labels[i].removeprefix("floor_") if labels[i].startswith("floor_") else str(k + 1)
            for k, i in enumerate(floors)
        )
        reserved = {"tmd"} if att is not None else set()
        seen: dict[str, int] = {}
        for k, (i, s) in enumerate(zip(floors, names, strict=True)):
            if s in seen or s in reserved:
                other = "the TMD's outputs (x_tmd, ...)" if s in reserved else f"floor {seen[s] + 1}"
                raise StructureError(f"dof_labels: floor {k + 1} ({labels[i]!r}) gets the output name {s!r}, "
                                     f"which {other} already has; give the floors distinct names")
            seen[s] = k
        Mq = sym(T.T @ model.M @ T)
        # influence vector of the ground motion: every DOF is a translation along the excitation
        ones = np.ones(n)
        r = ones if modes is None else np.linalg.solve(Mq, T.T @ (model.M @ ones))
        return cls(
            M=Mq, K=sym(T.T @ model.K @ T), C0=sym(T.T @ C0 @ T), T=T,
            e=T.T @ e_phys, Bw=T.T @ Lw, r=r, c_min=c_min, c_max=c_max, c_nominal=c_nom,
            floor_names=names,
            floor_index=None if att is None else att.floor_index,
            tmd_index=None if att is None else att.dof_index,
            modes=None if modes is None else int(modes),
        )

    # ------------------------------------------------------------------ sizes and names
    @property
    def has_tmd(self) -> bool:
        return self.tmd_index is not None

    @property
    def n_q(self) -> int:
        """Number of generalised coordinates."""
        return self.M.shape[0]

    @property
    def n_states(self) -> int:
        return 2 * self.n_q

    @property
    def n_floors(self) -> int:
        return self.Bw.shape[1]

    @property
    def input_names(self) -> tuple[str, ...]:
        """``F_1..F_n`` (N), ``f_a`` (N), then ``a_g`` (m/s^2): the order of the inputs of :meth:`to_statespace`.

        ``a_g`` comes last: the forces keep fixed positions (columns of ``B`` and ``D`` of
        :meth:`to_statespace`) whether or not a ground acceleration is used, and the one kinematic input
        in m/s^2 stands apart from the forces in N.
        """
        return (*(f"F_{s}" for s in self.floor_names), "f_a", "a_g")

    @property
    def state_names(self) -> tuple[str, ...]:
        return (*(f"q{i + 1}" for i in range(self.n_q)), *(f"qd{i + 1}" for i in range(self.n_q)))

    @cached_property
    def linear_output_names(self) -> tuple[str, ...]:
        """Outputs linear in (x, w, f_a, damper force): per-floor x, v, a; TMD x, v, a; stroke and its rate."""
        fl = self.floor_names
        names = [f"x_{s}" for s in fl] + [f"v_{s}" for s in fl] + [f"a_{s}" for s in fl]
        if self.has_tmd:
            names += ["x_tmd", "v_tmd", "a_tmd", "stroke", "stroke_velocity"]
        return tuple(names)

    @cached_property
    def output_names(self) -> tuple[str, ...]:
        """All outputs: the linear ones, then ``damping``, ``damper_force``, ``damper_power``, ``actuator_power``."""
        extra = ("damping", "damper_force", "damper_power", "actuator_power") if self.has_tmd else ()
        return (*self.linear_output_names, *extra)

    def output_unit(self, name: str) -> str:
        """SI unit of an output name."""
        if name in OUTPUT_UNITS:
            return OUTPUT_UNITS[name]
        prefix = name.split("_", 1)[0]
        if prefix in OUTPUT_UNITS and name in self.output_names:
            return OUTPUT_UNITS[prefix]
        raise StructureError(f"{name!r} is not an output of this plant")

    # ------------------------------------------------------------------ matrices
    @cached_property
    def _Minv(self) -> np.ndarray:
        return np.linalg.inv(self.M)

    @cached_property
    def A0(self) -> np.ndarray:
        """State matrix without the semi-active damper, shape (n_states, n_states), 1/s and 1/s^2."""
        n = self.n_q
        Mi = self._Minv
        return np.block([[np.zeros((n, n)), np.eye(n)], [-Mi @ self.K, -Mi @ self.C0]])

    @cached_property
    def b_e(self) -> np.ndarray:
        """State derivative of a unit force pair on the damper, ``[0; M^-1 e]``, shape (n_states,)."""
        return np.concatenate([np.zeros(self.n_q), self._Minv @ self.e])

    @cached_property
    def h(self) -> np.ndarray:
        """``h' x`` = stroke velocity, ``[0; e]``, shape (n_states,)."""
        return np.concatenate([np.zeros(self.n_q), self.e])

    @cached_property
    def B_w(self) -> np.ndarray:
        """Input matrix of the floor forces, shape (n_states, n_floors)."""
        return np.vstack([np.zeros((self.n_q, self.n_floors)), self._Minv @ self.Bw])

    @cached_property
    def b_g(self) -> np.ndarray:
        """State derivative per unit ground acceleration, ``[0; -r]``, shape (n_states,).

        Zero in the displacement rows, ``-r`` in the velocity rows (m/s^2 of relative acceleration per
        m/s^2 of ground acceleration in physical coordinates).
        """
        return np.concatenate([np.zeros(self.n_q), -self.r])

    @cached_property
    def ground_feedthrough(self) -> np.ndarray:
        """Direct feedthrough of ``a_g`` into the linear outputs, shape (n_linear_outputs,), -.

        ``1 - T r`` on the absolute accelerations (zero in physical coordinates, see the module
        docstring), zero on displacements, velocities and the stroke: ``y_lin`` of
        :meth:`output_matrices` gains ``ground_feedthrough * a_g``.
        """
        fl = [i for i in range(self.T.shape[0]) if i != self.tmd_index]
        rest = 1.0 - self.T @ self.r  # exactly zero when T = I and r = 1
        nf = len(fl)
        parts = [np.zeros(2 * nf), rest[fl]]
        if self.has_tmd:
            parts += [np.zeros(2), rest[[self.tmd_index]], np.zeros(2)]
        out = np.concatenate(parts)
        out.setflags(write=False)
        return out

    def A(self, c: float) -> np.ndarray:
        """State matrix at fixed damping ``c`` (N s/m), ``A0 - c b_e h'``."""
        return self.A0 - float(c) * np.outer(self.b_e, self.h)

    def output_matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Matrices of the linear outputs: ``y_lin = Cl x + Dl w + dl (f_a - c h' x)``.

        Returns
        -------
        Cl : ndarray, shape (n_linear_outputs, n_states)
        Dl : ndarray, shape (n_linear_outputs, n_floors)
        dl : ndarray, shape (n_linear_outputs,)
            Response to the force pair on the damper (active force plus damper force), per N.

        With a ground acceleration the linear outputs gain ``ground_feedthrough * a_g`` (see
        :attr:`ground_feedthrough`).

        The remaining outputs follow from ``c`` (applied damping), ``sv = h' x`` and ``f_a``:
        ``damping = c``, ``damper_force = c sv``, ``damper_power = c sv^2``, ``actuator_power = f_a sv``.
        """
        Cl, Dl, dl = self._lin_out
        return Cl.copy(), Dl.copy(), dl.copy()

    @cached_property
    def _lin_out(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``y_lin = Cl x + Dl w + dl (f_a + f_T)`` with ``f_T = -c h' x``."""
        n = self.n_q
        T = self.T
        Z = np.zeros_like(T)
        Mi = self._Minv
        Ta = T @ np.hstack([-Mi @ self.K, -Mi @ self.C0])
        Dw_a = T @ Mi @ self.Bw
        de_a = T @ Mi @ self.e
        fl = [i for i in range(T.shape[0]) if i != self.tmd_index]
        Cl = [np.hstack([T[fl], Z[fl]]), np.hstack([Z[fl], T[fl]]), Ta[fl]]
        Dl = [np.zeros((len(fl), self.n_floors))] * 2 + [Dw_a[fl]]
        dl = [np.zeros(len(fl))] * 2 + [de_a[fl]]
        if self.has_tmd:
            t = self.tmd_index
            Cl += [np.hstack([T[[t]], Z[[t]]]), np.hstack([Z[[t]], T[[t]]]), Ta[[t]],
                   np.concatenate([self.e, np.zeros(n)])[None, :], self.h[None, :]]
            Dl += [np.zeros((2, self.n_floors)), Dw_a[[t]], np.zeros((2, self.n_floors))]
            dl += [np.zeros(2), de_a[[t]], np.zeros(2)]
        return np.vstack(Cl), np.vstack(Dl), np.concatenate(dl)

    @cached_property
    def _lin_out_stacked(self) -> np.ndarray:
        """``[Cl, Dl, dl]``, shape (n_linear_outputs, n_states + n_floors + 1)."""
        Cl, Dl, dl = self._lin_out
        return np.column_stack([Cl, Dl, dl])

    # ------------------------------------------------------------------ evaluation
    def clip_damping(self, c) -> np.ndarray:
        """The damping actually applied for command ``c`` (N s/m): clipped to ``[c_min, c_max]``.

        Raises
        ------
        StructureError
            If the command holds NaN.
        """
        return clip_damping(c, self.c_min, self.c_max)

    def outputs(self, x, w, c, f_a=0.0, a_g=0.0, *, names=None) -> np.ndarray:
        """Outputs for states and inputs, vectorised over leading axes.

        Parameters
        ----------
        x : array_like, shape (..., n_states)
        w : array_like, shape (..., n_floors)
            Floor forces, N.
        c : array_like, shape (...)
            Damping command, N s/m (clipped here).
        f_a : array_like, shape (...)
            Active force, N.
        a_g : array_like, shape (...)
            Ground acceleration, m/s^2 (accelerations are absolute, displacements relative).
        names : sequence of str, optional
            Outputs to evaluate (all of :attr:`output_names` by default).

        Returns
        -------
        ndarray, shape (..., n_selected)
            In the order of ``names`` (of :attr:`output_names` by default).
        """
        x = np.asarray(x, dtype=float)
        w = np.asarray(w, dtype=float)
        c = self.clip_damping(c)
        f_a = np.asarray(f_a, dtype=float)
        idx = np.arange(len(self.output_names)) if names is None else np.array(
            [self.output_index(n) for n in names], dtype=int)
        n_lin = len(self.linear_output_names)
        lin = idx[idx < n_lin]
        sv = x @ self.h
        pair = f_a - c * sv
        W = self._lin_out_stacked[lin]
        nx, nw = self.n_states, self.n_floors
        y_lin = x @ W[:, :nx].T + w @ W[:, nx:nx + nw].T + pair[..., None] * W[:, -1]
        a_g = np.asarray(a_g, dtype=float)
        if np.any(a_g):
            y_lin = y_lin + a_g[..., None] * self.ground_feedthrough[lin]
        lead = y_lin.shape[:-1]
        extra = {n_lin: c, n_lin + 1: c * sv, n_lin + 2: c * sv * sv, n_lin + 3: f_a * sv}
        out = np.empty((*lead, idx.size))
        out[..., idx < n_lin] = y_lin
        for j in np.flatnonzero(idx >= n_lin):
            out[..., j] = np.broadcast_to(extra[int(idx[j])], lead)
        return out

    def output_index(self, name: str) -> int:
        """Position of an output in :attr:`output_names`."""
        try:
            return self.output_names.index(name)
        except ValueError:
            raise StructureError(
                f"{name!r} is not an output of this plant; outputs are x_<floor>, v_<floor>, a_<floor>"
                + (", x_tmd, v_tmd, a_tmd, stroke, stroke_velocity, damping, damper_force, damper_power,"
                   " actuator_power" if self.has_tmd else "")
            ) from None

    def to_statespace(self, c: float | None = None) -> control.StateSpace:
        """A python-control ``StateSpace`` at fixed damping ``c`` (N s/m, default the nominal).

        Inputs :attr:`input_names` (``F_<floor>``, ``f_a``, ``a_g``); outputs the linear outputs
        plus ``damper_force`` (the power outputs are quadratic and left out).
        """
        import control

        c = float(self.c_nominal if c is None else self.clip_damping(c))
        Cl, Dl, dl = self._lin_out
        hh = np.outer(dl, self.h)
        A = self.A(c)
        B = np.column_stack([self.B_w, self.b_e, self.b_g])
        C = Cl - c * hh
        D = np.column_stack([Dl, dl, self.ground_feedthrough])
        names = list(self.linear_output_names)
        if self.has_tmd:
            C = np.vstack([C, c * self.h])
            D = np.vstack([D, np.zeros(D.shape[1])])
            names.append("damper_force")
        return control.ss(
            A, B, C, D, inputs=list(self.input_names), outputs=names, states=list(self.state_names),
            name="plant",
        )

    def discretize(self, dt: float, *, c_nominal: float | None = None) -> DiscretePlant:
        """The co-simulation stepper at step ``dt`` (s); see :class:`structures.DiscretePlant`."""
        return DiscretePlant.from_plant(self, dt, c_nominal=c_nominal)

    def check_forces(self, w, *, n_steps: int | None = None) -> np.ndarray:
        """Validate a force record of shape (n_steps, n_floors), N."""
        arr = np.asarray(w, dtype=float)
        if arr.ndim != 2 or arr.shape[1] != self.n_floors or (n_steps is not None and arr.shape[0] != n_steps):
            exp = f"({n_steps if n_steps is not None else 'n_steps'}, {self.n_floors})"
            raise StructureError(f"w must have shape {exp}, got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise StructureError("w must be finite, it contains NaN or inf")
        return arr

    def check_series(self, name: str, value, n_steps: int) -> np.ndarray:
        """Broadcast a scalar or a (n_steps,) series and check it is finite (StructureError naming ``name``)."""
        if np.ndim(value) == 0:
            return np.full(n_steps, as_finite_vector(name, value)[0])
        return as_finite_vector(name, value, length=n_steps)
