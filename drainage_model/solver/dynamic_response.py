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
which is what a small amplitude converges to. The mean distance is the starting gap:
``apparatus.initial_gap = Dbar`` with the motor held (no drift).
"""

from __future__ import annotations

import dataclasses as dc
import math
import time as _time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["DYNAMIC_COLUMNS", "DynamicPoint", "DynamicResponse", "dynamic_response",
           "parse_distances"]

#: Columns of ``dynamic.csv`` (SI; G in N/m, phase in rad).
DYNAMIC_COLUMNS = ("distance", "G_storage", "G_loss", "force_amplitude", "phase")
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


@dataclass(frozen=True)
class DynamicResponse:
    """The response at every distance of one scenario and frequency (Hz)."""

    scenario: object
    frequency: float
    amplitude: float
    method: str
    points: tuple[DynamicPoint, ...]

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


def _harmonic(t: np.ndarray, y: np.ndarray, w: float) -> complex:
    """First harmonic ``(2/T) int y e^{-i w t} dt`` over whole periods (uniform samples,
    the last sample one period after the first is left out)."""
    return complex(2.0 * np.mean(y[:-1] * np.exp(-1j * w * t[:-1])))


def _time_point(scenario, distance: float, frequency: float, amplitude: float,
                error_estimate: bool) -> DynamicPoint:
    from .simulation import simulate

    sc = _at_distance(scenario, distance, frequency, amplitude)
    t0 = _time.perf_counter()
    res = simulate(sc, error_estimate=error_estimate)
    wall = _time.perf_counter() - t0
    if res.contact is not None:
        raise RuntimeError(f"the oscillation at distance {distance:.6g} m reached contact at "
                           f"t = {res.contact.time:.6g} s: lower the amplitude "
                           f"({amplitude:.3g} m) or raise the distance")
    w = 2.0 * math.pi * frequency
    t = res.time
    force = res.total_force
    sep = res.separation

    def g_star(first: int, last: int) -> complex:
        sel = slice(first * SAMPLES, last * SAMPLES + 1)
        return -_harmonic(t[sel], force[sel], w) / _harmonic(t[sel], sep[sel], w)

    g = g_star(SETTLE, PERIODS)
    earlier = g_star(SETTLE - 2, SETTLE)
    d_amp = abs(_harmonic(t[SETTLE * SAMPLES:], sep[SETTLE * SAMPLES:], w))
    if d_amp < MIN_SEPARATION_SHARE * amplitude:
        k = sc.apparatus.spring_constant
        raise RuntimeError(
            f"at distance {distance:.6g} m the spring (apparatus.spring_constant = {k!r} N/m) is "
            f"far softer than the contact (|G*| ~ {abs(g):.3g} N/m): the sphere moves "
            f"{d_amp / amplitude:.2g} of the motor amplitude, too little for the time stepper "
            "to resolve G* from it; give a stiffer spring (\"inf\": prescribed motion, the "
            "contact's G* is the same) or use method = 'frequency'")
    return DynamicPoint(distance=distance, frequency=frequency, G_storage=g.real,
                        G_loss=g.imag, force_amplitude=abs(g) * d_amp,
                        phase=math.atan2(g.imag, g.real), amplitude=d_amp, method="time",
                        transient=abs(g - earlier) / abs(g), wall_time=wall)


def dynamic_response(scenario, *, frequency: float, amplitude: float,
                     distances: Sequence[float], method: str = "time",
                     error_estimate: bool = False,
                     progress: Callable[[int, int], None] | None = None) -> DynamicResponse:
    """G', G'' of ``scenario``'s contact at each mean distance (module doc). ``frequency`` in
    Hz, ``amplitude`` (m) the motor's oscillation amplitude (the separation's follows from the
    spring), ``method`` ``"time"`` or ``"frequency"``."""
    from ..scenario.errors import ParameterError

    if not (math.isfinite(frequency) and frequency > 0):
        raise ParameterError("frequency", frequency, "(0, inf) Hz", unit="Hz")
    if not (math.isfinite(amplitude) and amplitude > 0):
        raise ParameterError("amplitude", amplitude, "(0, inf) m", unit="m")
    if method not in ("time", "frequency"):
        raise ParameterError("method", method, "'time' | 'frequency'", valid_label="values")
    distances = [float(d) for d in distances]
    points = []
    if method == "frequency":
        from .frequency_response import linear_response

        w = 2.0 * math.pi * frequency
        t0 = _time.perf_counter()
        for k, d in enumerate(distances):
            sc = dc.replace(scenario, apparatus=dc.replace(scenario.apparatus, initial_gap=d))
            (lr,) = linear_response(sc, [d], w, amplitude=amplitude)
            wall = _time.perf_counter() - t0
            t0 = _time.perf_counter()
            points.append(DynamicPoint(distance=d, frequency=frequency,
                                       G_storage=lr.G_storage, G_loss=lr.G_loss,
                                       force_amplitude=math.hypot(lr.G_storage, lr.G_loss)
                                       * amplitude, phase=lr.phase, amplitude=amplitude,
                                       method="frequency", wall_time=wall))
            if progress is not None:
                progress(k + 1, len(distances))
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
                           method=method, points=tuple(points))
