"""identify_sde and IdentifiedSDE end to end on the paper's sanity systems (section 3, Table 1): Lotka-Volterra
and Lorenz, noise-free and with 5 % measurement noise, control terms, reproducibility."""

import warnings

import numpy as np
import pytest

from masmpc import IdentifiedSDE, Library, identify_sde, systems

DT = 1e-3


def _identify(x, u=None, **kw):
    with warnings.catch_warnings():
        # duplicated columns (sgn(x) = 1, |x| = x for positive states) are dropped with a UserWarning
        warnings.simplefilter("ignore", UserWarning)
        return identify_sde(x, DT, u=u, **kw)


def _data(name, probe=False, noise=0.0):
    s = getattr(systems, name)()
    u = None
    if probe:
        amp = {"lotka_volterra": 20.0, "lorenz": 50.0}[name]  # inside the paper's control bounds
        u = systems.random_probe(200, 1000, 1, amplitude=amp, hold=50, rng=5)
    x = s.simulate(n_paths=200, n_steps=1000, dt=DT, rng=0, u=u)
    if noise:
        x = systems.add_measurement_noise(x, noise, rng=1)
    return s, x, u


@pytest.fixture(scope="module")
def lv():
    s, x, _ = _data("lotka_volterra")
    return s, x, _identify(x, rng=0)


@pytest.fixture(scope="module")
def lorenz():
    s, x, _ = _data("lorenz")
    return s, x, _identify(x, rng=0)


def _true(system, with_control):
    return [{k: v for k, v in eq.items() if with_control or "u" not in k} for eq in system.true_drift]


def _check_support_and_coefficients(sde, system, with_control, rtol):
    for i, true in enumerate(_true(system, with_control)):
        got = sde.drift_terms[i]
        assert set(got) == set(true), f"equation {i + 1}: {got}"
        for name, value in true.items():
            k = sde.library.names.index(name)
            std = sde.drift_std[i, k]
            # relative tolerance of the issue, or 3 posterior std where the data cannot resolve that much
            assert abs(got[name] - value) <= max(rtol * abs(value), 3 * std), (name, got[name], value, std)


def _check_constant_diffusion(sde, sigma2, rtol=0.10):
    for (i, j), terms in sde.diffusion_terms.items():
        if i == j:
            assert set(terms) == {"1"}
            assert terms["1"] == pytest.approx(sigma2[i], rel=rtol)
        else:
            assert terms == {}


@pytest.fixture(scope="module")
def lv_seeds(lv):
    """The noise-free Lotka-Volterra data identified with eight sampler seeds (seed 0 is the ``lv`` fixture's)."""
    s, x, sde0 = lv
    return s, x, [sde0] + [_identify(x, rng=seed) for seed in range(1, 8)]


def test_lotka_volterra_noise_free(lv_seeds):
    """On the paper's design (200 paths of 1 s from one initial state) the prey equation's true support {x1, x1*x2}
    beats {x1^2*x2, x1*x2^2} by a few nats only (bench/bench_identify.py section 7): its posterior has two modes
    and a chain settles in one of them, so which one depends on the sampler's seed. Over seeds 0-7 the true
    prey support was selected on 6 (the sampler before issue 23) and 4 (after: the same distribution, another
    stream); the predator equation on all 16. So: the predator's support on every seed, the prey's on at least 3
    of 8 (at a rate of 0.6 a seeded run falls below 3 with probability 0.05), and wherever a support is the true
    one, its coefficients within 2 % (their posterior std are 0.1-1 %, so 3 std never exceeds 2 % here) and a
    constant diffusion; the predator's chain near convergence on every seed (its split R-hat measured 1.00-1.22 over
    the 16 runs: below 1.3)."""
    s, _, sdes = lv_seeds
    true = _true(s, with_control=False)
    right = [[set(sde.drift_terms[i]) == set(t) for i, t in enumerate(true)] for sde in sdes]
    assert all(r[1] for r in right), right
    assert sum(r[0] for r in right) >= 3, right
    for sde, r in zip(sdes, right, strict=True):
        if all(r):
            _check_support_and_coefficients(sde, s, with_control=False, rtol=0.02)
        _check_constant_diffusion(sde, s.sigma ** 2)
        assert sde.rhat_max[1] < 1.3, sde.rhat_max


def test_lorenz_noise_free(lorenz):
    s, _, sde = lorenz
    # 5 % from the issue; the x2 coefficient of equation 2 (-1) has a posterior std of ~7 % with this data,
    # so that one is checked against 3 posterior std
    _check_support_and_coefficients(sde, s, with_control=False, rtol=0.05)
    _check_constant_diffusion(sde, s.sigma ** 2)
    assert sde.timings["total"] > 0 and set(sde.timings) >= {"library", "statistics", "sampling"}


