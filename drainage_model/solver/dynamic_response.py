"""Dynamic response of a soft contact: G' and G'' vs distance under a small oscillation
(dynamic SFA, colloidal-probe AFM; Leroy & Charlaix, J. Fluid Mech. 674, 389 (2011); Leroy
et al., Phys. Rev. Lett. 108, 264501 (2012)).

At each mean distance ``Dbar`` the motor is held and oscillates, ``X = a sin(w t)``
(``protocol.oscillation``); the sphere's separation ``D(t)`` and the total force on it
``F(t)`` (film + surface forces) are read and their first harmonics extracted by the
phase-independent Fourier projection over whole periods after the transient,

.. math::  \\hat F_1 = \\frac{2}{T_w}\\int F e^{-i\\omega t} dt, \\qquad
           G^* = -\\hat F_1 / \\hat D_1 = G' + i G''

(the trapezoid rule on uniform samples of whole periods is exact for a band-limited periodic
signal). Because the ratio uses the sphere's own separation, the spring (any stiffness) and
the motor amplitude drop out: G* is the contact's. ``phase = atan2(G'', G')`` is the angle by
which the repulsive force leads the approach displacement (pi/2: a pure dashpot, as for a
rigid wall; 30 deg: the half-space's soft limit).

``method="time"`` runs the full model (finite amplitude, error-controlled stepping through the
oscillation); ``method="frequency"`` solves the linearised problem in the frequency domain
(:mod:`drainage_model.solver.frequency_response`: one complex linear system per distance),
which is what a small amplitude converges to; ``method="auto"`` takes the frequency method
where the response is linear (``a/Dbar <= LINEAR_AMPLITUDE`` at every distance, no static
surface force) and the time method otherwise, and says why (:attr:`DynamicResponse.reason`).
The mean distance is the starting gap: ``apparatus.initial_gap = Dbar`` with the motor held
(no drift).

Error estimates (``G_storage_error``, ``G_loss_error``, N/m), obtained as runs obtain theirs
(:mod:`.error_estimate`): a companion on the nested grid of every second node at
``COMPANION_RTOL_FACTOR`` times the tolerance, ``|G - G_companion|/3``. The time method
plans its numerics from the amplitude (:func:`time_numerics`: the film oscillates by ~a on a
gap ~Dbar and the stepper's tolerance is relative to the gap, so the time tolerance is
``TIME_RTOL_SHARE a/Dbar``; a gap accuracy of 0.1 nm against a 1 nm amplitude left G* 4 %
off) and adds the start-up transient left in the read window (the change of G*
between the windows of periods 2-4 and 4-8, an upper estimate of what remains in the later
one). The frequency method's estimate is its own nested-grid Richardson estimate plus the
linearisation, ``|G*| (a/Dbar)^2/4`` (the leading finite-amplitude term of the rigid film,
``G''(a)/G''(0) = 2(1 - sqrt(1 - beta^2))/beta^2 = 1 + beta^2/4 + ...``, a proxy for a soft
one). Neither covers the finite domain, which is the scenario's model: ``p = 0`` at ``r_max``
lowers G'' by ``~12 pi eta R^2 w/Lambda`` (``Lambda = r_max^2/2R``; the rigid far field,
:attr:`DynamicResponse.domain_loss`) against an infinite film.
"""

from __future__ import annotations

import dataclasses as dc
import math
import time as _time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["DYNAMIC_COLUMNS", "DynamicPoint", "DynamicResponse", "choose_method",
           "dynamic_response", "parse_distances"]

#: Columns of ``dynamic.csv`` (SI; G and its error estimates in N/m, phase in rad).
DYNAMIC_COLUMNS = ("distance", "G_storage", "G_loss", "force_amplitude", "phase",
                   "G_storage_error", "G_loss_error")
#: ``method="auto"`` takes the linear (frequency) method where ``a/Dbar`` is at most this at
#: every distance: the finite-amplitude term (a/D)^2/4 is then <= 1e-4 of G*.
LINEAR_AMPLITUDE = 0.02
#: The time method's time tolerance: ``TIME_RTOL_SHARE a/Dbar`` (module doc), within
#: [MIN_TIME_RTOL, MAX_TIME_RTOL]; its largest step ``1/STEPS_PER_PERIOD`` of a period.
TIME_RTOL_SHARE = 1e-3
MIN_TIME_RTOL, MAX_TIME_RTOL = 1e-10, 1e-4
STEPS_PER_PERIOD = 32
#: Nodes of the time method's grid (the frequency method's grid sizing, fewer nodes: each
#: costs a dense elastic solve per step) unless ``numerics.radial_nodes`` is given.
TIME_RADIAL_NODES = 201
#: Periods simulated and periods discarded as the start-up transient (time method).
PERIODS, SETTLE = 8, 4
#: Samples per period of the Fourier projection.
SAMPLES = 64
#: Least separation amplitude, as a share of the motor's, from which the time method reads G*
#: (a spring much softer than the contact leaves the sphere nearly still: D1 = a k/(k + G*),
#: and the stepper's tolerance on the force then swamps it).
MIN_SEPARATION_SHARE = 0.02


