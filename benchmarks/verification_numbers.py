"""Print the measured verification numbers of the solver core (the values the tests assert).

Run:  python benchmarks/verification_numbers.py

Each block names its reference (VERIFICATION.md section or the independent converged run in
tests/data). The test suite asserts bounds on the same quantities; this script reports them.
"""

from __future__ import annotations

import dataclasses as dc
import json
from pathlib import Path

import numpy as np

from drainage_model.physics.rigid_reference import rigid_spring_finite_disk
from drainage_model.scenario.parameters import Scenario
from drainage_model.solver.simulation import simulate

ROOT = Path(__file__).resolve().parents[1]
BASE = Scenario.default()


def replace(s, **groups):
    return dc.replace(s, **{g: dc.replace(getattr(s, g), **kw) for g, kw in groups.items()})


def rigid_block() -> None:
    print("## Rigid sphere on the spring (Fig. 4b apparatus, p = 0 at 0.1 R, to 50 s)")
    errs = []
    for n in (101, 201, 401):
        s = replace(BASE, coating=dict(model="rigid"), fluid=dict(shifted_plane=0.0),
                    protocol=dict(end_time=50.0, profile_times=()),
                    numerics=dict(radial_nodes=n, rtol=1e-8, atol=1e-15))
        r = simulate(s)
        D, _ = rigid_spring_finite_disk(r.time, R=0.0191, viscosity=0.2, k=165.3, h0=1974e-9,
                                        V=62e-9)
        errs.append(np.max(np.abs(r.separation / D - 1)))
        print(f"  {n:4d} nodes: max relative error of D(t) = {errs[-1]:.3e}")
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    print(f"  observed order: {', '.join(f'{o:.3f}' for o in orders)}")


def reference_block() -> None:
    print("## Fig. 4a (no slip) against the independent converged reference")
    z = np.load(ROOT / "tests" / "data" / "fig4a_noslip_reference.npz")
    meta = json.loads(str(z["meta"]))
    assert meta["params"]["h0"] == 2558e-9
    base = replace(BASE, geometry=dict(sphere_radius=0.0155),
                   coating=dict(thickness=147e-6), fluid=dict(shifted_plane=0.0),
                   apparatus=dict(initial_gap=2558e-9),
                   protocol=dict(drive_velocity=52e-9, end_time=150.0, profile_times=(95.2,)))
    for n, rtol in ((200, 1e-6), (400, 1e-8), (800, 1e-8)):
        r = simulate(replace(base, numerics=dict(radial_nodes=n, rtol=rtol)))
        sel = np.isin(z["t"], r.time)
        sr = np.isin(r.time, z["t"])
        eh = np.max(np.abs(r.central_gap[sr] - z["h_center_rich"][sel]))
        em = np.max(np.abs(r.minimum_gap[sr] - z["h_min_rich"][sel]))
        ef = np.max(np.abs(r.hydrodynamic_force[sr] - z["F_rich"][sel])) / np.max(z["F_rich"])
        p = r.profiles[0]
        print(f"  {n:4d} nodes, rtol {rtol:g}: max|dh(0)| {eh * 1e9:.4f} nm, "
              f"max|dh_min| {em * 1e9:.4f} nm, max|dF|/Fmax {ef:.2e}, wall "
              f"{r.stats['wall_time']:.2f} s; at 95.2 s h(0) = {p.gap[0] * 1e9:.3f} nm, "
              f"h_min = {p.gap.min() * 1e9:.3f} nm at {p.r[np.argmin(p.gap)] * 1e6:.2f} um "
              f"({p.shape_class})")
    print("  reference at 95.2 s: h(0) = 122.149 nm, h_min = 114.595 nm at 82.14 um")


def morphology_block() -> None:
    print("## Morphology (Fig. 4b, 200 nodes, rtol 1e-6), first profile with each shape")
    times = tuple(np.round(np.arange(40.0, 120.01, 0.5), 6))
    for model, hs in (("layered", 35e-9), ("layered", 0.0), ("half_space", 35e-9)):
        s = replace(BASE, coating=dict(model=model), fluid=dict(shifted_plane=hs),
                    protocol=dict(profile_times=times))
        r = simulate(s)
        first = {}
        for p in r.profiles:
            first.setdefault(p.shape_class, p.time)
        print(f"  {model:10s} hs = {hs * 1e9:4.0f} nm: onsets {first}; final "
              f"{r.shape_class}, dimple radii {[round(x * 1e6, 1) for x in r.dimple_radii]} um")


def main() -> None:
    rigid_block()
    reference_block()
    morphology_block()
    g = BASE.dimensionless()
    print(f"(Fig. 4b: T = {g.T:.3f}, kappa = {g.kappa:.3g}, beta = {g.beta:.3g})")


if __name__ == "__main__":
    main()
