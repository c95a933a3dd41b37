"""What a run returns: the time series, profiles and statistics of one scenario (SI units).

Shared by every way of running a scenario (the stepping solver, the paper's Picard scheme, the
rigid scalar shortcut), so that they return the same :class:`Result`; its construction
(:meth:`Result.__post_init__`) is also where every runner's output gets the same two
corrections:

* **No negative gaps from rounding.** At contact (the gap closing to 0, located by root
  finding) the computed gap ends a rounding error either side of zero (``-4.2e-22 m`` on one
  machine, ``+1.06e-22 m`` on another: the root finder's tolerance, not physics). A fluid film
  cannot be thinner than nothing, and "contact" is the physical answer, so gap values within
  ``ROUNDING_GAP * h0`` of 0 (``central_gap``, ``minimum_gap``, the profiles' ``gap``) are
  stored as exactly 0; ``extra["clamped_gap"]`` keeps the most negative of them (m) so that
  the summary can say so. Larger negative values are not rounding and are kept: only a film
  continued past contact (``numerics.on_contact = "continue"``) with a shifted plane h_s has
  them, and there ``h > -h_s`` (the film ``h + h_s`` stays open) is the model's answer.
* **Profile times not reached are recorded.** A run that stops at contact
  (``numerics.on_contact = "stop"``) before a requested profile time cannot deliver that
  profile: the times are listed in :attr:`Result.unreached_profile_times`, and
  :meth:`Result.unreached_profiles_message` is the text of the
  :class:`~drainage_model.scenario.errors.RunWarning` that the CLI issues.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from ..scenario.csv_io import OPTIONAL_TIMESERIES_UNITS

__all__ = ["ContactEvent", "ErrorEstimate", "FREE_SPHERE_SERIES", "Profile", "Result",
           "SERIES_UNITS", "output_times"]

#: Result columns that are fluid-film thicknesses (>= 0); ``separation`` is not one (it is the
#: undeformed separation, negative once the surfaces are pressed into each other).
GAP_COLUMNS = ("central_gap", "minimum_gap")
#: Negative gaps down to this fraction of h0 are rounding (the contact root is found to ~1e-22 m
#: on micrometre gaps); 1e-9 h0 is ~2 fm for the paper's h0, far above rounding and far below
#: any film a solver resolves.
ROUNDING_GAP = 1e-9
#: Time series of a free sphere (``apparatus.mass > 0``, :attr:`Result.series`): its approach
#: velocity U (m/s) and the energy budget (J): stored kinetic, elastic (coating), spring and
#: surface (interaction) energies, the viscous dissipation and the external work since t = 0;
#: ``external_work - dissipated - (stored - stored(0))`` closes to the integrator's tolerance.
FREE_SPHERE_SERIES = ("sphere_velocity", "kinetic_energy", "elastic_energy", "spring_energy",
                      "surface_energy", "dissipated_energy", "external_work")
#: Units of the optional series (the CSV columns after the fixed ones).
SERIES_UNITS = OPTIONAL_TIMESERIES_UNITS


@dataclass(frozen=True)
class ContactEvent:
    """First time the surfaces met, and where: ``kind = "closed"``, the film closed (min h
    reached zero -- within atol without a shifted plane, 0.165 nm under a bare van der Waals
    attraction, or below 0.165 nm where the steps collapsed on a film closing at a diverging
    speed); ``"adhesive"``, with the 9-3 surface-force law the film reached the gap of
    strongest attraction ``3^(1/6) z0`` (inside it the repulsive wall holds the surfaces
    apart near ``z0``: adhesive contact); ``"snap"``, an attractive surface force pulled the
    film shut (the steps collapsed below 1 nm where the force attracts)."""

    time: float
    radius: float
    kind: str = "closed"


@dataclass(frozen=True)
class ErrorEstimate:
    """A run's own error estimate (SI; see :mod:`drainage_model.solver.error_estimate`), space
    and time discretisation together: the largest estimated errors of ``central_gap``,
    ``minimum_gap`` and of the ``profile`` h(r, t) at the grid nodes of the contact zone (h <=
    min h + ``numerics.contact_zone_depth``, 500 nm by default), compared at the samples (up
    to 200 of the first run's accepted steps, plus the output and profile times; m); of the
    ``force`` at the output times, relative to the largest |force| of the run; the
    ``accuracy`` asked for (m) and whether it was ``met`` (``profile <= accuracy``); the
    ``method`` (``"richardson"``: a companion run on every second node at
    ``companion_rtol``; ``"exact_rigid_ode"``: the rigid shortcut; ``"rigid_first_order"``:
    the rigid wall's ODE for a coating too stiff to matter at the accuracy, the estimate its
    first-order bound on the neglected deformation), the companion's node count and the two
    time tolerances."""

    central_gap: float
    minimum_gap: float
    profile: float
    force: float
    accuracy: float
    met: bool
    method: str
    companion_nodes: int | None = None
    rtol: float | None = None
    companion_rtol: float | None = None
    #: estimated error of the contact time (s) where both runs end at a contact; the gap
    #: estimates then cover the times before the film's final collapse (error_estimate.py)
    contact_time: float | None = None
    #: how many sample times after t = 0 the estimate compared (None: not a Richardson pair);
    #: 0 means it compared nothing and ``met`` is False (:attr:`compared`)
    samples: int | None = None

    @property
    def compared(self) -> bool:
        """False when the estimate had nothing to compare (a Richardson pair that shares no
        sample time after t = 0): its numbers are then no estimate and the run is not "met"."""
        return self.samples is None or self.samples > 0


@dataclass(frozen=True)
class Profile:
    """Radial profiles at one time (SI): gap h, pressure p, deformation w; and their shape
    (``dimple_radii``: the off-centre minima; ``secondary_radius``: a wimple's r_d2, see
    :mod:`drainage_model.physics.morphology`)."""

    time: float
    r: np.ndarray
    gap: np.ndarray
    pressure: np.ndarray
    deformation: np.ndarray
    shape_class: str
    dimple_radii: tuple[float, ...]
    secondary_radius: float | None = None


@dataclass
class Result:
    """Time series (arrays named like the CSV columns), profiles, statistics and scenario.

    ``dimple_radii`` and ``secondary_radius`` describe the final profile (r_d1 is
    ``dimple_radii[-1]``; r_d2, the inner radius of a wimple, is ``secondary_radius``).
    ``unreached_profile_times`` (set on construction): the scenario's profile times for which
    the run has no profile (it ended earlier, at contact).
    """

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
    error_estimate: ErrorEstimate | None = None
    secondary_radius: float | None = None
    series: dict = field(default_factory=dict)
    rebound: object | None = None
    unreached_profile_times: tuple[float, ...] = field(default=(), init=False)

    def __post_init__(self) -> None:
        self._clamp_negative_gaps()
        self._record_unreached_profiles()

    @property
    def surface_force(self) -> np.ndarray:
        """Surface-force part of the total force ``int 2 pi r Pi(h) dr`` (N; zeros when the
        scenario has no surface forces). The spring balances ``hydrodynamic_force +
        surface_force``."""
        values = self.series.get("surface_force")
        return np.zeros_like(self.time, dtype=float) if values is None else values

    @property
    def total_force(self) -> np.ndarray:
        """``hydrodynamic_force + surface_force`` (N): what the spring reads."""
        return self.hydrodynamic_force + self.surface_force

    def _clamp_negative_gaps(self) -> None:
        apparatus = getattr(self.scenario, "apparatus", None)
        floor = -ROUNDING_GAP * float(getattr(apparatus, "initial_gap", 1e-6))
        lowest = math.inf

        def clamp(values: np.ndarray) -> np.ndarray | None:
            nonlocal lowest
            values = np.asarray(values, dtype=float)
            rounding = (values != 0.0) & (np.abs(values) <= -floor)
            if not rounding.any():
                return None
            lowest = min(lowest, float(values[rounding].min()))
            return np.where(rounding, 0.0, values)

        for name in GAP_COLUMNS:
            fixed = clamp(getattr(self, name))
            if fixed is not None:
                setattr(self, name, fixed)
        for i, prof in enumerate(self.profiles):
            fixed = clamp(prof.gap)
            if fixed is not None:
                self.profiles[i] = dataclasses.replace(prof, gap=fixed)
        if lowest < 0.0:
            self.extra["clamped_gap"] = lowest

    def _record_unreached_profiles(self) -> None:
        protocol = getattr(self.scenario, "protocol", None)
        requested = tuple(getattr(protocol, "profile_times", ()) or ())
        reached = {float(p.time) for p in self.profiles}
        self.unreached_profile_times = tuple(float(t) for t in requested
                                             if float(t) not in reached)

    def unreached_profiles_message(self) -> str | None:
        """One line on the profile times this run did not reach (``None`` if none): what a
        :class:`~drainage_model.scenario.errors.RunWarning` says. The callers that face a
        user warn (``drainage run``, ``drainage sweep``); the run itself does not, because
        one scenario may be run several times (the error estimate's companion run)."""
        missing = self.unreached_profile_times
        if not missing:
            return None
        times = ", ".join(f"{t:g} s" for t in missing)
        end = float(self.time[-1]) if len(self.time) else 0.0
        why = (f"the run stopped at contact at t = {self.contact.time:.6g} s "
               "(numerics.on_contact = 'stop')" if self.contact is not None
               else f"the run ended at t = {end:.6g} s")
        return (f"protocol.profile_times: no profile at {times}: {why}; the profile output "
                "has no rows for them")

    def accuracy_miss_message(self) -> str | None:
        """One line on an error estimate that misses ``numerics.accuracy`` or compared
        nothing, with what to change (``None`` if met or without an estimate): the text of
        the :class:`~drainage_model.scenario.errors.RunWarning` the CLI issues, and of the
        error under ``numerics.on_accuracy_miss = "error"``."""
        est = self.error_estimate
        if est is None or (est.met and est.compared):
            return None
        from ..scenario.units import format_quantity

        nodes, rtol = self.stats.get("radial_nodes"), self.stats.get("rtol")
        how = f" ({nodes} nodes, rtol {rtol:.2g})" if nodes and rtol else ""
        asked = format_quantity(est.accuracy, "nm", digits=2)
        tail = ('; numerics.on_accuracy_miss = "error" makes a miss an error'
                if getattr(getattr(self.scenario, "numerics", None), "on_accuracy_miss",
                           "warn") == "warn" else "")
        if not est.compared:
            return (f"numerics.accuracy = {asked}: not estimated{how}: the run and its "
                    "companion share no sample time after t = 0, so nothing was compared "
                    f"(the film closed at once?){tail}")
        got = format_quantity(est.profile, "nm", digits=2)
        explicit = getattr(getattr(self.scenario, "numerics", None), "radial_nodes", None)
        fix = ("remove numerics.radial_nodes (the grid is then chosen from the accuracy) or "
               "raise it" if explicit is not None else
               "loosen numerics.accuracy or shorten protocol.end_time, and check that the "
               "scenario stays in the model's range (h << R, a film that drains)")
        return (f"numerics.accuracy = {asked} NOT met: estimated profile error {got} in the "
                f"contact zone{how}; {fix}{tail}")

    def column(self, name: str) -> np.ndarray:
        if name in self.series:
            return self.series[name]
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
