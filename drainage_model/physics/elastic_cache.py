"""In-process LRU cache of dense elastic influence matrices (pay only once per grid).

Building ``K`` (:func:`~drainage_model.physics.elastic_matrix.build_influence_matrix`) dominates the
set-up of a run: the ring-kernel quadrature of the half-space part and, for a layered coating,
the ``xi`` quadrature of the layer correction, O(N^2 n_xi). Parameter sweeps, work-precision
runs, FMU re-instantiations and rollbacks rebuild the same matrix over and over.

What the matrix depends on (elastic_matrix.py):

.. math::  K(r;\\,\\text{model}, E, \\nu, \\delta) = \\frac{1}{E^*}\\,
           \\bigl[K_{HS}(r) + K_{corr}(r;\\,\\nu, \\delta)\\bigr],
           \\qquad E^* = \\frac{E}{1-\\nu^2},

so ``E`` enters only through the scalar factor ``1/E*``. The cache stores the unit-modulus
matrix ``S = K E* = K_HS + K_corr`` under the key

    (sha256 of the node bytes, number of nodes, model, nu, delta)

(``nu`` and ``delta`` as exact float64 values; ``delta`` only for ``"layered"``; ``nu`` is not part
of the key of ``"half_space"``, whose ``S`` does not depend on it). A hit returns ``S / E*``,
the same floating-point operation as the builder's final ``K /= e_star``, so the result is
**bit-identical** to a fresh :func:`build_influence_matrix` (tested). The grid itself is also
stored and compared exactly on a hit (no reliance on the hash alone).

(Length scaling -- ``S(lambda r; lambda delta) = lambda S(r; delta)`` -- would let grids that differ
only by a factor share an entry, but not bit-identically, so the key stays on the exact nodes.)

Memory: entries are evicted least-recently-used beyond ``max_bytes`` (default 512 MB, or the
environment variable ``DRAINAGE_ELASTIC_CACHE_MB``; 0 disables caching). One 800-node matrix
is 5.1 MB. Returned arrays are read-only (``flags.writeable = False``): the solver applies
``K`` forward only and never modifies it. Thread-safe (one lock; a miss builds outside it).

Disk: below this LRU sits a per-machine disk cache of the same ``S``
(:mod:`~drainage_model.physics.elastic_disk_cache`: user cache directory, ``DRAINAGE_CACHE_DIR``
to move it, ``=off`` to disable). An in-process miss tries the disk before building, and a
build is written to disk; a disk hit counts as an in-process miss and a ``disk_hit`` (so the
LRU counters keep their meaning), and is bit-identical to a build as well.

Use :func:`cached_influence_matrix` in place of ``build_influence_matrix``; the scenario-level
choice of operator (with the thin-layer operator and the rigid zeros) is
:func:`drainage_model.physics.elastic_operator.elastic_matrix_for`.
"""

from __future__ import annotations

import hashlib
import math
import os
import threading
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from ..scenario.errors import ParameterError
from . import elastic_disk_cache as _disk
from .elastic_matrix import (
    DEFAULT_MAX_XI_POINTS,
    MODELS,
    _check_grid,
    _reduced_modulus,
    half_space_matrix,
    layer_correction_matrix,
)

__all__ = [
    "cached_influence_matrix",
    "cache_info",
    "clear_cache",
    "set_cache_limit",
    "CacheInfo",
]

_DEFAULT_MAX_BYTES = int(float(os.environ.get("DRAINAGE_ELASTIC_CACHE_MB", "512")) * 2**20)


@dataclass(frozen=True)
class CacheInfo:
    hits: int
    misses: int
    entries: int
    bytes: int
    max_bytes: int
    disk_hits: int = 0  # in-process misses served from the disk cache
    disk_writes: int = 0  # builds written to the disk cache


