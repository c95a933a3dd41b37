"""A run's own error estimate: Richardson extrapolation against a companion run on the nested
grid of every second node, plus the time-discretisation bound of the stepper's tolerance.

Space. The finite-volume Reynolds operator, the elastic quadrature and the force rule are all
second order in the node spacing on a smooth grid map, so with ``h_N`` the fine and ``h_{N/2}``
the companion solution at the shared nodes,

.. math::  e_{space} \\approx \\frac{h_N - h_{N/2}}{2^2 - 1}

(Richardson 1911; Roache, *Verification and Validation in Computational Science and
Engineering*, 1998, ch. 5). Both runs share the time tolerance, so their time errors largely
cancel in the difference.

Time. The stepper controls the local error of the gap to ``rtol (h + h_s) + atol``; measured on
the paper's scenes (benchmarks/work_precision.py) the global error of h in the contact zone
stays within ``1.2-2.2 rtol (h + h_s)`` down to the ``atol`` floor, so the bound
``TIME_ERROR_FACTOR (rtol (h + h_s) + atol)`` is added pointwise.

The contact zone is where ``h <= min h + 500 nm`` at that time (``ZONE_DEPTH``): the region an
interferometer images and the paper's profiles show.
"""

from __future__ import annotations

import math

import numpy as np

from .result import ErrorEstimate, Result

__all__ = ["RICHARDSON_DIVISOR", "TIME_ERROR_FACTOR", "ZONE_DEPTH", "nodes_for",
           "richardson_estimate", "time_error_bound"]

#: The contact zone: h <= min h + ZONE_DEPTH (m).
ZONE_DEPTH = 500e-9
#: 2^p - 1 for the second-order space discretisation (p = 2) and a grid-spacing ratio of 2.
RICHARDSON_DIVISOR = 3.0
#: Global time error of h per unit of the local tolerance rtol (h + h_s) + atol (measured
#: 1.2-2.2 on the paper's scenes for rtol >= 1e-5; see the module docstring).
TIME_ERROR_FACTOR = 2.0


def time_error_bound(h_plus_hs: np.ndarray | float, rtol: float, atol: float):
    """Bound of the time-discretisation error of the gap (m) at film thickness ``h + h_s``."""
    return TIME_ERROR_FACTOR * (rtol * np.maximum(h_plus_hs, 0.0) + atol)


def _shared_nodes(r_fine: np.ndarray, r_coarse: np.ndarray) -> np.ndarray:
    """Indices of the companion's nodes in the fine grid (they must coincide exactly)."""
    idx = np.searchsorted(r_fine, r_coarse)
    idx = np.minimum(idx, r_fine.size - 1)
    if not np.array_equal(r_fine[idx], r_coarse):
        raise ValueError("the companion grid is not nested in the fine grid")
    return idx


def richardson_estimate(fine: Result, coarse: Result, *, r_fine: np.ndarray,
                        r_coarse: np.ndarray, rtol: float, atol: float, shifted_plane: float,
                        accuracy: float) -> ErrorEstimate:
    """Estimated largest errors of the fine run, from the companion run on a nested grid.

    Both results must carry their nodal gaps (``run_protocol(..., keep_gaps=True)``); the
    comparison uses the times both runs reached (a contact ends a run early).
    """
    idx = _shared_nodes(r_fine, r_coarse)
    tf, tc = fine.extra["gap_times"], coarse.extra["gap_times"]
    common, i_f, i_c = np.intersect1d(tf, tc, return_indices=True)
    if common.size == 0:
        raise ValueError("the fine and the companion run share no output time")
    Hf = fine.extra["gaps"][i_f]  # (times, N+1)
    Hc = coarse.extra["gaps"][i_c]
    on_shared = Hf[:, idx]
    space = np.abs(on_shared - Hc) / RICHARDSON_DIVISOR
    time = time_error_bound(on_shared + shifted_plane, rtol, atol)
    zone = on_shared <= Hf.min(axis=1, keepdims=True) + ZONE_DEPTH
    total = np.where(zone, space + time, 0.0)
    k, j = np.unravel_index(int(np.argmax(total)), total.shape)
    profile = float(total[k, j])

    # scalar series at the output times both runs have
    t_out, o_f, o_c = np.intersect1d(fine.time, coarse.time, return_indices=True)
    h0f, h0c = fine.central_gap[o_f], coarse.central_gap[o_c]
    central = float(np.max(np.abs(h0f - h0c) / RICHARDSON_DIVISOR
                           + time_error_bound(h0f + shifted_plane, rtol, atol)))
    hmf, hmc = fine.minimum_gap[o_f], coarse.minimum_gap[o_c]
    minimum = float(np.max(np.abs(hmf - hmc) / RICHARDSON_DIVISOR
                           + time_error_bound(hmf + shifted_plane, rtol, atol)))
    Ff, Fc = fine.hydrodynamic_force[o_f], coarse.hydrodynamic_force[o_c]
    f_max = float(np.max(np.abs(fine.hydrodynamic_force))) if fine.time.size else 0.0
    if f_max > 0:
        force = float(np.max(np.abs(Ff - Fc)) / RICHARDSON_DIVISOR / f_max
                      + TIME_ERROR_FACTOR * max(rtol, 1e-6))
    else:
        force = 0.0
    return ErrorEstimate(central_gap=central, minimum_gap=minimum, profile=profile,
                         force=force, space=float(space[k, j]), time=float(time[k, j]),
                         accuracy=float(accuracy), met=bool(profile <= accuracy),
                         method="richardson", companion_nodes=int(r_coarse.size))


def nodes_for(space_error: float, panels: int, target: float, *, lo: int, hi: int) -> int:
    """Even panel count at which a second-order space error ``space_error`` (measured with
    ``panels`` panels) drops to ``target``, clamped to ``[lo, hi]``."""
    if not (space_error > 0 and math.isfinite(space_error)):
        return lo
    n = panels * math.sqrt(space_error / target)
    n = int(math.ceil(n / 2.0)) * 2
    return max(lo, min(hi, n))
