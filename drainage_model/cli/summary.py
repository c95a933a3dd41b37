"""The summary ``drainage run`` prints: a run's result in user units."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from ..scenario.parameters import Scenario
from ..scenario.units import format_quantity

#: How ``drainage run`` names an estimate that is not a Richardson pair.
_ESTIMATE_METHODS = {
    "exact_rigid_ode": "rigid wall: the exact ODE (scalar; two-state for a free sphere)",
    "rigid_first_order": "rigid-wall ODE: the coating's deformation is below the accuracy "
                         "(first-order bound)",
}


def _fmt_radii(radii: Sequence[float]) -> str:
    if not radii:
        return "none"
    return ", ".join(format_quantity(r, "um") for r in radii)


def _fmt_dimple_radii(result: Any) -> str:
    """The dimple radii; a wimple's two with their names (the paper's Fig. 3a): r_d1, the
    outer (primary) dimple radius, and r_d2, the inner (secondary) one (see
    :mod:`drainage_model.physics.morphology`)."""
    radii = tuple(result.dimple_radii)
    inner = getattr(result, "secondary_radius", None)
    if result.shape_class == "wimple" and radii and inner is not None:
        return (f"r_d1 = {format_quantity(radii[-1], 'um')} (outer), "
                f"r_d2 = {format_quantity(inner, 'um')} (inner)")
    return _fmt_radii(radii)


def _fmt_rebound(rb: Any) -> str:
    """A free sphere's impact: turning point, apparent contact, exit and restitution."""
    if not rb.rebounded:
        return "none: the sphere did not turn within the run"
    parts = [f"turned at t = {format_quantity(rb.turning_time, 'ms')}, D = "
             f"{format_quantity(rb.least_separation, 'nm')}",
             f"least film {format_quantity(rb.minimum_gap, 'nm')}"]
    if math.isfinite(rb.contact_time):
        parts.append(f"apparent contact (D < 0) {format_quantity(rb.contact_time, 'ms')}")
    if math.isfinite(rb.restitution):
        parts.append(f"restitution {rb.restitution:.4g} (at the starting gap)")
    else:
        parts.append("not back at the starting gap by the end (no restitution)")
    return ", ".join(parts)


def groups(s: Scenario):
    """The scenario's dimensionless groups at its motor's speed (a recorded trajectory's
    fastest segment: the file is read here, not by Scenario)."""
    if s.protocol.trajectory is not None:
        from ..scenario.motor_program import motor_program_for

        speed = max(abs(float(v)) for v in motor_program_for(s.protocol).velocities)
        return s.dimensionless(speed=speed)
    return s.dimensionless()


def _describe_scenario(s: Scenario) -> str:
    d = groups(s)
    parts = [f"{s.coating.model} coating"]
    for label, value in (("T", d.T), ("kappa", d.kappa), ("beta", d.beta),
                         ("hs/h0", d.hs_hat)):
        if value is not None:
            parts.append(f"{label} = {value:.4g}")
    return f"scenario {s.name!r}: " + ", ".join(parts)


