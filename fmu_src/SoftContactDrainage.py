"""SoftContactDrainage: the stratified EHD drainage model as an FMI 2.0 co-simulation FMU.

A thin adapter over :class:`drainage_model.solver.stepper.DrainageSolver` (Wang & Frechette 2018,
eq. 1-7: Reynolds film flow with a shifted no-slip plane, elastic coating, and the spring
balance ``k S = F`` of eq. 6, which stays inside this FMU because it is a stiff algebraic
coupling).

Parameters are the scenario keys of :mod:`drainage_model.scenario.toml_io` with their table prefix
(``geometry.sphere_radius``, ``coating.model``, ..., ``numerics.on_contact``; SI, ``fixed``;
defaults = the paper's Fig. 4b case); 0 stands for the scenario's "none" where FMI has no
such value: ``numerics.outer_radius = 0`` means the default ``0.1 R``, ``numerics.rtol = 0``
and ``numerics.radial_nodes = 0`` mean "chosen from ``numerics.accuracy``". An invalid value
makes ``fmi2ExitInitializationMode`` fail with ``fmi2Fatal`` and the parameter's name, value and
valid range on stderr (contract: :mod:`drainage_model.cosim.fmi_support`). The ``protocol``
table is replaced by the inputs:

* ``drive_velocity`` (m/s, positive = approach): motor velocity at the spring base,
* ``motor_stop``: while true the motor is halted (constant-force drainage).

Stepping contract: ``doStep(t, h)`` applies the current inputs to the solver (a change is a
discontinuity the solver restarts from; inputs are held over the step) and integrates to
exactly ``t + h``. Outputs are functions of the state at the communication point, so no output
depends directly on an input (``dependencies=""``). With ``numerics.on_contact = "stop"`` the
solver stops at the first contact and the outputs stay at the contact state (``contact`` true,
a warning is logged).

Time: the solver's time is ``t - t_start`` (``t_start`` from ``fmi2SetupExperiment``).
The FMU state (``fmi2GetFMUstate``/serialisation) holds every solver array, so a master can
roll back and continue bit-identically.
"""

# Several FMUs in one process share module names. fmpy deletes an FMU's extracted folder
# after simulate_fmu, so the drainage_model/pythonfmu packages a previous FMU loaded from
# there can no longer import their submodules: drop such stale packages, so that this FMU
# imports its own copies (a package the host installed and imported is left alone).
import os as _os
import sys as _sys

for _pkg in ("drainage_model", "pythonfmu"):
    _mod = _sys.modules.get(_pkg)
    if _mod is not None and not all(_os.path.isdir(p) for p in getattr(_mod, "__path__", ())):
        for _name in [m for m in _sys.modules if m == _pkg or m.startswith(_pkg + ".")]:
            del _sys.modules[_name]

from pythonfmu import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from drainage_model.cosim.fmi_support import GuardedSlave, drainage_parameters, drainage_scenario

_OUTPUTS = (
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

def _rest_outputs(h0: float) -> dict:
    """Outputs at rest at the start time: uniform zero pressure, undeformed gap."""
    return {"central_gap": h0, "hydrodynamic_force": 0.0, "surface_force": 0.0,
            "spring_deflection": 0.0,
            "separation": h0, "minimum_gap": h0, "minimum_gap_radius": 0.0,
            "central_deformation": 0.0}


#: solver state entries whose shape depends on the integrator's current order/LU status
_VARIABLE_SHAPES = {"solver/J", "solver/LU", "solver/piv", "solver/last_D"}


class SoftContactDrainage(GuardedSlave):
    """Sphere on a cantilever spring draining a viscous film against a soft coating."""

    author = "drainage-model contributors"
    description = ("Stratified elastohydrodynamic drainage of a sphere approaching a soft, "
                   "slippery coating (Wang & Frechette 2018), spring balance included")
    license = "MIT"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=120.0,
                                                    step_size=0.5)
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
        for name, kind, unit, text in _OUTPUTS:
            self.add_output(name, kind, self._reader(name), text, unit=unit)

    def _reader(self, name):
        if name == "contact":
            return lambda: self._contact
        nan = float("nan")

        def read():
            if self._out is not None:
                return getattr(self._out, name)
            if not self.initialized:
                # Initialization Mode: the model starts at rest (p = 0, w = 0, D = h0), so the
                # start-time outputs follow from the parameters alone; masters such as
                # libcosim read and forward them before the first step.
                return _rest_outputs(self.param("apparatus.initial_gap"))[name]
            return nan

        return read

    # -- GuardedSlave hooks -----------------------------------------------------------------------

    def _initialize(self) -> None:
        from drainage_model.solver.stepper import DrainageSolver

        values = {p["name"]: self.param(p["name"]) for p in drainage_parameters()}
        scenario = drainage_scenario(values, self.input("drive_velocity"))
        solver = DrainageSolver(scenario)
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
            self.log(f"contact: the minimum gap reached 0 at t = {contact.time + self.start_time!r}"
                     f" s, r = {contact.radius!r} m (numerics.on_contact = "
                     f"{self.param('numerics.on_contact')!r})", Fmi2Status.warning)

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
        if key in ("solver/J", "solver/LU"):
            return got.shape in ((0, 0), (n, n))
        if key == "solver/piv":
            return got.shape in ((0,), (n,))
        from drainage_model.solver.bdf_tables import MAX_ORDER

        # the difference array holds a viscoelastic coating's creep states too (n_state wide)
        width = getattr(self._solver, "n_state", n)
        return got.ndim == 2 and got.shape[1] == width and got.shape[0] <= MAX_ORDER + 1
