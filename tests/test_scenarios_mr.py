"""The MR damper in scenario files: ``[damper] kind = "mr"`` (scenarios.damper) wired into every TMD run."""

from __future__ import annotations

import numpy as np
import pytest
from tower20_scenario import CONTROLLERS, DAMPER, MR_TOWER, parse_tower

import scenarios as scn
from scenarios.cli import main
from scenarios.damper import IdealDamper, MRDamperKind
from scenarios.errors import ScenarioError
from structures.mr_damper import MRDamperParameters


# --------------------------------------------------------------------------- the [damper] table
def test_damper_table_parses_the_mr_keys():
    sc = parse_tower(MR_TOWER + """
[damper]
kind = "mr"
design_stroke = 0.2
force_ratio = 3
scaled = false
v_max = 1.5
step = 1e-4
[damper.parameters]
eta = 100.0
beta = -100.0
""" + CONTROLLERS)
    assert sc.damper == MRDamperKind(design_stroke=0.2, force_ratio=3.0, scaled=False,
                                     parameters=(("eta", 100.0), ("beta", -100.0)), v_max=1.5, step=1e-4)
    base = sc.damper.base_parameters()
    assert (base.eta, base.beta, base.k0) == (100.0, -100.0, MRDamperParameters.spencer1997().k0)
    assert sc.with_keys({"damper.design_stroke": 0.3}).damper.design_stroke == 0.3
    assert parse_tower(MR_TOWER + CONTROLLERS.split("[[controllers]]\nkind = \"mr_voltage\"")[0]).damper == IdealDamper()
    # built in Python: the same checks
    with pytest.raises(ScenarioError, match=r"damper.design_stroke: expected a finite number > 0 m, got -1"):
        MRDamperKind(design_stroke=-1)
    with pytest.raises(ScenarioError, match=r"damper.step: expected a divisor of simulation.dt = 0.02 s, got 0.003"):
        sc.replace(damper=MRDamperKind(step=3e-3))
    # a divisor so small that a run would take hours (2e7 internal steps per master step) is refused too
    with pytest.raises(ScenarioError, match=r"damper.step: expected at least simulation.dt / 100000 = 2e-07 s"):
        sc.replace(damper=MRDamperKind(step=1e-9))
    with pytest.raises(ScenarioError, match=r"damper: expected a damper kind .*, got str"):
        sc.replace(damper="mr")


_FILE = r"\(scenario .*tower20mr.toml\)"


@pytest.mark.parametrize("damper, match", [
    ('kind = "magneto"', r"damper.kind: expected one of ideal, mr, got 'magneto'"),
    ('kind = "ideal"\ndesign_stroke = 0.1', r"damper.design_stroke: unknown key; expected one of \(none\) "
                                              r"\(kind 'ideal'\)"),
    ('kind = "mr"\nstroke = 0.1', r"damper.stroke: unknown key \(did you mean 'design_stroke'\?\); expected one of design_stroke, "
                                           r"force_ratio, scaled, parameters, v_max, step, identified \(kind 'mr'\)"),
    ('kind = "mr"\ndesign_stroke = -0.1', r"damper.design_stroke: expected a finite number > 0 m, got -0.1"),
    ('kind = "mr"\nv_max = "high"', r"damper.v_max: expected a finite number > 0 V, got 'high'"),
    ('kind = "mr"\nv_max = 3.0', r"damper.v_max: expected at most the damper's u_max = 2.25 V, got 3.0"),
    ('kind = "mr"\nstep = 3e-3', r"damper.step: expected a divisor of simulation.dt = 0.02 s, got 0.003"),
    ('kind = "mr"\nscaled = 1', r"damper.scaled: expected true or false, got 1"),
    ('kind = "mr"\nparameters = 3', r"damper.parameters: expected a table of name = value \(SI\), got 3"),
    ('kind = "mr"\nparameters = {etta = 3.0}', r"damper.parameters.etta: unknown parameter \(did you mean 'eta'\?\)"),
    ('kind = "mr"\nparameters = {eta = -1.0}', r"damper.parameters.eta = -1.0: not a valid MR damper: "
                                                r"MRDamperParameters.eta must be positive"),
    ('kind = "mr"\nparameters = {eta = true}', r"damper.parameters.eta: expected a finite number \(SI units\), "
                                                r"got True"),
])
def test_bad_damper_keys_are_refused_naming_the_key_and_value(damper, match):
    with pytest.raises(ScenarioError, match=match + ".*" + _FILE):
        parse_tower(MR_TOWER + "[damper]\n" + damper + "\n" + CONTROLLERS)


