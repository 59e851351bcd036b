"""fmpy's process-wide FMI 2 logger after a Master run (issue 22): fmpy's native logger proxy keeps one target
for the whole process, and the master points it at its own dispatcher; after the run an FMU that fmpy
simulates on its own must still have its messages printed (fmpy's default), not swallowed."""

import fmpy
import pytest

from fmu import FMUComponent, Master


def _simulate_failing(path):
    """fmpy's own simulate_fmu of the chatter FMU failing at its third step (it logs 'fails ...' as an error)."""
    with pytest.raises(Exception, match="(?i)fmi2DoStep|doStep|status"):
        fmpy.simulate_fmu(str(path), stop_time=0.05, step_size=0.01, output_interval=0.01,
                          start_values={"fail_at": 0.02, "tag": 7})


def test_fmpy_prints_an_fmus_error_after_a_master_run(c_fmus, capfd):
    path = c_fmus["chatter", "2.0"]
    comp = FMUComponent("a", path, parameters={"tag": 1})
    m = Master(0.01)
    m.add(comp)
    assert m.run(0.03).success
    assert any("chatter tag=1" in msg for msg in comp.log)  # the master's own routing still works
    capfd.readouterr()
    _simulate_failing(path)
    out = capfd.readouterr().out
    # fmpy's default printer: "[ERROR] <message>", formatted (the tag of this simulation, not the master's)
    assert "[ERROR] fails tag=7 t=0.020" in out
    assert "tag=1" not in out


def test_the_master_routes_its_fmus_logs_after_fmpy_ran_one(c_fmus):
    # restoring fmpy's target must not break the routing of the next run (each instantiation sets it again)
    path = c_fmus["chatter", "2.0"]
    _simulate_failing(path)
    comp = FMUComponent("b", path, parameters={"tag": 3})
    m = Master(0.01)
    m.add(comp)
    assert m.run(0.03).success
    assert [msg for msg in comp.log if "chatter" in msg] == [f"[OK] chatter tag=3 t=0.0{k}0" for k in range(3)]
