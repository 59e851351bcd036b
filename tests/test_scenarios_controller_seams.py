"""The public seams of the controllers and the gate: scenarios.gate, DampingController, the split clipped LQG."""

import ast
import pathlib

import numpy as np

import scenarios
from fmu import Master, Port, PythonComponent
from scenarios.controllers import DampingController

H = 0.01  # s


def test_old_import_paths_name_the_same_objects():
    from scenarios import gate, training
    from scenarios.controllers import clipped_lqg, clipped_lqg_design, damping

    for name in ("GateDecision", "predicted_ratios", "input_informative", "gate_window"):
        assert getattr(training, name) is getattr(gate, name)
    assert damping._OncePerInstant is damping.DampingController is DampingController
    for name in ("ClippedLQGDesign", "design_clipped_lqg", "reduce_plant", "_discretize", "_riccati"):
        assert getattr(clipped_lqg, name) is getattr(clipped_lqg_design, name)


def _imports(root: pathlib.Path) -> dict[str, set[str]]:
    """Every import between the modules of the package (function-level ones too; TYPE_CHECKING blocks not)."""
    mods = {}
    for f in root.rglob("*.py"):
        parts = list(f.relative_to(root.parent).with_suffix("").parts)
        mods[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = f
    graph = {}
    for mod, f in mods.items():
        pkg = mod if f.name == "__init__.py" else mod.rsplit(".", 1)[0]
        found = set()
        todo = list(ast.parse(f.read_text()).body)
        while todo:
            node = todo.pop()
            if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
                todo.extend(node.orelse)
                continue
            if isinstance(node, ast.ImportFrom):
                base = pkg
                for _ in range(max(node.level - 1, 0)):
                    base = base.rsplit(".", 1)[0]
                name = (f"{base}.{node.module}" if node.module else base) if node.level else node.module
                found |= {n for n in [name, *(f"{name}.{a.name}" for a in node.names)] if n in mods}
            elif isinstance(node, ast.Import):
                found |= {a.name for a in node.names if a.name in mods}
            todo.extend(ast.iter_child_nodes(node))
        graph[mod] = found - {mod}
    return graph


def test_training_gate_and_controllers_import_no_circle():
    graph = _imports(pathlib.Path(scenarios.__file__).parent)
    mine = ["scenarios.training", "scenarios.gate", *sorted(m for m in graph if m.startswith("scenarios.controllers."))]
    for start in mine:
        stack = [(start, (start,))]
        while stack:
            node, path = stack.pop()
            for nxt in graph[node]:
                if nxt.startswith(node + ".") or node.startswith(nxt + "."):
                    continue  # a package and its own submodule: the package's __init__, not a circle of logic
                assert nxt != start, " -> ".join((*path, nxt))
                if nxt not in path and nxt in mine:
                    stack.append((nxt, (*path, nxt)))


class _Counting(DampingController):
    """Commands the input ``x`` every 0.05 s (held in between) and counts its calls."""

    period = 0.05

    def __init__(self):
        super().__init__("ctrl", inputs=(Port("x"),))

    def reset(self, t):
        self.calls, self.seen, self._held = [], [], 0.0

    def observe(self, t):
        self.seen.append(t)

    def command(self, t):
        self.calls.append(t)
        if self.on_grid(t):
            self._held = float(self.u["x"])
        return self._held


class _Ramp(PythonComponent):
    outputs = (Port("x"),)

    def initialize(self, t):
        self.y["x"] = 1.0

    def do_step(self, t, h):
        self.y["x"] = 1.0 + (t + h)


def test_damping_controller_switches_on_and_commands_once_per_instant():
    m = Master(step=H)
    m.add(_Ramp("src"))
    ctrl = _Counting()
    ctrl.switch_on(0.1, 5.0)
    m.add(ctrl)
    m.connect("src.x", "ctrl.x")
    c = m.run(stop_time=0.3, record=["ctrl.c_cmd"], every=H)["ctrl.c_cmd"]
    t = np.round(np.arange(c.size) * H, 10)
    assert ctrl.c_before == 5.0
    np.testing.assert_array_equal(c[t < 0.1 - 1e-9], 5.0)  # the passive damping until the switch-on
    assert len(ctrl.calls) == len(set(ctrl.calls))  # once per instant
    on = t >= 0.1 - 1e-9
    held = 1.0 + np.floor(t[on] / 0.05 + 1e-9) * 0.05  # the input of the last sampling instant
    np.testing.assert_allclose(c[on], held, rtol=1e-12)
    assert ctrl.seen and max(ctrl.seen) < 0.1  # observed before the switch-on only
