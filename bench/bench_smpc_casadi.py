"""masmpc's SMPC core against CasADi + IPOPT on the same sample-average problem, in the same process.

Run ``python bench/bench_smpc_casadi.py`` (needs ``casadi``, which is not a dependency of the package: the
script says so and exits when it is missing). Single-threaded BLAS is forced (the figures are for one core).

The problem is Table 1's Lotka-Volterra case (Eq. 12-13 of the paper): 100 paths, horizon 10 x 0.1 s,
``|u| <= 20``, ``E[X2] >= 10`` at every predicted instant, ``Q = diag(1, 1)``, ``R_u = R_du = 0.5``,
set point ``[100, 20]``, for the true drift and for the SDE identified from the paper's training design.
Both solvers get THE SAME Brownian increments (the ones our controller draws at that instant), the same
Euler-Maruyama substeps, the same warm start and the same last command (for the first increment), so their
optima must agree. CasADi is used as the field uses it: a single-shooting SX graph of the sample average,
built once with the initial state, the last command and the increments as parameters, exact Hessian,
IPOPT at its default tolerance (1e-8); the build is not timed. The states solved from are ``x0 = [60, 50]``
and states along a closed loop of our controller (which also gives realistic warm starts).

Prints, per model and state: the median wall time per solve of both (over repeated solves of the same
problem), the sample-average cost of both solutions evaluated by the same rollout code, their relative
difference, the first commands, and the ratio of times; then the median ratio over all states. Our solver
is the default Gauss-Newton SQP; the previous SLSQP path (``solver="slsqp"``) is timed as well, in the
same process, as the baseline of the speed-up.
"""

from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402

import numpy as np  # noqa: E402

from masmpc import SMPC, identify_sde, systems  # noqa: E402

try:
    import casadi as ca  # noqa: E402
except ImportError:  # pragma: no cover - the bench only
    ca = None

REF = np.array([100.0, 20.0])
KW = dict(dt=0.1, horizon=10, n_paths=100, Q=[1.0, 1.0], R_u=0.5, R_du=0.5, u_bounds=(-20.0, 20.0),
          state_bounds=([-np.inf, 10.0], [np.inf, np.inf]))
REPEATS = 15
#: relative agreement asked of the two optimal costs: IPOPT stops at 1e-8, our SQP at tol = 1e-6 on the
#: scaled cost; both are first-order accurate, so their costs differ by (plan error)^2 ~ 1e-6 relative
COST_RTOL = 1e-5


def _identified(system):
    u = systems.random_probe(200, 1000, 1, amplitude=20.0, hold=50, rng=5)
    x = system.simulate(n_paths=200, n_steps=1000, dt=1e-3, rng=0, u=u)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return identify_sde(x, 1e-3, u=u, rng=0)


# --------------------------------------------------------------------------- the CasADi problem
def _casadi_term(term, x, u):
    """One library term prod |x_i|^e sgn(x_i)^o u_k^c as a CasADi expression (elementwise over paths)."""
    out = 1.0
    for i, (e, o) in enumerate(zip(term.abs_pow, term.sgn_pow, strict=True)):
        if e and o == e % 2:
            out = out * x[i] ** e  # a plain monomial factor
        else:
            if e:
                out = out * ca.fabs(x[i]) ** e
            if o:
                out = out * ca.sign(x[i])
    for k, c in enumerate(term.u_pow):
        if c:
            out = out * u[k] ** c
    return out


def _drift_expr(model, x, u):
    """Drift of the true Lotka-Volterra system or of an IdentifiedSDE, as CasADi expressions per state."""
    if hasattr(model, "library"):
        terms = model.library.terms
        return [sum(float(c) * _casadi_term(terms[k], x, u) for k, c in enumerate(row) if c != 0)
                for row in model.drift_coef]
    p = model.params
    return [p["a"] * x[0] - p["b"] * x[0] * x[1], -p["c"] * x[1] + p["d"] * x[0] * x[1] + u[0]]


class CasadiSAA:
    """The single-shooting sample-average problem as a CasADi NLP solved by IPOPT (built once)."""

    def __init__(self, model, n_sub):
        P, mp, m = KW["n_paths"], KW["horizon"], 2
        n = mp * n_sub
        h = KW["dt"] / n_sub
        U = ca.SX.sym("U", mp)
        x0 = ca.SX.sym("x0", m)
        u_last = ca.SX.sym("u_last")
        W = ca.SX.sym("W", n * P * m)  # the increments, already times the diffusion factor
        X = [ca.repmat(x0[i], P, 1) for i in range(m)]  # one column of paths per state
        Qd = np.asarray(KW["Q"], dtype=float)
        cost = sum(Qd[i] * ca.sumsqr(X[i] - REF[i]) for i in range(m)) / P
        g = []
        step = 0
        for k in range(mp):
            for _ in range(n_sub):
                f = _drift_expr(model, X, [U[k]])
                w = ca.reshape(W[step * P * m:(step + 1) * P * m], m, P).T  # (P, m) like xi[step]
                X = [X[i] + h * f[i] + math.sqrt(h) * w[:, i] for i in range(m)]
                step += 1
            cost += sum(Qd[i] * ca.sumsqr(X[i] - REF[i]) for i in range(m)) / P
            g.append(ca.sum1(X[1]) / P)
        du = U - ca.vertcat(u_last, U[:-1])
        cost += KW["R_u"] * ca.sumsqr(U) + KW["R_du"] * ca.sumsqr(du)
        nlp = {"x": U, "p": ca.vertcat(x0, u_last, W), "f": cost, "g": ca.vertcat(*g)}
        self.solver = ca.nlpsol("saa", "ipopt", nlp, {"ipopt.print_level": 0, "print_time": False,
                                                       "ipopt.sb": "yes"})
        self.n_sub = n_sub

    def solve(self, x0, u_last, xi, warm):
        lo, hi = KW["u_bounds"]
        p = np.concatenate([x0, [u_last], xi.reshape(-1)])
        sol = self.solver(x0=warm, p=p, lbx=lo, ubx=hi, lbg=KW["state_bounds"][0][1], ubg=np.inf)
        return np.asarray(sol["x"]).reshape(-1), float(sol["f"]), self.solver.stats()["success"]


