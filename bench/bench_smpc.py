"""Benchmark of masmpc's stochastic MPC: seconds per control step and closed-loop accuracy.

Run ``python bench/bench_smpc.py``. Single-threaded BLAS is forced (the figures are for one core).
Prints:

1. seconds per control step (median over a closed-loop run) on the paper's two sanity systems with the
   Table 1 settings, for the identified model and for the true one;
2. the same problem solved by SLSQP with finite-difference gradients over the same vectorised rollouts
   (no sensitivities), and with a Python loop over paths as well (how a straightforward implementation
   does it), in the same process: the ratio is what the forward sensitivities and vectorisation buy;
3. closed-loop accuracy: mean distance to the set point over the last 5 s and the largest command;
4. the cost of a state- or control-dependent diffusion against a constant one, per solve: the identified
   Lotka-Volterra SDE with ``Gamma11 += 1e-4 x1`` and ``Gamma22 += 1e-3 u1``, and a 4-state TMD-like SDE
   with a ``u1`` term in ``Gamma24``; through the generated term evaluator (exact Cholesky-factor
   derivatives) and through the protocol only (the factor differentiated by forward differences, all
   perturbations in one call of ``diffusion``). Before the fix, such a diffusion cost 0.4-0.9 s per solve
   on the building's 4-state SDE against 14-18 ms for a constant one (1440 calls of the factor per solve;
   issue 8).
"""

from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import dataclasses  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402

import numpy as np  # noqa: E402
from scipy.optimize import minimize  # noqa: E402

from masmpc import SMPC, IdentifiedSDE, Library, identify_sde, run_closed_loop, systems  # noqa: E402

LV_REF = np.array([100.0, 20.0])
LORENZ_REF = np.array([math.sqrt(72.0), math.sqrt(72.0), 27.0])


def _identified(system, amplitude):
    u = systems.random_probe(200, 1000, 1, amplitude=amplitude, hold=50, rng=5)
    x = system.simulate(n_paths=200, n_steps=1000, dt=1e-3, rng=0, u=u)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return identify_sde(x, 1e-3, u=u, rng=0)


def _cases():
    lv, lorenz = systems.lotka_volterra(), systems.lorenz()
    lv_kw = dict(dt=0.1, horizon=10, n_paths=100, Q=[1.0, 1.0], R_u=0.5, R_du=0.5, u_bounds=(-20.0, 20.0),
                 state_bounds=([-np.inf, 10.0], [np.inf, np.inf]))
    lz_kw = dict(dt=0.01, horizon=10, n_paths=200, Q=1.0, R_u=1e-3, R_du=1e-3, u_bounds=(-100.0, 100.0))
    return [("Lotka-Volterra", lv, _identified(lv, 20.0), lv_kw, LV_REF, 200, 100),
            ("Lorenz", lorenz, _identified(lorenz, 50.0), lz_kw, LORENZ_REF, 300, 10)]


def closed_loop_table(cases):
    print("== 1./3. Closed loop (Table 1 settings), seconds per control step and accuracy")
    print(f"   {'system':<15s} {'model':<10s} {'median':>8s} {'p95':>8s} {'|x - r| last 5 s':>18s} "
          f"{'max |u|':>8s}")
    for name, system, sde, kw, ref, n_steps, sub in cases:
        for label, model in (("identified", sde), ("true", system)):
            ctrl = SMPC(model, rng=0, **kw)
            res = run_closed_loop(system, ctrl, x0=system.x0, n_steps=n_steps, reference=ref, substeps=sub, rng=1)
            tail = int(round(5.0 / kw["dt"]))
            err = np.linalg.norm(res.x[-tail:] - ref, axis=1).mean()
            print(f"   {name:<15s} {label:<10s} {1e3 * np.median(res.solve_time):6.1f}ms "
                  f"{1e3 * np.percentile(res.solve_time, 95):6.1f}ms {err:18.3f} "
                  f"{np.abs(res.u).max():8.2f}")


