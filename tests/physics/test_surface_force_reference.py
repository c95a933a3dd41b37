"""drainage_model.physics.surface_force_reference: every closed form against its ODE or
quadrature, and the reference tables (Derjaguin forces, constant-force drainage of a rigid sphere
with vdW, the flat-disk curves of Wang & Frechette 2018 Fig. 6a after Chan, Klaseboer & Manica
2011, the free sphere of Davis, Serayssol & Hinch 1986, the dry Hertz impact) to the printed
digits: a tolerance of half a unit of the last printed digit.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from drainage_model.physics import rigid_reference
from drainage_model.physics import surface_force_reference as sfr

# the paper's sphere (Wang & Frechette 2018) and the constant-force drainage case
R = 19.1e-3
A = 4e-19
K = 165.3
ETA = 0.2
F0 = 0.19e-3
H_STOP = 150e-9
HS = 35e-9
NM = 1e-9


def half_unit(printed: str) -> float:
    """Half a unit of the last printed digit of ``printed`` (plain or e-notation)."""
    mantissa, _, exponent = printed.lower().partition("e")
    decimals = len(mantissa.partition(".")[2])
    return 0.5 * 10.0 ** (-decimals) * 10.0 ** int(exponent or 0)


def close_to(value: float, printed: str) -> bool:
    return abs(value - float(printed)) <= half_unit(printed) * (1 + 1e-9)


# ---------------------------------------------------------------------------------------------
# Derjaguin forces
# ---------------------------------------------------------------------------------------------

def test_vdw_paper_check():
    F = sfr.derjaguin_vdw_force(20e-9, R, A)
    assert F < 0
    assert close_to(-F / 1e-6, "3.18")  # |F| = 3.18 uN
    assert F == pytest.approx(-A * R / (6 * (20e-9) ** 2), rel=1e-15)


@pytest.mark.parametrize("z0, dgamma, pi_min", [(0.3e-9, "0.0884", "-3.03e8"),
                                                (1e-9, "0.00796", "-8.17e6")])
def test_dmt_pull_off_and_9_3_law(z0, dgamma, pi_min):
    # W(z0) = -(A/12 pi z0^2)(1 - 1/4) = -A/(16 pi z0^2) = -Delta_gamma
    assert sfr.vdw_plate_energy(z0, A, z0) == pytest.approx(-A / (16 * math.pi * z0**2),
                                                            rel=1e-14)
    assert close_to(sfr.dmt_adhesion_energy(A, z0), dgamma)
    F = sfr.derjaguin_vdw_force(z0, R, A, z0=z0)
    assert F == pytest.approx(-2 * math.pi * R * sfr.dmt_adhesion_energy(A, z0), rel=1e-14)
    assert F == pytest.approx(sfr.dmt_pull_off_force(R, A, z0), rel=1e-14)
    assert F == pytest.approx(-A * R / (8 * z0**2), rel=1e-14)
    # Pi(z0) = 0, most negative Pi = -A/(9 sqrt3 pi z0^3) at 3^{1/6} z0
    assert sfr.vdw_disjoining_pressure(z0, A, z0) == 0.0
    h_min = 3 ** (1 / 6) * z0
    P_min = sfr.vdw_disjoining_pressure(h_min, A, z0)
    assert P_min == pytest.approx(-A / (9 * math.sqrt(3) * math.pi * z0**3), rel=1e-13)
    assert close_to(P_min, pi_min)
    for dh in (1e-3 * z0, -1e-3 * z0):
        assert sfr.vdw_disjoining_pressure(h_min + dh, A, z0) > P_min


@pytest.mark.parametrize("z0", [None, 0.5e-9])
def test_plate_energy_is_integral_of_disjoining_pressure(z0):
    for h in (0.7e-9, 3e-9, 40e-9):
        dh = 1e-6 * h
        dW = (sfr.vdw_plate_energy(h + dh, A, z0) - sfr.vdw_plate_energy(h - dh, A, z0))
        assert -dW / (2 * dh) == pytest.approx(sfr.vdw_disjoining_pressure(h, A, z0), rel=1e-8)


@pytest.mark.parametrize("z0", [None, 0.5e-9])
@pytest.mark.parametrize("r_max", [None, 2e-4])
def test_derjaguin_vdw_equals_integrated_pressure(z0, r_max):
    D = 1.2e-9

    def integrand(r):
        return 2 * math.pi * r * float(sfr.vdw_disjoining_pressure(D + r**2 / (2 * R), A, z0))

    top = 20 * math.sqrt(2 * R * D)
    F = quad(integrand, 0, top, epsabs=0, epsrel=1e-13, limit=200)[0]
    if r_max is not None:
        F += quad(integrand, top, r_max, epsabs=0, epsrel=1e-13, limit=200)[0]
    else:
        F += 2 * math.pi * R * float(sfr.vdw_plate_energy(D + top**2 / (2 * R), A, z0))
    assert sfr.derjaguin_vdw_force(D, R, A, z0=z0, r_max=r_max) == pytest.approx(F, rel=1e-10)


def test_debye_lengths_1to1_water():
    for c_mM, printed in [(0.1, "30.40"), (1.0, "9.614"), (10.0, "3.040"), (100.0, "0.9614")]:
        assert close_to(sfr.salt_debye_length(c_mM) / NM, printed)  # mol/m^3 = mM


def test_double_layer_paper_check():
    assert close_to(sfr.double_layer_interaction_constant(-0.05, -0.05)
                    / float(sfr.double_layer_gamma(-0.05)) ** 2, "9.21e-11")
    for debye in (9.614e-9, sfr.salt_debye_length(1.0)):
        F5, F20 = sfr.derjaguin_double_layer_force([5e-9, 20e-9], R, debye, -0.05, -0.05)
        assert close_to(F5, "2.2177e-5")
        assert close_to(F20, "4.66e-6")


@pytest.mark.parametrize("r_max", [None, 1e-5])
def test_double_layer_equals_integrated_pressure(r_max):
    debye, psi1, psi2, T, eps_r = 9.614e-9, -0.05, -0.03, 298.15, 78.4
    kappa = 1 / debye
    # n from kappa^2 = 2 n e^2/(eps eps0 k T); Pi = 64 n k T gamma1 gamma2 e^{-kappa h}
    n = kappa**2 * eps_r * sfr.VACUUM_PERMITTIVITY * sfr.BOLTZMANN * T / (
        2 * sfr.ELEMENTARY_CHARGE**2)
    g12 = float(sfr.double_layer_gamma(psi1, T) * sfr.double_layer_gamma(psi2, T))
    D = 5e-9

    def integrand(r):
        return 2 * math.pi * r * 64 * n * sfr.BOLTZMANN * T * g12 * math.exp(
            -kappa * (D + r**2 / (2 * R)))

    top = math.sqrt(2 * R * 80 / kappa) if r_max is None else r_max  # e^{-80}: the tail
    F = quad(integrand, 0, top, epsabs=0, epsrel=1e-12, limit=200)[0]
    assert sfr.derjaguin_double_layer_force(D, R, debye, psi1, psi2, T=T, eps_r=eps_r,
                                            r_max=r_max) == pytest.approx(F, rel=1e-10)


def test_spring_jump_in():
    DJ = sfr.spring_jump_in_distance(A, R, K)
    assert close_to(DJ / NM, "24.88")
    # the vdW stiffness AR/(3D^3) equals k there
    assert A * R / (3 * DJ**3) == pytest.approx(K, rel=1e-14)


# ---------------------------------------------------------------------------------------------
# Constant-force drainage of a rigid sphere with vdW
# ---------------------------------------------------------------------------------------------

CASES = {
    "no vdW": dict(),
    "vdW": dict(A=A),
    "vdW + spring": dict(A=A, k=K),
    "vdW + hs": dict(A=A, hs=HS),
    "vdW + hs + spring": dict(A=A, hs=HS, k=K),
}
TIMES = [2.0, 5.0, 10.0, 15.0, 20.0, 29.0]
TABLE = {  # D in nm; None = contact
    "no vdW": ["113.787446", "75.179423", "37.679638", "18.884890", "9.465034", "2.729833"],
    "vdW": ["113.774943", "75.146040", "37.596226", "18.709450", "9.105592", "0.867441"],
    "vdW + spring": ["114.289135", "77.017041", "40.757777", "21.829672", "11.628990",
                     "2.922542"],
    "vdW + hs": ["105.321134", "57.666077", "11.046775", None, None, None],
    "vdW + hs + spring": ["106.101899", "60.508476", "15.987133", None, None, None],
}
CONTACT = {  # (contact time, contact gap): * in the table = time at D = 0.05 nm
    "no vdW": (None, 0.0),
    "vdW": ("29.385118", 0.0),
    "vdW + spring": ("32.1011", 0.05e-9),
    "vdW + hs": ("11.319125", 0.0),
    "vdW + hs + spring": ("12.2677", 0.05e-9),
}


def test_drainage_time_scale():
    assert close_to(sfr.drainage_time_scale(R, ETA, F0), "7.238428")


@pytest.mark.parametrize("name", list(CASES))
@pytest.mark.parametrize("method", ["auto", "ode"])
def test_constant_force_table(name, method):
    D = sfr.rigid_constant_force_gap(TIMES, H_STOP, R, ETA, F0, method=method, **CASES[name])
    for value, printed in zip(D, TABLE[name], strict=True):
        if printed is None:
            assert math.isnan(value)
        else:
            assert close_to(value / NM, printed), (name, value / NM, printed)
    printed, gap = CONTACT[name]
    t_c = sfr.rigid_constant_force_contact_time(H_STOP, R, ETA, F0, contact_gap=gap,
                                                method=method, **CASES[name])
    if printed is None:
        assert t_c == math.inf
    else:
        assert close_to(t_c, printed), (name, t_c, printed)
        # the gap function agrees: D(t_c) = contact gap, NaN just after
        D_c = sfr.rigid_constant_force_gap([t_c * (1 - 1e-9), t_c * (1 + 1e-9)], H_STOP, R, ETA,
                                           F0, contact_gap=gap, method=method, **CASES[name])
        assert D_c[0] >= gap - 1e-15 and D_c[0] < gap + 1e-10
        assert math.isnan(D_c[1])


def test_contact_time_at_zero_gap_with_spring():
    """The time at D = 0 with the spring is finite (the ODE in (D/D0)^p is regular there)."""
    for kw in (dict(A=A, k=K), dict(A=A, hs=HS, k=K)):
        t0 = sfr.rigid_constant_force_contact_time(H_STOP, R, ETA, F0, **kw)
        t5 = sfr.rigid_constant_force_contact_time(H_STOP, R, ETA, F0, contact_gap=0.05e-9, **kw)
        assert t5 < t0 < t5 + 0.01
        # independent check: t(0) = int_0^{D0} 6 pi eta R^2 x^2/((x + hs)(F(x) x^2 + a_v)) dx
        hs = kw.get("hs", 0.0)

        def dtdx(x, hs=hs):
            return 6 * math.pi * ETA * R**2 * x**2 / (
                (x + hs) * ((F0 - K * (H_STOP - x)) * x**2 + A * R / 6))

        assert t0 == pytest.approx(quad(dtdx, 0, H_STOP, epsabs=0, epsrel=1e-13)[0], rel=1e-10)


@pytest.mark.parametrize("kw", [dict(), dict(A=A), dict(hs=HS), dict(A=A, hs=HS),
                                dict(A=A, hs=5e-9), dict(A=1e-20, hs=80e-9)])
def test_closed_forms_against_plain_ode(kw):
    """The closed forms against solve_ivp of the untransformed ODE in D (rtol 1e-12)."""
    a_v = kw.get("A", 0.0) * R / 6
    hs = kw.get("hs", 0.0)
    drag = 6 * math.pi * ETA * R**2
    t_c = sfr.rigid_constant_force_contact_time(H_STOP, R, ETA, F0, **kw)
    t = np.linspace(0, min(0.9 * t_c, 40.0), 12)
    sol = solve_ivp(lambda _t, y: [-(y[0] + hs) * (F0 + a_v / y[0] ** 2) / drag],
                    (0, t[-1]), [H_STOP], method="DOP853", t_eval=t, rtol=1e-12, atol=1e-24)
    closed = sfr.rigid_constant_force_gap(t, H_STOP, R, ETA, F0, **kw)
    np.testing.assert_allclose(closed, sol.y[0], rtol=1e-9, atol=0)
    # and t(D) inverts D(t)
    np.testing.assert_allclose(sfr.rigid_constant_force_time(closed, H_STOP, R, ETA, F0, **kw),
                               t, rtol=1e-9, atol=1e-12)


def test_hs0_closed_form_explicit():
    t = np.array([0.0, 3.0, 17.0])
    TR = 6 * math.pi * ETA * R**2 / F0
    a_v = A * R / 6
    D2 = (H_STOP**2 + a_v / F0) * np.exp(-2 * t / TR) - a_v / F0
    np.testing.assert_allclose(sfr.rigid_constant_force_gap(t, H_STOP, R, ETA, F0, A=A),
                               np.sqrt(D2), rtol=1e-14)
    assert sfr.rigid_constant_force_contact_time(H_STOP, R, ETA, F0, A=A) == pytest.approx(
        TR / 2 * math.log(1 + F0 * H_STOP**2 / a_v), rel=1e-14)


@pytest.mark.parametrize("hs, c", [(35e-9, 6.3e-9), (1e-9, 20e-9), (50e-9, 1e-9)])
def test_antiderivative_by_finite_differences(hs, c):
    for x in (0.0, 0.3e-9, 4e-9, 30e-9, 150e-9):
        dx = 1e-4 * max(x, c, hs) * 1e-2
        G = sfr.vdw_drainage_antiderivative
        dG = (G(x + dx, hs, c) - G(x - dx, hs, c)) / (2 * dx) if x > 0 else (
            -3 * G(0.0, hs, c) + 4 * G(dx, hs, c) - G(2 * dx, hs, c)) / (2 * dx)
        exact = x**2 / ((x + hs) * (x**2 + c**2))
        assert dG == pytest.approx(exact, rel=1e-6, abs=1e-6 / max(hs, c))


def test_gap_array_shapes_and_order():
    t = np.array([[10.0, 2.0], [0.0, 5.0]])
    D = sfr.rigid_constant_force_gap(t, H_STOP, R, ETA, F0, A=A, k=K)
    assert D.shape == t.shape
    assert D[1, 0] == H_STOP
    assert close_to(D[0, 1] / NM, "114.289135") and close_to(D[0, 0] / NM, "40.757777")
    with pytest.raises(ValueError):
        sfr.rigid_constant_force_gap([1.0], H_STOP, R, ETA, F0, A=A, k=K, method="closed")


# ---------------------------------------------------------------------------------------------
# Flat-disk Stefan-Reynolds (Wang & Frechette 2018 Fig. 6a; Chan, Klaseboer & Manica 2011)
# ---------------------------------------------------------------------------------------------

DISK = {  # tau: (a [um], contact [s], h no vdW, h vdW) at t = 10, 100, 500, 1000, 2000 s
    22.4: ("100.40", "2614.16", ["109.0266", "47.6045", "22.2027", "15.7864", "11.1937"],
           ["108.9791", "47.2926", "20.7324", "12.7463", "4.3345"]),
    90.0: ("142.14", "6590.18", ["135.6801", "83.5629", "43.1022", "31.1272", "22.2511"],
           ["135.6497", "83.3706", "42.3354", "29.6382", "19.2440"]),
}
DISK_TIMES = [10.0, 100.0, 500.0, 1000.0, 2000.0]


@pytest.mark.parametrize("tau", list(DISK))
def test_flat_disk_table(tau):
    a, t_c, h0, h1 = DISK[tau]
    assert close_to(sfr.flat_disk_radius(F0, H_STOP, tau, ETA) / 1e-6, a)
    assert close_to(sfr.flat_disk_contact_time(H_STOP, tau, F0, ETA, A), t_c)
    for value, printed in zip(sfr.flat_disk_drainage(DISK_TIMES, H_STOP, tau, F0, ETA), h0,
                              strict=True):
        assert close_to(value / NM, printed), (value / NM, printed)
    for value, printed in zip(sfr.flat_disk_drainage(DISK_TIMES, H_STOP, tau, F0, ETA, A), h1,
                              strict=True):
        assert close_to(value / NM, printed), (value / NM, printed)


@pytest.mark.parametrize("tau", list(DISK))
def test_flat_disk_against_ode(tau):
    a = sfr.flat_disk_radius(F0, H_STOP, tau, ETA)
    # the Stefan time: tau = 3 pi eta a^4/(2 F h_stop^2)
    assert 3 * math.pi * ETA * a**4 / (2 * F0 * H_STOP**2) == pytest.approx(tau, rel=1e-14)
    t_c = sfr.flat_disk_contact_time(H_STOP, tau, F0, ETA, A)
    t = np.linspace(0, 0.98 * t_c, 9)
    v_vdw = A / (9 * math.pi * ETA * a**2)
    sol = solve_ivp(lambda _t, y: [-(y[0] ** 3 / (tau * H_STOP**2) + v_vdw)], (0, t[-1]),
                    [H_STOP], method="DOP853", t_eval=t, rtol=1e-12, atol=1e-24)
    np.testing.assert_allclose(sfr.flat_disk_drainage(t, H_STOP, tau, F0, ETA, A), sol.y[0],
                               rtol=1e-9)
    # and dt/dh = -1/(h^3/(tau h_stop^2) + A/(9 pi eta a^2)) by finite differences
    for h in (140e-9, 50e-9, 3e-9):
        dh = 1e-6 * h
        dt = (sfr.flat_disk_time(h + dh, H_STOP, tau, F0, ETA, A)
              - sfr.flat_disk_time(h - dh, H_STOP, tau, F0, ETA, A)) / (2 * dh)
        assert dt == pytest.approx(-1 / (h**3 / (tau * H_STOP**2) + v_vdw), rel=1e-6)
    assert math.isnan(sfr.flat_disk_drainage(1.01 * t_c, H_STOP, tau, F0, ETA, A))


def test_flat_disk_without_vdw_is_stefan():
    t = np.array([0.0, 10.0, 1e4])
    np.testing.assert_allclose(sfr.flat_disk_drainage(t, H_STOP, 22.4, F0, ETA),
                               H_STOP / np.sqrt(1 + 2 * t / 22.4), rtol=1e-15)
    np.testing.assert_allclose(sfr.flat_disk_time(sfr.flat_disk_drainage(t, H_STOP, 22.4, F0,
                                                                         ETA),
                                                  H_STOP, 22.4, F0, ETA), t, rtol=1e-13, atol=1e-12)


# ---------------------------------------------------------------------------------------------
# Free sphere (Davis, Serayssol & Hinch 1986) and the dry Hertz impact
# ---------------------------------------------------------------------------------------------

def test_dsh_numbers_lab_inertia_run():
    """R = 5 cm, rho = 980, eta = 1 mPa s, E = 1 MPa, nu = 0.5, x0 = h0, E* = E/(1-nu^2)."""
    Rb, rho, eta, E, nu = 0.05, 980.0, 1e-3, 1e6, 0.5
    m = 4 / 3 * math.pi * Rb**3 * rho
    U0, x0 = 3.673469e-3, 10.8994e-6
    St = sfr.stokes_number(m, U0, Rb, eta)
    assert close_to(St, "40.0")
    assert St == pytest.approx(2 * rho * Rb * U0 / (9 * eta), rel=1e-14)
    eps = sfr.dsh_elasticity_parameter(eta, U0, Rb, E / (1 - nu**2), x0)
    assert close_to(eps, "0.1000")
    # E instead of E* would give 4/3 of it: not the convention of the quoted numbers
    assert not close_to(sfr.dsh_elasticity_parameter(eta, U0, Rb, E, x0), "0.1000")


def test_bertin_start_gap_gives_eps_st():
    """D0 = z* = (m V0^2/(E* R^{1/2}))^{2/5} gives eps St = 2/(3 pi^2) (Bertin 2024)."""
    m, V0, Rb, E_star, eta = 0.3, 0.02, 0.01, 2e6, 5e-3
    z = (m * V0**2 / (E_star * math.sqrt(Rb))) ** 0.4
    prod = sfr.dsh_elasticity_parameter(eta, V0, Rb, E_star, z) * sfr.stokes_number(m, V0, Rb,
                                                                                   eta)
    assert prod == pytest.approx(2 / (3 * math.pi**2), rel=1e-13)


FREE = dict(D0=10e-6, U0=1e-3, m=0.1, R=5e-3, eta=0.05)  # St = 4.244


def test_free_sphere_velocity_and_stop_gap():
    St = sfr.stokes_number(FREE["m"], FREE["U0"], FREE["R"], FREE["eta"])
    for hs in (0.0, 1e-7):
        Ds = sfr.free_rigid_sphere_stop_gap(**FREE, hs=hs)
        assert Ds + hs == pytest.approx((FREE["D0"] + hs) * math.exp(-St), rel=1e-14)
        assert sfr.free_rigid_sphere_velocity(Ds, **FREE, hs=hs) == pytest.approx(
            0.0, abs=1e-15 * FREE["U0"])
        assert sfr.free_rigid_sphere_velocity(FREE["D0"], **FREE, hs=hs) == FREE["U0"]
    # a slip plane large enough: contact before stopping (negative stop gap)
    assert sfr.free_rigid_sphere_stop_gap(**FREE, hs=1e-6) < 0


@pytest.mark.parametrize("hs", [0.0, 1e-7, 1e-6])
def test_free_sphere_trajectory_closed_vs_ode(hs):
    b = 6 * math.pi * FREE["eta"] * FREE["R"] ** 2 / FREE["m"]
    T = FREE["D0"] / FREE["U0"]
    t = np.array([0.0, 0.1, 0.3, 0.6, 1.0, 1.5, 2.0, 4.0]) * T
    closed = sfr.free_rigid_sphere_trajectory(t, **FREE, hs=hs)
    ode = sfr.free_rigid_sphere_trajectory(t, **FREE, hs=hs, method="ode")

    def contact(_t, y):
        return y[0]

    contact.terminal = True
    sol = solve_ivp(lambda _t, y: [-y[1], -b * y[1] / (y[0] + hs)], (0, t[-1]),
                    [FREE["D0"], FREE["U0"]], method="DOP853", t_eval=t, rtol=1e-12,
                    atol=[1e-22, 1e-19], events=contact if hs > 0 else None)
    n = sol.t.size
    np.testing.assert_allclose(closed[:n], sol.y[0], rtol=1e-9)
    np.testing.assert_allclose(ode[:n], sol.y[0], rtol=1e-9)
    assert np.all(np.isnan(closed[n:])) and np.all(np.isnan(ode[n:]))
    if sfr.free_rigid_sphere_stop_gap(**FREE, hs=hs) < 0:
        assert n < t.size  # contact
    # t(D) inverts D(t), and the speed along it is U(D)
    live = closed[1:n]
    Ds = sfr.free_rigid_sphere_stop_gap(**FREE, hs=hs)
    far = live - Ds > 1e-3 * (Ds + hs)  # t(D) is ill-conditioned as D -> D_stop
    assert far.sum() >= 3
    np.testing.assert_allclose(sfr.free_rigid_sphere_time(live[far], **FREE, hs=hs),
                               t[1:n][far], rtol=1e-10)
    np.testing.assert_allclose(sfr.free_rigid_sphere_velocity(live, **FREE, hs=hs),
                               sol.y[1][1:n], rtol=1e-8, atol=1e-12 * FREE["U0"])


def test_free_sphere_reaches_stop_gap():
    D = sfr.free_rigid_sphere_trajectory([1e3, 1e6], **FREE)
    np.testing.assert_allclose(D, sfr.free_rigid_sphere_stop_gap(**FREE), rtol=1e-12)


def test_finite_disk_drag_from_reynolds_pressure():
    """Integrate p' = 6 eta (dD/dt) r/H^3 from p(r_max) = 0, then F = int 2 pi r p dr."""
    Rs, eta, U, r_max = 5e-3, 0.05, 1e-4, 1e-4
    for D, hs in [(1e-7, 0.0), (2e-6, 0.0), (1e-7, 3e-8)]:
        def H(r, D=D, hs=hs):
            return D + hs + r**2 / (2 * Rs)

        def p(r, H=H):
            return quad(lambda s: 6 * eta * U * s / H(s) ** 3, r, r_max, epsabs=0,
                        epsrel=1e-13)[0]

        scale = math.sqrt(2 * Rs * (D + hs))
        F = sum(quad(lambda r: 2 * math.pi * r * p(r), lo, hi, epsabs=0, epsrel=1e-11)[0]
                for lo, hi in [(0, min(5 * scale, r_max)), (min(5 * scale, r_max), r_max)])
        expected = 6 * math.pi * eta * Rs**2 * U / (D + hs) * sfr.finite_disk_drag_factor(
            D, r_max, Rs, hs)
        assert F == pytest.approx(expected, rel=1e-9)
        assert (D + hs) * rigid_reference.finite_disk_factor(D, R=Rs, r_max=r_max, hs=hs) == \
            pytest.approx(sfr.finite_disk_drag_factor(D, r_max, Rs, hs), rel=1e-14)


