"""Contact events the driver locates between steps: the film closing, snapping shut, collapsing.

* contact: ``min h`` reaches the model's contact gap inside a step, found by Brent's method on
  the step's interpolant (:func:`locate_contact`), or on a prescribed, oscillating gap
  (:func:`prescribed_contact`);
* snap: an attractive surface force pulls the film shut faster than any step can follow (the
  steps collapse below :data:`SNAP_GAP` where ``Pi < 0``);
* collapse: the steps collapse on a film closing below a molecular diameter
  (:data:`~drainage_model.solver.film_model.VDW_CONTACT_GAP`) with the run to stop at contact.

The contact gap itself: ``min h = 0``; without a shifted plane the continuous film never
closes (the drag diverges), so a gap within ``atol`` of zero is contact; the 9-3 law's
adhesive contact at ``3^(1/6) z0``; a bare van der Waals attraction at ``VDW_CONTACT_GAP``.
"""

from __future__ import annotations

import math

import numpy as np

from ..physics.root_finding import brentq  # not scipy.optimize: its import is slow
from .errors import DrainageSolverError
from .film_model import VDW_CONTACT_GAP
from .result import ContactEvent

#: Least film (m) below which a collapse of the steps under an attractive surface force is
#: taken as the film snapping shut (a contact event of kind "snap") rather than a failure.
SNAP_GAP = 1e-9


def contact_gap_of(model, scenario, atol: float) -> tuple[float, str]:
    """``(contact gap (m), kind)`` of the model (module doc)."""
    contact_gap = 0.0 if model.hs > 0 else atol
    kind = "closed"
    sf = getattr(scenario, "surface_forces", None)
    z0 = getattr(sf, "equilibrium_gap", None) if model.surface is not None else None
    if z0 is not None and 3.0 ** (1.0 / 6.0) * z0 > contact_gap:
        # 9-3 law: adhesive contact once the film is inside the strongest attraction,
        # h <= 3^(1/6) z0 (where the 9-3 Pi is most negative)
        contact_gap = 3.0 ** (1.0 / 6.0) * z0
        kind = "adhesive"
    elif model.surface is not None and z0 is None and sf.hamaker_constant > 0:
        # the bare -A/(6 pi h^3) attraction closes the film in finite time at infinite
        # speed: contact is declared at VDW_CONTACT_GAP (below a molecular diameter)
        contact_gap = max(contact_gap, VDW_CONTACT_GAP)
    return contact_gap, kind


def locate_contact(model, contact_gap: float, kind: str, t_old: float, t_new: float,
                   p_new: np.ndarray, interp):
    """If min h fell to ``contact_gap`` within the step, find the first such time on the
    step's interpolant ``interp(t) -> p`` and return ``(t_c, p_c, ContactEvent)``; else
    ``None``."""
    if np.min(model.gap(t_new, p_new)) > contact_gap:
        return None

    def g(t: float) -> float:
        return float(np.min(model.gap(t, interp(t)))) - contact_gap

    t_c = t_new if g(t_old) <= 0 else brentq(g, t_old, t_new, xtol=1e-14 * max(1, t_new))
    p_c = interp(t_c)
    i = int(np.argmin(model.gap(t_c, p_c)))
    return t_c, p_c, ContactEvent(time=t_c, radius=float(model.grid.r[i]), kind=kind)


def snapped(model, t: float, y: np.ndarray) -> bool:
    """True when the steps collapsed because an attractive surface force is pulling the
    film shut: the least film is below :data:`SNAP_GAP` where Pi < 0. A film under a
    bare vdW law (or any attraction that outgrows the coating's stiffness) jumps to
    contact in finite time at a diverging speed, which no step control can follow."""
    if model.surface is None:
        return False
    h = model.gap(t, y)
    i = int(np.argmin(h))
    return bool(h[i] < SNAP_GAP and model.surface(h[i:i + 1])[0][0] < 0.0)


def collapsed(model, t: float, y: np.ndarray) -> bool:
    """True when the film is closing below :data:`VDW_CONTACT_GAP` (a molecular diameter):
    without a shifted plane the pressure needed to squeeze a stiff coating's film (or a
    Navier-slip film, whose drag stays finite) diverges as h -> 0, and the film reaches
    h ~ 0.01 nm at a diverging speed before the contact criterion h <= atol."""
    return bool(np.min(model.gap(t, y)) < VDW_CONTACT_GAP)


def closed_contact(model, t: float, y: np.ndarray) -> ContactEvent:
    """A contact of kind ``"closed"`` at ``t`` (the last accepted step; its step size had
    fallen to ~1e-13 s, so the time is that exact), where the film is thinnest."""
    i = int(np.argmin(model.gap(t, y)))
    return ContactEvent(time=t, radius=float(model.grid.r[i]), kind="closed")


def snap_contact(model, t: float, y: np.ndarray, on_contact: str) -> ContactEvent:
    """The film snapped shut at ``t``: a contact of kind ``"snap"``. With ``on_contact =
    "continue"`` the run cannot go on: that is an error saying so."""
    h = model.gap(t, y)
    i = int(np.argmin(h))
    if on_contact != "stop":
        raise DrainageSolverError(
            f"the film snapped shut at t = {t:.9g} s, r = {model.grid.r[i] * 1e6:.4g} um "
            f"(least film {h[i] * 1e9:.3g} nm under an attractive surface force): a jump to "
            "contact cannot be continued (numerics.on_contact = 'continue'); regularise "
            "the attraction with surface_forces.equilibrium_gap, or stop at contact")
    return ContactEvent(time=t, radius=float(model.grid.r[i]), kind="snap")


def prescribed_contact(model, contact_gap: float, t: float, t_end: float) -> float:
    """First time in ``[t, t_end]`` at which a prescribed, oscillating gap
    ``h0 - X_m(t)`` reaches ``contact_gap`` (sampled at 1/64 of the period, then Brent)."""
    period = 2.0 * math.pi / model.drive.oscillation[1]

    def g(s: float) -> float:
        return model.h0 - model.drive.position(s) - contact_gap

    n = max(2, int(math.ceil((t_end - t) / (period / 64.0))) + 1)
    ts = np.linspace(t, t_end, n)
    for a, b in zip(ts[:-1], ts[1:], strict=True):
        if g(a) <= 0.0:
            return float(a)
        if g(b) <= 0.0:
            return brentq(g, float(a), float(b), xtol=1e-14 * max(1.0, float(b)))
    return math.inf