def test_lorenz_coefficients_equal_least_squares_on_the_true_support(lorenz):
    """Selecting among 84 candidates costs no accuracy: the posterior means equal the least-squares fit on
    the true support (the maximum-likelihood estimate of Euler-Maruyama data, so no estimator does better
    on these data), and the posterior std equals its standard error.

    This is why "Lorenz within 5 %" is a statement about the draw: the x2 coefficient of equation 2 has a
    sampling std of 6.0 % with the paper's design, and least squares on the true support is within 5 % on
    every coefficient in only 23 of 40 data draws (bench/bench_identify.py section 7).
    """
    s, x, sde = lorenz
    lib = sde.library
    X = lib(x[:, :-1]).reshape(-1, lib.n_terms)
    Y = ((x[:, 1:] - x[:, :-1]) / DT).reshape(-1, s.n_states)
    for i, true in enumerate(_true(s, with_control=False)):
        idx = [lib.names.index(n) for n in true]
        L = X[:, idx]
        theta, rss = np.linalg.lstsq(L, Y[:, i], rcond=None)[:2]
        se = np.sqrt(np.diag(np.linalg.inv(L.T @ L)) * rss[0] / (L.shape[0] - len(idx)))
        got = np.array([sde.drift_terms[i][n] for n in true])
        # the slab prior's pull at N = 2e5 rows is ~1e-2 std (measured <= 0.011); 0.05 std leaves room
        # for the Monte Carlo error of 1500 kept sweeps (~0.03 std) and still fails on any real bias
        np.testing.assert_array_less(np.abs(got - theta), 0.05 * se)
        # posterior std vs least-squares standard error: the same up to Monte Carlo error (~2 %)
        np.testing.assert_allclose(sde.drift_std[i, idx], se, rtol=0.10)


@pytest.mark.parametrize("name", ["lotka_volterra", "lorenz"])
def test_control_terms_are_learned(name):
    s, x, u = _data(name, probe=True)
    sde = _identify(x, u, rng=0)
    assert sde.n_controls == 1
    # state terms as in the noise-free tests (LV 2 %, Lorenz 5 % or 3 posterior std), control terms 10 %
    _check_support_and_coefficients(sde, s, with_control=True, rtol=0.05 if name == "lorenz" else 0.02)
    for i, eq in enumerate(s.true_drift):
        if "u1" in eq:
            coef = sde.drift_terms[i]["u1"]
            assert np.sign(coef) == np.sign(eq["u1"]) and coef == pytest.approx(eq["u1"], rel=0.10)
    # the identified control effect: drift(x, u) - drift(x, 0) = B u
    xq = np.array([[60.0, 50.0, 1.0][: s.n_states]])
    du = sde.drift(xq, np.array([[3.0]])) - sde.drift(xq, np.zeros((1, 1)))
    np.testing.assert_allclose(du[0], 3.0 * s.input_matrix[:, 0], atol=0.3)


@pytest.fixture(scope="module")
def lv_noisy():
    s, x, _ = _data("lotka_volterra", noise=5.0)
    return s, x


def test_noise_aware_estimator_on_the_true_support(lv_noisy):
    """5 % measurement noise: the noise-aware targets fix what breaks one-step Kramers-Moyal."""
    s, x = lv_noisy
    lib = Library.polynomial(degree=2, n_states=2)
    # the problem: one-step least squares on the TRUE support is ruined by the noise (errors in variables)
    L = lib(x[:, :-1]).reshape(-1, lib.n_terms)[:, [1, 4]]  # x1, x1*x2
    y = ((x[:, 1:, 0] - x[:, :-1, 0]) / DT).reshape(-1)
    a_ls = np.linalg.lstsq(L, y, rcond=None)[0][0]
    assert abs(a_ls - 0.5) / 0.5 > 0.5
    for eq, names in ((0, ["x1", "x1*x2"]), (1, ["x2", "x1*x2"])):
        sub = lib.select([lib.names.index(n) for n in names])
        sde = _identify(x, library=sub, rng=0, n_iter=500, burn_in=200)
        assert sde.lag > 1
        # noise std estimated from the second differences: within 3 % of the one added
        np.testing.assert_allclose(sde.noise_std, 0.05 * x.reshape(-1, 2).std(axis=0), rtol=0.03)
        for name in names:
            # within 10 % (the tolerance); measured errors are 0.4-3.5 %
            assert sde.drift_terms[eq][name] == pytest.approx(s.true_drift[eq][name], rel=0.10)


