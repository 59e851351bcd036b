"""Streaming VARX statistics (masmpc.varx_stats): the same fit as identify_varx, moving windows, memory, errors."""

import tracemalloc

import numpy as np
import pytest

from masmpc import varx
from masmpc.errors import IdentificationError
from masmpc.varx import identify_varx, validate
from masmpc.varx_stats import Moments, VARXStatistics, fit_varx

P, L = 6, 1000  # max order and block length of the small tests


@pytest.fixture(scope="module")
def record():
    """An ARX(2) of 2 outputs driven by one white input and white noise, 7500 samples (7.5 blocks)."""
    rng = np.random.default_rng(11)
    n = 7500
    u = rng.standard_normal((n, 1))
    e = 0.1 * rng.standard_normal((n, 2))
    y = np.zeros((n, 2))
    for k in range(2, n):
        y[k, 0] = 1.5 * y[k - 1, 0] - 0.7 * y[k - 2, 0] + u[k - 1, 0] + 0.3 * u[k - 2, 0] + e[k, 0]
        y[k, 1] = 0.5 * y[k - 1, 1] + 0.3 * y[k - 1, 0] + 0.2 * u[k - 1, 0] + e[k, 1]
    return y, u


def _stream(y, u, *, seed, keep_blocks=None, n_inputs=1):
    """Feed the record in random chunk sizes (0 .. 1.3 blocks, so chunks both inside and across blocks)."""
    rng = np.random.default_rng(seed)
    st = VARXStatistics(n_outputs=y.shape[1], n_inputs=n_inputs, max_order=P, block_length=L,
                        keep_blocks=keep_blocks)
    i = 0
    while i < y.shape[0]:
        m = int(rng.integers(0, 1300))
        st.update(y[i:i + m], None if u is None else u[i:i + m])
        i += m
    return st


# The moments of the stream and of identify_varx differ only by rounding: other summation orders (row chunks,
# blocks, and the scaling applied to the sums instead of to the samples), relative ~1e-15. The ridge solves
# amplify that by the condition number of G + r N I, 2.3e3 for this well-excited ARX record, so 1e-9
# leaves five orders of margin while any real difference (one row more or less, another scale, another
# ridge) moves the coefficients by far more than 1e-9.
RTOL = 1e-9


def _assert_same_fit(a, b):
    assert (a.order, a.ridge, a.n_rows, a.criterion) == (b.order, b.ridge, b.n_rows, b.criterion)
    assert a.scores.keys() == b.scores.keys()
    np.testing.assert_allclose(list(b.scores.values()), list(a.scores.values()), rtol=RTOL)
    for name in ("A", "B", "noise_cov", "y_scale"):
        np.testing.assert_allclose(getattr(b.predictor, name), getattr(a.predictor, name), rtol=RTOL,
                                   atol=RTOL * np.max(np.abs(getattr(a.predictor, name)), initial=0.0))
    assert b.predictor.output_names == a.predictor.output_names


def _validation_as_stream(fit_a, y_slice, y_held):
    """identify_varx's horizon-1 held-out ratio re-normalised by the held-out targets' variance: validate
    divides by the variance of the record it is given (the held-out part and q samples before it)."""
    return fit_a.validation_error.ratio[0] * y_slice.var(axis=0) / y_held.var(axis=0)


@pytest.mark.parametrize("seed", [0, 1])
def test_streaming_in_random_chunks_gives_the_fit_of_identify_varx(record, seed):
    y, u = record
    n = 5 * L  # five whole blocks: train on 0..3, hold out block 4 (validation 0.2 puts the split at 4 L)
    st = _stream(y[:n], u[:n], seed=seed)
    assert (st.n_samples, st.n_blocks, st.block_indices) == (n, 5, range(5))
    tr, va = st.moments(slice(0, 4)), st.moments([4])
    assert (tr.N, va.N, tr.start, tr.stop, va.start) == (4 * L - P, L, P, 4 * L, 4 * L)
    # horizons=(1,): validate pools the starts of every horizon, so with (1, 10, 30) it drops the last 30 targets
    a = identify_varx(y[:n], u[:n], 0.1, orders=range(1, P + 1), validation=0.2, horizons=(1,),
                      output_names=("a", "b"))
    b = fit_varx(tr, va, dt=0.1, orders=range(1, P + 1), output_names=("a", "b"))
    _assert_same_fit(a, b)
    np.testing.assert_allclose(b.predictor.u_scale, a.predictor.u_scale, rtol=RTOL)
    assert b.validation_error.horizons == (1,) and b.validation_error.n_starts == L
    q = a.order
    np.testing.assert_allclose(b.validation_error.ratio[0],
                               _validation_as_stream(a, y[4 * L - q:n], y[4 * L:n]), rtol=RTOL)
    # the posterior is the same too: the same draws from the same generator (the Cholesky factor of the same
    # G + r N I, whose condition number bounds the amplification as for the coefficients)
    da, db = a.sample_predictors(1, rng=5)[0], b.sample_predictors(1, rng=5)[0]
    np.testing.assert_allclose(db.A, da.A, rtol=RTOL, atol=RTOL * np.max(np.abs(da.A)))


