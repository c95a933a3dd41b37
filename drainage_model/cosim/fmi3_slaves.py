"""The FMI 3.0 slave classes of the drainage-model FMUs (pythonfmu3), defined once per process.

The slave scripts ``fmu_src/fmi3_<name>.py`` only derive an empty class from these: pythonfmu3
finds the slave class by matching ``class <name>(... Fmi3Slave ...):`` in the script's text,
so the script must define one, and it is defined anew at each import of the script (the script
module is imported again at every instantiation, see
:func:`drainage_model.cosim.fmu_process.forget_slave_script`). An empty subclass is a few
hundred bytes that are freed with the script module; everything else is defined once here.
"""

from __future__ import annotations

from pythonfmu3 import DefaultExperiment, Fmi3Slave

from ..scenario.errors import ParameterError
from .fmi3_support import GuardedSlave3
from .fmu_models import CantileverSpringCore, DrainageCore, profile_sample
from .fmu_motor import DriveMotorCore

__all__ = ["CantileverSpring", "DriveMotor", "SoftContactDrainage"]

#: default number of radii of the profile outputs (structural parameter ``profile_points``)
_PROFILE_POINTS = 21


class SoftContactDrainage(DrainageCore, GuardedSlave3, Fmi3Slave):
    """SoftContactDrainage as an FMI 3.0 co-simulation FMU (pythonfmu3): the FMI 3.0 adapter of
    :class:`drainage_model.cosim.fmu_models.DrainageCore`, the same model, parameters, names, units
    and ranges as the FMI 2.0 ``SoftContactDrainage.py``. The file name differs from the FMI 2.0
    script so that both can be loaded in one process (pythonfmu module names are global).
    """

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
        me = self._weak()  # the variable keeps the reader: no cycle through the instance

        def read():
            if me._solver is None:  # at rest before initialisation: zero pressure, h = h0
                n = int(me.param("profile_points"))
                h0 = me.param("apparatus.initial_gap")
                return [0.0] * n if index != 1 else [h0] * n
            if me._profile is None or me._profile[0] != me._solver.t:
                me._profile = (me._solver.t,
                               profile_sample(me._solver, me.param("profile_points")))
            return me._profile[1][index]
        return read

    def _initialize(self) -> None:
        n = self.param("profile_points")
        if not 2 <= n <= 100000:
            raise ParameterError("profile_points", n, "[2, 100000]",
                                 requirement="must be between 2 and 100000")
        self._profile = None
        super()._initialize()

    def _restore_extra_state(self, state) -> None:
        super()._restore_extra_state(state)
        self._profile = None


class DriveMotor(DriveMotorCore, GuardedSlave3, Fmi3Slave):
    """DriveMotor as an FMI 3.0 co-simulation FMU (pythonfmu3): the FMI 3.0 adapter of
    :class:`drainage_model.cosim.fmu_motor.DriveMotorCore`, the same model, parameters,
    names, units and ranges as the FMI 2.0 ``DriveMotor.py``. The file name differs from the
    FMI 2.0 script so that both can be loaded in one process (pythonfmu module names are global).
    """

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=120.0,
                                                    step_size=0.5)
        self._declare()


class CantileverSpring(CantileverSpringCore, GuardedSlave3, Fmi3Slave):
    """CantileverSpring as an FMI 3.0 co-simulation FMU (pythonfmu3): the FMI 3.0 adapter of
    :class:`drainage_model.cosim.fmu_models.CantileverSpringCore`, the same model, parameters,
    names, units and ranges as the FMI 2.0 ``CantileverSpring.py``. The file name differs from the
    FMI 2.0 script so that both can be loaded in one process (pythonfmu module names are global).
    """

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=120.0,
                                                    step_size=0.5)
        self._declare()
