"""Base (ground) acceleration a_g in the plant, its state space and the stepper, against closed forms."""

import ast
import pathlib

import numpy as np
import pytest

import structures as st
from structures import StructureError

DT = 0.01  # s, the co-simulation step of the benchmark


def _two_storey(with_tmd: bool) -> st.StructuralModel:
    """2-DOF shear building (1.05 and 2.42 Hz, 2 % Rayleigh), optionally with a 5 t TMD on floor 2."""
    m = st.shear_building([2.0e5, 1.5e5], [2.0e7, 1.5e7], damping=st.RayleighDamping((1, 0.02), (2, 0.02)))
    if not with_tmd:
        return m
    return st.attach_tmd(m, st.SemiActiveTMD.tuned(m, mass=5.0e3), dof=2)


def _closed_form(model: st.StructuralModel, omega: float) -> np.ndarray:
    """Complex amplitude of the relative DOF displacements per unit ground acceleration (m per m/s^2).

    ``(K - omega^2 M + i omega C) X = -M 1``: every DOF, the TMD's too, is a translation along the
    excitation (Chopra, Dynamics of Structures, section 9.4), the damping that of the relative motion.
    """
    M, C, K = model.M, model.C, model.K
    return -np.linalg.solve(K - omega**2 * M + 1j * omega * C, M @ np.ones(model.n_dof))


def _signals(plant: st.Plant, X: np.ndarray, omega: float) -> dict[str, complex]:
    """Output name -> complex amplitude per unit a_g: displacement and velocity relative, acceleration absolute."""
    q = {}
    floors = [i for i in range(X.size) if i != plant.tmd_index]
    for k, i in enumerate(floors):
        s = plant.floor_names[k]
        q[f"x_{s}"], q[f"v_{s}"], q[f"a_{s}"] = X[i], 1j * omega * X[i], -(omega**2) * X[i] + 1.0
    if plant.has_tmd:
        t, f = plant.tmd_index, plant.floor_index
        q["x_tmd"], q["v_tmd"], q["a_tmd"] = X[t], 1j * omega * X[t], -(omega**2) * X[t] + 1.0
        q["stroke"], q["stroke_velocity"] = X[t] - X[f], 1j * omega * (X[t] - X[f])
    return q


@pytest.fixture(scope="module")
def b76_disc(b76_plant) -> st.DiscretePlant:
    return b76_plant.discretize(DT)


FREQS = (0.5, 1.3, 3.0)  # Hz: below the first mode, between the two modes, above the second


@pytest.mark.parametrize("with_tmd", [False, True], ids=["bare", "tmd"])
def test_statespace_transfer_function_equals_closed_form(with_tmd):
    model = _two_storey(with_tmd)
    plant = model.plant()
    ss = plant.to_statespace()  # at the nominal damping: the model's own C
    j = list(ss.input_labels).index("a_g")
    labels = list(ss.output_labels)
    for f in FREQS:
        omega = 2 * np.pi * f
        G = ss.C @ np.linalg.solve(1j * omega * np.eye(ss.nstates) - ss.A, ss.B[:, j]) + ss.D[:, j]
        for name, amp in _signals(plant, _closed_form(model, omega), omega).items():
            # two dense solves of a 4- or 6-state system: round-off, far below the 1e-6
            assert abs(G[labels.index(name)] - amp) <= 1e-9 * abs(amp), (f, name)


