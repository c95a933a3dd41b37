"""Dynamic response: cost per distance of the time-domain run against the frequency-domain
solve, side by side in one process, one BLAS thread, and their agreement.

Run: ``python benchmarks/bench_dynamic.py``. Half-space (E = 1 MPa, nu = 0.5), R = 10 mm,
eta = 1 mPa s, f = 10 Hz (D_c = 1.04 um), r_max = R, 301 nodes, amplitude 1e-3 D_c; the time
method runs 8 periods (64 samples each) and projects the last 4.
"""

from __future__ import annotations

import math
import time

from drainage_model import Scenario
from drainage_model.physics import oscillation_reference as orf
from drainage_model.scenario.parameters import Apparatus, Coating, Fluid, Geometry, Numerics
from drainage_model.science.dynamic import dynamic_response
from drainage_model.solver.blas_threads import limit_blas_threads

R, ETA, F = 10e-3, 1e-3, 10.0


def main() -> None:
    limit_blas_threads()
    sc = Scenario(geometry=Geometry(sphere_radius=R),
                  coating=Coating(model="half_space", youngs_modulus=1e6, poisson_ratio=0.5),
                  fluid=Fluid(viscosity=ETA, shifted_plane=0.0),
                  apparatus=Apparatus(spring_constant=math.inf, initial_gap=100e-9),
                  numerics=Numerics(outer_radius=R, radial_nodes=301))
    w = 2 * math.pi * F
    d_c = orf.crossover_distance(R, ETA, w, 1e6 / 0.75)
    dist = [x * d_c for x in (0.1, 0.3, 1.0, 3.0)]
    a = 1e-3 * d_c
    dynamic_response(sc, frequency=F, amplitude=a, distances=dist[:1], method="frequency")
    out = {}
    for method in ("frequency", "time"):
        t0 = time.perf_counter()
        out[method] = dynamic_response(sc, frequency=F, amplitude=a, distances=dist,
                                       method=method)
        out[method + "_wall"] = (time.perf_counter() - t0) / len(dist)
    print(f"D_c = {d_c * 1e9:.1f} nm; per distance: time domain {out['time_wall']:.3f} s, "
          f"frequency domain {out['frequency_wall'] * 1e3:.1f} ms "
          f"(ratio {out['time_wall'] / out['frequency_wall']:.0f})")
    print("D/D_c   G''/G''0 (time, freq)     G'/G''0 (time, freq)    finite-disk factor")
    for p, q in zip(out["time"].points, out["frequency"].points, strict=True):
        g0 = orf.viscous_loss(p.distance, R, ETA, w)
        fd = orf.finite_disk_factor(p.distance, R, R)
        print(f"{p.distance / d_c:5.2f}   {p.G_loss / g0 / fd:.5f}, {q.G_loss / g0 / fd:.5f}   "
              f"{p.G_storage / g0 / fd:.5f}, {q.G_storage / g0 / fd:.5f}   {fd:.6f}")


if __name__ == "__main__":
    main()
