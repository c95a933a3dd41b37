"""DriveMotor: the motor that drives the base of the cantilever spring (FMI 2.0 co-simulation).

The FMI 2.0 adapter of :class:`drainage_model.cosim.fmu_motor.DriveMotorCore`; its docstring
gives the equations, the motor program and the stop logic.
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

from drainage_model.cosim.fmi_support import GuardedSlave
from drainage_model.cosim.fmu_motor import BREAKPOINT_SNAP, DriveMotorCore  # noqa: F401


class DriveMotor(DriveMotorCore, GuardedSlave):
    """FMI 2.0 adapter of :class:`drainage_model.cosim.fmu_motor.DriveMotorCore`."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=120.0,
                                                    step_size=0.5)
        self._declare()
