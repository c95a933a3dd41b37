"""drainage-model: stratified elastohydrodynamic drainage past a soft, slippery coating.

Physics: Y. Wang and J. Frechette, "Morphology of soft and slippery contact via fluid
drainage" (2018), eq. 1-7: Reynolds lubrication with a shifted no-slip plane, a coating bonded
to a rigid substrate (Hankel-transform kernel X), and a sphere on a cantilever spring driven by
a motor. SI units inside.

Entry points: :func:`load_scenario`, :func:`simulate` (returns a :class:`Result`), and the
stepping object :class:`DrainageSolver` for adapters (FMUs, co-simulation masters).
"""

from .scenario.errors import ParameterError, ScenarioFileError
from .scenario.parameters import Apparatus, Coating, Fluid, Geometry, Numerics, Protocol, Scenario
from .scenario.toml_io import load_scenario, scenario_from_dict
from .solver.simulation import Profile, Result, simulate
from .solver.stepper import ContactEvent, DrainageSolver, DrainageSolverError, Outputs

__all__ = [
    "Apparatus", "Coating", "ContactEvent", "DrainageSolver", "DrainageSolverError", "Fluid",
    "Geometry", "Numerics", "Outputs", "ParameterError", "Profile", "Protocol", "Result",
    "Scenario", "ScenarioFileError", "load_scenario", "scenario_from_dict", "simulate",
]
__version__ = "0.1.0"
