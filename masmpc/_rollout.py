"""Euler-Maruyama rollouts of an SDE model with forward sensitivities, for :class:`masmpc.SMPC` (internal).

The controller's prediction ``X_{n+1} = X_n + h f(X_n, u_n) + sqrt(h) G(X_n, u_n) xi_n`` over ``P`` paths,
with ``G G^T = Gamma`` (Cholesky), carries the tangent-linear sensitivities ``S = dX/dU`` to the decisions::

    S_{n+1} = S_n + h (df/dx S_n + df/du dU_n) + sqrt(h) (d(G xi_n)/dx S_n + d(G xi_n)/du dU_n)

vectorised over paths (Griewank & Walther, *Evaluating Derivatives*, 2008, ch. 3: forward mode).

Two model paths:

* :class:`masmpc.IdentifiedSDE` is evaluated here from its library terms and coefficients in one vectorised
  pass that gives the drift, ``Gamma`` and the derivatives of both (:class:`_TermModel`); a state- or
  control-dependent ``Gamma`` then gets the exact derivative of its Cholesky factor,
  ``dL = L Phi(L^-1 dGamma L^-T)`` with ``Phi`` the lower triangle and half the diagonal (Murray, "Differentiation
  of the Cholesky decomposition", arXiv:1602.07527, 2016, Eq. 8), where the regression's ``Gamma`` is positive
  definite (everywhere else the factor of the projected ``Gamma`` is differentiated numerically).
* Any other model (``drift``, ``drift_jacobian`` or ``drift_and_jacobian``, ``diffusion``) is called as it is;
  its factor's derivative is a forward difference, all ``m + q`` perturbations in ONE call of ``diffusion``.
"""

from __future__ import annotations

import math

import numpy as np

from .sde import IdentifiedSDE

_FD_STEP = 1e-6  # relative finite-difference step of a diffusion factor (models without term structure)
_JITTER = 1e-12  # relative diagonal jitter of the Cholesky factor (keeps a semi-definite Gamma factorable)


