"""The stepping object's contract: exact landing, discontinuities, state round trip, volume."""

from __future__ import annotations

import dataclasses as dc

import numpy as np
import pytest
from scipy.integrate import simpson

from drainage_model.scenario.parameters import Scenario
from drainage_model.solver.stepper import DrainageSolver

BASE = Scenario.default()


def scenario(model="rigid", nodes=120, rtol=1e-7, **coating):
    s = BASE
    return dc.replace(s, coating=dc.replace(s.coating, model=model, **coating),
                      numerics=dc.replace(s.numerics, radial_nodes=nodes, rtol=rtol))


@pytest.fixture(params=["rigid", "half_space", "layered"])
def model(request):
    return request.param


def test_advance_to_lands_exactly(model):
    sol = DrainageSolver(scenario(model))
    for k in range(1, 8):
        t = 0.7 * k  # communication points t0 + k dt, never accumulated
        sol.advance_to(t)
        assert sol.t == t
        o = sol.outputs()
        assert o.time == t and np.isfinite(o.central_gap) and o.hydrodynamic_force > 0


def test_state_round_trip_is_bit_identical(model):
    sol = DrainageSolver(scenario(model))
    sol.advance_to(10.0)
    state = sol.get_state()
    sol.advance_to(15.0)
    sol.set_drive_velocity(-30e-9)
    sol.advance_to(20.0)
    first = sol.outputs()
    p_first = sol.pressure
    sol.set_state(state)
    assert sol.t == 10.0
    sol.advance_to(15.0)
    sol.set_drive_velocity(-30e-9)
    sol.advance_to(20.0)
    assert sol.outputs() == first
    assert np.array_equal(sol.pressure, p_first)
    # a fresh solver restored from the state continues identically as well
    other = DrainageSolver(scenario(model))
    other.set_state({k: v.copy() for k, v in state.items()})
    other.advance_to(15.0)
    other.set_drive_velocity(-30e-9)
    other.advance_to(20.0)
    assert other.outputs() == first


def test_state_from_another_grid_is_refused():
    a = DrainageSolver(scenario(nodes=100))
    b = DrainageSolver(scenario(nodes=120))
    with pytest.raises(ValueError, match="grid"):
        b.set_state(a.get_state())


def test_approach_then_retract_gives_suction_and_no_nan(model):
    sol = DrainageSolver(scenario(model))
    sol.advance_to(20.0)
    f_approach = sol.outputs().hydrodynamic_force
    sol.set_drive_velocity(-62e-9)
    ts = np.linspace(20.0, 50.0, 41)[1:]
    forces = []
    for t in ts:
        sol.advance_to(t)
        forces.append(sol.outputs().hydrodynamic_force)
    forces = np.array(forces)
    assert f_approach > 0
    assert np.all(np.isfinite(forces))
    assert forces[-1] < 0  # retraction pulls fluid in: sub-ambient pressure, attractive force


def test_motor_stop_holds_motor_position(model):
    sol = DrainageSolver(scenario(model))
    sol.advance_to(30.0)
    x = sol.outputs().motor_position
    sol.set_motor_stop(True)
    sol.advance_to(50.0)
    o = sol.outputs()
    assert o.motor_position == x
    assert o.hydrodynamic_force > 0


def test_fluid_volume_is_conserved(model):
    # d/dt int 2 pi r h dr = -(outflow through r_max): compare the film volume change with
    # the time integral of the outer flux (Simpson on the integrator's dense output).
    s = scenario(model, rtol=1e-9)
    s = dc.replace(s, numerics=dc.replace(s.numerics, atol=1e-15))
    sol = DrainageSolver(s)
    t = 50.0 * np.linspace(0.0, 1.0, 2401) ** 3  # clustered at the fast start transient
    ts, P = sol.integrate(50.0, t[1:])
    P = np.vstack([np.zeros(sol.n), P])
    vol = np.array([sol.film_volume(tt, p) for tt, p in zip(t, P, strict=True)])
    q = np.array([sol.outer_flux(tt, p) for tt, p in zip(t, P, strict=True)])
    change = vol[-1] - vol[0]
    inflow = simpson(q, x=t)
    # relative to the volume swept by the approach, pi r_max^2 * (motor travel): the
    # finite-volume scheme conserves exactly, what remains is the time error (rtol 1e-9:
    # measured 1.3e-8 half-space, 6e-9 layered; 1.1e-6 at the default atol 1e-12)
    swept = np.pi * sol.grid.outer_radius**2 * 62e-9 * 50.0
    assert abs(change - inflow) / swept < 1e-7
