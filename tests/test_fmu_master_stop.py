"""fmu.Master when a component asks to terminate (an FMU's terminate request, a Python StopRequest): the run
ends normally at the right sample, with the reason."""

import numpy as np
import pytest

from fmu import FMUComponent, Master, Port, PythonComponent
from fmu.components import StopRequest

VERSIONS = ("2.0", "3.0")


def _stop_system(c_fmus, version, scheme, stop_at, order=None):
    m = Master(0.01, scheme=scheme, order=order)
    m.add(FMUComponent("s", c_fmus["stopper", version], parameters={"stop_at": stop_at}))
    m.add(FMUComponent("c", c_fmus["counter", version]))
    m.connect("s.y", "c.u")
    return m


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("scheme", ["jacobi", "gauss-seidel"])
def test_termination_at_a_step_end_keeps_that_sample(c_fmus, version, scheme):
    m = _stop_system(c_fmus, version, scheme, stop_at=0.05)
    rec = m.run(0.1, record=["s.n", "s.t_reached", "c.n"])
    assert rec.success and rec.error is None
    # 1e-12: t = t0 + k H in float64, a few ulps of 0.05
    np.testing.assert_allclose(rec.time, np.arange(6) * 0.01, rtol=0, atol=1e-12)
    assert rec["s.n"][-1] == 5 and rec["c.n"][-1] == 5  # the last step was completed by both FMUs
    assert rec["s.t_reached"][-1] == pytest.approx(0.05, abs=1e-12)
    assert "component 's' requested termination at t=0.05 s" in rec.message
    assert "stop_at = 0.05 s reached" in rec.message  # the FMU's own log line is the reason
    assert [(r.component, r.time) for r in rec.stops] == [("s", pytest.approx(0.05, abs=1e-12))]


@pytest.mark.parametrize("version", VERSIONS)
def test_termination_inside_a_step_ends_at_its_start(c_fmus, version):
    rec = _stop_system(c_fmus, version, "gauss-seidel", stop_at=0.055).run(0.1, record=["s.n", "c.n"])
    assert rec.success
    assert rec.time[-1] == pytest.approx(0.05, abs=1e-12) and len(rec) == 6
    assert rec["c.n"][-1] == 5  # the partial step from 0.05 is not recorded
    assert "at t=0.055 s" in rec.message


def test_termination_sample_kept_only_on_the_recording_grid(c_fmus):
    rec = _stop_system(c_fmus, "2.0", "jacobi", stop_at=0.05).run(0.1, record=["c.n"], every=0.02)
    assert rec.success
    np.testing.assert_allclose(rec.time, [0.0, 0.02, 0.04], rtol=0, atol=1e-12)


def test_components_after_the_stopped_one_finish_the_step(c_fmus):
    # Gauss-Seidel: the counter steps after the stopper in the same macro step and gets its final output
    m = _stop_system(c_fmus, "3.0", "gauss-seidel", stop_at=0.03, order=["s", "c"])
    rec = m.run(0.1, record=["c.n", "c.y", "s.y"])
    assert rec["c.n"][-1] == 3 and rec.time[-1] == pytest.approx(0.03, abs=1e-12)
    m2 = _stop_system(c_fmus, "3.0", "gauss-seidel", stop_at=1.0)  # never reached: a plain run
    rec2 = m2.run(0.1, record=["c.n"])
    assert rec2.success and rec2.message == "" and rec2.stops == () and len(rec2) == 11


def test_a_python_component_can_ask_to_stop():
    class Stopper(PythonComponent):
        outputs = (Port("y"),)

        def do_step(self, t, h):
            if t + h > 0.025:
                raise StopRequest("enough", component=self.name, time=t)

    m = Master(0.01)
    m.add(Stopper("p"))
    rec = m.run(0.1, record=["p.y"])
    assert rec.success and rec.time[-1] == pytest.approx(0.02, abs=1e-12)
    assert "component 'p' requested termination at t=0.02 s: enough" in rec.message
