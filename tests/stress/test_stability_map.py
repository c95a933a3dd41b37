"""Stability map, CI sample: every run across the physical envelope ends cleanly.

Each case runs the stepping solver through :func:`envelope.run_case`, which checks: finite
outputs, ``min h + h_s > 0`` before a reported contact event, fluid volume (film volume change
= time integral of the inflow through r_max), bounded work (``numerics.max_steps`` and a
wall-time budget, each a clear error) and that the step sequence does not depend on the output
times. The long sweep is ``benchmarks/stability_map.py``; this is its fixed small sample
(60-80 radial nodes, rtol 1e-5, a few h0/V of physical time) plus a deterministic hypothesis
search over the same envelope.

Envelope: T = delta/sqrt(R h0) in [1e-3, 1e3] plus half-space and rigid; kappa in [1e-8, 10];
beta in [1e-3, 1e4] plus k = inf; hs/h0 in [0, 0.5]; nu in {0, 0.3, 0.49, 0.5};
V in [1 nm/s, 100 um/s]; h0 in [50 nm, 50 um]; approach, retraction, approach-retract cycles,
a motor stop at t = 0 and a one-hour hold.
"""

from __future__ import annotations

import dataclasses as dc
import math
import os

import numpy as np
import pytest
from envelope import FIG4B, Case, run_case, with_
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from drainage_model.scenario.errors import ParameterError
from drainage_model.scenario.parameters import Scenario
from drainage_model.solver.numerics_plan import rtol_for
from drainage_model.solver.simulation import simulate
from drainage_model.solver.stepper import DrainageSolver, DrainageSolverError

BASE = Case(nodes=60)


def physical(V: float = FIG4B["V"], h0: float = FIG4B["h0"], **kw) -> Case:
    """The Fig. 4b apparatus and coating (delta = 54 um, E = 1.05 MPa, k = 165.3 N/m,
    h_s = 35 nm) at another speed or starting gap: the groups follow."""
    T = 54e-6 / math.sqrt(FIG4B["R"] * h0)
    kappa = FIG4B["kappa"] * (V / FIG4B["V"]) * (FIG4B["h0"] / h0) ** 2.5
    beta = FIG4B["beta"] * (FIG4B["V"] / V) * (h0 / FIG4B["h0"]) ** 2
    return with_(BASE, V=V, h0=h0, T=T, kappa=kappa, beta=beta, hs_hat=35e-9 / h0, **kw)


