"""Viscoelastic coatings: the Kelvin-chain layer inside the NDF/Newton system.

References: the creep form and its BDF consistency, the energy identity and the first-order
steady-approach factor Phi(Lambda) of a Kelvin-Voigt layer (Lambda = V tau / D) follow from the
correspondence principle (e.g. Christensen, *Theory of Viscoelasticity*, 1982, ch. 1-2; Lee &
Radok, J. Appl. Mech. 27, 438, 1960) applied to the small-deformation force laws of Davis,
Serayssol & Hinch (J. Fluid Mech. 163, 479, 1986); the Phi values are the tabulated first-order
integrals (half-space, Winkler g(L) = z - z^2 e^z E1(z) with z = 1/L, thin incompressible).
"""

from __future__ import annotations

import dataclasses as dc
import math

import numpy as np
import pytest

from drainage_model import Scenario
from drainage_model.physics.elastic_operator import elastic_matrix_for, elastic_operator_kind
from drainage_model.physics.radial_grid import stretched_grid
from drainage_model.physics.viscoelastic import creep_spectrum, prony_to_creep, rheology_lines
from drainage_model.scenario.errors import ParameterError, PlausibilityWarning
from drainage_model.scenario.parameters import Coating
from drainage_model.scenario.toml_io import (
    flatten_scenario,
    parameter_specs,
    scenario_from_dict,
    scenario_from_flat,
    scenario_to_dict,
)
from drainage_model.solver.film_model import DrainageModel
from drainage_model.solver.simulation import simulate
from drainage_model.solver.stepper import DrainageSolver

BASE = Scenario()
KV = dict(rheology="kelvin_voigt", retardation_time=5.0)
SLS = dict(rheology="standard_linear_solid", instantaneous_modulus=3e6, relaxation_time=2.0)
PRONY = dict(rheology="prony", prony_terms=((2e5, 0.1), (5e5, 1.0), (1e6, 10.0)))


def coated(scenario=BASE, **kw):
    return dc.replace(scenario, coating=dc.replace(scenario.coating, **kw))


def fixed(scenario=BASE, nodes=200, rtol=1e-6, end_time=None):
    """Explicit numerics (one run, no pilot), optionally a shorter run."""
    pr = scenario.protocol
    if end_time is not None:
        pr = dc.replace(pr, end_time=end_time, profile_times=())
    return dc.replace(scenario, protocol=pr,
                      numerics=dc.replace(scenario.numerics, radial_nodes=nodes, rtol=rtol))


def rigid(scenario):
    return dc.replace(scenario, coating=dc.replace(scenario.coating, model="rigid",
                                                   thickness=None, youngs_modulus=None,
                                                   poisson_ratio=None))


# ------------------------------------------------------------------------- creep spectra
def test_prony_conversion_is_the_inverse_of_the_relaxation_series():
    """Ebar(s) (J_0 + sum J_k/(1 + s lambda_k)) = 1 for all s (the operational modulus and
    compliance are reciprocal), J_0 = 1/E_0, J(inf) = 1/E_inf, and the retardation times
    interlace the relaxation times, also for terms spread over 8 decades."""
    for e_inf, moduli, taus in [(1.05e6, [2e5, 5e5, 1e6], [0.1, 1.0, 10.0]),
                                (1e5, [1e9, 1e7, 1e5, 1e3, 10.0], [1e-4, 1e-2, 1.0, 1e2, 1e4]),
                                (2e6, [1e6], [3.0])]:
        j0, jk, lam = prony_to_creep(e_inf, moduli, taus)
        e0 = e_inf + sum(moduli)
        assert j0 == pytest.approx(1 / e0, rel=1e-15)
        assert (j0 + math.fsum(jk)) * e_inf == pytest.approx(1.0, abs=1e-12)
        assert all(j > 0 for j in jk)
        bounds = list(taus) + [math.inf]
        for k, lk in enumerate(lam):  # tau_k < lambda_k < tau_{k+1}
            assert taus[k] < lk < bounds[k + 1]
        for s in np.geomspace(1e-6, 1e6, 25):
            ebar = e_inf + sum(e * s * t / (1 + s * t) for e, t in zip(moduli, taus, strict=True))
            jbar = j0 + sum(j / (1 + s * lk) for j, lk in zip(jk, lam, strict=True))
            assert ebar * jbar == pytest.approx(1.0, rel=1e-11)