@dataclass(frozen=True)
class DynamicPoint:
    """One mean distance (SI): storage and loss stiffness (N/m), the force amplitude (N) for
    the separation amplitude ``amplitude`` (m), the phase (rad); the time method's
    ``transient`` is how much G* changed between the last two windows of two periods
    (relative to |G*|), and ``wall_time`` its cost (s)."""

    distance: float
    frequency: float
    G_storage: float
    G_loss: float
    force_amplitude: float
    phase: float
    amplitude: float
    method: str
    transient: float = math.nan
    wall_time: float = 0.0
    G_storage_error: float = math.nan
    G_loss_error: float = math.nan


@dataclass(frozen=True)
class DynamicResponse:
    """The response at every distance of one scenario and frequency (Hz)."""

    scenario: object
    frequency: float
    amplitude: float
    method: str
    points: tuple[DynamicPoint, ...]
    #: why this method (``method="auto"``: the rule applied; otherwise "asked for")
    reason: str = "asked for"

    @property
    def domain_loss(self) -> float:
        """``12 pi eta R^2 w/Lambda`` (N/m), ``Lambda = r_max^2/2R``: how much less G'' the
        finite domain (``p = 0`` at ``r_max``) gives than an infinite film, at every distance
        (the rigid far field; module doc)."""
        sc = self.scenario
        R = sc.geometry.sphere_radius
        lam = sc.outer_radius**2 / (2.0 * R)
        w = 2.0 * math.pi * self.frequency
        return 12.0 * math.pi * sc.fluid.viscosity * R**2 * w / lam

    def column(self, name: str) -> np.ndarray:
        return np.array([getattr(p, name) for p in self.points], dtype=float)


def parse_distances(text: str) -> list[float]:
    """``"20 nm, 50 nm, 1 um"`` or ``"20 nm..2 um:12"`` (12 log-spaced values) -> metres."""
    from ..scenario.errors import ParameterError
    from ..scenario.units import to_si

    text = text.strip()
    if ".." in text:
        span, sep, count = text.partition(":")
        lo_text, _, hi_text = span.partition("..")
        lo = to_si(lo_text.strip(), "length", "--distances")
        hi = to_si(hi_text.strip(), "length", "--distances")
        try:
            n = int(count) if sep else 0
        except ValueError:
            n = 0
        if n < 2:
            raise ParameterError("--distances", text, "A..B:N with an integer N >= 2",
                                 valid_label="form", requirement="must be A..B:N, N >= 2")
        if not (0 < lo < hi):
            raise ParameterError("--distances", text, "0 < A < B", valid_label="form",
                                 requirement="must have 0 < A < B")
        return list(np.geomspace(lo, hi, n))
    values = [to_si(part.strip(), "length", "--distances") for part in text.split(",")
              if part.strip()]
    if not values or any(not v > 0 for v in values):
        raise ParameterError("--distances", text, "positive lengths", valid_label="values",
                             requirement="must be positive lengths")
    return values


def _at_distance(scenario, distance: float, frequency: float, amplitude: float):
    """The scenario held at ``distance`` with the oscillation (the time method's run)."""
    from ..scenario.parameters import Oscillation

    period = 1.0 / frequency
    pr = dc.replace(scenario.protocol, drive_velocity=0.0, motor_stop_time=None,
                    end_time=PERIODS * period, output_interval=period / SAMPLES,
                    profile_times=(), oscillation=Oscillation(amplitude=amplitude,
                                                              frequency=frequency))
    ap = dc.replace(scenario.apparatus, initial_gap=distance)
    return dc.replace(scenario, apparatus=ap, protocol=pr,
                      name=f"{scenario.name}-dynamic-{distance:.4g}m")