# (case, allowed outcomes). "contact": the run ended at a reported contact event.
OK = ("ok", "contact")
#: Prescribed motion (k = inf) past the rigid contact time into a stiff coating without slip:
#: the pressure needed to deform the coating diverges as the film closes, and the run ends with
#: "step size fell below the minimum" at a sub-nanometre film (checked: < 1e-2 h0) before the
#: contact criterion (h <= atol for h_s = 0) is met. A clear error in a singular regime.
SINGULAR = (*OK, "solver_error")
SAMPLE: list[tuple[Case, tuple[str, ...]]] = [
    # T axis (layered), half-space and rigid limits
    *[(with_(BASE, T=T), OK) for T in (1e-3, 1e-2, 0.1, 1.0, 10.0, 1e3)],
    (with_(BASE, model="half_space"), OK),
    (with_(BASE, model="rigid"), OK),
    # r_max/delta = 656 > ~560 with T = 0.015 > 0.01: refused (cost bound of the full kernel)
    (with_(BASE, T=0.015), ("refused",)),
    # kappa axis
    *[(with_(BASE, kappa=k), OK) for k in (1e-8, 1e-4, 0.1, 10.0)],
    # beta axis, and prescribed motion
    *[(with_(BASE, beta=b), OK) for b in (1e-3, 0.1, 1e2, 1e4)],
    (with_(BASE, beta=None), OK),
    (with_(BASE, model="half_space", beta=None), OK),
    # shifted plane and Poisson ratio
    *[(with_(BASE, hs_hat=h), OK) for h in (0.0, 1e-3, 0.5)],
    *[(with_(BASE, nu=nu), OK) for nu in (0.0, 0.3, 0.49)],
    *[(with_(BASE, model="half_space", nu=nu), OK) for nu in (0.0, 0.49)],
    # physical speed and starting gap (Fig. 4b apparatus; the groups follow)
    *[(physical(V=V), OK) for V in (1e-9, 1e-7, 1e-5, 1e-4)],
    *[(physical(h0=h0), OK) for h0 in (5e-8, 2e-7, 1e-5, 5e-5)],
    # protocols
    (with_(BASE, protocol="retract"), OK),
    (with_(BASE, protocol="retract", kappa=10.0, beta=1e4), OK),
    (with_(BASE, protocol="cycle"), OK),
    (with_(BASE, protocol="cycle", model="rigid", beta=1e3), OK),
    (with_(BASE, protocol="cycle", model="half_space", kappa=10.0, beta=None), OK),
    (with_(BASE, protocol="stop0"), OK),
    (with_(BASE, protocol="stop0", beta=None), OK),
    (with_(BASE, protocol="hold"), OK),
    (with_(BASE, protocol="hold", model="rigid", hs_hat=0.0), OK),
    (with_(BASE, protocol="hold", model="half_space", kappa=10.0, beta=1e-3), OK),
    (physical(V=1e-9, protocol="hold", stop_tau=0.05), OK),
    # extreme corners
    (with_(BASE, kappa=10.0, beta=1e4, hs_hat=0.0), OK),
    (with_(BASE, T=1e3, kappa=10.0, beta=None, hs_hat=0.0), OK),
    (with_(BASE, T=1e-3, kappa=10.0, beta=1e4, hs_hat=0.0), OK),
    (with_(BASE, model="rigid", beta=1e4, hs_hat=0.0), OK),
    (with_(BASE, model="half_space", kappa=1e-8, beta=1e-3, hs_hat=0.5, nu=0.0), OK),
    # stiff coatings under prescribed motion without slip: the singular regime at contact
    # (they must fail only next to contact, not 40 % of h0 from it: a NaN Jacobian from a
    # rejected trial step past the contact time must not be kept for the retries)
    (with_(BASE, model="half_space", kappa=1e-8, beta=None, hs_hat=0.0), SINGULAR),
    (with_(BASE, T=1e-3, kappa=10.0, beta=None, hs_hat=0.0), SINGULAR),
    (with_(BASE, T=1e3, kappa=1e-8, beta=1e4, hs_hat=0.0), SINGULAR),
    # rigid wall under prescribed motion (the algebraic path): contact at D = contact gap
    (with_(BASE, model="rigid", beta=None, hs_hat=0.5), OK),
    (with_(BASE, model="rigid", beta=None, hs_hat=0.0), OK),
    (with_(BASE, model="rigid", beta=None, protocol="cycle"), OK),
    # after contact the film may thin further, but h + h_s stays > 0
    (with_(BASE, on_contact="continue", end_tau=3.0), OK),
    (with_(BASE, model="half_space", on_contact="continue", end_tau=3.0), OK),
]


def _check(outcome, allowed) -> None:
    assert not outcome.violations, f"{outcome.case.label()}: {outcome.message}"
    assert outcome.status in allowed, (
        f"{outcome.case.label()}: {outcome.status}: {outcome.message}")
    assert outcome.clear, f"{outcome.case.label()}: unclear outcome {outcome}"
    if outcome.status == "refused":
        assert outcome.error_name == "coating.thickness"
        assert "coating.thickness" in outcome.message and "too thin" in outcome.message
    if outcome.status in OK:
        assert math.isfinite(outcome.final_gap) and math.isfinite(outcome.final_force)
        assert outcome.min_film > 0
    if outcome.status == "solver_error":
        assert outcome.gap_at_error < 1e-2, f"{outcome.case.label()}: far from contact: " \
                                            f"{outcome.message}"


@pytest.mark.parametrize(("case", "allowed"),
                         [pytest.param(c, a, id=c.label()) for c, a in SAMPLE])
def test_map_sample_runs_cleanly(case, allowed):
    _check(run_case(case, wall_limit=20.0), allowed)