def test_standard_linear_solid_and_kelvin_voigt_closed_forms():
    sls = creep_spectrum(Coating(**SLS))
    e_inf, e0, tau_r = 1.05e6, 3e6, 2.0
    assert sls.instantaneous_compliance == pytest.approx(1 / e0, rel=1e-15)
    assert sls.compliances[0] == pytest.approx(1 / e_inf - 1 / e0, rel=1e-14)
    assert sls.retardation_times[0] == pytest.approx(tau_r * e0 / e_inf, rel=1e-15)
    kv = creep_spectrum(Coating(rheology="kelvin_voigt", solid_viscosity=2.1e6))
    assert kv.instantaneous_compliance == 0.0
    assert kv.retardation_times == (2.0,) and kv.compliances == (1 / 1.05e6,)
    assert creep_spectrum(Coating()) is None


def test_show_lines_give_both_forms():
    text = "\n".join(rheology_lines(Coating(**SLS)))
    assert "relaxation time tau_1 = 2 s" in text and "retardation time lambda_1 = 5.71429 s" in text
    assert "J(inf) E_inf = 1" in text and "time-independent" in text
    assert "instantaneously rigid" in "\n".join(rheology_lines(Coating(**KV)))
    assert rheology_lines(Coating()) == []


# ------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("kw, name, words", [
    (dict(rheology="kelvin_voigt"), "coating.retardation_time", "solid_viscosity"),
    (dict(rheology="kelvin_voigt", retardation_time=-1.0), "coating.retardation_time", "-1"),
    (dict(rheology="kelvin_voigt", relaxation_time=1.0), "coating.retardation_time",
     "retardation time"),
    (dict(rheology="kelvin_voigt", retardation_time=1.0, solid_viscosity=1e6),
     "coating.solid_viscosity", "cannot be combined"),
    (dict(rheology="standard_linear_solid", relaxation_time=1.0), "coating.instantaneous_modulus",
     "> 0"),
    (dict(rheology="standard_linear_solid", instantaneous_modulus=1e6, relaxation_time=1.0),
     "coating.instantaneous_modulus", "youngs_modulus"),
    (dict(rheology="standard_linear_solid", instantaneous_modulus=1.05e6, relaxation_time=1.0),
     "coating.instantaneous_modulus", "youngs_modulus"),
    (dict(rheology="standard_linear_solid", instantaneous_modulus=3e6, retardation_time=1.0),
     "coating.relaxation_time", "relaxation time tau_R"),
    (dict(rheology="standard_linear_solid", instantaneous_modulus=3e6, relaxation_time=0.0),
     "coating.relaxation_time", "> 0"),
    (dict(rheology="prony"), "coating.prony_terms", "empty"),
    (dict(rheology="prony", prony_terms=((1e5, 2.0), (1e5, 1.0))),
     "coating.prony_terms[2].relaxation_time", "not after"),
    (dict(rheology="prony", prony_terms=((1e5, 1.0), (2e5, 1.0))),
     "coating.prony_terms[2].relaxation_time", "repeats"),
    (dict(rheology="prony", prony_terms=((0.0, 1.0),)), "coating.prony_terms[1].modulus", "> 0"),
    (dict(rheology="prony", prony_terms=((1e5, -1.0),)), "coating.prony_terms[1].relaxation_time",
     "> 0"),
    (dict(rheology="prony", prony_terms=tuple((1e5, 10.0**k) for k in range(6))),
     "coating.prony_terms", "at most 5"),
    (dict(rheology="maxwell"), "coating.rheology", "valid values"),
    (dict(model="rigid", thickness=None, youngs_modulus=None, poisson_ratio=None, **KV),
     "coating.rheology", "rigid"),
])
def test_bad_input_names_the_value(kw, name, words):
    with pytest.raises(ParameterError) as err:
        Coating(**kw)
    assert err.value.name == name
    assert words in str(err.value)


