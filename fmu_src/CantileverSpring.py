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

import math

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

from drainage_model.cosim.fmi_support import NEVER, GuardedSlave
from drainage_model.scenario.errors import ParameterError


class CantileverSpring(GuardedSlave):
    """Spring deflection and a latched force threshold."""

    author = "drainage-model contributors"
    description = ("Cantilever spring used as force sensor: deflection F/k and a latched stop "
                   "request once the force reaches stop_force")
    license = "MIT"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=120.0,
                                                    step_size=0.5)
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

    # -- equations ------------------------------------------------------------------------------

    def _deflection(self) -> float:
        return self.input("hydrodynamic_force") / self.param("spring_constant")

    def _stop_request(self) -> bool:
        return bool(self._latched
                    or self.input("hydrodynamic_force") >= self.param("stop_force"))

    # -- GuardedSlave hooks -----------------------------------------------------------------------

    def _initialize(self) -> None:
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
