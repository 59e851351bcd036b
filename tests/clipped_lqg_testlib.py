"""Test loads and designs shared by the clipped-LQG unit tests and its true-plant acceptance tests."""

import numpy as np
import scipy.signal as ssig

import structures as st
from scenarios.controllers.clipped_lqg import design_clipped_lqg

SENSORS = ("x_76", "v_76", "x_tmd", "v_tmd")
NOISE = 1e-4  # sensor noise std, m and m/s
# Master step of the true-plant runs. The FMU integrates at 0.01 s inside (5 internal steps per exchange); the
# loads are held over 0.05 s, so the "white" noise is flat up to 10 Hz (the first five building modes) and the
# runs cost a fifth of the master's per-exchange overhead of a 0.01 s exchange.
H = 0.05
WARM, T = 300.0, 150.0  # s: stationary warm-up under the passive TMD, evaluated run from t = 0


def across_wind(n, rng, *, amplitude=6e4, f0=0.15, zeta=0.1, coherence_length=100.0):
    """Narrow-band across-wind-like floor forces (N), shape (n, 76), every H s.

    A second-order band-pass ``2 zeta w0 s / (s^2 + 2 zeta w0 s + w0^2)`` at f0 = 0.15 Hz = 0.94 f1 (the
    Strouhal peak of the benchmark's across-wind load) filters white noise whose vertical coherence is
    exp(-dz / 100 m) (Cholesky factor of the floors' correlation). The amplitude gives a bare-building RMS
    roof displacement of 0.14 m on average over the three evaluation draws (0.07-0.23 m per 150 s window;
    checked in test_the_test_loads_meet_their_spec).
    """
    z = np.asarray(st.benchmark76.floor_table()["elevation"], dtype=float)
    chol = np.linalg.cholesky(np.exp(-np.abs(z[:, None] - z[None, :]) / coherence_length))
    w0 = 2 * np.pi * f0
    b, a = ssig.bilinear([2 * zeta * w0, 0.0], [1.0, 2 * zeta * w0, w0 * w0], fs=1 / H)
    return amplitude * ssig.lfilter(b, a, rng.standard_normal((n, z.size)) @ chol.T / np.sqrt(H), axis=0)


def white_floors(n, rng, *, sigma=1e6):
    """Independent white-noise forces at every floor (N), shape (n, 76), held over H."""
    return sigma * rng.standard_normal((n, 76))


def ground_motion(n, rng, *, omega_g=15.6, zeta_g=0.6, omega_f=1.6, zeta_f=0.6, rms=1.0):
    """Stationary Clough-Penzien base acceleration (m/s^2), shape (n,), every H s.

    Kanai-Tajimi filter (omega_g 15.6 rad/s, zeta_g 0.6) followed by the Clough-Penzien high-pass (corner
    1.6 rad/s, 0.6) on white noise, scaled to an RMS of ``rms``; no envelope (a stationary record).
    """
    num = np.polymul([2 * zeta_g * omega_g, omega_g**2], [1.0, 0.0, 0.0])
    den = np.polymul([1.0, 2 * zeta_g * omega_g, omega_g**2], [1.0, 2 * zeta_f * omega_f, omega_f**2])
    b, a = ssig.bilinear(num, den, fs=1 / H)
    x = ssig.lfilter(b, a, rng.standard_normal(n))
    return rms * x / x.std()


LOADS = {"across_wind": across_wind, "white_noise": white_floors}




def make_designs(plant):
    """One design per load, from a 600 s sample drawn independently of the evaluation runs."""
    out = {}
    for name, gen in [*LOADS.items(), ("ground_motion", ground_motion)]:
        sample = gen(int(600 / H), np.random.default_rng(1000))
        out[name] = design_clipped_lqg(plant, load_sample=sample, dt_load=H, control_dt=0.1, sensors=SENSORS,
                                       noise_std=NOISE, weights={"x_76": 1.0, "a_75": 1.0},
                                       ground_motion=name == "ground_motion")
    return out
