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

__all__ = ["constant_force_reference"]


def constant_force_reference(values: Mapping[str, Any], grid: Sequence[float],
                             stop_force: float, outputs: Sequence[str],
                             drive_velocity: float = 62e-9, bisection_tol: float = 1e-9
                             ) -> tuple[float, dict[str, np.ndarray]]:
    """``(t_stop, {output: values at grid})`` for SoftContactDrainage parameters ``values``
    (FMU conventions), a motor at ``drive_velocity`` stopped once the force reaches
    ``stop_force`` (N); ``t_stop`` is None when it never does within the grid."""
    from ..solver.stepper import DrainageSolver
    from .fmi_support import drainage_scenario

    solver = DrainageSolver(drainage_scenario(values, drive_velocity))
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
            lo, hi = grid[k], grid[k + 1]
            while hi - lo > bisection_tol:
                mid = 0.5 * (lo + hi)
                solver.set_state(state)
                solver.advance_to(mid)
                if solver.outputs().hydrodynamic_force >= stop_force:
                    hi = mid
                else:
                    lo = mid
            t_stop = hi
            solver.set_state(state)
            solver.advance_to(t_stop)
            solver.set_motor_stop(True)
            break
        rows.append(row())
        k += 1
    for t in grid[k + 1:]:
        solver.advance_to(t)
        rows.append(row())
    return t_stop, {n: np.array([r[n] for r in rows]) for n in outputs}
