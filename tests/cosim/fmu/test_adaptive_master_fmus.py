"""AdaptiveMaster on the three FMUs (DriveMotor -> SoftContactDrainage -> CantileverSpring ->
DriveMotor): the constant-force run without the coupling lag, and constant velocity.

Tolerance of the constant-force test: the master locates the force crossing to an event
bracket of ``1e-6 h`` = 1e-7 s at h = 0.1 s; a stop shifted by dt moves the trajectory by
about ``0.08 dt`` relative (the Jacobi lag test measures error/lag = 0.08 1/s), i.e. 1e-8. The
direct reference stops within 1e-9 s of the crossing and integrates the same intervals, so the
remaining difference is that shift; 1e-6 leaves a factor 100 for the solver's restart at the
slightly different stop instant, and is 100x inside the issue's target (1e-4; Jacobi: 2e-2).
"""

from __future__ import annotations

import numpy as np
from fmu_helpers import COARSE, DRAINAGE_OUTPUTS, DirectDrainage, drainage_values, max_rel_diff

from drainage_model.cosim.direct_reference import constant_force_reference
from drainage_model.cosim.event_master import AdaptiveMaster, Threshold
from drainage_model.cosim.fmi_master import Component, communication_points
from drainage_model.cosim.fmi_support import NEVER

STOP_FORCE = 150e-6  # N
CONNECTIONS = [
    ("motor.drive_velocity", "drainage.drive_velocity"),
    ("motor.motor_stop", "drainage.motor_stop"),
    ("drainage.hydrodynamic_force", "spring.hydrodynamic_force"),
    ("spring.stop_request", "motor.stop_request"),
]


def _components(fmus, stop_force):
    return [Component("motor", fmus["DriveMotor"], {"velocity": 62e-9}),
            Component("drainage", fmus["SoftContactDrainage"], COARSE),
            Component("spring", fmus["CantileverSpring"],
                      {"spring_constant": 165.3, "stop_force": stop_force})]


def test_constant_force_without_the_coupling_lag(fmus):
    h, stop = 0.1, 60.0
    grid = communication_points(0.0, stop, h)
    t_stop, ref = constant_force_reference(drainage_values(COARSE), grid, STOP_FORCE,
                                           DRAINAGE_OUTPUTS)
    with AdaptiveMaster(_components(fmus, STOP_FORCE), CONNECTIONS,
                        events=[Threshold("drainage.hydrodynamic_force", STOP_FORCE)]) as m:
        res = m.run(stop, h)
        events, stats = list(m.events), dict(m.stats)
    err = max(max_rel_diff(res["drainage." + n], ref[n])
              for n in ("central_gap", "hydrodynamic_force"))
    print(f"adaptive master, constant force, h = {h} s: error {err:.3g}, event at "
          f"{events}, reference stop {t_stop!r} s, {stats}")
    assert len(events) == 1 and abs(events[0] - t_stop) <= 1e-6 * h + 1e-9
    assert err <= 1e-6
    # the motor is stopped from the event on, and reported at the next row
    j = int(np.searchsorted(res["time"], events[0]))
    assert not res["motor.motor_stop"][j - 1] and res["motor.motor_stop"][j:].all()


def test_constant_velocity_is_as_exact_as_jacobi(fmus):
    """A constant input has no coupling error: the adaptive master takes the communication
    steps and equals the direct solver driven the same way to the last bits (<= 1e-9)."""
    h = 0.5
    with AdaptiveMaster(_components(fmus, NEVER), CONNECTIONS) as m:
        res = m.run(30.0, h)
        stats = dict(m.stats)
    ref = DirectDrainage(drainage_values(COARSE)).run(res["time"])
    diff = max(max_rel_diff(res["drainage." + n], ref[n]) for n in DRAINAGE_OUTPUTS)
    assert diff <= 1e-9, diff
    assert stats.get("rejected", 0) == 0 and not stats.get("event_trials")


def test_sphere_inertia_is_newtons_second_law_and_rolls_back(slave):
    """SphereInertia with the force held: U = U0 + (F_a - F) t / m and X = U0 t + (F_a - F)
    t^2 / (2 m), exact up to rounding; a saved state replays bit for bit; a bad mass is named."""
    m, u0, fa, f = 0.5, 2e-3, 0.1, 0.3
    s = slave("SphereInertia").start({"mass": m, "initial_velocity": u0, "applied_force": fa})
    s.set(hydrodynamic_force=f)
    t, h = 0.0, 1e-3
    for _ in range(10):
        s.fmu.doStep(t, h)
        t += h
    a = (fa - f) / m
    assert abs(s.get("velocity") - (u0 + a * t)) <= 1e-15
    assert abs(s.get("displacement") - (u0 * t + 0.5 * a * t * t)) <= 1e-17
    state = s.fmu.getFMUState()
    s.fmu.doStep(t, h)
    after = (s.get("velocity"), s.get("displacement"))
    s.fmu.setFMUState(state)
    s.fmu.doStep(t, h)
    assert (s.get("velocity"), s.get("displacement")) == after
    s.fmu.freeFMUState(state)
    bad = slave("SphereInertia", "bad")
    assert bad.start_status({"mass": 0.0}) == 4  # fmi2Fatal
    assert any("mass = 0.0 kg is invalid" in e for e in bad.errors())