# --------------------------------------------------------------------------- the comparison
def _states(system, model):
    """x0, and states (with the controller's receding-horizon state) along a closed loop of ours."""
    ctrl = SMPC(model, rng=0, **KW)
    picks = (5, 15, 40, 80)
    out = [(system.x0.copy(), ctrl.get_state())]
    x = system.x0.copy()
    plant = np.random.default_rng(1)
    for k in range(1, max(picks) + 1):
        u = ctrl.step(x, REF).u
        x = system.simulate(n_paths=1, n_steps=100, dt=1e-3, u=np.tile(u, (1, 100, 1)), x0=x, rng=plant)[0, -1]
        if k in picks:
            out.append((x.copy(), ctrl.get_state()))
    return out


def _cost_of(ctrl, x, plan, xi, n_sub):
    """Sample-average cost of a plan by the controller's own rollout and objective (same increments)."""
    xs, ss, _ = ctrl._rollout(np.tile(x, (ctrl.n_paths, 1)), plan, xi, n_sub)
    return ctrl._objective(xs, ss, plan, ctrl._reference(REF))[0]


def _time_ours(ctrl, x, state):
    times = []
    for _ in range(REPEATS):
        ctrl.set_state(state)
        step = ctrl.step(x, REF)
        times.append(step.solve_time)
    return float(np.median(times)), step


def compare(name, system, model):
    print(f"\n== {name}: median ms per solve over {REPEATS} solves of the same problem")
    print(f"   {'state':>16s} {'ours':>8s} {'(it)':>5s} {'SLSQP':>8s} {'CasADi':>8s} {'ratio':>6s} "
          f"{'cost ours':>13s} {'cost CasADi':>13s} {'rel diff':>9s} {'u ours':>8s} {'u CasADi':>8s}")
    ours = SMPC(model, rng=0, **KW)
    old = SMPC(model, rng=0, solver="slsqp", **KW)
    solvers: dict[int, CasadiSAA] = {}
    ratios, agree = [], True
    for x, state in _states(system, model):
        t_ours, step = _time_ours(ours, x, state)
        t_old, _ = _time_ours(old, x, state)
        # the increments of this solve: the controller's generator in the saved state
        gen = np.random.default_rng()
        gen.bit_generator.state = state["rng"]
        xi = ours._brownian(gen, ours.horizon * step.substeps, ours.n_paths)
        if step.substeps not in solvers:
            solvers[step.substeps] = CasadiSAA(model, step.substeps)
        cs = solvers[step.substeps]
        plan0 = np.asarray(state["plan"])
        warm = np.clip(np.concatenate([plan0[1:], plan0[-1:]]), -20.0, 20.0).reshape(-1)
        times = []
        for _ in range(REPEATS):
            t0 = time.perf_counter()
            u_ca, f_ca, ok = cs.solve(x, float(state["last"][0]), xi, warm)
            times.append(time.perf_counter() - t0)
        t_ca = float(np.median(times))
        # both plans' costs by the same rollout code (ours), from the same increments
        ours.set_state(state)
        cost_ca = _cost_of(ours, x, u_ca[:, None], xi, step.substeps)
        rel = (step.cost - cost_ca) / abs(cost_ca)
        agree &= bool(abs(rel) <= COST_RTOL) and ok and step.success
        ratios.append(t_ca / t_ours)
        print(f"   [{x[0]:6.1f}, {x[1]:6.1f}] {1e3 * t_ours:7.2f}  {step.n_iter:4d} {1e3 * t_old:7.2f}  "
              f"{1e3 * t_ca:7.2f}  {t_ca / t_ours:5.2f}x {step.cost:13.6f} {cost_ca:13.6f} {rel:9.1e} "
              f"{step.u[0]:8.3f} {u_ca[0]:8.3f}")
        print(f"   {'':16s} (IPOPT's own cost {f_ca:.6f}; IPOPT success {ok}, ours {step.success})")
    print(f"   median speed ratio CasADi / ours: {np.median(ratios):.2f}x (aim >= 2); costs agree to "
          f"{COST_RTOL:g} relative: {agree}")


def main():
    if ca is None:
        print("casadi is not installed: this comparison needs it (pip install casadi); skipped.")
        sys.exit(0)
    t0 = time.perf_counter()
    lv = systems.lotka_volterra()
    compare("Lotka-Volterra, true drift", lv, lv)
    compare("Lotka-Volterra, identified SDE", lv, _identified(lv))
    print(f"\nbenchmark wall time {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
