"""Candidate-function library for sparse regression of drift and diffusion (paper, section 2.1).

A library is a list of :class:`Term` objects. Every term is a product of one factor per state and one per
control input::

    term(x, u) = prod_i |x_i|^e_i * sgn(x_i)^o_i  *  prod_k u_k^c_k

which covers all term families of the paper: the constant, monomials ``x1^2*x2``, ``sgn(x1)``, ``|x1|``,
``x1*|x2|`` and products with control inputs ``u1``, ``x1*u1``. Because every family has this form, one
evaluation routine and one analytic Jacobian serve them all.

Axis convention: states have shape ``(..., m)`` and controls ``(..., q)``; a library evaluation returns
``(..., K)`` and the Jacobians ``(..., K, m)`` and ``(..., K, q)``.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field, replace

import numpy as np

from ._products import BLOCK, MIN_ROWS, ProductPlan, power_table
from .errors import IdentificationError

__all__ = ["CONTROL_FAMILIES", "FAMILIES", "PAPER_FAMILIES", "Library", "Term"]

#: Families of state terms, in the order their columns appear.
STATE_FAMILIES = ("constant", "polynomial", "sign", "abs", "state_abs")
#: Families of control terms (need ``n_controls > 0``).
CONTROL_FAMILIES = ("control", "state_control")
FAMILIES = STATE_FAMILIES + CONTROL_FAMILIES
#: The five families of the paper (section 3): 1, monomials up to ``degree``, sgn(x), |x|, x (x) |x|.
PAPER_FAMILIES = STATE_FAMILIES


@dataclass(frozen=True)
class Term:
    """One candidate function ``prod_i |x_i|^abs_pow[i] sgn(x_i)^sgn_pow[i] * prod_k u_k^u_pow[k]``.

    Parameters
    ----------
    name : str
        Readable name, e.g. ``"x1^2*x2"``, ``"x1*|x2|"``, ``"sgn(x1)"``, ``"x2*u1"``, ``"1"``.
    abs_pow : tuple of int, length m
        Power of ``|x_i|``.
    sgn_pow : tuple of int, length m
        0 or 1: whether ``sgn(x_i)`` multiplies the term (``x_i^p = |x_i|^p sgn(x_i)^(p mod 2)``).
    u_pow : tuple of int, length q
        Power of each control input.
    """

    name: str
    abs_pow: tuple[int, ...]
    sgn_pow: tuple[int, ...]
    u_pow: tuple[int, ...]

    @property
    def degree(self) -> int:
        """Total degree: powers of |x| and u, plus 1 for each bare sgn(x_i) factor (0 for the constant)."""
        return int(sum(self.abs_pow) + sum(self.u_pow)
                   + sum(1 for e, o in zip(self.abs_pow, self.sgn_pow, strict=True) if o and not e))

    @property
    def kinked(self) -> bool:
        """Whether the term has a |x_i| or sgn(x_i) factor that is not a plain power (a kink at x_i = 0)."""
        return any((e + o) % 2 for e, o in zip(self.abs_pow, self.sgn_pow, strict=True))

    def to_dict(self) -> dict:
        return {"name": self.name, "abs_pow": list(self.abs_pow), "sgn_pow": list(self.sgn_pow),
                "u_pow": list(self.u_pow)}

    @classmethod
    def from_dict(cls, d: dict) -> Term:
        return cls(str(d["name"]), tuple(int(v) for v in d["abs_pow"]), tuple(int(v) for v in d["sgn_pow"]),
                   tuple(int(v) for v in d["u_pow"]))


def _state_term(m: int, q: int, pow_=None, abs_=None, sgn_=None, u=None) -> Term:
    """Build a term from per-state monomial, |x| and sgn powers; name it."""
    pow_ = [0] * m if pow_ is None else list(pow_)
    abs_ = [0] * m if abs_ is None else list(abs_)
    sgn_ = [0] * m if sgn_ is None else list(sgn_)
    u = [0] * q if u is None else list(u)
    parts = []
    for i in range(m):
        if pow_[i]:
            parts.append(f"x{i + 1}" if pow_[i] == 1 else f"x{i + 1}^{pow_[i]}")
    for i in range(m):
        if abs_[i]:
            parts.append(f"|x{i + 1}|" if abs_[i] == 1 else f"|x{i + 1}|^{abs_[i]}")
    for i in range(m):
        if sgn_[i]:
            parts.append(f"sgn(x{i + 1})")
    for k in range(q):
        if u[k]:
            parts.append(f"u{k + 1}" if u[k] == 1 else f"u{k + 1}^{u[k]}")
    name = "*".join(parts) if parts else "1"
    e = tuple(int(pow_[i] + abs_[i]) for i in range(m))
    o = tuple(int((pow_[i] + sgn_[i]) % 2) for i in range(m))
    return Term(name, e, o, tuple(int(v) for v in u))


def _monomials(m: int, degree: int, min_degree: int = 1):
    """Exponent tuples of all monomials in m variables with min_degree <= total degree <= degree."""
    for deg in range(min_degree, degree + 1):
        for combo in itertools.combinations_with_replacement(range(m), deg):
            p = [0] * m
            for i in combo:
                p[i] += 1
            yield p


def _generate_terms(families, m: int, q: int, degree: int, control_degree: int) -> tuple[Term, ...]:
    terms: list[Term] = []
    for fam in families:
        if fam == "constant":
            terms.append(_state_term(m, q))
        elif fam == "polynomial":
            terms.extend(_state_term(m, q, pow_=p) for p in _monomials(m, degree))
        elif fam == "sign":
            terms.extend(_state_term(m, q, sgn_=np.eye(m, dtype=int)[i]) for i in range(m))
        elif fam == "abs":
            terms.extend(_state_term(m, q, abs_=np.eye(m, dtype=int)[i]) for i in range(m))
        elif fam == "state_abs":
            for i in range(m):
                for j in range(m):
                    terms.append(_state_term(m, q, pow_=np.eye(m, dtype=int)[i], abs_=np.eye(m, dtype=int)[j]))
        elif fam == "control":
            terms.extend(_state_term(m, q, u=np.eye(q, dtype=int)[k]) for k in range(q))
        elif fam == "state_control":
            for k in range(q):
                terms.extend(_state_term(m, q, pow_=p, u=np.eye(q, dtype=int)[k])
                             for p in _monomials(m, control_degree))
    # The same function can arise from two families (e.g. x1*|x1| twice is impossible, but keep it safe).
    seen: dict[tuple, Term] = {}
    for t in terms:
        seen.setdefault((t.abs_pow, t.sgn_pow, t.u_pow), t)
    return tuple(seen.values())


@dataclass(frozen=True)
class Library:
    """Candidate-function library: names, evaluation and analytic Jacobians.

    A library can be created unbound (``n_states=None``) as a specification and bound to the data's
    dimensions later with :meth:`bind`; ``identify_sde`` does this, and adds the control families when
    control inputs are given.

    Parameters
    ----------
    families : tuple of str
        Term families, any of ``"constant"``, ``"polynomial"`` (all monomials of degree 1..``degree``),
        ``"sign"`` (sgn(x_i)), ``"abs"`` (|x_i|), ``"state_abs"`` (x_i |x_j| for all i, j),
        ``"control"`` (u_k) and ``"state_control"`` (monomials of degree 1..``control_degree`` times u_k).
        The default is the paper's five state families.
    degree : int
        Highest total degree of the polynomial family (6 in the paper).
    control_degree : int
        Highest degree of the state monomial multiplying a control input.
    normalize : bool
        Whether the identifier scales every column to unit root-mean-square before sampling (the
        reported coefficients are always in the original, unscaled units).
    n_states, n_controls : int
        Dimensions m and q; ``n_states=None`` leaves the library unbound.
    terms : tuple of Term
        Explicit terms; generated from the families when the library is bound and ``terms`` is empty.

    Examples
    --------
    >>> lib = Library.polynomial(degree=2, n_states=2)
    >>> lib.names
    ('1', 'x1', 'x2', 'x1^2', 'x1*x2', 'x2^2')
    """

    families: tuple[str, ...] = PAPER_FAMILIES
    degree: int = 6
    control_degree: int = 1
    normalize: bool = True
    n_states: int | None = None
    n_controls: int = 0
    terms: tuple[Term, ...] = field(default=())

    def __post_init__(self):
        fams = tuple(self.families)
        unknown = [f for f in fams if f not in FAMILIES and f != "custom"]
        if unknown:
            raise IdentificationError(
                f"families: unknown term family {unknown[0]!r}; expected any of {', '.join(FAMILIES)}")
        object.__setattr__(self, "families", fams)
        if not isinstance(self.degree, int | np.integer) or self.degree < 0:
            raise IdentificationError(f"degree: expected an integer >= 0, got {self.degree!r}")
        if not isinstance(self.control_degree, int | np.integer) or self.control_degree < 0:
            raise IdentificationError(f"control_degree: expected an integer >= 0, got {self.control_degree!r}")
        if self.n_states is not None and (not isinstance(self.n_states, int | np.integer) or self.n_states < 1):
            raise IdentificationError(f"n_states: expected an integer >= 1, got {self.n_states!r}")
        if not isinstance(self.n_controls, int | np.integer) or self.n_controls < 0:
            raise IdentificationError(f"n_controls: expected an integer >= 0, got {self.n_controls!r}")
        if self.n_controls == 0 and any(f in CONTROL_FAMILIES for f in fams) and self.n_states is not None:
            raise IdentificationError(
                f"families: control families {[f for f in fams if f in CONTROL_FAMILIES]} need n_controls >= 1, "
                "got n_controls=0")
        if self.n_states is not None and not self.terms:
            terms = _generate_terms(fams, int(self.n_states), int(self.n_controls), int(self.degree),
                                    int(self.control_degree))
            if not terms:
                raise IdentificationError("families: expected at least one term family, got none")
            object.__setattr__(self, "terms", terms)
        if self.terms:
            m, q = int(self.n_states), int(self.n_controls)
            for t in self.terms:
                if len(t.abs_pow) != m or len(t.sgn_pow) != m or len(t.u_pow) != q:
                    raise IdentificationError(
                        f"terms: term {t.name!r} has {len(t.abs_pow)} state and {len(t.u_pow)} control "
                        f"powers, expected {m} and {q}")

    # ------------------------------------------------------------------ constructors
    @classmethod
    def polynomial(cls, degree: int = 6, *, sign_terms: bool = False, abs_terms: bool = False,
                   state_abs_terms: bool = False, constant: bool = True, normalize: bool = True,
                   n_states: int | None = None, n_controls: int = 0, control_degree: int = 1) -> Library:
        """Constant and monomials up to ``degree``, optionally with sgn(x_i), |x_i| and x_i |x_j|."""
        fams = (("constant",) if constant else ()) + ("polynomial",)
        fams += (("sign",) if sign_terms else ()) + (("abs",) if abs_terms else ())
        fams += ("state_abs",) if state_abs_terms else ()
        if n_controls:
            fams += CONTROL_FAMILIES
        return cls(families=fams, degree=degree, control_degree=control_degree, normalize=normalize,
                   n_states=n_states, n_controls=n_controls)

    @classmethod
    def paper(cls, degree: int = 6, *, n_states: int | None = None, n_controls: int = 0,
              normalize: bool = True) -> Library:
        """The paper's library: 1, monomials up to degree 6, sgn(x), |x|, x (x) |x| (+ controls if q > 0)."""
        fams = PAPER_FAMILIES + (CONTROL_FAMILIES if n_controls else ())
        return cls(families=fams, degree=degree, normalize=normalize, n_states=n_states, n_controls=n_controls)

    def bind(self, n_states: int, n_controls: int = 0) -> Library:
        """Return the library for m = ``n_states`` and q = ``n_controls``, adding control families if q > 0.

        A bound library with other dimensions raises :class:`IdentificationError`.
        """
        if self.n_states is not None:
            if self.n_states != n_states or self.n_controls != n_controls:
                raise IdentificationError(
                    f"library: built for {self.n_states} states and {self.n_controls} controls, "
                    f"data has {n_states} states and {n_controls} controls")
            return self
        fams = self.families
        if n_controls and not any(f in CONTROL_FAMILIES for f in fams):
            fams = fams + CONTROL_FAMILIES
        if not n_controls:
            fams = tuple(f for f in fams if f not in CONTROL_FAMILIES)
        return replace(self, families=fams, n_states=int(n_states), n_controls=int(n_controls), terms=())

    def select(self, indices) -> Library:
        """Bound library holding only the terms at ``indices`` (in that order)."""
        self._require_bound()
        idx = np.asarray(indices, dtype=int).reshape(-1)
        return replace(self, families=("custom",), terms=tuple(self.terms[i] for i in idx))

    # ------------------------------------------------------------------ properties
    @property
    def bound(self) -> bool:
        return self.n_states is not None

    @property
    def names(self) -> tuple[str, ...]:
        self._require_bound()
        return tuple(t.name for t in self.terms)

    @property
    def degrees(self) -> np.ndarray:
        """Total degree of every term, shape (K,)."""
        self._require_bound()
        return np.array([t.degree for t in self.terms], dtype=int)

    @property
    def constant_index(self) -> int | None:
        """Index of the constant term (no power of any |x_i|, sgn(x_i) or u_k; found by its powers, not its
        name), None when the library has none."""
        self._require_bound()
        for k, t in enumerate(self.terms):
            if not (any(t.abs_pow) or any(t.sgn_pow) or any(t.u_pow)):
                return k
        return None

    def constant_only(self, coef) -> bool:
        """Whether the coefficients ``coef`` (K,) of one regression are nonzero at most at the constant term
        (a constant entry of a diffusion; also True when all are zero and the library has a constant)."""
        const = self.constant_index
        nonzero = np.flatnonzero(np.asarray(coef) != 0)
        return const is not None and all(int(k) == const for k in nonzero)

    @property
    def kinked(self) -> np.ndarray:
        """Whether each term has a kink (an |x_i| or sgn(x_i) factor that is not a plain power), shape (K,)."""
        self._require_bound()
        return np.array([t.kinked for t in self.terms], dtype=bool)

    @property
    def n_terms(self) -> int:
        self._require_bound()
        return len(self.terms)

    def __len__(self) -> int:
        return self.n_terms

    def _require_bound(self):
        if self.n_states is None:
            raise IdentificationError("library: not bound to a state dimension; call library.bind(n_states, "
                                      "n_controls) first")

    def _arrays(self):
        """Exponent arrays (abs powers, sgn powers, control powers) of the terms, computed once."""
        cached = self.__dict__.get("_arrays_cache")
        if cached is not None:
            return cached
        e = np.array([t.abs_pow for t in self.terms], dtype=int).reshape(len(self.terms), self.n_states)
        o = np.array([t.sgn_pow for t in self.terms], dtype=int).reshape(len(self.terms), self.n_states)
        c = np.array([t.u_pow for t in self.terms], dtype=int).reshape(len(self.terms), self.n_controls)
        for a in (e, o, c):
            a.flags.writeable = False
        object.__setattr__(self, "_arrays_cache", (e, o, c))  # frozen dataclass: a derived, immutable cache
        return e, o, c

    # ------------------------------------------------------------------ evaluation
    def _check_inputs(self, x, u):
        self._require_bound()
        x = np.asarray(x, dtype=float)
        if x.ndim < 1 or x.shape[-1] != self.n_states:
            raise IdentificationError(f"x: expected shape (..., {self.n_states}), got {x.shape}")
        if self.n_controls:
            if u is None:
                raise IdentificationError(f"u: library has {self.n_controls} control inputs; expected u of "
                                          f"shape (..., {self.n_controls}), got None")
            u = np.asarray(u, dtype=float)
            if u.ndim < 1 or u.shape[-1] != self.n_controls:
                raise IdentificationError(f"u: expected shape (..., {self.n_controls}), got {u.shape}")
            try:
                lead = np.broadcast_shapes(x.shape[:-1], u.shape[:-1])
            except ValueError:
                raise IdentificationError(f"u: leading shape {u.shape[:-1]} does not match x's "
                                          f"{x.shape[:-1]}") from None
            x = np.broadcast_to(x, lead + (self.n_states,))
            u = np.broadcast_to(u, lead + (self.n_controls,))
        else:
            u = None
        return x, u

    def _factors(self, xf, uf, e, o, c):
        """Per-variable factors, each of shape (n, K): state factors first, then control factors."""
        facs = []
        for i in range(self.n_states):
            xi = xf[:, i]
            tab = power_table(np.abs(xi), int(e[:, i].max(initial=0)))
            f = tab[:, e[:, i]]
            odd = o[:, i] == 1
            if odd.any():
                f[:, odd] *= np.sign(xi)[:, None]
            facs.append(f)
        for k in range(self.n_controls):
            if c[:, k].max(initial=0) == 0:
                continue
            tab = power_table(uf[:, k], int(c[:, k].max()))
            facs.append(tab[:, c[:, k]])
        return facs

    def _plan(self, hermite: tuple[bool, ...]) -> ProductPlan:
        """The product tree of the terms (computed once per ``hermite`` mask; see :class:`masmpc._products.ProductPlan`)."""
        cache = self.__dict__.setdefault("_plan_cache", {})  # frozen dataclass: derived, immutable caches
        plan = cache.get(hermite)
        if plan is None:
            plan = cache[hermite] = ProductPlan.of(*self._arrays(), hermite=hermite)
        return plan

    def _product_rows(self, xf, uf, s2=None) -> np.ndarray:
        """All terms at ``n`` points by the product tree, in blocks of rows that stay in cache, shape (n, K).

        ``s2`` (m,) noise variances: states with ``s2 != 0`` and a power of 2 or more get the scaled Hermite
        polynomials of :meth:`evaluate_unbiased` in place of their powers.
        """
        e = self._arrays()[0]
        m = self.n_states
        hermite = tuple(bool(s2 is not None and s2[i] != 0 and e[:, i].max(initial=0) >= 2) for i in range(m))
        plan = self._plan(hermite)
        n, K = xf.shape[0], len(self.terms)
        out = np.empty((n, K))
        # slot rows, and a last row of ones for the constant term (term_slot -1)
        buf = np.empty((plan.n_slots + 1, min(n, BLOCK)))
        buf[-1] = 1.0
        take = np.asarray(plan.term_slot)
        for r0 in range(0, n, BLOCK):
            r1 = min(r0 + BLOCK, n)
            rows = buf[:, :r1 - r0]
            atoms = [plan.atom_table(v, xf[r0:r1, v], None if s2 is None else float(s2[v]))
                     for v in range(m)]
            atoms += [plan.atom_table(m + k, uf[r0:r1, k], None) for k in range(self.n_controls)]
            for dst, src, var, atom in plan.steps:
                if src < 0:
                    rows[dst] = atoms[var][atom]
                else:
                    np.multiply(rows[src], atoms[var][atom], out=rows[dst])
            out[r0:r1] = rows[take].T
        return out

    def evaluate(self, x, u=None) -> np.ndarray:
        """Evaluate every term.

        Parameters
        ----------
        x : array_like, shape (..., m)
        u : array_like, shape (..., q), optional
            Required when the library has control terms; broadcast against ``x``'s leading axes.

        Returns
        -------
        ndarray, shape (..., K)
        """
        x, u = self._check_inputs(x, u)
        lead = x.shape[:-1]
        xf = x.reshape(-1, self.n_states)
        uf = None if u is None else u.reshape(-1, self.n_controls)
        if xf.shape[0] >= MIN_ROWS:
            return self._product_rows(xf, uf).reshape(lead + (len(self.terms),))
        e, o, c = self._arrays()
        out = np.ones((xf.shape[0], len(self.terms)))
        for f in self._factors(xf, uf, e, o, c):
            out *= f
        return out.reshape(lead + (len(self.terms),))

    __call__ = evaluate

    def evaluate_unbiased(self, x, u=None, noise_var=None) -> np.ndarray:
        """Evaluate every term at noisy states, correcting the bias of their polynomial part.

        For ``y = x + e`` with ``e ~ N(0, diag(noise_var))`` independent of x, the scaled Hermite polynomial
        ``H_p(y; s2)`` (``H_0 = 1``, ``H_1 = y``, ``H_{p+1} = y H_p - p s2 H_{p-1}``) satisfies
        ``E[H_p(y; s2) | x] = x^p`` (the corrected score of Stefanski, Biometrika 76 (1989) 583; Nakamura,
        Biometrika 77 (1990) 127; Fuller, Measurement Error Models, 1987). A term
        ``|x|^e sgn(x)^o = x^e sgn(x)^((e + o) mod 2)`` is evaluated as ``H_e(y; s2) sgn(y)^((e + o) mod 2)``:
        unbiased for monomials (times exact controls), and for terms with a |x| or sgn(x) kink (which have
        no unbiased estimator) unbiased where ``sgn(y_i) = sgn(x_i)``, i.e. up to a bias confined to
        ``|x_i| <~ 3 s_i``.

        Parameters
        ----------
        x : array_like, shape (..., m)
            Noisy states.
        u : array_like, shape (..., q), optional
            Controls (exact).
        noise_var : array_like, shape (m,)
            Noise variance per state (zeros give :meth:`evaluate`).

        Returns
        -------
        ndarray, shape (..., K)
        """
        x, u = self._check_inputs(x, u)
        m = self.n_states
        s2 = np.asarray(noise_var, dtype=float).reshape(-1)
        if s2.shape != (m,) or not np.all(np.isfinite(s2)):
            raise IdentificationError(f"noise_var: expected {m} finite values, got {noise_var!r}")
        lead = x.shape[:-1]
        xf = x.reshape(-1, m)
        uf = None if u is None else u.reshape(-1, self.n_controls)
        if xf.shape[0] >= MIN_ROWS:
            return self._product_rows(xf, uf, s2).reshape(lead + (len(self.terms),))
        e, o, c = self._arrays()
        facs = self._factors(xf, uf, e, o, c)
        for i in range(m):
            pmax = int(e[:, i].max(initial=0))
            if s2[i] == 0 or pmax < 2:
                continue
            y = xf[:, i]
            tab = np.empty((y.shape[0], pmax + 1))
            tab[:, 0] = 1.0
            tab[:, 1] = y
            for p in range(1, pmax):
                tab[:, p + 1] = y * tab[:, p] - p * s2[i] * tab[:, p - 1]
            f = tab[:, e[:, i]]
            odd = (e[:, i] + o[:, i]) % 2 == 1
            if odd.any():
                f[:, odd] *= np.sign(y)[:, None]
            facs[i] = f
        out = np.ones((xf.shape[0], len(self.terms)))
        for f in facs:
            out *= f
        return out.reshape(lead + (len(self.terms),))

    def products(self) -> tuple[Library, np.ndarray]:
        """The distinct pairwise products of the terms, and for every pair (j, k) the index of theirs.

        Returns
        -------
        Library
            The product terms (a product of two polynomial terms is a polynomial term, so
            :meth:`evaluate_unbiased` of it estimates ``phi_j phi_k`` without bias).
        ndarray of int, shape (K, K)
        """
        self._require_bound()
        e, o, c = self._arrays()
        K = len(self.terms)
        index = np.empty((K, K), dtype=int)
        seen: dict[tuple, int] = {}
        terms: list[Term] = []
        for j in range(K):
            for k in range(j, K):
                key = (tuple(e[j] + e[k]), tuple((o[j] + o[k]) % 2), tuple(c[j] + c[k]))
                if key not in seen:
                    seen[key] = len(terms)
                    terms.append(Term(f"{self.terms[j].name}*{self.terms[k].name}", *key))
                index[j, k] = index[k, j] = seen[key]
        return replace(self, families=("custom",), terms=tuple(terms)), index

    def jacobian(self, x, u=None) -> tuple[np.ndarray, np.ndarray]:
        """Analytic Jacobians of every term with respect to the states and the controls.

        ``d|x|/dx = sgn(x)`` and ``d sgn(x)/dx = 0`` (almost everywhere; 0 is used at x = 0).

        Returns
        -------
        jac_x : ndarray, shape (..., K, m)
        jac_u : ndarray, shape (..., K, q)
        """
        return self.evaluate_with_jacobian(x, u)[1:]

    def evaluate_with_jacobian(self, x, u=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Values and Jacobians of every term from one pass over the factors (the MPC's rollouts need both).

        Returns
        -------
        phi : ndarray, shape (..., K)
        jac_x : ndarray, shape (..., K, m)
        jac_u : ndarray, shape (..., K, q)
        """
        x, u = self._check_inputs(x, u)
        lead = x.shape[:-1]
        xf = x.reshape(-1, self.n_states)
        uf = None if u is None else u.reshape(-1, self.n_controls)
        n, m, q, K = xf.shape[0], self.n_states, self.n_controls, len(self.terms)
        e, o, c = self._arrays()
        # factor and derivative of each variable
        fac, dfac = [], []
        for i in range(m):
            xi = xf[:, i]
            a = np.abs(xi)
            s = np.sign(xi)
            tab = power_table(a, int(e[:, i].max(initial=0)))
            f = tab[:, e[:, i]]
            f[:, o[:, i] == 1] *= s[:, None]
            # d/dx |x|^e sgn^o = e |x|^(e-1) sgn^((o+1) mod 2)
            em1 = np.maximum(e[:, i] - 1, 0)
            d = tab[:, em1] * e[:, i]
            d[:, o[:, i] == 0] *= s[:, None]
            fac.append(f)
            dfac.append(d)
        for k in range(q):
            uk = uf[:, k]
            tab = power_table(uk, int(c[:, k].max(initial=0)))
            fac.append(tab[:, c[:, k]])
            cm1 = np.maximum(c[:, k] - 1, 0)
            dfac.append(tab[:, cm1] * c[:, k])
        jx = np.empty((n, K, m))
        ju = np.empty((n, K, q))
        nv = m + q
        phi = np.ones((n, K))
        for f in fac:
            phi *= f
        for v in range(nv):
            prod = dfac[v].copy()
            for w in range(nv):
                if w != v:
                    prod *= fac[w]
            if v < m:
                jx[:, :, v] = prod
            else:
                ju[:, :, v - m] = prod
        return phi.reshape(lead + (K,)), jx.reshape(lead + (K, m)), ju.reshape(lead + (K, q))

    # ------------------------------------------------------------------ serialisation
    def to_dict(self) -> dict:
        self._require_bound()
        return {"families": list(self.families), "degree": int(self.degree),
                "control_degree": int(self.control_degree), "normalize": bool(self.normalize),
                "n_states": int(self.n_states), "n_controls": int(self.n_controls),
                "terms": [t.to_dict() for t in self.terms]}

    @classmethod
    def from_dict(cls, d: dict) -> Library:
        return cls(families=tuple(d["families"]), degree=int(d["degree"]),
                   control_degree=int(d["control_degree"]), normalize=bool(d["normalize"]),
                   n_states=int(d["n_states"]), n_controls=int(d["n_controls"]),
                   terms=tuple(Term.from_dict(t) for t in d["terms"]))
