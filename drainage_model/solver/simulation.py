"""Run a scenario: the one entry point that picks how (stepping solver, the paper's Picard
scheme, or the rigid scalar shortcut) and returns a :class:`~drainage_model.solver.result.Result`.
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable

from .protocol_run import run_protocol
from .result import Profile, Result, output_times
from .stepper import DrainageSolver

__all__ = ["Profile", "Result", "output_times", "simulate"]


def simulate(scenario, *, progress: Callable[[float, float], None] | None = None,
             track_shape: bool = False, solver: DrainageSolver | None = None,
             min_dimple_depth: float = 1e-12, method: str = "ndf", shortcuts: bool = False,
             **method_options) -> Result:
    """Run ``scenario`` (a :class:`~drainage_model.scenario.parameters.Scenario`) and return a
    Result.

    ``track_shape=True`` also classifies the profile at every output time
    (``result.shape_classes``); otherwise only the profile times and the final state are.
    ``method="ndf"`` (default) is the adaptive solver of drainage_model.solver.stepper;
    ``method="picard"`` the paper's own fixed-step fixed-point scheme
    (drainage_model.solver.picard_scheme; ``method_options`` go to it). With ``shortcuts=True`` a
    rigid wall runs as the exact scalar ODE of drainage_model.solver.rigid_shortcut (same Result,
    15-30 ms) instead of the N-node finite-volume model (opt-in: its LSODA step sequence is
    not exactly scale invariant, see tests/stress/test_invariance.py).
    """
    if method == "picard":
        from .picard_scheme import simulate_picard

        return simulate_picard(scenario, progress=progress, track_shape=track_shape,
                               **method_options)
    if method != "ndf":
        raise ValueError(f"method = {method!r} is invalid: must be 'ndf' or 'picard'")
    if method_options:
        raise TypeError(f"unexpected options for method 'ndf': {sorted(method_options)}")
    if solver is None and shortcuts and scenario.coating.model == "rigid":
        from .rigid_shortcut import simulate_rigid_scalar

        return simulate_rigid_scalar(scenario, track_shape=track_shape)
    wall0 = _time.perf_counter()
    sol = solver if solver is not None else DrainageSolver(scenario)
    setup_time = _time.perf_counter() - wall0
    return run_protocol(scenario, sol, wall0=wall0, setup_time=setup_time, progress=progress,
                        track_shape=track_shape, min_dimple_depth=min_dimple_depth)