def test_scenario_file_keys_units_csv_and_flat_form(tmp_path):
    data = {"coating": {"rheology": "prony", "youngs_modulus": "1 MPa",
                        "prony_terms": [{"modulus": "0.2 MPa", "relaxation_time": "100 ms"},
                                        {"modulus": "0.5 MPa", "relaxation_time": "1 s"}]}}
    s = scenario_from_dict(data)
    assert s.coating.prony_terms == ((2e5, 0.1), (5e5, 1.0))
    assert scenario_from_dict(scenario_to_dict(s)) == s
    flat = flatten_scenario(s)
    assert list(flat) == [spec.name for spec in parameter_specs()]
    assert flat["coating.prony_modulus_2"] == 5e5 and flat["coating.prony_modulus_3"] is None
    assert scenario_from_flat(flat) == s
    fmu_like = {k: (0.0 if v is None and "prony" in k else v) for k, v in flat.items()}
    assert scenario_from_flat(fmu_like) == s  # the FMU's 0 = no term
    (tmp_path / "terms.csv").write_text(
        "# a Prony fit\nmodulus [MPa];relaxation_time [ms]\n0.2;100\n0.5;1000\n")
    (tmp_path / "case.toml").write_text(
        '[coating]\nrheology = "prony"\nyoungs_modulus = "1 MPa"\nprony_terms = "terms.csv"\n')
    from drainage_model.scenario.toml_io import load_scenario

    assert load_scenario(tmp_path / "case.toml").coating.prony_terms == ((2e5, 0.1), (5e5, 1.0))
    with pytest.raises(ParameterError, match="coating.prony_relaxation_time_1"):
        scenario_from_flat({"coating.rheology": "prony", "coating.prony_modulus_1": 1e5})


def test_relaxation_time_given_to_kelvin_voigt_or_retardation_time_to_sls_warns(tmp_path):
    (tmp_path / "case.toml").write_text(
        '[coating]\nrheology = "standard_linear_solid"\ninstantaneous_modulus = "3 MPa"\n'
        'relaxation_time = "2 s"\nretardation_time = "5 s"\n')
    from drainage_model.scenario.toml_io import load_scenario

    with pytest.warns(PlausibilityWarning, match="relaxation and retardation times differ"):
        load_scenario(tmp_path / "case.toml")


# ------------------------------------------------------------------------- limits
def _gap_diff(a, b):
    ra, rb = simulate(a, error_estimate=False), simulate(b, error_estimate=False)
    assert ra.time.shape == rb.time.shape
    return float(np.abs(ra.central_gap - rb.central_gap).max())


def test_tau_to_zero_is_the_elastic_solver():
    """tau = 1e-9 s: the layer's lag tau dw/dt ~ 1e-17 m, and with beta_k = c/(lambda_k + c)
    -> 1 the corrector gives q = sigma: the elastic run's central gap to 1e-15 m (measured
    5e-18 m KV, 1.6e-17 m SLS; the time error of either run, rtol 1e-6, is ~1e-13 m)."""
    el = fixed(end_time=90.0)
    assert _gap_diff(coated(el, rheology="kelvin_voigt", retardation_time=1e-9), el) < 1e-15
    sls = coated(el, rheology="standard_linear_solid", instantaneous_modulus=3e6,
                 relaxation_time=1e-9)
    assert _gap_diff(sls, el) < 1e-15


def test_tau_to_infinity_is_glassy_or_rigid():
    """tau = 1e12 s over a 90 s run: the SLS is the elastic layer of its glassy modulus E_0,
    the Kelvin-Voigt layer a rigid wall (same grid, the stepper's rigid path), to 1e-15 m
    (measured 3.4e-19 and 3.7e-18 m: the creep over the run is ~t/tau = 1e-10 of the
    deformation)."""
    el = fixed(end_time=90.0)
    sls = coated(el, rheology="standard_linear_solid", instantaneous_modulus=3e6,
                 relaxation_time=1e12)
    assert _gap_diff(sls, coated(el, youngs_modulus=3e6)) < 1e-15
    kv = coated(el, rheology="kelvin_voigt", retardation_time=1e12)
    assert _gap_diff(kv, rigid(el)) < 1e-15