def test_bic_without_held_out_moments_and_a_fixed_ridge(record):
    y, u = record
    n = 4 * L
    st = _stream(y[:n], u[:n], seed=3)
    a = identify_varx(y[:n], u[:n], 0.1, orders=range(1, P + 1), validation=0, ridge=1e-6, criterion="bic")
    b = fit_varx(st.moments(), dt=0.1, orders=range(1, P + 1), ridge=1e-6, criterion="bic")
    _assert_same_fit(a, b)
    assert b.validation_error is None


def test_a_moving_window_equals_identify_varx_on_the_windows_samples(record):
    """keep_blocks=4 keeps blocks 3..6 of 7.5; the first rows of block 3 use regressors from block 2 (kept, no
    row is lost at a boundary), so the window's moments are identify_varx's on the samples 3 L - P .. 7 L - 1,
    the first P of them regressors only; its RMS covers them too (the window's head)."""
    y, u = record
    st = _stream(y, u, seed=4, keep_blocks=4)
    assert (st.n_blocks, st.block_indices, len(st.blocks)) == (7, range(3, 7), 4)
    tr, va = st.moments([3, 4, 5]), st.moments(slice(-1, None))
    assert (tr.N, tr.start, va.start, va.N) == (3 * L, 3 * L, 6 * L, L)
    seg_y, seg_u = y[3 * L - P:7 * L], u[3 * L - P:7 * L]
    a = identify_varx(seg_y, seg_u, 0.1, orders=range(1, P + 1), validation=L / (4 * L + P))
    b = fit_varx(tr, va, dt=0.1, orders=range(1, P + 1))
    _assert_same_fit(a, b)
    assert a.n_rows == 4 * L
    # the incomplete block 7 only when asked; a dropped block is refused
    assert st.moments().N == 4 * L
    assert st.moments(include_current=True).N == 4 * L + 500
    with pytest.raises(IdentificationError, match=r"blocks: expected kept blocks \(3 .. 6.*dropped block\(s\) \[2\]"):
        st.moments([2, 3])


def test_sums_of_blocks_in_any_order_and_sub_orders(record):
    y, u = record
    st = _stream(y[:5 * L], u[:5 * L], seed=6)
    b = st.blocks
    m1, m2 = b[0] + b[1] + b[2], b[2] + (b[1] + b[0])
    for f in ("G", "y_sq", "head_y_sq", "head_u_sq", "u_sq"):
        np.testing.assert_allclose(getattr(m1, f), getattr(m2, f), rtol=1e-13)  # summation order only
    assert (m1.n_runs, m2.n_runs, m1.start, m1.stop) == (1, 1, P, 3 * L)
    with pytest.raises(ValueError, match="read-only"):
        b[0].G[0, 0] = 1.0  # a kept block is shared by every selection: it cannot be changed through one
    gap = b[0] + b[2]  # not contiguous: two runs, two heads
    assert gap.n_runs == 2
    np.testing.assert_allclose(gap.head_y_sq, b[0].head_y_sq + b[2].head_y_sq)
    # orders below max_order: the rows stay those of max_order, as identify_varx with the same largest order
    a = identify_varx(y[:5 * L], u[:5 * L], 0.1, orders=[2, 3, P], validation=0.2)
    f = fit_varx(st.moments(slice(0, 4)), st.moments([4]), dt=0.1, orders=[2, 3, P])
    _assert_same_fit(a, f)


