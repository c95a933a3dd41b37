"""Surface forces and the free sphere: verification numbers and cost.

Run: ``python benchmarks/surface_forces.py`` (about a minute). Prints, against the closed forms
of :mod:`drainage_model.physics.surface_force_reference`: the Derjaguin vdW and double-layer
forces of a rigid sphere, the paper's "3 uN at 20 nm", the DMT pull-off of the 9-3 law,
constant-force drainage with vdW (the four columns of the reference table), the snap-in
distance with the spring, a free rigid sphere's stop gap, an elastohydrodynamic bounce (its
restitution and energy budget); and the cost of the Fig. 4b run with van der Waals against
without, measured side by side in one process with one BLAS thread.
"""

from __future__ import annotations

import dataclasses as dc
import math
import time

import numpy as np

from drainage_model import Scenario, simulate
from drainage_model.physics import surface_force_reference as sfr
from drainage_model.scenario.parameters import (
    Apparatus,
    Coating,
    Fluid,
    Geometry,
    Numerics,
    Protocol,
    SurfaceForces,
)
from drainage_model.solver.blas_threads import limit_blas_threads

R, ETA, A = 19.1e-3, 0.2, 4e-19
F0, D_STOP, K = 0.19e-3, 150e-9, 165.3


def prescribed(sf, nodes=None):
    return Scenario(geometry=Geometry(sphere_radius=R), coating=Coating(model="rigid"),
                    fluid=Fluid(viscosity=ETA),
                    apparatus=Apparatus(spring_constant=math.inf, initial_gap=100e-9),
                    surface_forces=sf,
                    protocol=Protocol(drive_velocity=1e-9, end_time=99.6, output_interval=0.01),
                    numerics=Numerics(radial_nodes=nodes, on_contact="continue"))


def derjaguin() -> None:
    print("## Rigid sphere, prescribed motion: surface force vs Derjaguin (finite domain)")
    for label, sf, ref in (
            ("vdW", SurfaceForces(hamaker_constant=A),
             lambda D, rm: sfr.derjaguin_vdw_force(D, R, A, r_max=rm)),
            ("vdW 9-3, z0 = 0.5 nm", SurfaceForces(hamaker_constant=A, equilibrium_gap=0.5e-9),
             lambda D, rm: sfr.derjaguin_vdw_force(D, R, A, 0.5e-9, r_max=rm)),
            ("double layer 1 mM, -50 mV", SurfaceForces(salt_concentration=1.0,
                                                        surface_potentials=(-0.05, -0.05)),
             lambda D, rm: sfr.derjaguin_double_layer_force(D, R, 9.614e-9, -0.05, -0.05,
                                                            r_max=rm))):
        for nodes in (100, 200, 400, None):
            sc = prescribed(sf, nodes)
            res = simulate(sc, error_estimate=False)
            D = res.separation
            F = ref(D, sc.outer_radius)
            sel = D >= 1e-9
            err = np.max(np.abs(res.surface_force[sel] / F[sel] - 1))
            i20 = int(np.argmin(abs(D - 20e-9)))
            extra = ""
            if label == "vdW":
                extra = f", F(20 nm) = {res.surface_force[i20] * 1e6:.5f} uN"
            if "9-3" in label:
                extra = (f", least F = {res.surface_force.min() * 1e3:.6f} mN at D = "
                         f"{D[np.argmin(res.surface_force)] * 1e9:.3f} nm (DMT "
                         f"{sfr.dmt_pull_off_force(R, A, 0.5e-9) * 1e3:.6f} mN)")
            print(f"  {label:28s} {res.stats['radial_nodes']:5d} nodes: max rel err "
                  f"(D >= 1 nm) {err:.2e}{extra}")


def constant_force() -> None:
    print("## Constant-force drainage with vdW (rigid sphere, r_max = R/2, 200 nodes)")
    for hs in (0.0, 35e-9):
        for spring in (False, True):
            if spring:
                ap = Apparatus(spring_constant=K, initial_gap=D_STOP, applied_force=F0)
            else:
                u0 = F0 * (D_STOP + hs) / (6 * math.pi * ETA * R**2)
                ap = Apparatus(spring_constant=None, initial_gap=D_STOP, applied_force=F0,
                               mass=1e-6, initial_velocity=u0)
            sc = Scenario(geometry=Geometry(sphere_radius=R), coating=Coating(model="rigid"),
                          fluid=Fluid(viscosity=ETA, shifted_plane=hs), apparatus=ap,
                          surface_forces=SurfaceForces(hamaker_constant=A),
                          protocol=Protocol(drive_velocity=0.0, end_time=29,
                                            output_interval=1.0),
                          numerics=Numerics(outer_radius=0.5 * R, radial_nodes=200, rtol=1e-8))
            res = simulate(sc, error_estimate=False)
            ts = np.array([2.0, 5.0, 10.0])
            got = np.interp(ts, res.time, res.central_gap)
            ref = sfr.rigid_constant_force_gap(ts, D_STOP, R, ETA, F0, A=A, hs=hs,
                                               k=K if spring else None)
            err = np.max(np.abs((got + hs) / (ref + hs) - 1))
            contact = "none" if res.contact is None else f"{res.contact.time:.4f} s"
            print(f"  hs = {hs * 1e9:4.0f} nm, {'spring' if spring else 'no spring':9s}: "
                  f"D(2, 5, 10 s) = {', '.join(f'{g * 1e9:.4f}' for g in got)} nm, max rel "
                  f"err of D + hs {err:.1e}, contact {contact}")