# ------------------------------------------------------------------------- creep
class CreepModel(DrainageModel):
    """The layer alone under a constant stress ``p0`` applied at t = 0 (no film): the gap
    rows' right-hand side is the creep rate of that load, ``K sum_k (j_k/lambda_k)(p0 -
    q_k)``, so the stress stays p0 and the q_k integrate lambda q' + q = p0 through the
    solver's own predictor, corrector (with q eliminated), error control and dense output.
    Its Newton matrix is the exact one, ``G_eff + c K sum_k (j_k/lambda_k) beta_k``."""

    def __init__(self, scenario, grid, elastic_matrix, counters, *, p0):
        super().__init__(scenario, grid, elastic_matrix, counters)
        self.p0 = p0

    def newton_rhs(self, t, y, h):
        return self.K[:self.n] @ (self.layer.chain.rate @ (self.p0[None, :] - self.layer.q(y)))

    def newton_jacobian(self, t, p):
        return np.zeros((6, self.n))

    def iteration_matrix(self, c, J):
        ve = self.layer.chain
        s = ve.compliance(c) + c * float(ve.rate @ ve.beta(c))
        return s * self.K[:self.n]


def creep_harness(scenario, p0, **kw) -> DrainageSolver:
    """The NDF solver on :class:`CreepModel`, starting from the stress ``p0``."""
    sol = DrainageSolver(scenario, model_type=lambda *a: CreepModel(*a, p0=p0), **kw)
    sol.integrator.D[0, :sol.n] = p0
    return sol


@pytest.mark.parametrize("model", ["half_space", "layered"])
@pytest.mark.parametrize("rheology", [KV, SLS, PRONY], ids=["kv", "sls", "prony"])
def test_constant_stress_creep_is_exact(model, rheology):
    """w(r, t) = K_1 p0 (1 - nu^2) J(t), with K_1 the operator of unit reduced modulus built
    on its own (E* = 1, the same nu and layer). At rtol 1e-8 (atol 1e-16 m, so that the
    per-step gap tolerance is rtol h ~ 4.5e-14 m) measured max |w - w_exact| = 3.2e-14 ...
    1.1e-13 m (<= 2.5 rtol h, <= 1.5e-7 of w; global = accumulated local errors); asserted
    < 10 rtol h."""
    sc = coated(BASE, model=model, thickness=None if model == "half_space" else 54e-6,
                **rheology)
    sc = dc.replace(sc, apparatus=dc.replace(sc.apparatus, spring_constant=math.inf),
                    protocol=dc.replace(sc.protocol, drive_velocity=0.0, profile_times=()),
                    numerics=dc.replace(sc.numerics, atol=1e-16))  # rtol h the tolerance
    grid = stretched_grid(sc.outer_radius, 80, 2.5 * math.sqrt(2 * 0.0191 * 1974e-9))
    r = grid.r[:-1]
    a = 150e-6
    p0 = 2e4 * np.where(r < a, 1 - (r / a) ** 2, 0.0) ** 1.5  # Hertz-like, 20 kPa
    sol = creep_harness(sc, p0, grid=grid, rtol=1e-8)
    nu = sc.coating.poisson_ratio
    unit = dc.replace(sc, coating=dc.replace(
        sc.coating, rheology="elastic", youngs_modulus=1 - nu**2, retardation_time=0.0,
        instantaneous_modulus=0.0, relaxation_time=0.0, prony_terms=()))
    K1 = elastic_matrix_for(unit, grid)[:, :-1]
    spec = creep_spectrum(sc.coating)
    times = np.linspace(0.5, 60.0, 120)
    ts, ys = sol.integrate(60.0, times)
    err, wmax = 0.0, 0.0
    for t, y in zip(ts, ys, strict=True):
        w = sol.profile_at(t, y)[3]
        exact = K1 @ p0 * (1 - nu**2) * float(spec.compliance(t))
        assert np.allclose(y[:sol.n], p0, rtol=0, atol=1e-9 * p0.max())  # the load stays
        err = max(err, float(np.abs(w - exact).max()))
        wmax = max(wmax, float(np.abs(exact).max()))
    assert err < 10 * 1e-8 * (1974e-9 + wmax)  # 10 rtol h: the per-step gap tolerance