class _TermModel:
    """Drift, diffusion entries and their derivatives of an IdentifiedSDE as one generated numpy function.

    Every library term is ``prod_v |z_v|^e_v sgn(z_v)^o_v`` over ``z = [x, u]`` (a control power ``u^c`` is
    ``|u|^c sgn(u)^(c mod 2)``). The selected terms are few, and a generic evaluation costs dozens of numpy
    calls on tiny arrays per Euler-Maruyama step; so the model's drift, its Jacobians and the entries of
    ``Gamma`` with their derivatives are written out once as straight-line numpy source (products of the
    factors each term needs, derivatives by the product rule, the coefficients as literals) and compiled.
    """

    def __init__(self, sde: IdentifiedSDE):
        lib = sde.library
        m, q = sde.n_states, sde.n_controls
        self.m, self.q, self.nz = m, q, m + q
        self.n_pairs = len(sde.pairs)
        self.has_diffusion_terms = bool(np.any(sde.diffusion_coef != 0))
        cols = np.flatnonzero(np.any(sde.drift_coef != 0, axis=0) | np.any(sde.diffusion_coef != 0, axis=0))
        e, o, c = lib._arrays()
        E = np.concatenate([e, c], axis=1)  # (K, nz)
        O = np.concatenate([o, c % 2], axis=1)
        pair_of = np.full((m, m), self.n_pairs)
        for p, (i, j) in enumerate(sde.pairs):
            pair_of[i, j] = pair_of[j, i] = p
        self.pair_of = pair_of
        self._fn = self._compile(cols, E, O, sde.drift_coef, sde.diffusion_coef)
        # which entries of Gamma depend on which variables: the factor's tangent skips the rest
        Cg = sde.diffusion_coef[:, cols]
        dep = np.zeros((self.n_pairs + 1, m + q), dtype=bool)
        dep[:-1] = ((Cg != 0)[:, :, None] & (E[cols] > 0)[None]).any(axis=1)
        self.dvars = np.flatnonzero(dep.any(axis=0))  # the variables Gamma depends on
        self.live = _live_entries(dep[pair_of].any(axis=2))  # the entries of L that vary
        # the other entries of L are constants: factor Gamma once at z = 0 (None if that is not PD)
        g0 = self._fn(np.zeros((1, m)), np.zeros((1, q)), False, True)[2] if self.has_diffusion_terms \
            else np.zeros((1, self.n_pairs + 1))
        L0, _ = _cholesky_forward(lambda i, j: g0[:, pair_of[i, j]], None, 1, m, 0)
        self.L0 = None if L0 is None else L0[0]

    def _compile(self, cols, E, O, Cf, Cg):
        m, nz = self.m, self.nz
        src = ["def _model(X, U, derivatives, diffusion):", "    P = X.shape[0]"]
        src += [f"    z{v} = X[:, {v}]" if v < m else f"    z{v} = U[:, {v - m}]" for v in range(nz)]
        need_abs = set()
        factors: dict[tuple[int, int, int], tuple[str, str | None]] = {}  # (v, e, o) -> (value, derivative)

        def power(base, e):
            return base if e == 1 else f"{base}**{e}"

        for k in cols:
            for v in range(nz):
                ev, ov = int(E[k, v]), int(O[k, v])
                if (ev, ov) == (0, 0) or (v, ev, ov) in factors:
                    continue
                z = f"z{v}"
                if ov == ev % 2:  # a plain power z^e
                    val = power(z, ev)  # e >= 1 here
                    der = "1" if ev == 1 else f"{ev}.0*{power(z, ev - 1)}"
                else:  # |z|^e sgn(z)^o with o != e mod 2
                    need_abs.add(v)
                    val = "*".join(([power(f"a{v}", ev)] if ev else []) + ([f"s{v}"] if ov else []))
                    # d/dz |z|^e sgn^o = e |z|^(e-1) sgn^((o + 1) mod 2) (0 for a bare sign)
                    if ev == 0:
                        der = "0"
                    else:
                        parts = ([f"{ev}.0"] if ev > 1 else []) + ([power(f"a{v}", ev - 1)] if ev > 1 else [])
                        parts += [] if ov else [f"s{v}"]
                        der = "*".join(parts) if parts else "1"
                factors[(v, ev, ov)] = (val, der)
        for v in sorted(need_abs):
            src += [f"    a{v} = np.abs(z{v})", f"    s{v} = np.sign(z{v})"]
        names = {}
        for n_, (key, (val, _)) in enumerate(factors.items()):
            names[key] = f"F{n_}"
            src.append(f"    F{n_} = {val}")
        term_val, term_der = {}, {}
        src_der = []
        for k in cols:
            fs = [(v, names[(v, int(E[k, v]), int(O[k, v]))]) for v in range(nz) if (E[k, v], O[k, v]) != (0, 0)]
            term_val[k] = "*".join(f for _, f in fs) if fs else "1.0"
            src.append(f"    T{k} = {term_val[k]}" if fs else f"    T{k} = 1.0")
            for v, _ in fs:
                der = factors[(v, int(E[k, v]), int(O[k, v]))][1]
                if der == "0":
                    continue
                others = [g for w, g in fs if w != v]
                prod = "*".join(([] if der == "1" else [f"({der})"]) + others)
                term_der[(k, v)] = f"D{k}_{v}"
                src_der.append(f"        D{k}_{v} = {prod if prod else '1.0'}")

        def lincomb(coefs, exprs):
            parts = [f"{float(c)!r}*{x}" for c, x in zip(coefs, exprs, strict=True) if c != 0]
            return " + ".join(parts) if parts else "0.0"

        src.append(f"    f = np.empty((P, {m}))")
        for i in range(m):
            src.append(f"    f[:, {i}] = {lincomb(Cf[i, cols], [f'T{k}' for k in cols])}")
        n_pairs = self.n_pairs
        src.append("    g = None")
        src.append("    if diffusion:")
        src.append(f"        g = np.empty((P, {n_pairs + 1}))")
        src.append(f"        g[:, {n_pairs}] = 0.0")
        for p in range(n_pairs):
            src.append(f"        g[:, {p}] = {lincomb(Cg[p, cols], [f'T{k}' for k in cols])}")
        src.append("    if not derivatives:")
        src.append("        return f, None, g, None")
        src += src_der
        def jacobian_lines(target, C, n_rows):
            """``target[:, i, v] = sum_k C[i, k] dT_k/dz_v`` for the nonzero entries, as source lines."""
            for i in range(n_rows):
                for v in range(nz):
                    ks = [k for k in cols if (k, v) in term_der and C[i, k] != 0]
                    if ks:
                        src.append(f"{target}[:, {i}, {v}] = {lincomb(C[i, ks], [term_der[(k, v)] for k in ks])}")

        src.append(f"    J = np.zeros((P, {m}, {nz}))")
        jacobian_lines("    J", Cf, m)
        src.append("    dg = None")
        src.append("    if diffusion:")
        src.append(f"        dg = np.zeros((P, {n_pairs + 1}, {nz}))")
        jacobian_lines("        dg", Cg, n_pairs)
        src.append("    return f, J, g, dg")
        # the derivative lines are indented for the derivative branch; put them at function level
        text = "\n".join(line if not line.startswith("        D") else line[4:] for line in src)
        namespace = {"np": np}
        exec(compile(text, "<masmpc generated model>", "exec"), namespace)  # noqa: S102 - our generated code
        self.source = text
        return namespace["_model"]

    def evaluate(self, X, U, *, derivatives: bool, diffusion: bool):
        """Drift (P, m), its Jacobian w.r.t. ``z = [x, u]`` (P, m, m + q), Gamma's entries (P, n_pairs + 1) and
        theirs (P, n_pairs + 1, m + q) (the last entry is a zero for pairs the model does not carry).

        Without ``derivatives`` the Jacobians are None, without ``diffusion`` Gamma's entries.
        """
        return self._fn(X, U, derivatives, diffusion and self.has_diffusion_terms)

    def factor(self, g, dg):
        """Cholesky factor (P, m, m) of Gamma from its entries and, if ``dg`` is given, its derivatives along
        the variables ``dvars`` that Gamma depends on, (P, n_dvars, m, m) (None, None where Gamma is not
        positive definite)."""
        po, dv = self.pair_of, self.dvars
        return _cholesky_forward(lambda i, j: g[:, po[i, j]], None if dg is None else
                                 (lambda i, j: dg[:, po[i, j]][:, dv]), g.shape[0], self.m, dv.size,
                                 live=self.live, L0=self.L0)


