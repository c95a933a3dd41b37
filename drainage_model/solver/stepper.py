"""The stepping solver of the drainage model: one object the CLI, the FMUs and the benchmarks drive.

Model (Wang & Frechette 2018, SI units). Unknowns: the nodal pressures ``p`` (``p = 0`` at
``r_max``). The gap is a *forward* map of ``p`` (the elastic matrix is
applied, never inverted):

.. math::  h = h_0 - X_m(t) + \\frac{W^T p}{k} + \\frac{r^2}{2R} + K p
           \\;=\\; h_{base} - X_m(t) + C p,   \\qquad  C = K + k^{-1}\\,\\mathbf 1 W^T

(eq. 6: ``k S = F = W^T p``, ``S = h - h_0 + X_m - w`` at the centre; eq. 3-5: ``w = K p``).
``X_m(t) = \\int V dt`` is the motor displacement (positive = approach). Reynolds (eq. 2) in
finite-volume form ``A_i dh_i/dt = (L(h) p)_i`` becomes the index-1 DAE with constant mass matrix

.. math::  C \\dot p = A^{-1} L(h(p, t))\\, p + V(t) \\mathbf 1 .

Time integration: variable-order (1-5), variable-step NDF/BDF (Shampine & Reichelt 1997, the
ode15s family) with the constant, possibly singular mass matrix ``C`` and full Newton on the dense
Jacobian ``J = A^{-1}(L + (\\partial L/\\partial h \\, p) C)`` (LU reused across steps while Newton
converges). The local error is controlled on the gap,
``|err h_i| <= atol + rtol (h_i + h_s)`` in the max norm, since ``err h = C err p``, and on the
pressure, ``|err p_i| <= max(rtol, 1e-6) max(max |p|, peak |p| so far, 3 eta R V/(h0 + h_s)^2)``,
which keeps the force controlled where the gap barely feels the pressure (``C p << rtol h``).

Viscoelastic coatings (issue 16, ``coating.rheology`` not ``"elastic"``). For a
time-independent Poisson ratio the layer's response is ``w = K_1 int J(t - t') dsigma/dt' dt'``
(``K_1`` the unit-modulus operator, ``K = K_1/E*``), and the Kelvin-chain creep compliance
``J(t) = J_0 + sum_k J_k (1 - exp(-t/lambda_k))`` (:mod:`drainage_model.physics.viscoelastic`:
Kelvin-Voigt, standard linear solid and Prony relaxation series converted there) makes it

.. math::  w = K_{ref} [j_0 \\sigma + \\sum_k j_k q_k], \\qquad
           \\lambda_k \\dot q_k + q_k = \\sigma ,

with ``K_ref`` the elastic matrix of the coating's ``youngs_modulus`` E_ref = 1/J(inf) and
``j = J E_ref`` (``j_0 + sum j_k = 1``). The ``q_k`` (m n of them) are unknowns of the same
NDF system, after the Newton unknowns in the state (``D``, ``get_state``), in the error norm on
the pressure's scale, and map onto the gap. The NDF corrector ``y = y_pred + d``,
``M (d + psi) = c f(y)`` with ``psi = sum_j gamma_j D_j / alpha_k`` and ``c = h/alpha_k``
(``alpha_k = (1 - kappa_k) gamma_k``, bdf_tables), is for the q rows
``lambda_k (d_q + psi_q) = c (sigma - q_k)``: linear and diagonal, so it is solved exactly for
every iterate,

.. math::  q_k = \\beta_k \\sigma + (1 - \\beta_k)(q_{k,pred} - \\psi_{q_k}), \\qquad
           \\beta_k = \\frac{c}{\\lambda_k + c} = \\frac{h}{h + \\alpha_k \\lambda_k},

and Newton runs on the n (+2) unknowns alone: the gap moves by ``G_eff dsigma`` with
``G_eff = J_eff K_ref + k^-1 1 W^T``, ``J_eff = j_0 + sum_k j_k beta_k``, and the iteration
matrix is ``G_eff - c A^-1 (L + (dL/dh p) G_eff)``: the dense block and its LU keep their size.
Its Jacobian is kept as its tridiagonal parts (``ve_J`` in the state) and assembled for the
``c`` of each LU. A Kelvin-Voigt layer (``j_0 = 0``) is instantaneously rigid: its stress is
algebraic, so it starts (and, under prescribed motion, restarts after a drive discontinuity)
from the consistent stress of the current gap. An elastic coating runs the unchanged code
(the same steps, bit for bit).

Contract (cf. scipy ``OdeSolver``):

* ``advance_to(t)`` integrates from ``self.t`` to exactly ``t`` (``t >= self.t``). It returns
  early only at a terminal contact event (``numerics.on_contact = "stop"``): then ``self.t`` is
  the contact time and ``self.contact`` describes it.
* ``set_drive_velocity(v)`` / ``set_motor_stop(flag)`` may be called between calls; a change
  is a discontinuity, and the integrator restarts from the current state at order 1.
* ``get_state()`` returns every piece of internal state as numpy arrays; ``set_state()``
  restores it so that the continuation is bit-identical.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..physics.elastic_operator import elastic_matrix_for
from ..physics.lubrication import LubricationOperator, Mobility
from ..physics.radial_grid import RadialGrid
from ..physics.root_finding import brentq  # not scipy.optimize (issue 12)
from ..physics.surface_forces import disjoining_pressure_for
from ..physics.viscoelastic import creep_spectrum
from . import bdf_tables as bt
from .blas_threads import limit_blas_threads
from .free_sphere import ReboundTracker
from .lapack import dgetrf, dgetrs  # not scipy.linalg: its import costs ~0.25 s
from .numerics_plan import default_grid, plan_numerics, rtol_for  # noqa: F401  (default_grid re-exported)
from .result import ContactEvent

NEWTON_MAXITER = 4
# The LU of C - c J is kept while c stays within this ratio of the c it was built with (as
# SUNDIALS IDA does); the Newton correction is then rescaled by 2/(1 + c_LU/c).
LU_REUSE_MIN, LU_REUSE_MAX = 0.6, 1.0 / 0.6
MIN_FACTOR = 0.2
# The error test (and Newton) also bound the pressure, relative to max(max |p|, p_ref), so that
# the force is controlled where C p << rtol h (large gaps with a stiff spring; prescribed motion
# into a stiff coating). Its relative tolerance is never below 1e-6: the pressure solve cannot
# attain much better at the film contrasts of a closing film (measured: 1e-8 makes Newton stall
# on rounding at h(0) = 0.08 nm, (h_max/h_min)^3 ~ 1e18, rigid sphere on the spring, hs = 0),
# and 1e-6 of the force is far below what a surface-force experiment resolves.
RTOL_PRESSURE_MIN = 1e-6
MAX_FACTOR = 10.0
STATE_VERSION = 3
#: Film thickness (m) at which a film under an unregularised attractive van der Waals law
#: (no ``surface_forces.equilibrium_gap``) counts as closed: that law drives h to 0 in finite
#: time with a diverging speed, which no step control can follow to h = 0. 0.165 nm is the
#: "universal" contact separation D0 at which the continuum Hamaker law gives the measured
#: surface energies (Israelachvili, Intermolecular and Surface Forces, 3rd ed. 2011, §13.6).
VDW_CONTACT_GAP = 1.65e-10
#: Least film (m) below which a collapse of the steps under an attractive surface force is
#: taken as the film snapping shut (a contact event of kind "snap") rather than a failure.
SNAP_GAP = 1e-9


def _lu_factor(a: np.ndarray):
    """LAPACK getrf without scipy's wrapper checks (they cost ~20 % of a run at N ~ 200)."""
    lu, piv, info = dgetrf(a, overwrite_a=True)
    if info < 0:
        raise ValueError(f"dgetrf: illegal argument {-info}")
    return lu, piv  # info > 0 (exactly singular): Newton fails and the step is reduced


def _lu_solve(lu_piv, b: np.ndarray) -> np.ndarray:
    x, info = dgetrs(lu_piv[0], lu_piv[1], b)
    if info != 0:
        raise ValueError(f"dgetrs: illegal argument {-info}")
    return x


class _ViscoelasticChain:
    """The Kelvin chain of a viscoelastic coating on ``n`` unknown nodes: weights ``j0``,
    ``jk`` (compliances relative to the relaxed one, ``J E_ref``; sum 1) and retardation times
    ``lam`` (s) of :func:`~drainage_model.physics.viscoelastic.creep_spectrum`."""

    def __init__(self, j0: float, jk: np.ndarray, lam: np.ndarray, n: int):
        self.j0 = float(j0)
        self.jk = np.asarray(jk, dtype=float)
        self.lam = np.asarray(lam, dtype=float)
        self.m = self.lam.size
        self.n = n
        self.rate = self.jk / self.lam  # j_k / lambda_k

    @classmethod
    def of(cls, coating, n: int) -> _ViscoelasticChain | None:
        spec = creep_spectrum(coating)
        if spec is None:
            return None
        j0, jk = spec.weights
        return cls(j0, jk, np.array(spec.retardation_times), n)

    def beta(self, c: float) -> np.ndarray:
        """``beta_k = c/(lambda_k + c) = h/(h + alpha lambda_k)``: the NDF corrector's
        ``q_k = beta_k sigma + (1 - beta_k)(q_pred - psi_q)`` (module doc)."""
        return c / (self.lam + c)

    def compliance(self, c: float) -> float:
        """``J_eff(c) E_ref = j_0 + sum_k j_k beta_k``: the iteration matrix's compliance."""
        return self.j0 + float(self.jk @ self.beta(c))


