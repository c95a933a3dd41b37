"""Events of a free sphere's impact: turning point, apparent contact, exit and restitution.

A sphere with inertia (``apparatus.mass > 0``) approaches at ``U = -dD/dt`` (positive =
approach), ``D = h0 - Y`` the undeformed central separation (negative while the sphere's
rigid-body position lies inside the undeformed coating, the "apparent contact" of an
elastohydrodynamic bounce; Davis, Serayssol & Hinch, J. Fluid Mech. 163, 479 (1986)). The
tracker finds, on each step's interpolating polynomial, the turning point (U = 0: the least
separation), the interval with D < 0 (the contact time, the dry-Hertz definition) and the
return to the starting separation D0 on the way out, where the coefficient of restitution
``e = -U_exit / U0`` is measured. A lubricated sphere leaves with a speed that keeps falling
as ``dU = (6 pi eta R^2/m) ln(D2/D1)`` (the film sucks it back), so ``e`` is only defined at a
stated gap: here the starting one.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..physics.root_finding import brentq

__all__ = ["Rebound", "ReboundTracker"]

_FIELDS = ("turning_time", "least_separation", "minimum_gap", "contact_start", "contact_end",
           "exit_time", "exit_velocity")


@dataclass(frozen=True)
class Rebound:
    """A free sphere's impact (SI; NaN where the run did not get there): ``turning_time``
    (U = 0), ``least_separation`` D there, ``minimum_gap`` (least film thickness at the step
    ends), ``contact_time`` (how long D < 0), ``exit_velocity`` (U at D = D0 on the way out,
    < 0) and ``restitution`` ``-U_exit / U0``."""

    turning_time: float
    least_separation: float
    minimum_gap: float
    contact_start: float
    contact_end: float
    exit_time: float
    exit_velocity: float
    initial_velocity: float

    @property
    def rebounded(self) -> bool:
        return math.isfinite(self.turning_time)

    @property
    def contact_time(self) -> float:
        return self.contact_end - self.contact_start

    @property
    def restitution(self) -> float:
        if not math.isfinite(self.exit_velocity) or self.initial_velocity <= 0:
            return math.nan
        return -self.exit_velocity / self.initial_velocity


class ReboundTracker:
    """Finds the events of :class:`Rebound` step by step (state: seven floats)."""

    def __init__(self, h0: float, initial_velocity: float = 0.0):
        self.h0 = float(h0)
        self.u0 = float(initial_velocity)
        self.values = np.full(len(_FIELDS), math.nan)

    def as_array(self) -> np.ndarray:
        return self.values.copy()

    def load(self, values: np.ndarray) -> None:
        self.values = np.array(values, dtype=float)

    def result(self) -> Rebound:
        return Rebound(*(float(v) for v in self.values), initial_velocity=self.u0)

    def _set(self, name: str, value: float) -> None:
        self.values[_FIELDS.index(name)] = value

    def _get(self, name: str) -> float:
        return float(self.values[_FIELDS.index(name)])

    def update(self, t_old: float, t_new: float, yu: Callable[[float], np.ndarray],
               min_film: float) -> None:
        """One accepted step ``[t_old, t_new]``; ``yu(t)`` gives ``(Y, U)`` on its polynomial,
        ``min_film`` the least film thickness at ``t_new``."""
        if t_new <= t_old:
            return
        m = self._get("minimum_gap")
        if not min_film >= m:  # NaN-safe min
            self._set("minimum_gap", min_film)
        y0, u0 = yu(t_old)
        y1, u1 = yu(t_new)
        xtol = 1e-13 * max(1.0, abs(t_new))
        if math.isnan(self._get("turning_time")) and u0 > 0 >= u1:
            tt = brentq(lambda t: float(yu(t)[1]), t_old, t_new, xtol=xtol)
            self._set("turning_time", tt)
            self._set("least_separation", self.h0 - float(yu(tt)[0]))
        # D = h0 - Y crosses 0: apparent contact begins (Y rises through h0) or ends
        if math.isnan(self._get("contact_start")) and y0 < self.h0 <= y1:
            self._set("contact_start", brentq(lambda t: float(yu(t)[0]) - self.h0,
                                              t_old, t_new, xtol=xtol))
        elif (math.isfinite(self._get("contact_start")) and math.isnan(self._get("contact_end"))
              and y0 >= self.h0 > y1):
            self._set("contact_end", brentq(lambda t: float(yu(t)[0]) - self.h0,
                                            t_old, t_new, xtol=xtol))
        # back at the starting separation (Y = 0) on the way out
        if (math.isfinite(self._get("turning_time")) and math.isnan(self._get("exit_time"))
                and y0 > 0 >= y1):
            te = brentq(lambda t: float(yu(t)[0]), t_old, t_new, xtol=xtol)
            self._set("exit_time", te)
            self._set("exit_velocity", float(yu(te)[1]))
