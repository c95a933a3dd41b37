"""DriveMotor (FMI 2.0 co-simulation FMU): the motor that drives the base of the cantilever spring.

pythonfmu's slave script. The slave class is
:class:`drainage_model.cosim.fmi2_slaves.DriveMotor` (its docstring documents the FMU);
the script only imports it, because pythonfmu executes the script again at every
instantiation and keeps what that execution defines.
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

from drainage_model.cosim.fmi2_slaves import DriveMotor  # noqa: E402, F401
from drainage_model.cosim.fmu_process import balance_script_globals  # noqa: E402

balance_script_globals(globals(), locals())
