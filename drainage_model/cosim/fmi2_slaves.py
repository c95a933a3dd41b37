"""The FMI 2.0 slave classes of the drainage-model FMUs (pythonfmu), defined once per process.

The slave scripts in ``fmu_src/`` only import their class from here. pythonfmu 0.7.0 executes
a slave script again at every ``fmi2Instantiate`` and keeps what that execution defines (see
:func:`drainage_model.cosim.fmu_process.balance_script_globals`): a class defined in the script
would be a new class object, never freed, per instantiation; an imported one is the same
object every time.
"""

from __future__ import annotations

import math

from pythonfmu import DefaultExperiment

from ..scenario.errors import ParameterError
from .fmi_support import GuardedSlave
from .fmu_models import CantileverSpringCore, DrainageCore
from .fmu_motor import DriveMotorCore

__all__ = ["CantileverSpring", "DriveMotor", "SoftContactDrainage", "SphereInertia"]


class SoftContactDrainage(DrainageCore, GuardedSlave):
    """SoftContactDrainage: the stratified EHD drainage model as an FMI 2.0 co-simulation FMU.

    A thin adapter over :class:`drainage_model.solver.stepper.DrainageSolver` (Wang &
    Frechette 2018, eq. 1-7: Reynolds film flow with a shifted no-slip plane, elastic coating,
    and the spring balance ``k S = F`` of eq. 6, which stays inside this FMU because it is a
    stiff algebraic coupling).

    Parameters are the scenario keys of :mod:`drainage_model.scenario.toml_io` with their table
    prefix (``geometry.sphere_radius``, ``coating.model``, ..., ``numerics.on_contact``; SI,
    ``fixed``; defaults = the paper's Fig. 4b case); 0 stands for the scenario's "none" where
    FMI has no such value: ``numerics.outer_radius = 0`` means the default ``0.1 R``,
    ``numerics.rtol = 0`` and ``numerics.radial_nodes = 0`` mean "chosen from
    ``numerics.accuracy``". An invalid value makes ``fmi2ExitInitializationMode`` fail with
    ``fmi2Fatal`` and the parameter's name, value and valid range on stderr (contract:
    :mod:`drainage_model.cosim.fmi_support`). The ``protocol`` table is replaced by the inputs:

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

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=120.0,
                                                    step_size=0.5)
        self._declare()


class DriveMotor(DriveMotorCore, GuardedSlave):
    """DriveMotor: the motor that drives the base of the cantilever spring (FMI 2.0 co-simulation).

    The FMI 2.0 adapter of :class:`drainage_model.cosim.fmu_motor.DriveMotorCore`; its docstring
    gives the equations, the motor program and the stop logic.
    """

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=120.0,
                                                    step_size=0.5)
        self._declare()


class CantileverSpring(CantileverSpringCore, GuardedSlave):
    """CantileverSpring: the force sensor of the surface force apparatus (FMI 2.0 co-simulation).

    Equations (``F`` = ``hydrodynamic_force`` > 0 repulsive, ``k`` = ``spring_constant``,
    ``F_s`` = ``stop_force``; Wang & Frechette 2018, eq. 6: ``k S = F``)::

        deflection(t)   = F(t) / k                        (S, positive = spring pushed back)
        stop_request(t) = latched  or  F(t) >= F_s

    ``latched`` becomes true in ``doStep`` once ``F >= F_s`` was seen and never clears.
    ``stop_force = 1e300`` (the default) means never. Both outputs depend directly on the input
    (declared as ``dependencies``). This FMU only *reports* the deflection: the spring balance that
    couples force and gap is solved inside SoftContactDrainage (a stiff algebraic loop must not
    be split across FMUs).
    """

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=120.0,
                                                    step_size=0.5)
        self._declare()


class SphereInertia(GuardedSlave):
    """SphereInertia: the sphere's inertia as its own FMU (FMI 2.0 co-simulation), for a free sphere
    whose film force comes from another FMU (SoftContactDrainage with a rigid mount,
    ``apparatus.spring_constant = inf``, driven by this FMU's ``velocity``).

    Equations (``m`` = ``mass``, ``U`` = ``velocity`` > 0 towards the flat, ``F`` =
    ``hydrodynamic_force`` > 0 repulsive, ``F_a`` = ``applied_force`` towards the flat; Newton's
    second law as in the free-sphere model of SoftContactDrainage, ``m dU/dt = F_a - F``)::

        U(t + h) = U(t) + (F_a - F) h / m
        X(t + h) = X(t) + U(t) h + (F_a - F) h^2 / (2 m)          (X: displacement towards the flat)

    exact over a step with ``F`` held (zero-order hold). No output depends directly on the input
    (``dependencies=""``): the force acts through the velocity state, so a master iterates or
    controls this coupling, it cannot be settled at one instant.
    """

    author = "drainage-model contributors"
    description = ("Inertia of a free sphere: m dU/dt = applied_force - hydrodynamic_force, "
                   "velocity and displacement as outputs")
    license = "MIT"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        # the same default experiment as the other FMUs it is combined with (a bounce takes
        # tens of milliseconds: masters set their own stop time and step)
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=120.0,
                                                    step_size=0.5)
        self._u = 0.0
        self._x = 0.0
        self.add_parameter("mass", "Real", 0.513, "mass m of the sphere", unit="kg", min=0.0)
        self.add_parameter("initial_velocity", "Real", 3.673469e-3,
                           "initial velocity U0 (positive = towards the flat)", unit="m/s")
        self.add_parameter("applied_force", "Real", 0.0,
                           "constant force F_a on the sphere towards the flat", unit="N")
        self.add_input("hydrodynamic_force", "Real", 0.0,
                       "film force F on the sphere (positive = repulsive)", unit="N")
        me = self._weak()  # the variables keep the getters: no cycle through the instance
        self.add_output("velocity", "Real", lambda: me._u,
                        "sphere velocity U (positive = towards the flat)", unit="m/s")
        self.add_output("displacement", "Real", lambda: me._x,
                        "displacement X since the start (positive = towards the flat)", unit="m")

    def _initialize(self) -> None:
        m = self.param("mass")
        if not (m > 0.0 and math.isfinite(m)):
            raise ParameterError("mass", m, "(0, inf)", requirement="must be > 0 kg", unit="kg")
        for name, unit in (("initial_velocity", "m/s"), ("applied_force", "N")):
            value = self.param(name)
            if not math.isfinite(value):
                raise ParameterError(name, value, "(-inf, inf)", requirement="must be finite",
                                     unit=unit)
        self._u = self.param("initial_velocity")
        self._x = 0.0

    def _step(self, t_end: float) -> None:
        h = t_end - self.time
        a = (self.param("applied_force") - self.input("hydrodynamic_force")) / self.param("mass")
        self._x += self._u * h + 0.5 * a * h * h
        self._u += a * h

    def _extra_state(self):
        return {"u": self._u, "x": self._x}

    def _restore_extra_state(self, state) -> None:
        self._u = float(state["u"])
        self._x = float(state["x"])
