"""The stepper's LAPACK routines come from scipy's f2py module without importing
scipy.linalg (its import is ~0.25 s of a short run), and they are scipy's own."""

from __future__ import annotations

import subprocess
import sys

import numpy as np


def test_the_stepper_does_not_import_scipy_linalg():
    code = ("import sys, drainage_model.solver.stepper as s; "
            "s.DrainageSolver; print(sorted(m for m in sys.modules if m.startswith('scipy')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True).stdout
    assert "scipy.linalg'" not in out and "'scipy'" not in out
    assert "scipy.linalg._flapack" in out


def test_the_routines_are_scipys_and_a_later_import_reuses_the_module():
    from scipy.linalg import lapack

    from drainage_model.solver import lapack as ours

    assert ours.dgetrf is lapack.dgetrf and ours.dgetrs is lapack.dgetrs
    a = np.array([[4.0, 1.0], [2.0, 3.0]])
    lu, piv, info = ours.dgetrf(a)
    x, info2 = ours.dgetrs(lu, piv, np.array([1.0, 2.0]))
    assert info == info2 == 0
    np.testing.assert_allclose(a @ x, [1.0, 2.0], rtol=1e-14)
