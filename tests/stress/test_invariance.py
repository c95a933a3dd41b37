"""Scale invariance: one dimensionless problem at different scales and in other units
gives the same dimensionless results.

The model (eq. 1-7) depends on R, h0, V, eta, E*, delta, k, h_s and r_max only through
T = delta/sqrt(R h0), kappa = eta V R^{3/2}/(E* h0^{5/2}), beta = k h0^2/(6 pi eta R^2 V),
hs/h0, nu and r_max/sqrt(R h0), in the variables h/h0, r/sqrt(R h0), t V/h0 and
F/(eta V R^2/h0). Scaling R, h0, V and eta independently and E, k, delta, h_s, r_max with them
(:class:`envelope.Case` builds the scenario from the groups) must leave those curves unchanged.

Tolerance: 1e-9 (max abs difference over the run / max abs value). Measured: <= 7e-15
for the layered approach, hold, retraction and the prescribed-motion half-space, <= 4e-13 for
the approach-retract cycle, the rigid wall's contact and the thin-layer operator (the same step
sequence, rounding only; the same through scenario files in other units), **provided**
``numerics.atol`` (metres) is scaled with h0, which :class:`envelope.Case` does (atol = 0.5
rtol h0). With a fixed atol in metres the error control changes with the scale and the curves
differ by the time error, 1e-6..3e-5 at rtol = 1e-6
(test_absolute_tolerance_in_metres_breaks_exact_invariance). Nothing else in the model breaks
the invariance.
"""

from __future__ import annotations

import dataclasses as dc
import math

import numpy as np
import pytest
from envelope import Case, with_
from hypothesis import given, settings
from hypothesis import strategies as st

from drainage_model.scenario.toml_io import load_scenario
from drainage_model.solver.simulation import simulate
from drainage_model.solver.stepper import DrainageSolver

TOL = 1e-9
N_OUT = 40
QUANTITIES = ("t", "central_gap", "minimum_gap", "separation", "force", "deformation",
              "rmin")


def run_dimensionless(case: Case, scenario=None, n_out: int = N_OUT,
                      stepping: bool = True) -> dict[str, np.ndarray]:
    """Run the case's protocol (:meth:`Case.segments`: approach, retraction, cycles, motor
    stop) with the stepping solver (the FMU's) and return the dimensionless curves at
    ``n_out + 1`` equally spaced times and the contact time and radius. ``stepping=False``:
    through :func:`simulate` instead, which hands a rigid wall to its scalar shortcut (no
    cycles there)."""
    s = case.scenario() if scenario is None else scenario
    end = s.protocol.end_time
    tau = case.h0 / case.V
    L = math.sqrt(case.R * case.h0)
    Fs = case.eta * case.V * case.R**2 / case.h0
    if stepping:
        end = case.end_time()  # the segments' end (a file's end time may differ by rounding)
        sol = DrainageSolver.planned(s)
        t_out = end * (np.arange(n_out + 1) / n_out)
        t_out[-1] = end
        times, rows = [0.0], [sol.outputs()]
        for t_seg, action in case.segments():
            if action == "reverse":
                sol.set_drive_velocity(-sol.drive_velocity)
            elif action == "stop":
                sol.set_motor_stop(True)
            sel = t_out[(t_out > sol.t) & (t_out <= t_seg)]
            ts, P = sol.integrate(t_seg, sel)
            for t, p in zip(ts, P, strict=True):
                times.append(t)
                rows.append(sol.outputs_at(t, p))
            if sol.terminated:
                break
        contact, steps = sol.contact, sol.stats["steps"]
        cols = {k: np.array([getattr(o, k) for o in rows]) for k in (
            "central_gap", "minimum_gap", "separation", "hydrodynamic_force",
            "central_deformation", "minimum_gap_radius")}
        t = np.array(times)
    else:
        s = dc.replace(s, protocol=dc.replace(s.protocol, output_interval=end / n_out))
        r = simulate(s)
        contact, steps, t = r.contact, r.stats["steps"], r.time
        cols = {k: getattr(r, k) for k in (
            "central_gap", "minimum_gap", "separation", "hydrodynamic_force",
            "central_deformation", "minimum_gap_radius")}
    return {
        "t": t / tau,
        "central_gap": cols["central_gap"] / case.h0,
        "minimum_gap": cols["minimum_gap"] / case.h0,
        "separation": cols["separation"] / case.h0,
        "force": cols["hydrodynamic_force"] / Fs,
        "deformation": cols["central_deformation"] / case.h0,
        "rmin": cols["minimum_gap_radius"] / L,
        "contact": np.array([contact.time / tau, contact.radius / L]
                            if contact is not None else []),
        "steps": np.array(steps),
    }