class DrainageSolverError(RuntimeError):
    """The integration could not proceed (step too small, step budget exhausted, ...)."""


@dataclass(frozen=True)
class Outputs:
    """Scalar outputs at the solver's current time (SI)."""

    time: float
    central_gap: float
    hydrodynamic_force: float
    separation: float
    spring_deflection: float
    motor_position: float
    minimum_gap: float
    minimum_gap_radius: float
    central_deformation: float
    contact: bool
    surface_force: float = 0.0
    sphere_velocity: float = math.nan


class DrainageSolver:
    """Adaptive implicit integrator of the stratified EHD drainage model (see module doc)."""

    def __init__(self, scenario, *, grid: RadialGrid | None = None,
                 elastic_matrix: np.ndarray | None = None, rtol: float | None = None,
                 max_step: float | None = None):
        """``grid``/``rtol`` override the scenario's numerics; without a ``grid`` the plan of
        :func:`~drainage_model.solver.numerics_plan.plan_numerics` is used (``self.plan``):
        the grid that meets ``numerics.accuracy`` (a pilot pair of cheap runs), or the classic
        :func:`default_grid` of an explicit ``numerics.radial_nodes``."""
        limit_blas_threads()
        self.scenario = scenario
        g, ap, fl, nm = scenario.geometry, scenario.apparatus, scenario.fluid, scenario.numerics
        self.plan = None
        if grid is None:
            self.plan = plan_numerics(scenario, DrainageSolver)
            grid = self.plan.grid
            if rtol is None:
                rtol = self.plan.rtol
            if max_step is None:
                max_step = self.plan.max_step
        #: largest time step (s): the accuracy plan's floor on the step count, else none
        self.max_step = math.inf if max_step is None else float(max_step)
        self.grid = grid
        r = self.grid.r
        n = r.size - 1  # pressure unknowns (p_N = 0)
        self.n = n
        K = elastic_matrix if elastic_matrix is not None else elastic_matrix_for(scenario,
                                                                                 self.grid)
        if K.shape != (n + 1, n + 1):
            raise ValueError(f"elastic matrix has shape {K.shape}, expected {(n + 1, n + 1)}")
        self.K = K[:, :n]
        self.W = self.grid.force_weights[:n]
        k = ap.spring_constant
        # free sphere (apparatus.mass > 0): its displacement Y and approach velocity U join
        # the unknowns, y = (sigma, Y, U); otherwise y = sigma (module doc)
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
            self._mass_extra = np.array([1.0, self.mass])
        else:
            self.inv_k = 0.0 if math.isinf(k) else 1.0 / k
            self.n_y = n
            self.C_full = self.K + self.inv_k * np.outer(np.ones(n + 1), self.W)
            self.C = self.C_full[:n]
            self._mass_extra = None
        self.A = self.grid.volumes[:n]
        # surface forces: Pi(h) at the true gap h; the state holds the total normal stress
        # sigma = p + Pi(h) (module doc), None when the scenario has none
        self.surface = disjoining_pressure_for(scenario)
        self.base_gap = ap.initial_gap + r**2 / (2.0 * g.sphere_radius)
        if self.applied_force and not self.free and self.inv_k:
            # a constant force F_a on a sphere held by the spring: k S = F - F_a (eq. 6), so
            # the gap opens by -F_a/k (a preload pressing the sphere towards the flat)
            self.base_gap = self.base_gap - self.applied_force * self.inv_k
        self.h0 = ap.initial_gap
        self.hs = fl.shifted_plane
        self.lub = LubricationOperator(
            self.grid, Mobility(fl.viscosity, fl.shifted_plane, fl.slip_length, fl.slip_walls),
            g.sphere_radius)
        self.rtol = rtol if rtol is not None else rtol_for(scenario)
        self.atol = nm.atol
        self._rtol_p = max(self.rtol, RTOL_PRESSURE_MIN)
        self._p_per_velocity = 3.0 * fl.viscosity * g.sphere_radius / (self.h0 + self.hs)**2
        self.on_contact = nm.on_contact
        self.max_steps = nm.max_steps
        self.algebraic = (scenario.coating.model == "rigid" and not self.free
                          and self.inv_k == 0.0)
        # Contact: min h = 0. Without a shifted plane the continuous film never closes
        # (the drag diverges); a gap within atol of zero is then taken as contact.
        self.contact_gap = 0.0 if self.hs > 0 else self.atol
        self.contact_kind = "closed"
        sf = getattr(scenario, "surface_forces", None)
        z0 = getattr(sf, "equilibrium_gap", None) if self.surface is not None else None
        if z0 is not None and 3.0 ** (1.0 / 6.0) * z0 > self.contact_gap:
            # 9-3 law: adhesive contact once the film is inside the strongest attraction,
            # h <= 3^(1/6) z0 (where the 9-3 Pi is most negative)
            self.contact_gap = 3.0 ** (1.0 / 6.0) * z0
            self.contact_kind = "adhesive"
        elif self.surface is not None and z0 is None and sf.hamaker_constant > 0:
            # the bare -A/(6 pi h^3) attraction closes the film in finite time at infinite
            # speed: contact is declared at VDW_CONTACT_GAP (below a molecular diameter)
            self.contact_gap = max(self.contact_gap, VDW_CONTACT_GAP)
        self.newton_tol = max(10 * np.finfo(float).eps / self.rtol, min(0.03, self.rtol**0.5))
        # motor: X_m(t) = x_seg + V_eff (t - t_seg); a motor program (segments, a trajectory)
        # starts at its first segment's velocity and sets the speed scale by its fastest one,
        # so that a one-segment program is the shorthand step for step (protocol.drive_velocity
        # is then the unused default)
        pr = scenario.protocol
        speed = abs(float(pr.drive_velocity))
        if getattr(pr, "program_kind", "constant") != "constant":
            from ..scenario.motor_program import motor_program_for

            program = motor_program_for(pr)
            self._V = float(program.segment_velocity(0.0))
            speed = float(np.max(np.abs(program.velocities)))
        else:
            self._V = float(pr.drive_velocity)
        self._U0 = float(getattr(ap, "initial_velocity", 0.0) or 0.0)
        osc = getattr(scenario.protocol, "oscillation", None)
        # (amplitude a, angular frequency w, phase): X_m += a sin(w t + phase)
        self._osc = (None if osc is None else
                     (float(osc.amplitude), float(osc.angular_frequency), float(osc.phase)))
        self._stopped = False
        self._t_seg = 0.0
        self._x_seg = 0.0
        self.t = 0.0
        self.contact: ContactEvent | None = None
        self.terminated = False
        self.stats = dict(steps=0, rejected_steps=0, newton_iterations=0, nfev=0, njev=0,
                          lu_decompositions=0, error_estimate=0.0)
        # viscoelastic coating (issue 16): the Kelvin chain's q_k join the state after the
        # Newton unknowns (module doc); None for an elastic (or rigid) coating
        self._ve = _ViscoelasticChain.of(scenario.coating, n)
        #: width of the state (D, get_state): the Newton unknowns plus m n retarded stresses
        self.n_state = self.n_y + (0 if self._ve is None else self._ve.m * n)
        self._D = np.zeros((bt.MAX_ORDER + 3, self.n_state))
        self._order = 1
        self._n_equal = 0
        self._J: np.ndarray | None = None
        self._jac_current = False
        self._LU = None
        self._c_LU = 0.0
        V = speed
        if self.free:
            # the sphere's own speed scale: its initial velocity, or the settling speed of
            # the applied force through the Reynolds drag 6 pi eta R^2 U/(h0 + hs)
            drag = 6.0 * math.pi * fl.viscosity * g.sphere_radius**2 / (self.h0 + self.hs)
            V = max(abs(self._U0), abs(self.applied_force) / drag, V)
        self._u_ref = V
        tau = (self.h0 + self.hs) / V if V > 0 else 1.0
        self._h_abs = 1e-4 * tau * math.sqrt(self.rtol)
        self._last = None  # (t_old, t_new, h, order, D) of the last accepted step
        # floor of the pressure tolerance: max |p| over the accepted steps, and at least the
        # Reynolds pressure of the scenario's drive velocity (the FMU may start at V = 0)
        self._p_peak = self._p_per_velocity * V
        self._u_peak = abs(self._U0)
        self.energy = np.zeros(2)  # (dissipated, external work) since t = 0 (free sphere)
        self._dpi_now = None  # Pi'(h) of the current step attempt (surface forces)
        self.eval_energy: list[np.ndarray] = []  # self.energy at the last integrate's t_eval
        self.rebound = ReboundTracker(self.h0, self._U0) if self.free else None
        if self.algebraic:
            self._D[0] = self._algebraic_pressure(0.0)
        elif not self.free and self.inv_k and (
                self.applied_force
                or (self.surface is not None and scenario.coating.model == "rigid")):
            self._D[0, :n] = self._preloaded_stress()
        elif self.free:
            self._D[0, n + 1] = self._U0
            if scenario.coating.model == "rigid":
                # a rigid wall has no compliance: the film pressure is algebraic in U, so the
                # start must be consistent, L(h0) p = -A U0 (an elastic coating starts
                # stress-free, sigma = 0, and builds its pressure in time)
                self._D[0, :n] = self._algebraic_pressure(0.0, velocity=self._U0)
        if self._ve is not None and self._ve.j0 == 0.0:
            # Kelvin-Voigt: no instantaneous compliance, so the stress is algebraic (index 1)
            # and must start consistent with the drive (a rigid-like start)
            self._D[0, :n] = self._ve_consistent_stress(0.0, self._D[0])

    # ------------------------------------------------------------------ model pieces
    @property
    def drive_velocity(self) -> float:
        return self._V

    @property
    def motor_stopped(self) -> bool:
        return self._stopped

    @property
    def state_vector(self) -> np.ndarray:
        """The unknowns ``y`` at :attr:`t`: the total normal stress ``sigma = p + Pi(h)`` at
        the nodes (``p`` alone without surface forces), then ``Y, U`` for a free sphere; what
        :meth:`gap`, :meth:`outputs_at` and :meth:`profile_at` take."""
        return self._D[0].copy()

    @property
    def pressure(self) -> np.ndarray:
        """Hydrodynamic pressure ``p`` at the unknown nodes at :attr:`t` (Pa)."""
        y = self._D[0]
        return self.hydrodynamic_pressure(y, self.gap(self.t, y))

    def hydrodynamic_pressure(self, y: np.ndarray, h: np.ndarray) -> np.ndarray:
        """``p = sigma - Pi(h)`` at the unknown nodes (state ``y``, its gap ``h``)."""
        sigma = y[:self.n]
        if self.surface is None:
            return sigma.copy()
        return sigma - self.surface(h[:self.n])[0]

    def _v_eff(self) -> float:
        """The current segment's motor velocity (0 while stopped; no oscillation)."""
        return 0.0 if self._stopped else self._V

    def motor_velocity(self, t: float) -> float:
        """``dX_m/dt``: the segment's velocity plus the oscillation's ``a w cos(w t + phi)``."""
        if self._osc is None:
            return self._v_eff()
        a, w, phi = self._osc
        return self._v_eff() + a * w * math.cos(w * t + phi)

    def motor_oscillation(self, t: float) -> float:
        """The oscillation's part of the motor position, ``a sin(w t + phi)`` (0 without)."""
        if self._osc is None:
            return 0.0
        a, w, phi = self._osc
        return a * math.sin(w * t + phi)

    def motor_position(self, t: float) -> float:
        """Motor displacement ``X_m(t) = int_0^t V dt`` (positive = towards the coating),
        plus an oscillation ``a sin(w t + phi)`` (``protocol.oscillation``; smooth, so no
        restart: the steps resolve its period)."""
        x = self._x_seg + self._v_eff() * (t - self._t_seg)
        if self._osc is None:
            return x
        return x + self.motor_oscillation(t)

    def gap(self, t: float, p: np.ndarray, motor_position: float | None = None) -> np.ndarray:
        """``h(r_i)`` at all nodes, including ``r_max``, for the state ``p`` (see
        :attr:`state_vector`; motor position from the current segment unless given). A free
        sphere's position is in the state: the motor then only moves the spring's base."""
        if self._ve is not None:
            if self.free:
                return self.base_gap + self._gap_map(p)
            xm = self.motor_position(t) if motor_position is None else motor_position
            return self.base_gap - xm + self._gap_map(p)
        if self.free:
            return self.base_gap + self.C_full @ p
        xm = self.motor_position(t) if motor_position is None else motor_position
        return self.base_gap - xm + self.C_full @ p

    def _sphere_force(self, t: float, y: np.ndarray) -> float:
        """Net force on a free sphere towards the flat: spring + applied - film (N)."""
        n = self.n
        spring = self.k * (self.motor_position(t) - y[n]) if self.k else 0.0
        return spring + self.applied_force - float(self.W @ y[:n])

    def _rhs(self, t: float, p: np.ndarray, h: np.ndarray | None = None) -> np.ndarray:
        if h is None:
            h = self.gap(t, p)
        self.stats["nfev"] += 1
        if self.surface is None and not self.free:
            return self.lub.apply(h, p) / self.A + self.motor_velocity(t)
        n = self.n
        film = self.lub.apply(h, self.hydrodynamic_pressure(p, h)) / self.A
        if not self.free:
            return film + self.motor_velocity(t)
        # Reynolds rows: K sigma' - Y' = L p / A; then Y' = U and m U' = net force (eq. 6
        # with inertia; Davis, Serayssol & Hinch 1986)
        return np.concatenate((film, (p[n + 1], self._sphere_force(t, p))))

    def _film_jacobian_parts(self, t: float, p: np.ndarray):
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

    def _jacobian(self, t: float, p: np.ndarray) -> np.ndarray:
        n = self.n
        (lower, diag, upper), (qm, qd, qp) = self._film_jacobian_parts(t, p)
        Cf = self.C_full
        J = qd[:, None] * Cf[:n] + qp[:, None] * Cf[1:n + 1]
        J[1:] -= qm[1:, None] * Cf[:n - 1]
        idx = np.arange(n)
        J[idx, idx] += diag
        J[idx[:-1], idx[:-1] + 1] += upper
        J[idx[:-1] + 1, idx[:-1]] += lower
        J /= self.A[:, None]
        if self.free:
            extra = np.zeros((2, self.n_y))
            extra[0, n + 1] = 1.0          # dY/dt = U
            extra[1, :n] = -self.W         # m dU/dt = k (X_m - Y) + F_applied - W^T sigma
            extra[1, n] = -self.k
            J = np.vstack((J, extra))
        self.stats["njev"] += 1
        return J

    def _fresh_jacobian(self, t: float, p: np.ndarray) -> bool:
        """Jacobian at the trial point (LU invalidated); False (and no Jacobian kept) when the
        point left the model (h + hs <= 0 makes it NaN): the caller then shrinks the step."""
        J = self._jacobian(t, p) if self._ve is None else self._ve_jacobian_parts(t, p)
        self._LU = None
        if not np.all(np.isfinite(J)):
            self._J = None
            self._jac_current = False
            return False
        self._J = J
        self._jac_current = True
        return True

    def _algebraic_pressure(self, t: float, velocity: float | None = None,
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
        v = self.motor_velocity(t) if velocity is None else velocity
        p = solve_banded((1, 1), ab, -self.A * v)
        if self.surface is not None:
            p = p + self.surface(h[:self.n])[0]
        return p

    def _preloaded_stress(self) -> np.ndarray:
        """Start of a massless sphere on a spring under an applied force or surface forces:
        the spring is relaxed at t = 0, so the film carries the load at once
        (k S = F - F_a = 0): the rigid lubrication pressure of the approach speed U that
        balances ``F_a`` at the undeformed gap, ``sigma = U p_1 + Pi(h0)``, ``L(h0) p_1 = -A``
        (for a rigid wall the consistent start of the index-1 system, whose pressure must have
        the shape of a Reynolds pressure; an elastic coating deforms under it at once)."""
        n = self.n
        sigma = np.zeros(n)
        h = self.base_gap + self.applied_force * self.inv_k  # the undeformed gap
        p1 = self._algebraic_pressure(0.0, velocity=1.0, gap=h)
        pi = self.surface(h[:n])[0] if self.surface is not None else np.zeros(n)
        p1 = p1 - pi  # _algebraic_pressure adds Pi(h)
        u = (self.applied_force - float(self.W @ pi)) / float(self.W @ p1)
        sigma[:] = u * p1 + pi
        return sigma

    def _h_scale(self, h: np.ndarray) -> np.ndarray:
        return self.atol + self.rtol * np.maximum(h + self.hs, 0.0)

    def _p_scale(self, p_max: float) -> float:
        """Pressure tolerance ``max(rtol, RTOL_PRESSURE_MIN) max(p_max, p_peak, p_V)``
        (``p_max = max |p|``): relative to the pressure, floored by the largest pressure of the
        run so far (a pressure decaying through zero, e.g. a hold after retraction, needs an
        absolute floor) and by ``p_V = 3 eta R |V| / (h0 + h_s)^2``, the Reynolds central
        pressure at the start of an approach, for the current and the scenario's V (inf: no
        pressure term while there has been neither pressure nor drive)."""
        speed = abs(self._v_eff()) + (0.0 if self._osc is None else self._osc[0] * self._osc[1])
        p_ref = max(p_max, self._p_peak, self._p_per_velocity * speed)
        return self._rtol_p * p_ref if p_ref > 0 else math.inf

    def _u_scale(self) -> float:
        """Tolerance on a free sphere's velocity: rtol of the largest speed so far (at least
        the initial or settling speed)."""
        return self.rtol * max(self._u_peak, self._u_ref) + self.atol * 1e-3

    def _error_norm(self, e: np.ndarray, h_scale: np.ndarray, p_scale: float,
                    Ce: np.ndarray | None = None) -> float:
        """Max norm of a state-space error ``e``: mapped onto the gap (err h = C e; pass
        ``Ce`` if computed), and on the pressure itself, so the force stays controlled where
        C p << rtol h (large gaps with a stiff spring, prescribed motion into a stiff coating);
        a free sphere's velocity error too (its position error is in the gap's).
        Used by the error test, the order selection and Newton's convergence test."""
        if self._ve is not None:
            return self._ve_error_norm(e, h_scale, p_scale, Ce)
        if Ce is None:
            Ce = self.C_full @ e
        # ndarray methods, not np.max/np.abs wrappers: this runs ~10 times per step
        if self.surface is None and not self.free:
            return max(float((np.abs(Ce) / h_scale).max()), float(np.abs(e).max()) / p_scale)
        n = self.n
        # the pressure part is the film pressure's error, e_p = e_sigma - Pi'(h) e_h: the
        # stress sigma = p + Pi is dominated by Pi where the film barely flows, and a
        # tolerance on sigma would leave p (the drag) unresolved
        e_p = e[:n] if self.surface is None else e[:n] - self._dpi_now * Ce[:n]
        norm = max(float((np.abs(Ce) / h_scale).max()), float(np.abs(e_p).max()) / p_scale)
        if self.free:
            norm = max(norm, abs(float(e[n + 1])) / self._u_scale())
        return norm

    def _film_pressure_max(self, y: np.ndarray, h: np.ndarray) -> float:
        """``max |p|`` of the state ``y`` (gap ``h``); with surface forces it also sets
        ``Pi'(h)`` for the error norm of this step attempt."""
        if self.surface is None:
            return float(np.abs(y[:self.n]).max())
        pi, self._dpi_now = self.surface(h[:self.n])
        return float(np.abs(y[:self.n] - pi).max())

    # ------------------------------------------------------------------ discontinuities
    def _restart(self) -> None:
        self._order = 1
        self._D[1:] = 0.0
        self._n_equal = 0
        self._LU = None
        self._last = None

    def set_drive_velocity(self, v: float) -> None:
        """Set the motor's drive velocity (m/s, positive = approach) from now on."""
        v = float(v)
        if not math.isfinite(v):
            raise ValueError(f"drive_velocity = {v} m/s is invalid: must be finite")
        if v == self._V:
            return
        self._x_seg = self.motor_position(self.t)
        self._t_seg = self.t
        jump = abs(v - self._V) if not self._stopped else 0.0
        self._V = v
        if jump > 0:
            self._discontinuity(jump)

    def set_motor_stop(self, stopped: bool) -> None:
        """Halt (True) or release (False) the motor; halted = constant-force drainage."""
        if not isinstance(stopped, (bool, np.bool_)):
            raise TypeError(f"motor_stop = {stopped!r} is invalid: must be a bool")
        stopped = bool(stopped)
        if stopped == self._stopped:
            return
        self._x_seg = self.motor_position(self.t)
        self._t_seg = self.t
        self._stopped = stopped
        if self._V != 0.0:
            self._discontinuity(abs(self._V))

    def _discontinuity(self, jump: float) -> None:
        if self.algebraic:
            self._D[0] = self._algebraic_pressure(self.t)
            return
        self._restart()
        if self._ve is not None and self._ve.j0 == 0.0 and not self.free and not self.inv_k:
            self._D[0, :self.n] = self._ve_consistent_stress(self.t, self._D[0])
        hmin = float(np.min(self.gap(self.t, self._D[0]))) + self.hs
        self._h_abs = min(self._h_abs, 1e-4 * max(hmin, self.atol) / jump * math.sqrt(self.rtol)
                          * 1e2)

    # ------------------------------------------------------------------ stepping
    def _dense(self, t: float) -> np.ndarray:
        """Pressure at ``t`` inside the last accepted step (BDF interpolating polynomial)."""
        t_old, t_new, h, order, D = self._last
        if t == t_new:
            return D[0].copy()
        w = bt.dense_weights(t, t_new, h, order)
        return D[0] + w @ D[1:order + 1]

    def _newton(self, t_new, y_pred, h_pred, c, psi, scale, p_scale):
        """Simplified Newton on the BDF equation; returns ``(converged, iterations, y, d, h,
        C d)`` with ``h`` the gap at ``y`` and ``C d`` the gap change of the correction ``d``:
        the gap is linear in the pressure, so it is updated with the ``C dy`` each iteration
        needs anyway instead of being recomputed (one dense product per iteration saved)."""
        d = np.zeros(self.n_y)
        y = y_pred.copy()
        h = h_pred.copy()
        Cd = np.zeros(self.n + 1)
        Cpsi = self.C @ psi
        extra = self._mass_extra
        dy_norm_old = None
        converged = False
        k = 0
        for k in range(NEWTON_MAXITER):
            # A trial point may leave the model (h + hs <= 0: NaN mobility) or meet a singular
            # iteration matrix near a closed film: both are a failed iteration, never an error.
            with np.errstate(all="ignore"):
                f = self._rhs(t_new, y, h)
                if not np.isfinite(f).all():
                    break
                Md = Cd[:self.n] if extra is None else np.concatenate(
                    (Cd[:self.n], extra * d[self.n:]))  # M d: the gap rows are G d
                dy = _lu_solve(self._LU, c * f - Cpsi - Md)
                if c != self._c_LU:
                    dy *= 2.0 / (1.0 + self._c_LU / c)
                Cdy_full = self.C_full @ dy
            if not np.isfinite(Cdy_full).all():
                break
            dy_norm = self._error_norm(dy, scale, p_scale, Cdy_full)
            rate = self._newton_rate(dy_norm, dy_norm_old, k)
            if rate is False:
                break
            if self._newton_update(dy, Cdy_full, dy_norm, rate, y, d, Cd, h):
                converged = True
                break
            dy_norm_old = dy_norm
        return self._newton_result(converged, k, y, d, h, Cd)

    def _newton_rate(self, dy_norm: float, dy_norm_old: float | None, k: int):
        """The iteration's contraction rate (``None`` on the first iteration), or ``False``
        when it diverges or cannot reach ``newton_tol`` in the iterations left."""
        rate = None if dy_norm_old is None else dy_norm / dy_norm_old
        if rate is not None and (rate >= 1 or
                                 rate**(NEWTON_MAXITER - k) / (1 - rate) * dy_norm
                                 > self.newton_tol):
            return False
        return rate

    def _newton_update(self, dy, Cdy, dy_norm: float, rate, y, d, Cd, h) -> bool:
        """Apply a Newton correction in place (state ``y``, total correction ``d``, its gap
        ``Cd`` and the gap ``h``); True when the iteration has converged."""
        y += dy
        d += dy
        Cd += Cdy
        h += Cdy
        return bool(dy_norm == 0 or (rate is not None and rate / (1 - rate) * dy_norm
                                     < self.newton_tol))

    def _newton_result(self, converged: bool, k: int, y, d, h, Cd):
        """Count the iterations; a converged point with a closed film (h + hs <= 0) is not
        accepted."""
        self.stats["newton_iterations"] += k + 1
        if converged and h.min() + self.hs <= 0:
            converged = False
        return converged, k + 1, y, d, h, Cd

    def _step(self, t_bound: float) -> None:
        """One accepted step towards ``t_bound`` (never beyond it)."""
        t = self.t
        D = self._D
        order = self._order
        h_abs = self._h_abs
        min_step = 10 * abs(np.nextafter(t, np.inf) - t)
        clipped_from = None
        while True:
            if h_abs < min_step:
                raise DrainageSolverError(
                    f"step size {h_abs:.3g} s fell below the minimum at t = {t:.9g} s "
                    f"(min gap {self._min_gap_now() * 1e9:.4g} nm){self._film_diagnosis()}")
            t_new = t + h_abs
            if t_new > t_bound - 0.05 * h_abs:
                # land exactly on t_bound (stretch by <= 5 % to avoid a sliver step)
                if clipped_from is None:
                    clipped_from = h_abs
                new_h = t_bound - t
                bt.change_differences(D, order, new_h / h_abs)
                self._n_equal = 0
                h_abs = new_h
                t_new = t_bound
            h = t_new - t
            y_pred = D[:order + 1].sum(axis=0)
            h_pred = self.gap(t_new, y_pred)
            scale = self._h_scale(h_pred)
            psi = D[1:order + 1].T @ bt.GAMMA[1:order + 1] / bt.ALPHA[order]
            c = h / bt.ALPHA[order]
            converged = False
            while not converged:
                if self._J is None:
                    if not self._fresh_jacobian(t_new, y_pred):
                        break
                if self._LU is None or not (LU_REUSE_MIN < c / self._c_LU < LU_REUSE_MAX):
                    self._LU = _lu_factor(self.C - c * self._J if self._ve is None
                                          else self._ve_iteration_matrix(c))
                    self._c_LU = c
                    self.stats["lu_decompositions"] += 1
                newton = self._newton if self._ve is None else self._newton_ve
                converged, n_iter, y_new, d, h_new, Cd = newton(
                    t_new, y_pred, h_pred, c, psi, scale,
                    self._p_scale(self._film_pressure_max(y_pred, h_pred)))
                if not converged:
                    if self._jac_current or not self._fresh_jacobian(t_new, y_pred):
                        break
            if not converged:
                factor = 0.5
                h_abs *= factor
                bt.change_differences(D, order, factor)
                self._n_equal = 0
                self._LU = None
                self.stats["rejected_steps"] += 1
                continue
            safety = 0.9 * (2 * NEWTON_MAXITER + 1) / (2 * NEWTON_MAXITER + n_iter)
            scale = self._h_scale(h_new)
            p_max = self._film_pressure_max(y_new, h_new)
            p_scale = self._p_scale(p_max)
            err_const = bt.ERROR_CONST[order]
            err_norm = self._error_norm(err_const * d, scale, p_scale, err_const * Cd)
            if err_norm > 1:
                factor = max(MIN_FACTOR, safety * err_norm ** (-1 / (order + 1)))
                h_abs *= factor
                bt.change_differences(D, order, factor)
                self._n_equal = 0
                self.stats["rejected_steps"] += 1
                continue
            break
        # accepted
        self.stats["steps"] += 1
        self._p_peak = max(self._p_peak, p_max)
        if self.free:
            self._u_peak = max(self._u_peak, abs(float(y_new[self.n + 1])))
        self.stats["error_estimate"] = max(self.stats["error_estimate"], err_norm)
        self._jac_current = False
        self._n_equal += 1
        t_old = t
        self.t = t_new
        D[order + 2] = d - D[order + 1]
        D[order + 1] = d
        for i in reversed(range(order + 1)):
            D[i] += D[i + 1]
        self._last = (t_old, t_new, h, order, D[:order + 1].copy())
        self._h_abs = h_abs
        if self._n_equal >= order + 1:
            err_m = (self._error_norm(bt.ERROR_CONST[order - 1] * D[order], scale, p_scale)
                     if order > 1 else np.inf)
            err_p = (self._error_norm(bt.ERROR_CONST[order + 1] * D[order + 2], scale, p_scale)
                     if order < bt.MAX_ORDER else np.inf)
            norms = np.array([err_m, err_norm, err_p])
            with np.errstate(divide="ignore"):
                factors = norms ** (-1.0 / np.arange(order, order + 3))
            order += int(np.argmax(factors)) - 1
            factor = min(MAX_FACTOR, safety * float(np.max(factors)),
                         self.max_step / self._h_abs)
            self._order = order
            self._h_abs *= factor
            bt.change_differences(D, order, factor)
            self._n_equal = 0
        elif clipped_from is not None and clipped_from > h_abs:
            # the step was shortened only to land on t_bound: resume the natural size
            factor = min(clipped_from / h_abs, MAX_FACTOR, self.max_step / h_abs)
            self._h_abs *= factor
            bt.change_differences(D, order, factor)
            self._n_equal = 0

    def _min_gap_now(self) -> float:
        return float(np.min(self.gap(self.t, self._D[0])))

    def _film_diagnosis(self) -> str:
        """Why the steps collapsed, when the cause is the film ``h + h_s`` closing to the
        floating-point resolution of the gap (h is a sum of terms of size ~h0, so h + h_s
        keeps only ``log10((h + h_s)/(eps h0))`` digits); else ``""``."""
        p = self._D[0]
        xm = self.motor_position(self.t)
        film = self.gap(self.t, p) + self.hs
        i = int(np.argmin(film))
        dev = self.C_full[i] @ p if self._ve is None else self._gap_map(p)[i]
        scale = abs(self.base_gap[i]) + abs(xm) + abs(float(dev)) + self.hs
        resolution = np.finfo(float).eps * scale
        if film[i] > 1e6 * resolution:
            return ""
        return (f": the film h + h_s = {film[i]:.3g} m at r = {self.grid.r[i] * 1e6:.4g} um is "
                f"{film[i] / resolution:.3g} times the rounding unit of the gap there "
                f"({resolution:.2g} m), so the drainage cannot be resolved further "
                "(after contact with on_contact='continue' the film closes without limit: "
                "stop at contact, or end the run earlier)")

    def _locate_contact(self, t_old: float, t_new: float, p_new: np.ndarray, interp):
        """If min h fell to ``contact_gap`` within the step, find the first such time on the
        step's interpolant ``interp(t) -> p``, record :attr:`contact` and return
        ``(t_c, p_c)``; else ``None``."""
        h_c = self.contact_gap
        if np.min(self.gap(t_new, p_new)) > h_c:
            return None

        def g(t: float) -> float:
            return float(np.min(self.gap(t, interp(t)))) - h_c

        t_c = t_new if g(t_old) <= 0 else brentq(g, t_old, t_new, xtol=1e-14 * max(1, t_new))
        p_c = interp(t_c)
        i = int(np.argmin(self.gap(t_c, p_c)))
        self.contact = ContactEvent(time=t_c, radius=float(self.grid.r[i]),
                                    kind=self.contact_kind)
        return t_c, p_c

    def _check_contact(self) -> bool:
        """After a step: detect the first zero of min(h); return True if the run must stop."""
        if self.contact is not None or self._last is None:
            return False
        t_old, t_new = self._last[0], self._last[1]
        found = self._locate_contact(t_old, t_new, self._D[0], self._dense)
        if found is None:
            return False
        t_c, p_c = found
        if self.on_contact == "stop":
            last = self._last
            self.t = t_c
            self._D[0] = p_c
            self._restart()
            self._last = last  # outputs up to t_c still come from the last step's polynomial
            self.terminated = True
            return True
        return False

    def integrate(self, t_end: float, t_eval=None, callback=None):
        """Advance to ``t_end`` (exactly); return the pressures at the sorted ``t_eval`` times
        in ``(self.t, t_end]`` reached before a terminal event, as ``(times, P)``."""
        t_end = float(t_end)
        if not math.isfinite(t_end):
            raise ValueError(f"t = {t_end} s is invalid: must be a finite time >= {self.t} s")
        if not t_end >= self.t:
            raise ValueError(f"cannot integrate backwards: t = {t_end} < current {self.t}")
        te = np.asarray([] if t_eval is None else t_eval, dtype=float)
        if te.size and (not np.all(np.isfinite(te)) or np.any(np.diff(te) < 0)):
            raise ValueError("t_eval must be finite and sorted in increasing order")
        out_t, out_p = [], []
        j = 0
        while j < te.size and te[j] <= self.t:
            if te[j] == self.t:
                out_t.append(te[j])
                out_p.append(self._D[0].copy())
            j += 1
        if self.terminated:
            return np.array(out_t), np.array(out_p).reshape(len(out_t), self.n_state)
        if self.algebraic:
            return self._integrate_algebraic(t_end, te, j, out_t, out_p)
        self.eval_energy = []
        while self.t < t_end:
            if self.stats["steps"] >= self.max_steps:
                raise DrainageSolverError(
                    f"numerics.max_steps = {self.max_steps} reached at t = {self.t:.6g} s")
            try:
                self._step(t_end)
            except DrainageSolverError:
                if self._snapped():
                    out_t, out_p = self._record_snap(te, j, out_t, out_p)
                elif self._collapsed():
                    self._record_collapse()
                else:
                    raise
                break
            stop = self._check_contact()
            t_hi = self.t
            energy_old = self.energy.copy()
            if self.free:
                self._track_free_sphere(self._last[0], t_hi)
            while j < te.size and te[j] <= t_hi:
                out_t.append(te[j])
                out_p.append(self._dense(te[j]) if te[j] != t_hi else self._D[0].copy())
                if self.free:
                    self.eval_energy.append(
                        energy_old + self._energy_between(self._last[0], te[j])
                        if te[j] != t_hi else self.energy.copy())
                j += 1
            if callback is not None:
                callback(self.t, t_end)
            if stop:
                break
        return np.array(out_t), np.array(out_p).reshape(len(out_t), self.n_state)

    def _snapped(self) -> bool:
        """True when the steps collapsed because an attractive surface force is pulling the
        film shut: the least film is below :data:`SNAP_GAP` where Pi < 0. A film under a
        bare vdW law (or any attraction that outgrows the coating's stiffness) jumps to
        contact in finite time at a diverging speed, which no step control can follow."""
        if self.surface is None or self.contact is not None:
            return False
        h = self.gap(self.t, self._D[0])
        i = int(np.argmin(h))
        return bool(h[i] < SNAP_GAP and self.surface(h[i:i + 1])[0][0] < 0.0)

    def _collapsed(self) -> bool:
        """True when the steps collapsed on a film closing below :data:`VDW_CONTACT_GAP` (a
        molecular diameter) with the run to stop at contact: without a shifted plane the
        pressure needed to squeeze a stiff coating's film (or a Navier-slip film, whose drag
        stays finite) diverges as h -> 0, and the film reaches h ~ 0.01 nm at a diverging
        speed before the contact criterion h <= atol. The continuum film has closed."""
        if self.contact is not None or self.on_contact != "stop":
            return False
        return bool(np.min(self.gap(self.t, self._D[0])) < VDW_CONTACT_GAP)

    def _record_collapse(self) -> None:
        """A contact of kind ``"closed"`` at the last accepted step (its step size had fallen
        to ~1e-13 s, so the time is that exact), where the film is thinnest."""
        i = int(np.argmin(self.gap(self.t, self._D[0])))
        self.contact = ContactEvent(time=self.t, radius=float(self.grid.r[i]), kind="closed")
        self.terminated = True

    def _record_snap(self, te, j, out_t, out_p):
        """The film snapped shut at the current time (the last accepted step; its step size
        had fallen to ~1e-13 s, so the time is that exact): a contact of kind ``"snap"``.
        With ``on_contact = "continue"`` the run cannot go on: that is an error saying so."""
        h = self.gap(self.t, self._D[0])
        i = int(np.argmin(h))
        if self.on_contact != "stop":
            raise DrainageSolverError(
                f"the film snapped shut at t = {self.t:.9g} s, r = {self.grid.r[i] * 1e6:.4g} um "
                f"(least film {h[i] * 1e9:.3g} nm under an attractive surface force): a jump to "
                "contact cannot be continued (numerics.on_contact = 'continue'); regularise "
                "the attraction with surface_forces.equilibrium_gap, or stop at contact")
        self.contact = ContactEvent(time=self.t, radius=float(self.grid.r[i]), kind="snap")
        self.terminated = True  # the protocol loop adds the state at the contact time
        return out_t, out_p

    def _prescribed_contact(self, t_end: float) -> float:
        """First time in ``[t, t_end]`` at which a prescribed, oscillating gap
        ``h0 - X_m(t)`` reaches ``contact_gap`` (sampled at 1/64 of the period, then Brent)."""
        if self.contact is not None:
            return math.inf
        period = 2.0 * math.pi / self._osc[1]

        def g(t: float) -> float:
            return self.h0 - self.motor_position(t) - self.contact_gap

        n = max(2, int(math.ceil((t_end - self.t) / (period / 64.0))) + 1)
        ts = np.linspace(self.t, t_end, n)
        for a, b in zip(ts[:-1], ts[1:], strict=True):
            if g(a) <= 0.0:
                return float(a)
            if g(b) <= 0.0:
                return brentq(g, float(a), float(b), xtol=1e-14 * max(1.0, float(b)))
        return math.inf

    def _integrate_algebraic(self, t_end, te, j, out_t, out_p):
        """Rigid wall, k = inf: D = h0 - X_m(t) is prescribed and p follows algebraically.

        Contact is when D reaches ``contact_gap`` (0, or atol without a shifted plane), at
        ``t_c = t_seg + (h0 - x_seg - contact_gap)/V``; with ``on_contact = "stop"`` no output
        lies beyond it and the solver stops there."""
        v = self._v_eff()
        t_c = math.inf
        if self._osc is not None:
            t_c = self._prescribed_contact(t_end)
        elif self.contact is None and v > 0:
            t_c = self._t_seg + (self.h0 - self._x_seg - self.contact_gap) / v
            t_c = max(t_c, self.t)
        stop = self.on_contact == "stop" and t_c <= t_end
        t_last = t_c if stop else t_end
        while j < te.size and te[j] <= t_last:
            out_t.append(te[j])
            out_p.append(self._algebraic_pressure(te[j]))
            j += 1
        if t_c <= t_end:
            self.contact = ContactEvent(time=t_c, radius=0.0, kind=self.contact_kind)
        self._D[0] = self._algebraic_pressure(t_last)
        self.t = t_last
        self.terminated = stop
        return np.array(out_t), np.array(out_p).reshape(len(out_t), self.n_state)

    # ------------------------------------------------------------------ viscoelastic layer
    def _q(self, y: np.ndarray) -> np.ndarray:
        """The retarded stresses ``q_k`` of the state ``y`` as an ``(m, n)`` view."""
        return y[self.n_y:].reshape(self._ve.m, self.n)

    def _ve_compliance_stress(self, y: np.ndarray) -> np.ndarray:
        """``j_0 sigma + sum_k j_k q_k`` (Pa): the stress whose elastic response (of the
        relaxed modulus) is the deformation, ``w = K_ref (j_0 sigma + sum_k j_k q_k)``. A
        vector of the Newton unknowns alone (no q) counts as q = 0."""
        ve = self._ve
        out = ve.j0 * y[:self.n]
        if y.shape[0] > self.n_y:
            out = out + ve.jk @ self._q(y)
        return out

    def _deformation(self, y: np.ndarray) -> np.ndarray:
        """``w`` (m) at all nodes for the state ``y`` (viscoelastic coating)."""
        return self.K @ self._ve_compliance_stress(y)

    def _gap_map(self, y: np.ndarray) -> np.ndarray:
        """The linear part of the gap, ``h - base + X_m``, of the state ``y``: deformation,
        spring (``W^T sigma / k``) and a free sphere's ``-Y`` (viscoelastic coating)."""
        g = self._deformation(y)
        if self.free:
            return g - y[self.n]
        if self.inv_k:
            g = g + self.inv_k * float(self.W @ y[:self.n])
        return g

    def _ve_error_norm(self, e: np.ndarray, h_scale: np.ndarray, p_scale: float,
                       Ce: np.ndarray | None = None) -> float:
        """:meth:`_error_norm` with the retarded stresses: the gap (all of the state maps onto
        it), the film pressure, every ``q_k`` on the pressure's scale, a free sphere's
        velocity."""
        if Ce is None:
            Ce = self._gap_map(e)
        n = self.n
        e_p = e[:n] if self.surface is None else e[:n] - self._dpi_now * Ce[:n]
        norm = max(float((np.abs(Ce) / h_scale).max()), float(np.abs(e_p).max()) / p_scale,
                   float(np.abs(e[self.n_y:]).max()) / p_scale)
        if self.free:
            norm = max(norm, abs(float(e[n + 1])) / self._u_scale())
        return norm

    def _ve_jacobian_parts(self, t: float, p: np.ndarray) -> np.ndarray:
        """The tridiagonal parts of the Jacobian, ``(lower, diag, upper, qm, qd, qp)`` as a
        ``(6, n)`` array (lower/upper padded with a 0): ``J = A^-1 (L + (dL/dh p) G_eff)``
        is assembled from them for the gap map ``G_eff`` of the step's ``c``
        (:meth:`_ve_iteration_matrix`), since the eliminated ``q_k`` make it depend on c."""
        n = self.n
        (lower, diag, upper), (qm, qd, qp) = self._film_jacobian_parts(t, p)
        parts = np.zeros((6, n))
        parts[0, :-1] = lower
        parts[1] = diag
        parts[2, :-1] = upper
        parts[3], parts[4], parts[5] = qm, qd, qp
        self.stats["njev"] += 1
        return parts

    def _ve_gap_matrix(self, c: float) -> np.ndarray:
        """``G_eff = dh/dy`` at all nodes with the q_k eliminated: ``J_eff K_ref`` (``J_eff =
        j_0 + sum j_k beta_k``) plus the spring's ``1 W^T/k``, or a free sphere's ``-1``
        column; shape ``(n + 1, n_y)``."""
        n = self.n
        s = self._ve.compliance(c)
        if self.free:
            G = np.zeros((n + 1, n + 2))
            G[:, :n] = s * self.K
            G[:, n] = -1.0
            return G
        return s * self.K + self.inv_k * np.outer(np.ones(n + 1), self.W)

    def _ve_iteration_matrix(self, c: float) -> np.ndarray:
        """``M_eff - c J_eff`` (n_y x n_y): the Newton matrix of the NDF corrector with the
        linear, diagonal q equations eliminated exactly (module doc)."""
        n = self.n
        Cf = self._ve_gap_matrix(c)
        lower, diag, upper, qm, qd, qp = self._J
        J = qd[:, None] * Cf[:n] + qp[:, None] * Cf[1:n + 1]
        J[1:] -= qm[1:, None] * Cf[:n - 1]
        idx = np.arange(n)
        J[idx, idx] += diag
        J[idx[:-1], idx[:-1] + 1] += upper[:-1]
        J[idx[:-1] + 1, idx[:-1]] += lower[:-1]
        J /= self.A[:, None]
        if self.free:
            extra = np.zeros((2, self.n_y))
            extra[0, n + 1] = 1.0
            extra[1, :n] = -self.W
            extra[1, n] = -self.k
            J = np.vstack((J, extra))
            M = np.zeros((n + 2, n + 2))
            M[:n] = Cf[:n]
            M[n, n] = 1.0
            M[n + 1, n + 1] = self.mass
        else:
            M = Cf[:n]
        return M - c * J

    def _ve_rhs(self, t: float, y: np.ndarray, h: np.ndarray) -> np.ndarray:
        """Right-hand side of the Newton unknowns' rows for the full state ``y`` (a hook:
        tests drive the layer with a prescribed load through it)."""
        return self._rhs(t, y[:self.n_y], h)

    def _newton_ve(self, t_new, y_pred, h_pred, c, psi, scale, p_scale):
        """:meth:`_newton` for a viscoelastic coating. The q equations
        ``lambda_k (d_q + psi_q) = c (sigma - q)`` are linear and diagonal: they are solved
        exactly for every iterate, ``d_q = beta_k (sigma_pred + d_sigma - q_pred) -
        (1 - beta_k) psi_q``, so Newton runs on the n_y unknowns alone with the gap rows
        ``G (d + psi) = c f`` (``G`` the full linear gap map) and the iteration matrix of
        :meth:`_ve_iteration_matrix`; the gap moves by ``G_eff dy`` per correction."""
        ve = self._ve
        n, ny, m = self.n, self.n_y, ve.m
        beta = ve.beta(c)
        s = ve.j0 + float(ve.jk @ beta)
        d = np.zeros(self.n_state)
        d[ny:] = (beta[:, None] * (y_pred[:n] - self._q(y_pred))
                  - (1.0 - beta)[:, None] * self._q(psi)).ravel()
        y = y_pred + d
        Cd = self._gap_map(d)  # the gap change of the q part of the first iterate
        h = h_pred + Cd
        Gpsi = self._gap_map(psi)[:n]
        if self.free:
            Gpsi = np.concatenate((Gpsi, (psi[n], self.mass * psi[n + 1])))
        extra = self._mass_extra
        beta_rep = np.repeat(beta, n)
        dy_norm_old = None
        converged = False
        k = 0
        for k in range(NEWTON_MAXITER):
            with np.errstate(all="ignore"):
                f = self._ve_rhs(t_new, y, h)
                if not np.isfinite(f).all():
                    break
                Md = Cd[:n] if extra is None else np.concatenate((Cd[:n], extra * d[n:ny]))
                dy = _lu_solve(self._LU, c * f - Gpsi - Md)
                if c != self._c_LU:
                    dy *= 2.0 / (1.0 + self._c_LU / c)
                Cdy_full = s * (self.K @ dy[:n])
                if self.free:
                    Cdy_full -= dy[n]
                elif self.inv_k:
                    Cdy_full += self.inv_k * float(self.W @ dy[:n])
                dq = beta_rep * np.tile(dy[:n], m)
            if not (np.isfinite(Cdy_full).all() and np.isfinite(dy).all()):
                break
            dy_full = np.concatenate((dy, dq))
            dy_norm = self._ve_error_norm(dy_full, scale, p_scale, Cdy_full)
            rate = self._newton_rate(dy_norm, dy_norm_old, k)
            if rate is False:
                break
            if self._newton_update(dy_full, Cdy_full, dy_norm, rate, y, d, Cd, h):
                converged = True
                break
            dy_norm_old = dy_norm
        return self._newton_result(converged, k, y, d, h, Cd)

    def _ve_consistent_stress(self, t: float, y: np.ndarray) -> np.ndarray:
        """The stress of an instantaneously rigid layer (Kelvin-Voigt, ``j_0 = 0``) that is
        consistent with the drive at ``t``: the gap rows ``A^-1 L(h)(sigma - Pi) =
        -v + sum_k (j_k/lambda_k) K (sigma - q_k) (+ W^T sigma'/k)`` solved for sigma at the
        current gap (v: the motor's velocity, or a free sphere's U); on a spring the force
        ``W^T sigma`` keeps its value and the spring's rate is the extra unknown."""
        ve = self._ve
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
        rhs = -(Kn @ (ve.rate @ self._q(y))) if y.shape[0] > self.n_y else np.zeros(n)
        if self.surface is not None:
            rhs = rhs + L @ self.surface(h[:n])[0]
        v = float(y[n + 1]) if self.free else self.motor_velocity(t)
        rhs = rhs - v
        if self.free or not self.inv_k:
            return np.linalg.solve(M, rhs)
        big = np.zeros((n + 1, n + 1))
        big[:n, :n] = M
        big[:n, n] = -1.0
        big[n, :n] = self.W
        sol = np.linalg.solve(big, np.concatenate((rhs, [float(self.W @ y[:n])])))
        return sol[:n]

    def layer_energy(self, y: np.ndarray) -> float:
        """Energy stored in a viscoelastic layer (J): ``1/2 j_0 <sigma, K sigma> +
        1/2 sum_k j_k <q_k, K q_k>`` (``<f, g> = sum W f g``, the discrete int f g dA; the
        Kelvin chain's springs); the elastic ``1/2 <sigma, K sigma>`` when elastic."""
        n = self.n
        sigma = y[:n]
        if self._ve is None:
            return 0.5 * float((self.W * sigma) @ (self.K[:n] @ sigma))
        ve = self._ve
        e = 0.5 * ve.j0 * float((self.W * sigma) @ (self.K[:n] @ sigma))
        for k, q in enumerate(self._q(y)):
            e += 0.5 * ve.jk[k] * float((self.W * q) @ (self.K[:n] @ q))
        return e

    def layer_dissipation(self, y: np.ndarray) -> float:
        """Dissipation rate in a viscoelastic layer (W): ``sum_k j_k lambda_k <q_k', K q_k'>
        = sum_k (j_k/lambda_k) <sigma - q_k, K (sigma - q_k)> >= 0`` (the Kelvin chain's
        dashpots); 0 when elastic."""
        if self._ve is None:
            return 0.0
        n = self.n
        out = 0.0
        for k, q in enumerate(self._q(y)):
            r = y[:n] - q
            out += self._ve.rate[k] * float((self.W * r) @ (self.K[:n] @ r))
        return out

    def layer_power(self, y: np.ndarray, *, symmetric: bool = True) -> float:
        """Power the stress puts into a viscoelastic layer through its retarded part (W),
        ``<sigma, K sum_k j_k q_k'>`` with ``q_k' = (sigma - q_k)/lambda_k`` (the
        instantaneous part ``j_0 <sigma, K sigma'>`` is the exact derivative of
        ``1/2 j_0 <sigma, K sigma>``); 0 when elastic. ``symmetric`` (default): with the
        W-symmetric part of the discrete operator, ``(<sigma, K g> + <g, K sigma>)/2``, the
        one for which ``power = d/dt layer_energy + layer_dissipation`` holds exactly for
        the semi-discrete system (``W K`` itself is not symmetric: the two differ by the
        space discretisation error of K)."""
        if self._ve is None:
            return 0.0
        n = self.n
        sigma = y[:n]
        qdot = (self._ve.jk / self._ve.lam) @ (sigma[None, :] - self._q(y))
        Kn = self.K[:n]
        forward = float((self.W * sigma) @ (Kn @ qdot))
        if not symmetric:
            return forward
        return 0.5 * (forward + float((self.W * qdot) @ (Kn @ sigma)))

    # ------------------------------------------------------------------ free sphere
    def power(self, t: float, y: np.ndarray) -> np.ndarray:
        """``(viscous dissipation rate, external power)`` at state ``y`` (W): the film's
        ``-2 pi p^T L(h) p = 2 pi sum_f G_f m_f (p_{i+1} - p_i)^2 >= 0`` (the discrete
        ``int m |grad p|^2 dA``), and the work rate of the applied force and of the motor
        through the spring, ``F_applied U + k (X_m - Y) V_motor``."""
        h = self.gap(t, y)
        p = self.hydrodynamic_pressure(y, h)
        diss = -2.0 * np.pi * float(p @ self.lub.apply(h, p))
        if self._ve is not None:
            diss += self.layer_dissipation(y)
        ext = 0.0
        if self.free:
            n = self.n
            ext = self.applied_force * float(y[n + 1])
            if self.k:
                ext += self.k * (self.motor_position(t) - float(y[n])) * self.motor_velocity(t)
        return np.array([diss, ext])

    def stored_energy(self, t: float, y: np.ndarray) -> dict[str, float]:
        """Energies stored at state ``y`` (J): ``kinetic`` 1/2 m U^2, ``elastic``
        1/2 <sigma, K sigma> (the coating), ``spring`` 1/2 k (X_m - Y)^2 and ``surface``
        ``int W(h) dA`` (the interaction energy of the film, W(inf) = 0)."""
        n = self.n
        h = self.gap(t, y)
        sigma = y[:n]
        out = {"kinetic": 0.0, "spring": 0.0,
               "elastic": (0.5 * float((self.W * sigma) @ (self.K[:n] @ sigma))
                           if self._ve is None else self.layer_energy(y)),
               "surface": (float(self.W @ self.surface.energy(h[:n]))
                           if self.surface is not None else 0.0)}
        if self.free:
            out["kinetic"] = 0.5 * self.mass * float(y[n + 1]) ** 2
            if self.k:
                out["spring"] = 0.5 * self.k * (self.motor_position(t) - float(y[n])) ** 2
        elif self.inv_k:
            out["spring"] = 0.5 * float(self.W @ sigma) ** 2 * self.inv_k
        return out

    def _energy_between(self, t_a: float, t_b: float) -> np.ndarray:
        """Simpson's rule for the integrals of :meth:`power` over ``[t_a, t_b]`` inside the
        last step (the step's own polynomial; error O(h^5) per step, below the step's
        local error)."""
        if t_b <= t_a:
            return np.zeros(2)
        tm = 0.5 * (t_a + t_b)
        rates = [self.power(t, self._dense(t)) for t in (t_a, tm, t_b)]
        return (t_b - t_a) / 6.0 * (rates[0] + 4.0 * rates[1] + rates[2])

    def _track_free_sphere(self, t_old: float, t_new: float) -> None:
        """After a step: accumulate the energy integrals and record the rebound events on
        the step's polynomial (:class:`ReboundTracker`)."""
        self.energy = self.energy + self._energy_between(t_old, t_new)
        n = self.n
        min_film = float(np.min(self.gap(t_new, self._D[0])))
        self.rebound.update(t_old, t_new, lambda t: self._dense(t)[n:n + 2], min_film)

    def advance_to(self, t: float) -> None:
        """Integrate to exactly ``t`` (or to a terminal contact event before it)."""
        self.integrate(t)

    # ------------------------------------------------------------------ outputs
    def outputs_at(self, t: float, p: np.ndarray, motor_position: float | None = None,
                   h: np.ndarray | None = None) -> Outputs:
        """Scalar outputs for the pressure ``p`` at time ``t`` (``h``: its gap, if the caller
        has it already)."""
        xm = self.motor_position(t) if motor_position is None else motor_position
        if h is None:
            h = self.gap(t, p, xm)
        n = self.n
        F = float(self.W @ p[:n])  # total: film + surface forces (what the spring balances)
        F_s = 0.0 if self.surface is None else float(self.W @ self.surface(h[:n])[0])
        i = int(np.argmin(h))
        w0 = float(self.K[0] @ p[:n]) if self._ve is None else float(
            self.K[0] @ self._ve_compliance_stress(p))
        if self.free:
            Y, U = float(p[n]), float(p[n + 1])
            separation, deflection = self.h0 - Y, (xm - Y if self.k else 0.0)
        else:
            U = math.nan
            deflection = (F - self.applied_force) * self.inv_k
            separation = self.h0 - xm + deflection
        return Outputs(time=t, central_gap=float(h[0]), hydrodynamic_force=F - F_s,
                       separation=separation, spring_deflection=deflection, motor_position=xm,
                       minimum_gap=float(h[i]), minimum_gap_radius=float(self.grid.r[i]),
                       central_deformation=w0,
                       contact=self.contact is not None and self.contact.time <= t,
                       surface_force=F_s, sphere_velocity=U)

    def outputs(self) -> Outputs:
        return self.outputs_at(self.t, self._D[0])

    def profile_at(self, t: float, p: np.ndarray, motor_position: float | None = None):
        """``(r, h, p, w)`` at all nodes for the state ``p`` (hydrodynamic pressure,
        ``p(r_max) = 0``; w is the deformation under the total stress)."""
        h = self.gap(t, p, motor_position)
        pf = np.append(self.hydrodynamic_pressure(p, h), 0.0)
        w = self.K @ p[:self.n] if self._ve is None else self._deformation(p)
        return self.grid.r.copy(), h, pf, w

    def outer_flux(self, t: float, p: np.ndarray) -> float:
        """Volume flow rate into the domain through r_max (m^3/s, all 2 pi)."""
        h = self.gap(t, p)
        return 2.0 * np.pi * self.lub.outer_flux(h, self.hydrodynamic_pressure(p, h))

    def film_volume(self, t: float, p: np.ndarray) -> float:
        """``int 2 pi r h dr`` over the control volumes of the unknowns (discrete, exact)."""
        return 2.0 * np.pi * float(self.A @ self.gap(t, p)[:self.n])

    # ------------------------------------------------------------------ state
    def get_state(self) -> dict[str, np.ndarray]:
        """All internal state as numpy arrays (for FMU rollback and serialisation)."""
        st = {
            "version": np.array(STATE_VERSION),
            "n": np.array(self.n),
            "t": np.array(self.t),
            "D": self._D.copy(),
            "order": np.array(self._order),
            "n_equal": np.array(self._n_equal),
            "h_abs": np.array(self._h_abs),
            "p_peak": np.array(self._p_peak),
            "V": np.array(self._V),
            "stopped": np.array(self._stopped),
            "t_seg": np.array(self._t_seg),
            "x_seg": np.array(self._x_seg),
            "terminated": np.array(self.terminated),
            "jac_current": np.array(self._jac_current),
            "has_contact": np.array(self.contact is not None),
            "contact": np.array([self.contact.time, self.contact.radius]
                                if self.contact else [np.nan, np.nan]),
            "stats": np.array([float(self.stats[k]) for k in _STAT_KEYS]),
            "has_J": np.array(self._J is not None),
            "J": (self._J.copy() if self._J is not None and self._ve is None
                  else np.zeros((0, 0))),
            "has_LU": np.array(self._LU is not None),
            "c_LU": np.array(self._c_LU),
            "LU": self._LU[0].copy() if self._LU is not None else np.zeros((0, 0)),
            "piv": self._LU[1].copy() if self._LU is not None else np.zeros(0, dtype=np.int32),
            "has_last": np.array(self._last is not None),
            "last_t": np.array(self._last[:3] if self._last else [np.nan] * 3, dtype=float),
            "last_order": np.array(self._last[3] if self._last else 0),
            "last_D": self._last[4].copy() if self._last else np.zeros((0, self.n_state)),
            "u_peak": np.array(self._u_peak),
            "energy": self.energy.copy(),
            "rebound": (self.rebound.as_array() if self.rebound is not None
                        else np.zeros(0)),
        }
        if self._ve is not None:  # the Jacobian's tridiagonal parts (fixed shape)
            st["ve_J"] = self._J.copy() if self._J is not None else np.zeros((6, self.n))
        return st

    def set_state(self, st: dict[str, np.ndarray]) -> None:
        """Restore a state from :meth:`get_state` (shapes are checked)."""
        n = self.n
        if int(st["version"]) != STATE_VERSION or int(st["n"]) != n:
            raise ValueError("state does not match this solver (version or grid size)")
        if st["D"].shape != self._D.shape:
            raise ValueError("state array D has the wrong shape")
        self.t = float(st["t"])
        self._D = np.array(st["D"], dtype=float)
        self._order = int(st["order"])
        self._n_equal = int(st["n_equal"])
        self._h_abs = float(st["h_abs"])
        self._p_peak = float(st["p_peak"])
        self._V = float(st["V"])
        self._stopped = bool(st["stopped"])
        self._t_seg = float(st["t_seg"])
        self._x_seg = float(st["x_seg"])
        self.terminated = bool(st["terminated"])
        self._jac_current = bool(st["jac_current"])
        self._u_peak = float(st["u_peak"])
        self.energy = np.array(st["energy"], dtype=float)
        if self.rebound is not None:
            self.rebound.load(st["rebound"])
        c = st["contact"]
        self.contact = (ContactEvent(float(c[0]), float(c[1]), self.contact_kind)
                        if bool(st["has_contact"]) else None)
        for k, v in zip(_STAT_KEYS, st["stats"], strict=True):
            self.stats[k] = float(v) if k == "error_estimate" else int(v)
        if bool(st["has_J"]) and self._ve is not None:
            if st["ve_J"].shape != (6, self.n):
                raise ValueError("state array ve_J has the wrong shape")
            self._J = np.array(st["ve_J"], dtype=float)
        elif bool(st["has_J"]):
            if st["J"].shape != (self.n_y, self.n_y):
                raise ValueError("state array J has the wrong shape")
            self._J = np.array(st["J"], dtype=float)
        else:
            self._J = None
        if bool(st["has_LU"]):
            if st["LU"].shape != (self.n_y, self.n_y) or st["piv"].shape != (self.n_y,):
                raise ValueError("state arrays LU/piv have the wrong shape")
            self._LU = (np.array(st["LU"], dtype=float), np.array(st["piv"], dtype=np.int32))
            self._c_LU = float(st["c_LU"])
        else:
            self._LU = None
        if bool(st["has_last"]):
            lt = st["last_t"]
            self._last = (float(lt[0]), float(lt[1]), float(lt[2]), int(st["last_order"]),
                          np.array(st["last_D"], dtype=float))
        else:
            self._last = None


_STAT_KEYS = ("steps", "rejected_steps", "newton_iterations", "nfev", "njev",
              "lu_decompositions", "error_estimate")
