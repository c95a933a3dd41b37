"""What a Result says about contact and shapes.

* No gaps a rounding off zero: a gap that closes to 0 at contact ends a rounding error either
  side of zero (the root finder's tolerance; which side depends on the machine's last bits); it
  is stored as exactly 0 and a negative raw value is kept in ``extra["clamped_gap"]``.
* Profile times after the contact that ended a run are listed in
  ``Result.unreached_profile_times`` (and :meth:`Result.unreached_profiles_message`).
* A wimple has two radii (the paper's Fig. 3a): r_d1, the outer dimple radius
  (``dimple_radii[-1]``), and r_d2, the inner one (``secondary_radius``).
"""

from __future__ import annotations

import dataclasses as dc
import math

import numpy as np
import pytest

from drainage_model.physics.morphology import classify_profile
from drainage_model.scenario.parameters import Coating, Scenario
from drainage_model.solver.result import Profile, Result
from drainage_model.solver.simulation import simulate


def prescribed(model: str = "layered", hs: float = 10e-9, end: float = 60.0,
               profile_times: tuple[float, ...] = (), nodes: int | None = 60) -> Scenario:
    """Fig. 4b under prescribed motion (k = inf): the film closes before ``end``."""
    s = Scenario.default()
    coating = Coating() if model == "layered" else Coating(
        model="rigid", thickness=None, youngs_modulus=None, poisson_ratio=None)
    return dc.replace(
        s, coating=coating, fluid=dc.replace(s.fluid, shifted_plane=hs),
        apparatus=dc.replace(s.apparatus, spring_constant=math.inf),
        protocol=dc.replace(s.protocol, end_time=end, profile_times=profile_times),
        numerics=dc.replace(s.numerics, radial_nodes=nodes))


def tiny_result(gaps: list[float], profile_gap: list[float], scenario=None) -> Result:
    n = len(gaps)
    z = np.zeros(n)
    r = np.linspace(0.0, 1e-4, len(profile_gap))
    prof = Profile(1.0, r, np.asarray(profile_gap), np.zeros(r.size), np.zeros(r.size),
                   "convex", ())
    return Result(scenario=scenario, time=np.arange(n, dtype=float),
                  central_gap=np.asarray(gaps), hydrodynamic_force=z, separation=z - 1e-9,
                  spring_deflection=z, motor_position=z, minimum_gap=np.asarray(gaps),
                  minimum_gap_radius=z, central_deformation=z, profiles=[prof],
                  shape_class="convex", dimple_radii=(), contact=None, stats={})


# ------------------------------------------------------------------------- negative gaps
def test_negative_gaps_are_stored_as_zero_with_a_note():
    res = tiny_result([2e-9, 1e-9, -4.2e-22], [-1e-22, 5e-10, 1e-9])
    assert res.central_gap[-1] == 0.0 and res.minimum_gap[-1] == 0.0
    assert res.profiles[0].gap[0] == 0.0 and res.profiles[0].gap[1] == 5e-10
    assert res.extra["clamped_gap"] == -4.2e-22
    np.testing.assert_array_equal(res.separation, -1e-9)  # not a film thickness: kept
    clean = tiny_result([2e-9, 0.0], [0.0, 1e-9])
    assert "clamped_gap" not in clean.extra
    # not rounding: a film continued past contact with a shifted plane (h > -h_s) is kept
    continued = tiny_result([2e-9, -3e-9], [-3e-9, 1e-9])
    assert continued.minimum_gap[-1] == -3e-9 and "clamped_gap" not in continued.extra


def test_a_gap_a_rounding_above_zero_is_stored_as_exactly_zero():
    """A gap a rounding above 0 (1.06e-22 m, where the contact root falls above 0) is stored
    as exactly 0, as one a rounding below is, so no summary prints "1.059e-13 nm"."""
    res = tiny_result([2e-9, 1e-9, 1.06e-22], [1.06e-22, 5e-10, 1e-9])
    assert res.minimum_gap[-1] == 0.0 and res.central_gap[-1] == 0.0
    assert res.profiles[0].gap[0] == 0.0
    assert "clamped_gap" not in res.extra  # nothing below 0: no note
    # 1e-9 h0 (h0 = 1 um without a scenario) bounds the band: a real 2 fm film is kept
    kept = tiny_result([2e-9, 2e-15], [2e-15, 1e-9])
    assert kept.minimum_gap[-1] == 2e-15


