"""A run's own error estimate: Richardson extrapolation in space *and* time against one
companion run on the nested grid of every second node at four times the time tolerance.

The discretisation error of the gap behaves as

.. math::  e \\approx a\\,\\Delta r^2 + b\\,\\mathrm{rtol}

(second order in the node spacing: the finite-volume Reynolds operator, the elastic quadrature
and the force rule on a smooth grid map; first order in the tolerance: the global error of an
error-per-step controlled BDF/NDF integrator, measured slope 0.97 per decade). A companion run
with ``2 dr`` and ``4 rtol`` has the error ``4 a dr^2 + 4 b rtol = 4 e``, so at the shared nodes

.. math::  e_N \\approx \\frac{h_N - h_{N/2}}{4 - 1}

estimates the *whole* error of the fine run, space and time together, without knowing how it
splits (Richardson 1911; Roache, *Verification and Validation in Computational Science and
Engineering*, 1998, ch. 5). Where the gap tolerance is held by ``atol`` instead of ``rtol``
the time error does not scale; ``ATOL_FLOOR_FACTOR * atol`` is added for it (measured floor:
0.2 atol).

The contact zone is where ``h <= min h + numerics.contact_zone_depth`` at that time (500 nm
by default, ``ZONE_DEPTH``): the region an interferometer images and the paper's profiles show.
"""

from __future__ import annotations

import math

import numpy as np

from ..scenario.parameters import DEFAULT_CONTACT_ZONE_DEPTH
from .result import ErrorEstimate, Result

__all__ = ["ATOL_FLOOR_FACTOR", "COMPANION_RTOL_FACTOR", "RICHARDSON_DIVISOR", "STEP_SAMPLES",
           "ZONE_DEPTH", "node_errors", "nodes_for", "richardson_estimate"]

#: The default contact zone: h <= min h + ZONE_DEPTH (m).
ZONE_DEPTH = DEFAULT_CONTACT_ZONE_DEPTH
#: The companion's time tolerance over the fine run's: the same factor 4 = 2^2 as the
#: squared node spacing, so that one divisor serves space and time.
COMPANION_RTOL_FACTOR = 4.0
#: 4 - 1: the companion's error is four times the fine run's.
RICHARDSON_DIVISOR = 3.0
#: The time error that does not scale with rtol (the atol floor), in units of atol.
ATOL_FLOOR_FACTOR = 2.0
#: A pair is compared at up to 2 x this many of the first run's accepted steps (the second
#: run evaluated there by its dense output), besides the output and profile times: the
#: samples follow the integrator (dense near a contact), not the output interval.
STEP_SAMPLES = 100


def _shared_nodes(r_fine: np.ndarray, r_coarse: np.ndarray) -> np.ndarray:
    """Indices of the companion's nodes in the fine grid (they must coincide exactly)."""
    idx = np.searchsorted(r_fine, r_coarse)
    idx = np.minimum(idx, r_fine.size - 1)
    if not np.array_equal(r_fine[idx], r_coarse):
        raise ValueError("the companion grid is not nested in the fine grid")
    return idx


def richardson_estimate(fine: Result, coarse: Result, *, r_fine: np.ndarray,
                        r_coarse: np.ndarray, atol: float, accuracy: float,
                        rtol: float = 0.0, companion_rtol: float = 0.0,
                        zone_depth: float = ZONE_DEPTH) -> ErrorEstimate:
    """Estimated largest errors of the fine run, from the companion run on a nested grid at
    ``COMPANION_RTOL_FACTOR`` times its tolerance.

    Both results must carry their nodal gaps (``run_protocol(..., keep_gaps=True)``); the
    comparison uses the sample times both runs reached (a contact ends a run early): the
    output and profile times and the samples of :func:`~.protocol_run.run_protocol` (one
    run's accepted steps, the other run evaluated there), so that it does not depend on the
    output interval. The contact zone is ``h <= min h + zone_depth`` at each time.
    ``samples`` of the estimate counts the times compared after t = 0; with none (the
    initial state is the same in both runs) nothing was compared and ``met`` is False.
    """
    idx = _shared_nodes(r_fine, r_coarse)
    t_cut, contact_err = _contact_window(fine, coarse)
    common, i_f, i_c = _common_samples(fine, coarse, t_cut)
    # t = 0 is the initial state, the same in both runs by construction: no comparison
    compared = int(np.count_nonzero(common > 0.0))
    floor = ATOL_FLOOR_FACTOR * atol
    Hf = fine.extra["gaps"][i_f]  # (times, N+1)
    on_shared = Hf[:, idx]
    err = np.abs(on_shared - coarse.extra["gaps"][i_c]) / RICHARDSON_DIVISOR + floor
    zone = on_shared <= Hf.min(axis=1, keepdims=True) + zone_depth
    profile = float(np.max(np.where(zone, err, 0.0)))
    # h(0) and min h at the same samples (node 0 is r = 0; both grids share it)
    Hc = coarse.extra["gaps"][i_c]
    central = float(np.max(np.abs(Hf[:, 0] - Hc[:, 0]))) / RICHARDSON_DIVISOR
    least = float(np.max(np.abs(Hf.min(axis=1) - Hc.min(axis=1)))) / RICHARDSON_DIVISOR

    # the force at the output times both runs have (it is not sampled)
    _, o_f, o_c = np.intersect1d(fine.time[fine.time <= t_cut], coarse.time[coarse.time <= t_cut],
                                 return_indices=True)
    a, b = fine.hydrodynamic_force[o_f], coarse.hydrodynamic_force[o_c]
    f_diff = float(np.max(np.abs(a - b))) / RICHARDSON_DIVISOR if a.size else 0.0
    f_max = float(np.max(np.abs(fine.hydrodynamic_force))) if fine.time.size else 0.0
    force = f_diff / f_max if f_max > 0 else 0.0
    return ErrorEstimate(central_gap=central + floor, minimum_gap=least + floor, profile=profile,
                         force=force, accuracy=float(accuracy),
                         met=bool(compared > 0 and profile <= accuracy),
                         method="richardson", companion_nodes=int(r_coarse.size),
                         rtol=float(rtol), companion_rtol=float(companion_rtol),
                         contact_time=contact_err, samples=compared)


