"""drainage-model: stratified elastohydrodynamic drainage past a soft, slippery coating.

Physics: Y. Wang and J. Frechette, "Morphology of soft and slippery contact via fluid
drainage" (2018), eq. 1-7: Reynolds lubrication with a shifted no-slip plane, a coating bonded
to a rigid substrate (Hankel-transform kernel X), and a sphere on a cantilever spring driven by
a motor. SI units inside.

Entry points: :func:`load_scenario`, :func:`simulate` (returns a :class:`Result`), and the
stepping object :class:`DrainageSolver` for adapters (FMUs, co-simulation masters).

The re-exports are lazy (PEP 562 ``__getattr__``): ``import drainage_model`` -- which
every ``drainage`` command and every ``drainage_model.*`` import runs first -- costs no scipy,
and ``from drainage_model import simulate`` imports the solver only then.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # the same names, for type checkers, IDEs and the layering test (ast)
    from .scenario.errors import ParameterError, ScenarioFileError
    from .scenario.parameters import (
        Apparatus,
        Coating,
        Fluid,
        Geometry,
        Numerics,
        Protocol,
        Scenario,
    )
    from .scenario.toml_io import load_scenario, scenario_from_dict
    from .solver.dynamic_response import DynamicResponse, dynamic_response
    from .solver.frequency_response import LinearResponse, linear_response
    from .solver.simulation import Profile, Result, simulate
    from .solver.stepper import ContactEvent, DrainageSolver, DrainageSolverError, Outputs

#: public name -> submodule that defines it
_EXPORTS = {
    **dict.fromkeys(("ParameterError", "ScenarioFileError"), ".scenario.errors"),
    **dict.fromkeys(("Apparatus", "Coating", "Fluid", "Geometry", "Numerics", "Protocol",
                     "Scenario"), ".scenario.parameters"),
    **dict.fromkeys(("load_scenario", "scenario_from_dict"), ".scenario.toml_io"),
    **dict.fromkeys(("Profile", "Result", "simulate"), ".solver.simulation"),
    **dict.fromkeys(("ContactEvent", "DrainageSolver", "DrainageSolverError", "Outputs"),
                    ".solver.stepper"),
    **dict.fromkeys(("DynamicResponse", "dynamic_response"), ".solver.dynamic_response"),
    **dict.fromkeys(("LinearResponse", "linear_response"), ".solver.frequency_response"),
}


def __getattr__(name: str) -> Any:
    """Import a re-exported name on first use and keep it as a module global."""
    if name == "__version__":  # lazy too: importlib.metadata costs ~0.1 s of import
        from .scenario.package_version import package_version

        return package_version()
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


__all__ = [
    "Apparatus", "Coating", "ContactEvent", "DrainageSolver", "DrainageSolverError",
    "DynamicResponse", "Fluid", "Geometry", "LinearResponse", "Numerics", "Outputs",
    "ParameterError", "Profile", "Protocol", "Result", "Scenario", "ScenarioFileError",
    "dynamic_response", "linear_response", "load_scenario", "scenario_from_dict", "simulate",
]

