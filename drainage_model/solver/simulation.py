"""Run a scenario: the one entry point that picks how (stepping solver, the paper's Picard
scheme, or the rigid scalar shortcut), meets ``numerics.accuracy`` and returns a
:class:`~drainage_model.solver.result.Result` with its own error estimate.

Accuracy: the grid and time tolerance come from
:func:`~drainage_model.solver.numerics_plan.plan_numerics`; a companion run on the nested grid
of every second node at four times the tolerance gives the Richardson estimate of the whole
error, space and time (:mod:`.error_estimate`). When an automatic plan misses the target, the
run is repeated with twice the panels and a quarter of the tolerance (the run just made
becomes the companion), at most ``MAX_REFINEMENTS`` times; the estimate of the result returned
says whether the target was met.
"""

from __future__ import annotations

import dataclasses as dc
import functools
import math
import time as _time
from collections.abc import Callable

import numpy as np

from .error_estimate import COMPANION_RTOL_FACTOR, STEP_SAMPLES, richardson_estimate
from .numerics_plan import MAX_AUTO_PANELS, plan_numerics, refined_plan
from .protocol_run import run_protocol
from .result import ErrorEstimate, Profile, Result, output_times
from .stepper import DrainageSolver, DrainageSolverError

__all__ = ["AccuracyNotMetError", "MAX_REFINEMENTS", "Profile", "Result", "output_times",
           "simulate"]


class AccuracyNotMetError(DrainageSolverError):
    """A run whose error estimate missed ``numerics.accuracy`` (or compared nothing) under
    ``numerics.on_accuracy_miss = "error"``; the run's :class:`Result` is ``result``."""

    def __init__(self, message: str, result: Result) -> None:
        super().__init__(message)
        self.result = result

#: How often an automatic grid is refined when its estimate misses the accuracy.
MAX_REFINEMENTS = 2
#: Screen of the effectively-rigid shortcut: the pilot's largest central deformation must be
#: below this share of the accuracy before the first-order bound (>= 2x it) is computed (~30 ms).
RIGID_SCREEN = 0.5
#: ... and the planned grid at least this large: the shortcut costs ~0.12 s (its bounds, the
#: measured model difference, the ODE), the full model of a stiff coating (run + companion)
#: about that at 300 nodes (measured: 0.04 s at 71, 0.09 s at 219, 0.13 s at 309, 0.34 s at
#: 489 nodes, warm), so below this the shortcut would cost more than it saves.
RIGID_MIN_NODES = 300


def _accuracy_policy(run: Callable[..., Result]) -> Callable[..., Result]:
    """Apply ``numerics.on_accuracy_miss`` to a runner: under ``"error"`` a result whose
    estimate misses the accuracy (or compared nothing) raises :class:`AccuracyNotMetError`
    (the result is the exception's ``result``); under ``"warn"`` it is returned (the CLI
    warns with :meth:`Result.accuracy_miss_message`)."""

    @functools.wraps(run)
    def checked(scenario, *args, **kwargs) -> Result:
        res = run(scenario, *args, **kwargs)
        if getattr(getattr(scenario, "numerics", None), "on_accuracy_miss", "warn") == "error":
            message = res.accuracy_miss_message()
            if message is not None:
                raise AccuracyNotMetError(message, res)
        return res

    return checked


