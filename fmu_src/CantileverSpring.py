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
from drainage_model.cosim.fmu_models import CantileverSpringCore


class CantileverSpring(CantileverSpringCore, GuardedSlave):
    """FMI 2.0 adapter of :class:`drainage_model.cosim.fmu_models.CantileverSpringCore`."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=120.0,
                                                    step_size=0.5)
        self._declare()