def test_use_inputs_false_is_the_output_only_model_of_the_same_rows(record):
    y, u = record
    n = 5 * L
    st = _stream(y[:n], u[:n], seed=7)
    a = identify_varx(y[:n], None, 0.1, orders=range(1, P + 1), validation=0.2)
    b = fit_varx(st.moments(slice(0, 4)), st.moments([4]), dt=0.1, orders=range(1, P + 1), use_inputs=False)
    _assert_same_fit(a, b)
    assert b.predictor.n_controls == 0 and b.predictor.u_scale is None
    with_u = fit_varx(st.moments(slice(0, 4)), st.moments([4]), dt=0.1, orders=range(1, P + 1))
    # the input drives both outputs: dropping it must raise the held-out error (the gate's informative test)
    assert np.all(with_u.validation_error.ratio[0] < 0.9 * b.validation_error.ratio[0])


def test_an_output_only_stream(record):
    y, _ = record
    st = _stream(y[:5 * L], None, seed=8, n_inputs=0)
    a = identify_varx(y[:5 * L], None, 0.1, orders=range(1, P + 1), validation=0.2)
    _assert_same_fit(a, fit_varx(st.moments(slice(0, 4)), st.moments([4]), dt=0.1))


def test_streaming_memory_does_not_grow_with_the_record():
    """100,000 samples of 4 outputs and 1 input at order 30 (K = 150) in chunks of 3000 samples."""
    rng = np.random.default_rng(0)
    n, chunk, K = 100_000, 3000, 150
    y, u = rng.standard_normal((n, 4)), rng.standard_normal((n, 1))
    st = VARXStatistics(n_outputs=4, n_inputs=1, max_order=30, block_length=10_000)
    tracemalloc.start()
    try:
        for i in range(0, n, chunk):
            st.update(y[i:i + chunk], u[i:i + chunk])
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert st.n_blocks == 10
    phi_at_once = n * K * 8  # the regressor matrix of the whole record: 120 MB
    # Streaming holds one chunk's regressors (3000 x 150 floats = 3.6 MB, built by _lagged, plus at most one
    # temporary of that size), the chunk with its carried samples (0.1 MB) and the 10 blocks' K x K Gram
    # matrices (1.8 MB): about 9 MB at most, a tenth of building Phi at once.
    assert peak < 9e6 < phi_at_once / 10


def test_long_records_are_summed_in_chunks_to_rounding():
    rng = np.random.default_rng(2)
    S = rng.standard_normal((1, 25_000, 3))
    G, C, YY, N = varx._stats(S, 2, 4, [(4, 25_000)])
    Phi = varx._lagged(S[0], 4, 4, 25_000)
    assert N == 24_996
    # 25,000-row sums in chunks of 4096 against one product: rounding of sums of O(1e4), relative ~1e-13
    np.testing.assert_allclose(G, Phi.T @ Phi, rtol=1e-11, atol=1e-9)
    np.testing.assert_allclose(C, Phi.T @ S[0, 4:, :2], rtol=1e-11, atol=1e-9)


@pytest.mark.parametrize("kw, match", [
    (dict(n_outputs=0), r"n_outputs: expected an integer >= 1, got 0"),
    (dict(n_inputs=-1), r"n_inputs: expected an integer >= 0, got -1"),
    (dict(max_order=2.0), r"max_order: expected an integer >= 1, got 2.0"),
    (dict(block_length=6), r"block_length: expected an integer >= 7, got 6"),
    (dict(keep_blocks=0), r"keep_blocks: expected an integer >= 1, got 0"),
])
def test_construction_errors(kw, match):
    args = dict(n_outputs=2, n_inputs=1, max_order=P, block_length=L) | kw
    with pytest.raises(IdentificationError, match=match):
        VARXStatistics(**args)