def time_numerics(scenario, distance: float, frequency: float, amplitude: float):
    """``(grid, rtol, max_step)`` of the time method at one distance (module doc): the grid
    of the frequency method's sizing (:func:`~.frequency_response.response_grid`), the time
    tolerance ``TIME_RTOL_SHARE a/Dbar`` (the film oscillates by ~a on a gap ~Dbar, and the
    stepper's tolerance is relative to the gap) unless ``numerics.rtol`` is given."""
    from .frequency_response import elastic_gap, response_grid

    nm = scenario.numerics
    grid = response_grid(distance, outer_radius=scenario.outer_radius,
                         sphere_radius=scenario.geometry.sphere_radius,
                         radial_nodes=nm.radial_nodes or TIME_RADIAL_NODES,
                         elastic_gap=elastic_gap(scenario, 2.0 * math.pi * frequency),
                         shifted_plane=scenario.fluid.shifted_plane)
    rtol = nm.rtol if nm.rtol is not None else float(min(MAX_TIME_RTOL, max(
        MIN_TIME_RTOL, TIME_RTOL_SHARE * amplitude / distance)))
    return grid, rtol, 1.0 / (STEPS_PER_PERIOD * frequency)


def _harmonic(t: np.ndarray, y: np.ndarray, w: float) -> complex:
    """First harmonic ``(2/T) int y e^{-i w t} dt`` over whole periods (uniform samples,
    the last sample one period after the first is left out)."""
    return complex(2.0 * np.mean(y[:-1] * np.exp(-1j * w * t[:-1])))


def _g_star(res, amplitude: float, w: float, distance: float):
    """``(G*, G* of periods 2-4, separation amplitude)`` of a time-method run."""
    if res.contact is not None:
        raise RuntimeError(f"the oscillation at distance {distance:.6g} m reached contact at "
                           f"t = {res.contact.time:.6g} s: lower the amplitude "
                           f"({amplitude:.3g} m) or raise the distance")
    t, force, sep = res.time, res.total_force, res.separation

    def window(first: int, last: int) -> complex:
        sel = slice(first * SAMPLES, last * SAMPLES + 1)
        return -_harmonic(t[sel], force[sel], w) / _harmonic(t[sel], sep[sel], w)

    d_amp = abs(_harmonic(t[SETTLE * SAMPLES:], sep[SETTLE * SAMPLES:], w))
    return window(SETTLE, PERIODS), window(SETTLE - 2, SETTLE), d_amp


def _time_point(scenario, distance: float, frequency: float, amplitude: float,
                error_estimate: bool = True) -> DynamicPoint:
    """One distance by the time method: the planned run and, for the estimate, its
    companion (module doc)."""
    from .error_estimate import COMPANION_RTOL_FACTOR, RICHARDSON_DIVISOR
    from .numerics_plan import companion_grid
    from .simulation import simulate
    from .stepper import DrainageSolver

    sc = _at_distance(scenario, distance, frequency, amplitude)
    t0 = _time.perf_counter()
    grid, rtol, max_step = time_numerics(scenario, distance, frequency, amplitude)
    solver = DrainageSolver(sc, grid=grid, rtol=rtol, max_step=max_step)
    w = 2.0 * math.pi * frequency
    g, earlier, d_amp = _g_star(simulate(sc, solver=solver), amplitude, w, distance)
    if d_amp < MIN_SEPARATION_SHARE * amplitude:
        k = sc.apparatus.spring_constant
        raise RuntimeError(
            f"at distance {distance:.6g} m the spring (apparatus.spring_constant = {k!r} N/m) is "
            f"far softer than the contact (|G*| ~ {abs(g):.3g} N/m): the sphere moves "
            f"{d_amp / amplitude:.2g} of the motor amplitude, too little for the time stepper "
            "to resolve G* from it; give a stiffer spring (\"inf\": prescribed motion, the "
            "contact's G* is the same) or use method = 'frequency'")
    err = complex(math.nan, math.nan)
    transient = abs(g - earlier)
    if error_estimate:
        companion = DrainageSolver(sc, grid=companion_grid(grid),
                                   rtol=COMPANION_RTOL_FACTOR * rtol, max_step=max_step)
        gc, _, _ = _g_star(simulate(sc, solver=companion), amplitude, w, distance)
        err = complex(abs(g.real - gc.real), abs(g.imag - gc.imag)) / RICHARDSON_DIVISOR
        err += complex(transient, transient)
    wall = _time.perf_counter() - t0
    return DynamicPoint(distance=distance, frequency=frequency, G_storage=g.real,
                        G_loss=g.imag, force_amplitude=abs(g) * d_amp,
                        phase=math.atan2(g.imag, g.real), amplitude=d_amp, method="time",
                        transient=transient / abs(g), wall_time=wall,
                        G_storage_error=err.real, G_loss_error=err.imag)