@pytest.mark.parametrize("hs", [0.0, 1e-7])
def test_free_sphere_finite_disk(hs):
    r_max = 2e-4
    Rs, m, eta = FREE["R"], FREE["m"], FREE["eta"]
    b = 6 * math.pi * eta * Rs**2 / m
    lam = r_max**2 / (2 * Rs)
    for D in (1e-7, 1e-6, 5e-6):  # dU/dD = b Lambda^2/(x (x + Lambda)^2)
        dD = 1e-6 * D
        dU = (sfr.free_rigid_sphere_velocity(D + dD, **FREE, hs=hs, r_max=r_max)
              - sfr.free_rigid_sphere_velocity(D - dD, **FREE, hs=hs, r_max=r_max)) / (2 * dD)
        x = D + hs
        assert dU == pytest.approx(b * lam**2 / (x * (x + lam) ** 2), rel=1e-6)
    Ds = sfr.free_rigid_sphere_stop_gap(**FREE, hs=hs, r_max=r_max)
    assert sfr.free_rigid_sphere_velocity(Ds, **FREE, hs=hs, r_max=r_max) == pytest.approx(
        0.0, abs=1e-12 * FREE["U0"])
    assert Ds < sfr.free_rigid_sphere_stop_gap(**FREE, hs=hs)  # less drag: it gets closer
    T = FREE["D0"] / FREE["U0"]
    D_late = sfr.free_rigid_sphere_trajectory([200 * T], **FREE, hs=hs, r_max=r_max)[0]
    if Ds > 0:
        assert D_late == pytest.approx(Ds, rel=1e-6)
    else:  # here hs = 1e-7: contact before stopping (the infinite film would stop at 45 nm)
        assert hs > 0 and math.isnan(D_late)


