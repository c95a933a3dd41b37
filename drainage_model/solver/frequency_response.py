"""Small-amplitude oscillatory response of the film in the frequency domain (dynamic SFA,
colloidal-probe AFM): one complex linear solve per distance and frequency.

The sphere position oscillates about a mean undeformed gap ``Dbar`` (prescribed motion: the
sphere is held, no drift, no static force), ``D(t) = Dbar + Re[h_w e^{i w t}]``, and the film's
repulsive force on the sphere is read as ``F(t) = F0 + Re[F_w e^{i w t}]``. The complex
stiffness is

.. math::  G^* = -F_\\omega / h_\\omega = G' + i G'' \\quad (N/m),

``G'' = 6 pi eta R^2 w/Dbar`` for a rigid, infinite film. ``w`` is the **angular** frequency
(rad/s) throughout (``frequency`` arguments and fields included).

Linearisation (exact to first order in ``h_w``). About the undeformed mean gap
``H0(r) = Dbar + r^2/2R`` (mobility ``m(H0)`` with the shifted plane and Navier slip of the
scenario's fluid) the static pressure is zero, so the film gap is
``h = H0 + Re[(h_w + w_w(r)) e^{i w t}]`` with ``w_w = K p_w`` (the elastic influence matrix of
the time-domain solver, applied forward). Reynolds' finite-volume form
``A_i dh_i/dt = (L(h) p)_i`` (:mod:`drainage_model.physics.lubrication`) loses its
``dL/dh . p`` term (``p0 = 0``) and becomes, per unit ``h_w``,

.. math::  \\bigl(A^{-1} L(H_0) - i\\omega K\\bigr)\\, p_\\omega = i\\omega\\,\\mathbf 1,
           \\qquad G^* = -W^T p_\\omega,

one dense complex system (rows scaled by the control volumes ``A_i``), ``W`` the force
weights of :class:`~drainage_model.physics.radial_grid.RadialGrid`, ``p = 0`` at ``r_max``
(the model's outer condition: a rigid wall gives ``G'' = G''_0 (Lambda/(D + h_s +
Lambda))^2``, ``Lambda = r_max^2/2R``, :func:`~drainage_model.physics.oscillation_reference.\
finite_disk_factor`; choose ``numerics.outer_radius`` accordingly). A rigid wall is the real
tridiagonal system (``G' = 0`` exactly).

Sign convention of the phase: with ``D = Dbar + a cos wt``, ``F - F0 = -a G' cos wt + a G''
sin wt = a |G*| cos(wt + pi + phi)``, ``phi = arg G* = atan2(G'', G')``: **phi is the angle by
which the repulsive force leads the approach displacement** ``x = -(D - Dbar) = a cos(wt +
pi)``. A passive film has ``G'' > 0``, so ``0 < phi < pi``; ``phi = pi/2`` is a pure dashpot
(rigid wall: the force is in phase with the approach velocity), ``phi -> 0`` a pure spring.
The half-space's soft limit is 30 deg (``G'/G'' -> sqrt 3``).

Grid (per distance; ``r_max`` = the scenario's outer radius): the sinh-stretched grid of
:func:`~drainage_model.physics.radial_grid.stretched_grid` with a fraction
:data:`FINE_FRACTION` of the panels inside ``FINE_RADIUS_FACTOR * sqrt(2 R max(Dbar + h_s,
D_e))``: the response lives on the hydrodynamic radius ``sqrt(2 R D)`` and, once the coating
is soft at this frequency (``D < D_e``), on ``sqrt(2 R D_e)``. ``D_e`` is the elastic gap:
``D_c = 8 R (eta w/E*)^{2/3}`` for a half-space; for a bonded layer the gap at which its
first-order storage ``beta1(T, nu) eps`` equals the half-space's at ``D_c``
(:func:`elastic_gap`; a layer is stiffer than the half-space of the same ``E*``, so
``D_e <= D_c``). Measured (tests/solver/test_frequency_response.py,
benchmarks/bench_frequency_response.py): the error is second order in the node spacing
(observed order 2.00), about ``1.7e-4 |G*| (200/N)^2`` at ``r_max/sqrt(2 R D) ~ 700`` over
``D/D_c = 0.01 ... 3``, dominated by the rigid far field; the default :data:`DEFAULT_RADIAL_NODES`
= 301 nodes gives ~8e-5 (401: 4e-5, 801: 1e-5) at a warm cost of ~4-5 ms per distance (one
BLAS thread; 55-60 ms at 801 nodes; cold, with the matrix build: ~40 ms half-space, ~1 s
layered). Each result carries a Richardson estimate of its discretisation error
(``G_storage_error``, ``G_loss_error`` = ``|G_N - G_{N/2}|/3`` on the nested grid of every second
node; the coarse elastic matrix is the fine one restricted to the coarse hat functions, the
same matrix a build on the coarse grid gives, so the estimate costs one small solve).

The elastic matrix is the expensive part (a layered coating: ~1 s at r_max/delta ~ 200); it
comes from :func:`~drainage_model.physics.elastic_operator.elastic_matrix_for` and thus the
in-process and disk caches (:mod:`drainage_model.physics.elastic_cache`), keyed on the exact
nodes: a frequency sweep at one distance with ``D >= D_e``, and every distance below ``D_e``,
reuse one grid and one matrix.
"""