def snap_in() -> None:
    d_j = sfr.spring_jump_in_distance(A, R, K)
    v = 1e-11
    sc = Scenario(geometry=Geometry(sphere_radius=R), coating=Coating(model="rigid"),
                  fluid=Fluid(viscosity=1e-5, shifted_plane=0.0),
                  apparatus=Apparatus(spring_constant=K, initial_gap=60e-9),
                  surface_forces=SurfaceForces(hamaker_constant=A),
                  protocol=Protocol(drive_velocity=v, end_time=4000, output_interval=1.0),
                  numerics=Numerics(radial_nodes=200, on_contact="stop"))
    res = simulate(sc, error_estimate=False)
    speed = -np.gradient(res.central_gap, res.time)
    settled = int(np.argmax(speed < 2 * v))
    i = settled + int(np.argmax(speed[settled:] > 10 * v))
    print(f"## Snap-in with the spring: -dD/dt = 10 V at D = {res.central_gap[i] * 1e9:.3f} nm "
          f"(quasi-static D_J/0.9^(1/3) = {d_j / 0.9 ** (1 / 3) * 1e9:.3f} nm, "
          f"D_J = {d_j * 1e9:.3f} nm); contact at {res.contact.time:.1f} s")


def free_sphere() -> None:
    r, eta, d0, u0 = 1e-3, 1e-3, 5e-6, 1e-3
    m = 2.0 * 6 * math.pi * eta * r**2 / u0
    sc = Scenario(geometry=Geometry(sphere_radius=r), coating=Coating(model="rigid"),
                  fluid=Fluid(viscosity=eta, shifted_plane=0.0),
                  apparatus=Apparatus(spring_constant=None, initial_gap=d0, mass=m,
                                      initial_velocity=u0),
                  protocol=Protocol(drive_velocity=0.0, end_time=0.03, output_interval=1e-4),
                  numerics=Numerics(outer_radius=0.5 * r, radial_nodes=200, rtol=1e-8))
    res = simulate(sc, error_estimate=False)
    stop = sfr.free_rigid_sphere_stop_gap(d0, u0, m, r, eta, r_max=sc.outer_radius)
    print(f"## Free rigid sphere, St = 2: final D = {res.separation[-1] * 1e9:.3f} nm, "
          f"reference D_stop = {stop * 1e9:.3f} nm (finite domain; "
          f"{d0 * math.exp(-2) * 1e9:.3f} nm for an infinite film)")
    for rtol in (1e-5, 1e-6, 1e-7):
        rr = 0.05
        mm = 4 / 3 * math.pi * rr**3 * 980.0
        sc = Scenario(geometry=Geometry(sphere_radius=rr),
                      coating=Coating(model="half_space", youngs_modulus=1e6, poisson_ratio=0.5),
                      fluid=Fluid(viscosity=1e-3, shifted_plane=0.0),
                      apparatus=Apparatus(spring_constant=None, initial_gap=10.8994e-6, mass=mm,
                                          initial_velocity=3.673469e-3),
                      protocol=Protocol(drive_velocity=0.0, end_time=0.06, output_interval=2e-4),
                      numerics=Numerics(radial_nodes=200, rtol=rtol, on_contact="continue"))
        t0 = time.perf_counter()
        res = simulate(sc, error_estimate=False)
        wall = time.perf_counter() - t0
        s, rb = res.series, res.rebound
        e0 = s["kinetic_energy"][0]
        stored = (s["kinetic_energy"] + s["elastic_energy"] + s["spring_energy"]
                  + s["surface_energy"])
        resid = np.max(np.abs(stored + s["dissipated_energy"] - s["external_work"] - e0)) / e0
        print(f"  bounce (St = 40, eps = 0.1), rtol {rtol:.0e}: restitution {rb.restitution:.5f}"
              f", contact time {rb.contact_time * 1e3:.4f} ms, least D "
              f"{rb.least_separation * 1e6:.4f} um, least film {rb.minimum_gap * 1e9:.1f} nm, "
              f"energy budget closes to {resid:.1e} E0 ({wall:.2f} s)")
    hz = sfr.hertz_impact(mm, 3.673469e-3, rr, 1e6 / 0.75)
    print(f"  dry Hertz impact of the same sphere: contact time {hz.contact_time * 1e3:.4f} ms, "
          f"d_max {hz.d_max * 1e6:.4f} um")


def cost() -> None:
    base = Scenario()
    vdw = dc.replace(base, surface_forces=SurfaceForces(hamaker_constant=A))
    z0 = dc.replace(base, surface_forces=SurfaceForces(hamaker_constant=A,
                                                       equilibrium_gap=0.5e-9))
    stop = dc.replace(base, protocol=dc.replace(base.protocol, motor_stop_time=50.0,
                                                end_time=400.0, profile_times=()))
    stop_vdw = dc.replace(stop, surface_forces=SurfaceForces(hamaker_constant=A))
    print("## Cost (warm, median of 3, one BLAS thread; with the error estimate)")
    for label, sc in (("Fig. 4b", base), ("Fig. 4b + vdW", vdw), ("Fig. 4b + vdW 9-3", z0),
                      ("Fig. 6a (stop at 50 s)", stop), ("Fig. 6a + vdW", stop_vdw)):
        simulate(sc)
        walls = []
        for _ in range(3):
            t0 = time.perf_counter()
            res = simulate(sc)
            walls.append(time.perf_counter() - t0)
        c = res.contact
        where = ("none" if c is None
                 else f"{c.kind} at {c.time:.3f} s, r = {c.radius * 1e6:.1f} um")
        print(f"  {label:24s} {np.median(walls):6.3f} s, {res.stats['radial_nodes']} nodes, "
              f"{res.stats['steps']} steps, contact {where}")


if __name__ == "__main__":
    limit_blas_threads()
    derjaguin()
    constant_force()
    snap_in()
    free_sphere()
    cost()