def test_controllers_and_connections_the_mr_damper_does_not_support_are_refused():
    with pytest.raises(ScenarioError, match=r"controllers\[1\].kind: the kind 'paper_smpc' needs an identified model .* "
                                            r"not supported with \[damper\] kind = 'mr' \(use passive.*got 'paper_smpc'.*" + _FILE):
        parse_tower(MR_TOWER + DAMPER + '[[controllers]]\nkind = "passive"\n[[controllers]]\nkind = "paper_smpc"\n')
    lq = '[[controllers]]\nkind = "passive"\n[[controllers]]\nkind = "lq"\n'
    with pytest.raises(ScenarioError, match=r"controllers\[1\].kind: 'lq' through the MR damper needs damper.identified "
                                            r"= true .* and training.commissioning > 0"):
        parse_tower(MR_TOWER + DAMPER + lq)
    long = MR_TOWER.replace("[training]\nduration = 60.0\n", "[training]\nduration = 600.0\n")  # lq's orders need it
    with pytest.raises(ScenarioError, match=r"training.commissioning: 'lq' through the MR damper designs and gates on the "
                                            r"damping range the damper realises.* expected a duration > 0 s \(e.g. 120\), "
                                            r"got 0.0"):
        parse_tower(long + DAMPER + "identified = true\n" + lq)
    commissioned = long.replace("duration = 600.0\n", "duration = 600.0\ncommissioning = 60.0\n")
    assert parse_tower(commissioned + DAMPER + "identified = true\n" + lq).training.commissioning == 60.0
    # the ideal dashpot applies the damping commanded: nothing to commission
    with pytest.raises(ScenarioError, match=r"training.commissioning: measures the range a device with a load cell "
                                            r"realises .* the damper kind 'ideal' applies the damping commanded: expected "
                                            r"0, got 60.0"):
        parse_tower(commissioned + lq)
    # nor one too short to hold both bounds (20 holds of 0.5 s at least), checked before any run
    with pytest.raises(ScenarioError, match=r"training.commissioning: expected at least 20 holds of "
                                            r"training.probe_hold = 0.5 s \(10 s\), got 3.0"):
        parse_tower(commissioned.replace("commissioning = 60.0", "commissioning = 3.0") + DAMPER + "identified = true\n"
                    + lq)
    # nor without a controller that uses it
    with pytest.raises(ScenarioError, match=r"training.commissioning: measures the damping range for the identified "
                                            r"controllers \(lq, smpc\), and the scenario lists none; expected 0, got 60.0"):
        parse_tower(commissioned + DAMPER + CONTROLLERS)
    with pytest.raises(ScenarioError, match=r"controllers\[0\].kind: 'mr_voltage' commands an MR damper's voltage: "
                                            r"expected \[damper\] kind = 'mr', got 'ideal'.*" + _FILE):
        parse_tower(MR_TOWER + '[[controllers]]\nkind = "mr_voltage"\n')
    with pytest.raises(ScenarioError, match=r"controllers\[0\].voltage: expected at most the damper's u_max = 2.25 V, "
                                            r"got 3.0"):
        parse_tower(MR_TOWER + DAMPER + '[[controllers]]\nkind = "mr_voltage"\nvoltage = 3.0\n')
    wiring = '[[components]]\nname = "lag"\nfmu = "lag.fmu"\n[[connections]]\nfrom = "lag.y"\nto = "plant.c_cmd"\n'
    with pytest.raises(ScenarioError, match=r"connections\[0\].to: with \[damper\] kind = 'mr' the MR damper drives "
                                            r"plant.f_a .* got 'plant.c_cmd'.*" + _FILE):
        parse_tower(MR_TOWER + DAMPER + CONTROLLERS + wiring)
    named = wiring.replace('"lag"', '"law"').replace("lag.y", "law.y").replace("plant.c_cmd", "sensors.x[1]")
    with pytest.raises(ScenarioError, match=r"components\[0\].name: with \[damper\] kind = 'mr' the runs have the "
                                            r"components 'mr' .* got 'law'.*" + _FILE):
        parse_tower(MR_TOWER + DAMPER + CONTROLLERS + named)