def test_lotka_volterra_with_5_percent_measurement_noise(lv_noisy):
    """At 5 % noise the full degree-6 library gives the true support (without the probe: no control terms),
    coefficients within 10 % (measured errors 0.1-0.2 % on this draw with the earlier causal rows; the window
    rows of issue 23 keep it). The rate over draws of the paper's design with the probe is the acceptance test
    test_identify_paper_noise.py's (12 of 12 on root 31337); this one fixed draw guards the design without a
    probe."""
    s, x = lv_noisy
    sde = _identify(x, rng=0)
    assert sde.lag > 1 and np.all(sde.noise_std > 0)
    _check_support_and_coefficients(sde, s, with_control=False, rtol=0.10)


@pytest.mark.parametrize("case", ["lv", "lorenz"])
def test_same_support_for_two_seeds(case, request):
    """Lorenz: every equation; Lotka-Volterra: the predator equation and the diffusion (the prey equation's posterior
    has two modes on these data, see test_lotka_volterra_noise_free)."""
    s, x, sde0 = request.getfixturevalue(case)
    sde1 = _identify(x, rng=1, n_iter=500, burn_in=200)
    eqs = range(s.n_states) if case == "lorenz" else [1]
    assert [set(sde1.drift_terms[i]) for i in eqs] == [set(sde0.drift_terms[i]) for i in eqs]
    assert [set(t) for t in sde1.diffusion_terms.values()] == [set(t) for t in sde0.diffusion_terms.values()]


def test_identify_is_reproducible(lv):
    s, x, _ = lv
    a = _identify(x[:50, :300], rng=3, n_iter=200, burn_in=50)
    b = _identify(x[:50, :300], rng=np.random.default_rng(3), n_iter=200, burn_in=50)
    np.testing.assert_array_equal(a.drift_coef, b.drift_coef)
    np.testing.assert_array_equal(a.diffusion_coef, b.diffusion_coef)


def test_identified_sde_api(lorenz, tmp_path):
    s, x, sde = lorenz
    xq = x[:4, :7]  # (4, 7, 3)
    f = sde.drift(xq)
    assert f.shape == (4, 7, 3)
    # identified drift within 5 % of the true one on the training states (RMS over the points)
    assert np.sqrt(np.mean((f - s.drift(xq)) ** 2)) < 0.05 * np.sqrt(np.mean(s.drift(xq) ** 2))
    G = sde.diffusion(xq)
    assert G.shape == (4, 7, 3, 3)
    np.testing.assert_allclose(G, np.swapaxes(G, -1, -2))
    assert np.all(np.linalg.eigvalsh(G) >= -1e-12)
    jx, ju = sde.drift_jacobian(xq[0])
    assert jx.shape == (7, 3, 3) and ju.shape == (7, 3, 0)
    h = 1e-5
    num = np.stack([(sde.drift(xq[0] + h * e) - sde.drift(xq[0] - h * e)) / (2 * h) for e in np.eye(3)], -1)
    np.testing.assert_allclose(jx, num, rtol=1e-6, atol=1e-6)
    sim = sde.simulate(s.x0, 100, DT, 30, rng=4)
    assert sim.shape == (30, 101, 3)
    np.testing.assert_array_equal(sim, sde.simulate(s.x0, 100, DT, 30, rng=4))
    # the identified model reproduces the ensemble mean of the true system over 0.1 s within 2 % of its range
    true = s.simulate(n_paths=400, n_steps=100, dt=DT, rng=9)
    big = sde.simulate(s.x0, 100, DT, 400, rng=8)
    assert np.all(np.abs(big[:, -1].mean(0) - true[:, -1].mean(0)) < 0.02 * np.ptp(x, axis=(0, 1)) + 0.5)
    path = tmp_path / "sde.json"
    sde.save(path)
    back = IdentifiedSDE.load(path)
    np.testing.assert_array_equal(back.drift(xq), f)
    np.testing.assert_array_equal(back.diffusion(xq), G)
    assert str(back) == str(sde)
    text = str(sde)
    assert "x1*x3" in text and "Gamma11" in text and "PIP" in text


def test_lotka_volterra_5_percent_noise_from_spread_initial_states():
    """Training paths from initial states spread +-20 % around Table 1's widen the thin tube of the
    paper's design; then 5 % noise leaves a clear margin (measured over 5 draws: true support in 5,
    worst coefficient error 0.5-2.9 %). Coefficients within the issue's 10 %, no std escape hatch."""
    s = systems.lotka_volterra()
    rng = np.random.default_rng(500)
    x0 = np.asarray(s.x0) * (1 + 0.2 * rng.uniform(-1, 1, (200, 2)))
    x = systems.add_measurement_noise(s.simulate(n_paths=200, n_steps=1000, dt=1e-3, rng=0, x0=x0), 5, rng=900)
    sde = _identify(x, rng=0)
    for i, true in enumerate(_true(s, False)):
        got = sde.drift_terms[i]
        assert set(got) == set(true), f"equation {i + 1}: {got}"
        for name, value in true.items():
            assert abs(got[name] - value) <= 0.10 * abs(value), (name, got[name], value)
