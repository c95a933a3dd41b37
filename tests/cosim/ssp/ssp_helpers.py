"""Direct-solver references for the SSP co-simulation tests.

* :func:`ideal_protocol`: :class:`~drainage_model.solver.stepper.DrainageSolver` running the
  protocol
  itself, free of any communication step: constant velocity V from t = 0, and for the
  constant-force protocol the motor stopped exactly at the time t* where F(t*) = F_s (found by
  bisection on the saved solver state to 1e-9 s). Outputs at the engine's rows.
* :func:`replay`: the solver driven with the inputs the drainage FMU actually received in an
  engine run (``result.applied``: drive velocity and motor stop per step, zero-order hold),
  stepped to the same communication points. It must reproduce the engine's drainage outputs to
  round-off: then every difference from :func:`ideal_protocol` is the engine's coupling
  (communication step), not the solver.
"""

from __future__ import annotations

import numpy as np

from drainage_model.cosim.direct_reference import stop_motor_at_force
from drainage_model.cosim.fmi_support import drainage_parameters, drainage_scenario

COMPARED = ("central_gap", "hydrodynamic_force")
OUTPUTS = ("central_gap", "hydrodynamic_force", "spring_deflection", "separation",
           "minimum_gap", "minimum_gap_radius", "central_deformation")


def contact_values(result) -> tuple[dict, float]:
    """The drainage FMU's parameter values in ``result`` (FMU defaults + the bound .ssv) and
    the initial drive velocity it was built with."""
    values = {p["name"]: p["start"] for p in drainage_parameters()}
    bound = result.parameters["contact"]
    values.update({k: v for k, v in bound.items() if k in values})
    return values, float(bound["drive_velocity"])


def _solver(values, velocity):
    from drainage_model.solver.stepper import DrainageSolver

    return DrainageSolver.planned(drainage_scenario(values, velocity))


def _row(solver) -> dict[str, float]:
    o = solver.outputs()
    return {n: getattr(o, n) for n in OUTPUTS}


def _stack(rows) -> dict[str, np.ndarray]:
    return {n: np.array([r[n] for r in rows]) for n in OUTPUTS}


def ideal_protocol(values: dict, velocity: float, times, stop_force: float | None = None
                   ) -> tuple[float | None, dict[str, np.ndarray]]:
    """``(t_star, outputs at times)``; ``t_star`` = exact motor stop (None: never)."""
    solver = _solver(values, velocity)
    rows = []
    t_star = None
    for t in np.asarray(times, dtype=float):
        watching = stop_force is not None and t_star is None
        if watching:
            state, t_prev = solver.get_state(), solver.t
        if t > solver.t:
            solver.advance_to(float(t))
        if watching and solver.outputs().hydrodynamic_force >= stop_force:
            t_star = stop_motor_at_force(solver, state, t_prev, float(t), stop_force, 1e-9)
            if t > solver.t:
                solver.advance_to(float(t))
        rows.append(_row(solver))
    return t_star, _stack(rows)


def replay(result) -> dict[str, np.ndarray]:
    """The solver driven by ``result.applied`` on ``result.time`` (see module docstring)."""
    values, velocity = contact_values(result)
    solver = _solver(values, velocity)
    t = np.asarray(result.time, dtype=float)
    v = result.applied["contact.drive_velocity"]
    stop = result.applied["contact.motor_stop"]
    start = result.start_time
    rows = []
    for k in range(t.size):
        if t[k] == start:
            rows.append(_row(solver))
            continue
        solver.set_drive_velocity(float(v[k]))
        solver.set_motor_stop(bool(stop[k] > 0.5))
        solver.advance_to(float(t[k] - start))
        rows.append(_row(solver))
    return _stack(rows)


def max_rel_diff(a, b) -> float:
    """``max |a - b| / max |b|`` (NaN-free arrays of equal shape)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    assert a.shape == b.shape and np.all(np.isfinite(a)) and np.all(np.isfinite(b))
    scale = float(np.max(np.abs(b)))
    return float(np.max(np.abs(a - b)) / scale) if scale > 0 else float(np.max(np.abs(a - b)))


def difference(result, reference: dict[str, np.ndarray]) -> float:
    """Largest relative difference of the compared outputs (central gap, force)."""
    return max(max_rel_diff(result.variables[f"contact.{n}"], reference[n]) for n in COMPARED)


def fit_order(steps, errors) -> float:
    """Least-squares slope of log(error) against log(step)."""
    return float(np.polyfit(np.log(steps), np.log(errors), 1)[0])


def first_crossing(result, stop_force: float) -> float:
    """First row time at which the drainage FMU's force is >= ``stop_force``."""
    F = result.variables["contact.hydrodynamic_force"]
    idx = np.flatnonzero(F >= stop_force)
    assert idx.size, "the force never reached the set point"
    return float(result.time[idx[0]])


def applied_stop_time(result) -> float | None:
    """End of the first step during which the drainage FMU saw ``motor_stop``; the motor was
    halted from the start of that step, i.e. from this time minus one step."""
    stop = result.applied["contact.motor_stop"]
    idx = np.flatnonzero(np.nan_to_num(stop) > 0.5)
    return float(result.time[idx[0]] - result.step_size) if idx.size else None


__all__ = ["COMPARED", "OUTPUTS", "applied_stop_time", "contact_values", "difference",
           "first_crossing", "fit_order", "ideal_protocol", "max_rel_diff", "replay"]


#: Communication steps (s) of the convergence tests: three halvings, a factor 8.
STEPS = (1.0, 0.5, 0.25, 0.125)
SYSTEMS = ("ConstantVelocityApproach", "ConstantForceDrainage")
#: The probe parameter set: coarse + these changes (must reach every component).
PROBE_CHANGES = {"spring_constant": 300.0, "initial_gap": 2000e-9, "drive_velocity": 70e-9}
