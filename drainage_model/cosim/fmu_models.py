"""Model logic of the drainage-model FMUs, shared by the FMI 2.0 and FMI 3.0 adapters.

Each core is a mixin for a guarded slave (:class:`~drainage_model.cosim.fmi_support.GuardedSlave`
for FMI 2.0, :class:`~drainage_model.cosim.fmi3_support.GuardedSlave3` for FMI 3.0): it declares
its interface with ``add_parameter``/``add_input``/``add_output`` (same names, units and ranges
in both versions) in :meth:`_declare` and implements the hooks ``_initialize``, ``_step``,
``_extra_state``, ``_restore_extra_state``. The scripts in ``fmu_src/`` only combine a core
with an adapter, so both FMI versions run the very same equations.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .fmu_parameters import NEVER, drainage_parameters, drainage_scenario

__all__ = ["CantileverSpringCore", "DrainageCore", "profile_sample"]

_DRAINAGE_OUTPUTS = (
    ("central_gap", "Real", "m", "film thickness h(r = 0, t)"),
    ("hydrodynamic_force", "Real", "N", "hydrodynamic force F = int 2 pi r p dr (> 0 repulsive)"),
    ("surface_force", "Real", "N",
     "surface force int 2 pi r Pi(h) dr (> 0 repulsive; 0 without [surface_forces]); the spring "
     "balances hydrodynamic_force + surface_force"),
    ("spring_deflection", "Real", "m", "spring deflection S = F / k"),
    ("separation", "Real", "m", "undeformed separation h0 - X_motor + S"),
    ("minimum_gap", "Real", "m", "minimum film thickness over r"),
    ("minimum_gap_radius", "Real", "m", "radius of the minimum film thickness"),
    ("central_deformation", "Real", "m", "elastic deformation w(r = 0, t) of the coating"),
    ("contact", "Boolean", None, "true once the minimum gap reached 0 (latched)"),
)

#: solver state entries whose shape depends on the integrator's current order/LU status
_VARIABLE_SHAPES = {"solver/J", "solver/LU", "solver/piv", "solver/last_D"}


def _rest_outputs(h0: float) -> dict:
    """Outputs at rest at the start time: uniform zero pressure, undeformed gap."""
    return {"central_gap": h0, "hydrodynamic_force": 0.0, "surface_force": 0.0,
            "spring_deflection": 0.0,
            "separation": h0, "minimum_gap": h0, "minimum_gap_radius": 0.0,
            "central_deformation": 0.0}


def profile_sample(solver: Any, points: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(r, h, p)`` of the solver's current film at ``points`` equally spaced radii from 0
    to the outer radius r_max: the nodal profile (``SolverBase.profile_at``: gap of eq. 2,
    pressure with ``p(r_max) = 0``) interpolated linearly between the grid nodes."""
    r_nodes, h_nodes, p_nodes, _w = solver.profile_at(solver.t, solver.state_vector)
    radius = np.linspace(0.0, float(r_nodes[-1]), int(points))
    return radius, np.interp(radius, r_nodes, h_nodes), np.interp(radius, r_nodes, p_nodes)