@_accuracy_policy
def simulate(scenario, *, progress: Callable[[float, float], None] | None = None,
             track_shape: bool = False, solver: DrainageSolver | None = None,
             min_dimple_depth: float = 1e-12, method: str = "ndf",
             shortcuts: bool | None = None, error_estimate: bool = True,
             keep_gaps: bool = False, **method_options) -> Result:
    """Run ``scenario`` (a :class:`~drainage_model.scenario.parameters.Scenario`) and return a
    Result.

    ``track_shape=True`` also classifies the profile at every output time
    (``result.shape_classes``); otherwise only the profile times and the final state are.
    ``method="ndf"`` (default) is the adaptive solver of drainage_model.solver.stepper on the
    grid and tolerance that meet ``numerics.accuracy``, with ``result.error_estimate`` from a
    companion run (``error_estimate=False`` skips it: one run, no estimate, no refinement);
    ``method="picard"`` the paper's own fixed-step fixed-point scheme
    (drainage_model.solver.picard_scheme; ``method_options`` go to it). A rigid wall with
    automatic numerics (``numerics.radial_nodes`` none) runs as the exact scalar ODE of
    drainage_model.solver.rigid_shortcut (the continuum limit, no space error; a free sphere,
    ``apparatus.mass > 0``, as the two-state ODE of drainage_model.solver.rigid_free_sphere),
    and so does an
    elastic coating stiff enough that the first-order bound on the neglected deformation
    (:func:`~drainage_model.solver.rigid_shortcut.rigid_shortcut_error_terms`, x SAFETY) is
    below ``numerics.accuracy`` (screened by the pilot run's deformation; the bound is then the
    error estimate, method ``"rigid_first_order"``); ``shortcuts=True`` asks for the rigid
    wall's ODE with explicit numerics too, ``shortcuts=False`` never uses either. A
    caller-supplied ``solver`` is integrated as it is (no estimate). A ``progress`` object
    with a ``forecast`` method is given the run's
    :class:`~drainage_model.solver.forecast.Forecast` once the grid is planned, before the
    run starts. ``keep_gaps=True``
    keeps the nodal gaps of every output and profile time in ``result.extra["gaps"]`` (with
    ``extra["gap_times"]`` and the nodes ``extra["gap_r"]``), for error measurements.
    """
    beyond_film = _beyond_film(scenario)
    if method == "picard":
        if beyond_film:
            raise ValueError(f"method = 'picard' (the paper's scheme) has no {beyond_film}: "
                             "use method = 'ndf'")
        from .picard_scheme import simulate_picard

        return simulate_picard(scenario, progress=progress, track_shape=track_shape,
                               **method_options)
    if method != "ndf":
        raise ValueError(f"method = {method!r} is invalid: must be 'ndf' or 'picard'")
    if method_options:
        raise TypeError(f"unexpected options for method 'ndf': {sorted(method_options)}")
    nm = scenario.numerics
    rigid = scenario.coating.model == "rigid"
    if shortcuts is None:
        shortcuts = nm.radial_nodes is None
    if solver is None and rigid and shortcuts and _scalar_applies(scenario):
        res = _rigid(scenario, track_shape, keep_gaps)
        if res is not None:  # None: a snap the ODE cannot classify, the grid model runs
            return res
    wall0 = _time.perf_counter()
    if solver is not None:
        res = run_protocol(scenario, solver, wall0=wall0, setup_time=0.0, progress=progress,
                           track_shape=track_shape, min_dimple_depth=min_dimple_depth,
                           keep_gaps=keep_gaps)
        if keep_gaps:
            res.extra["gap_r"] = solver.grid.r.copy()
        return res
    plan = plan_numerics(scenario, DrainageSolver)
    if shortcuts and not beyond_film:
        stiff = _effectively_rigid(scenario, plan, track_shape, keep_gaps)
        if stiff is not None:
            stiff.stats["wall_time"] = _time.perf_counter() - wall0  # pilot and bound included
            return stiff
    notify = getattr(progress, "forecast", None)
    if callable(notify):  # a progress object that reports the cost before the run
        from .forecast import forecast_run

        notify(forecast_run(scenario, plan, companion=error_estimate))
    sol = DrainageSolver(scenario, plan)
    setup_time = _time.perf_counter() - wall0
    opts = dict(track_shape=track_shape, min_dimple_depth=min_dimple_depth,
                keep_gaps=error_estimate or keep_gaps)
    res = run_protocol(scenario, sol, wall0=wall0, setup_time=setup_time, progress=progress,
                       sample_steps=STEP_SAMPLES if error_estimate else 0, **opts)
    if not error_estimate:
        if keep_gaps:
            res.extra["gap_r"] = sol.grid.r.copy()
        return res
    fine_grid, fine_rtol = sol.grid, sol.rtol
    del sol  # its dense matrices (gap map, Jacobian, LU) are not needed by the companion
    comp = _run(scenario, plan.companion, plan.companion_rtol, opts, max_step=plan.max_step,
                sample_times=res.extra["gap_times"])
    est = _estimate(scenario, res, comp, fine_grid, plan, fine_rtol)
    refinements = 0
    while (not est.met and plan.origin == "accuracy" and refinements < MAX_REFINEMENTS
           and fine_grid.n_nodes - 1 < MAX_AUTO_PANELS):
        plan = refined_plan(plan, rtol_explicit=nm.rtol is not None)
        refinements += 1
        if plan.companion is fine_grid and plan.companion_rtol == fine_rtol:
            comp = res  # the run just made is the new companion
        else:  # an explicit rtol: the companion needs its own, larger tolerance
            plan = dc.replace(plan, companion_rtol=COMPANION_RTOL_FACTOR * plan.rtol)
            comp = _run(scenario, plan.companion, plan.companion_rtol, opts,
                        max_step=plan.max_step, sample_steps=STEP_SAMPLES)
        if callable(notify):  # the repeated run's own forecast (twice the nodes)
            from .forecast import forecast_run

            notify(forecast_run(scenario, plan, companion=False, refinement=refinements))
        res = _run(scenario, plan.grid, plan.rtol, opts, progress=progress,
                   max_step=plan.max_step, sample_times=comp.extra["gap_times"],
                   sample_steps=STEP_SAMPLES)
        fine_grid, fine_rtol = plan.grid, plan.rtol
        est = _estimate(scenario, res, comp, fine_grid, plan, fine_rtol)
    if keep_gaps:
        res.extra["gap_r"] = fine_grid.r.copy()
        _drop_samples(res)
    for r in (comp,) if keep_gaps else (res, comp):
        r.extra.pop("gaps", None)
        r.extra.pop("gap_times", None)
    res.error_estimate = est
    res.stats.update(wall_time=_time.perf_counter() - wall0, setup_time=setup_time,
                     rtol=fine_rtol, radial_nodes=fine_grid.n_nodes,
                     companion_nodes=plan.companion.n_nodes,
                     companion_rtol=plan.companion_rtol, accuracy_refinements=refinements,
                     pilot_wall_time=plan.pilot_wall_time, grid_origin=plan.origin)
    return res


