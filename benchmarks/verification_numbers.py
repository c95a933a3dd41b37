"""Print the measured verification numbers of the solver core (the values the tests assert).

Run:  python benchmarks/verification_numbers.py

Each block names its reference: the closed-form rigid-sphere law of
:mod:`drainage_model.physics.rigid_reference`, or the independent converged run
``tests/data/fig4a_noslip_reference.npz``. The test suite asserts bounds on the same quantities;
this script reports them. The morphology block uses the definitions and the runs of
``drainage figures`` (:func:`drainage_model.science.figures.onset_time`, default numerics), so
its onset times are the ``fig3a_*``/``fig3b_*_onset_*`` entries of ``drainage figures --facts``.
"""

from __future__ import annotations

import dataclasses as dc
import json
from pathlib import Path

import numpy as np

from drainage_model.physics.rigid_reference import rigid_spring_finite_disk
from drainage_model.scenario.parameters import Scenario
from drainage_model.science import figures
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
    print("## Morphology (Fig. 4b, default numerics): the runs and the onset definition of "
          "`drainage figures` (a feature counts once its swing exceeds "
          f"{figures.OBSERVABLE_DEPTH * 1e9:g} nm; profiles every {figures.ONSET_DT:g} s)")
    runs = figures.Runs()
    for model, hs in (("layered", 35e-9), ("layered", 0.0), ("half_space", 0.0),
                      ("half_space", 35e-9)):
        r = figures._fig4b_dense(runs, hs, model)  # the run behind Figs. 3a and 3b
        t_on = figures.onset_time(r.profiles)
        line = f"  {model:10s} hs = {hs * 1e9:4.0f} nm: onset {t_on} s"
        if t_on is not None:
            radii = []
            for p in (next(p for p in r.profiles if abs(p.time - t_on) < 1e-9), r.profiles[-1]):
                f = figures.profile_features(p.r, p.gap)
                rd = [x for x in (f.primary_radius, f.secondary_radius) if x is not None]
                radii.append(f"{p.time:g} s: {f.shape_class}, r_d "
                             f"{', '.join(f'{x * 1e6:.1f}' for x in rd)} um")
            line += "; " + "; ".join(radii)
        est = r.error_estimate
        line += (f" ({r.stats['radial_nodes']} nodes, rtol {r.stats['rtol']:.2g}, "
                 f"profile error estimate {est.profile * 1e9:.3f} nm)")
        print(line)


def main() -> None:
    rigid_block()
    reference_block()
    morphology_block()
    g = BASE.dimensionless()
    print(f"(Fig. 4b: T = {g.T:.3f}, kappa = {g.kappa:.3g}, beta = {g.beta:.3g})")


if __name__ == "__main__":
    main()
