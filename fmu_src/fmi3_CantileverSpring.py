"""CantileverSpring as an FMI 3.0 co-simulation FMU (pythonfmu3): the FMI 3.0 adapter of
:class:`drainage_model.cosim.fmu_models.CantileverSpringCore`, the same model, parameters,
names, units and ranges as the FMI 2.0 ``CantileverSpring.py``. The file name differs from the
FMI 2.0 script so that both can be loaded in one process (pythonfmu module names are global).
"""

# fmpy deletes an FMU's extracted folder after simulate_fmu: drop packages a previous FMU
# loaded from a folder that is gone, so that this FMU imports its own copies.
import os as _os
import sys as _sys

for _pkg in ("drainage_model", "pythonfmu3"):
    _mod = _sys.modules.get(_pkg)
    if _mod is not None and not all(_os.path.isdir(p) for p in getattr(_mod, "__path__", ())):
        for _name in [m for m in _sys.modules if m == _pkg or m.startswith(_pkg + ".")]:
            del _sys.modules[_name]

from pythonfmu3 import DefaultExperiment, Fmi3Slave

from drainage_model.cosim.fmi3_support import GuardedSlave3
from drainage_model.cosim.fmu_models import CantileverSpringCore


class CantileverSpring(CantileverSpringCore, GuardedSlave3, Fmi3Slave):
    """FMI 3.0 CantileverSpring."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=120.0,
                                                    step_size=0.5)
        self._declare()
