"""What a state means: scalar outputs, radial profiles, film fluxes and volumes, energies and power.

Functions of a :class:`~drainage_model.solver.film_model.DrainageModel` and a state ``y`` at a
time ``t``; they read the model and change nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Outputs:
    """Scalar outputs at the solver's current time (SI)."""

    time: float
    central_gap: float
    hydrodynamic_force: float
    separation: float
    spring_deflection: float
    motor_position: float
    minimum_gap: float
    minimum_gap_radius: float
    central_deformation: float
    contact: bool
    surface_force: float = 0.0
    sphere_velocity: float = math.nan


def outputs_at(model, t: float, p: np.ndarray, motor_position: float | None, h, contact):
    """Scalar :class:`Outputs` for the state ``p`` at time ``t`` (``h``: its gap, if known;
    ``contact``: the run's contact event or None)."""
    xm = model.drive.position(t) if motor_position is None else motor_position
    if h is None:
        h = model.gap(t, p, xm)
    n = model.n
    F = float(model.W @ p[:n])  # total: film + surface forces (what the spring balances)
    F_s = 0.0 if model.surface is None else float(model.W @ model.surface(h[:n])[0])
    i = int(np.argmin(h))
    w0 = model.central_deformation(p)
    if model.free:
        Y, U = float(p[n]), float(p[n + 1])
        separation, deflection = model.h0 - Y, (xm - Y if model.k else 0.0)
    else:
        U = math.nan
        deflection = (F - model.applied_force) * model.inv_k
        separation = model.h0 - xm + deflection
    return Outputs(time=t, central_gap=float(h[0]), hydrodynamic_force=F - F_s,
                   separation=separation, spring_deflection=deflection, motor_position=xm,
                   minimum_gap=float(h[i]), minimum_gap_radius=float(model.grid.r[i]),
                   central_deformation=w0,
                   contact=contact is not None and contact.time <= t,
                   surface_force=F_s, sphere_velocity=U)


def profile_at(model, t: float, p: np.ndarray, motor_position: float | None = None):
    """``(r, h, p, w)`` at all nodes for the state ``p`` (hydrodynamic pressure,
    ``p(r_max) = 0``; w is the deformation under the total stress)."""
    h = model.gap(t, p, motor_position)
    pf = np.append(model.hydrodynamic_pressure(p, h), 0.0)
    return model.grid.r.copy(), h, pf, model.deformation(p)


def outer_flux(model, t: float, p: np.ndarray) -> float:
    """Volume flow rate into the domain through r_max (m^3/s, all 2 pi)."""
    h = model.gap(t, p)
    return 2.0 * np.pi * model.lub.outer_flux(h, model.hydrodynamic_pressure(p, h))


def film_volume(model, t: float, p: np.ndarray) -> float:
    """``int 2 pi r h dr`` over the control volumes of the unknowns (discrete, exact)."""
    return 2.0 * np.pi * float(model.A @ model.gap(t, p)[:model.n])


def elastic_energy(model, y: np.ndarray) -> float:
    """Energy stored in the coating (J): ``1/2 <sigma, K sigma>`` (``<f, g> = sum W f g``, the
    discrete int f g dA), or the viscoelastic layer's Kelvin-chain springs."""
    if model.layer is not None:
        return model.layer.energy(y)
    sigma = y[:model.n]
    return 0.5 * float((model.W * sigma) @ (model.K[:model.n] @ sigma))


def power(model, t: float, y: np.ndarray) -> np.ndarray:
    """``(viscous dissipation rate, external power)`` at state ``y`` (W): the film's
    ``-2 pi p^T L(h) p = 2 pi sum_f G_f m_f (p_{i+1} - p_i)^2 >= 0`` (the discrete
    ``int m |grad p|^2 dA``) plus a viscoelastic layer's dashpots, and the work rate of the
    applied force and of the motor through the spring, ``F_applied U + k (X_m - Y) V_motor``."""
    h = model.gap(t, y)
    p = model.hydrodynamic_pressure(y, h)
    diss = -2.0 * np.pi * float(p @ model.lub.apply(h, p))
    if model.layer is not None:
        diss += model.layer.dissipation(y)
    ext = 0.0
    if model.free:
        n = model.n
        ext = model.applied_force * float(y[n + 1])
        if model.k:
            ext += model.k * (model.drive.position(t) - float(y[n])) * model.drive.velocity_at(t)
    return np.array([diss, ext])


def stored_energy(model, t: float, y: np.ndarray) -> dict[str, float]:
    """Energies stored at state ``y`` (J): ``kinetic`` 1/2 m U^2, ``elastic``
    1/2 <sigma, K sigma> (the coating), ``spring`` 1/2 k (X_m - Y)^2 and ``surface``
    ``int W(h) dA`` (the interaction energy of the film, W(inf) = 0)."""
    n = model.n
    h = model.gap(t, y)
    sigma = y[:n]
    out = {"kinetic": 0.0, "spring": 0.0,
           "elastic": elastic_energy(model, y),
           "surface": (float(model.W @ model.surface.energy(h[:n]))
                       if model.surface is not None else 0.0)}
    if model.free:
        out["kinetic"] = 0.5 * model.mass * float(y[n + 1]) ** 2
        if model.k:
            out["spring"] = 0.5 * model.k * (model.drive.position(t) - float(y[n])) ** 2
    elif model.inv_k:
        out["spring"] = 0.5 * float(model.W @ sigma) ** 2 * model.inv_k
    return out


def film_diagnosis(model, t: float, p: np.ndarray) -> str:
    """Why the steps collapsed, when the cause is the film ``h + h_s`` closing to the
    floating-point resolution of the gap (h is a sum of terms of size ~h0, so h + h_s
    keeps only ``log10((h + h_s)/(eps h0))`` digits); else ``""``."""
    xm = model.drive.position(t)
    film = model.gap(t, p) + model.hs
    i = int(np.argmin(film))
    dev = model.C_full[i] @ p if model.layer is None else model.layer.gap_map(p)[i]
    scale = abs(model.base_gap[i]) + abs(xm) + abs(float(dev)) + model.hs
    resolution = np.finfo(float).eps * scale
    if film[i] > 1e6 * resolution:
        return ""
    return (f": the film h + h_s = {film[i]:.3g} m at r = {model.grid.r[i] * 1e6:.4g} um is "
            f"{film[i] / resolution:.3g} times the rounding unit of the gap there "
            f"({resolution:.2g} m), so the drainage cannot be resolved further "
            "(after contact with on_contact='continue' the film closes without limit: "
            "stop at contact, or end the run earlier)")
