"""A viscoelastic coating under the oscillatory drive: the time-domain run (the creep chain
integrated in the stepper) equals the frequency-domain solve with the correspondence
principle J*(w) = 1/E*(w), and both approach the Kelvin-Voigt first-order law far out."""

from __future__ import annotations

import math

import pytest

from drainage_model import Scenario
from drainage_model.physics import oscillation_reference as orf
from drainage_model.scenario.parameters import Apparatus, Coating, Fluid, Geometry, Numerics
from drainage_model.science.dynamic import dynamic_response

R, ETA, F = 10e-3, 1e-3, 10.0
W = 2 * math.pi * F
E_STAR = 1e6 / 0.75


def _kv(tau: float, nodes: int = 301) -> Scenario:
    return Scenario(geometry=Geometry(sphere_radius=R),
                    coating=Coating(model="half_space", youngs_modulus=1e6, poisson_ratio=0.5,
                                    rheology="kelvin_voigt", retardation_time=tau),
                    fluid=Fluid(viscosity=ETA, shifted_plane=0.0),
                    apparatus=Apparatus(spring_constant=math.inf, initial_gap=100e-9),
                    numerics=Numerics(outer_radius=R, radial_nodes=nodes))


@pytest.mark.parametrize("tau", [0.002, 0.016])
def test_time_domain_equals_the_correspondence_principle(tau):
    d_c = orf.crossover_distance(R, ETA, W, E_STAR)
    dist = [0.3 * d_c, 3 * d_c]
    sc = _kv(tau)
    fd = dynamic_response(sc, frequency=F, amplitude=1e-3 * d_c, distances=dist,
                          method="frequency")
    td = dynamic_response(sc, frequency=F, amplitude=1e-3 * d_c, distances=dist)
    for p, q in zip(td.points, fd.points, strict=True):
        scale = math.hypot(q.G_storage, q.G_loss)
        # measured <= 2e-4 of |G*| (the time stepper's tolerance)
        assert abs(p.G_storage - q.G_storage) < 5e-4 * scale
        assert abs(p.G_loss - q.G_loss) < 5e-4 * scale
    # the retardation softens the storage: G'(tau) < G'(elastic) at the same distance
    elastic = dynamic_response(_kv(1e-9), frequency=F, amplitude=1e-3 * d_c, distances=dist,
                               method="frequency")
    assert fd.points[0].G_storage < elastic.points[0].G_storage


def test_kelvin_voigt_first_order_law_far_out():
    """D = 20 D_c (eps = 0.011): G' = 73.996 eta^2 R^(7/2) w^2/(E* D^(5/2) (1 + w^2 tau^2)),
    G'' = 6 pi eta R^2 w/D - w tau G' (first order in the compliance; the second order is
    ~0.2 % of G' there)."""
    tau = 0.016
    d_c = orf.crossover_distance(R, ETA, W, E_STAR)
    D = 20 * d_c
    (q,) = dynamic_response(_kv(tau), frequency=F, amplitude=1e-3 * d_c, distances=[D],
                            method="frequency").points
    fd = orf.finite_disk_factor(D, R, R)
    g1 = orf.half_space_storage_first_order(D, R, ETA, W, E_STAR) / (1 + (W * tau) ** 2)
    assert q.G_storage / fd == pytest.approx(g1, rel=0.01)
    assert q.G_loss / fd == pytest.approx(orf.viscous_loss(D, R, ETA, W) - W * tau * g1,
                                          rel=1e-4)
