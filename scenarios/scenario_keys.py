"""The dotted keys of a scenario table (``load.mean_speed``, ``controllers.<label>.<key>``,
``components.<name>.<key>``): what :meth:`scenarios.Scenario.with_keys` and :meth:`~scenarios.Scenario.replace`
set in the scenario's TOML table."""

from __future__ import annotations

from .buildings import Benchmark76
from .errors import ScenarioError

__all__ = ["FIELD_KEYS", "legacy_changes", "set_key"]

#: Scenario fields with a single key in the file (what :meth:`Scenario.replace` keeps in its table).
FIELD_KEYS = {"name": "name", "description": "description", "seed": "seed", "source": "building.source",
               "tmd_mass": "tmd.mass", "tmd_rule": "tmd.rule", "tmd_floor": "tmd.floor",
               "duration": "simulation.duration", "skip": "simulation.skip", "warmup": "simulation.warmup",
               "dt": "simulation.dt", "fmi_version": "simulation.fmi_version",
               "max_steps": "simulation.max_steps"}


def set_key(table: dict, dotted: str, value) -> None:
    """Set the dotted key ``dotted`` of the TOML table ``table`` to ``value`` (in place; tables made as needed)."""
    parts = dotted.split(".")
    if value is None and parts == ["simulation", "warmup"]:
        value = "auto"
    if parts[0] == "controllers":
        if len(parts) != 3:
            raise ScenarioError(f"{dotted}: expected controllers.<label>.<key>")
        ctrls = table.get("controllers", [])
        match = [c for c in ctrls if isinstance(c, dict) and c.get("label", c.get("kind")) == parts[1]]
        if len(match) != 1:
            labels = [c.get("label", c.get("kind")) for c in ctrls if isinstance(c, dict)]
            raise ScenarioError(f"{dotted}: expected one of the controller labels {labels}, got {parts[1]!r}")
        match[0][parts[2]] = value
        return
    if parts[0] == "components":  # components.<name>.<key>, e.g. components.lag.parameters.tau
        comps = [c for c in table.get("components", []) if isinstance(c, dict)]
        match = [c for c in comps if c.get("name") == parts[1]] if len(parts) >= 3 else []
        if len(match) != 1:
            raise ScenarioError(f"{dotted}: expected components.<name>.<key> with one of the component names "
                                f"{[c.get('name') for c in comps]}")
        node = match[0]
        for p in parts[2:-1]:
            node = node.setdefault(p, {})
        node[parts[-1]] = value
        return
    node = table
    for p in parts[:-1]:
        node = node.setdefault(p, {})
        if not isinstance(node, dict):
            raise ScenarioError(f"{dotted}: {p!r} is not a table")
    node[parts[-1]] = value


#: The fields of the scenario before building kinds (names :meth:`Scenario.replace` still takes).
_LEGACY_FIELDS = {"tmd_mass": "mass", "tmd_rule": "rule", "tmd_floor": "floor"}


def legacy_changes(sc, changes: dict) -> dict:
    """``replace(source=..., tmd_mass=..., tmd_rule=..., tmd_floor=...)`` as changes of building and tmd."""
    from dataclasses import replace

    out = {k: v for k, v in changes.items() if k != "source" and k not in _LEGACY_FIELDS}
    if "source" in changes:
        if not isinstance(sc.building, Benchmark76):
            raise ScenarioError(f"building.source: only the benchmark76 kind has a source, the building is "
                                f"{sc.building.name!r}")
        out["building"] = Benchmark76(source=changes["source"])
    tmd = {new: changes[old] for old, new in _LEGACY_FIELDS.items() if old in changes}
    if tmd:
        if "mass" in tmd:
            tmd["mass_ratio"] = None
        out["tmd"] = replace(out.get("tmd", sc.tmd), **tmd)
    return out
