"""The two LAPACK routines of the stepper, ``dgetrf``/``dgetrs``, without ``import scipy.linalg``.

``scipy.linalg`` takes ~0.25 s to import (it pulls scipy's array-API layer and numpy.f2py),
a third of a short ``drainage run``, while the stepper needs only the LU factorisation and
solve of scipy's f2py LAPACK wrapper ``scipy.linalg._flapack``. That extension module does not
depend on the ``scipy.linalg`` package, so it is loaded straight from its file (~10 ms) and
registered under its own name, where a later ``import scipy.linalg`` finds and reuses it.
Anything unexpected (another layout, a frozen install) falls back to the public import.
"""

from __future__ import annotations

import sys

__all__ = ["dgetrf", "dgetrs"]

_NAME = "scipy.linalg._flapack"


def _flapack():
    module = sys.modules.get(_NAME)
    if module is not None:
        return module
    try:
        import glob
        import importlib.util
        import os
        from importlib.machinery import EXTENSION_SUFFIXES, ExtensionFileLoader

        spec = importlib.util.find_spec("scipy")
        folder = os.path.join(os.path.dirname(spec.origin), "linalg")
        paths = [p for suffix in EXTENSION_SUFFIXES
                 for p in glob.glob(os.path.join(folder, "_flapack" + suffix))]
        loader = ExtensionFileLoader(_NAME, paths[0])
        module = importlib.util.module_from_spec(
            importlib.util.spec_from_file_location(_NAME, paths[0], loader=loader))
        module.dgetrf, module.dgetrs  # noqa: B018  (the routines are there)
        sys.modules[_NAME] = module
        return module
    except Exception:  # noqa: BLE001  any surprise: the public, slower import
        from scipy.linalg import lapack

        return lapack


_module = _flapack()
dgetrf = _module.dgetrf
dgetrs = _module.dgetrs