def _drop_samples(res: Result) -> None:
    """Keep the gaps of ``res`` at its output and profile times only (``keep_gaps``), not at
    the estimate's samples."""
    t = res.extra["gap_times"]
    keep = np.isin(t, res.time) | np.isin(t, [q.time for q in res.profiles])
    res.extra["gap_times"], res.extra["gaps"] = t[keep], res.extra["gaps"][keep]


def _beyond_film(scenario) -> str:
    """What the scenario asks beyond the paper's film model (surface forces, a free sphere),
    which the paper's scheme and the rigid shortcut do not have; ``""`` if nothing."""
    parts = []
    sf = getattr(scenario, "surface_forces", None)
    if sf is not None and sf.active:
        parts.append("surface forces")
    if getattr(scenario.apparatus, "mass", 0.0):
        parts.append("free sphere (apparatus.mass > 0)")
    if getattr(scenario.coating, "rheology", "elastic") != "elastic":
        parts.append("viscoelastic coating")
    return " and ".join(parts)


def _run(scenario, grid, rtol, opts, progress=None, max_step=None, sample_times=None,
         sample_steps: int = 0) -> Result:
    """One run of a Richardson pair, its gaps also at ``sample_times`` (the other run's
    samples) and at up to ``2 sample_steps`` of its own steps (:func:`.run_protocol`)."""
    t0 = _time.perf_counter()
    sol = DrainageSolver(scenario, grid=grid, rtol=rtol, max_step=max_step)
    return run_protocol(scenario, sol, wall0=t0, setup_time=_time.perf_counter() - t0,
                        progress=progress, sample_times=sample_times, sample_steps=sample_steps,
                        **opts)