from __future__ import annotations

import dataclasses as dc
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.linalg import solve_banded
from scipy.linalg.lapack import zgesv

from ..physics.elastic_matrix import thin_layer_operator
from ..physics.elastic_operator import elastic_matrix_for, elastic_operator_kind
from ..physics.layered_kernel import layered_kernel
from ..physics.lubrication import LubricationOperator, Mobility
from ..physics.oscillation_reference import (
    HALF_SPACE_FIRST_ORDER,
    crossover_distance,
)
from ..physics.radial_grid import RadialGrid, stretched_grid
from ..physics.root_finding import brentq
from .blas_threads import limit_blas_threads

__all__ = [
    "DEFAULT_RADIAL_NODES",
    "FINE_FRACTION",
    "FINE_RADIUS_FACTOR",
    "LinearResponse",
    "elastic_gap",
    "linear_response",
    "response_grid",
]

#: Default node count (300 panels): ~8e-5 relative discretisation error of G* (module doc).
DEFAULT_RADIAL_NODES = 301
#: Fine radius of the grid in units of ``sqrt(2 R max(D + h_s, D_e))``.
FINE_RADIUS_FACTOR = 3.0
#: Fraction of the panels inside the fine radius (fewer than the transient solver's 0.6: the
#: rigid far field out to r_max, whose resistance sets the pressure level, needs the nodes).
FINE_FRACTION = 0.4


@dataclass(frozen=True)
class LinearResponse:
    """Small-amplitude response at one mean distance and one angular frequency (SI).

    ``G_storage`` ``G'`` and ``G_loss`` ``G''`` (N/m): ``G* = -F_w/h_w = G' + i G''``.
    ``phase`` = ``arg G* = atan2(G'', G')`` (rad): the lead of the repulsive force over the
    approach displacement ``-(D - Dbar)`` (``pi/2``: pure dashpot, ``-> 0``: pure spring;
    module doc). ``amplitude`` ``a`` (m, ``nan`` if none was given) and ``force_amplitude`` =
    ``|G*| a`` (N, ``nan`` without an amplitude): the linear theory's force oscillation, valid
    for ``a << Dbar`` (a rigid wall's first harmonic is larger by ``1 + (a/Dbar)^2/4 + ...``,
    :func:`~drainage_model.physics.oscillation_reference.rigid_finite_amplitude_loss`).
    ``G_storage_error``/``G_loss_error``: Richardson estimates of the discretisation error
    (N/m; ``nan`` when the grid has an odd number of panels). ``radial_nodes``: the grid's node
    count; ``elastic_gap``: ``D_e`` used to size it (m; 0 for a rigid wall).
    """

    distance: float
    frequency: float
    G_storage: float
    G_loss: float
    force_amplitude: float
    phase: float
    amplitude: float
    G_storage_error: float = math.nan
    G_loss_error: float = math.nan
    radial_nodes: int = 0
    elastic_gap: float = 0.0

    @property
    def complex_stiffness(self) -> complex:
        """``G* = G' + i G''`` (N/m)."""
        return complex(self.G_storage, self.G_loss)

    @property
    def angular_frequency(self) -> float:
        """``w`` (rad/s), the same as ``frequency``."""
        return self.frequency


def _beta1_sizing(T: float, nu: float) -> float:
    """``beta1(T, nu)`` by a fixed 5 x 32-point Gauss-Legendre rule (to ~1e-7; the adaptive
    reference :func:`~drainage_model.physics.oscillation_reference.bonded_layer_first_order`
    costs ~30 ms per value)."""
    k, wk = _beta1_rule()
    return float(3.0 / 16.0 * np.sum(wk * layered_kernel(k * T, nu)))


