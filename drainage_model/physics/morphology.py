"""Shape of a gap profile h(r): convex, dimple, or wimple (double dimple).

Along a radius, a profile is

* ``"convex"`` when its only minimum is at the centre (the undeformed sphere's shape);
* ``"dimple"`` when the centre is a local maximum and there is one off-centre minimum (the rim:
  fluid trapped at the centre, Fig. 2 case IV);
* ``"wimple"`` when there are two minima along the radius (Fig. 2 case II, Fig. 3a: the outer,
  primary dimple appears first, then the central one).

Extrema shallower than ``min_depth`` (m) are ignored, so that round-off does not create shapes.
The dimple radii are the radii of the off-centre minima, innermost first.

The two radii of a wimple (the paper's Fig. 3a; the names of :mod:`drainage_model.science.figures`
and the README): ``r_d1``, the *primary* (outer) dimple radius, is the radius of the outermost
off-centre minimum (the outer trough; the rim of a dimple); ``r_d2``, the *secondary* (inner)
dimple radius, is the radius of the ridge that bounds the central depression of a wimple whose
centre is a minimum (the innermost off-centre maximum). A wimple with two off-centre minima has
no such ridge; its inner dimple radius is then the inner minimum. Radii are grid-node radii.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Morphology:
    """Shape class, the radii of the minima (centre included) and of the off-centre minima
    (``dimple_radii``), the largest swing ``depth`` (m) and the off-centre maxima radii."""

    shape_class: str
    minima_radii: tuple[float, ...]
    dimple_radii: tuple[float, ...]
    depth: float  # largest swing between neighbouring extrema (m): the dimple amplitude
    maxima_radii: tuple[float, ...] = ()  # off-centre local maxima (ridges), innermost first

    @property
    def primary_radius(self) -> float | None:
        """``r_d1``: the outermost off-centre minimum (``None`` if convex)."""
        return self.dimple_radii[-1] if self.dimple_radii else None

    @property
    def secondary_radius(self) -> float | None:
        """``r_d2`` of a wimple: the ridge around a central minimum, or else the inner of two
        off-centre minima; ``None`` unless the shape is a wimple."""
        if self.shape_class != "wimple":
            return None
        if self.minima_radii and self.minima_radii[0] == 0.0 and self.maxima_radii:
            return self.maxima_radii[0]
        return self.dimple_radii[0] if len(self.dimple_radii) >= 2 else None


def classify_profile(r: np.ndarray, h: np.ndarray, min_depth: float = 1e-12) -> Morphology:
    """Local minima of ``h(r)`` (centre included) with a prominence above ``min_depth``."""
    r = np.asarray(r, dtype=float)
    h = np.asarray(h, dtype=float)
    # Walk the profile keeping alternating minima/maxima whose swings exceed min_depth
    # (a hysteresis filter: removes plateaus and round-off wiggles).
    ext_idx = [0]
    ext_kind = []  # "min" or "max" for ext_idx entries once known
    direction = 0  # +1 rising, -1 falling
    cand = 0
    for i in range(1, h.size):
        if direction >= 0:
            if h[i] > h[cand]:
                cand = i
                if direction == 0 and h[cand] - h[0] > min_depth:
                    direction = 1
                    ext_kind.append("min")
            elif h[cand] - h[i] > min_depth:
                if direction == 0:
                    ext_kind.append("max")
                else:
                    ext_idx.append(cand)
                    ext_kind.append("max")
                direction = -1
                cand = i
        if direction == -1:
            if h[i] < h[cand]:
                cand = i
            elif h[i] - h[cand] > min_depth:
                ext_idx.append(cand)
                ext_kind.append("min")
                direction = 1
                cand = i
    minima = [ext_idx[k] for k in range(len(ext_kind)) if ext_kind[k] == "min"]
    maxima_r = tuple(float(r[ext_idx[k]]) for k in range(len(ext_kind))
                     if ext_kind[k] == "max" and ext_idx[k] > 0)
    depth = 0.0
    for k in range(len(ext_kind) - 1):
        depth = max(depth, abs(float(h[ext_idx[k + 1]] - h[ext_idx[k]])))
    if not minima:
        minima = [int(np.argmin(h))]
    minima_r = tuple(float(r[i]) for i in minima)
    dimple_r = tuple(x for x in minima_r if x > 0.0)
    if len(minima) >= 2:
        shape = "wimple"
    elif dimple_r:
        shape = "dimple"
    else:
        shape = "convex"
    return Morphology(shape, minima_r, dimple_r, depth, maxima_r)
