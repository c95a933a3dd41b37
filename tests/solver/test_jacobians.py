"""Every analytic Jacobian of the drainage model against central finite differences.

The model's Jacobian ``J = df/dy`` (:meth:`DrainageModel.jacobian`: the default elastic model,
Navier slip on one and on two walls, surface forces, a free sphere) and a viscoelastic layer's
iteration matrix ``G_eff - c df/dsigma`` (:meth:`DrainageModel.iteration_matrix` from the
tridiagonal parts, the q_k eliminated) are compared, column by column, with central
differences at a state taken from a run (a deformed, pressurised film).

Tolerance. Column j is differentiated with the step ``delta_j = 1e-6 s_j`` (``s_j`` the
column's state scale: max |sigma| for the stresses, the free sphere's own position and
velocity scales). The central difference's truncation error is ``delta^2 f'''/6``: relative
``(delta/l)^2`` with ``l`` the scale on which f curves, ``~1e-12`` where that is the stress
itself, and 1e2 times more under the 9-3 surface force, which curves on the film's own
nanometres; rounding adds ``eps |f| / delta ~ 2e-10`` relative at most. Measured
``max |J - J_fd| / max |J|``: 2.3e-11 (default), 2.9e-11 / 2.7e-11 (slip on both / one wall),
6.3e-9 (surface forces), 1.8e-10 (free sphere), 4.8e-13 ... 1.6e-12 (viscoelastic iteration
matrices); they fall as delta^2 (6.3e-7, 6.3e-9, 6.3e-11 for the surface forces at
delta = 1e-5, 1e-6, 1e-7 s_j): the analytic matrix is the limit. Asserted: < 1e-6. A wrong
term (a sign, a factor 2, a missing Pi' or slip derivative) changes J by O(1) of its entries.
"""

from __future__ import annotations

import dataclasses as dc
import math

import numpy as np
import pytest

from drainage_model import Scenario
from drainage_model.scenario.parameters import (
    Apparatus,
    Coating,
    Fluid,
    Geometry,
    Numerics,
    Protocol,
    SurfaceForces,
)
from drainage_model.solver.stepper import DrainageSolver

REL_STEP = 1e-6
TOL = 1e-6


def _fixed(s: Scenario, nodes: int = 50, end: float = 120.0) -> Scenario:
    return dc.replace(s, numerics=dc.replace(s.numerics, radial_nodes=nodes, rtol=1e-6),
                      protocol=dc.replace(s.protocol, end_time=end, profile_times=()))


def _scenes() -> dict[str, tuple[Scenario, float]]:
    """Name -> (scenario, time of the state): Fig. 4b variants, each deformed at that time."""
    base = _fixed(Scenario.default())
    slip = {walls: dc.replace(base, fluid=Fluid(viscosity=0.2, shifted_plane=0.0,
                                                slip_length=20e-9, slip_walls=walls))
            for walls in ("both", "one")}
    surface = dc.replace(base, surface_forces=SurfaceForces(hamaker_constant=4e-19,
                                                            equilibrium_gap=0.5e-9))
    r, v0 = 0.01, 0.01
    m = 4 / 3 * math.pi * r**3 * 1000.0
    z = (m * v0**2 / (1e6 / 0.75 * math.sqrt(r))) ** 0.4
    free = Scenario(geometry=Geometry(sphere_radius=r),
                    coating=Coating(model="half_space", youngs_modulus=1e6, poisson_ratio=0.5),
                    fluid=Fluid(viscosity=m * v0 / (6 * math.pi * r**2 * 30.0),
                                shifted_plane=0.0),
                    apparatus=Apparatus(spring_constant=50.0, initial_gap=z, mass=m,
                                        initial_velocity=v0),
                    protocol=Protocol(drive_velocity=1e-4, end_time=8 * z / v0,
                                      output_interval=0.02 * z / v0),
                    numerics=Numerics(radial_nodes=50, rtol=1e-6, on_contact="continue",
                                      outer_radius=0.6 * r))
    return {"default": (base, 100.0), "slip_both": (slip["both"], 100.0),
            "slip_one": (slip["one"], 100.0), "surface_forces": (surface, 100.0),
            "free_sphere": (free, 1.2 * z / v0)}


def _scales(sol: DrainageSolver, y: np.ndarray) -> np.ndarray:
    n = sol.n
    s = np.full(sol.n_y, float(np.abs(y[:n]).max()))
    if sol.free:
        s[n] = max(abs(float(y[n])), sol.h0)
        s[n + 1] = max(abs(float(y[n + 1])), 1e-6)
    return s