@lru_cache(maxsize=1)
def _beta1_rule() -> tuple[np.ndarray, np.ndarray]:
    from scipy.special import k1

    t, w = np.polynomial.legendre.leggauss(32)
    panels = [(0.0, 0.5), (0.5, 2.0), (2.0, 6.0), (6.0, 15.0), (15.0, 30.0)]
    k = np.concatenate([0.5 * (b - a) * t + 0.5 * (a + b) for a, b in panels])
    wk = np.concatenate([0.5 * (b - a) * w for a, b in panels])
    return k, wk * (k * k1(k)) ** 2


def elastic_gap(scenario, omega: float) -> float:
    """``D_e`` (m): the gap below which the coating's deformation dominates the response at
    angular frequency ``omega``: ``D_c = 8 R (eta w/E*)^{2/3}`` for a half-space, 0 for a rigid
    wall, and for a bonded layer the root of ``beta1(delta/sqrt(2 R D_e), nu) (D_c/D_e)^{3/2} =
    beta1_HS`` (the first-order storage of the layer at ``D_e`` equals the half-space's at
    ``D_c``; found to 1 %, it only sizes the grid)."""
    c = scenario.coating
    if c.model == "rigid":
        return 0.0
    R = scenario.geometry.sphere_radius
    dc_hs = crossover_distance(R, scenario.fluid.viscosity, omega, c.reduced_modulus)
    if c.model != "layered":
        return dc_hs
    delta, nu = c.thickness, c.poisson_ratio

    def phi(s: float) -> float:  # s = ln(D_e/D_c); increasing in s
        beta1 = _beta1_sizing(delta / math.sqrt(2.0 * R * dc_hs * math.exp(s)), nu)
        return s - (2.0 / 3.0) * math.log(max(beta1, 1e-300) / HALF_SPACE_FIRST_ORDER)

    if phi(0.0) <= 0.0:
        return dc_hs
    lo = -1.0
    while phi(lo) > 0.0:
        lo *= 2.0
        if lo < -200.0:
            return dc_hs * math.exp(lo)
    return dc_hs * math.exp(brentq(phi, lo, 0.0, xtol=1e-2))


def response_grid(distance: float, *, outer_radius: float, sphere_radius: float,
                  radial_nodes: int = DEFAULT_RADIAL_NODES, elastic_gap: float = 0.0,
                  shifted_plane: float = 0.0) -> RadialGrid:
    """The grid :func:`linear_response` uses at one distance (module doc): ``radial_nodes``
    nodes, a fraction :data:`FINE_FRACTION` of the panels inside
    ``FINE_RADIUS_FACTOR sqrt(2 R max(distance + shifted_plane, elastic_gap))``."""
    n_panels = int(radial_nodes) - 1
    if n_panels < 2:
        raise ValueError(f"radial_nodes = {radial_nodes!r} is invalid: must be >= 3")
    gap = max(distance + shifted_plane, elastic_gap)
    fine = FINE_RADIUS_FACTOR * math.sqrt(2.0 * sphere_radius * gap)
    return stretched_grid(outer_radius, n_panels, fine, FINE_FRACTION)


def _coarse_hat_prolongation(r: np.ndarray) -> np.ndarray:
    """``P`` (n_fine x n_coarse): nodal values of each coarse hat function (nodes ``r[::2]``)
    on the fine nodes ``r``; ``K_coarse = K_fine[::2] @ P`` exactly (piecewise-linear
    pressures are nested)."""
    nf = r.size
    nc = (nf + 1) // 2
    P = np.zeros((nf, nc))
    P[0::2, :] = np.eye(nc)
    odd = np.arange(1, nf, 2)
    t = (r[odd] - r[odd - 1]) / (r[odd + 1] - r[odd - 1])  # position inside the coarse element
    j = (odd - 1) // 2
    P[odd, j] = 1.0 - t
    P[odd, j + 1] = t
    return P