class _LRU:
    def __init__(self, max_bytes: int):
        self.max_bytes = int(max_bytes)
        self.data: OrderedDict[tuple, tuple[np.ndarray, np.ndarray]] = OrderedDict()
        self.nbytes = 0
        self.hits = 0
        self.misses = 0
        self.disk_hits = 0
        self.disk_writes = 0
        self.lock = threading.Lock()

    def get(self, key: tuple, r: np.ndarray) -> np.ndarray | None:
        with self.lock:
            item = self.data.get(key)
            if item is None or not np.array_equal(item[0], r):
                self.misses += 1
                return None
            self.data.move_to_end(key)
            self.hits += 1
            return item[1]

    def put(self, key: tuple, r: np.ndarray, S: np.ndarray) -> None:
        size = S.nbytes + r.nbytes
        with self.lock:
            if size > self.max_bytes:
                return
            old = self.data.pop(key, None)
            if old is not None:
                self.nbytes -= old[0].nbytes + old[1].nbytes
            self.data[key] = (r, S)
            self.nbytes += size
            self._evict()

    def _evict(self) -> None:
        while self.nbytes > self.max_bytes and self.data:
            _, (r, S) = self.data.popitem(last=False)
            self.nbytes -= r.nbytes + S.nbytes


_CACHE = _LRU(_DEFAULT_MAX_BYTES)


def _read_only(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


def _grid_key(r: np.ndarray) -> tuple[str, int]:
    return hashlib.sha256(np.ascontiguousarray(r, dtype=np.float64).tobytes()).hexdigest(), r.size


def _unit_modulus_matrix(r: np.ndarray, model: str, poisson_ratio: float,
                         thickness: float | None, max_xi_points: int) -> np.ndarray:
    """``S = K E*`` computed exactly as :func:`build_influence_matrix` does before ``/= E*``."""
    S = half_space_matrix(r)
    if model == "layered":
        S += layer_correction_matrix(r, poisson_ratio=poisson_ratio, thickness=thickness,
                                     max_xi_points=max_xi_points)
    return S


def cached_influence_matrix(r, *, model: str, youngs_modulus: float, poisson_ratio: float,
                            thickness: float | None = None,
                            max_xi_points: int = DEFAULT_MAX_XI_POINTS) -> np.ndarray:
    """Same value as :func:`~drainage_model.physics.elastic_matrix.build_influence_matrix` (bit for
    bit), served from the in-process cache when the same grid, model, ``nu`` and ``delta`` were
    built before. The returned array is read-only."""
    r = _check_grid(r)
    if model not in MODELS:
        raise ParameterError("coating.model", model, "{half_space, layered, rigid}",
                             valid_label="values")
    n = r.size
    if model == "rigid":
        return _read_only(np.zeros((n, n)))
    e_star = _reduced_modulus(youngs_modulus, poisson_ratio)
    if model == "layered":
        if thickness is None:
            raise ParameterError("coating.thickness", None, "(0, inf)",
                                 requirement="is required for the layered model")
        delta = float(thickness)
        if not (delta > 0.0 and math.isfinite(delta)):
            raise ParameterError("coating.thickness", thickness, "(0, inf)",
                                 requirement="must be > 0 m", unit="m")
        key = (*_grid_key(r), model, float(poisson_ratio), delta)
    else:
        delta = None
        key = (*_grid_key(r), model)
    S = _CACHE.get(key, r) if _CACHE.max_bytes > 0 else None
    if S is None:
        nu = float(poisson_ratio)
        S = _disk.load_unit_matrix(r, model, nu, delta, max_xi_points)
        if S is not None:
            with _CACHE.lock:
                _CACHE.disk_hits += 1
        else:
            S = _unit_modulus_matrix(r, model, nu, delta, max_xi_points)
            if _disk.store_unit_matrix(r, model, nu, delta, max_xi_points, S):
                with _CACHE.lock:
                    _CACHE.disk_writes += 1
        S.flags.writeable = False
        if _CACHE.max_bytes > 0:
            _CACHE.put(key, r.copy(), S)
    return _read_only(S / e_star)


def cache_info() -> CacheInfo:
    with _CACHE.lock:
        return CacheInfo(_CACHE.hits, _CACHE.misses, len(_CACHE.data), _CACHE.nbytes,
                         _CACHE.max_bytes, _CACHE.disk_hits, _CACHE.disk_writes)


def clear_cache() -> None:
    """Drop every in-process entry and reset the counters (the disk cache is left alone)."""
    with _CACHE.lock:
        _CACHE.data.clear()
        _CACHE.nbytes = 0
        _CACHE.hits = 0
        _CACHE.misses = 0
        _CACHE.disk_hits = 0
        _CACHE.disk_writes = 0


def set_cache_limit(max_bytes: int) -> None:
    """Set the memory bound (bytes; 0 disables caching) and evict down to it."""
    with _CACHE.lock:
        _CACHE.max_bytes = int(max_bytes)
        _CACHE._evict()
