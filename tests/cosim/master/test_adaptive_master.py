"""AdaptiveMaster on in-process units with exact answers: event location (a spring-mass that
is clamped when it reaches a threshold), coupling-error control (a mass and a spring in two
units), the interface iteration and the root finders.

The units integrate their own equations exactly over a step with the inputs held, so every
difference from the closed-form solution is the master's coupling error.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from drainage_model.cosim.event_location import locate_crossing, locate_flip
from drainage_model.cosim.event_master import AdaptiveMaster, Threshold
from drainage_model.cosim.fmi_master import Component, JacobiMaster
from drainage_model.cosim.interface_loop import solve_interface

OMEGA = 2.0  # rad/s
X0 = 1.0  # m


class PyUnit:
    """The unit protocol of the masters, in Python: values in a dict, state = a copy."""

    outputs: list[str] = []
    dependencies: dict[str, tuple[str, ...]] = {}
    kinds: dict[str, str] = {}

    def __init__(self, name: str):
        self.name = name
        self.messages: list[str] = []
        self.error_logged = False
        self.v: dict = {}
        self.t = 0.0

    def setup(self, t0: float) -> None:
        self.t = t0

    def exit_initialization(self) -> None:
        pass

    def kind(self, name: str) -> str:
        return self.kinds[name]

    def get(self, names):
        return [self.read(n) for n in names]

    def read(self, name):
        return self.v[name]

    def set(self, values) -> None:
        self.v.update(values)

    def do_step(self, t: float, h: float) -> None:
        assert abs(t - self.t) <= 1e-9 * max(1.0, abs(t))
        self.advance(h)
        self.t = t + h

    def get_state(self):
        return (self.t, dict(self.v))

    def set_state(self, state) -> None:
        self.t, v = state
        self.v = dict(v)

    def free_state(self, state) -> None:
        pass

    def close(self) -> None:
        pass


class ClampedOscillator(PyUnit):
    """x'' = -OMEGA^2 x, exact rotation over a step; frozen while ``clamped``."""

    outputs = ["x", "v"]
    dependencies = {"x": (), "v": ()}
    kinds = {"x": "Real", "v": "Real", "clamped": "Boolean"}

    def __init__(self, name):
        super().__init__(name)
        self.v = {"x": X0, "v": 0.0, "clamped": False}

    def advance(self, h):
        if self.v["clamped"]:
            self.v["v"] = 0.0
            return
        x, v = self.v["x"], self.v["v"]
        c, s = math.cos(OMEGA * h), math.sin(OMEGA * h)
        self.v["x"], self.v["v"] = x * c + v / OMEGA * s, -x * OMEGA * s + v * c


class Sensor(PyUnit):
    """``stop`` = latched or x <= LEVEL (direct feedthrough), latched in doStep."""

    outputs = ["stop"]
    dependencies = {"stop": ("x",)}
    kinds = {"x": "Real", "stop": "Boolean"}
    level = 0.3

    def __init__(self, name):
        super().__init__(name)
        self.v = {"x": X0, "latched": False}

    def read(self, name):
        return bool(self.v["latched"] or self.v["x"] <= self.level)

    def advance(self, h):
        self.v["latched"] = self.read("stop")


CLAMP = [("osc.x", "sensor.x"), ("sensor.stop", "osc.clamped")]
T_STAR = math.acos(Sensor.level / X0) / OMEGA  # x0 cos(w t*) = level, first crossing


def _clamp_components():
    return [Component("osc", ClampedOscillator), Component("sensor", Sensor)]


@pytest.mark.parametrize("events", [(), (Threshold("osc.x", Sensor.level, -1),)],
                         ids=["boolean-bisection", "threshold-illinois"])
def test_event_is_located_to_the_tolerance(events):
    """The clamp acts at the crossing: x stays at the level (within |v| times the event
    tolerance), the event time within the tolerance of t* = acos(level/x0)/omega; Jacobi
    (h = 0.1 s) clamps two steps late, far below the level."""
    tol = 1e-8
    with AdaptiveMaster(_clamp_components(), CLAMP, events=events,
                        event_tolerance=tol) as m:
        res = m.run(2.0, 0.1)
        located = list(m.events)
    assert len(located) == 1 and abs(located[0] - T_STAR) <= tol
    vmax = X0 * OMEGA
    assert abs(res["osc.x"][-1] - Sensor.level) <= vmax * tol
    assert res["osc.x"].min() >= Sensor.level - vmax * tol
    with JacobiMaster(_clamp_components(), CLAMP) as m:
        jac = m.run(2.0, 0.1)
    assert Sensor.level - jac["osc.x"][-1] > 0.1  # the lag the event location removes


class Mass(PyUnit):
    """m x'' = F with F held: exact over a step."""

    outputs = ["x"]
    dependencies = {"x": ()}
    kinds = {"x": "Real", "F": "Real"}

    def __init__(self, name):
        super().__init__(name)
        self.v = {"x": X0, "u": 0.0, "F": 0.0}

    def advance(self, h):
        a = self.v["F"]  # m = 1 kg
        self.v["x"] += self.v["u"] * h + 0.5 * a * h * h
        self.v["u"] += a * h


class Spring(PyUnit):
    """F = -k x, k = OMEGA^2 N/m (direct feedthrough, no state)."""

    outputs = ["F"]
    dependencies = {"F": ("x",)}
    kinds = {"x": "Real", "F": "Real"}

    def __init__(self, name):
        super().__init__(name)
        self.v = {"x": 0.0}

    def read(self, name):
        return -OMEGA**2 * self.v["x"]

    def advance(self, h):
        pass


SPRING_MASS = [("mass.x", "spring.x"), ("spring.F", "mass.F")]
T_END = 3.0


def _oscillator_error(master_cls, **kwargs) -> tuple[float, dict]:
    comps = [Component("mass", Mass), Component("spring", Spring)]
    with master_cls(comps, SPRING_MASS, **kwargs) as m:
        res = m.run(T_END, 0.1)
        stats = dict(getattr(m, "stats", {}))
    exact = X0 * np.cos(OMEGA * res["time"])
    return float(np.max(np.abs(res["mass.x"] - exact))), stats


@pytest.mark.parametrize("hold", ["zero", "extrapolated"])
def test_coupling_error_follows_the_tolerance(hold):
    """Split spring-mass: the force is held over each step. A step is accepted when the force
    at its end differs from its extrapolation (zero hold: the held value; extrapolated hold:
    ``u0 + s u0'``) by at most ``tol`` times its scale k x0, so the held force is within about
    ``tol k x0`` of the true one and the position error stays below ``tol x0 omega T``
    (Duhamel: |dx| <= T max|dF| / (m omega)). The error is first order in the tolerance (10x
    smaller tolerance: at least 5x smaller error) and far below Jacobi's at the same
    communication step."""
    jacobi, _ = _oscillator_error(JacobiMaster)
    errors, steps = {}, {}
    for tol in (1e-2, 1e-3):
        err, stats = _oscillator_error(AdaptiveMaster, tolerance=tol, hold=hold)
        errors[tol], steps[tol] = err, stats["accepted"]
        assert err <= tol * X0 * OMEGA * T_END, (tol, err, stats)
        assert stats["rejected"] >= 1  # the control acted
    assert errors[1e-3] < errors[1e-2] / 5
    assert errors[1e-2] < jacobi / 10
    if hold == "extrapolated":
        # the extrapolated mean is exact for a linear signal: second-order coupling, so the
        # steps grow as 1/sqrt(tol) (zero hold: 1/tol; measured 199 vs 4829 at 1e-3)
        assert steps[1e-3] < 3.5 * steps[1e-2]
    else:
        assert steps[1e-3] > 7 * steps[1e-2]


def test_step_doubling_also_controls_the_error():
    err, stats = _oscillator_error(AdaptiveMaster, tolerance=1e-3, error_estimate="doubling")
    jacobi, _ = _oscillator_error(JacobiMaster)
    assert err < jacobi / 10 and stats["rejected"] >= 1


def test_algebraic_loop_with_gain_above_one_is_solved_by_newton():
    """u1 = 1 + 2 u2 and u2 = 3 - u1 (loop gain -2: fixed-point iteration diverges); the
    solution u1 = 7/3, u2 = 2/3 is found by Newton with the finite-difference Jacobian."""
    a, b = ("a", "u1"), ("b", "u2")

    def evaluate(u):
        return {a: 1.0 + 2.0 * u[b], b: 3.0 - u[a]}

    u, _count, method = solve_interface(evaluate, {a: 0.0, b: 0.0}, [a, b], {a: 1.0, b: 1.0})
    assert method == "newton"
    assert abs(u[a] - 7 / 3) <= 1e-9 and abs(u[b] - 2 / 3) <= 1e-9


def test_root_finders():
    root = math.sqrt(0.3)
    b, trials = locate_crossing(lambda s: s * s - 0.3, 1.0, -0.3, 0.7, 1e-12)
    assert root <= b <= root + 1e-12 and trials <= 20
    b, trials = locate_flip(lambda s: s >= root, 1.0, 1e-9)
    assert root <= b <= root + 1e-9 and trials <= 30
    with pytest.raises(ValueError, match="no crossing"):
        locate_crossing(lambda s: s, 1.0, 0.5, 1.0, 1e-6)


@pytest.mark.parametrize("kwargs,match", [
    ({"tolerance": 0.0}, "tolerance = 0.0 must be > 0"),
    ({"event_tolerance": -1.0}, "event_tolerance = -1.0 s must be > 0"),
    ({"error_estimate": "magic"}, "error_estimate = 'magic' must be one of"),
])
def test_bad_options_are_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        AdaptiveMaster(_clamp_components(), CLAMP, **kwargs)


def test_ssp_systems_give_the_spring_set_point_as_threshold():
    from pathlib import Path

    from drainage_model.cosim.fmi_support import NEVER
    from drainage_model.cosim.ssp_master import thresholds
    from drainage_model.cosim.ssp_run import SystemDescription

    def desc(stop_force):
        params = {} if stop_force is None else {"stop_force": ("Real", stop_force, "N")}
        return SystemDescription(
            Path("x.ssp"), "SystemStructure.ssd", "S", "default",
            {"contact": "resources/SoftContactDrainage.fmu",
             "spring": "resources/CantileverSpring.fmu"}, {},
            [("contact", "hydrodynamic_force", "spring", "hydrodynamic_force")],
            {"contact": {}, "spring": params}, 0.0, 1.0, None)

    assert thresholds(desc(150e-6)) == [Threshold("contact.hydrodynamic_force", 150e-6)]
    assert thresholds(desc(NEVER)) == [] and thresholds(desc(None)) == []


def test_iterated_steps_keep_a_stiffly_coupled_oscillator_bounded():
    """Split spring-mass at omega h = 1 and 2 with the step forced (no error control): the
    explicit (extrapolated) hold is unstable (amplitude grows more than 100-fold within
    30 s), the iterated hold w = (F(t) + F(t + h; w)) / 2 -- Newton on the Jacobian from
    perturbed steps from the saved state -- is the trapezoidal rule on a linear system, which
    keeps the energy: the amplitude stays x0 (to 1e-6; the Newton tolerance is 1e-9 relative)."""
    for h in (0.5, 1.0):
        amplitude = {}
        for iterate in (False, True):
            comps = [Component("mass", Mass), Component("spring", Spring)]
            with AdaptiveMaster(comps, SPRING_MASS, tolerance=1e3, min_step=h,
                                iterate=iterate) as m:
                res = m.run(30.0, h)
                stats = dict(m.stats)
            amplitude[iterate] = float(np.max(np.abs(res["mass.x"])))
        assert amplitude[False] > 100 * X0
        assert abs(amplitude[True] - X0) <= 1e-6 * X0
        assert stats["step_iterations"] >= 1
