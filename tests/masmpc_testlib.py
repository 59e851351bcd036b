"""An identified SDE small enough to build by hand, shared by the SMPC and the sde.json tests."""

import numpy as np

from masmpc import IdentifiedSDE, Library


def oscillator_sde(q: int = 1, *, diffusion_term: str = "1", noise_std=None, rhat_max=None, sigma2=None,
         timings=None) -> IdentifiedSDE:
    """A damped oscillator x1' = x2, x2' = -4 x1 - 0.2 x2 + sum_k u_k with Gamma = diag(0.01, 0.04) times
    ``diffusion_term``, on Library.polynomial(degree=1) for 2 states and ``q`` controls."""
    lib = Library.polynomial(degree=1).bind(2, q)
    names = lib.names
    K = lib.n_terms
    f = np.zeros((2, K))
    f[0, names.index("x2")] = 1.0
    f[1, names.index("x1")] = -4.0
    f[1, names.index("x2")] = -0.2
    for k in range(q):
        f[1, names.index(f"u{k + 1}")] = 1.0
    g = np.zeros((3, K))
    g[0, names.index(diffusion_term)] = 0.01
    g[2, names.index(diffusion_term)] = 0.04
    extra = {k: v for k, v in (("noise_std", noise_std), ("rhat_max", rhat_max), ("sigma2", sigma2),
                               ("timings", timings)) if v is not None}
    return IdentifiedSDE(library=lib, drift_coef=f, drift_std=0.1 * np.abs(f), drift_pip=(f != 0) * 1.0,
                         diffusion_coef=g, diffusion_std=0.1 * np.abs(g), diffusion_pip=(g != 0) * 0.9,
                         pairs=((0, 0), (0, 1), (1, 1)), dt=1e-3, **extra)