def _estimate(scenario, fine: Result, comp: Result, grid, plan, rtol) -> ErrorEstimate:
    nm = scenario.numerics
    return richardson_estimate(fine, comp, r_fine=grid.r, r_coarse=plan.companion.r,
                               atol=nm.atol, accuracy=nm.accuracy, rtol=rtol,
                               companion_rtol=plan.companion_rtol,
                               zone_depth=nm.contact_zone_depth)


def _effectively_rigid(scenario, plan, track_shape: bool, keep_gaps: bool) -> Result | None:
    """The rigid wall's scalar ODE for an elastic coating whose neglected deformation is below
    the accuracy, or None.

    The error of neglecting the coating is bounded twice, and the larger bound is the
    estimate: (1) SAFETY x the first-order small-deformation terms of
    :func:`~drainage_model.solver.rigid_shortcut.rigid_shortcut_error_terms` (the central
    deformation u(0) of the rigid pressure plus the change of D it causes through the drag;
    half-space constants, scaled by the layer's stiffening that the pilot measured, its
    central deformation over the half-space u(0)); (2) SAFETY x the *measured* model
    difference: the full model and the rigid wall's finite-volume model on the same coarse
    grid (MODEL_CHECK_PANELS panels, rtol MODEL_CHECK_RTOL), whose difference in the contact
    zone is the coating's effect with the grid's error largely cancelled. (2) covers what the
    first-order terms miss: a thin layer under a soft spring (T = 0.05, beta = 0.14: the
    scaled terms gave 0.0026 nm for a 0.044 nm error; benchmarks/estimate_honesty.py)."""
    nm = scenario.numerics
    if scenario.coating.model == "rigid" or plan.pilot_deformation is None \
            or plan.pilot_deformation > RIGID_SCREEN * nm.accuracy \
            or plan.grid.n_nodes < RIGID_MIN_NODES:
        return None
    from .rigid_shortcut import SAFETY, rigid_shortcut_error_terms  # scipy.integrate: 0.4 s

    terms = rigid_shortcut_error_terms(scenario)
    u0 = terms["elastic_deformation"]
    layer = min(1.0, plan.pilot_deformation / u0) if u0 > 0 else 1.0
    elastic = SAFETY * layer * terms["elastic"]
    if not (math.isfinite(elastic) and elastic <= nm.accuracy):
        return None
    measured = _model_difference(scenario, plan)
    if measured is None:
        return None
    gap_diff, force_diff = measured
    elastic = max(elastic, SAFETY * gap_diff)
    if elastic > nm.accuracy:
        return None
    res = _rigid(scenario, track_shape, keep_gaps)
    if res is None:
        return None
    k = scenario.apparatus.spring_constant
    if k is not None and math.isinf(k):
        # prescribed motion: the rigid film carries its pressure from t = 0 on, the coating
        # starts stress-free (it builds the pressure within microseconds when it is this
        # stiff); the outputs at t = 0 are the coating's
        res.hydrodynamic_force[res.time == 0.0] = 0.0
        res.profiles = [dc.replace(q, pressure=np.zeros_like(q.pressure)) if q.time == 0.0
                        else q for q in res.profiles]
    ode = res.error_estimate
    f_max = float(np.max(np.abs(res.hydrodynamic_force))) if res.time.size else 0.0
    force = terms["elastic_relative_drag"]
    if k is not None and math.isfinite(k) and f_max > 0:
        force = max(force, k * terms["elastic_separation"] / f_max)
    force = max(layer * force, force_diff)
    gap = elastic + ode.central_gap
    res.error_estimate = ErrorEstimate(
        central_gap=gap, minimum_gap=gap, profile=elastic + ode.profile,
        force=SAFETY * force + ode.force, accuracy=nm.accuracy,
        met=elastic + ode.profile <= nm.accuracy, method="rigid_first_order", rtol=ode.rtol)
    res.stats.update(shortcut="effectively_rigid", pilot_wall_time=plan.pilot_wall_time,
                     pilot_deformation=plan.pilot_deformation,
                     measured_model_difference=gap_diff)
    return res