def differences(a: dict, b: dict) -> dict[str, float]:
    """max |a - b| / max |b| per quantity (inf if the lengths differ)."""
    out = {}
    for k in (*QUANTITIES, "contact"):
        x, y = a[k], b[k]
        if x.shape != y.shape:
            out[k] = math.inf
            continue
        if y.size == 0:
            out[k] = 0.0
            continue
        scale = float(np.max(np.abs(y))) or 1.0
        out[k] = float(np.max(np.abs(x - y))) / scale
    return out


def scaled(case: Case, lam_R: float, lam_h: float, lam_V: float, lam_eta: float) -> Case:
    """The same groups at R, h0, V, eta scaled by the factors (E, k, delta, h_s, r_max and
    atol follow inside Case.scenario; times are given in units of h0/V)."""
    out = with_(case, R=case.R * lam_R, h0=case.h0 * lam_h, V=case.V * lam_V,
                eta=case.eta * lam_eta)
    if case.protocol == "hold":  # the hold is given in seconds: keep it fixed in units of tau
        out = with_(out, hold_seconds=case.hold_seconds * lam_h / lam_V)
    return out


# r_max = 10 sqrt(R h0) explicitly, so that R/h0 may change too
BASE = Case(nodes=80, rtol=1e-6, outer_radius_scaled=10.0)
TAU = BASE.h0 / BASE.V
PROBLEMS = {
    "layered-approach": BASE,
    "layered-hold": with_(BASE, protocol="hold", hold_seconds=3 * TAU),
    "layered-cycle": with_(BASE, protocol="cycle"),
    "layered-retract-nu0.3": with_(BASE, protocol="retract", nu=0.3),
    "half_space-prescribed": with_(BASE, model="half_space", beta=None, end_tau=0.9),
    "rigid-spring-contact": with_(BASE, model="rigid", beta=50.0),
    "thin-layer-operator": with_(BASE, T=0.005, kappa=1.0),
}
_REFERENCE: dict[str, dict] = {}


def reference(name: str) -> dict:
    if name not in _REFERENCE:
        _REFERENCE[name] = run_dimensionless(PROBLEMS[name])
    return _REFERENCE[name]


def _assert_invariant(name: str, case: Case, scenario=None) -> dict[str, float]:
    d = differences(run_dimensionless(case, scenario), reference(name))
    bad = {k: v for k, v in d.items() if not v <= TOL}
    assert not bad, f"{name} at {case}: {bad}"
    return d


SCALES = [
    (10.0, 0.1, 1e3, 1e-2),
    (0.5, 3.0, 1e-2, 7.0),
    (2.0**3, 2.0**-2, 2.0**5, 2.0**-3),
    (math.pi, math.e, 1 / 3, math.sqrt(2)),
]


@pytest.mark.parametrize("scale", SCALES, ids=[f"R*{s[0]:.3g},h0*{s[1]:.3g},V*{s[2]:.3g},"
                                               f"eta*{s[3]:.3g}" for s in SCALES])
@pytest.mark.parametrize("name", list(PROBLEMS))
def test_same_groups_give_the_same_dimensionless_run(name, scale):
    case = scaled(PROBLEMS[name], *scale)
    g0 = PROBLEMS[name].scenario().dimensionless()
    g1 = case.scenario().dimensionless()
    for key in ("T", "kappa", "beta", "hs_hat"):
        a, b = getattr(g0, key), getattr(g1, key)
        assert (a is None and b is None) or a == pytest.approx(b, rel=1e-13)
    _assert_invariant(name, case)


factor = st.floats(-2.0, 2.0).map(lambda x: 10.0**x)


@settings(max_examples=12, deadline=None)
@given(lam_R=factor, lam_h=factor, lam_V=st.floats(-3.0, 3.0).map(lambda x: 10.0**x),
       lam_eta=factor, name=st.sampled_from(["layered-approach", "layered-hold",
                                             "rigid-spring-contact"]))
def test_invariance_property(lam_R, lam_h, lam_V, lam_eta, name):
    if lam_h / lam_R > 50.0:  # keep h0 <= 0.01 R (the lubrication range: no warning)
        lam_h = 50.0 * lam_R
    _assert_invariant(name, scaled(PROBLEMS[name], lam_R, lam_h, lam_V, lam_eta))


