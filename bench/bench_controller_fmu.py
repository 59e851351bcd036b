"""The deployed ``lq`` as an FMU (issue 21): its per-step cost in C against the Python component, and the same
commands under fmpy and libcosim on a run's recorded sensor signals.

Run ``python bench/bench_controller_fmu.py [--run-dir DIR] [--repeat 5]``. Without ``--run-dir`` it first runs
the shipped ``benchmark76-acrosswind`` with ``passive`` and ``lq`` only (20 minutes of service training, 60 s
evaluated, ``--ssp``) into a temporary folder. Then:

1. the run's SSP (plant + sensor FMU + controller FMU) is run by :func:`fmu.read_ssp`'s master, recording the
   sensors' outputs (what the controller read) and the controller's command;
2. ``masmpc export-controller`` writes the FMI 2.0 controller; a C driver (compiled here with gcc, it loads the
   FMU's shared library with ``dlopen``) steps it over the recorded signals (``fmi2SetReal`` of the inputs,
   ``fmi2GetReal`` of ``c_cmd``, ``fmi2DoStep`` per master step): the cost per step, best of ``--repeat``, and
   its commands;
3. the Python component (:class:`scenarios.controllers.predictive.PredictorDamping` with the lq law) on the same
   signals in an :class:`fmu.Master` fed by a Python player: its cost is that run's less the same master with the
   player alone (interleaved, best of ``--repeat`` each);
4. libcosim (``libcosimpy``, bench only): a table-player FMU of the recorded signals connected to the controller
   FMU, fixed step; its recorded ``c_cmd``. libcosim reads outputs after every slave's step and transfers them
   after that, so a direct feedthrough acts a step late: the player plays the signals one step ahead.
Printed: us per step of each, their ratio, and the largest difference of each route's commands from the
Python component's (N s/m).
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
import zipfile

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))  # the signal playback of the tests (as bench_master.py)

from controllers_testlib import Playback  # noqa: E402

from fmu import Master, read_ssp  # noqa: E402
from fmu.ssp import SSD_NS  # noqa: E402
from fmu.table_player import export_table_player  # noqa: E402
from scenarios.cli import main as cli  # noqa: E402
from scenarios.controller_export import run_designs  # noqa: E402

DT = 0.01

_DRIVER = r"""
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "fmi2Functions.h"
static void logger(fmi2ComponentEnvironment e, fmi2String n, fmi2Status s, fmi2String c, fmi2String m, ...) {
    va_list ap; va_start(ap, m); vfprintf(stderr, m, ap); fprintf(stderr, "\n"); va_end(ap);
    (void)e; (void)n; (void)s; (void)c;
}
static void *alloc(size_t n, size_t s) { return calloc(n, s); }
/* driver LIB GUID NY N_STEPS DT SIGNALS.f64 OUT.f64 VR_IN.. VR_OUT: steps the FMU over the signals */
int main(int argc, char **argv) {
    void *lib = dlopen(argv[1], RTLD_NOW);
    const char *guid = argv[2];
    int ny = atoi(argv[3]), i;
    long n = atol(argv[4]), k;
    double dt = atof(argv[5]);
    unsigned int vr_in[64], vr_out;
    double *sig = malloc(sizeof(double) * n * ny), *out = malloc(sizeof(double) * n);
    FILE *f = fopen(argv[6], "rb");
    struct timespec t0, t1;
    fmi2CallbackFunctions cb = {logger, alloc, free, NULL, NULL};
    if (!lib || !f || fread(sig, sizeof(double), n * ny, f) != (size_t)(n * ny)) return 2;
    fclose(f);
    for (i = 0; i < ny; i++) vr_in[i] = (unsigned)atoi(argv[8 + i]);
    vr_out = (unsigned)atoi(argv[8 + ny]);
    fmi2InstantiateTYPE *inst = (fmi2InstantiateTYPE *)dlsym(lib, "fmi2Instantiate");
    fmi2SetupExperimentTYPE *setup = (fmi2SetupExperimentTYPE *)dlsym(lib, "fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *enter = (fmi2EnterInitializationModeTYPE *)dlsym(lib, "fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *leave = (fmi2ExitInitializationModeTYPE *)dlsym(lib, "fmi2ExitInitializationMode");
    fmi2SetRealTYPE *set = (fmi2SetRealTYPE *)dlsym(lib, "fmi2SetReal");
    fmi2GetRealTYPE *get = (fmi2GetRealTYPE *)dlsym(lib, "fmi2GetReal");
    fmi2DoStepTYPE *step = (fmi2DoStepTYPE *)dlsym(lib, "fmi2DoStep");
    fmi2FreeInstanceTYPE *release = (fmi2FreeInstanceTYPE *)dlsym(lib, "fmi2FreeInstance");
    fmi2Component c = inst("c", fmi2CoSimulation, guid, "", &cb, fmi2False, fmi2False);
    if (!c || setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) || enter(c) || leave(c)) return 3;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (k = 0; k < n; k++) {
        if (set(c, vr_in, ny, sig + k * ny) || get(c, &vr_out, 1, out + k)) return 4;
        if (k < n - 1 && step(c, k * dt, dt, fmi2True)) return 5;
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    release(c);
    f = fopen(argv[7], "wb");
    fwrite(out, sizeof(double), n, f);
    fclose(f);
    printf("%.9f\n", (t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec));
    return 0;
}
"""


def _run(root: pathlib.Path) -> pathlib.Path:
    text = (ROOT / "scenarios" / "data" / "benchmark76-acrosswind.toml").read_text()
    text = text[:text.index("[[controllers]]")] + '[[controllers]]\nkind = "passive"\n[[controllers]]\nkind = "lq"\n'
    (root / "s.toml").write_text(text.replace("duration = 3600.0", "duration = 1200.0"))
    out = root / "run"
    if cli(["run", str(root / "s.toml"), "--out", str(out), "--duration", "60", "--ssp", "--no-figures",
            "--no-rrd"]) != 0:
        raise SystemExit("the run failed")
    return out


def _signals(run_dir: pathlib.Path, sensors):
    path = run_dir / "ssp" / "lq.ssp"
    m = read_ssp(path)
    stop = float(ET.fromstring(zipfile.ZipFile(path).read("SystemStructure.ssd"))
                 .find(f"{{{SSD_NS}}}DefaultExperiment").get("stopTime"))
    rec = m.run(stop_time=stop, record=["controller.c_cmd", *(f"sensors.{s}" for s in sensors)], every=DT)
    return np.column_stack([rec[f"sensors.{s}"] for s in sensors]), np.asarray(rec["controller.c_cmd"])


def _python(design, signals, repeat: int):
    """The lq component in a master fed by a Python player of ``signals``; (best seconds of the component's own
    share: the run minus the same master with the player alone, interleaved; its commands)."""
    def run(with_component: bool):
        m = Master(step=DT, scheme="jacobi")
        m.add(Playback("src", design.sensors, signals, dt=DT))
        record = []
        if with_component:
            m.add(design.component("py"))
            for s in design.sensors:
                m.connect(f"src.{s}", f"py.{s}")
            record = ["py.c_cmd"]
        t0 = time.perf_counter()
        rec = m.run(stop_time=(len(signals) - 1) * DT, record=record)
        return time.perf_counter() - t0, (np.asarray(rec["py.c_cmd"]) if with_component else None)

    best, base, out = math.inf, math.inf, None
    for _ in range(repeat):
        t, out = run(True)
        best = min(best, t)
        base = min(base, run(False)[0])
    return best - base, out


def _c_driver(fmu: pathlib.Path, signals, tmp: pathlib.Path, repeat: int):
    from fmpy import read_model_description

    from fmu.build import fmi_headers_dir

    exe = tmp / "driver"
    (tmp / "driver.c").write_text(_DRIVER)
    subprocess.run(["gcc", "-O2", "-std=c99", "-D_POSIX_C_SOURCE=200112L", f"-I{fmi_headers_dir('2.0')}",
                    str(tmp / "driver.c"), "-o", str(exe), "-ldl"], check=True)
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = tmp / "unzip"
    zipfile.ZipFile(fmu).extractall(unzip)
    lib = next(unzip.glob("binaries/*/*.so"))
    names = json.loads(zipfile.ZipFile(fmu).read("resources/design.json"))["inputs"]
    np.ascontiguousarray(signals, dtype="<f8").tofile(tmp / "sig.f64")
    best = math.inf
    for _ in range(repeat):
        res = subprocess.run([str(exe), str(lib), md.guid, str(len(names)), str(len(signals)), repr(DT),
                              str(tmp / "sig.f64"), str(tmp / "out.f64"), *(str(vr[n]) for n in names),
                              str(vr["c_cmd"])], capture_output=True, text=True, check=True)
        best = min(best, float(res.stdout))
    return best, np.fromfile(tmp / "out.f64", dtype="<f8")


def _libcosim(fmu: pathlib.Path, names, signals, tmp: pathlib.Path):
    try:
        from libcosimpy.CosimEnums import CosimVariableType
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
        from libcosimpy.CosimSlave import CosimLocalSlave
    except ImportError:
        return None
    log_output_level(CosimLogLevel.ERROR)
    # libcosim's fixed-step algorithm steps every slave, reads the outputs, then transfers them: an input reaches
    # a direct-feedthrough output one step late. The player therefore plays each instant's signals one step
    # ahead (row k + 1 at t_k): what the controller reads at t_k when its c_cmd is observed is then row k.
    lead = np.vstack([signals[1:], signals[-1:]])
    player = export_table_player(tmp / "signals.fmu", names=list(names), table=lead, dt=DT,
                                 model_identifier="signals", description="recorded sensor signals, one step ahead")
    ex = CosimExecution.from_step_size(round(DT * 1e9))
    idx = {"src": ex.add_local_slave(CosimLocalSlave(fmu_path=str(player), instance_name="src")),
           "ctrl": ex.add_local_slave(CosimLocalSlave(fmu_path=str(fmu), instance_name="ctrl"))}

    def vr(name, var):
        return next(v.reference for v in ex.slave_variables(idx[name]) if v.name.decode() == var)

    for n in names:
        ex.connect_real_variables(idx["src"], vr("src", n), idx["ctrl"], vr("ctrl", n))
    n = len(signals)
    obs = CosimObserver.create_time_series(buffer_size=n + 10)
    ex.add_observer(obs)
    obs.start_time_series(idx["ctrl"], vr("ctrl", "c_cmd"), CosimVariableType.REAL)
    if not ex.step(n - 1):
        raise RuntimeError("libcosim step failed")
    _t_ns, steps, values = obs.time_series_real_samples(idx["ctrl"], vr("ctrl", "c_cmd"), from_step=0,
                                                        sample_count=n)
    return np.asarray(steps, dtype=int), np.asarray(values, dtype=float)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run-dir", help="a finished run with an lq and --ssp (default: run one first)")
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        run_dir = pathlib.Path(a.run_dir) if a.run_dir else _run(tmp)
        design = run_designs(run_dir)["lq"]
        signals, ssp_cmd = _signals(run_dir, design.sensors)
        fmu = tmp / "lq.fmu"
        if cli(["export-controller", str(run_dir), "--out", str(fmu)]) != 0:
            raise SystemExit("export-controller failed")
        n = len(signals)
        t_py, py = _python(design, signals, a.repeat)
        t_c, c = _c_driver(fmu, signals, tmp, a.repeat)
        lc = _libcosim(fmu, design.sensors, signals, tmp)
    print(f"lq of order {design.order} on {len(design.sensors)} signals every {design.period:g} s; {n} master steps "
          f"of {DT:g} s (a sample every {round(design.period / DT)}), best of {a.repeat}")
    print(f"  Python component in the master (its share):  {1e6 * t_py / n:8.2f} us/step")
    k = max(1, int(round(design.period / DT)))
    print(f"  controller FMU in C (set + get + doStep):      {1e6 * t_c / n:8.2f} us/step  ({t_py / t_c:.0f}x faster); "
          f"{1e6 * t_c / (n / k):.2f} us per sample of {k} steps (Python {1e6 * t_py / (n / k):.1f} us)")
    print(f"  commands, largest |difference| from the Python component's: C driver "
          f"{np.max(np.abs(c - py)):.3g} N s/m, the SSP's controller {np.max(np.abs(ssp_cmd - py)):.3g} N s/m"
          + ("" if lc is None else f", libcosim {np.max(np.abs(lc[1] - py[lc[0]])):.3g} N s/m "
                                   f"({int(np.sum(lc[1] != py[lc[0]]))} of {lc[0].size} samples, steps "
                                   f"{lc[0][0]}..{lc[0][-1]}, differ)"))
    if lc is None:
        print("  libcosim skipped: pip install libcosimpy==0.0.6 (bench only)")


if __name__ == "__main__":
    main()
