"""Why the paper's identifier got the building's kinematic row (until issue 23) and gets v_76's sensor noise
wrong under white floor forces (issue 8), with numbers.

Run ``python bench/bench_identify_building.py`` (about a minute). Single-threaded BLAS is forced.

The symptom: on the benchmark's 76-storey building with its TMD under independent white forces at every
floor (``benchmark76-whitenoise``: 1e5 N/sqrt(Hz), sensors every 0.01 s with 1e-4 white noise on
``[x_76, v_76, x_tmd, v_tmd]``), ``identify_sde`` returned ``dx76/dt = 0.088 x1 + 0.534 x2 - 0.097 x3``
instead of ``x2``, and zero measurement noise on v_76 while the other three came out near 1e-4.

What the script computes:

1. **Population values** (no sampling error) from the exact discrete-time model of the simulation (zero-order
   hold of the forces over 0.01 s, nominal damping), its stationary covariance (discrete Lyapunov equation)
   and autocovariances ``R(k) = C Phi^k Sigma C'`` of the four sensors:

   * the least-squares coefficients of row 1 (``dx76/dt``) on the four sensors that the identifier's rows
     converge to with unlimited data (no probe, no control terms): the one-step Ito rows of noise-free data,
     and the noise-aware rows at lag 2 (target ``(x76_{k+2} - x76_k) / (2 dt)`` on the library averaged over the
     window's interior samples, here the middle one, :mod:`masmpc._rows`; until issue 23 a causal
     quadratic-in-time prediction from the 8 samples before the window);
   * the bias that the noise-free signal adds to the noise estimator ``s^2 = (2 Var D_1 - Var D_2) / 6``
     (second differences at lag 1 and 2; :func:`masmpc.kramers_moyal.estimate_measurement_noise`):
     ``b = (6 R0 - 16 R1 + 12 R2 - 2 R4) / 6``, against the true ``s^2 = 1e-8``;
   * both for the full 77-DOF model and for modal truncations (the first r building modes plus the TMD):
     what changes is only how much high-frequency content the roof signals carry.

2. **A simulated training run** as the main job does it (300 s, random damping probe held 0.5 s, 1e-4 sensor
   noise, 5 s windows after 20 s, degree-1 library with the state x control terms): the identified row 1
   and the estimated noise, for the full model and for a 5-mode truncation, with the noise estimated (the
   main job) and with noise-free data assumed (``measurement_noise=None``: one-step Ito rows).

The finding is printed at the end.
"""

from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import time  # noqa: E402
import warnings  # noqa: E402

import numpy as np  # noqa: E402
from scipy.linalg import expm, solve_discrete_lyapunov  # noqa: E402

import structures as st  # noqa: E402
from masmpc import identify_sde  # noqa: E402
from masmpc.kramers_moyal import estimate_measurement_noise  # noqa: E402
from masmpc.library import Library  # noqa: E402

DT = 0.01  # s, sensor and simulation step
SIGMA = 1e5  # N/sqrt(Hz), white-force intensity at every floor (the shipped white-noise scenario)
NOISE = 1e-4  # m and m/s, sensor noise std
SENSORS = ("x_76", "v_76", "x_tmd", "v_tmd")


def _discrete(plant):
    """Exact ZOH model x_{k+1} = Phi x_k + G w_k at the nominal damping; w_k has covariance SIGMA^2 / DT I."""
    A = plant.A(plant.c_nominal)
    n, nw = A.shape[0], plant.B_w.shape[1]
    big = np.zeros((n + nw, n + nw))
    big[:n, :n] = A * DT
    big[:n, n:] = plant.B_w * DT
    E = expm(big)
    return E[:n, :n], E[:n, n:]


def _sensor_matrix(plant):
    Cl, _, _ = plant.output_matrices()
    names = plant.linear_output_names
    return np.vstack([Cl[names.index(s)] for s in SENSORS])


