"""The controller registry: kinds declare their keys, the parser validates them from the fields."""

from __future__ import annotations

from dataclasses import fields

import pytest

from scenarios import ScenarioError
from scenarios.controllers import (
    CONTROLLER_KINDS,
    BuildContext,
    Built,
    ControllerKind,
    parse_controller,
    register,
)
from scenarios.controllers.registry import key, kind_keys


def test_the_six_kinds_are_registered():
    assert set(CONTROLLER_KINDS) >= {"passive", "groundhook", "paper_smpc", "lq", "smpc", "clipped_lqg"}
    assert "clipped_lqg" in CONTROLLER_KINDS
    assert CONTROLLER_KINDS["clipped_lqg"].reference
    assert not CONTROLLER_KINDS["lq"].reference


def test_fields_are_the_keys_and_defaults_apply():
    c = parse_controller(0, {"kind": "lq", "rho": 2.0}, n_sensors=4)
    assert c.kind == "lq" and c.label == "lq" and c.rho == 2.0
    assert c.Q == (1.0, 0.0, 0.0, 0.0)
    assert set(kind_keys(type(c))) == {"kind", *(f.name for f in fields(type(c)))}
    s = parse_controller(1, {"kind": "smpc", "label": "smpc_30cm", "stroke_limit": 0.3, "Q": 2}, n_sensors=4)
    assert s.label == "smpc_30cm" and s.stroke_limit == 0.3 and s.Q == (2.0, 2.0, 2.0, 2.0)


@pytest.mark.parametrize(("table", "needle"), [
    ({"kind": "lqq"}, "did you mean 'lq'"),
    ({"kind": "lq", "rhoo": 1}, "controllers[0].rhoo: unknown key for kind 'lq' (did you mean 'rho'?)"),
    ({"kind": "lq", "rho": 0}, "controllers[0].rho: expected a finite number > 0"),
    ({"kind": "lq", "rho": True}, "controllers[0].rho: expected a number"),
    ({"kind": "smpc", "horizon": 2.5}, "controllers[0].horizon: expected an integer"),
    ({"kind": "smpc", "Q": [1, 2]}, "controllers[0].Q: expected a number or 4 numbers"),
    ({"kind": "smpc", "Q": [1, -2, 0, 0]}, "controllers[0].Q[1]: expected a finite number >= 0"),
    ({"kind": "passive", "label": "my ctrl"}, "controllers[0].label"),
    ({"nokind": 1}, "controllers[0]: expected a table with a 'kind'"),
])
def test_bad_keys_name_the_key_expected_and_received(table, needle):
    with pytest.raises(ScenarioError) as err:
        parse_controller(0, table, n_sensors=4)
    assert needle in str(err.value)


def test_a_new_kind_is_one_class():
    @register
    class Constant(ControllerKind):
        name = "test_constant_kind"
        c: float = key(1.0, unit="N s/m", minimum=0.0)

        def build(self, ctx: BuildContext) -> Built:
            from scenarios.controllers import PassiveDamping

            return Built(PassiveDamping("ctrl", self.c))

    try:
        k = parse_controller(0, {"kind": "test_constant_kind", "c": 5.0}, n_sensors=4)
        assert k.build(None).component.c == 5.0
        with pytest.raises(ValueError, match="registered twice"):
            register(Constant)
    finally:
        del CONTROLLER_KINDS["test_constant_kind"]
