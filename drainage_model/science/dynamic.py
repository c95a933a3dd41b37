"""Files of the dynamic-response tool (``drainage dynamic``): ``dynamic.csv`` and the plot of
G', G'' vs distance; the computation is :mod:`drainage_model.solver.dynamic_response`."""

from __future__ import annotations

import csv
import math
import os

import numpy as np

from ..solver.dynamic_response import (
    DYNAMIC_COLUMNS,
    DynamicPoint,
    DynamicResponse,
    choose_method,
    dynamic_response,
    parse_distances,
)

__all__ = ["DYNAMIC_COLUMNS", "DynamicPoint", "DynamicResponse", "choose_method",
           "dynamic_response", "parse_distances", "plot_dynamic", "write_dynamic_csv"]

PathLike = str | os.PathLike[str]


def write_dynamic_csv(response: DynamicResponse, path: PathLike) -> None:
    """``dynamic.csv``: :data:`DYNAMIC_COLUMNS` (SI) with ``#`` header lines (frequency,
    amplitude, method and why, the error estimates, the finite domain's G'' offset, scenario
    name)."""
    with open(path, "w", encoding="utf-8", newline="") as fh:
        fh.write(f"# drainage-model dynamic response of {response.scenario.name!r}\n")
        fh.write(f"# frequency = {response.frequency!r} Hz, amplitude = {response.amplitude!r} m,"
                 f" method = {response.method} ({response.reason})\n")
        fh.write("# G_storage_error, G_loss_error: estimated numerical errors (a companion on "
                 "every second node at 4x the tolerance, as runs estimate theirs)\n")
        fh.write(f"# outer radius {response.scenario.outer_radius!r} m (p = 0 there): G_loss is "
                 f"{response.domain_loss!r} N/m below an infinite film's (rigid far field)\n")
        fh.write("# units: distance [m], G_storage [N/m], G_loss [N/m], force_amplitude [N], "
                 "phase [rad], G_storage_error [N/m], G_loss_error [N/m]\n")
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(DYNAMIC_COLUMNS)
        for p in response.points:
            writer.writerow([repr(float(getattr(p, c))) for c in DYNAMIC_COLUMNS])


def plot_dynamic(response: DynamicResponse, path: PathLike) -> None:
    """G' and G'' vs distance (log-log) with the rigid-wall law 6 pi eta R^2 w/D and, for a
    half-space coating only, its asymptotes (first order G' = 73.996 eta^2 w^2 R^(7/2)/(E*
    D^(5/2)); the soft limit |G*| = 5.478 E* R (eta w/E*)^(1/3) at 30 deg); the axes are set
    by the data (a reference line does not widen them)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    from ..physics import oscillation_reference as orf

    sc = response.scenario
    R, eta = sc.geometry.sphere_radius, sc.fluid.viscosity
    w = 2.0 * math.pi * response.frequency
    D = response.column("distance")
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    ax.loglog(D * 1e9, response.column("G_loss"), "o-", color="tab:red", label="G'' (loss)")
    stor = response.column("G_storage")
    ok = stor > 0
    ax.loglog(D[ok] * 1e9, stor[ok], "s-", color="tab:blue", label="G' (storage)")
    Dl = np.geomspace(D.min(), D.max(), 100)
    ax.loglog(Dl * 1e9, orf.viscous_loss(Dl, R, eta, w), "k--", lw=1,
              label=r"rigid wall $6\pi\eta R^2\omega/D$")
    data = np.concatenate((response.column("G_loss"), stor[ok]))
    e_star = sc.coating.reduced_modulus
    if sc.coating.model == "half_space" and math.isfinite(e_star):
        ax.loglog(Dl * 1e9, orf.half_space_storage_first_order(Dl, R, eta, w, e_star), ":",
                  color="tab:blue", lw=1, label="half-space G' (first order)")
        soft = 5.478 * e_star * R * (eta * w / e_star) ** (1.0 / 3.0)
        ax.axhline(soft * math.cos(math.pi / 6), color="tab:blue", lw=0.8, ls="-.",
                   label="half-space soft limit G'")
        ax.axhline(soft * math.sin(math.pi / 6), color="tab:red", lw=0.8, ls="-.",
                   label="half-space soft limit G''")
    data = data[np.isfinite(data) & (data > 0)]
    if data.size:
        ax.set_ylim(data.min() / 3.0, data.max() * 3.0)
    ax.set_xlabel("mean distance D (nm)")
    ax.set_ylabel("G', G'' (N/m)")
    ax.set_title(f"{sc.name}: f = {response.frequency:g} Hz, {response.method} domain",
                 fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
