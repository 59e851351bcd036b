"""Tests of masmpc.Library: names, families, evaluation, analytic Jacobians, errors."""

import numpy as np
import pytest

from masmpc import IdentificationError, Library


def test_paper_library_size_and_names():
    lib = Library.paper(n_states=3)
    # 84 monomials of degree <= 6 in 3 variables (incl. the constant), 3 sgn, 3 |x|, 9 x_i |x_j|
    assert lib.n_terms == 84 + 3 + 3 + 9
    assert lib.names[:4] == ("1", "x1", "x2", "x3")
    assert "x1*x2^2*x3^3" in lib.names and "x2*|x3|" in lib.names and "sgn(x1)" in lib.names


def test_controls_join_when_bound():
    lib = Library.polynomial(degree=2).bind(2, 1)
    assert lib.names[-3:] == ("u1", "x1*u1", "x2*u1")
    assert Library.polynomial(degree=2).bind(2, 0).n_controls == 0


def test_evaluate_matches_formulas():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(4, 5, 2))
    u = rng.normal(size=(4, 5, 1))
    lib = Library.paper(degree=3, n_states=2, n_controls=1)
    V = lib(x, u)
    assert V.shape == (4, 5, lib.n_terms)
    col = dict(zip(lib.names, np.moveaxis(V, -1, 0), strict=True))
    x1, x2, u1 = x[..., 0], x[..., 1], u[..., 0]
    # exact formulas, equal to rounding
    np.testing.assert_allclose(col["x1^2*x2"], x1 ** 2 * x2, rtol=1e-13)
    np.testing.assert_allclose(col["x2*|x1|"], x2 * np.abs(x1), rtol=1e-13)
    np.testing.assert_allclose(col["sgn(x2)"], np.sign(x2), rtol=0)
    np.testing.assert_allclose(col["x2*u1"], x2 * u1, rtol=1e-13)
    np.testing.assert_allclose(col["1"], 1.0, rtol=0)


def test_jacobian_matches_finite_differences():
    rng = np.random.default_rng(1)
    x = rng.normal(size=(6, 3)) + 0.5
    u = rng.normal(size=(6, 2))
    lib = Library.paper(degree=4, n_states=3, n_controls=2)
    jx, ju = lib.jacobian(x, u)
    assert jx.shape == (6, lib.n_terms, 3) and ju.shape == (6, lib.n_terms, 2)
    h = 1e-6
    for i in range(3):
        e = np.eye(3)[i] * h
        num = (lib(x + e, u) - lib(x - e, u)) / (2 * h)
        # central differences: error O(h^2 * third derivative) plus rounding ~1e-10 / h
        np.testing.assert_allclose(jx[..., i], num, rtol=1e-6, atol=1e-6)
    for k in range(2):
        e = np.eye(2)[k] * h
        num = (lib(x, u + e) - lib(x, u - e)) / (2 * h)
        np.testing.assert_allclose(ju[..., k], num, rtol=1e-6, atol=1e-6)


def test_degrees_and_dict_roundtrip():
    lib = Library.paper(degree=3, n_states=2, n_controls=1)
    deg = dict(zip(lib.names, lib.degrees, strict=True))
    assert (deg["1"], deg["x1"], deg["x1*x2^2"], deg["sgn(x1)"], deg["x1*|x2|"], deg["x1*u1"]) == (0, 1, 3, 1, 2, 2)
    back = Library.from_dict(lib.to_dict())
    assert back.names == lib.names
    x = np.ones((2, 2)) * 1.5
    np.testing.assert_array_equal(back(x, np.ones((2, 1))), lib(x, np.ones((2, 1))))


@pytest.mark.parametrize(
    ("kwargs", "call", "match"),
    [
        ({"families": ("constant", "fourier")}, None, "unknown term family 'fourier'"),
        ({"degree": -1}, None, "degree: expected an integer >= 0"),
        ({"n_states": 0}, None, "n_states: expected an integer >= 1"),
        ({"n_states": 2}, ("x", np.ones((3, 3))), r"x: expected shape \(\.\.\., 2\), got \(3, 3\)"),
        ({"n_states": 2, "n_controls": 1, "families": ("constant", "control")}, ("u", None),
         "u: library has 1 control inputs"),
        ({}, ("names", None), "not bound"),
    ],
)
def test_library_errors(kwargs, call, match):
    with pytest.raises(IdentificationError, match=match):
        lib = Library(**kwargs)
        if call is None:
            return
        if call[0] == "x":
            lib(call[1])
        elif call[0] == "u":
            lib(np.ones((3, 2)))
        else:
            _ = lib.names


@pytest.mark.parametrize("families, degree, m, q", [
    (None, 6, 3, 0),  # the paper's degree-6 library on Lorenz's three states (84 terms)
    (("constant", "polynomial", "sign", "abs", "state_abs", "control", "state_control"), 3, 2, 2),
])
def test_product_tree_evaluation_matches_term_by_term(families, degree, m, q):
    """Inputs of 128 rows or more go through the product tree (in blocks of 4096, the last one partial here); each
    term recomputed on its own as prod |x_i|^e_i sgn(x_i)^o_i prod u_k^c_k must agree with it, and the factor route
    of smaller inputs with its rows."""
    lib = (Library.paper(degree=degree) if families is None else Library(families=families, degree=degree,
                                                                          control_degree=2)).bind(m, q)
    rng = np.random.default_rng(3)
    n = 4096 + 1500
    x = rng.normal(size=(n, m))
    x[:10, 0] = 0.0  # sgn(0) = 0 and 0^0 = 1
    u = rng.normal(size=(n, q)) if q else None
    got = lib.evaluate(x, u)
    ref = np.empty_like(got)
    for k, t in enumerate(lib.terms):
        col = np.prod(np.abs(x) ** np.array(t.abs_pow) * np.sign(x) ** np.array(t.sgn_pow), axis=1)
        ref[:, k] = col * (np.prod(u ** np.array(t.u_pow), axis=1) if q else 1.0)
    # the same factors multiplied in another order: a few ulps of products of at most 7 factors
    np.testing.assert_allclose(got, ref, rtol=1e-13, atol=1e-300)
    small = lib.evaluate(x[:100], None if u is None else u[:100])  # below 128 rows: the factor route
    np.testing.assert_allclose(small, got[:100], rtol=1e-13, atol=1e-300)
    s2 = np.linspace(0.0, 0.2, m)  # the first state exact: its own powers, the others Hermite polynomials
    big = lib.evaluate_unbiased(x, u, s2)
    small = lib.evaluate_unbiased(x[:100], None if u is None else u[:100], s2)
    np.testing.assert_allclose(small, big[:100], rtol=1e-12, atol=1e-12)  # Hermite recursions: a few ulps more