# ------------------------------------------------------------------ accuracy-driven numerics
#: numerics.accuracy = 1 nm and the contact zone 500 nm deep at the Fig. 4b gap, both scaled
#: with h0 (as atol is): the plan (pilot pair, grid, rtol) is then the same dimensionless plan.
ACCURACY_PROBLEMS = {
    name: with_(PROBLEMS[name], accuracy_hat=1e-9 / BASE.h0)
    for name in ("layered-approach", "layered-hold", "half_space-prescribed",
                 "thin-layer-operator")
}
_ACC_REFERENCE: dict[str, tuple[dict, object]] = {}


def _planned(case: Case) -> tuple[dict, object]:
    s = case.scenario()
    plan = DrainageSolver.planned(s).plan
    return run_dimensionless(case, s), plan


@pytest.mark.parametrize("scale", SCALES[:3], ids=[f"R*{s[0]:.3g},h0*{s[1]:.3g},V*{s[2]:.3g},"
                                                   f"eta*{s[3]:.3g}" for s in SCALES[:3]])
@pytest.mark.parametrize("name", list(ACCURACY_PROBLEMS))
def test_accuracy_driven_numerics_are_scale_invariant(name, scale):
    """The accuracy-driven plan depends on the groups only (when accuracy, contact-zone depth
    and atol scale with h0): the same node map r/sqrt(R h0), the same rtol, and the same
    dimensionless run to TOL."""
    if name not in _ACC_REFERENCE:
        _ACC_REFERENCE[name] = _planned(ACCURACY_PROBLEMS[name])
    ref, ref_plan = _ACC_REFERENCE[name]
    case = scaled(ACCURACY_PROBLEMS[name], *scale)
    run, plan = _planned(case)
    assert plan.origin == ref_plan.origin == "accuracy"
    L0 = math.sqrt(BASE.R * BASE.h0)
    L1 = math.sqrt(case.R * case.h0)
    assert plan.grid.n_nodes == ref_plan.grid.n_nodes
    np.testing.assert_allclose(plan.grid.r / L1, ref_plan.grid.r / L0, rtol=1e-12, atol=0)
    assert plan.rtol == pytest.approx(ref_plan.rtol, rel=1e-12)
    d = differences(run, ref)
    bad = {k: v for k, v in d.items() if not v <= TOL}
    assert not bad, f"{name} at {case}: {bad}"


def test_accuracy_driven_plan_breaks_invariance_without_the_zone_depth():
    """With the contact zone fixed at 500 nm while h0 changes 10x, the pilot measures the
    error over another part of the film and plans another grid: the depth is a length of the
    problem, which is why numerics.contact_zone_depth exists (and scales above)."""
    case = ACCURACY_PROBLEMS["layered-approach"]
    big = scaled(case, 1.0, 10.0, 1.0, 1.0)
    fixed = with_(big, zone_depth_hat=case.zone_depth_hat / 10.0)
    plan_scaled = DrainageSolver.planned(big.scenario()).plan
    plan_fixed = DrainageSolver.planned(fixed.scenario()).plan
    assert plan_fixed.grid.n_nodes != plan_scaled.grid.n_nodes or \
        plan_fixed.zone_radius != pytest.approx(plan_scaled.zone_radius, rel=1e-3)


