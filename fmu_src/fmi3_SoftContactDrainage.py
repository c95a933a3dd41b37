"""SoftContactDrainage as an FMI 3.0 co-simulation FMU (pythonfmu3): the FMI 3.0 adapter of
:class:`drainage_model.cosim.fmu_models.DrainageCore`, the same model, parameters, names, units
and ranges as the FMI 2.0 ``SoftContactDrainage.py``. The file name differs from the FMI 2.0
script so that both can be loaded in one process (pythonfmu module names are global).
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
from drainage_model.cosim.fmu_models import DrainageCore, profile_sample

#: default number of radii of the profile outputs (structural parameter ``profile_points``)
_PROFILE_POINTS = 21


class SoftContactDrainage(DrainageCore, GuardedSlave3, Fmi3Slave):
    """FMI 3.0 SoftContactDrainage: the scalar outputs of the FMI 2.0 FMU plus the film
    profile ``gap_profile``, ``pressure_profile`` at the radii ``profile_radius``."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=120.0,
                                                    step_size=0.5)
        self._declare()
        self._profile = None
        self.add_parameter("profile_points", "UInt64", _PROFILE_POINTS,
                           "number of equally spaced radii 0 ... r_max of the profile outputs",
                           min=2, max=100000, structural=True)
        for index, (name, unit, text) in enumerate((
                ("profile_radius", "m", "radii of the profile outputs, 0 ... r_max"),
                ("gap_profile", "m", "film thickness h(r, t) at profile_radius"),
                ("pressure_profile", "Pa", "hydrodynamic pressure p(r, t) at profile_radius"))):
            self.add_array_output(name, "profile_points", self._profile_reader(index), text,
                                  unit=unit)

    def _profile_reader(self, index):
        def read():
            if self._solver is None:  # at rest before initialisation: zero pressure, h = h0
                n = int(self.param("profile_points"))
                h0 = self.param("apparatus.initial_gap")
                return [0.0] * n if index != 1 else [h0] * n
            if self._profile is None or self._profile[0] != self._solver.t:
                self._profile = (self._solver.t,
                                 profile_sample(self._solver, self.param("profile_points")))
            return self._profile[1][index]
        return read

    def _initialize(self) -> None:
        from drainage_model.scenario.errors import ParameterError

        n = self.param("profile_points")
        if not 2 <= n <= 100000:
            raise ParameterError("profile_points", n, "[2, 100000]",
                                 requirement="must be between 2 and 100000")
        self._profile = None
        super()._initialize()

    def _restore_extra_state(self, state) -> None:
        super()._restore_extra_state(state)
        self._profile = None