def population(plant, *, lag: int = 2):
    """Population values at the nominal damping: row-1 coefficients of the one-step Ito rows and of the
    noise-aware corrected rows at ``lag``, the noise-estimator bias per sensor, the sensors' variances."""
    Phi, G = _discrete(plant)
    Sigma = solve_discrete_lyapunov(Phi, G @ G.T * (SIGMA ** 2 / DT))
    C = _sensor_matrix(plant)
    off = np.arange(1, lag)  # the window's interior samples (masmpc._rows, mode "noisy")
    w = np.full(off.size, 1.0 / off.size)
    R = [C @ Sigma @ C.T]
    P = Sigma
    for _ in range(lag + 4):
        P = Phi @ P
        R.append(C @ P @ C.T)

    def cov(n):  # E[y_{t+n} y_t']
        return R[n] if n >= 0 else R[-n].T

    ito = (cov(1)[0] - cov(0)[0]) / DT @ np.linalg.inv(R[0])  # E[dx1/dt y'] E[y y']^-1
    # noise-aware rows: target (x1_{k+L} - x1_k) / (L dt) on the window average y^ = sum_j w_j y_{k+off_j}
    # (masmpc._rows), whose measurement noise the Hermite correction removes
    e_ty = sum(wj * (cov(lag - oj)[0] - cov(-oj)[0]) for oj, wj in zip(off, w, strict=True)) / (lag * DT)
    e_yy = sum(wi * wj * cov(oi - oj) for oi, wi in zip(off, w, strict=True) for oj, wj in zip(off, w, strict=True))
    corrected = e_ty @ np.linalg.inv(e_yy)
    bias = np.diag(6 * R[0] - 16 * R[1] + 12 * R[2] - 2 * R[4]) / 6
    return ito, corrected, bias, np.diag(R[0]), Sigma


