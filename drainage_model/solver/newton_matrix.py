"""Assembly of the dense Newton matrix ``C - c J`` of the drainage model without N x N temporaries.

The film rows of the Jacobian are ``J = A^-1 (L + (dL/dh p) C_f)`` (module doc of
:mod:`~drainage_model.solver.film_model`): a tridiagonal ``L`` and tridiagonal row weights of
the dense gap map ``C_f``. They are assembled block of rows by block of rows in a cache-sized
work block, either into a dense ``J`` or, given ``c``, straight into ``C - c J`` (no dense
``J`` at all); ``C - c J`` is computed on contiguous rows and then copied once into the
Fortran-ordered array that LAPACK's getrf factorises in place. The operations and their order
are those of the whole-matrix expressions, so the numbers are the same.
"""

from __future__ import annotations

import numpy as np

#: Elements of the block of rows in which the Jacobian and the Newton matrix are assembled
#: (1 MiB: one block up to ~360 nodes, so no Python loop there; no N x N temporary beyond).
BLOCK_ELEMENTS = 131072
#: Largest dense Jacobian (bytes) the Newton iteration keeps next to its matrix ``C - c J``
#: (8 MiB, ~1000 nodes). Larger, only the Jacobian's tridiagonal parts are kept and ``C - c J``
#: is assembled from them at each factorisation (the same numbers): one N x N array less, for
#: an O(N^2) assembly that is small beside the O(N^3) factorisation there. A free sphere keeps
#: its dense Jacobian (its two rows of motion).
DENSE_JACOBIAN_MAX_BYTES = 8 * 2**20


def _block_rows(width: int, rows: int) -> int:
    return max(1, min(rows, BLOCK_ELEMENTS // width))


def _store_c_minus(M: np.ndarray, C: np.ndarray, cJ: np.ndarray, i: int, j: int) -> None:
    """``M[i:j] = C[i:j] - cJ`` for the rows ``cJ`` of ``c J`` (overwritten): the arithmetic
    on contiguous rows, then one copy into the (Fortran-ordered) ``M``."""
    np.subtract(C[i:j], cJ, out=cJ)
    M[i:j] = cJ


def film_rows(parts, Cf: np.ndarray, A: np.ndarray, out: np.ndarray, c: float | None = None,
              C: np.ndarray | None = None) -> None:
    """The film rows ``J = A^-1 (L + (dL/dh p) Cf)`` into ``out[:n]`` (or, given ``c``,
    ``C - c J`` with ``C`` the mass matrix's rows) from the tridiagonal parts ``(lower, diag,
    upper, qm, qd, qp)`` (``qm`` enters with a minus sign; ``lower``/``upper`` n - 1 long or
    padded), ``n = A.size``."""
    lower, diag, upper, qm, qd, qp = parts
    n, ny = A.size, Cf.shape[1]
    rows = _block_rows(ny, n)
    block = np.empty((rows, ny)) if c is not None else None
    prod = np.empty((rows, ny))
    for i in range(0, n, rows):
        j = min(i + rows, n)
        t = out[i:j] if c is None else block[:j - i]
        pr = prod[:j - i]
        np.multiply(qd[i:j, None], Cf[i:j], out=t)
        np.multiply(qp[i:j, None], Cf[i + 1:j + 1], out=pr)
        t += pr
        lo = max(i, 1)  # row 0 has no face i - 1/2
        np.multiply(qm[lo:j, None], Cf[lo - 1:j - 1], out=pr[lo - i:])
        t[lo - i:] -= pr[lo - i:]
        r = np.arange(i, j)
        t[r - i, r] += diag[i:j]
        ru = r[r < n - 1]
        t[ru - i, ru + 1] += upper[ru]
        rl = r[r >= 1]
        t[rl - i, rl - 1] += lower[rl - 1]
        t /= A[i:j, None]
        if c is not None:
            np.multiply(t, c, out=t)
            _store_c_minus(out, C, t, i, j)


def c_minus(M: np.ndarray, C: np.ndarray, J: np.ndarray, c: float) -> None:
    """``M = C - c J`` for a dense ``J``, block of rows by block of rows (the same numbers)."""
    n = J.shape[0]
    rows = _block_rows(J.shape[1], n)
    block = np.empty((rows, J.shape[1]))
    for i in range(0, n, rows):
        j = min(i + rows, n)
        np.multiply(J[i:j], c, out=block[:j - i])
        _store_c_minus(M, C, block[:j - i], i, j)
