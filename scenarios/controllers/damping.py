"""Damping controllers and sensors as co-simulation components for :class:`fmu.Master`.

Every controller outputs the damping command ``c_cmd`` (N s/m) that the plant FMU clips to its bounds
(connect ``"ctrl.c_cmd" -> "plant.c_cmd"``). Controllers that use measurements read them from input
ports named after the plant's outputs (``v_76``, ``v_tmd``, ...), normally through a :class:`Sensors`
component that adds noise and dead time.

* :class:`DampingController`: their base (the command once per instant, the switch-on at the end of the
  warm-up); a new damping controller derives from it and implements ``command(t)``.
* :class:`PassiveDamping`: a constant damping (the passive TMD at its tuned value, or a bound).
* :class:`GroundhookDamping`: on-off velocity-based groundhook, the classical semi-active TMD law (Koo,
  Setareh & Murray, J. Struct. Eng. 130 (2004) 1390; Setareh, J. Sound Vib. 255 (2002) 1): maximum damping
  when the TMD's absolute velocity and its velocity relative to the floor have the same sign, minimum
  otherwise.
* :class:`RandomDampingProbe`: random levels held for a while, the excitation of a training run.
* :class:`SMPCDamping`: :class:`masmpc.SMPC` on an identified SDE of measured states; the command is the
  nominal damping plus the SDE's control input.
* :class:`Sensors` (from :mod:`scenarios.sensors`, here for the old import path): the sensors' errors.

Controllers compute their command from the inputs of the same instant (direct feedthrough), once per
instant: the master's Gauss-Seidel order or a plant whose measured outputs do not depend on ``c_cmd``
(displacements and velocities do not) resolves it without an algebraic loop.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from fmu import Port, PythonComponent

from ..errors import ScenarioError
from ..sensors import Sensors

__all__ = ["DampingController", "GroundhookDamping", "PassiveDamping", "RandomDampingProbe", "SMPCDamping", "Sensors"]


def _finite(value, name: str, *, minimum: float | None = None) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ScenarioError(f"{name}: expected a number, got {value!r}") from None
    if not math.isfinite(v) or (minimum is not None and v < minimum):
        bound = "" if minimum is None else f" >= {minimum:g}"
        raise ScenarioError(f"{name}: expected a finite number{bound}, got {value!r}")
    return v


def _damping_range(c_min, c_max) -> tuple[float, float]:
    lo, hi = _finite(c_min, "c_min", minimum=0.0), _finite(c_max, "c_max", minimum=0.0)
    if hi < lo:
        raise ScenarioError(f"c_max: expected >= c_min = {lo:g} N s/m, got {hi:g}")
    return lo, hi


def _rng(seed) -> np.random.Generator:
    return seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)


#: What a controller does after a failed sensor it cannot do without, or a non-finite command of its law.
_PASSIVE = "passive (c_before) for the rest of the run"


class DampingController(PythonComponent):
    """Base of the damping controllers: a component whose output ``c_cmd`` (N s/m) is computed once per instant.

    A subclass implements :meth:`command` (the damping at instant ``t`` from the input ports ``self.u``) and,
    as needed, the hooks :meth:`reset` (restore the initial state before a run), :meth:`observe` (see the
    inputs before the switch-on) and :meth:`undo` (forget the last command before it is redone).

    * **Once per instant.** The master may call ``compute_outputs`` several times per instant (its
      Gauss-Seidel iterations); the command is recomputed only when the instant or the input values change,
      and when the same instant comes again with new inputs :meth:`undo` runs first, so a controller with a
      state (an SMPC's warm start, a filter, a history) does not advance twice. The inputs are direct
      feedthrough of ``c_cmd``; a controller without inputs outputs its command of ``t + h`` after each step.
    * **Switch-on at the end of the warm-up.** :meth:`switch_on` makes it command a given damping (the
      passive TMD's) until ``t_on`` and its own law from then on; before ``t_on`` it receives its inputs
      through :meth:`observe`, so a controller with memory starts with a full history (the main job's
      stationary warm-up).
    * **Never a non-finite command.** A law whose command is NaN or infinite (or raises an ArithmeticError: its
      numbers overflowed) makes the controller command ``c_before`` (the passive damping) for the rest of the
      run, recorded in :attr:`faults` as a detection on ``c_cmd``, as after a failed sensor
      (:mod:`scenarios.faults`): a long run goes on passive instead of failing or feeding NaN to the plant.
    * **Own sampling.** A controller with its own interval sets ``period`` (s); :meth:`on_grid` tells its
      sampling instants ``t0 + k period`` (``t0`` the start of the run, kept by :meth:`initialize`).

    Parameters
    ----------
    name : str
        Component name (``"ctrl"`` in a run).
    inputs : sequence of fmu.Port
        Input ports (sensor signals), each a direct feedthrough of ``c_cmd``.
    step : float, optional
        Own step of the component, s (default the master's).
    """

    outputs = (Port("c_cmd", unit="N.s/m"),)
    period: float | None = None

    def __init__(self, name, *, inputs=(), step=None):
        ft = {"c_cmd": tuple(p.name for p in inputs)} if inputs else {}
        super().__init__(name, step=step, inputs=tuple(inputs), feedthrough=ft)
        self._t_done = None
        self._t_on = -math.inf
        self._c_before = 0.0
        self._guard = None
        self._faults: list[tuple[float, str, str, str]] = []
        self._failed = False

    def switch_on(self, t_on: float, c_before: float) -> None:
        """Command ``c_before`` (N s/m, e.g. the passive TMD's damping) until ``t_on`` (s), then this law.

        Before ``t_on`` the controller still receives its inputs through :meth:`observe`, so a controller
        with memory starts with a full history (the main job's stationary warm-up).
        """
        self._t_on = float(t_on)
        self._c_before = _finite(c_before, "c_before", minimum=0.0)

    def guard(self, flat_steps: int) -> None:
        """Watch the inputs from the switch-on (:class:`scenarios.faults.SensorGuard`): after a non-finite reading,
        or one unchanged for ``flat_steps`` master steps, the controller goes on without that signal if
        :meth:`on_fault` says it can, else commands ``c_before`` (the passive TMD's damping) for the rest of the
        run; :attr:`faults` says what was detected and done."""
        from ..faults import SensorGuard

        names = tuple(ch for p in self.inputs for ch in p.channel_names())
        self._guard = SensorGuard(names, int(flat_steps)) if names else None
        self._guarded = tuple((p.name, p.size is not None) for p in self.inputs)

    def on_fault(self, fault: tuple[float, str, str]) -> str | None:
        """A watched signal failed (``fault = (t, signal, what)``): what the controller does without it (a short
        description; it must no longer read that signal), or None to fall back to ``c_before`` for the rest
        of the run (the default)."""
        return None

    @property
    def faults(self) -> list[tuple[float, str, str, str]]:
        """The last run's detections ``(t, signal, what, action)`` (empty without a guard)."""
        return list(self._faults)

    @property
    def t_on(self) -> float:
        """The switch-on time, s (-inf until :meth:`switch_on` is called: the law commands from the start)."""
        return self._t_on

    @property
    def c_before(self) -> float:
        """The damping commanded before the switch-on, N s/m (0 until :meth:`switch_on` is called)."""
        return self._c_before

    def is_on(self, t: float) -> bool:
        """Whether the controller's own law commands at ``t`` (s): from the switch-on time on."""
        return t >= self._t_on - 1e-9

    def on_grid(self, t: float) -> bool:
        """Whether ``t`` (s) is one of the controller's sampling instants ``t0 + k period`` (within 1e-6 of a
        period; ``t0`` the start of the run)."""
        k = (t - self._t0) / self.period
        return abs(k - round(k)) < 1e-6

    def initialize(self, t):
        self._t_done = None
        self._t0 = t
        self._faults: list[tuple[float, str, str, str]] = []
        self._failed = False  # a sensor failed and the controller could not go on: c_before from then on
        if self._guard is not None:
            self._guard.reset()
        self.reset(t)
        if not self.inputs:
            self.y["c_cmd"] = self._command(t)

    def observe(self, t: float) -> None:  # noqa: B027 -- optional hook
        """See the inputs of instant ``t`` before the switch-on (the same instant may come again)."""

    def _command(self, t: float) -> float:
        if self.is_on(t):
            if self._guard is not None and not self._failed:
                hit = self._guard.check(t, self._readings())
                if hit is not None:
                    action = self.on_fault(hit)
                    self._failed = action is None
                    self._faults.append((*hit, _PASSIVE if action is None else action))
            if self._failed:
                return self._c_before  # a sensor (or the law) failed: the passive damping, never its reading
            try:
                c = float(self.command(t))
            except ArithmeticError as exc:  # an overflow in the law's numbers
                c, what = math.nan, f"{type(exc).__name__} in the law ({exc})"
            else:
                what = f"non-finite command {c!r}"
            if not math.isfinite(c):  # never to the plant: the passive damping for the rest of the run, reported
                self._failed = True
                self._faults.append((t, "c_cmd", what, _PASSIVE))
                return self._c_before
            return c
        self.observe(t)
        return self._c_before

    def _readings(self) -> list[float]:
        out: list[float] = []
        for name, vector in self._guarded:
            v = self.u[name]
            if vector:
                out.extend(v)
            else:
                out.append(v)
        return out

    def reset(self, t):  # noqa: B027 -- optional hook
        """Restore the initial state before a run."""

    def command(self, t: float) -> float:
        """The damping command at ``t`` (s), N s/m, from the inputs ``self.u`` of that instant."""
        raise NotImplementedError

    def _key(self, t):
        return (t, tuple(float(self.u[p.name]) for p in self.inputs))

    def compute_outputs(self, t):
        key = self._key(t)
        if self._t_done != key:
            if self._t_done is not None and self._t_done[0] == t:
                self.undo(t)  # the same instant with new inputs: forget the previous solve
            self.y["c_cmd"] = self._command(t)
            self._t_done = key

    def undo(self, t):  # noqa: B027 -- optional hook
        """Forget the effect of the last :meth:`command` call (it is about to be redone at t)."""

    def do_step(self, t, h):
        if not self.inputs:
            self.y["c_cmd"] = self._command(t + h)


class PassiveDamping(DampingController):
    """A constant damping command.

    Parameters
    ----------
    name : str
    c : float
        Damping, N s/m.
    """

    def __init__(self, name: str, c: float, *, step: float | None = None):
        self.c = _finite(c, "c", minimum=0.0)
        super().__init__(name, step=step)

    def command(self, t):
        return self.c


class GroundhookDamping(DampingController):
    """On-off velocity-based groundhook control of a semi-active TMD.

    ``c = c_max`` if ``v_tmd * (v_tmd - v_floor) >= 0`` else ``c_min``: the damper then pushes the TMD
    towards zero absolute velocity (a damper to the "ground"), within what a passive device can do.

    Parameters
    ----------
    name : str
    c_min, c_max : float
        Damping bounds, N s/m.
    floor : str
        Name of the input port with the floor velocity (m/s), default ``"v_76"``.
    tmd : str
        Name of the input port with the TMD velocity (m/s), default ``"v_tmd"``.
    """

    def __init__(self, name: str, *, c_min: float, c_max: float, floor: str = "v_76", tmd: str = "v_tmd",
                 step: float | None = None):
        self.c_min, self.c_max = _damping_range(c_min, c_max)
        if floor == tmd:
            raise ScenarioError(f"floor, tmd: expected two different port names, got {floor!r} twice")
        self._ports = (floor, tmd)
        super().__init__(name, step=step, inputs=(Port(floor, unit="m/s"), Port(tmd, unit="m/s")))

    def command(self, t):
        v_floor, v_tmd = self.u[self._ports[0]], self.u[self._ports[1]]
        return self.c_max if v_tmd * (v_tmd - v_floor) >= 0.0 else self.c_min


class RandomDampingProbe(DampingController):
    """Random damping levels, uniform in ``[c_min, c_max]``, each held for ``hold`` seconds.

    Parameters
    ----------
    name : str
    c_min, c_max : float
        Range of the levels, N s/m.
    hold : float
        Holding time of a level, s (> 0).
    seed : int or numpy.random.Generator, optional
        The levels are drawn from it; a run restarts the sequence from the seed when given as an int.
    bounds_only : bool
        Each level is ``c_min`` or ``c_max`` with probability 1/2 instead (a commissioning run of a device's
        bounds, :mod:`scenarios.commissioning`).
    """

    def __init__(self, name: str, *, c_min: float, c_max: float, hold: float, seed=None,
                 step: float | None = None, bounds_only: bool = False):
        self.c_min, self.c_max = _damping_range(c_min, c_max)
        self.bounds_only = bool(bounds_only)
        self.hold = _finite(hold, "hold")
        if self.hold <= 0:
            raise ScenarioError(f"hold: expected a holding time > 0 s, got {hold!r}")
        self._seed = seed
        self._levels: list[float] = []
        super().__init__(name, step=step)

    def reset(self, t):
        self._gen = _rng(self._seed)
        self._levels = []

    def command(self, t):
        k = int(math.floor((t - self._t0) / self.hold + 1e-9))
        while len(self._levels) <= k:
            if self.bounds_only:
                self._levels.append(self.c_max if self._gen.random() < 0.5 else self.c_min)
            else:
                self._levels.append(float(self._gen.uniform(self.c_min, self.c_max)))
        return self._levels[k]


class SMPCDamping(DampingController):
    """Stochastic MPC of the damping on an identified SDE of measured states.

    The SDE's states are the input ports ``states`` (in that order, the order used in training) and its
    single control input is the departure of the damping from ``c_nominal``: ``c_cmd = c_nominal + u``.

    Parameters
    ----------
    name : str
    controller : masmpc.SMPC
        The controller. It solves at the instants ``k * controller.dt`` (s, a multiple of the master's step)
        and the command is held in between, so a slow controller runs beside a fast plant and wind.
    states : sequence of str
        Input port names, one per SDE state (e.g. ``("x_76", "v_76", "x_tmd", "v_tmd")``), SI units.
    c_nominal : float
        Damping at u = 0, N s/m.
    reference : array_like, shape (m,), optional
        Set point of the states; default zero (the structure at rest).

    Attributes
    ----------
    steps : list of masmpc.SMPCStep
        The solution of every control instant of the last run (for diagnostics).
    """

    def __init__(self, name: str, controller, *, states: Sequence[str], c_nominal: float, reference=None):
        for attr in ("step", "dt", "m", "q", "reset", "get_state", "set_state"):
            if not hasattr(controller, attr):
                raise ScenarioError(f"controller: expected a masmpc.SMPC, got {type(controller).__name__}")
        states = tuple(states)
        if len(states) != controller.m or len(set(states)) != len(states):
            raise ScenarioError(f"states: expected {controller.m} distinct port names (the SDE's states), got "
                                f"{states!r}")
        if controller.q != 1:
            raise ScenarioError(f"controller: expected an SDE with one control input (the damping), got "
                                f"{controller.q}")
        self.controller = controller
        self.c_nominal = _finite(c_nominal, "c_nominal", minimum=0.0)
        ref = np.zeros(controller.m) if reference is None else np.asarray(reference, dtype=float)
        if ref.shape != (controller.m,) or not np.all(np.isfinite(ref)):
            raise ScenarioError(f"reference: expected {controller.m} finite values, got {np.shape(reference)}")
        self.reference = ref
        self._states = states
        self.steps: list = []
        self.period = float(controller.dt)
        super().__init__(name, inputs=tuple(Port(s) for s in states))

    def reset(self, t):
        self.controller.reset()
        self.steps = []
        self._snapshot = None
        self._held = self.c_nominal
        self._solved_at = None

    def undo(self, t):
        if self._snapshot is not None and self._solved_at == t:
            self.controller.set_state(self._snapshot)
            self.steps.pop()
            self._held = self._held_before

    def command(self, t):
        if not self.on_grid(t):
            return self._held
        self._snapshot, self._held_before, self._solved_at = self.controller.get_state(), self._held, t
        x = np.array([self.u[s] for s in self._states])
        out = self.controller.step(x, self.reference)
        self.steps.append(out)
        self._held = self.c_nominal + float(out.u[0])
        return self._held
