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