def _naive_cost(plan, model, x0, xi, kw, ref, loop_paths):
    """Sample-average cost of a plan by plain Euler-Maruyama rollouts (no sensitivities)."""
    dt, mp = kw["dt"], kw["horizon"]
    Q = np.diag(np.broadcast_to(np.asarray(kw["Q"], dtype=float), (x0.shape[0],)))
    S = np.linalg.cholesky(model.diffusion(x0[None], np.zeros((1, 1)))[0])
    R = kw["R_u"]
    if loop_paths:
        total = 0.0
        for p in range(xi.shape[1]):
            x = x0.copy()
            c = 0.0
            for k in range(mp):
                u = np.array([plan[k]])
                c += (x - ref) @ Q @ (x - ref)
                x = x + dt * model.drift(x[None], u[None])[0] + math.sqrt(dt) * S @ xi[k, p]
            total += c + (x - ref) @ Q @ (x - ref)
        cost = total / xi.shape[1]
    else:
        X = np.tile(x0, (xi.shape[1], 1))
        cost = 0.0
        for k in range(mp):
            u = np.full((X.shape[0], 1), plan[k])
            cost += np.einsum("pi,ij,pj->", X - ref, Q, X - ref) / X.shape[0]
            X = X + dt * model.drift(X, u) + math.sqrt(dt) * xi[k] @ S.T
        cost += np.einsum("pi,ij,pj->", X - ref, Q, X - ref) / X.shape[0]
    du = np.diff(np.concatenate([[0.0], plan]))
    return cost + R * plan @ plan + kw["R_du"] * du @ du


def baseline_ratio(cases):
    print("\n== 2. One control step from Table 1's initial state: ours vs SLSQP with finite-difference gradients")
    for name, system, sde, kw, ref, _, _ in cases:
        kw1 = {k: v for k, v in kw.items() if k != "state_bounds"}
        ctrl = SMPC(sde, rng=0, substeps=1, **kw1)
        t0 = time.perf_counter()
        n = 5
        for _ in range(n):
            ctrl.reset()
            ours = ctrl.step(system.x0, ref)
        t_ours = (time.perf_counter() - t0) / n
        xi = np.random.default_rng(0).standard_normal((kw["horizon"], kw["n_paths"], system.n_states))
        lo, hi = kw["u_bounds"]
        for loop_paths in (False, True):
            t0 = time.perf_counter()
            res = minimize(_naive_cost, np.zeros(kw["horizon"]), args=(sde, system.x0, xi, kw1, ref, loop_paths),
                           method="SLSQP", bounds=[(lo, hi)] * kw["horizon"],
                           options={"maxiter": 100, "ftol": 1e-6})
            t_naive = time.perf_counter() - t0
            label = "FD gradients + loop over paths" if loop_paths else "FD gradients, vectorised paths"
            print(f"   {name:<15s} ours {1e3 * t_ours:8.1f} ms ({ours.n_evaluations} rollouts)   {label}: "
                  f"{1e3 * t_naive:9.1f} ms ({res.nfev} cost evaluations)   ratio {t_naive / t_ours:6.1f}x   "
                  f"first command ours {ours.u[0]:8.3f} vs {res.x[0]:8.3f}")


class _ProtocolOnly:
    """A model seen only through the SMPC's protocol (no library terms): the generic path."""

    def __init__(self, sde):
        self._sde = sde
        self.n_states, self.n_controls = sde.n_states, sde.n_controls
        self.constant_diffusion = sde.constant_diffusion

    def drift(self, x, u):
        return self._sde.drift(x, u)

    def drift_and_jacobian(self, x, u):
        return self._sde.drift_and_jacobian(x, u)

    def drift_jacobian(self, x, u):
        return self._sde.drift_jacobian(x, u)

    def diffusion(self, x, u):
        return self._sde.diffusion(x, u)