# ------------------------------------------------------------------ other units (TOML door)
def _toml(case: Case, units: dict[str, tuple[str, float]]) -> str:
    """The case's scenario as a TOML file with quantities in the given units."""
    s = case.scenario()
    c = s.coating

    def q(value: float, unit: str) -> str:
        return f'"{value / units[unit][1]!r} {units[unit][0]}"'

    lines = [
        "[geometry]", f"sphere_radius = {q(s.geometry.sphere_radius, 'L')}",
        "[coating]", f'model = "{c.model}"',
    ]
    if c.model == "layered":
        lines.append(f"thickness = {q(c.thickness, 'l')}")
    if c.model != "rigid":
        lines += [f"youngs_modulus = {q(c.youngs_modulus, 'E')}",
                  f"poisson_ratio = {c.poisson_ratio!r}"]
    lines += [
        "[fluid]", f"viscosity = {q(s.fluid.viscosity, 'eta')}",
        f"shifted_plane = {q(s.fluid.shifted_plane, 'l')}",
        "[apparatus]",
        (f"spring_constant = {q(s.apparatus.spring_constant, 'k')}"
         if math.isfinite(s.apparatus.spring_constant) else 'spring_constant = "inf"'),
        f"initial_gap = {q(s.apparatus.initial_gap, 'l')}",
        "[protocol]", f"drive_velocity = {q(s.protocol.drive_velocity, 'V')}",
        f"end_time = {q(s.protocol.end_time, 't')}",
        f"output_interval = {q(s.protocol.output_interval, 't')}",
        "profile_times = []",
    ]
    if s.protocol.motor_stop_time is not None:
        lines.append(f"motor_stop_time = {q(s.protocol.motor_stop_time, 't')}")
    lines += [
        "[numerics]", f"rtol = {s.numerics.rtol!r}",
        f"atol = {q(s.numerics.atol, 'l')}",
        f"radial_nodes = {s.numerics.radial_nodes}",
        f"outer_radius = {q(s.numerics.outer_radius, 'L')}",
    ]
    return "\n".join(lines) + "\n"


UNIT_SYSTEMS = {
    "nm-um-mPa*s-kPa-min": {"L": ("um", 1e-6), "l": ("nm", 1e-9), "E": ("kPa", 1e3),
                            "eta": ("mPa*s", 1e-3), "k": ("mN/m", 1e-3),
                            "V": ("um/s", 1e-6), "t": ("min", 60.0)},
    "cm-angstrom-poise-dyn": {"L": ("cm", 1e-2), "l": ("angstrom", 1e-10),
                              "E": ("dyn/cm**2", 0.1), "eta": ("poise", 0.1),
                              "k": ("dyn/cm", 1e-3), "V": ("mm/hour", 1e-3 / 3600),
                              "t": ("ms", 1e-3)},
}


@pytest.mark.parametrize("units", list(UNIT_SYSTEMS))
@pytest.mark.parametrize("name", ["layered-hold", "rigid-spring-contact"])
def test_other_units_through_a_scenario_file(tmp_path, name, units):
    """A scaled problem written in other units (pint parses them) gives the reference run
    (the file carries the motor stop of the hold; the protocol is driven from the case)."""
    case = scaled(PROBLEMS[name], 0.37, 2.9, 41.0, 0.013)
    path = tmp_path / "scaled.toml"
    path.write_text(_toml(case, UNIT_SYSTEMS[units]), encoding="utf-8")
    s = load_scenario(path)
    direct = case.scenario()
    got, want = s.dimensionless(), direct.dimensionless()
    for group in ("T", "kappa", "beta", "hs_hat"):  # None where undefined (e.g. rigid: kappa)
        a, b = getattr(got, group), getattr(want, group)
        assert (a is None and b is None) or a == pytest.approx(b, rel=1e-13), group
    _assert_invariant(name, case, s)


@pytest.mark.parametrize("scale", SCALES[:2], ids=["scale0", "scale1"])
def test_rigid_scalar_shortcut_is_invariant_too(scale):
    """simulate() runs a rigid wall as a scalar ODE (drainage_model/solver/rigid_shortcut.py)."""
    case = PROBLEMS["rigid-spring-contact"]
    ref = run_dimensionless(case, stepping=False)
    d = differences(run_dimensionless(scaled(case, *scale), stepping=False), ref)
    assert all(v <= TOL for v in d.values()), d


def test_absolute_tolerance_in_metres_breaks_exact_invariance():
    """Why the cases scale atol with h0: atol is an absolute bound in metres on the gap error,
    so a fixed atol is a different error control at another h0 and the (converged-to-rtol)
    curves differ by the time error, not by rounding (~1e-15). Here h0 is 10x larger and atol
    10x tighter than scaled: measured 1.6e-9 (gap), 8.9e-9 (force); small, because the pressure
    term of the error norm, relative and so scale free, sets most of the steps. (A looser
    atol, at h0 / 10, changes nothing: 4e-15.)"""
    case = scaled(PROBLEMS["layered-approach"], 10.0, 10.0, 1e3, 1e-2)
    s = case.scenario()
    fixed = dc.replace(s, numerics=dc.replace(s.numerics, atol=BASE.scenario().numerics.atol))
    d = differences(run_dimensionless(case, fixed), reference("layered-approach"))
    assert 1e-11 < d["central_gap"] < 1e-4
    assert 1e-11 < d["force"] < 1e-4