def format_summary(result: Any) -> str:
    """Multi-line summary of a :class:`~drainage_model.solver.simulation.Result` in user units."""
    s = result.scenario
    rows: list[tuple[str, str]] = []
    est = getattr(result, "error_estimate", None)

    def pm(value: float, unit: str, error: float | None) -> str:
        """``value ± error`` in one unit (the estimate of the largest error over the run)."""
        text = format_quantity(value, unit)
        return text if error is None else f"{text} ± {format_quantity(error, unit, digits=2)}"

    if len(result.time):
        i = -1
        f_err = None
        if est is not None and len(result.hydrodynamic_force):
            f_err = est.force * max(abs(float(f)) for f in result.hydrodynamic_force)
        rows += [
            ("final time", format_quantity(result.time[i], "s")),
            ("central gap", pm(result.central_gap[i], "nm",
                               None if est is None else est.central_gap)),
            ("hydrodynamic force", pm(result.hydrodynamic_force[i], "mN", f_err)),
        ]
        series = getattr(result, "series", None) or {}
        if "surface_force" in series:
            rows += [("surface force", format_quantity(series["surface_force"][i], "mN")
                      + " (the spring reads "
                      + format_quantity(result.hydrodynamic_force[i] + series["surface_force"][i],
                                        "mN") + ")")]
        rows += [
            ("minimum gap", pm(result.minimum_gap[i], "nm",
                               None if est is None else est.minimum_gap)
             + f" at r = {format_quantity(result.minimum_gap_radius[i], 'um')}"),
        ]
        if "sphere_velocity" in series:
            rows.append(("sphere velocity", format_quantity(series["sphere_velocity"][i],
                                                            "um/s")))
    rows.append(("shape", str(result.shape_class)))
    rows.append(("dimple radii", _fmt_dimple_radii(result)))
    contact = result.contact
    kind = getattr(contact, "kind", "closed")
    kind = "" if kind == "closed" else f" ({kind})"
    dt_contact = None if est is None else getattr(est, "contact_time", None)
    when = "" if contact is None else format_quantity(contact.time, "s")
    if contact is not None and dt_contact is not None:
        when += f" ± {format_quantity(dt_contact, 's', digits=2)}"
    rows.append(("contact", "none" if contact is None else
                 f"at t = {when}, r = {format_quantity(contact.radius, 'um')}{kind}"))
    rebound = getattr(result, "rebound", None)
    if rebound is not None:
        rows.append(("rebound", _fmt_rebound(rebound)))
    if s is not None and getattr(s, "surface_forces", None) is not None \
            and s.surface_forces.active:
        from ..physics.surface_forces import disjoining_pressure_for

        for text in disjoining_pressure_for(s).summary():
            rows.append(("surface forces", text))
    clamped = (getattr(result, "extra", None) or {}).get("clamped_gap")
    if clamped is not None:
        rows.append(("note", f"gaps below 0 at contact (down to "
                             f"{format_quantity(clamped, 'nm')}, rounding) are reported as 0"))
    stats = dict(result.stats or {})
    if est is not None:
        numerics = (f"{stats['radial_nodes']} nodes, rtol {stats['rtol']:.2g}"
                    if "radial_nodes" in stats and "rtol" in stats
                    else _ESTIMATE_METHODS.get(est.method, est.method))
        asked = f"{format_quantity(est.accuracy, 'nm', digits=2)} asked, "
        if getattr(est, "compared", True):
            verdict = "met" if est.met else "NOT met"
            rows.append(("accuracy", f"{asked}{verdict}: profile error <= "
                                     f"{format_quantity(est.profile, 'nm', digits=2)} in the "
                                     f"contact zone ({numerics})"))
        else:
            rows.append(("accuracy", f"{asked}not estimated: the run and its companion "
                                     f"share no sample after t = 0 ({numerics})"))
    if "wall_time" in stats:
        rows.append(("wall time", f"{stats['wall_time']:.3g} s"))
    solver = []
    if stats.get("method") == "rigid_scalar":  # no time steps of the PDE solver
        solver.append(f"scalar ODE of the rigid wall, {stats.get('nfev', 0)} evaluations")
    elif stats.get("method") == "rigid_free_sphere_ode":
        solver.append("two-state ODE of the free sphere on the rigid wall")
    for key, label in (("steps", "steps"), ("rejected_steps", "rejected"),
                       ("newton_iterations", "Newton iterations"),
                       ("lu_decompositions", "LU decompositions")):
        if key in stats and stats.get("method") != "rigid_scalar":
            solver.append(f"{stats[key]} {label}")
    if "error_estimate" in stats:
        solver.append(f"largest local error {float(stats['error_estimate']):.2g} of the tolerance")
    if solver:
        rows.append(("solver", ", ".join(solver)))
    width = max(len(label) for label, _ in rows)
    lines = [_describe_scenario(s)] if s is not None else []
    lines += [f"  {label.ljust(width)}  {value}" for label, value in rows]
    return "\n".join(lines)