def test_update_errors_name_the_argument_and_leave_the_state(record):
    y, u = record
    st = VARXStatistics(n_outputs=2, n_inputs=1, max_order=P, block_length=L)
    st.update(y[:100], u[:100])
    with pytest.raises(IdentificationError, match=r"y: expected shape \(n, 2\) .*may not change.*got \(10, 3\)"):
        st.update(np.zeros((10, 3)), u[:10])
    with pytest.raises(IdentificationError, match=r"u: expected shape \(10, 1\) \(n_inputs = 1\), got None"):
        st.update(y[100:110])
    with pytest.raises(IdentificationError, match=r"u: expected 10 rows to match y of shape \(10, 2\), got \(9, 1\)"):
        st.update(y[100:110], u[100:109])
    bad = y[100:110].copy()
    bad[4, 1] = np.nan
    with pytest.raises(IdentificationError, match=r"y: expected finite values, got NaN or inf at sample 104 of the "
                                                  r"stream \(row 4 of this chunk, channel 1\)"):
        st.update(bad, u[100:110])
    assert st.n_samples == 100  # nothing was added by the refused chunks
    with pytest.raises(IdentificationError, match=r"blocks: expected a selection with rows"):
        st.moments()  # no block completed yet
    with pytest.raises(IdentificationError, match=r"blocks: expected a slice or a sequence of integer indices"):
        st.moments([0])


def test_fit_errors(record):
    y, u = record
    st = _stream(y[:3 * L], u[:3 * L], seed=9)
    tr = st.moments([0, 1])
    with pytest.raises(IdentificationError, match=r"orders: expected orders <= the moments' max_order 6, got 7"):
        fit_varx(tr, st.moments([2]), dt=0.1, orders=[7])
    with pytest.raises(IdentificationError, match=r"validation: criterion='validation' with ridge='auto' needs"):
        fit_varx(tr, dt=0.1)
    with pytest.raises(IdentificationError, match=r"train: expected Moments, got ndarray"):
        fit_varx(tr.G, dt=0.1, ridge=1e-6, criterion="bic")
    other = _stream(y[:2 * L], None, seed=9, n_inputs=0).moments([1])
    with pytest.raises(IdentificationError, match=r"validation: expected moments of max_order 6, 2 outputs, 1"):
        fit_varx(tr, other, dt=0.1)
    with pytest.raises(IdentificationError, match=r"Moments: expected the same max_order, n_outputs, n_inputs"):
        tr + other
    assert isinstance(tr, Moments)


def test_the_validation_figure_matches_validate_on_the_held_out_part(record):
    """fit_varx's horizon-1 error is validate's on the held-out targets, normalised by their variance."""
    y, u = record
    st = _stream(y[:5 * L], u[:5 * L], seed=10)
    f = fit_varx(st.moments(slice(0, 4)), st.moments([4]), dt=0.1, ridge=1e-6, refit=False)
    q = f.order
    e = validate(f.predictor, y[4 * L - q:5 * L], u[4 * L - q:5 * L], horizons=(1,))
    np.testing.assert_allclose(f.validation_error.ratio[0],
                               e.ratio[0] * y[4 * L - q:5 * L].var(axis=0) / y[4 * L:5 * L].var(axis=0), rtol=RTOL)


def test_moments_of_a_subset_of_outputs_are_those_of_its_own_statistics():
    """Moments.select: the regression on some outputs alone from the whole one's normal equations (a design on
    the remaining sensors, training.spare), exactly the statistics of a stream of those outputs."""
    rng = np.random.default_rng(5)
    y = rng.standard_normal((3000, 4)).cumsum(0) * 0.01 + rng.standard_normal((3000, 4))
    u = rng.standard_normal((3000, 1))
    whole = VARXStatistics(n_outputs=4, n_inputs=1, max_order=5, block_length=400)
    whole.update(y, u)
    keep = [3, 0, 2]
    part = VARXStatistics(n_outputs=3, n_inputs=1, max_order=5, block_length=400)
    part.update(y[:, keep], u)
    a, b = whole.moments(blocks=[1, 2, 3]).select(keep), part.moments(blocks=[1, 2, 3])
    for f in ("G", "C", "YY", "y_sum", "y_sq", "u_sum", "u_sq", "head_y_sum", "head_y_sq", "head_u_sum", "head_u_sq"):
        # the same sums, selected; BLAS blocks the products of 4 and 3 channels differently: rounding only
        np.testing.assert_allclose(getattr(a, f), getattr(b, f), rtol=1e-12, atol=1e-9, err_msg=f)
    assert (a.N, a.n_outputs, a.n_runs) == (b.N, 3, b.n_runs)
    assert not np.allclose(whole.moments(blocks=[1, 2, 3]).select([0, 2, 3]).C, b.C)  # the order matters
    with pytest.raises(IdentificationError, match=r"outputs: expected distinct indices of the 4 outputs, got \[0, 0\]"):
        whole.moments().select([0, 0])