def _fd_jacobian(f, y: np.ndarray, scales: np.ndarray) -> np.ndarray:
    cols = []
    for j in range(y.size):
        d = REL_STEP * scales[j]
        yp, ym = y.copy(), y.copy()
        yp[j] += d
        ym[j] -= d
        cols.append((f(yp) - f(ym)) / (2 * d))
    return np.array(cols).T


@pytest.mark.parametrize("name", list(_scenes()))
def test_model_jacobian_is_the_derivative_of_the_residual(name):
    sc, t = _scenes()[name]
    sol = DrainageSolver(sc)
    sol.advance_to(t)
    y = sol.state_vector
    assert float(np.abs(sol.pressure).max()) > 0  # a pressurised film, not the rest state
    model = sol.model
    J = model.jacobian(t, y)
    J_fd = _fd_jacobian(lambda v: model.rhs(t, v), y, _scales(sol, y))
    assert J.shape == (sol.n_y, sol.n_y)
    assert np.abs(J - J_fd).max() / np.abs(J).max() < TOL


@pytest.mark.parametrize("rheology", [
    dict(rheology="standard_linear_solid", instantaneous_modulus=3e6, relaxation_time=2.0),
    dict(rheology="prony", prony_terms=((2e5, 0.1), (5e5, 1.0), (1e6, 10.0))),
], ids=["sls", "prony"])
@pytest.mark.parametrize("spring", [165.3, math.inf], ids=["spring", "stiff"])
def test_viscoelastic_iteration_matrix_is_the_derivative_of_the_corrector(rheology, spring):
    """With the q_k of the corrector eliminated, ``q_k = beta_k sigma + const`` (module doc of
    :mod:`drainage_model.solver.viscoelastic_layer`), the Newton unknowns' rows are
    ``Phi(sigma) = h(sigma)[:n] - c f(t, sigma, h(sigma))`` up to constants, and the iteration
    matrix is ``dPhi/dsigma`` (``c`` a step's ``h/alpha``: 0.5 s here)."""
    base = _fixed(Scenario.default())
    sc = dc.replace(base, coating=dc.replace(base.coating, **rheology),
                    apparatus=dc.replace(base.apparatus, spring_constant=spring))
    sol = DrainageSolver(sc)
    t = 20.0  # before the prescribed motion (k = inf) closes the film at ~32 s
    sol.advance_to(t)
    y = sol.state_vector
    model = sol.model
    chain = model.layer.chain
    n, c = sol.n, 0.5
    beta = chain.beta(c)
    q_const = model.layer.q(y) - beta[:, None] * y[:n]

    def state(sigma):
        return np.concatenate((sigma, (beta[:, None] * sigma + q_const).ravel()))

    def phi(sigma):
        full = state(sigma)
        h = model.gap(t, full)
        return h[:n] - c * model.newton_rhs(t, full, h)

    M = model.iteration_matrix(c, model.jacobian_parts(t, y))
    M_fd = _fd_jacobian(phi, y[:n].copy(), _scales(sol, y))
    assert np.abs(M - M_fd).max() / np.abs(M).max() < TOL


@pytest.mark.parametrize("name", ["default", "surface_forces", "free_sphere"])
@pytest.mark.parametrize("nodes", [50, 1200], ids=["one_block", "many_blocks"])
@pytest.mark.parametrize("dense", [True, False], ids=["dense_J", "parts"])
def test_newton_iteration_matrix_is_c_minus_c_times_the_dense_jacobian(name, nodes, dense):
    """The integrator keeps the dense Jacobian or (large grids) its tridiagonal parts, and
    assembles ``C - c J`` block of rows by block of rows into LAPACK's Fortran-ordered array:
    the very numbers of ``C - c J`` from the dense Jacobian (the same operations in the same
    order; exact in one process), in either mode, with 50 nodes in one block and 1200 over
    many. A free sphere always keeps its dense Jacobian."""
    sc, t = _scenes()[name]
    sc = dc.replace(sc, numerics=dc.replace(sc.numerics, radial_nodes=nodes))
    sol = DrainageSolver(sc)
    y = sol.state_vector
    y[:sol.n] = np.linspace(2e4, 0.0, sol.n)  # a pressurised film (no run needed)
    model = sol.model
    model.dense_newton_jacobian = dense or model.free
    c = 0.37
    expected = model.C - c * model.jacobian(t, y)
    J = model.newton_jacobian(t, y)
    assert J.shape == model.newton_jacobian_shape
    assert J.shape == ((sol.n_y, sol.n_y) if dense or model.free else (6, sol.n))
    M = model.iteration_matrix(c, J)
    assert M.flags.f_contiguous
    assert np.array_equal(M, expected)
