"""Direct-solver references of the coupled FMU runs (tests and benchmarks compare against them).

:func:`constant_force_reference`: the three-FMU constant-force protocol solved without a
master: one :class:`~drainage_model.solver.stepper.DrainageSolver` built from the same scenario
as SoftContactDrainage (:func:`~drainage_model.cosim.fmi_support.drainage_scenario`), driven at
constant velocity until the hydrodynamic force reaches the set point, the motor stopped at the
crossing instant (bisection on the saved solver state to ``1e-9 s``), and the outputs sampled at
the communication points. The solver is advanced to the same communication points as the FMU
(plus the stop instant), so the two differ only by the coupling.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

__all__ = ["constant_force_reference", "stop_motor_at_force"]


def constant_force_reference(values: Mapping[str, Any], grid: Sequence[float],
                             stop_force: float, outputs: Sequence[str],
                             drive_velocity: float = 62e-9, bisection_tol: float = 1e-9
                             ) -> tuple[float, dict[str, np.ndarray]]:
    """``(t_stop, {output: values at grid})`` for SoftContactDrainage parameters ``values``
    (FMU conventions), a motor at ``drive_velocity`` stopped once the force reaches
    ``stop_force`` (N); ``t_stop`` is None when it never does within the grid."""
    from ..solver.stepper import DrainageSolver
    from .fmi_support import drainage_scenario

    solver = DrainageSolver.planned(drainage_scenario(values, drive_velocity))
    solver.set_motor_stop(False)

    def row():
        o = solver.outputs()
        return {n: getattr(o, n) for n in outputs}

    grid = [float(t) for t in grid]
    rows = [row()]
    k, t_stop = 0, None
    while k + 1 < len(grid):
        state = solver.get_state()
        solver.advance_to(grid[k + 1])
        if solver.outputs().hydrodynamic_force >= stop_force:
            t_stop = stop_motor_at_force(solver, state, grid[k], grid[k + 1], stop_force,
                                         bisection_tol)
            break
        rows.append(row())
        k += 1
    for t in grid[k + 1:]:
        solver.advance_to(t)
        rows.append(row())
    return t_stop, {n: np.array([r[n] for r in rows]) for n in outputs}


def stop_motor_at_force(solver, state: dict, lo: float, hi: float, stop_force: float,
                        tol: float = 1e-9) -> float:
    """Bisect the instant in ``(lo, hi]`` at which the hydrodynamic force reaches
    ``stop_force`` (``state``: the solver's state saved at ``lo``; the force is below the
    set point there and at or above it at ``hi``), leave ``solver`` there with the motor
    stopped, and return that instant (to ``tol`` s, from above)."""
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        solver.set_state(state)
        solver.advance_to(mid)
        if solver.outputs().hydrodynamic_force >= stop_force:
            hi = mid
        else:
            lo = mid
    solver.set_state(state)
    solver.advance_to(hi)
    solver.set_motor_stop(True)
    return hi
