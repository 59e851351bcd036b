"""Can the damper's path to the roof be measured from service data? (issue 20: a realised-gain guard)

A guard on the *realised* gain of a deployed design needs the passive response its run would have had,
``y - G u``: ``G`` the passive building's path from the damper's departure force ``u = -(c - c_nominal) sv``
(N) to the roof displacement ``x_76`` (m). This bench measures how well a record of the passive TMD plus a
dither (the training's and ``adaptive_lq``'s) determines ``G``.

On one draw of the bench stream (``bench_service.bench_seeds``) it runs the shipped ``benchmark76-acrosswind``
for ``--seconds`` with the passive TMD, ``lq`` (the shipped training) and the passive TMD plus a dither of each
``--dithers`` level (``adaptive_lq`` that never identifies), all on the same load. The true effect of the input
is the difference to the passive run on the same load, so it prints, per dither level:

- the error of ``G`` fitted to that noiseless difference (Steiglitz-McBride, 8 poles, on 0.1 s boxcar samples),
  applied to ``lq``'s input: does a linear time-invariant ``G`` exist at all;
- the most favourable estimate from the record itself: the input's true effect known in shape, one gain ``g``
  on it fitted by least squares to the measured ``x_76`` (``g = 1`` is right), raw and prewhitened by the AR part
  of an ARX(40) and ARX(80) model of the record (a real estimate of ``G`` has 10 or more parameters, not one);
- the dither's share of the roof response, ``rms(x_dither - x_passive) / rms(x_passive)``.

Run ``python bench/bench_damper_path.py [--skip 100] [--seconds 3600] [--dithers 0.3,0.6,1.0]``.
Single-threaded BLAS; about 100 s of simulation per dither level.
"""

from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import tempfile  # noqa: E402

import numpy as np  # noqa: E402
from bench_service import bench_seeds  # noqa: E402
from scipy import signal  # noqa: E402

from scenarios import load as load_scenario  # noqa: E402
from scenarios.controllers import parse_controller  # noqa: E402
from scenarios.run import run_scenario  # noqa: E402

DECIMATE = 10  # master steps (0.01 s) per sample: 0.1 s boxcar means


def _rms(a) -> float:
    return float(np.sqrt(np.mean(np.asarray(a) ** 2)))


def _samples(run, c_nominal: float):
    """``x_76`` and the departure force ``u`` (N) as 0.1 s boxcar means."""
    sv = np.gradient(run.responses.stroke, run.responses.dt)
    u = -(np.asarray(run.damping) - c_nominal) * sv
    n = (u.size // DECIMATE) * DECIMATE
    box = lambda a: a[:n].reshape(-1, DECIMATE).mean(axis=1)  # noqa: E731
    return box(run.responses.displacement[:, 75]), box(u)


def _lagged(y, u, na: int, nb: int):
    """Least squares of ``y_t`` on ``y_{t-1..t-na}`` and ``u_{t..t-nb+1}``: (a, b) with a[0] = 1."""
    s = max(na, nb)
    cols = [y[s - i:y.size - i] for i in range(1, na + 1)] + [u[s - j:u.size - j] for j in range(nb)]
    th, *_ = np.linalg.lstsq(np.column_stack(cols), y[s:], rcond=None)
    return np.r_[1.0, -th[:na]], th[na:]


def steiglitz_mcbride(u, y, *, n_poles: int = 8, iterations: int = 30):
    """Output-error model ``y = B / F u`` (``n_poles`` poles, ``n_poles + 1`` zeros) by Steiglitz-McBride."""
    F = np.r_[1.0, np.zeros(n_poles)]
    for _ in range(iterations):
        F, B = _lagged(signal.lfilter([1.0], F, y), signal.lfilter([1.0], F, u), n_poles, n_poles + 1)
    return B, F


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--skip", type=int, default=100, help="bench-stream draws to skip")
    ap.add_argument("--seconds", type=float, default=3600.0)
    ap.add_argument("--dithers", default="0.3,0.6,1.0")
    a = ap.parse_args()
    seed = bench_seeds(1, skip=a.skip)[0]
    dithers = [float(x) for x in a.dithers.split(",")]
    tables = [{"kind": "passive"}, {"kind": "lq"}] + [
        {"kind": "adaptive_lq", "label": f"dither{i}", "dither": d, "window": 1e6, "min_data": 1e6, "refit_every": 1e6}
        for i, d in enumerate(dithers)]
    ctrls = tuple(parse_controller(i, t, n_sensors=4) for i, t in enumerate(tables))
    sc = load_scenario("benchmark76-acrosswind").replace(seed=seed, controllers=ctrls, duration=a.seconds)
    print(f"bench draw {a.skip + 1} (seed {seed}), {a.seconds:g} s after the warm-up", flush=True)
    with tempfile.TemporaryDirectory() as out:
        res = run_scenario(sc, out, write=False)
    c_nominal = float(np.median(res.runs["passive"].damping))
    yp, _ = _samples(res.runs["passive"], c_nominal)
    yl, ul = _samples(res.runs["lq"], c_nominal)
    d_lq = yl - yp
    print(f"lq over passive {_rms(yl) / _rms(yp):.3f}; lq's input moves the roof by {_rms(d_lq) / _rms(yp):.3f} of "
          "the passive RMS")
    for i, dither in enumerate(dithers):
        yd, ud = _samples(res.runs[f"dither{i}"], c_nominal)
        B, F = steiglitz_mcbride(ud, yd - yp)
        fit = _rms(signal.lfilter(B, F, ul) - d_lq) / _rms(d_lq)
        shape = yd - yp
        gains = []
        for na in (0, 40, 80):
            w = _lagged(yd, ud, na, na)[0] if na else np.r_[1.0]
            fs, fy = signal.lfilter(w, [1.0], shape), signal.lfilter(w, [1.0], yd)
            gains.append(float(fs @ fy / (fs @ fs)))
        print(f"dither {dither:g}: its share of the roof response {_rms(yd - yp) / _rms(yp):.4f}; G fitted to the "
              f"noiseless difference, applied to lq: error {fit:.3f} of the true effect; one gain on the true shape "
              f"from the record: raw {gains[0]:.2f}, prewhitened AR(40) {gains[1]:.2f}, AR(80) {gains[2]:.2f} (1 is right)", flush=True)


if __name__ == "__main__":
    main()