def choose_method(scenario, amplitude: float, distances: Sequence[float]) -> tuple[str, str]:
    """``(method, reason)`` of ``method="auto"`` (module doc): the frequency method where the
    response is linear, else the time method."""
    sf = getattr(scenario, "surface_forces", None)
    if sf is not None and sf.active:
        return "time", ("time domain: the surface forces make a static force the linear "
                        "frequency-domain solve does not have")
    ratio = amplitude / min(distances)
    if ratio > LINEAR_AMPLITUDE:
        return "time", (f"time domain: amplitude/distance up to {ratio:.3g} > "
                        f"{LINEAR_AMPLITUDE:g}, a finite-amplitude response")
    return "frequency", (f"frequency domain: amplitude/distance <= {ratio:.3g} (<= "
                         f"{LINEAR_AMPLITUDE:g}), the response is linear (finite-amplitude "
                         f"terms ~(a/D)^2/4 = {ratio**2 / 4:.1g} of G*)")


def _frequency_points(scenario, frequency: float, amplitude: float, distances, progress):
    from .frequency_response import linear_response

    w = 2.0 * math.pi * frequency
    points = []
    t0 = _time.perf_counter()
    for k, d in enumerate(distances):
        sc = dc.replace(scenario, apparatus=dc.replace(scenario.apparatus, initial_gap=d))
        (lr,) = linear_response(sc, [d], w, amplitude=amplitude)
        wall = _time.perf_counter() - t0
        t0 = _time.perf_counter()
        g = math.hypot(lr.G_storage, lr.G_loss)
        linearisation = g * (amplitude / d) ** 2 / 4.0  # module doc
        points.append(DynamicPoint(distance=d, frequency=frequency,
                                   G_storage=lr.G_storage, G_loss=lr.G_loss,
                                   force_amplitude=g * amplitude, phase=lr.phase,
                                   amplitude=amplitude, method="frequency", wall_time=wall,
                                   G_storage_error=lr.G_storage_error + linearisation,
                                   G_loss_error=lr.G_loss_error + linearisation))
        if progress is not None:
            progress(k + 1, len(distances))
    return points


def dynamic_response(scenario, *, frequency: float, amplitude: float,
                     distances: Sequence[float], method: str = "time",
                     error_estimate: bool = True,
                     progress: Callable[[int, int], None] | None = None) -> DynamicResponse:
    """G', G'' of ``scenario``'s contact at each mean distance (module doc). ``frequency`` in
    Hz, ``amplitude`` (m) the motor's oscillation amplitude (the separation's follows from the
    spring), ``method`` ``"time"``, ``"frequency"`` or ``"auto"`` (:func:`choose_method`);
    ``error_estimate``: the time method's companion runs (the frequency method's estimate
    costs one small solve and is always made)."""
    from ..scenario.errors import ParameterError

    if not (math.isfinite(frequency) and frequency > 0):
        raise ParameterError("frequency", frequency, "(0, inf) Hz", unit="Hz")
    if not (math.isfinite(amplitude) and amplitude > 0):
        raise ParameterError("amplitude", amplitude, "(0, inf) m", unit="m")
    if method not in ("time", "frequency", "auto"):
        raise ParameterError("method", method, "'time' | 'frequency' | 'auto'",
                             valid_label="values")
    distances = [float(d) for d in distances]
    if not distances:
        raise ParameterError("distances", distances, "at least one distance",
                             valid_label="values")
    reason = "asked for"
    if method == "auto":
        method, reason = choose_method(scenario, amplitude, distances)
    points = []
    if method == "frequency":
        points = _frequency_points(scenario, frequency, amplitude, distances, progress)
    else:
        for k, d in enumerate(distances):
            if not amplitude < d:
                raise ParameterError("amplitude", amplitude, f"(0, {d!r}) m", unit="m",
                                     requirement=f"must be below the distance {d!r} m "
                                                 "(the surfaces would touch)")
            points.append(_time_point(scenario, d, frequency, amplitude, error_estimate))
            if progress is not None:
                progress(k + 1, len(distances))
    return DynamicResponse(scenario=scenario, frequency=frequency, amplitude=amplitude,
                           method=method, points=tuple(points), reason=reason)
