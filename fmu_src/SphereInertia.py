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

import math  # noqa: E402

from pythonfmu import DefaultExperiment  # noqa: E402

from drainage_model.cosim.fmi_support import GuardedSlave  # noqa: E402
from drainage_model.scenario.errors import ParameterError  # noqa: E402


class SphereInertia(GuardedSlave):
    """Newton's second law of the sphere with the film force as input."""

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
        self.add_output("velocity", "Real", lambda: self._u,
                        "sphere velocity U (positive = towards the flat)", unit="m/s")
        self.add_output("displacement", "Real", lambda: self._x,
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
