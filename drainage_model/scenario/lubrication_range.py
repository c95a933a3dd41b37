"""Where the lubrication (thin-film) approximation serves: the gap-to-radius range of a run.

The model's Reynolds equation and paraboloid gap ``h0 + r^2/2R`` are the leading order of an
expansion in ``h/R``. Their error on the drag of a rigid sphere approaching a plane is known
exactly (Brenner 1961, Stokes flow in bispherical coordinates); its first terms are Cox &
Brenner's (1967, Chem. Eng. Sci. 22, 1753)::

    F_Stokes / F_lubrication = 1 + (h/R) (ln(R/h) / 5 + 0.971) + O((h/R)^2 ln(R/h))

(:func:`lubrication_error`; within 0.3 % of Brenner's exact series up to h/R = 0.1, see
docs/verification/lubrication_range.md). The relative error is 1.9 % at h/R = 0.01, 7.9 % at
0.05 and 14.6 % at 0.1.

* ``h0 / R <= LUBRICATION_GAP_TO_RADIUS`` (1 %): within the paper's use (error <= 2 %), silent.
* ``LUBRICATION_GAP_TO_RADIUS < h0 / R <= MAX_GAP_TO_RADIUS`` (10 %): the model still serves
  (a colloidal-probe AFM approach, R = 10 um, h0 = 500 nm, is h0/R = 0.05): a
  :class:`~drainage_model.scenario.errors.PlausibilityWarning` gives the estimated error.
* ``h0 / R > MAX_GAP_TO_RADIUS``: refused by :class:`~drainage_model.scenario.parameters.
  Scenario`. There the error is above 15 %, and the film's pressure spreads over
  ``r ~ sqrt(2 R h0) >= 0.45 R``: a domain that holds it (a few times that) no longer fits
  under the paraboloid (``r_max <= R``). The bound also catches unit slips ("1974 um" for
  "1974 nm" under the paper's 19.1 mm sphere is h0/R = 0.103).

A run whose gap grows past the 1 % bound (a retraction, a free sphere pulled away) gets a
:class:`~drainage_model.scenario.errors.RunWarning` (:func:`gap_range_message`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["LUBRICATION_GAP_TO_RADIUS", "MAX_GAP_TO_RADIUS", "gap_range_message",
           "initial_gap_message", "length_text", "lubrication_error"]

#: Up to this h/R the lubrication error is at most 1.9 % (:func:`lubrication_error`): no note.
LUBRICATION_GAP_TO_RADIUS = 0.01
#: Above this h0/R (lubrication error > 15 %, pressure zone ~0.45 R) a scenario is refused.
MAX_GAP_TO_RADIUS = 0.1
#: Cox & Brenner's (1967) O(h/R) coefficient of the sphere-plane drag correction.
_COX_BRENNER_CONSTANT = 0.971


def lubrication_error(gap_to_radius: float) -> float:
    """Relative error of the lubrication drag at ``h/R`` (Cox & Brenner 1967, first order:
    ``(h/R) (ln(R/h)/5 + 0.971)``); 0 for ``h/R <= 0``."""
    x = float(gap_to_radius)
    if not x > 0.0:
        return 0.0
    return x * (math.log(1.0 / x) / 5.0 + _COX_BRENNER_CONSTANT)


def length_text(x: float) -> str:
    """A length in the user unit that suits its size (nm, µm, mm or m)."""
    from .units import format_quantity  # units stays off the import path of parameters

    for unit, factor in (("nm", 1e-9), ("um", 1e-6), ("mm", 1e-3)):
        if abs(x) < 1000 * factor:
            return format_quantity(x, unit)
    return format_quantity(x, "m")


def _percent(x: float) -> str:
    return f"{100.0 * x:.2g} %"


def initial_gap_message(scenario: Any) -> str | None:
    """The warning text for a start gap ``h0`` above ``LUBRICATION_GAP_TO_RADIUS * R`` (the
    estimated lubrication error), ``None`` within it."""
    R = float(scenario.geometry.sphere_radius)
    h0 = float(scenario.apparatus.initial_gap)
    ratio = h0 / R
    if ratio <= LUBRICATION_GAP_TO_RADIUS:
        return None
    return (f"apparatus.initial_gap = {length_text(h0)} is {ratio:.3g} geometry.sphere_radius "
            f"(above {LUBRICATION_GAP_TO_RADIUS:g} R): the lubrication approximation's force "
            f"error is about {_percent(lubrication_error(ratio))} at the start (O(h/R), Cox & "
            f"Brenner 1967), falling as the gap closes; scenarios above "
            f"{MAX_GAP_TO_RADIUS:g} R are refused")


def gap_range_message(scenario: Any, time: np.ndarray, gap: np.ndarray) -> str | None:
    """The warning text for a run whose central gap grew above ``LUBRICATION_GAP_TO_RADIUS * R``
    and above its start (a retraction, a free sphere pulled away): when it left the range and
    the estimated error at its largest; ``None`` otherwise. A start above the bound is
    :func:`initial_gap_message`'s (said once, before the run)."""
    R = float(scenario.geometry.sphere_radius)
    gap = np.asarray(gap, dtype=float)
    time = np.asarray(time, dtype=float)
    if gap.size == 0:
        return None
    limit = max(LUBRICATION_GAP_TO_RADIUS * R, float(gap[0]))
    beyond = np.flatnonzero(gap > limit)
    if beyond.size == 0:
        return None
    i = int(beyond[0])
    top = float(np.max(gap))
    ratio = top / R
    serves = ("" if ratio <= MAX_GAP_TO_RADIUS else
              f"; above {MAX_GAP_TO_RADIUS:g} R the model no longer serves (thin-film "
              "pressure spreads to the sphere's size): read the later rows as qualitative")
    return (f"the central gap left the lubrication range (h <= {LUBRICATION_GAP_TO_RADIUS:g} R "
            f"= {length_text(LUBRICATION_GAP_TO_RADIUS * R)}) by t = {float(time[i]):.6g} s "
            f"and reached {length_text(top)} = {ratio:.3g} R: the lubrication force error there is "
            f"about {_percent(lubrication_error(ratio))} (O(h/R)){serves}")