#: Accuracy-driven numerics: numerics.accuracy = 0.5 nm at the Fig. 4b gap, scaled
#: with h0 (the plan's pilot pair chooses the grid and rtol). The same invariants must hold
#: with the grid and tolerance the planner picks, from its floor (41 nodes, rtol 1e-3) up.
ACC = Case(accuracy_hat=0.5e-9 / FIG4B["h0"])
ACCURACY_SAMPLE: list[tuple[Case, tuple[str, ...]]] = [
    (ACC, OK),
    *[(with_(ACC, T=T), OK) for T in (1e-3, 1.0, 1e3)],
    (with_(ACC, model="half_space"), OK),
    (with_(ACC, model="rigid"), OK),
    *[(with_(ACC, kappa=k), OK) for k in (1e-8, 10.0)],
    *[(with_(ACC, beta=b), OK) for b in (1e-3, 1e4)],
    (with_(ACC, beta=None, end_tau=0.9), OK),
    *[(with_(ACC, hs_hat=h), OK) for h in (0.0, 0.5)],
    (with_(ACC, nu=0.0), OK),
    *[(physical(V=V, accuracy_hat=ACC.accuracy_hat), OK) for V in (1e-9, 1e-4)],
    *[(physical(h0=h0, accuracy_hat=ACC.accuracy_hat), OK) for h0 in (5e-8, 5e-5)],
    (with_(ACC, protocol="retract"), OK),
    (with_(ACC, protocol="cycle"), OK),
    (with_(ACC, protocol="stop0"), OK),
    (with_(ACC, protocol="hold", hold_seconds=600.0), OK),
    (with_(ACC, T=1e-3, kappa=10.0, beta=None, hs_hat=0.0), SINGULAR),
]


@pytest.mark.parametrize(("case", "allowed"),
                         [pytest.param(c, a, id=c.label()) for c, a in ACCURACY_SAMPLE])
def test_map_sample_runs_cleanly_with_accuracy_driven_numerics(case, allowed):
    out = run_case(case, wall_limit=20.0)
    _check(out, allowed)
    # the plan chose the numerics (a grid of its own, an rtol in its bounds)
    assert out.nodes >= 41 and 1e-10 <= out.rtol <= 1e-3


def test_accuracy_driven_map_point_tightens_with_the_accuracy():
    """The same map point at a 10x tighter accuracy: more nodes, a smaller rtol, still clean."""
    loose = run_case(ACC, wall_limit=20.0)
    tight = run_case(with_(ACC, accuracy_hat=ACC.accuracy_hat / 10), wall_limit=20.0)
    for out in (loose, tight):
        _check(out, OK)
    assert tight.nodes > 2 * loose.nodes and tight.rtol < loose.rtol / 5


def test_film_closing_after_contact_ends_with_a_clear_error():
    """A rigid sphere on the spring, continued past contact: the slip-plane film h + h_s closes
    super-exponentially (the spring force grows while the Reynolds force is ~1/(h + h_s)), down
    to the rounding unit of h (~eps h0). The run must end with a DrainageSolverError that names
    the cause, not a FloatingPointError (found by this map: Newton's solve with a singular
    iteration matrix raised under np.seterr(all="raise") before stepper.py guarded it)."""
    case = with_(BASE, model="rigid", on_contact="continue", end_tau=3.0)
    out = run_case(case, wall_limit=20.0)
    _check(out, ("solver_error",))
    assert "fell below the minimum" in out.message
    assert "the film h + h_s = " in out.message and "on_contact='continue'" in out.message
    assert abs(out.gap_at_error) < 1e-12


def test_hold_after_retraction_without_a_drive_velocity_parameter():
    """Driven only through set_drive_velocity (as the FMU is), approach, retract fast, stop and
    hold for 10 h: the pressure decays through zero to ~1e-26 Pa. The pressure tolerance needs
    the run's peak pressure as its floor (found while checking the pressure term: with the
    pressure alone as scale this failed with "step size fell below the minimum" at t = 518 s)."""
    s = Scenario.default()
    # the step sequence measured with rtol 1e-6 (the default when this was found)
    s = dc.replace(s, protocol=dc.replace(s.protocol, drive_velocity=0.0),
                   numerics=dc.replace(s.numerics, radial_nodes=80, rtol=1e-6))
    sol = DrainageSolver(s)
    sol.set_drive_velocity(62e-9)
    sol.advance_to(60.0)
    sol.set_drive_velocity(-620e-9)
    sol.advance_to(80.0)
    peak = float(np.max(np.abs(sol.pressure)))
    sol.set_motor_stop(True)
    before = sol.stats["steps"]
    sol.advance_to(80.0 + 36000.0)
    assert sol.t == 80.0 + 36000.0
    assert sol.stats["steps"] - before < 200  # measured: 74
    assert np.all(np.isfinite(sol.pressure))
    assert np.max(np.abs(sol.pressure)) < 1e-20 * peak


