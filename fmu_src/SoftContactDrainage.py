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

from drainage_model.cosim.fmi_support import GuardedSlave
from drainage_model.cosim.fmu_models import DrainageCore


class SoftContactDrainage(DrainageCore, GuardedSlave):
    """FMI 2.0 adapter of :class:`drainage_model.cosim.fmu_models.DrainageCore`."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=120.0,
                                                    step_size=0.5)
        self._declare()
