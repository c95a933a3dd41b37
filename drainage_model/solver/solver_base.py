"""What every stepping solver shares around its model: the drive controls, outputs and events.

:class:`SolverBase` holds a :class:`~drainage_model.solver.film_model.DrainageModel` and gives
the interface that :func:`~drainage_model.solver.protocol_run.run_protocol`, the CLI and the
FMUs drive: ``set_drive_velocity``, ``set_motor_stop``, ``advance_to``, ``outputs``,
``outputs_at``, ``profile_at``, the energies, and the contact state (``contact``,
``terminated``). A subclass brings the time stepping (``integrate``, ``state_vector`` and
``t``): the NDF integrator (:class:`~drainage_model.solver.stepper.DrainageSolver`) or the
paper's Picard scheme (:class:`~drainage_model.solver.picard_scheme.PicardSolver`).
"""

from __future__ import annotations

import numpy as np

from . import diagnostics
from .blas_threads import limit_blas_threads
from .contact_events import contact_gap_of, locate_contact
from .diagnostics import Outputs
from .film_model import DrainageModel
from .free_sphere import ReboundTracker

#: model attributes a solver shows as its own (read-only)
MODEL_ATTRIBUTES = ("scenario", "grid", "n", "n_y", "n_state", "K", "W", "C", "C_full", "A",
                    "lub", "surface", "base_gap", "h0", "hs", "free", "mass", "k", "inv_k",
                    "applied_force", "algebraic")


class SolverBase:
    """The model-facing side of a stepping solver (module doc)."""

    def __init__(self, model: DrainageModel):
        limit_blas_threads()
        self.model = model
        nm = model.scenario.numerics
        self.atol = nm.atol
        self.on_contact = nm.on_contact
        self.max_steps = nm.max_steps
        self.contact_gap, self.contact_kind = contact_gap_of(model, model.scenario, nm.atol)
        self.contact = None
        self.terminated = False
        self.energy = np.zeros(2)  # (dissipated, external work) since t = 0 (free sphere)
        self.eval_energy: list[np.ndarray] = []  # self.energy at the last integrate's t_eval
        self.rebound = (ReboundTracker(model.h0, model.initial_velocity) if model.free
                        else None)

    # ------------------------------------------------------------------ the drive
    @property
    def drive_velocity(self) -> float:
        return self.model.drive.velocity

    @property
    def motor_stopped(self) -> bool:
        return self.model.drive.stopped

    def motor_position(self, t: float) -> float:
        """Motor displacement ``X_m(t)`` (m, positive = towards the coating)."""
        return self.model.drive.position(t)

    def motor_velocity(self, t: float) -> float:
        """``dX_m/dt`` (m/s)."""
        return self.model.drive.velocity_at(t)

    def motor_oscillation(self, t: float) -> float:
        """The oscillation's part of the motor position (m; 0 without)."""
        return self.model.drive.oscillation_at(t)

    def set_drive_velocity(self, v: float) -> None:
        """Set the motor's drive velocity (m/s, positive = approach) from now on."""
        jump = self.model.drive.set_velocity(v, self.t)
        if jump > 0:
            self._discontinuity(jump)

    def set_motor_stop(self, stopped: bool) -> None:
        """Halt (True) or release (False) the motor; halted = constant-force drainage."""
        jump = self.model.drive.set_stopped(stopped, self.t)
        if jump > 0:
            self._discontinuity(jump)

    def _discontinuity(self, jump: float) -> None:
        """The drive jumped by ``jump`` (m/s) at :attr:`t`: the stepping restarts."""
        raise NotImplementedError

    def advance_to(self, t: float) -> None:
        """Integrate to exactly ``t`` (or to a terminal contact event before it)."""
        self.integrate(t)

    def integrate(self, t_end: float, t_eval=None, callback=None):
        raise NotImplementedError

    # ------------------------------------------------------------------ outputs
    def gap(self, t: float, p: np.ndarray, motor_position: float | None = None) -> np.ndarray:
        """``h(r_i)`` at all nodes for the state ``p`` (:meth:`DrainageModel.gap`)."""
        return self.model.gap(t, p, motor_position)

    def hydrodynamic_pressure(self, y: np.ndarray, h: np.ndarray) -> np.ndarray:
        """``p = sigma - Pi(h)`` at the unknown nodes (state ``y``, its gap ``h``)."""
        return self.model.hydrodynamic_pressure(y, h)

    @property
    def pressure(self) -> np.ndarray:
        """Hydrodynamic pressure ``p`` at the unknown nodes at :attr:`t` (Pa)."""
        y = self.state_vector
        return self.hydrodynamic_pressure(y, self.gap(self.t, y))

    def outputs_at(self, t: float, p: np.ndarray, motor_position: float | None = None,
                   h: np.ndarray | None = None) -> Outputs:
        """Scalar outputs for the state ``p`` at time ``t`` (``h``: its gap, if known)."""
        return diagnostics.outputs_at(self.model, t, p, motor_position, h, self.contact)

    def outputs(self) -> Outputs:
        return self.outputs_at(self.t, self.state_vector)

    def profile_at(self, t: float, p: np.ndarray, motor_position: float | None = None):
        """``(r, h, p, w)`` at all nodes for the state ``p``."""
        return diagnostics.profile_at(self.model, t, p, motor_position)

    def outer_flux(self, t: float, p: np.ndarray) -> float:
        """Volume flow rate into the domain through r_max (m^3/s, all 2 pi)."""
        return diagnostics.outer_flux(self.model, t, p)

    def film_volume(self, t: float, p: np.ndarray) -> float:
        """``int 2 pi r h dr`` over the control volumes of the unknowns (discrete, exact)."""
        return diagnostics.film_volume(self.model, t, p)

    def power(self, t: float, y: np.ndarray) -> np.ndarray:
        """``(viscous dissipation rate, external power)`` at state ``y`` (W)."""
        return diagnostics.power(self.model, t, y)

    def stored_energy(self, t: float, y: np.ndarray) -> dict[str, float]:
        """Energies stored at state ``y`` (J): kinetic, elastic, spring, surface."""
        return diagnostics.stored_energy(self.model, t, y)

    def layer_energy(self, y: np.ndarray) -> float:
        """Energy stored in the coating (J; a viscoelastic layer's Kelvin-chain springs)."""
        return diagnostics.elastic_energy(self.model, y)

    def layer_dissipation(self, y: np.ndarray) -> float:
        """Dissipation rate in a viscoelastic layer (W); 0 when elastic."""
        layer = self.model.layer
        return 0.0 if layer is None else layer.dissipation(y)

    def layer_power(self, y: np.ndarray, *, symmetric: bool = True) -> float:
        """Power into a viscoelastic layer's retarded part (W); 0 when elastic."""
        layer = self.model.layer
        return 0.0 if layer is None else layer.power(y, symmetric=symmetric)

    # ------------------------------------------------------------------ events
    def _locate_contact(self, t_old: float, t_new: float, p_new: np.ndarray, interp):
        """If min h fell to the contact gap within the step, record :attr:`contact` and return
        ``(t_c, p_c)``; else ``None`` (:func:`contact_events.locate_contact`)."""
        found = locate_contact(self.model, self.contact_gap, self.contact_kind, t_old, t_new,
                               p_new, interp)
        if found is None:
            return None
        t_c, p_c, self.contact = found
        return t_c, p_c


def _forward(name: str) -> property:
    return property(lambda self: getattr(self.model, name),
                    doc=f"The model's ``{name}`` (:class:`DrainageModel`).")


for _name in MODEL_ATTRIBUTES:
    setattr(SolverBase, _name, _forward(_name))
