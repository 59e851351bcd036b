"""fmu.FMUComponent importing other tools' FMUs: each FMU's log reaches its own component (and its errors),
FMI 3 array variables are named as unsupported; with our own small C test FMUs. Termination requests are in
``test_fmu_master_stop.py``, SSP content in ``test_fmu_ssp_content.py``."""

import pytest

from fmu import CosimError, FMUComponent, Master, TopologyError

VERSIONS = ("2.0", "3.0")


# ---- log messages reach their own component -----------------------------------------------------
@pytest.mark.parametrize("version", VERSIONS)
def test_each_fmu_log_reaches_its_own_component(c_fmus, version):
    a = FMUComponent("a", c_fmus["chatter", version], parameters={"tag": 1})
    b = FMUComponent("b", c_fmus["chatter", version], parameters={"tag": 2})
    m = Master(0.01)
    m.add(a)
    m.add(b)
    rec = m.run(0.05)
    assert rec.success
    # five steps each; FMI 2 messages are printf-formatted by the importer ("%d" became the tag)
    assert [msg for msg in a.log if "chatter" in msg] == [f"[OK] chatter tag=1 t=0.0{k}0" for k in range(5)]
    assert [msg for msg in b.log if "chatter" in msg] == [f"[OK] chatter tag=2 t=0.0{k}0" for k in range(5)]


@pytest.mark.parametrize("version", VERSIONS)
def test_a_failing_fmu_error_carries_its_own_last_log_messages(c_fmus, version):
    # the failing FMU is added first: its messages reach it, not the component added last
    m = Master(0.01)
    m.add(FMUComponent("b", c_fmus["chatter", version], parameters={"tag": 2, "fail_at": 0.03}))
    m.add(FMUComponent("a", c_fmus["chatter", version], parameters={"tag": 1}))
    with pytest.raises(CosimError) as info:
        m.run(0.1)
    err = info.value
    assert err.component == "b" and err.time == pytest.approx(0.03, abs=1e-12)
    assert "fails tag=2 t=0.030" in err.reason and "model_step failed" in err.reason
    assert "tag=1" not in err.reason
    assert len(err.recording) == 4  # samples at 0, 0.01, 0.02, 0.03


# ---- an FMU that asks to terminate ends the run normally ----------------------------------------


# ---- FMI 3 array variables are named as unsupported ---------------------------------------------
def test_array_variables_are_named_with_their_shape(c_fmus):
    path = c_fmus["vector_out", "3.0"]
    comp = FMUComponent("v", path)
    m = Master(0.01)
    m.add(comp)
    m.add(FMUComponent("g", c_fmus["gain", "3.0"]))
    for call in (lambda: m.connect("v.y", "g.u"), lambda: m.run(0.02, record=["v.y"]),
                 lambda: FMUComponent("w", path, parameters={"y": 1.0}), lambda: comp.resolve("y[2]")):
        with pytest.raises(TopologyError, match=r"'y' is an FMI 3 array variable \(shape \(3,\)\); "
                                                r"array variables are not supported"):
            call()
    m.connect("v.s", "g.u")  # the scalar variables still work
    assert m.run(0.02, record=["g.y"]).success


# ---- SSP content that was silently ignored is applied or refused by name -------------------------