def test_one_hour_hold_has_bounded_work():
    """An hour of constant-force drainage after the approach: the step size grows with the
    slowing film, so the step count stays small (measured: ~95 steps)."""
    out = run_case(with_(BASE, protocol="hold", hold_seconds=3600.0))
    _check(out, OK)
    assert out.t_reached == pytest.approx(0.5 * FIG4B["h0"] / FIG4B["V"] + 3600.0, rel=1e-12)
    assert out.steps < 400


# ------------------------------------------------------------------ property-based search
log_uniform = lambda lo, hi: st.floats(math.log10(lo), math.log10(hi)).map(  # noqa: E731
    lambda x: 10.0**x)

cases = st.builds(
    lambda model, T, kappa, beta, hs, nu, protocol, V, h0: Case(
        model=model, T=T, kappa=kappa, beta=beta, hs_hat=hs, nu=nu, protocol=protocol,
        V=V, h0=h0, nodes=60, end_tau=2.0, hold_seconds=3600.0),
    model=st.sampled_from(["layered", "layered", "half_space", "rigid"]),
    T=log_uniform(1e-3, 1e3),
    kappa=log_uniform(1e-8, 10.0),
    beta=st.one_of(st.none(), log_uniform(1e-3, 1e4)),
    hs=st.one_of(st.just(0.0), st.floats(0.0, 0.5)),
    nu=st.sampled_from([0.0, 0.3, 0.49, 0.5]),
    protocol=st.sampled_from(["approach", "approach", "retract", "cycle", "stop0", "hold"]),
    V=log_uniform(1e-9, 1e-4),
    h0=log_uniform(5e-8, 5e-5),
)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow],
          phases=[Phase.explicit, Phase.reuse, Phase.generate])  # no shrinking: CI budget
@given(cases)
def test_map_property_every_run_ends_cleanly(case):
    """Any point of the envelope: a clean run, a contact event, or a clear refusal. A solver
    error (step size below its minimum) is accepted only in the singular regime next to
    contact (film thinner than 1e-2 h0: e.g. prescribed motion past contact without slip,
    where the pressure needed to deform the coating diverges as the film closes)."""
    out = run_case(case, wall_limit=20.0)
    if os.environ.get("STRESS_VERBOSE"):
        print(f"\n{out.wall:6.2f}s {out.status:12s} {out.steps:5d} {case.label()} "
              f"{out.message[:120]}")
    assert not out.violations, f"{case}: {out.message}"
    assert out.clear, f"{case}: {out.status}: {out.message}"
    assert out.status not in ("step_limit", "wall_limit"), f"{case}: {out.message}"
    if out.status == "refused":
        assert out.error_name == "coating.thickness", out.message
    if out.status == "solver_error":
        assert out.gap_at_error < 1e-2, f"{case}: {out.message} (far from contact)"


# ------------------------------------------------------------------ bounds give clear errors
def test_step_budget_is_a_clear_error():
    s = with_(BASE, max_steps=10).scenario()
    with pytest.raises(DrainageSolverError, match=r"^numerics\.max_steps = 10 reached at t = "):
        simulate(s)
    out = run_case(with_(BASE, max_steps=10))
    assert out.status == "step_limit" and out.steps == 10 and out.clear


def test_wall_time_budget_is_a_clear_error():
    out = run_case(BASE, wall_limit=0.0)
    assert out.status == "wall_limit" and out.clear
    assert out.message.startswith("wall-time limit 0 s exceeded at t = ")
    assert out.steps == 1  # stopped after the first step, not at the end