def test_contact_under_prescribed_motion_reports_no_negative_gap():
    """Contact under prescribed motion stores no negative gap, even where the contact root
    lands a rounding below 0 (e.g. -4.2e-22 m)."""
    res = simulate(prescribed(), error_estimate=False)
    assert res.contact is not None
    assert np.all(res.minimum_gap >= 0.0) and np.all(res.central_gap >= 0.0)
    # exact by construction: the contact root lands within rounding of 0 (either side, by the
    # last bits of the step sequence) and such a gap is stored as 0; below it, a note remains
    assert res.minimum_gap[-1] == 0.0
    assert -1e-18 < res.extra.get("clamped_gap", 0.0) <= 0.0


def test_stats_name_the_rtol_without_an_error_estimate():
    """stats["rtol"] is set without an error estimate too, not only by the accuracy plan."""
    res = simulate(prescribed("rigid", hs=0.0, end=2.0, nodes=40), error_estimate=False)
    assert res.stats["radial_nodes"] == 40
    from drainage_model.solver.numerics_plan import rtol_for

    assert res.stats["rtol"] == rtol_for(prescribed("rigid", hs=0.0, end=2.0, nodes=40))
    given = prescribed("rigid", hs=0.0, end=2.0, nodes=40)
    given = dc.replace(given, numerics=dc.replace(given.numerics, rtol=1e-5))
    assert simulate(given, error_estimate=False).stats["rtol"] == 1e-5


# --------------------------------------------------------------------- unreached profiles
def test_profiles_after_contact_are_recorded_as_not_reached():
    """Profiles requested after contact (40 s, 59 s) are recorded as not reached, with a message."""
    res = simulate(prescribed("rigid", hs=0.0, profile_times=(10.0, 40.0, 59.0), nodes=None))
    assert res.contact is not None and res.contact.time < 40.0
    assert [p.time for p in res.profiles] == [10.0]
    assert res.unreached_profile_times == (40.0, 59.0)
    msg = res.unreached_profiles_message()
    assert msg.startswith("protocol.profile_times: no profile at 40 s, 59 s: the run stopped "
                          "at contact at t = 31.8")
    full = simulate(prescribed("rigid", hs=0.0, end=20.0, profile_times=(10.0,), nodes=None))
    assert full.unreached_profile_times == () and full.unreached_profiles_message() is None


# ------------------------------------------------------------------------ wimple radii
def test_wimple_with_a_central_minimum_has_both_radii():
    r = np.linspace(0.0, 3.0, 301)
    h = 1.0 + 0.1 * np.sin(np.pi * r) ** 2 * (r < 1.0) + (r > 1.5) * (r - 1.5) ** 2
    h[(r >= 1.0) & (r <= 1.5)] -= 0.05 * np.sin(np.pi * (r[(r >= 1.0) & (r <= 1.5)] - 1.0)
                                                 / 0.5)
    m = classify_profile(r, h, 1e-6)
    assert m.shape_class == "wimple" and m.minima_radii[0] == 0.0
    assert m.primary_radius == pytest.approx(1.25, abs=0.02)   # the outer trough
    assert m.secondary_radius == pytest.approx(0.5, abs=0.02)  # the ridge around the centre
    convex = classify_profile(r, 1.0 + r**2, 1e-6)
    assert convex.secondary_radius is None and convex.primary_radius is None


def test_fig4b_final_wimple_reports_r_d1_and_r_d2():
    """The built-in case ends as a wimple: a central minimum, a ridge, an outer trough."""
    res = simulate(Scenario.default())
    assert res.shape_class == "wimple"
    assert len(res.dimple_radii) == 1  # one off-centre minimum: the outer trough, r_d1
    assert res.secondary_radius is not None
    assert 0.0 < res.secondary_radius < res.dimple_radii[-1]
    prof = res.profiles[0]
    assert prof.time == 71.2
    assert (prof.shape_class == "wimple") == (prof.secondary_radius is not None)