def test_ssp_export_of_an_mr_scenario_is_refused_before_the_run(tmp_path):
    sc = parse_tower(MR_TOWER + DAMPER + CONTROLLERS)
    with pytest.raises(ScenarioError, match=r"ssp: writing the runs of a scenario with \[damper\] kind = 'mr'"):
        scn.run_scenario(sc, tmp_path / "out", ssp=True)
    assert not (tmp_path / "out").exists()


def test_kinds_listing_names_the_damper_kinds_and_their_keys(capsys):
    assert main(["scenarios", "--kinds"]) == 0
    out = capsys.readouterr().out
    assert "damper kinds ([damper] kind = ..., default ideal):" in out
    assert "keys: design_stroke, force_ratio, scaled, parameters, v_max, step, identified" in out
    assert "mr_voltage" in out and "clipped-optimal" in out


def test_commissioning_measures_the_range_the_mr_damper_realises_at_its_bounds(tmp_path):
    # 60 s of random holds at the damping bounds through the MR damper behind the clipped-optimal law: the
    # equivalent damping realised at each bound, inside the TMD's [0, 3 c_nominal] and narrower than it
    from scenarios.assembly import assemble
    from scenarios.commissioning import commission
    from scenarios.fmu_cache import FMURequest, export_fmus
    from scenarios.training_stage import training_load_kind

    sc = parse_tower(MR_TOWER + DAMPER + CONTROLLERS)
    a = assemble(sc)
    fmus = export_fmus(FMURequest(a, cache=tmp_path / "cache")).fmus
    lines = []
    got = commission(sc, a, fmus, load_kind=training_load_kind(sc), seconds=60.0,
                     seed=np.random.SeedSequence(1), log=lines.append)
    p = a.building.plant
    assert got.measured and got.c_nominal == p.c_nominal
    # measured on this tower: 0.65 and 1.96 x tuned. 0 V still dissipates (the viscous and yield parts), and full
    # voltage falls short of 3 x tuned (the damper is sized to twice the tuned force at its design stroke)
    assert p.c_min < got.c_min < p.c_nominal < got.c_max < p.c_max
    assert "commissioning: 60 s of random holds at the damping bounds: the device realised" in lines[0]
    # the same seed, the same range; the ideal dashpot has nothing to commission (lq trained and deployed in the
    # commissioned range: tests/acceptance/test_mr_lq_in_commissioned_range.py)
    again = commission(sc, a, fmus, load_kind=training_load_kind(sc), seconds=60.0, seed=np.random.SeedSequence(1))
    assert again == got
    ideal = parse_tower(MR_TOWER + CONTROLLERS.split("[[controllers]]\nkind = \"mr_voltage\"")[0])
    with pytest.raises(ScenarioError, match=r"training.commissioning: the damper kind 'ideal' has no measured force"):
        commission(ideal, a, fmus, load_kind=training_load_kind(ideal), seconds=60.0, seed=np.random.SeedSequence(1))