class _System:
    """Operators of one grid: the Reynolds operator, A, W and the elastic matrix rows."""

    def __init__(self, grid: RadialGrid, K: np.ndarray | None, mobility: Mobility,
                 sphere_radius: float):
        self.grid = grid
        self.n = grid.n_nodes - 1
        self.lub = LubricationOperator(grid, mobility, sphere_radius)
        self.R = sphere_radius
        self.A = grid.volumes[: self.n]
        self.W = grid.force_weights[: self.n]
        self.K = None if K is None else np.asarray(K)[: self.n, : self.n]

    def stiffness(self, distance: float, omega: float) -> complex:
        """``G* = -W^T p_w`` per unit ``h_w`` (module doc)."""
        n = self.n
        H0 = distance + self.grid.r**2 / (2.0 * self.R)
        (lower, diag, upper), _ = self.lub.jacobian_parts(H0, np.zeros(n))
        if not np.all(np.isfinite(diag)):
            raise ValueError(f"distance = {distance!r} m: the mean film H0 + h_s must be > 0")
        A = self.A
        if self.K is None:  # rigid wall: real tridiagonal, p_w = i w (A^-1 L)^-1 1
            ab = np.zeros((3, n))
            ab[0, 1:] = upper / A[:-1]
            ab[1] = diag / A
            ab[2, :-1] = lower / A[1:]
            q = solve_banded((1, 1), ab, np.ones(n), check_finite=False)
            return complex(0.0, -omega * float(self.W @ q))
        M = (-1j * omega) * self.K  # new complex array (Fortran order below for LAPACK)
        idx = np.arange(n)
        M[idx, idx] += diag / A
        M[idx[:-1], idx[:-1] + 1] += upper / A[:-1]
        M[idx[1:], idx[1:] - 1] += lower / A[1:]
        rhs = np.full(n, 1j * omega)
        _, _, p, info = zgesv(np.asfortranarray(M), rhs, overwrite_a=1, overwrite_b=1)
        if info != 0:
            raise np.linalg.LinAlgError(f"zgesv: info = {info} (singular response matrix)")
        return complex(-(self.W @ p))


def _elastic_matrices(scenario, distance: float, grid: RadialGrid,
                      elastic_matrix: Callable[[RadialGrid], np.ndarray] | None,
                      coarse: RadialGrid | None):
    """``(K_fine, K_coarse)`` (None for a rigid wall); the fine one through the project's
    operator choice and caches, the coarse one restricted from it where that is exact."""
    if elastic_matrix is not None:
        Kf = np.asarray(elastic_matrix(grid))
        Kc = None if coarse is None else np.asarray(elastic_matrix(coarse))
        return Kf, Kc
    if scenario.coating.model == "rigid":
        return None, None
    # the operator choice (thin-layer vs full kernel) is made at the gap of this distance
    s = dc.replace(scenario, apparatus=dc.replace(scenario.apparatus, initial_gap=distance))
    if elastic_operator_kind(s, grid) == "thin_layer":
        # what elastic_matrix_for builds (uncached, tridiagonal), on both grids: a
        # finite-volume Laplacian is not a hat-basis matrix, so it is not restricted
        c = s.coating
        kw = dict(youngs_modulus=c.youngs_modulus, poisson_ratio=c.poisson_ratio,
                  thickness=c.thickness)
        Kc = None if coarse is None else thin_layer_operator(coarse.r, **kw)
        return thin_layer_operator(grid.r, **kw), Kc
    Kf = elastic_matrix_for(s, grid)
    Kc = None if coarse is None else np.asarray(Kf)[::2] @ _coarse_hat_prolongation(grid.r)
    return Kf, Kc


def _complex_compliance(coating, omega: float) -> complex | None:
    """A viscoelastic coating's ``J*(w) E_ref = j_0 + sum_k j_k/(1 + i w lambda_k)`` (its
    creep spectrum, :mod:`drainage_model.physics.viscoelastic`, relative to the relaxed
    modulus of the elastic matrix): by the correspondence principle the layer answers an
    oscillation at ``w`` as an elastic one of compliance ``J*(w)``, so ``K -> K J*(w) E_ref``
    (``nu`` time-independent); ``None`` for an elastic coating."""
    if getattr(coating, "rheology", "elastic") == "elastic" or coating.model == "rigid":
        return None
    from ..physics.viscoelastic import creep_spectrum

    spectrum = creep_spectrum(coating)
    if spectrum is None:
        return None
    j0, jk = spectrum.weights
    lam = np.asarray(spectrum.retardation_times, dtype=float)
    return complex(j0 + np.sum(jk / (1.0 + 1j * omega * lam)))


