"""SoftContactDrainage as an FMI 3.0 co-simulation FMU (pythonfmu3): the same model,
parameters, names, units and ranges as the FMI 2.0 ``SoftContactDrainage.py``. The file name
differs from the FMI 2.0 script so that both can be loaded in one process (pythonfmu module
names are global).

pythonfmu3's slave script; the slave class is
:class:`drainage_model.cosim.fmi3_slaves.SoftContactDrainage`. pythonfmu3 finds the class by
the text of its ``class`` line, so the script defines an empty subclass (imported anew, and
freed, at every instantiation); everything else is defined once in the package.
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

from pythonfmu3 import Fmi3Slave  # noqa: E402

from drainage_model.cosim import fmi3_slaves  # noqa: E402


class SoftContactDrainage(fmi3_slaves.SoftContactDrainage, Fmi3Slave):
    """The FMI 3.0 SoftContactDrainage of :mod:`drainage_model.cosim.fmi3_slaves`."""
