"""The discrete drainage model: state layout, gap map, Reynolds residual and its Jacobian.

Wang & Frechette 2018, SI units. Unknowns: the nodal total normal stress ``sigma = p + Pi(h)``
(``p`` alone without surface forces; ``p = 0`` at ``r_max``). The gap is a *forward* map of
the stress (the elastic matrix is applied, never inverted):

.. math::  h = h_0 - X_m(t) + \\frac{W^T \\sigma}{k} + \\frac{r^2}{2R} + K \\sigma
           \\;=\\; h_{base} - X_m(t) + C \\sigma,   \\qquad  C = K + k^{-1}\\,\\mathbf 1 W^T

(eq. 6: ``k S = F = W^T sigma``; eq. 3-5: ``w = K sigma``). Reynolds (eq. 2) in finite-volume
form ``A_i dh_i/dt = (L(h) p)_i`` becomes the index-1 DAE with constant mass matrix

.. math::  C \\dot \\sigma = A^{-1} L(h(\\sigma, t))\\, p + V(t) \\mathbf 1

whose Jacobian is ``J = A^{-1}(L + (\\partial L/\\partial h \\, p) C)``. Variants, parts of
this one model:

* a free sphere (``apparatus.mass > 0``): ``y = (sigma, Y, U)``, the sphere's displacement and
  approach velocity, ``h = h_base - Y + K sigma``, ``Y' = U`` and ``m U' = k (X_m - Y) + F_a -
  W^T sigma`` (eq. 6 with inertia; Davis, Serayssol & Hinch 1986);
* a viscoelastic coating: the retarded stresses ``q_k`` follow in the state
  (:mod:`~drainage_model.solver.viscoelastic_layer`);
* a rigid wall on an infinitely stiff spring: ``p`` is algebraic, ``L(h(t)) p = -A V``.

The model also states the norm of a state-space error (on the gap, the film pressure, the q_k
and a free sphere's velocity) and the corrector pieces the integrator's Newton loop needs.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..physics.lubrication import LubricationOperator, Mobility
from ..physics.radial_grid import RadialGrid
from ..physics.surface_forces import disjoining_pressure_for
from .errors import DrainageSolverError
from .motor_drive import MotorDrive
from .newton_matrix import DENSE_JACOBIAN_MAX_BYTES, c_minus, film_rows
from .viscoelastic_layer import ViscoelasticChain, ViscoelasticLayer

#: Film thickness (m) at which a film under an unregularised attractive van der Waals law
#: (no ``surface_forces.equilibrium_gap``) counts as closed: that law drives h to 0 in finite
#: time with a diverging speed, which no step control can follow to h = 0. 0.165 nm is the
#: "universal" contact separation D0 at which the continuum Hamaker law gives the measured
#: surface energies (Israelachvili, Intermolecular and Surface Forces, 3rd ed. 2011, §13.6).
VDW_CONTACT_GAP = 1.65e-10


class ErrorScales(NamedTuple):
    """Tolerances of one error test: per-node gap scale (m), pressure scale (Pa), a free
    sphere's velocity scale (m/s) and ``Pi'(h)`` of the step attempt (None without surface
    forces)."""

    h: np.ndarray
    p: float
    u: float
    dpi: np.ndarray | None


class DrainageModel:
    """The semi-discrete model on one grid (see module doc): built once, evaluated many times.

    ``counters`` (a dict with ``nfev`` and ``njev``) counts residual and Jacobian
    evaluations for the integrator's statistics."""

    def __init__(self, scenario, grid: RadialGrid, elastic_matrix: np.ndarray,
                 counters: dict | None = None):
        g, ap, fl = scenario.geometry, scenario.apparatus, scenario.fluid
        self.scenario = scenario
        self.counters = counters if counters is not None else {"nfev": 0, "njev": 0}
        self.grid = grid
        r = grid.r
        n = r.size - 1  # pressure unknowns (p_N = 0)
        self.n = n
        K = elastic_matrix
        if K.shape != (n + 1, n + 1):
            raise ValueError(f"elastic matrix has shape {K.shape}, expected {(n + 1, n + 1)}")
        self.K = K[:, :n]
        self.W = grid.force_weights[:n]
        self.drive = MotorDrive(scenario.protocol)
        self._build_mechanics(ap)
        self.A = grid.volumes[:n]
        self.surface = disjoining_pressure_for(scenario)
        self.base_gap = ap.initial_gap + r**2 / (2.0 * g.sphere_radius)
        if self.applied_force and not self.free and self.inv_k:
            # a constant force F_a on a sphere held by the spring: k S = F - F_a (eq. 6), so
            # the gap opens by -F_a/k (a preload pressing the sphere towards the flat)
            self.base_gap = self.base_gap - self.applied_force * self.inv_k
        self.h0 = ap.initial_gap
        self.hs = fl.shifted_plane
        self.lub = LubricationOperator(
            grid, Mobility(fl.viscosity, fl.shifted_plane, fl.slip_length, fl.slip_walls),
            g.sphere_radius)
        #: Reynolds central pressure per unit approach speed at the start, 3 eta R/(h0 + hs)^2
        self.pressure_per_velocity = 3.0 * fl.viscosity * g.sphere_radius / (self.h0 + self.hs)**2
        self.algebraic = (scenario.coating.model == "rigid" and not self.free
                          and self.inv_k == 0.0)
        self.initial_velocity = float(getattr(ap, "initial_velocity", 0.0) or 0.0)
        chain = ViscoelasticChain.of(scenario.coating, n)
        self.layer = None if chain is None else ViscoelasticLayer(chain, self)
        #: width of the state: the Newton unknowns plus m n retarded stresses
        self.n_state = self.n_y + (0 if chain is None else chain.m * n)
        #: the speed scale (m/s): the drive's fastest speed, for a free sphere at least its
        #: initial or settling speed through the Reynolds drag 6 pi eta R^2 U/(h0 + hs)
        speed = self.drive.speed
        if self.free:
            drag = 6.0 * math.pi * fl.viscosity * g.sphere_radius**2 / (self.h0 + self.hs)
            speed = max(abs(self.initial_velocity), abs(self.applied_force) / drag, speed)
        self.speed_scale = speed
        # the dense Newton work arrays (n_y x n_y), made on first use: the Jacobian and the
        # iteration matrix that its LU factorisation overwrites
        self._jacobian_work: np.ndarray | None = None
        self._iteration_work: np.ndarray | None = None
        #: whether the Newton iteration keeps the dense Jacobian (else its tridiagonal parts)
        self.dense_newton_jacobian = self.free or 8 * self.n_y**2 <= DENSE_JACOBIAN_MAX_BYTES
        self._norm_work: np.ndarray | None = None  # |C e| / scale of the error norm

    def _build_mechanics(self, ap) -> None:
        """The spring, the free sphere and the constant mass matrix ``C`` (module doc)."""
        n = self.n
        k = ap.spring_constant
        self.mass = float(getattr(ap, "mass", 0.0) or 0.0)
        self.free = self.mass > 0.0
        self.k = 0.0 if k is None else float(k)
        self.applied_force = float(getattr(ap, "applied_force", 0.0) or 0.0)
        if self.free:
            self.inv_k = 0.0
            self.n_y = n + 2
            G = np.zeros((n + 1, n + 2))
            G[:, :n] = self.K
            G[:, n] = -1.0  # h = h0 + r^2/2R - Y + K sigma
            self.C_full = G
            M = np.zeros((n + 2, n + 2))
            M[:n] = G[:n]
            M[n, n] = 1.0           # dY/dt = U
            M[n + 1, n + 1] = self.mass  # m dU/dt = forces
            self.C = M
            self.mass_extra = np.array([1.0, self.mass])
        else:
            self.inv_k = 0.0 if math.isinf(k) else 1.0 / k
            self.n_y = n
            # K + k^-1 1 W^T, the row k^-1 W broadcast (the same numbers, no N x N outer)
            self.C_full = self.K + (self.inv_k * self.W)[None, :]
            self.C = self.C_full[:n]
            self.mass_extra = None

    # ------------------------------------------------------------------ the state
    def initial_state(self) -> np.ndarray:
        """The state at t = 0: stress-free, except where the start must be consistent (a
        rigid wall's algebraic pressure, a preloaded spring, a free rigid sphere's drag, a
        Kelvin-Voigt layer's instantaneously rigid stress)."""
        n = self.n
        y = np.zeros(self.n_state)
        rigid = self.scenario.coating.model == "rigid"
        if self.algebraic:
            y[:] = self.algebraic_pressure(0.0)
        elif not self.free and self.inv_k and (
                self.applied_force or (self.surface is not None and rigid)):
            y[:n] = self.preloaded_stress()
        elif self.free:
            y[n + 1] = self.initial_velocity
            if rigid:
                # a rigid wall has no compliance: the film pressure is algebraic in U, so the
                # start must be consistent, L(h0) p = -A U0 (an elastic coating starts
                # stress-free, sigma = 0, and builds its pressure in time)
                y[:n] = self.algebraic_pressure(0.0, velocity=self.initial_velocity)
        if self.layer is not None and self.layer.chain.j0 == 0.0:
            # Kelvin-Voigt: no instantaneous compliance, so the stress is algebraic (index 1)
            # and must start consistent with the drive (a rigid-like start)
            y[:n] = self.consistent_stress(0.0, y)
        return y

    def hydrodynamic_pressure(self, y: np.ndarray, h: np.ndarray) -> np.ndarray:
        """``p = sigma - Pi(h)`` at the unknown nodes (state ``y``, its gap ``h``)."""
        sigma = y[:self.n]
        if self.surface is None:
            return sigma.copy()
        return sigma - self.surface(h[:self.n])[0]

    def gap(self, t: float, p: np.ndarray, motor_position: float | None = None) -> np.ndarray:
        """``h(r_i)`` at all nodes, including ``r_max``, for the state ``p`` (motor position
        from the drive unless given). A free sphere's position is in the state: the motor
        then only moves the spring's base."""
        if self.layer is not None:
            if self.free:
                return self.base_gap + self.layer.gap_map(p)
            xm = self.drive.position(t) if motor_position is None else motor_position
            return self.base_gap - xm + self.layer.gap_map(p)
        if self.free:
            return self.base_gap + self.C_full @ p
        xm = self.drive.position(t) if motor_position is None else motor_position
        return self.base_gap - xm + self.C_full @ p

    def gap_deviation(self, p: np.ndarray) -> np.ndarray:
        """The state's part of the gap, ``h - base + X_m``, at all nodes."""
        return self.C_full @ p if self.layer is None else self.layer.gap_map(p)

    def deformation(self, y: np.ndarray) -> np.ndarray:
        """The coating's deformation ``w`` (m) at all nodes for the state ``y``."""
        return self.K @ y[:self.n] if self.layer is None else self.layer.deformation(y)

    def central_deformation(self, y: np.ndarray) -> float:
        """``w(0)`` (m)."""
        if self.layer is None:
            return float(self.K[0] @ y[:self.n])
        return float(self.K[0] @ self.layer.compliance_stress(y))

    # ------------------------------------------------------------------ the residual
    def sphere_force(self, t: float, y: np.ndarray) -> float:
        """Net force on a free sphere towards the flat: spring + applied - film (N)."""
        n = self.n
        spring = self.k * (self.drive.position(t) - y[n]) if self.k else 0.0
        return spring + self.applied_force - float(self.W @ y[:n])

    def rhs(self, t: float, p: np.ndarray, h: np.ndarray | None = None) -> np.ndarray:
        """``f`` of ``C y' = f(t, y)`` for the Newton unknowns ``p`` (``h``: its gap)."""
        if h is None:
            h = self.gap(t, p)
        self.counters["nfev"] += 1
        if self.surface is None and not self.free:
            return self.lub.apply(h, p) / self.A + self.drive.velocity_at(t)
        n = self.n
        film = self.lub.apply(h, self.hydrodynamic_pressure(p, h)) / self.A
        if not self.free:
            return film + self.drive.velocity_at(t)
        # Reynolds rows: K sigma' - Y' = L p / A; then Y' = U and m U' = net force (eq. 6
        # with inertia; Davis, Serayssol & Hinch 1986)
        return np.concatenate((film, (p[n + 1], self.sphere_force(t, p))))

    def newton_rhs(self, t: float, y: np.ndarray, h: np.ndarray) -> np.ndarray:
        """The right-hand side of the Newton unknowns' rows for the full state ``y`` (the q_k
        of a viscoelastic layer enter through the gap ``h`` only)."""
        if self.layer is None:
            return self.rhs(t, y, h)
        return self.rhs(t, y[:self.n_y], h)

    # ------------------------------------------------------------------ the Jacobian
    def film_jacobian_parts(self, t: float, p: np.ndarray):
        """``((lower, diag, upper), (qm, qd, qp))``: the tridiagonal Reynolds operator L(h)
        and the rows of d(L p)/dh at the state ``p`` (with surface forces, p = sigma - Pi(h),
        so d(L p)_i/dh_j gains -L_ij Pi'(h_j); p_N = 0 stays fixed; qm enters with a minus
        sign, d/dh_{i-1} = -qm_i)."""
        h = self.gap(t, p)
        n = self.n
        hydro = p[:n] if self.surface is None else self.hydrodynamic_pressure(p, h)
        (lower, diag, upper), (qm, qd, qp, n) = self.lub.jacobian_parts(h, hydro)
        if self.surface is not None:
            dpi = self.surface(h[:n])[1]
            qd = qd - diag * dpi
            qp = qp.copy()
            qp[:-1] -= upper * dpi[1:]
            qm = qm.copy()
            qm[1:] += lower * dpi[:-1]
        return (lower, diag, upper), (qm, qd, qp)

    def jacobian(self, t: float, p: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """``df/dy`` (dense, n_y x n_y) of the elastic model at the state ``p`` (written into
        ``out`` if given)."""
        (lower, diag, upper), (qm, qd, qp) = self.film_jacobian_parts(t, p)
        J = self._assemble_jacobian(lower, diag, upper, qm, qd, qp, self.C_full, out)
        self.counters["njev"] += 1
        return J

    def _assemble_jacobian(self, lower, diag, upper, qm, qd, qp, Cf,
                           out: np.ndarray | None = None) -> np.ndarray:
        """``A^-1 (L + (dL/dh p) Cf)`` from the tridiagonal parts for the gap map ``Cf``
        (``dh/dy``, ``(n + 1, n_y)``), plus a free sphere's two rows of motion; in ``out``
        (or a new array)."""
        n = self.n
        J = np.empty((self.n_y, Cf.shape[1])) if out is None else out
        film_rows((lower, diag, upper, qm, qd, qp), Cf, self.A, J)
        if self.free:
            extra = J[n:]
            extra[:] = 0.0
            extra[0, n + 1] = 1.0          # dY/dt = U
            extra[1, :n] = -self.W         # m dU/dt = k (X_m - Y) + F_applied - W^T sigma
            extra[1, n] = -self.k
        return J

    def jacobian_parts(self, t: float, p: np.ndarray) -> np.ndarray:
        """The tridiagonal parts of the Jacobian, ``(lower, diag, upper, qm, qd, qp)`` as a
        ``(6, n)`` array (lower/upper padded with a 0), from which a viscoelastic layer's
        iteration matrix is assembled for each ``c`` (the eliminated q_k make it depend on
        c)."""
        n = self.n
        (lower, diag, upper), (qm, qd, qp) = self.film_jacobian_parts(t, p)
        parts = np.zeros((6, n))
        parts[0, :-1] = lower
        parts[1] = diag
        parts[2, :-1] = upper
        parts[3], parts[4], parts[5] = qm, qd, qp
        self.counters["njev"] += 1
        return parts

    def newton_jacobian(self, t: float, p: np.ndarray) -> np.ndarray:
        """What the integrator keeps as its Jacobian: the tridiagonal parts (viscoelastic, and
        an elastic model too large for :data:`DENSE_JACOBIAN_MAX_BYTES`; :meth:`jacobian_parts`,
        O(N): the dense ``J`` is then assembled only into the iteration matrix) or the dense
        ``J`` in the model's work array, overwritten by the next call."""
        if self.layer is not None or not self.dense_newton_jacobian:
            return self.jacobian_parts(t, p)
        if self._jacobian_work is None:
            self._jacobian_work = np.empty((self.n_y, self.n_y))
        return self.jacobian(t, p, out=self._jacobian_work)

    @property
    def newton_jacobian_shape(self) -> tuple[int, int]:
        """The shape of :meth:`newton_jacobian`'s array."""
        if self.layer is not None or not self.dense_newton_jacobian:
            return (6, self.n)
        return (self.n_y, self.n_y)

    def iteration_matrix(self, c: float, J: np.ndarray) -> np.ndarray:
        """Newton's matrix ``M - c J`` of the corrector ``M (d + psi) = c f(y)``; for a
        viscoelastic layer ``M_eff - c J_eff`` with the linear, diagonal q equations
        eliminated exactly, assembled from the tridiagonal parts ``J`` for the gap map
        ``G_eff`` of this ``c``. The elastic one is the model's work array, overwritten by the
        next call (and by the LU factorisation made of it)."""
        if self.layer is None:
            # C - c J straight into a Fortran-ordered work array, which LAPACK's getrf then
            # factorises in place (no copy), through a C-ordered block of rows
            if self._iteration_work is None:
                self._iteration_work = np.empty((self.n_y, self.n_y), order="F")
            M = self._iteration_work
            if not self.dense_newton_jacobian:  # J: the tridiagonal parts
                film_rows(J, self.C_full, self.A, M, c, self.C)
            else:
                c_minus(M, self.C, J, c)
            return M
        n = self.n
        Cf = self.layer.gap_matrix(c)
        lower, diag, upper, qm, qd, qp = J
        J_eff = self._assemble_jacobian(lower[:-1], diag, upper[:-1], qm, qd, qp, Cf)
        if self.free:
            M = np.zeros((n + 2, n + 2))
            M[:n] = Cf[:n]
            M[n, n] = 1.0
            M[n + 1, n + 1] = self.mass
        else:
            M = Cf[:n]
        return M - c * J_eff

    # ------------------------------------------------------------------ algebraic starts
    def algebraic_pressure(self, t: float, velocity: float | None = None,
                           gap: np.ndarray | None = None) -> np.ndarray:
        """Rigid wall moving at ``velocity`` (default: the motor's, for an infinitely stiff
        spring): ``L(h(t)) p = -A V`` (no dynamics in p); returns the stress
        ``sigma = p + Pi(h)`` at the unknown nodes (``gap``: h, if not that of sigma = 0)."""
        h = self.gap(t, np.zeros(self.n_y)) if gap is None else gap
        if np.min(h) + self.hs <= 0:
            raise DrainageSolverError(
                f"gap closed at t = {t:.6g} s under prescribed motion (rigid wall, k = inf)")
        (lower, diag, upper), _ = self.lub.jacobian_parts(h, np.zeros(self.n))
        from scipy.linalg import solve_banded

        ab = np.zeros((3, self.n))
        ab[0, 1:] = upper
        ab[1] = diag
        ab[2, :-1] = lower
        v = self.drive.velocity_at(t) if velocity is None else velocity
        p = solve_banded((1, 1), ab, -self.A * v)
        if self.surface is not None:
            p = p + self.surface(h[:self.n])[0]
        return p

    def preloaded_stress(self) -> np.ndarray:
        """Start of a massless sphere on a spring under an applied force or surface forces:
        the spring is relaxed at t = 0, so the film carries the load at once
        (k S = F - F_a = 0): the rigid lubrication pressure of the approach speed U that
        balances ``F_a`` at the undeformed gap, ``sigma = U p_1 + Pi(h0)``, ``L(h0) p_1 = -A``
        (for a rigid wall the consistent start of the index-1 system, whose pressure must have
        the shape of a Reynolds pressure; an elastic coating deforms under it at once)."""
        n = self.n
        sigma = np.zeros(n)
        h = self.base_gap + self.applied_force * self.inv_k  # the undeformed gap
        p1 = self.algebraic_pressure(0.0, velocity=1.0, gap=h)
        pi = self.surface(h[:n])[0] if self.surface is not None else np.zeros(n)
        p1 = p1 - pi  # algebraic_pressure adds Pi(h)
        u = (self.applied_force - float(self.W @ pi)) / float(self.W @ p1)
        sigma[:] = u * p1 + pi
        return sigma

    def consistent_stress(self, t: float, y: np.ndarray) -> np.ndarray:
        """The stress of an instantaneously rigid layer (Kelvin-Voigt, ``j_0 = 0``) that is
        consistent with the drive at ``t``: the gap rows ``A^-1 L(h)(sigma - Pi) =
        -v + sum_k (j_k/lambda_k) K (sigma - q_k) (+ W^T sigma'/k)`` solved for sigma at the
        current gap (v: the motor's velocity, or a free sphere's U); on a spring the force
        ``W^T sigma`` keeps its value and the spring's rate is the extra unknown."""
        ve = self.layer.chain
        n = self.n
        h = self.gap(t, y)
        (lower, diag, upper), _ = self.lub.jacobian_parts(h, np.zeros(n))
        L = np.diag(diag)
        idx = np.arange(n - 1)
        L[idx, idx + 1] = upper
        L[idx + 1, idx] = lower
        L /= self.A[:, None]
        Kn = self.K[:n]
        M = L - float(ve.rate.sum()) * Kn
        rhs = (-(Kn @ (ve.rate @ self.layer.q(y))) if y.shape[0] > self.n_y
               else np.zeros(n))
        if self.surface is not None:
            rhs = rhs + L @ self.surface(h[:n])[0]
        v = float(y[n + 1]) if self.free else self.drive.velocity_at(t)
        rhs = rhs - v
        if self.free or not self.inv_k:
            return np.linalg.solve(M, rhs)
        big = np.zeros((n + 1, n + 1))
        big[:n, :n] = M
        big[:n, n] = -1.0
        big[n, :n] = self.W
        sol = np.linalg.solve(big, np.concatenate((rhs, [float(self.W @ y[:n])])))
        return sol[:n]

    # ------------------------------------------------------------------ error norm
    def film_pressure_max(self, y: np.ndarray, h: np.ndarray):
        """``(max |p|, Pi'(h))`` of the state ``y`` (gap ``h``; ``Pi'`` None without surface
        forces): the pressure scale and the film-pressure part of the error norm."""
        if self.surface is None:
            return float(np.abs(y[:self.n]).max()), None
        pi, dpi = self.surface(h[:self.n])
        return float(np.abs(y[:self.n] - pi).max()), dpi

    def error_norm(self, e: np.ndarray, scales: ErrorScales,
                   Ce: np.ndarray | None = None) -> float:
        """Max norm of a state-space error ``e``: mapped onto the gap (err h = C e; pass
        ``Ce`` if computed), and on the pressure itself, so the force stays controlled where
        C p << rtol h; the q_k of a viscoelastic layer on the pressure's scale; a free
        sphere's velocity error too (its position error is in the gap's)."""
        h_scale, p_scale = scales.h, scales.p
        if Ce is None:
            Ce = self.C_full @ e if self.layer is None else self.layer.gap_map(e)
        # ndarray methods, not np.max/np.abs wrappers, and a work array for |C e|/scale: this
        # runs ~10 times per step (max |e| = max(max e, -min e), with no |e| array)
        if self.layer is None and self.surface is None and not self.free:
            w = self._norm_work
            if w is None or w.shape != Ce.shape:
                w = self._norm_work = np.empty_like(Ce)
            np.abs(Ce, out=w)
            np.divide(w, h_scale, out=w)
            return max(float(w.max()), float(max(e.max(), -e.min())) / p_scale)
        n = self.n
        # the pressure part is the film pressure's error, e_p = e_sigma - Pi'(h) e_h: the
        # stress sigma = p + Pi is dominated by Pi where the film barely flows, and a
        # tolerance on sigma would leave p (the drag) unresolved
        e_p = e[:n] if self.surface is None else e[:n] - scales.dpi * Ce[:n]
        norm = max(float((np.abs(Ce) / h_scale).max()), float(np.abs(e_p).max()) / p_scale)
        if self.layer is not None:
            norm = max(norm, float(np.abs(e[self.n_y:]).max()) / p_scale)
        if self.free:
            norm = max(norm, abs(float(e[n + 1])) / scales.u)
        return norm

    def corrector(self, c: float, y_pred: np.ndarray, h_pred: np.ndarray, psi: np.ndarray):
        """The NDF corrector ``M (d + psi) = c f(y_pred + d)`` on this model: its first
        iterate and the map of a Newton correction onto the state and the gap."""
        if self.layer is None:
            return ElasticCorrector(self, y_pred, h_pred, psi)
        return LayerCorrector(self, c, y_pred, h_pred, psi)


class ElasticCorrector:
    """Corrector pieces of the elastic (or rigid) model: ``d = 0`` to start; a correction
    ``dy`` moves the gap by ``C dy``. The gap is linear in the state, so it is updated with
    the ``C dy`` each iteration needs anyway instead of being recomputed."""

    def __init__(self, model: DrainageModel, y_pred, h_pred, psi):
        self.C_full = model.C_full
        self.d = np.zeros(model.n_y)
        self.y = y_pred.copy()
        self.h = h_pred.copy()
        self.Cd = np.zeros(model.n + 1)
        self.Mpsi = model.C @ psi

    def expand(self, dy: np.ndarray):
        """``(correction of the state, its gap change)``."""
        return dy, self.C_full @ dy

    @staticmethod
    def finite(dy: np.ndarray, Cdy: np.ndarray) -> bool:
        return bool(np.isfinite(Cdy).all())


class LayerCorrector:
    """Corrector pieces of a viscoelastic layer: the q rows are solved exactly for every
    iterate, ``d_q = beta_k (sigma_pred + d_sigma - q_pred) - (1 - beta_k) psi_q``, so Newton
    runs on the n_y unknowns with the gap rows ``G (d + psi) = c f`` (``G`` the full linear gap
    map); the gap moves by ``G_eff dy`` per correction
    (:mod:`~drainage_model.solver.viscoelastic_layer`)."""

    def __init__(self, model: DrainageModel, c: float, y_pred, h_pred, psi):
        layer = model.layer
        ve = layer.chain
        n, ny = model.n, model.n_y
        self.model = model
        beta = ve.beta(c)
        self.s = ve.j0 + float(ve.jk @ beta)
        d = np.zeros(model.n_state)
        d[ny:] = (beta[:, None] * (y_pred[:n] - layer.q(y_pred))
                  - (1.0 - beta)[:, None] * layer.q(psi)).ravel()
        self.d = d
        self.y = y_pred + d
        self.Cd = layer.gap_map(d)  # the gap change of the q part of the first iterate
        self.h = h_pred + self.Cd
        Gpsi = layer.gap_map(psi)[:n]
        if model.free:
            Gpsi = np.concatenate((Gpsi, (psi[n], model.mass * psi[n + 1])))
        self.Mpsi = Gpsi
        self.beta_rep = np.repeat(beta, n)
        self.m = ve.m

    def expand(self, dy: np.ndarray):
        model = self.model
        n = model.n
        Cdy_full = self.s * (model.K @ dy[:n])
        if model.free:
            Cdy_full -= dy[n]
        elif model.inv_k:
            Cdy_full += model.inv_k * float(model.W @ dy[:n])
        dq = self.beta_rep * np.tile(dy[:n], self.m)
        return np.concatenate((dy, dq)), Cdy_full

    @staticmethod
    def finite(dy: np.ndarray, Cdy: np.ndarray) -> bool:
        return bool(np.isfinite(Cdy).all() and np.isfinite(dy).all())