class DrainageCore:
    """SoftContactDrainage: sphere on a cantilever spring draining a viscous film against a
    soft coating (Wang & Frechette 2018, eq. 1-7, spring balance of eq. 6 inside)."""

    author = "drainage-model contributors"
    description = ("Stratified elastohydrodynamic drainage of a sphere approaching a soft, "
                   "slippery coating (Wang & Frechette 2018), spring balance included")
    license = "MIT"

    def _declare(self) -> None:
        """Declare parameters, inputs and scalar outputs (call from ``__init__``)."""
        self._solver = None
        self._out = None
        self._contact = False
        self._contact_logged = False
        for p in drainage_parameters():
            self.add_parameter(p["name"], p["kind"], p["start"], p["description"],
                               unit=p["unit"], min=p["min"], max=p["max"])
        self.add_input("drive_velocity", "Real", 62e-9,
                       "motor velocity at the spring base (positive = approach)", unit="m/s")
        self.add_input("motor_stop", "Boolean", False,
                       "while true the motor is halted (constant-force drainage)")
        for name, kind, unit, text in _DRAINAGE_OUTPUTS:
            self.add_output(name, kind, self._reader(name), text, unit=unit)

    def _reader(self, name):
        me = self._weak()  # the variable keeps the reader: no cycle through the instance
        if name == "contact":
            return lambda: me._contact
        nan = float("nan")

        def read():
            if me._out is not None:
                return getattr(me._out, name)
            if not me.initialized:
                # Initialization Mode: the model starts at rest (p = 0, w = 0, D = h0), so the
                # start-time outputs follow from the parameters alone; masters such as
                # libcosim read and forward them before the first step.
                return _rest_outputs(me.param("apparatus.initial_gap"))[name]
            return nan

        return read

    # -- guarded-slave hooks --------------------------------------------------------------------

    def _initialize(self) -> None:
        from ..solver.stepper import DrainageSolver

        values = {p["name"]: self.param(p["name"]) for p in drainage_parameters()}
        scenario = drainage_scenario(values, self.input("drive_velocity"))
        solver = DrainageSolver.planned(scenario)
        solver.set_motor_stop(self.input("motor_stop"))
        self._solver = solver
        self._contact = False
        self._contact_logged = False
        self._update_outputs()

    def _step(self, t_end: float) -> None:
        solver = self._solver
        solver.set_drive_velocity(self.input("drive_velocity"))  # no-op if unchanged
        solver.set_motor_stop(self.input("motor_stop"))
        solver.advance_to(t_end - self.start_time)
        self._update_outputs()

    def _update_outputs(self) -> None:
        self._out = self._solver.outputs()
        if self._out.contact and not self._contact:
            self._contact = True
        contact = self._solver.contact
        if contact is not None and not self._contact_logged:
            self._contact_logged = True
            self.warn(f"contact: the minimum gap reached 0 at t = "
                      f"{contact.time + self.start_time!r} s, r = {contact.radius!r} m "
                      f"(numerics.on_contact = {self.param('numerics.on_contact')!r})")

    def _extra_state(self):
        state = {"solver/" + k: v for k, v in self._solver.get_state().items()}
        state["contact"] = self._contact
        state["contact_logged"] = self._contact_logged
        return state

    def _restore_extra_state(self, state) -> None:
        self._solver.set_state({k[7:]: v for k, v in state.items() if k.startswith("solver/")})
        self._contact = bool(state["contact"])
        self._contact_logged = bool(state["contact_logged"])
        self._out = self._solver.outputs()

    def _state_shape_ok(self, key, got, reference) -> bool:
        if key not in _VARIABLE_SHAPES:
            return got.shape == reference.shape
        n = self._solver.n_y  # unknowns: nodal stresses (+ position, velocity of a free sphere)
        if key == "solver/J":  # the dense Jacobian or, on a large grid, its tridiagonal parts
            model = getattr(self._solver, "model", None)
            return got.shape in ((0, 0), getattr(model, "newton_jacobian_shape", (n, n)))
        if key == "solver/LU":
            return got.shape in ((0, 0), (n, n))
        if key == "solver/piv":
            return got.shape in ((0,), (n,))
        from ..solver.bdf_tables import MAX_ORDER

        # the difference array holds a viscoelastic coating's creep states too (n_state wide)
        width = getattr(self._solver, "n_state", n)
        return got.ndim == 2 and got.shape[1] == width and got.shape[0] <= MAX_ORDER + 1


class CantileverSpringCore:
    """CantileverSpring: deflection ``S = F / k`` (eq. 6) and a latched stop request once
    ``F >= stop_force``; both outputs depend directly on the input."""

    author = "drainage-model contributors"
    description = ("Cantilever spring used as force sensor: deflection F/k and a latched stop "
                   "request once the force reaches stop_force")
    license = "MIT"

    def _declare(self) -> None:
        """Declare parameters, input and outputs (call from ``__init__``)."""
        self._latched = False
        self.add_parameter("spring_constant", "Real", 165.3,
                           "spring constant k of the cantilever", unit="N/m", min=0.0)
        self.add_parameter("stop_force", "Real", NEVER,
                           "force at which stop_request is raised (latched); the default "
                           "1e300 N means never", unit="N")
        self.add_input("hydrodynamic_force", "Real", 0.0,
                       "hydrodynamic force F on the sphere (positive = repulsive)", unit="N")
        self.add_output("deflection", "Real", self._deflection,
                        "spring deflection S = F/k", unit="m",
                        depends_on=["hydrodynamic_force"])
        self.add_output("stop_request", "Boolean", self._stop_request,
                        "true once the force reached stop_force (latched)",
                        depends_on=["hydrodynamic_force"])

    def _deflection(self) -> float:
        return self.input("hydrodynamic_force") / self.param("spring_constant")

    def _stop_request(self) -> bool:
        return bool(self._latched
                    or self.input("hydrodynamic_force") >= self.param("stop_force"))

    def _initialize(self) -> None:
        from ..scenario.errors import ParameterError

        k, fs = self.param("spring_constant"), self.param("stop_force")
        if not k > 0.0:  # also NaN; inf (rigid, prescribed motion) is allowed
            raise ParameterError("spring_constant", k, "(0, inf]",
                                 requirement="must be > 0 N/m", unit="N/m")
        if math.isnan(fs):
            raise ParameterError("stop_force", fs, "(-inf, inf]",
                                 requirement="must be a number, not NaN (1e300 = never)",
                                 unit="N")
        self._latched = False

    def _step(self, t_end: float) -> None:
        if self.input("hydrodynamic_force") >= self.param("stop_force"):
            self._latched = True

    def _extra_state(self):
        return {"latched": self._latched}

    def _restore_extra_state(self, state) -> None:
        self._latched = bool(state["latched"])