# ------------------------------------------------------------------------- steady approach
def _phi(kind, lam, compliances, nodes=300):
    """Phi(Lambda) measured: (F_rigid - F_KV)/(F_rigid - F_elastic) at D = 1 um under
    prescribed motion (same grid, t >> tau), extrapolated to zero compliance."""
    R, V, Dm = 0.0191, 62e-9, 1e-6
    h0 = Dm * (1 + max(14 * lam, 4))  # the start's transient decays as e^-(h0-D)/(V tau)
    if kind == "half_space":
        coat = dict(model="half_space", thickness=None, youngs_modulus=2.4515e7)  # eps = 1e-3
        rmax = 0.5 * R  # the half-space's 1/r far field: 0.1 R costs 8e-4 (measured)
    elif kind == "thin":  # thin incompressible: nu = 1/2, a 2 um layer (eps ~ 3e-6)
        coat = dict(model="layered", thickness=2e-6, poisson_ratio=0.5, youngs_modulus=1e5)
        rmax = 0.1 * R
    else:  # Winkler: nu = 0, a 2 um layer on the thin-layer operator
        coat = dict(model="layered", thickness=2e-6, poisson_ratio=0.0, youngs_modulus=1.26e5)
        rmax = 0.1 * R
    sc = dc.replace(BASE, fluid=dc.replace(BASE.fluid, shifted_plane=0.0),
                    apparatus=dc.replace(BASE.apparatus, spring_constant=math.inf,
                                         initial_gap=h0),
                    protocol=dc.replace(BASE.protocol, end_time=(h0 - Dm) / V + 1,
                                        profile_times=()),
                    numerics=dc.replace(BASE.numerics, radial_nodes=nodes, rtol=1e-8,
                                        outer_radius=rmax))
    grid = stretched_grid(rmax, nodes - 1, 2.5 * math.sqrt(2 * R * Dm))

    def force(s):
        sol = DrainageSolver(s, grid=grid, rtol=1e-8)
        sol.advance_to((h0 - Dm) / V)
        return sol.outputs().hydrodynamic_force

    F_r = force(rigid(sc))
    phis = []
    for scale in compliances:
        c = coated(sc, **{**coat, "youngs_modulus": coat["youngs_modulus"] * scale})
        if kind != "half_space":
            assert elastic_operator_kind(c, grid) == "thin_layer"
        F_e = force(c)
        F_k = force(coated(c, rheology="kelvin_voigt", retardation_time=lam * Dm / V))
        phis.append((F_r - F_k) / (F_r - F_e))
    return 2 * phis[1] - phis[0]  # first order in the compliance (Richardson)


@pytest.mark.parametrize("kind, lam, table", [
    ("half_space", 0.1, 0.86139), ("half_space", 1.0, 0.44792),
    ("winkler", 0.3, 0.66401), ("winkler", 3.0, 0.20777),
    ("thin", 0.1, 0.81154), ("thin", 1.0, 0.34357),
])
def test_steady_approach_phi_table(kind, lam, table):
    """F = F_rigid [1 - c_el eps Phi(Lambda)] at first order in the compliance, Lambda =
    V tau/D. Measured at eps = 1e-3 and 5e-4 (half-space eps = eta V R^1.5/(E* D^2.5);
    Winkler (12/5) eta R delta V/(M D^3) = 4.5e-3 and half), linear extrapolation: all seven
    tabulated Lambda within 2.0e-4 (half-space, r_max = 0.5 R) and 3.8e-4 (Winkler); the grid
    (300 vs 600 nodes) changes them by < 2e-5. The thin incompressible layer at eps ~ 3e-6
    (a compliance so small that the extrapolation changes Phi by 1e-5): 1.5e-5 at Lambda = 1.
    Asserted to 1e-3."""
    assert _phi(kind, lam, (1.0, 2.0)) == pytest.approx(table, abs=1e-3)


# ------------------------------------------------------------------------- energy
def _simpson(t, f):
    """Cumulative Simpson's rule on an even number of equal intervals (every other point)."""
    dt = t[1] - t[0]
    return dt / 3 * (f[0:-2:2] + 4 * f[1:-1:2] + f[2::2]).cumsum()