def _tmd_like(gamma24_u: float):
    """A 4-state SDE like the building's [x_roof, v_roof, x_tmd, v_tmd] model, on the degree-1 library with
    state x control terms: two coupled oscillators, the control acting bilinearly (a damper), and a Gamma24
    with a ``u1`` term of coefficient ``gamma24_u`` (0: a constant diffusion)."""
    lib = Library.polynomial(degree=1, n_states=4, n_controls=1)
    names = lib.names
    drift = {(0, "x2"): 1.0, (1, "x1"): -1.0, (1, "x2"): -0.02, (1, "x3"): 0.05, (2, "x4"): 1.0,
             (3, "x1"): 1.0, (3, "x3"): -1.0, (3, "x4"): -0.1, (3, "x4*u1"): -0.5, (3, "x2*u1"): 0.5,
             (1, "u1"): 0.2, (3, "u1"): -1.0}
    pairs = tuple((i, j) for i in range(4) for j in range(i, 4))
    diff = {((1, 1), "1"): 0.04, ((3, 3), "1"): 0.02, ((1, 3), "1"): 0.01, ((1, 3), "u1"): gamma24_u,
            ((0, 0), "1"): 1e-6, ((2, 2), "1"): 1e-6}
    f = np.zeros((4, lib.n_terms))
    for (i, name), v in drift.items():
        f[i, names.index(name)] = v
    g = np.zeros((len(pairs), lib.n_terms))
    for (pair, name), v in diff.items():
        g[pairs.index(pair), names.index(name)] = v
    z = np.zeros_like
    return IdentifiedSDE(library=lib, drift_coef=f, drift_std=z(f), drift_pip=z(f), diffusion_coef=g,
                         diffusion_std=z(g), diffusion_pip=z(g), pairs=pairs, dt=0.01)


def _interleaved_ms(models, kw, x0, ref, repeats=15):
    """Median ms per solve of the same problem for each model, the models solved in turn (shared load)."""
    ctrls = [SMPC(model, rng=0, **kw) for model in models]
    states = [c.get_state() for c in ctrls]
    times = [[] for _ in models]
    steps = [None] * len(models)
    for _ in range(repeats):
        for i, (c, st) in enumerate(zip(ctrls, states, strict=True)):
            c.set_state(st)
            steps[i] = c.step(x0, ref)
            times[i].append(steps[i].solve_time)
    return [1e3 * float(np.median(t)) for t in times], steps


def diffusion_cost(cases):
    print("\n== 4. State- or control-dependent diffusion vs constant, per solve (the models solved in turn)")
    _, system, sde, kw, ref, _, _ = cases[0]
    names = sde.library.names
    g = sde.diffusion_coef.copy()
    g[sde.pairs.index((0, 0)), names.index("x1")] = 1e-4
    g[sde.pairs.index((1, 1)), names.index("u1")] = 1e-3
    dep = dataclasses.replace(sde, diffusion_coef=g)
    tmd_kw = dict(dt=0.1, horizon=10, n_paths=100, Q=[1.0, 0.1, 0.0, 0.0], R_u=0.1, R_du=0.1,
                  u_bounds=(-1.0, 1.0))
    rows = [("Lotka-Volterra (identified; Gamma11 += 1e-4 x1, Gamma22 += 1e-3 u1), Table 1, from x0",
             sde, dep, kw, system.x0, ref),
            ("4-state TMD-like SDE (Gamma24 = 0.01 + 0.005 u1), horizon 10 x 0.1 s, 100 paths",
             _tmd_like(0.0), _tmd_like(0.005), tmd_kw, np.array([0.3, 0.5, 0.1, -0.5]), np.zeros(4))]
    for title, const, dependent, kw_, x0, r in rows:
        assert const.constant_diffusion and not dependent.constant_diffusion
        (t_c, t_d, t_p), (s_c, s_d, s_p) = _interleaved_ms([const, dependent, _ProtocolOnly(dependent)], kw_, x0, r)
        print(f"   {title}")
        print(f"     constant diffusion                     {t_c:7.2f} ms ({s_c.n_evaluations} rollouts)")
        print(f"     dependent, generated terms (exact dL)  {t_d:7.2f} ms ({s_d.n_evaluations} rollouts)   "
              f"ratio {t_d / t_c:5.2f}x (aim <= 2)")
        print(f"     dependent, protocol only (FD of L)     {t_p:7.2f} ms ({s_p.n_evaluations} rollouts)   "
              f"ratio {t_p / t_c:5.2f}x (a model without library terms: one diffusion call per substep "
              "for all m + q perturbations)")


def main():
    t0 = time.perf_counter()
    cases = _cases()
    closed_loop_table(cases)
    baseline_ratio(cases)
    diffusion_cost(cases)
    print(f"\nbenchmark wall time {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