def _common_samples(fine: Result, coarse: Result, t_cut: float):
    """``(times, fine rows, companion rows)`` of the sample times both runs reached up to
    ``t_cut``."""
    tf, tc = fine.extra["gap_times"], coarse.extra["gap_times"]
    common, i_f, i_c = np.intersect1d(tf[tf <= t_cut], tc[tc <= t_cut], return_indices=True)
    if common.size == 0:
        raise ValueError("the fine and the companion run share no sample time")
    return common, i_f, i_c


def node_errors(fine: Result, coarse: Result, *, r_fine: np.ndarray, r_coarse: np.ndarray,
                zone_depth: float = ZONE_DEPTH) -> np.ndarray:
    """The Richardson error of ``fine`` at each of the companion's nodes: the largest over
    the samples that :func:`richardson_estimate` compares, where the node is in that time's
    contact zone (0 where it never is): where the pair's error is."""
    idx = _shared_nodes(r_fine, r_coarse)
    _, i_f, i_c = _common_samples(fine, coarse, _contact_window(fine, coarse)[0])
    Hf = fine.extra["gaps"][i_f]
    on_shared = Hf[:, idx]
    err = np.abs(on_shared - coarse.extra["gaps"][i_c]) / RICHARDSON_DIVISOR
    zone = on_shared <= Hf.min(axis=1, keepdims=True) + zone_depth
    return np.max(np.where(zone, err, 0.0), axis=0)


#: Output times closer to a contact than this many times the two runs' difference in contact
#: time are left out of the gap estimate (:func:`_contact_window`).
CONTACT_WINDOW = 100.0


def _contact_window(fine: Result, coarse: Result) -> tuple[float, float | None]:
    """``(t_cut, contact-time error)``. Where both runs end at a contact, the film closes
    on a time scale that shrinks to zero (a snap-in closes it at a diverging speed), so just
    before it h(t) differs between the runs mostly by their difference in contact time
    ``dt_c``: that is estimated on its own (``dt_c/3``), and the gap estimate uses the times
    before ``min t_c - CONTACT_WINDOW dt_c`` (there the timing shifts h by ~1 % of itself)."""
    cf, cc = fine.contact, coarse.contact
    if cf is None or cc is None:
        return math.inf, None
    dt = abs(cf.time - cc.time)
    first = min(cf.time, cc.time)
    cut = first - CONTACT_WINDOW * dt
    shared = np.intersect1d(fine.extra["gap_times"], coarse.extra["gap_times"])
    if not np.any(shared <= cut):  # a run that soon ends at contact: all but the contact
        cut = float(np.max(shared[shared < first], initial=shared.min(initial=0.0)))
    return cut, dt / RICHARDSON_DIVISOR


def nodes_for(error: float, panels: int, target: float, *, lo: int, hi: int) -> int:
    """Even panel count at which an error ``error`` of a second-order scheme (measured with
    ``panels`` panels) drops to ``target``, clamped to ``[lo, hi]``."""
    if not (error > 0 and math.isfinite(error)):
        return lo
    n = panels * math.sqrt(error / target)
    n = int(math.ceil(n / 2.0)) * 2
    return max(lo, min(hi, n))
