"""Keep BLAS/LAPACK single-threaded for the solver's small dense algebra.

On 2-core machines a threaded OpenBLAS made the N ~ 200 LU factorisations of the Newton matrix
up to 45x slower (measured). scipy loads its own OpenBLAS with its LAPACK wrapper, so the limit
is applied after that is loaded (:mod:`.lapack`; every other scipy BLAS user links the same
library). Set the
environment variable ``DRAINAGE_BLAS_THREADS`` (e.g. to 2) to choose another count, or to
``0`` to leave the process's BLAS alone.
"""

from __future__ import annotations

import os
from functools import lru_cache

from . import lapack  # noqa: F401  (load scipy's BLAS before limiting it)


@lru_cache(maxsize=1)
def limit_blas_threads() -> int:
    """Apply the thread limit once per process; return the limit in force (0 = untouched)."""
    n = int(os.environ.get("DRAINAGE_BLAS_THREADS", "1"))
    if n > 0:
        from threadpoolctl import threadpool_limits

        threadpool_limits(limits=n, user_api="blas")
    return n