#: Grid and tolerance of the measured model difference of the effectively-rigid shortcut.
MODEL_CHECK_PANELS = 40
MODEL_CHECK_RTOL = 1e-6


def _model_difference(scenario, plan) -> tuple[float, float] | None:
    """``(gap, force)``: the largest difference between the full model and the rigid wall's
    model on the same MODEL_CHECK_PANELS-panel zone grid, of h over the contact zone (m, at
    the output times both reach before a contact) and of the force (relative to its largest
    value); None if either run fails. Both runs share the grid, so their difference is the
    coating's effect with the discretisation error largely cancelled; the tolerance keeps the
    two runs' time errors (~rtol h each) well below it."""
    from ..physics.radial_grid import zone_grid
    from .numerics_plan import ZONE_FRACTION

    nm = scenario.numerics
    grid = zone_grid(scenario.outer_radius, MODEL_CHECK_PANELS,
                     plan.zone_radius or 0.5 * scenario.outer_radius, ZONE_FRACTION)
    rigid = dc.replace(scenario, coating=dc.replace(scenario.coating, model="rigid"))
    runs = []
    try:
        for s in (scenario, rigid):
            sol = DrainageSolver(s, grid=grid, rtol=MODEL_CHECK_RTOL)
            runs.append(run_protocol(s, sol, wall0=0.0, setup_time=0.0, keep_gaps=True))
    except Exception:  # noqa: BLE001  (a failed check: the full model runs instead)
        return None
    a, b = runs
    t_end = min((r.contact.time for r in runs if r.contact is not None), default=math.inf)
    common, ia, ib = np.intersect1d(a.extra["gap_times"], b.extra["gap_times"],
                                    return_indices=True)
    keep = common < t_end
    if not keep.any():
        return None
    ha, hb = a.extra["gaps"][ia][keep], b.extra["gaps"][ib][keep]
    zone = ha <= ha.min(axis=1, keepdims=True) + nm.contact_zone_depth
    gap = float(np.max(np.where(zone, np.abs(ha - hb) + 2.0 * MODEL_CHECK_RTOL
                                * (ha + scenario.fluid.shifted_plane), 0.0)))
    _, oa, ob = np.intersect1d(a.time, b.time, return_indices=True)
    oa, ob = oa[a.time[oa] < t_end], ob[b.time[ob] < t_end]
    fa, fb = a.hydrodynamic_force[oa], b.hydrodynamic_force[ob]
    f_max = float(np.max(np.abs(fa))) if fa.size else 0.0
    force = float(np.max(np.abs(fa - fb))) / f_max if f_max > 0 else 0.0
    return gap, force


def _scalar_applies(scenario) -> bool:
    from .rigid_shortcut import scalar_shortcut_applies

    return scalar_shortcut_applies(scenario)


def _rigid(scenario, track_shape: bool, keep_gaps: bool = False) -> Result | None:
    """The exact scalar ODE of a rigid sphere (surface forces included), with its estimate
    (:func:`~drainage_model.solver.rigid_shortcut.simulate_rigid_estimated`; a free sphere's
    two-state ODE, :mod:`drainage_model.solver.rigid_free_sphere`). ``keep_gaps``: the gaps
    D + r^2/2R at the output times on the profiles' grid."""
    from .numerics_plan import default_grid

    if getattr(scenario.apparatus, "mass", 0.0):  # a free sphere: the two-state ODE
        from .rigid_free_sphere import simulate_free_rigid_estimated as estimated
    else:
        from .rigid_shortcut import simulate_rigid_estimated as estimated
    res = estimated(scenario, track_shape=track_shape)
    if res is not None and keep_gaps:
        r = default_grid(scenario).r
        res.extra.update(gap_times=res.time.copy(), gap_r=r.copy(),
                         gaps=res.central_gap[:, None] + r[None, :] ** 2
                         / (2.0 * scenario.geometry.sphere_radius))
    return res