def test_free_sphere_with_applied_force_momentum_balance():
    """m (U - U0) = W t - 6 pi eta R^2 ln((D0 + hs)/(D + hs)) along the trajectory."""
    W, hs = 2e-3, 5e-8
    drag = 6 * math.pi * FREE["eta"] * FREE["R"] ** 2
    T = FREE["D0"] / FREE["U0"]
    t = np.array([0.5, 1.0, 2.0, 3.0]) * T
    dt = 1e-4 * T
    grid = np.concatenate([t - dt, t, t + dt])
    D = sfr.free_rigid_sphere_trajectory(grid, **FREE, hs=hs, W=W)
    Dm, D0_, Dp = D[: t.size], D[t.size: 2 * t.size], D[2 * t.size:]
    U = -(Dp - Dm) / (2 * dt)
    lhs = FREE["m"] * (U - FREE["U0"])
    rhs = W * t - drag * np.log((FREE["D0"] + hs) / (D0_ + hs))
    np.testing.assert_allclose(lhs, rhs, rtol=1e-6, atol=1e-7 * drag)


def test_free_sphere_overdamped_limit():
    W, Rs, eta, D0 = 1e-3, 5e-3, 0.05, 10e-6
    drag = 6 * math.pi * eta * Rs**2
    U0 = W * D0 / drag  # the overdamped speed at D0
    m = 1e-3 * drag / U0  # St = 1e-3: the inertial lag is O(St)
    T = drag / W
    t = np.array([0.5, 1.0, 3.0]) * T
    St = sfr.stokes_number(m, U0, Rs, eta)
    # hs = 0: ln D = -t/T + eps, drag eps = -m D/T^2 to first order, so the inertial lag is
    # D/D_overdamped - 1 = -St (1 - e^{-t/T}) + O(St^2)
    D = sfr.free_rigid_sphere_trajectory(t, D0, U0, m, Rs, eta, W=W)
    D_od = sfr.overdamped_settling_gap(t, D0, W, Rs, eta)
    np.testing.assert_allclose(D / D_od - 1, -St * (1 - np.exp(-t / T)), rtol=0, atol=2 * St**2)
    hs = 2e-6
    D = sfr.free_rigid_sphere_trajectory(t, D0, U0, m, Rs, eta, hs=hs, W=W)
    expected = sfr.overdamped_settling_gap(t, D0, W, Rs, eta, hs=hs)
    ok = ~np.isnan(expected)
    assert ok.sum() == 2 and math.isnan(D[2])
    np.testing.assert_allclose(D[ok], expected[ok], rtol=2 * St)
    with pytest.raises(ValueError, match="overdamped"):
        sfr.free_rigid_sphere_trajectory(t, D0, U0, 1e-3 * m, Rs, eta, W=W)
    np.testing.assert_allclose(sfr.overdamped_settling_gap(t, D0, W, Rs, eta),
                               D0 * np.exp(-W * t / drag), rtol=1e-15)
    assert math.isnan(sfr.overdamped_settling_gap(3 * T, D0, W, Rs, eta, hs=2e-6))