def simulate_training(plant, *, seconds=300.0, rng=0):
    """Sensors (n, 4) and damping (n,) of a probe run from a stationary start, with sensor noise."""
    gen = np.random.default_rng(rng)
    Sigma = population(plant)[-1]
    lam, vec = np.linalg.eigh(0.5 * (Sigma + Sigma.T))
    x0 = vec @ (np.sqrt(np.maximum(lam, 0.0)) * gen.standard_normal(lam.size))
    n = int(round(seconds / DT))
    hold = int(round(0.5 / DT))
    c = np.repeat(gen.uniform(plant.c_min, plant.c_max, size=-(-n // hold)), hold)[:n]
    w = gen.standard_normal((n, plant.n_floors)) * (SIGMA / np.sqrt(DT))
    resp = plant.discretize(DT).simulate(w, c, x0=x0)
    y = np.column_stack([resp[s] for s in SENSORS])
    y = y + gen.standard_normal(y.shape) * NOISE
    return y, c


def identify_like_the_main_job(y, c, c_nominal, *, window=5.0, skip=20.0, measurement_noise="auto"):
    L = int(round(window / DT))
    first = int(round(skip / DT))
    n_win = (y.shape[0] - 1 - first) // L
    idx = first + np.arange(n_win)[:, None] * L + np.arange(L + 1)[None, :]
    x = y[idx]
    u = (c[idx[:, :-1]] - c_nominal)[..., None]
    noise = estimate_measurement_noise(x)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        sde = identify_sde(x, DT, u=u, library=Library.polynomial(degree=1), rng=0,
                           measurement_noise=measurement_noise)
    return sde, noise


def main():
    t0 = time.perf_counter()
    model = st.benchmark76.with_tmd()
    n_building = model.n_dof - 1
    print("== 1. Population values (exact ZOH model at 0.01 s, nominal damping, 1e5 N/sqrt(Hz) at every floor)")
    print("   row 1 (dx76/dt) on [x76, v76, xtmd, vtmd]: of the one-step Ito rows (noise-free data) and of the")
    print("   noise-aware rows at lag 2 (the library at the window's middle sample, its noise corrected);")
    print(f"   bias b of the noise estimator from the noise-free signal (true s^2 = {NOISE ** 2:.0e}) on the four sensors")
    print(f"   {'model':<22s} {'top f (Hz)':>10s} {'RMS v76':>8s}  {'Ito rows, lag 1':<30s}  "
          f"{'noise-aware rows, lag 2':<30s}  bias b")
    rows = {}
    for r in (2, 3, 5, 10, 20, None):
        plant = model.plant() if r is None else model.plant(modes=r)
        ito, corrected, bias, var, _ = population(plant)
        f_top = model.without_tmd().frequencies_hz(n_building if r is None else r)[-1]
        label = f"full ({n_building} modes)" if r is None else f"{r} building modes"
        rows[r] = (ito, corrected, bias, var)
        print(f"   {label:<22s} {f_top:10.2f} {np.sqrt(var[1]):8.4f}  [{', '.join(f'{b:6.3f}' for b in ito)}]  "
              f"[{', '.join(f'{b:6.3f}' for b in corrected)}]  [{', '.join(f'{b:8.1e}' for b in bias)}]")
    full_var = rows[None][3][1]
    f5 = model.without_tmd().frequencies_hz(5)[-1]
    print(f"   share of v76's variance from building modes 6-10 ({f5:.1f}-"
          f"{model.without_tmd().frequencies_hz(10)[-1]:.1f} Hz): {(rows[10][3][1] - rows[5][3][1]) / full_var:.1%}; "
          f"above the 20th: {1 - rows[20][3][1] / full_var:.2%}")

    print("\n== 2. A simulated 300 s training run (probe, 1e-4 sensor noise), identified as the main job does")
    found = {}
    for r in (None, 5):
        plant = model.plant() if r is None else model.plant(modes=r)
        y, c = simulate_training(plant, rng=1)
        label = "full model" if r is None else f"{r} building modes"
        for how in ("auto", None):
            sde, noise = identify_like_the_main_job(y, c, plant.c_nominal, measurement_noise=how)
            terms = ", ".join(f"{v:+.3f} {k}" for k, v in sde.drift_terms[0].items()) or "0"
            kind = "noise estimated (auto)" if how == "auto" else "noise-free assumed"
            found[(r, how)] = sde.drift_terms[0].get("x2", 0.0)
            print(f"   {label:<18s} {kind:<23s} lag {sde.lag}: dx76/dt = {terms}")
        print(f"   {'':<18s} noise std estimated {np.array2string(noise.std, precision=2)} (true 1e-4 on each)")

    ito, corr, bias = rows[None][0], rows[None][1], rows[None][2]
    print(f"""
== Finding
   1. The kinematic row is right with the noise-aware rows since issue 23: their population value is
      [{', '.join(f'{b:.3f}' for b in corr)}] (identified on the run: {found[(None, 'auto')]:.3f} x2; with 5 building
      modes {rows[5][1][1]:.3f}, run {found[(5, 'auto')]:.3f}), beside the one-step Ito regression's {ito[1]:.3f} x2 and
      measurement_noise=None's {found[(None, None)]:.3f} x2 on the run. Noise is detected on xtmd and vtmd, so the
      identifier uses lag-2 increments on the library at the window's middle sample. Before issue 23 it used a
      causal quadratic-in-time prediction of the state from the 8 samples (0.08 s) before each window, which
      cannot extrapolate building modes 6-10 (6-28 Hz: {rows[10][3][1] / full_var - rows[5][3][1] / full_var:.1%}
      of v76's variance, but most of its second differences): population 0.054 x1 + 0.602 x2 - 0.056 x3, and
      0.088 x1 + 0.534 x2 - 0.097 x3 on the issue's draw.
   2. The zero noise on v76: the noise estimator assumes increments that are Brownian or
      smooth at the sampling step, so that (2 Var D1 - Var D2) / 6 of the noise-free signal is ~0; the roof
      velocity's modes at 6-30 Hz (w dt ~ 0.4-2) make it {bias[1]:.1e}, 3400 times the true s^2 = {NOISE ** 2:.0e}
      and negative, so the estimate is clipped to 0. For x76 the bias ({bias[0]:.1e}) is about -s^2 (its noise
      is missed too on our draw), for xtmd and vtmd ({bias[2]:.0e}, {bias[3]:.0e}) negligible: their 1e-4 is
      found.
   3. The state [x76, v76, xtmd, vtmd] is not Markov at 0.01 s under this load (higher modes are hidden
      states). Remedies (not built): low-pass the roof sensors below the first few modes before identifying
      (then the noise test sees a smooth signal), or a model with memory (masmpc.varx).""")
    print(f"\nbenchmark wall time {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