@pytest.mark.parametrize("with_tmd", [False, True], ids=["bare", "tmd"])
def test_stepper_stays_on_the_closed_form_harmonic_steady_state(with_tmd):
    """Started on the closed-form steady state, the stepper under a harmonic a_g stays on it.

    The input is held over each step at its mid-step value, scaled by ``1 / sinc(omega dt / 2)``: the
    fundamental of such a staircase is then exactly the harmonic (its Fourier series), and what is
    left are its aliases at ``omega + 2 pi m / dt``, which a structure filters out.
    """
    model = _two_storey(with_tmd)
    plant = model.plant()
    dt = 2e-4  # s; the aliases' share falls with dt^2 (see the tolerances below)
    disc = plant.discretize(dt)
    names = list(_signals(plant, np.zeros(model.n_dof, complex), 1.0))
    for f in FREQS:
        omega = 2 * np.pi * f
        X = _closed_form(model, omega)
        n = int(round(1.0 / (f * dt)))  # one period: started on the steady state, no transient to wait for
        t = np.arange(n + 1) * dt
        amp = 1.0 / np.sinc(omega * dt / (2 * np.pi))  # np.sinc(x) = sin(pi x) / (pi x)
        a_g = np.cos(omega * (t[:-1] + dt / 2)) * amp  # 1 m/s^2
        T = plant.T  # generalised coordinates of the physical steady state (T is I here)
        x0 = np.concatenate([np.linalg.solve(T, X.real), np.linalg.solve(T, (1j * omega * X).real)])
        resp = disc.simulate(np.zeros((n, plant.n_floors)), plant.c_nominal, a_g=a_g, x0=x0)
        got = resp.select(names)
        sig = _signals(plant, X, omega)
        exp = np.column_stack([(sig[nm] * np.exp(1j * omega * t)).real for nm in names])
        err = np.max(np.abs(got - exp), axis=0) / np.max(np.abs(exp), axis=0)
        worst = {k: max((e for nm, e in zip(names, err, strict=True) if nm.startswith(k)), default=0.0)
                 for k in "xvas"}
        # worst over the three frequencies, measured at dt 1e-3 / 5e-4 / 2e-4 s: displacements and
        # stroke 3.8e-9 / 2.4e-10 / 6e-12 (the aliases of orders +m and -m cancel in pairs);
        # velocities 4.0e-5 / 9.9e-6 / 1.6e-6 and absolute accelerations 1.1e-6 / 2.8e-7 / 4.5e-8,
        # the aliases through the velocity, falling with dt^2. The 1e-6 for displacements
        # and accelerations (22x margin here); velocities at 6x their alias level.
        assert worst["x"] < 1e-6 and worst["s"] < 1e-6 and worst["a"] < 1e-6, (f, worst)
        assert worst["v"] < 1e-5, (f, worst)
        # a wrong sign or scale of the ground input would put the response far off the steady state
        assert np.max(np.abs(exp[:, 0])) > 1e-3 / omega**2


def _equivalent_loads(model: st.StructuralModel, plant: st.Plant, a_g: np.ndarray):
    """Floor forces and active force that load the model like the ground acceleration: ``-M 1 a_g``.

    The TMD's share ``-m_d a_g`` acts through the active force pair (``+f_a`` on the TMD, ``-f_a``
    on its floor), whose floor part the floor force cancels.
    """
    inertia = model.M @ np.ones(model.n_dof)  # kg
    floors = [i for i in range(model.n_dof) if i != plant.tmd_index]
    w = -np.outer(a_g, inertia[floors])
    f_a = np.zeros_like(a_g)
    if plant.has_tmd:
        m_d = inertia[plant.tmd_index]
        f_a = -m_d * a_g
        w[:, floors.index(plant.floor_index)] -= m_d * a_g
    return w, f_a


def _rel_rms(a, b):
    """max |a - b| over the RMS of b, per column, worst column."""
    return float(np.max(np.max(np.abs(a - b), axis=0) / np.sqrt(np.mean(b**2, axis=0))))


@pytest.mark.parametrize(("kind", "modes"), [("tmd", None), ("bare", None), ("tmd", 10), ("bare", 6)],
                         ids=["tmd", "bare", "tmd-modes10", "bare-modes6"])