def test_thin_layer_refusal_names_the_thickness():
    with pytest.raises(ParameterError) as info:
        DrainageSolver(with_(BASE, T=0.015).scenario())
    assert info.value.name == "coating.thickness"
    assert "r_max/thickness = 655.8" in str(info.value)


# ------------------------------------------------------------------ force monotonic in V
SPEEDS = (1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4)


def _force_at_travel(model: str, V: float, travel: float = 0.6) -> float:
    """Prescribed motion (k = inf) of the Fig. 4b coating/sphere/fluid to the same motor travel
    ``travel h0`` (the same undeformed gap) at speed V: the hydrodynamic force there."""
    s = Scenario.default()
    coating = s.coating if model == "layered" else dc.replace(
        s.coating, model=model, thickness=None,
        **({"youngs_modulus": None, "poisson_ratio": None} if model == "rigid" else {}))
    end = travel * s.apparatus.initial_gap / V
    s = dc.replace(s, coating=coating,
                   apparatus=dc.replace(s.apparatus, spring_constant=math.inf),
                   protocol=dc.replace(s.protocol, drive_velocity=V, end_time=end,
                                       output_interval=end, profile_times=()),
                   numerics=dc.replace(s.numerics, radial_nodes=80, rtol=1e-6))
    r = simulate(s)
    assert r.contact is None and r.time[-1] == end
    return float(r.hydrodynamic_force[-1])


@pytest.mark.parametrize("model", ["rigid", "half_space", "layered"])
def test_force_is_monotonic_in_speed_at_fixed_gap(model):
    F = np.array([_force_at_travel(model, V) for V in SPEEDS])
    assert np.all(np.isfinite(F)) and np.all(F > 0)
    assert np.all(np.diff(F) > 0), F
    per_speed = F / np.array(SPEEDS)
    if model == "rigid":
        # Reynolds on a rigid wall is linear in V at a fixed gap: F/V is one number
        assert np.max(np.abs(per_speed / per_speed[0] - 1)) < 1e-12
    else:
        # a faster approach deforms the coating more: F grows less than linearly
        assert np.all(np.diff(per_speed) < 0), per_speed


# ------------------------------------------------------------------ minimal reproductions
def _fig4b(**groups) -> Scenario:
    s = Scenario.default()
    return dc.replace(s, **{g: dc.replace(getattr(s, g), **kw) for g, kw in groups.items()},
                      protocol=dc.replace(s.protocol, end_time=60.0, profile_times=()))


@pytest.mark.parametrize("E", [10e9, 100e9])
def test_stiff_coating_prescribed_motion_fails_only_next_to_contact(E):
    """Regression (found by this map; the fix is in stepper.py): Fig. 4b with [coating]
    model = "half_space", youngs_modulus = "100 GPa"; [fluid] shifted_plane = "0 nm";
    [apparatus] spring_constant = "inf" exited 1 with "step size 2.74e-14 s fell below the
    minimum at t = 18.8404407 s (min gap 805.9 nm)", 40 % of h0 from contact: the trial step to
    t = 34.26 s (past h0/V = 31.84 s, h < 0) built a NaN Jacobian that every retry reused.
    Now it runs past the rigid contact time and ends where the film collapses below a
    molecular diameter (a contact of kind "closed"; a solver error at a coarser plan)."""
    s = _fig4b(coating=dict(model="half_space", thickness=None, youngs_modulus=E),
               fluid=dict(shifted_plane=0.0),
               apparatus=dict(spring_constant=math.inf))
    sol = DrainageSolver.planned(s)
    try:
        r = simulate(s, solver=sol)
    except DrainageSolverError as exc:
        assert "fell below the minimum" in str(exc)
        assert sol.t > s.apparatus.initial_gap / s.protocol.drive_velocity
        assert sol.outputs().minimum_gap < 1e-2 * s.apparatus.initial_gap
    else:
        assert r.contact is not None or r.time[-1] == 60.0
        if r.contact is not None:
            assert r.contact.time > s.apparatus.initial_gap / s.protocol.drive_velocity
            assert r.contact.kind == "closed" and r.minimum_gap[-1] < 1.65e-10


