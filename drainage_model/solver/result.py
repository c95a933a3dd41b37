"""What a run returns: the time series, profiles and statistics of one scenario (SI units).

Shared by every way of running a scenario (the stepping solver, the paper's Picard scheme, the
rigid scalar shortcut), so that they return the same :class:`Result`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .stepper import ContactEvent

__all__ = ["Profile", "Result", "output_times"]


@dataclass(frozen=True)
class Profile:
    """Radial profiles at one time (SI): gap h, pressure p, deformation w; and their shape."""

    time: float
    r: np.ndarray
    gap: np.ndarray
    pressure: np.ndarray
    deformation: np.ndarray
    shape_class: str
    dimple_radii: tuple[float, ...]


@dataclass
class Result:
    """Time series (arrays named like the CSV columns), profiles, statistics and scenario."""

    scenario: object
    time: np.ndarray
    central_gap: np.ndarray
    hydrodynamic_force: np.ndarray
    separation: np.ndarray
    spring_deflection: np.ndarray
    motor_position: np.ndarray
    minimum_gap: np.ndarray
    minimum_gap_radius: np.ndarray
    central_deformation: np.ndarray
    profiles: list[Profile]
    shape_class: str
    dimple_radii: tuple[float, ...]
    contact: ContactEvent | None
    stats: dict
    shape_classes: list[str] | None = None
    extra: dict = field(default_factory=dict)

    def column(self, name: str) -> np.ndarray:
        return getattr(self, name)


def output_times(end_time: float, interval: float) -> np.ndarray:
    """``k * interval`` for k = 0, 1, ... up to ``end_time`` (appended if not on the grid)."""
    n = int(math.floor(end_time / interval * (1 + 1e-12)))
    t = np.arange(n + 1) * interval
    if end_time - t[-1] > 1e-9 * interval:
        t = np.append(t, end_time)
    else:
        t[-1] = min(t[-1], end_time)
    return t