def test_ground_acceleration_equals_equivalent_floor_forces(kind, modes, b76, b76_tmd, b76_disc, rng):
    model = b76_tmd if kind == "tmd" else b76
    plant = model.plant(modes=modes)
    disc = b76_disc if (kind, modes) == ("tmd", None) else plant.discretize(DT)
    n = 2000  # 20 s
    a_g = rng.standard_normal(n)  # 1 m/s^2 RMS white noise
    c = np.where((np.arange(n) // 50) % 2 == 0, plant.c_max, plant.c_min)  # switching (all 0 when bare)
    w, f_a = _equivalent_loads(model, plant, a_g)
    by_ground = disc.simulate(np.zeros((n, plant.n_floors)), c, a_g=a_g)
    by_forces = disc.simulate(w, c, f_a=f_a)

    rel = [nm for nm in plant.output_names if nm[0] in "xv" or nm.startswith("stroke")]
    acc = [nm for nm in plant.output_names if nm.startswith("a_")]
    # relative displacements, velocities and the stroke: one scheme, two input matrices from two
    # matrix exponentials (measured up to 4.2e-12 of the RMS, bare building); the 1e-10
    assert _rel_rms(by_ground.states[1:], by_forces.states[1:]) < 1e-10
    assert _rel_rms(by_ground.select(rel)[1:], by_forces.select(rel)[1:]) < 1e-10
    # absolute = relative + a_g. On the same states only the output equation differs: the ground
    # run's accelerations against the force run's (relative) ones plus a_g (measured up to 5e-15
    # of the RMS; 1e-12 leaves round-off room, a missing or wrong term would be O(1))
    tail = np.append(a_g, a_g[-1])  # outputs at t_k use the inputs of step k
    zeros = np.zeros((n + 1, plant.n_floors))
    w_t, fa_t, c_t = np.vstack([w, w[-1:]]), np.append(f_a, f_a[-1]), np.append(c, c[-1])
    ix = [plant.output_index(nm) for nm in acc]
    absolute = plant.outputs(by_ground.states, zeros, c_t, 0.0, tail)[:, ix]
    relative = plant.outputs(by_ground.states, w_t, c_t, fa_t)[:, ix]
    assert _rel_rms(absolute, relative + tail[:, None]) < 1e-12
    # across the two runs: in physical coordinates the acceleration rows (-M^-1 K, up to 1765 Hz
    # modes) amplify the states' round-off (2.5e-14 of their peak) about 1e6 times: measured 5.6e-9
    # (TMD) and 8.5e-9 (bare) of the RMS, 7e-15 for the truncated plants; 5e-8 bounds that conditioning
    assert _rel_rms(by_ground.select(acc), by_forces.select(acc) + tail[:, None]) < 5e-8
    # step() is the same scheme as simulate()
    x1 = disc.step(np.zeros(plant.n_states), np.zeros(plant.n_floors), c[0], 0.0, a_g[0])
    np.testing.assert_allclose(x1, by_ground.states[1], rtol=1e-12, atol=1e-12 * np.max(np.abs(x1)))
    assert by_ground.ground_acceleration is not None
    np.testing.assert_array_equal(by_ground.ground_acceleration, a_g)


def test_modal_influence_vector_is_the_participation(b76_tmd):
    modes = 10
    plant = b76_tmd.plant(modes=modes)
    bare = b76_tmd.without_tmd()
    gamma = bare.modal.participation[:modes]  # phi' M 1 with the model's sign convention
    # the plant's modes may differ from the model's in sign only; 1e-8: two eigensolvers on one pencil
    np.testing.assert_allclose(np.abs(plant.r[:-1]), np.abs(gamma), rtol=1e-8)
    assert plant.r[-1] == pytest.approx(1.0, rel=1e-12)  # the TMD DOF moves with the ground
    # the kept modes carry 96.5 % of the effective mass (modes.csv): the rest is the feedthrough
    # of a_g into the absolute accelerations, 1 - T r, nonzero under truncation only
    assert 0.9 < np.sum(gamma**2) / bare.total_mass < 1.0
    dg = plant.ground_feedthrough
    a76 = plant.linear_output_names.index("a_76")
    assert dg[a76] == pytest.approx(1.0 - plant.T[75] @ plant.r, rel=1e-12) and dg[a76] != 0.0
    assert not np.any(dg[[plant.linear_output_names.index(n) for n in ("x_76", "v_1", "stroke")]])
    full = b76_tmd.plant()
    np.testing.assert_array_equal(full.r, np.ones(77))
    assert not np.any(full.ground_feedthrough)  # physical coordinates: M^-1 (M 1) = 1 exactly


def test_statespace_has_the_ground_input(b76_plant):
    ss = b76_plant.to_statespace()
    j = list(ss.input_labels).index("a_g")
    assert j == ss.ninputs - 1 and list(ss.input_labels[-2:]) == ["f_a", "a_g"]
    np.testing.assert_array_equal(ss.B[:, j], b76_plant.b_g)
    np.testing.assert_array_equal(ss.B[77:, j], -np.ones(77))
    # a constant ground acceleration moves the building rigidly: no relative static deflection,
    # absolute accelerations equal a_g (DC gain of the a_g column)
    import control

    dc = control.dcgain(ss)[:, j]
    labels = list(ss.output_labels)
    x76, a76 = dc[labels.index("x_76")], dc[labels.index("a_76")]
    # static relative deflection under 1 m/s^2: M 1 / K of a 6.2 s building, ~1 m at the top
    assert 0.1 < -x76 < 10.0
    assert a76 == pytest.approx(1.0, abs=1e-6)  # absolute = relative (zero at DC) + a_g


def test_outputs_take_the_ground_acceleration(b76_plant, rng):
    x = rng.standard_normal(b76_plant.n_states) * 1e-2
    w = 1e5 * rng.standard_normal(76)
    y0 = b76_plant.outputs(x, w, 1e5, 2e3)
    y1 = b76_plant.outputs(x, w, 1e5, 2e3, 0.7)
    acc = [b76_plant.output_index(n) for n in b76_plant.output_names if n.startswith("a_")]
    rest = np.setdiff1d(np.arange(len(y0)), acc)
    # physical coordinates: the ground input reaches the absolute accelerations only through the state
    np.testing.assert_array_equal(y1, y0)
    red = st.benchmark76.with_tmd().plant(modes=6)
    xr = rng.standard_normal(red.n_states) * 1e-2
    z0, z1 = red.outputs(xr, w, 1e5, 0.0), red.outputs(xr, w, 1e5, 0.0, 0.7)
    np.testing.assert_array_equal(z1[rest], z0[rest])
    np.testing.assert_allclose(z1[acc] - z0[acc], 0.7 * red.ground_feedthrough[np.array(acc)], rtol=1e-9,
                               atol=1e-12)  # a linear term added to a sum: its round-off


@pytest.mark.parametrize(("a_g", "match"), [
    (np.array([0.0, 0.0, 0.0, np.nan, 0.0]), "a_g must be finite, got nan at index 3"),
    (np.full(4, 0.1), "a_g must have length 5, got length 4"),
    (np.zeros((5, 1)), "a_g must be 1-D, got an array of shape"),
    (np.inf, "a_g must be finite, got inf at index 0"),
    ("quake", "a_g must be an array of numbers, got 'quake'"),
], ids=["nan", "length", "2d", "inf", "text"])
def test_bad_ground_acceleration_in_simulate(b76_disc, a_g, match):
    disc = b76_disc
    with pytest.raises(StructureError, match=match):
        disc.simulate(np.zeros((5, 76)), 0.0, a_g=a_g)


@pytest.mark.parametrize("bad", [np.nan, np.inf, np.array([0.0, -np.inf])], ids=["nan", "inf", "batch"])
def test_bad_ground_acceleration_in_step(b76_disc, bad):
    x = np.zeros((2, b76_disc.n_states))
    with pytest.raises(StructureError, match=r"a_g must be a finite ground acceleration \(m/s\^2\), got -?(nan|inf)"):
        b76_disc.step(x, np.zeros((2, 76)), 0.0, 0.0, bad)


def test_structures_module_imports_are_acyclic():
    """No sibling module imported inside a function, and the module-level imports form no circle.

    Imports under ``if TYPE_CHECKING`` are for annotations only and do not count.
    """
    pkg = pathlib.Path(st.__file__).parent
    graph, lazy = {}, []
    for path in sorted(pkg.glob("*.py")):
        tree = ast.parse(path.read_text())
        deps = set()
        for node in tree.body:
            if isinstance(node, ast.ImportFrom) and node.level == 1:
                deps |= {node.module} if node.module else {a.name for a in node.names}
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                lazy += [f"{path.stem}.{node.name}" for sub in ast.walk(node)
                         if isinstance(sub, ast.ImportFrom) and sub.level >= 1]
        graph[path.stem] = deps
    assert lazy == []
    done, stack = set(), []

    def visit(mod):
        assert mod not in stack, f"import circle: {' -> '.join([*stack, mod])}"
        if mod in done:
            return
        stack.append(mod)
        for d in graph.get(mod, ()):
            visit(d)
        stack.pop()
        done.add(mod)

    for mod in graph:
        visit(mod)
    assert "model" in graph["tmd"] and "plant" in graph["model"] and "stepper" in graph["plant"]