@pytest.mark.parametrize("rheology", [KV, PRONY], ids=["kv", "prony"])
def test_layer_energy_identity(rheology):
    """Work done on the layer's retarded part = stored + dissipated, dissipation >= 0:
    int <sigma, K sum j_k q_k'> dt = Delta(1/2 sum j_k <q_k, K q_k>) + int sum (j_k/lambda_k)
    <sigma - q_k, K (sigma - q_k)> dt (the instantaneous part is an exact derivative). With
    the W-symmetric discrete power it holds exactly for the semi-discrete system, so what is
    left is the time integration: measured 1.3e-7 (KV), 3.3e-8 (Prony; 1.2e-7 SLS) of the
    work, the same at rtol 1e-6 and 1e-8 and with 4x the Simpson points: the stress and the
    q_k are controlled to max(rtol, 1e-6) of the pressure (RTOL_PRESSURE_MIN); asserted
    < 1e-6. The forward discrete power <sigma, K g> (W K is not symmetric on the stretched
    grid) differs by the space discretisation: measured 1.9e-4 (KV) / 1.4e-4 (Prony)."""
    sc = fixed(coated(**rheology), nodes=120, rtol=1e-8, end_time=110.0)
    sol = DrainageSolver(sc)
    t = np.linspace(0.0, 110.0, 2401)
    ts, ys = sol.integrate(110.0, t[1:])
    ys = np.vstack((np.zeros(sol.n_state), ys))
    power = np.array([sol.layer_power(y) for y in ys])
    diss = np.array([sol.layer_dissipation(y) for y in ys])
    stored = np.array([sol.layer_energy(y) - 0.5 * sol.model.layer.chain.j0 * float(
        (sol.W * y[:sol.n]) @ (sol.K[:sol.n] @ y[:sol.n])) for y in ys])  # branches only
    work = _simpson(t, power)
    dissipated = _simpson(t, diss)
    assert np.all(diss >= 0)
    residual = work - (stored[2::2] - stored[0]) - dissipated
    assert np.abs(residual).max() / np.abs(work).max() < 1e-6
    forward = _simpson(t, np.array([sol.layer_power(y, symmetric=False) for y in ys]))
    assert np.abs(forward - work).max() / np.abs(work).max() < 1e-3


# ------------------------------------------------------------------------- state, runs
@pytest.mark.parametrize("rheology", [KV, PRONY], ids=["kv", "prony"])
def test_state_round_trip_is_bit_identical(rheology):
    sc = fixed(coated(**rheology), nodes=80, rtol=1e-6)
    a = DrainageSolver(sc)
    a.advance_to(40.0)
    state = a.get_state()
    assert state["D"].shape[1] == a.n_state == a.n_y + a.model.layer.chain.m * a.n
    a.advance_to(90.0)
    b = DrainageSolver(sc)
    b.set_state({k: v.copy() for k, v in state.items()})
    b.advance_to(90.0)
    np.testing.assert_array_equal(a.state_vector, b.state_vector)
    assert a.stats == b.stats


def test_elastic_solver_has_no_chain():
    sol = DrainageSolver(fixed(nodes=60))
    assert sol.model.layer is None and sol.n_state == sol.n_y
    assert "ve_J" not in sol.get_state()


@pytest.mark.parametrize("rheology", [KV, SLS], ids=["kv", "sls"])
def test_prescribed_motion_with_motor_stop(rheology):
    """A Kelvin-Voigt layer under prescribed motion starts from, and restarts at the motor
    stop with, the consistent (rigid-like) stress; the run meets its accuracy target."""
    sc = dc.replace(coated(**rheology),
                    apparatus=dc.replace(BASE.apparatus, spring_constant=math.inf),
                    protocol=dc.replace(BASE.protocol, motor_stop_time=40.0, end_time=60.0,
                                        profile_times=()))
    res = simulate(sc)
    assert res.error_estimate.met
    assert res.stats["rejected_steps"] < 0.2 * res.stats["steps"]


def test_memory_softens_then_relaxes_to_the_long_time_modulus():
    """At the same instant an SLS layer (E_inf = 1.05 MPa, E_0 = 3 MPa) is stiffer than the
    elastic layer of E_inf (smaller central deformation) and softer than that of E_0."""
    runs = [simulate(fixed(s, nodes=150, rtol=1e-6), error_estimate=False)
            for s in (coated(youngs_modulus=3e6), coated(**SLS), BASE)]
    w = [r.central_deformation[-1] for r in runs]
    assert w[0] < w[1] < w[2]


def test_kelvin_voigt_on_a_preloaded_spring_starts_consistent():
    """Applied force on the spring: the film carries the load at t = 0; an instantaneously
    rigid layer needs the consistent stress of that start (the force kept, the spring's rate
    free): the run takes no more rejected steps than a handful."""
    sc = dc.replace(coated(**KV), apparatus=dc.replace(BASE.apparatus, applied_force=1e-4))
    res = simulate(fixed(sc, nodes=100, rtol=1e-6, end_time=30.0), error_estimate=False)
    assert res.stats["rejected_steps"] <= 5
    assert res.hydrodynamic_force[0] == pytest.approx(1e-4, rel=1e-6)