def test_hertz_contact_time_constant():
    c = 0.8 * math.gamma(0.4) * math.gamma(0.5) / math.gamma(0.9)
    assert sfr.HERTZ_CONTACT_TIME_CONSTANT == c
    assert close_to(c, "2.943275")
    # 2 int_0^1 dx/sqrt(1 - x^{5/2})
    assert 2 * quad(lambda x: 1 / math.sqrt(1 - x**2.5), 0, 1, epsabs=0, epsrel=1e-13)[0] == \
        pytest.approx(c, rel=1e-11)


def test_hertz_impact_against_ode():
    m, V0, Rs, E_star = 0.51, 0.1, 0.05, 1.3e6
    hi = sfr.hertz_impact(m, V0, Rs, E_star)
    k = 4 / 3 * E_star * math.sqrt(Rs)

    def rhs(_t, y):
        return [y[1], -k * max(y[0], 0.0) ** 1.5 / m]

    def exit_(_t, y):
        return y[0]

    exit_.terminal, exit_.direction = True, -1
    sol = solve_ivp(rhs, (0, 10 * hi.contact_time), [0.0, V0], method="DOP853",
                    events=exit_, rtol=1e-12, atol=[1e-18, 1e-15], dense_output=True)
    t_c = sol.t_events[0][-1]
    assert t_c == pytest.approx(hi.contact_time, rel=1e-9)
    d_max = sol.sol(t_c / 2)[0]  # symmetric impact: the deepest point at half time
    assert d_max == pytest.approx(hi.d_max, rel=1e-9)
    assert hi.F_max == pytest.approx(k * d_max**1.5, rel=1e-9)
    assert hi.contact_radius == pytest.approx(math.sqrt(Rs * d_max), rel=1e-9)
    assert sol.y[1][-1] == pytest.approx(-V0, rel=1e-9)  # elastic: e = 1