def linear_response(scenario, distances: Iterable[float] | float, frequency: float, *,
                    amplitude: float | None = None, radial_nodes: int | None = None,
                    grid: RadialGrid | None = None, estimate_error: bool = True,
                    elastic_matrix: Callable[[RadialGrid], np.ndarray] | None = None,
                    ) -> list[LinearResponse]:
    """Small-amplitude response at each mean distance ``Dbar`` (m) and one **angular**
    frequency ``frequency`` = ``w`` (rad/s) (module doc).

    ``scenario``: geometry, coating, fluid (viscosity, shifted plane, slip) and
    ``scenario.outer_radius`` are used; the apparatus and protocol are not (the motion is
    prescribed). ``amplitude``: the drive amplitude ``a`` (m, ``0 <= a < Dbar``) for
    ``force_amplitude = |G*| a``. ``radial_nodes``: node count of the per-distance grid
    (default ``numerics.radial_nodes`` if set, else :data:`DEFAULT_RADIAL_NODES`; odd counts
    give the nested error estimate). ``grid``: one explicit grid for every distance (its
    ``r_max`` replaces the scenario's). ``estimate_error``: the Richardson estimate on every
    second node (one extra small solve). ``elastic_matrix``: a callable ``grid -> (n, n)``
    matrix ``w = K p`` on the grid's nodes replacing the scenario's coating (e.g. a Winkler
    layer ``diag(delta/M)``; without a ``grid`` the grid is then sized from the half-space
    ``D_c`` of the scenario's ``E*``, none for a rigid coating: pass a grid from
    :func:`response_grid` with the operator's own elastic gap); without it the coating's
    operator comes from :func:`~drainage_model.physics.elastic_operator.elastic_matrix_for`
    (cached). Returns one :class:`LinearResponse` per distance, in order.
    """
    limit_blas_threads()
    omega = float(frequency)
    if not (omega > 0.0 and math.isfinite(omega)):
        raise ValueError(f"frequency = {frequency!r} is invalid: must be a finite angular "
                         "frequency > 0 rad/s")
    try:
        ds = [float(d) for d in distances]  # type: ignore[union-attr]
    except TypeError:  # one distance
        ds = [float(distances)]  # type: ignore[arg-type]
    a = math.nan if amplitude is None else float(amplitude)
    g, fl = scenario.geometry, scenario.fluid
    R = g.sphere_radius
    mobility = Mobility(fl.viscosity, fl.shifted_plane, fl.slip_length, fl.slip_walls)
    if radial_nodes is None:
        radial_nodes = scenario.numerics.radial_nodes or DEFAULT_RADIAL_NODES
    d_e = 0.0
    if grid is None:
        d_e = elastic_gap(scenario, omega) if elastic_matrix is None else crossover_distance(
            R, fl.viscosity, omega, scenario.coating.reduced_modulus)
    creep = None if elastic_matrix is not None else _complex_compliance(scenario.coating, omega)
    out = []
    for D in ds:
        if not (D > 0.0 and math.isfinite(D)):
            raise ValueError(f"distance = {D!r} m is invalid: must be > 0")
        if amplitude is not None and not 0.0 <= a < D:
            raise ValueError(f"amplitude = {a!r} m is invalid at distance {D!r} m: must be in "
                             "[0, distance) (small-amplitude theory: a << distance)")
        gr = grid if grid is not None else response_grid(
            D, outer_radius=scenario.outer_radius, sphere_radius=R, radial_nodes=radial_nodes,
            elastic_gap=d_e, shifted_plane=fl.shifted_plane)
        nested = estimate_error and (gr.n_nodes - 1) % 2 == 0 and gr.n_nodes >= 5
        coarse = RadialGrid(gr.r[::2]) if nested else None
        Kf, Kc = _elastic_matrices(scenario, D, gr, elastic_matrix, coarse)
        if creep is not None and Kf is not None:
            Kf = Kf * creep
            Kc = None if Kc is None else Kc * creep
        G = _System(gr, Kf, mobility, R).stiffness(D, omega)
        err_s = err_l = math.nan
        if coarse is not None:
            Gc = _System(coarse, Kc, mobility, R).stiffness(D, omega)
            err_s = abs(G.real - Gc.real) / 3.0
            err_l = abs(G.imag - Gc.imag) / 3.0
        out.append(LinearResponse(
            distance=D, frequency=omega, G_storage=G.real, G_loss=G.imag,
            force_amplitude=abs(G) * a, phase=math.atan2(G.imag, G.real), amplitude=a,
            G_storage_error=err_s, G_loss_error=err_l, radial_nodes=gr.n_nodes,
            elastic_gap=d_e))
    return out