def cholesky_factor(gam: np.ndarray) -> np.ndarray:
    """L with L L^T = Gamma (Cholesky with a relative jitter, eigen-decomposition fallback), (P, m, m)."""
    m = gam.shape[-1]
    jitter = _JITTER * max(float(np.abs(gam).max()), 1e-300)
    try:
        return np.linalg.cholesky(gam + jitter * np.eye(m))
    except np.linalg.LinAlgError:
        lam, vec = np.linalg.eigh(gam)
        return vec * np.sqrt(np.maximum(lam, 0.0))[..., None, :]


def _cholesky_forward(entry, dentry, P: int, m: int, nz: int, *, live=None, L0=None):
    """Cholesky factors of a stack of small matrices and their forward derivatives, entry by entry.

    The Cholesky-Banachiewicz recursion and its tangent (every entry differentiated by the chain rule; the
    same as ``dL = L Phi(L^-1 dGamma L^-T)``, Murray, arXiv:1602.07527, 2016) run over the entries with the
    paths as the vector axis (for the few states of an SMPC model, in place of batched LAPACK calls on
    (P, m, m) stacks).

    Parameters
    ----------
    entry : callable
        (i, j) -> Gamma_ij of every path, shape (P,), for i >= j.
    dentry : callable, optional
        (i, j) -> its derivatives along nz directions, shape (P, nz).
    P, m, nz : int
    live : ndarray of bool, shape (m, m), optional
        The entries of L that vary (default all); with ``L0`` the others are taken from it, else only their
        tangents are skipped.
    L0 : ndarray, shape (m, m), optional
        The constant entries of L (with ``live``).

    Returns
    -------
    L : ndarray, shape (P, m, m), or None when some matrix is not positive definite (after the jitter)
    dL : ndarray, shape (P, nz, m, m), or None without ``dentry``
    """
    if live is None:
        live = np.ones((m, m), dtype=bool)
    skip = L0 is not None
    diag = [entry(i, i) for i in range(m) if live[i, i] or not skip]
    big = max([float(np.abs(v).max()) for v in diag] + ([float((L0.diagonal() ** 2).max())] if skip else []))
    jitter = _JITTER * max(big, 1e-300)  # relative to the largest entry of a PSD matrix
    L = np.broadcast_to(L0, (P, m, m)).copy() if skip else np.zeros((P, m, m))
    dL = None if dentry is None else np.zeros((P, nz, m, m))
    with np.errstate(invalid="ignore", divide="ignore"):  # an indefinite Gamma is detected at the end
        for i in range(m):
            for j in range(i + 1):
                if skip and not live[i, j]:
                    continue
                s = entry(i, j)
                tangent = dL is not None and live[i, j]
                ds = dentry(i, j) if tangent else None
                if j == 1:
                    s = s - L[:, i, 0] * L[:, j, 0]
                    if tangent:
                        ds = ds - dL[:, :, i, 0] * L[:, j, 0, None] - L[:, i, 0, None] * dL[:, :, j, 0]
                elif j > 1:
                    s = s - np.einsum("pk,pk->p", L[:, i, :j], L[:, j, :j])
                    if tangent:
                        ds = ds - np.einsum("pzk,pk->pz", dL[:, :, i, :j], L[:, j, :j]) \
                            - np.einsum("pk,pzk->pz", L[:, i, :j], dL[:, :, j, :j])
                if i == j:
                    d = np.sqrt(s + jitter)
                    L[:, i, i] = d
                    if tangent:
                        dL[:, :, i, i] = ds / (2.0 * d)[:, None]
                else:
                    d = L[:, j, j]
                    L[:, i, j] = s / d
                    if tangent:
                        dL[:, :, i, j] = (ds - L[:, i, j, None] * dL[:, :, j, j]) / d[:, None]
    if not np.all(np.diagonal(L, axis1=1, axis2=2) > 0.0):  # NaN or 0 where Gamma is not PD
        return None, None
    return L, dL