@pytest.mark.parametrize("hs", [0.0, 35e-9])
def test_rigid_prescribed_motion_ends_at_the_contact(hs):
    """Regression (found by this map; the fix is in stepper._integrate_algebraic): the
    stepping solver (the FMU's) on a rigid wall with k = inf returned the first output time
    after the contact (32.00 s, contact at 31.84 s) with the contact pressure: the last row had
    central_gap = -10 nm (h_s = 35 nm), or NaN gap and force (h_s = 0)."""
    s = _fig4b(coating=dict(model="rigid", thickness=None, youngs_modulus=None,
                            poisson_ratio=None),
               fluid=dict(shifted_plane=hs), apparatus=dict(spring_constant=math.inf))
    with np.errstate(invalid="ignore"):
        r = simulate(s, solver=DrainageSolver.planned(s))
    assert r.contact is not None
    assert r.time[-1] <= r.contact.time
    assert np.all(np.isfinite(r.central_gap)) and np.all(np.isfinite(r.hydrodynamic_force))
    assert np.all(r.minimum_gap + hs >= 0)


def test_force_is_accurate_at_large_gaps():
    """Large gap, stiff spring: F/k and the deformation are far below rtol h, so a gap-only
    error norm leaves the pressure uncontrolled (found by the map: +10 % force at default
    numerics before the pressure term was added to the stepper's error norm)."""
    s = Scenario.default()
    s = dc.replace(s, apparatus=dc.replace(s.apparatus, initial_gap=50e-6),
                   protocol=dc.replace(s.protocol, drive_velocity=1e-9, end_time=30000.0,
                                       output_interval=500.0, profile_times=()),
                   numerics=dc.replace(s.numerics, radial_nodes=80))
    ref = dc.replace(s, numerics=dc.replace(s.numerics, rtol=1e-11, atol=1e-17))
    r, r_ref = simulate(s), simulate(ref)
    F, F_ref = r.hydrodynamic_force[1:], r_ref.hydrodynamic_force[1:]
    assert np.max(np.abs(r.central_gap - r_ref.central_gap)) < 1e-5 * 50e-6  # the gap is fine
    # the force at every output within 100 rtol of itself (rtol: chosen from the accuracy)
    assert np.max(np.abs(F / F_ref - 1)) < 100 * rtol_for(s)


def test_repro_prescribed_motion_stiff_thin_layer_retraction_volume():
    """Prescribed motion (k = inf) into a stiff, thin coating: h = base + K p with K p far
    below rtol h (found by hypothesis: inflow integral off by 0.056 of the swept volume and the
    final force 40 % dependent on rtol with a gap-only error norm)."""
    case = Case(model="layered", T=0.015529563026293639, kappa=2.697559086159882e-06,
                beta=None, hs_hat=0.0, nu=0.49, protocol="retract", V=0.0001,
                h0=4.702216785484813e-05, nodes=60, end_tau=2.0, hold_seconds=3600.0)
    out = run_case(case)
    assert not out.violations, out.violations


def test_film_collapse_below_a_molecular_gap_is_a_contact():
    """A glass-stiff coating without a shifted plane, with Navier slip (a finite drag at h =
    0): the film reaches ~0.01 nm at a diverging speed before h <= atol, and the steps
    collapse. That is the film closing (a contact of kind "closed" at that time, where the
    film is thinnest), not an error; with on_contact = "continue" it stays a clear error."""
    s = Scenario.default()
    s = dc.replace(s, coating=dc.replace(s.coating, youngs_modulus=7e10),
                   fluid=dc.replace(s.fluid, shifted_plane=0.0, slip_length=50e-9),
                   numerics=dc.replace(s.numerics, radial_nodes=80, rtol=1e-5))
    res = simulate(s, error_estimate=False)
    assert res.contact is not None and res.contact.kind == "closed"
    assert 50.0 < res.contact.time < 56.0 and res.time[-1] == res.contact.time
    assert res.minimum_gap[-1] < 1.65e-10
    cont = dc.replace(s, numerics=dc.replace(s.numerics, on_contact="continue"))
    with pytest.raises(DrainageSolverError, match="fell below the minimum"):
        simulate(cont, error_estimate=False)