def _live_entries(dmask: np.ndarray) -> np.ndarray:
    """The entries of a Cholesky factor that depend on the entries ``dmask`` of the matrix (m, m)."""
    m = dmask.shape[0]
    live = np.zeros((m, m), dtype=bool)
    for i in range(m):
        for j in range(i + 1):
            live[i, j] = bool(dmask[i, j] or live[i, :j].any() or live[j, :j].any() or (i != j and live[j, j]))
    return live


class Predictor:
    """The SMPC's view of a model: Euler-Maruyama rollouts with sensitivities, for any model of the protocol.

    Parameters
    ----------
    model : IdentifiedSDE or compatible
    """

    def __init__(self, model):
        self.model = model
        self.m, self.q = int(model.n_states), int(model.n_controls)
        self.terms = _TermModel(model) if isinstance(model, IdentifiedSDE) else None
        self.constant_diffusion = bool(getattr(model, "constant_diffusion", False))
        self._fused = hasattr(model, "drift_and_jacobian")
        self._all_vars = np.arange(self.m + self.q)
        self.noise_factor_const = self.factor(np.zeros((1, self.m)), np.zeros((1, self.q)))[0] \
            if self.constant_diffusion else None

    # ------------------------------------------------------------------ model pieces
    def factor(self, X, U) -> np.ndarray:
        """Cholesky factor of the model's (projected) diffusion, (P, m, m)."""
        gam = np.broadcast_to(np.asarray(self.model.diffusion(X, U), dtype=float), X.shape[:-1] + (self.m, self.m))
        L, _ = _cholesky_forward(lambda i, j: gam[:, i, j], None, gam.shape[0], self.m, 0)
        return cholesky_factor(gam) if L is None else L

    def _drift(self, X, U, derivatives: bool):
        """f (P, m), df/dz (P, m, m + q) (None without derivatives) and, for term models, Gamma's entries."""
        if self.terms is not None:
            return self.terms.evaluate(X, U, derivatives=derivatives, diffusion=not self.constant_diffusion)
        if not derivatives:
            return np.asarray(self.model.drift(X, U)), None, None, None
        if self._fused:
            f, jx, ju = self.model.drift_and_jacobian(X, U)
        else:
            jx, ju = self.model.drift_jacobian(X, U)
            f = self.model.drift(X, U)
        return np.asarray(f), np.concatenate([np.broadcast_to(jx, (X.shape[0], self.m, self.m)),
                                              np.broadcast_to(ju, (X.shape[0], self.m, self.q))], axis=2), None, None

    def _factor_and_derivative(self, X, U, g, dg, derivatives: bool):
        """The factor L (P, m, m) and, if asked, its derivatives along the variables ``dvars`` of z = [x, u],
        (P, n_dvars, m, m), and ``dvars``."""
        if self.terms is not None:
            L, dL = self.terms.factor(g, dg if derivatives else None)
            if L is not None:
                return L, dL, self.terms.dvars
            # the regression's Gamma is indefinite somewhere: the factor of its projection, numerically
        if not derivatives:
            return self.factor(X, U), None, None
        return (*self._factor_fd(X, U), self._all_vars)

    def _factor_fd(self, X, U):
        """Factor and its forward-difference derivative, every perturbation in one call of ``diffusion``."""
        P, m, q = X.shape[0], self.m, self.q
        nz = m + q
        Z = np.concatenate([X, U], axis=1)
        steps = _FD_STEP * np.maximum(1.0, np.abs(Z).max(axis=0))  # (nz,)
        Zs = np.broadcast_to(Z, (nz + 1, P, nz)).copy()
        Zs[1 + np.arange(nz), :, np.arange(nz)] += steps[:, None]
        Zs = Zs.reshape(-1, nz)
        L = self.factor(Zs[:, :m], Zs[:, m:]).reshape(nz + 1, P, m, m)
        dL = (L[1:] - L[0]) / steps[:, None, None, None]  # (nz, P, m, m)
        return L[0], np.swapaxes(dL, 0, 1)

    def drift_jacobian(self, x, u):
        """df/dx, df/du at one state (for the substep choice): (1, m, m), (1, m, q)."""
        J = self._drift(x, u, True)[1]
        return J[:, :, :self.m], J[:, :, self.m:]

    # ------------------------------------------------------------------ the rollout
    def rollout(self, x0, applied, idx, xi, n_sub: int, dt: float, n_dec: int, *, gradients: bool = True):
        """States at the control instants (mp + 1, P, m) and their sensitivities (mp + 1, P, m, n_dec).

        Parameters
        ----------
        x0 : ndarray, shape (P, m)
        applied : ndarray, shape (mp, q)
            Control at every control step.
        idx : ndarray of int, shape (mp,)
            Decision acting at every step (-1: a command in flight, no sensitivity).
        xi : ndarray, shape (mp * n_sub, P, m)
            Increments: for a constant diffusion already the noise terms ``G xi``, else standard normal.
        n_sub : int
            Euler-Maruyama steps per control step.
        dt : float
            Control interval.
        n_dec : int
            Number of decisions (``control_horizon * q``).
        gradients : bool
            Without, ``ss`` is None.
        """
        P, m = x0.shape
        q = self.q
        mp = applied.shape[0]
        h = dt / n_sub
        sq = math.sqrt(h)
        const = self.constant_diffusion
        X = x0.copy()
        xs = np.empty((mp + 1, P, m))
        xs[0] = X
        if gradients:
            S = np.zeros((P, m, n_dec))
            ss = np.empty((mp + 1, P, m, n_dec))
            ss[0] = S
        else:
            ss = None
        n = 0
        for k in range(mp):
            uk = np.broadcast_to(applied[k], (P, q))
            cols = slice(idx[k] * q, (idx[k] + 1) * q) if idx[k] >= 0 else None
            for _ in range(n_sub):
                f, J, g, dg = self._drift(X, uk, gradients)
                if const:
                    noise = xi[n]  # already multiplied by the constant factor
                else:
                    L, dL, dvars = self._factor_and_derivative(X, uk, g, dg, gradients)
                    noise = np.einsum("pij,pj->pi", L, xi[n])
                if gradients:
                    # the step's Jacobian w.r.t. z = [x, u]: h df/dz + sqrt(h) d(L xi)/dz, (P, m, m + q)
                    Jt = h * J
                    if not const:
                        Jt[:, :, dvars] += sq * np.einsum("pzij,pj->piz", dL, xi[n])
                    dS = np.matmul(Jt[:, :, :m], S)
                    if cols is not None:
                        dS[:, :, cols] += Jt[:, :, m:]
                    S += dS
                X = X + h * f + sq * noise
                n += 1
            xs[k + 1] = X
            if gradients:
                ss[k + 1] = S
        return xs, ss
