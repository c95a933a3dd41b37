"""Model counterparts of the figures of Wang & Frechette (2018): Figs. 3a, 3b, 4a, 4b, 5a, 5b,
6a and S4, drawn with matplotlib (Agg) from :func:`~drainage_model.solver.simulation.simulate` runs.

``drainage figures --output DIR`` calls :func:`make_figures`, which writes one PNG per figure
and returns the numbers measured on the way (onset times, Stefan-Reynolds time scales, gaps);
the README lists them next to the figures.

Conventions (the paper's eq. 7): ``r^ = r/sqrt(R h0)``, ``h^ = h/h0``, ``t^ = V t/h0``.

*Dimple and wimple features.* Along a profile h(r) the model's wimple (T ~ 0.3) is a central
minimum, a ridge (local maximum) and an outer trough (minimum); the half-space dimple is a
central maximum and a rim (minimum). We call

* ``r_d1`` (primary dimple radius) the radius of the outermost off-centre minimum of h (the
  trough of a wimple, the rim of a dimple);
* ``r_d2`` (secondary dimple radius) the radius of the ridge that bounds the central
  depression of a wimple (the innermost off-centre maximum; only when the centre is a minimum).

A feature counts as *observed* once its swing exceeds :data:`OBSERVABLE_DEPTH` = 0.1 nm (the
SFA's thickness resolution is 1-3 Angstrom): the dimple onset is the first time the profile is
not convex at that depth (:func:`onset_time`).

*Fig. 3b radial scale.* The paper's green line ``r_d = sqrt(t_d/2)`` is the Hertz (dry contact)
radius ``a = sqrt(R d)`` with indentation ``d = V t_d`` if radii are scaled with
``sqrt(2 R h0)`` (Hertz: Johnson, *Contact Mechanics*, 1985, ch. 4); with the ``sqrt(R h0)``
scale of eq. 7 Hertz reads ``sqrt(t_d)``. We checked it on the model: for the half-space under
prescribed motion (k = inf) the rim radius grows as ``r_d^2 / (R h0) = 0.92 t_d`` (i.e.
``r_d / sqrt(2 R h0) = sqrt(0.46 t_d)``). Fig. 3b is therefore drawn with ``r_d / sqrt(2 R h0)``
on the left axis (so that the green line is the Hertz law) and ``r_d / sqrt(R h0)`` on the right
axis.
"""

from __future__ import annotations

import dataclasses as dc
import json
import math
import os
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..physics.morphology import classify_profile
from ..scenario.parameters import Scenario

__all__ = [
    "FIGURES",
    "OBSERVABLE_DEPTH",
    "FigureSet",
    "fig4a_scenario",
    "fig4b_scenario",
    "variant",
    "profile_features",
    "onset_time",
    "stefan_reynolds_fit",
    "make_figures",
]

#: Smallest swing (m) of h(r) between neighbouring extrema that counts as an observed feature.
OBSERVABLE_DEPTH = 1e-10
DPI = 110
FIGSIZE = (6.4, 4.6)
#: Time step (s) of the dense profile series used to measure onsets and radii.
ONSET_DT = 0.25

PathLike = str | os.PathLike[str]

# Line styles shared by the figures (the paper's colours).
STYLE = {
    "half_space": dict(color="black", ls="-", label="half-space, no slip"),
    "noslip": dict(color="tab:red", ls="-", label="layered, no slip"),
    "hs35": dict(color="tab:blue", ls="-", label="layered, $h_s$ = 35 nm"),
    "rigid": dict(color="0.35", ls="--", label="rigid (Reynolds)"),
}


# ------------------------------------------------------------------------------- scenarios
def fig4b_scenario() -> Scenario:
    """Fig. 4b: delta = 54 um (T ~ 0.3), R = 19.1 mm, h0 = 1974 nm, V = 62 nm/s, hs = 35 nm."""
    return Scenario.default()


def fig4a_scenario() -> Scenario:
    """Fig. 4a: delta = 147 um (T ~ 0.8), R = 15.5 mm, h0 = 2558 nm, V = 52 nm/s, 150 s,
    profile at 95.2 s; hs = 35 nm (vary with :func:`variant`)."""
    s = Scenario.default()
    return dc.replace(
        s, name="fig4a",
        geometry=dc.replace(s.geometry, sphere_radius=15.5e-3),
        coating=dc.replace(s.coating, thickness=147e-6),
        apparatus=dc.replace(s.apparatus, initial_gap=2558e-9),
        protocol=dc.replace(s.protocol, drive_velocity=52e-9, end_time=150.0,
                            profile_times=(95.2,)),
    )


def variant(base: Scenario, *, model: str | None = None, hs: float | None = None,
            thickness: float | None = None, profile_times: Sequence[float] | None = None,
            end_time: float | None = None, motor_stop_time: float | None = None,
            radial_nodes: int | None = None, name: str | None = None,
            **sections: dict[str, Any]) -> Scenario:
    """``base`` with the usual figure changes; ``sections`` = ``{"geometry": {...}, ...}``."""
    s = base
    c = {}
    if model is not None:
        c["model"] = model
    if thickness is not None:
        c["thickness"] = thickness
    if c:
        s = dc.replace(s, coating=dc.replace(s.coating, **c))
    if hs is not None:
        s = dc.replace(s, fluid=dc.replace(s.fluid, shifted_plane=hs))
    p = {}
    if profile_times is not None:
        p["profile_times"] = tuple(float(t) for t in profile_times)
    if end_time is not None:
        p["end_time"] = end_time
    if motor_stop_time is not None:
        p["motor_stop_time"] = motor_stop_time
    if p:
        s = dc.replace(s, protocol=dc.replace(s.protocol, **p))
    if radial_nodes is not None:
        s = dc.replace(s, numerics=dc.replace(s.numerics, radial_nodes=radial_nodes))
    for section, changes in sections.items():
        s = dc.replace(s, **{section: dc.replace(getattr(s, section), **changes)})
    if name is not None:
        s = dc.replace(s, name=name)
    return s


def _dense_times(start: float, end: float, dt: float = ONSET_DT) -> tuple[float, ...]:
    n = int(math.floor((end - start) / dt + 1e-9))
    return tuple(round(start + k * dt, 10) for k in range(n + 1))


# ------------------------------------------------------------------------ profile analysis
@dataclass(frozen=True)
class Features:
    """Dimple/wimple features of one profile (radii in m, depths in m; ``None``: absent)."""

    shape_class: str
    primary_radius: float | None     # r_d1: outermost off-centre minimum
    secondary_radius: float | None   # r_d2: ridge around a central minimum (wimple only)
    primary_depth: float             # h(ridge or centre) - h(r_d1)
    central_depth: float             # h(ridge) - h(0) for a wimple, else 0


def profile_features(r: np.ndarray, h: np.ndarray,
                     min_depth: float = OBSERVABLE_DEPTH) -> Features:
    """The features defined in the module docstring, via
    :func:`~drainage_model.physics.morphology.classify_profile` at ``min_depth``."""
    r = np.asarray(r, dtype=float)
    h = np.asarray(h, dtype=float)
    m = classify_profile(r, h, min_depth)
    if not m.dimple_radii:
        return Features(m.shape_class, None, None, 0.0, 0.0)
    i1 = int(np.searchsorted(r, m.dimple_radii[-1]))
    inner = h[: i1 + 1]
    j = int(np.argmax(inner))  # the ridge (0 for a central dimple)
    primary_depth = float(inner[j] - h[i1])
    r1 = _vertex(r, h, i1)
    if m.minima_radii[0] == 0.0 and j > 0:  # central minimum: wimple
        return Features(m.shape_class, r1, _vertex(r, h, j), primary_depth,
                        float(inner[j] - h[0]))
    return Features(m.shape_class, r1, None, primary_depth, 0.0)


def _vertex(r: np.ndarray, h: np.ndarray, i: int) -> float:
    """Radius of the extremum at node ``i`` refined by the parabola through nodes i-1, i,
    i+1 (radii between grid nodes instead of a staircase)."""
    if i <= 0 or i >= r.size - 1:
        return float(r[i])
    x0, x1, x2 = r[i - 1], r[i], r[i + 1]
    y0, y1, y2 = h[i - 1], h[i], h[i + 1]
    d01, d12 = (y1 - y0) / (x1 - x0), (y2 - y1) / (x2 - x1)
    curv = (d12 - d01) / (x2 - x0)  # half the second derivative
    if curv == 0.0:
        return float(x1)
    # vertex of y = y1 + d (x - x1) + curv (x - x1)^2 with slope d at x1
    slope_x1 = d01 + curv * (x1 - x0)
    x = x1 - slope_x1 / (2.0 * curv)
    return float(min(max(x, x0), x2))


def onset_time(profiles: Iterable, min_depth: float = OBSERVABLE_DEPTH) -> float | None:
    """First profile time at which the profile is not convex at ``min_depth`` (``None``:
    never). Resolution: the spacing of the profile times."""
    for p in profiles:
        if classify_profile(p.r, p.gap, min_depth).shape_class != "convex":
            return float(p.time)
    return None


def stefan_reynolds_fit(t_s: np.ndarray, h: np.ndarray, hs: float) -> tuple[float, float]:
    """Fit ``(h + hs)/(h_stop + hs) = (1 + 2 t_s/tau)^(-1/2)`` (the Stefan-Reynolds
    squeeze-film law of a flat disk, Stefan 1874, Reynolds 1886, with ``h + hs`` for ``h``) to
    the central gap after the motor stops; returns ``(tau, rms residual)`` (residual in the
    dimensionless ratio). ``h_stop = h[0]`` at ``t_s = 0``."""
    from scipy.optimize import least_squares

    t_s = np.asarray(t_s, dtype=float)
    y = (np.asarray(h, dtype=float) + hs) / (h[0] + hs)
    # linearised start: y^-2 = 1 + 2 t/tau
    slope = np.polyfit(t_s, y**-2 - 1.0, 1)[0]
    tau0 = 2.0 / slope if slope > 0 else max(t_s[-1], 1.0)
    res = least_squares(lambda p: (1.0 + 2.0 * t_s / p[0]) ** -0.5 - y, [tau0],
                        bounds=([1e-9], [np.inf]), x_scale=[tau0])
    return float(res.x[0]), float(np.sqrt(np.mean(res.fun**2)))


# --------------------------------------------------------------------------------- runner
class Runs:
    """Memoised :func:`simulate` (several figures share runs)."""

    def __init__(self, radial_nodes: int | None = None,
                 log: Callable[[str], None] | None = None) -> None:
        self.radial_nodes = radial_nodes
        self.log = log
        self._cache: dict[Scenario, Any] = {}
        self.wall_time = 0.0

    def __call__(self, scenario: Scenario):
        from ..solver.simulation import simulate

        if self.radial_nodes is not None:
            scenario = variant(scenario, radial_nodes=self.radial_nodes)
        if scenario not in self._cache:
            result = simulate(scenario)
            self.wall_time += result.stats["wall_time"]
            if self.log is not None:
                self.log(f"  simulated {scenario.name!r} ({scenario.coating.model}, "
                         f"hs = {scenario.fluid.shifted_plane * 1e9:g} nm) in "
                         f"{result.stats['wall_time']:.2f} s")
            self._cache[scenario] = result
        return self._cache[scenario]


# ------------------------------------------------------------------------------- figures
def _new_figure(figsize=FIGSIZE):
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=DPI, layout="constrained")
    return fig


def _profile_at(result, t: float):
    for p in result.profiles:
        if abs(p.time - t) < 1e-9:
            return p
    raise KeyError(f"no profile at t = {t} s in run {result.scenario.name!r}")


def _nm(x):
    return np.asarray(x) * 1e9


def _um(x):
    return np.asarray(x) * 1e6


def _fig4b_dense(runs: Runs, hs: float, model: str = "layered", start: float = 40.0):
    base = fig4b_scenario()
    times = _dense_times(start, base.protocol.end_time)
    return runs(variant(base, model=model, hs=hs, profile_times=times,
                        name=f"fig4b-{model}-hs{hs * 1e9:g}nm-dense"))


def _radii_series(result, t_on: float | None, min_depth: float = OBSERVABLE_DEPTH):
    """(t_d^, r_d1, r_d2) arrays from the profiles at and after the onset ``t_on``."""
    s = result.scenario
    h0, V = s.apparatus.initial_gap, s.protocol.drive_velocity
    td, r1, r2 = [], [], []
    if t_on is None:
        return np.array(td), np.array(r1), np.array(r2)
    for p in result.profiles:
        if p.time < t_on - 1e-9:
            continue
        f = profile_features(p.r, p.gap, min_depth)
        td.append(V * (p.time - t_on) / h0)
        r1.append(np.nan if f.primary_radius is None else f.primary_radius)
        r2.append(np.nan if f.secondary_radius is None else f.secondary_radius)
    return np.array(td), np.array(r1), np.array(r2)


def fig3a(runs: Runs, facts: dict):
    """Wimple profiles h/h0 vs r/sqrt(R h0) through time (Fig. 4b coating, hs = 35 nm), and
    the deformation w/h0 at time point 3."""
    res = _fig4b_dense(runs, 35e-9)
    s = res.scenario
    h0 = s.apparatus.initial_gap
    L = math.sqrt(s.geometry.sphere_radius * h0)
    t_on = onset_time(res.profiles)
    facts["fig3a_wimple_onset_s"] = t_on
    t_end = s.protocol.end_time
    t_first = t_end - 20.0 if t_on is None else t_on + 1.0
    times = list(np.linspace(t_first, t_end, 5))
    times = [round(t / ONSET_DT) * ONSET_DT for t in times]
    facts["fig3a_times_s"] = times
    fig = _new_figure((6.4, 6.0))
    top, bottom = fig.subplots(2, 1, height_ratios=[2.2, 1], sharex=True)
    colors = ["tab:orange", "tab:olive", "tab:green", "tab:cyan", "tab:purple"]
    y_lo, y_hi = np.inf, -np.inf
    for k, t in enumerate(times):
        p = _profile_at(res, t)
        f = profile_features(p.r, p.gap)
        sel = p.r <= 0.85 * L
        x, y = p.r[sel] / L, p.gap[sel] / h0
        y_lo, y_hi = min(y_lo, y.min()), max(y_hi, y[x <= 0.66].max())
        top.plot(x, y, color=colors[k % len(colors)], label=f"{k + 1}: t = {t:.2f} s")
        for rad, mk in ((f.primary_radius, "o"), (f.secondary_radius, "^")):
            if rad is not None:
                i = int(np.searchsorted(p.r, rad))
                top.plot(p.r[i] / L, p.gap[i] / h0, mk, color=colors[k % len(colors)], ms=5)
        if k == 2:
            bottom.plot(x, p.deformation[sel] / h0, color=colors[k], label=f"3: t = {t:.2f} s")
    top.set_ylim(y_lo - 0.05 * (y_hi - y_lo), y_hi)
    top.set_xlim(0.0, 0.85)
    top.set_ylabel(r"$\hat h = h/h_0$")
    onset = "no wimple" if t_on is None else f"onset {t_on:.2f} s"
    top.set_title(f"Fig. 3a (model): wimple, T = {s.dimensionless().T:.2f}, $h_s$ = 35 nm "
                  f"({onset})", fontsize=10)
    top.legend(fontsize=8, title="o: $r_{d1}$ (trough)   ^: $r_{d2}$ (ridge)",
               title_fontsize=8)
    top.grid(alpha=0.3)
    bottom.set_xlabel(r"$\hat r = r/\sqrt{R h_0}$")
    bottom.set_ylabel(r"$\hat w = w/h_0$")
    bottom.legend(fontsize=8)
    bottom.grid(alpha=0.3)
    return fig


def fig3b(runs: Runs, facts: dict):
    """Dimple radii vs time since the dimple was first observed, with sqrt(t_d/2)."""
    fig = _new_figure()
    ax = fig.subplots()
    td_max = 0.0
    lines = [
        ("layered", 35e-9, "tab:red", "-", "T = 0.28, $h_s$ = 35 nm"),
        ("layered", 0.0, "tab:red", "--", "T = 0.28, no slip"),
        ("half_space", 35e-9, "tab:blue", "-", "half-space, $h_s$ = 35 nm"),
        ("half_space", 0.0, "tab:blue", "--", "half-space, no slip"),
    ]
    L2 = None
    for model, hs, color, ls, label in lines:
        res = _fig4b_dense(runs, hs, model)
        s = res.scenario
        L2 = math.sqrt(2.0 * s.geometry.sphere_radius * s.apparatus.initial_gap)
        t_on = onset_time(res.profiles)
        key = "wimple" if model == "layered" else "dimple"
        facts[f"fig3b_{key}_onset_{'hs35' if hs else 'noslip'}_s"] = t_on
        td, r1, r2 = _radii_series(res, t_on)
        if td.size == 0:
            continue
        td_max = max(td_max, float(td[-1]))
        ax.plot(td, r1 / L2, color=color, ls=ls, label=label + (": $r_{d1}$" if
                                                                model == "layered" else ""))
        if model == "layered":
            ax.plot(td, r2 / L2, color=color, ls=ls, alpha=0.55, lw=1.2,
                    label=label + ": $r_{d2}$")
            if hs:
                every = max(1, td.size // 12)
                ax.plot(td[::every], r1[::every] / L2, "o", color=color, ms=4)
                ax.plot(td[::every], r2[::every] / L2, "^", color=color, ms=4, alpha=0.55)
        elif hs:
            every = max(1, td.size // 12)
            ax.plot(td[::every], r1[::every] / L2, "s", color=color, ms=4)
    # check line: half-space under prescribed motion (k = inf), where Hertz should hold
    res = runs(variant(fig4b_scenario(), model="half_space", hs=0.0,
                       profile_times=_dense_times(30.0, 120.0),
                       apparatus={"spring_constant": math.inf}, name="fig3b-hertz-check"))
    t_on = onset_time(res.profiles)
    td, r1, _ = _radii_series(res, t_on)
    if td.size > 4:
        sel = td > 0.2
        facts["fig3b_hertz_check_slope_rd2_per_td_sqrtRh0"] = float(
            np.polyfit(td[sel], (r1[sel] / L2) ** 2 * 2.0, 1)[0])
        keep = td <= max(td_max, 1.0)
        ax.plot(td[keep], r1[keep] / L2, color="0.5", ls=":", lw=1.5,
                label="half-space, no slip, k = $\\infty$ (check)")
    x = np.linspace(0.0, max(td_max, 1.0), 200)
    ax.plot(x, np.sqrt(x / 2.0), color="tab:green", lw=2, label=r"$\sqrt{\hat t_d/2}$")
    ax.set_xlabel(r"$\hat t_d = V t_d / h_0$ (0 when the dimple is first observed)")
    ax.set_ylabel(r"$r_d/\sqrt{2 R h_0}$")
    sec = ax.secondary_yaxis("right", functions=(lambda y: y * math.sqrt(2.0),
                                                 lambda y: y / math.sqrt(2.0)))
    sec.set_ylabel(r"$\hat r_d = r_d/\sqrt{R h_0}$")
    ax.set_xlim(0.0, max(td_max, 1.0))
    ax.set_ylim(0.0, None)
    ax.set_title("Fig. 3b (model): dimple radii, Fig. 4b parameters", fontsize=10)
    ax.legend(fontsize=7, loc="lower right", ncol=2)
    ax.grid(alpha=0.3)
    return fig


def _fig4(runs: Runs, facts: dict, base: Scenario, tag: str, title: str):
    fig = _new_figure()
    ax = fig.subplots()
    inset = ax.inset_axes([0.52, 0.64, 0.45, 0.33])
    cases = [("half_space", variant(base, model="half_space", hs=0.0)),
             ("noslip", variant(base, hs=0.0)),
             ("hs35", variant(base, hs=35e-9)),
             ("rigid", variant(base, model="rigid", hs=0.0))]
    for key, sc in cases:
        res = runs(variant(sc, name=f"{tag}-{key}"))
        h = res.central_gap
        ok = h > 0
        st = STYLE[key]
        ax.plot(res.time[ok], _nm(h[ok]), color=st["color"], ls=st["ls"], label=st["label"])
        inv = 1.0 / (h[ok] * 1e6)  # 1/um
        sel = inv <= 100.0
        inset.plot(inv[sel], res.hydrodynamic_force[ok][sel] * 1e3, color=st["color"],
                   ls=st["ls"])
        facts[f"{tag}_final_central_gap_nm_{key}"] = float(h[-1] * 1e9)
        if res.contact is not None:
            facts[f"{tag}_contact_time_s_{key}"] = float(res.contact.time)
    d = base.dimensionless()
    ax.set_yscale("log")
    ax.set_ylim(5.0, 2e4)
    ax.set_xlim(0.0, base.protocol.end_time)
    ax.set_xlabel("time t (s)")
    ax.set_ylabel("central gap h(0, t) (nm)")
    ax.set_title(f"{title} (model): T = {d.T:.2f}, $h_0$ = "
                 f"{base.apparatus.initial_gap * 1e9:.0f} nm, V = "
                 f"{base.protocol.drive_velocity * 1e9:.0f} nm/s", fontsize=10)
    ax.legend(fontsize=8, loc="lower left")
    ax.grid(alpha=0.3, which="both")
    inset.set_xlabel(r"1/h(0) ($\mu$m$^{-1}$)", fontsize=7)
    inset.set_ylabel("F (mN)", fontsize=7)
    inset.tick_params(labelsize=7)
    inset.set_xlim(0.0, 60.0)
    inset.grid(alpha=0.3)
    return fig


def fig4a(runs: Runs, facts: dict):
    """Central gap vs time for the Fig. 4a parameters; inset: force vs 1/h."""
    return _fig4(runs, facts, fig4a_scenario(), "fig4a", "Fig. 4a")


def fig4b(runs: Runs, facts: dict):
    """Central gap vs time for the Fig. 4b parameters; inset: force vs 1/h."""
    return _fig4(runs, facts, fig4b_scenario(), "fig4b", "Fig. 4b")


def _profiles_figure(runs: Runs, facts: dict, base: Scenario, tag: str, title: str,
                     cases: list[tuple[str, Scenario, dict]], r_max_um: float):
    t = base.protocol.profile_times[0]
    fig = _new_figure()
    ax = fig.subplots()
    y_top = 0.0
    for key, sc, st in cases:
        res = runs(variant(sc, name=f"{tag}-{key}"))
        p = _profile_at(res, t)
        sel = p.r <= r_max_um * 1e-6
        ax.plot(_um(p.r[sel]), _nm(p.gap[sel]), **st)
        if sc.coating.model != "rigid":
            y_top = max(y_top, float(_nm(p.gap[sel]).max()))
        facts[f"{tag}_{key}"] = {"central_gap_nm": float(p.gap[0] * 1e9),
                                 "min_gap_nm": float(p.gap.min() * 1e9),
                                 "shape": p.shape_class,
                                 "dimple_radii_um": [round(x * 1e6, 2)
                                                     for x in p.dimple_radii]}
    ax.set_xlim(0.0, r_max_um)
    ax.set_ylim(0.0, 1.05 * y_top)
    ax.set_xlabel(r"radial position r ($\mu$m)")
    ax.set_ylabel("gap h(r) (nm)")
    ax.set_title(f"{title} (model): profiles at t = {t:g} s, "
                 f"$\\delta$ = {base.coating.thickness * 1e6:.0f} $\\mu$m", fontsize=10)
    ax.legend(fontsize=8, loc="upper left")
    ax.grid(alpha=0.3)
    return fig


def _fig5_cases(base: Scenario):
    return [("half_space", variant(base, model="half_space", hs=0.0), STYLE["half_space"]),
            ("noslip", variant(base, hs=0.0), STYLE["noslip"]),
            ("hs35", variant(base, hs=35e-9), STYLE["hs35"]),
            ("rigid", variant(base, model="rigid", hs=0.0), STYLE["rigid"])]


def fig5a(runs: Runs, facts: dict):
    """Profiles at 95.2 s for the Fig. 4a parameters."""
    base = fig4a_scenario()
    return _profiles_figure(runs, facts, base, "fig5a", "Fig. 5a", _fig5_cases(base), 150.0)


def fig5b(runs: Runs, facts: dict):
    """Profiles at 71.2 s for the Fig. 4b parameters."""
    base = fig4b_scenario()
    return _profiles_figure(runs, facts, base, "fig5b", "Fig. 5b", _fig5_cases(base), 150.0)


def figS4(runs: Runs, facts: dict):
    """Sensitivity of the 71.2 s profile (Fig. 4b) to hs and to a wrong coating thickness."""
    base = fig4b_scenario()
    cases = [
        ("hs0", variant(base, hs=0.0), dict(color="tab:red", label="layered, no slip")),
        ("hs15", variant(base, hs=15e-9), dict(color="tab:blue", ls=":", lw=1.8,
                                               label="layered, $h_s$ = 15 nm")),
        ("hs35", variant(base, hs=35e-9), dict(color="tab:blue", label="layered, $h_s$ = 35 nm")),
        ("hs45", variant(base, hs=45e-9), dict(color="tab:blue", ls="-.",
                                               label="layered, $h_s$ = 45 nm")),
        ("delta30_noslip", variant(base, thickness=30e-6, hs=0.0),
         dict(color="tab:green", label=r"$\delta$ = 30 $\mu$m, no slip")),
        ("half_space_hs110", variant(base, model="half_space", hs=110e-9),
         dict(color="black", ls=":", lw=1.8, label="half-space, $h_s$ = 110 nm")),
        ("half_space", variant(base, model="half_space", hs=0.0), STYLE["half_space"]),
        ("rigid", variant(base, model="rigid", hs=0.0), STYLE["rigid"]),
    ]
    return _profiles_figure(runs, facts, base, "figS4", "Fig. S4", cases, 150.0)


def _cf_scenario(base: Scenario, stop: float, end: float, name: str) -> Scenario:
    return variant(base, motor_stop_time=stop, end_time=end, profile_times=(), name=name)


def fig6a(runs: Runs, facts: dict):
    """Constant-force relaxation of the central gap after the motor stops at 50 s, with a
    Stefan-Reynolds fit; inset: force vs time."""
    stop, end = 50.0, 400.0
    b = fig4b_scenario()
    cases = [
        ("T0.3", _cf_scenario(b, stop, end, "fig6a-T0.3"), "tab:red",
         f"T = {b.dimensionless().T:.2f} (Fig. 4b coating)"),
    ]
    # A T = 1.6 coating: sample 1 of Table S1 (delta = 330 um, R = 17.5 mm, E = 0.95 MPa);
    # h0 = 2431 nm gives T = 1.6 (the paper does not give h0 and V of this run; V assumed).
    thick = variant(b, thickness=330e-6, geometry={"sphere_radius": 17.5e-3},
                    apparatus={"initial_gap": 2431e-9},
                    coating={"youngs_modulus": 0.95e6})
    cases.append(("T1.6", _cf_scenario(thick, stop, end, "fig6a-T1.6"), "tab:blue",
                  f"T = {thick.dimensionless().T:.2f} (330 $\\mu$m, $h_0$, V assumed)"))
    fig = _new_figure()
    ax = fig.subplots()
    inset = ax.inset_axes([0.64, 0.56, 0.33, 0.40])
    for key, sc, color, label in cases:
        res = runs(sc)
        hs = sc.fluid.shifted_plane
        i0 = int(np.searchsorted(res.time, stop - 1e-9))
        t_s = res.time[i0:] - stop
        h = res.central_gap[i0:]
        ok = h > 0
        tau, rms = stefan_reynolds_fit(t_s[ok], h[ok], hs)
        facts[f"fig6a_{key}"] = {"tau_s": tau, "rms": rms, "h_stop_nm": float(h[0] * 1e9),
                                 "force_at_stop_mN": float(res.hydrodynamic_force[i0] * 1e3),
                                 "force_at_end_mN": float(res.hydrodynamic_force[-1] * 1e3),
                                 "contact_time_s": (None if res.contact is None
                                                    else float(res.contact.time))}
        ax.plot(t_s[ok], _nm(h[ok]), color=color, ls="--", label=f"model, {label}")
        fit = (h[0] + hs) * (1.0 + 2.0 * t_s / tau) ** -0.5 - hs
        ax.plot(t_s, _nm(fit), color=color, lw=1, alpha=0.8,
                label=f"Stefan-Reynolds, $\\tau$ = {tau:.1f} s")
        inset.plot(res.time, res.hydrodynamic_force * 1e3, color=color)
    ax.set_xlabel("time since the motor stopped $t_s$ (s)")
    ax.set_ylabel("central gap h(0) (nm)")
    ax.set_xlim(0.0, end - stop)
    ax.set_ylim(0.0, None)
    ax.set_title("Fig. 6a (model): constant-force drainage, motor stops at 50 s, "
                 "$h_s$ = 35 nm", fontsize=10)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(0.08, 0.99))
    ax.grid(alpha=0.3)
    inset.axvline(stop, color="0.4", ls="--", lw=0.8)
    inset.set_xlabel("t (s)", fontsize=7)
    inset.set_ylabel("F (mN)", fontsize=7)
    inset.tick_params(labelsize=7)
    inset.grid(alpha=0.3)
    return fig


#: Width (s) of the linear part of a time axis that starts at 0 and spans decades.
TIME_AXIS_LINEAR_WIDTH = 10.0


def decades_time_axis(ax) -> None:
    """An x axis for times from 0 over decades: ``asinh(t/w)`` (w =
    :data:`TIME_AXIS_LINEAR_WIDTH`), linear below w and logarithmic above with a smooth
    passage; a symlog axis switches at its threshold with a jump of ln 10 in slope, which
    draws a kink into every curve there."""
    from matplotlib import ticker

    ax.set_xscale("asinh", linear_width=TIME_AXIS_LINEAR_WIDTH)
    decades = TIME_AXIS_LINEAR_WIDTH * 10.0 ** np.arange(8)  # 0, 10 s, 100 s, ... labelled
    ax.xaxis.set_major_locator(ticker.FixedLocator(np.concatenate([[0.0], decades])))
    ax.xaxis.set_major_formatter(ticker.FormatStrFormatter("%g"))
    ax.xaxis.set_minor_locator(ticker.FixedLocator(np.concatenate(
        [np.arange(1.0, 10.0) * TIME_AXIS_LINEAR_WIDTH / 10.0]
        + [np.arange(2.0, 10.0) * d for d in decades])))


#: The paper's Hamaker constant of its Fig. 6a comparison (J) and the constant force and film
#: thickness at the motor stop of its flat-disk Stefan-Reynolds curves.
FIG6A_HAMAKER = 4e-19
FIG6A_FORCE, FIG6A_H_STOP = 0.19e-3, 150e-9


def fig6a_vdw(runs: Runs, facts: dict):
    """Fig. 6a with van der Waals (A = 4e-19 J): the flat-disk Stefan-Reynolds drainage with
    and without vdW as the paper drew it (Chan, Klaseboer & Manica 2011, eqs. 46-47; tau =
    22.4 s and 90 s, F = 0.19 mN, h_stop = 150 nm), and the full model (Fig. 4b coating,
    motor stops at 50 s) with and without vdW (contact declared at 0.165 nm)."""
    from ..physics import surface_force_reference as sfr
    from ..scenario.parameters import SurfaceForces

    stop, end = 50.0, 400.0
    b = fig4b_scenario()
    eta = b.fluid.viscosity
    fig = _new_figure()
    ax = fig.subplots()
    t = np.linspace(0.0, 2500.0, 1001)
    for tau, color in ((22.4, "tab:red"), (90.0, "tab:blue")):
        plain = sfr.flat_disk_drainage(t, FIG6A_H_STOP, tau, FIG6A_FORCE, eta)
        vdw = sfr.flat_disk_drainage(t, FIG6A_H_STOP, tau, FIG6A_FORCE, eta, FIG6A_HAMAKER)
        t_c = sfr.flat_disk_contact_time(FIG6A_H_STOP, tau, FIG6A_FORCE, eta, FIG6A_HAMAKER)
        ax.plot(t, plain / FIG6A_H_STOP, color=color, lw=1,
                label=f"flat disk, $\\tau$ = {tau:g} s")
        ax.plot(t, vdw / FIG6A_H_STOP, color=color, lw=1, ls=":",
                label=f"flat disk + vdW (contact {t_c:.0f} s)")
        facts[f"fig6a_vdw_flat_disk_tau{tau:g}"] = {
            "disk_radius_um": sfr.flat_disk_radius(FIG6A_FORCE, FIG6A_H_STOP, tau, eta) * 1e6,
            "contact_time_s": t_c}
    for A, ls, label in ((0.0, "--", "model"), (FIG6A_HAMAKER, "-.", "model + vdW")):
        sc = variant(_cf_scenario(b, stop, end, f"fig6a-vdw-{A:g}"))
        sc = dc.replace(sc, surface_forces=SurfaceForces(hamaker_constant=A))
        res = runs(sc)
        i0 = int(np.searchsorted(res.time, stop - 1e-9))
        t_s, h = res.time[i0:] - stop, res.central_gap[i0:]
        ax.plot(t_s, h / h[0], color="black", ls=ls,
                label=f"{label} (T = 0.28, $h_{{stop}}$ = {h[0] * 1e9:.0f} nm)")
        facts[f"fig6a_vdw_model_A{A:g}"] = {
            "h_stop_nm": float(h[0] * 1e9),
            "contact_time_s": None if res.contact is None else float(res.contact.time - stop),
            "contact_radius_um": None if res.contact is None else float(res.contact.radius * 1e6),
            "surface_force_at_end_mN": float(res.surface_force[-1] * 1e3)}
    decades_time_axis(ax)
    ax.set_xlabel("time since the motor stopped $t_s$ (s)")
    ax.set_ylabel("$h(0)/h_{stop}$")
    ax.set_ylim(0.0, 1.05)
    ax.set_title("Fig. 6a with van der Waals, A = 4e-19 J (flat disk: the paper's model)",
                 fontsize=10)
    ax.legend(fontsize=7, loc="lower left")
    ax.grid(alpha=0.3)
    return fig


#: Retardation times (s) of the Kelvin-Voigt coatings of :func:`fig4b_viscoelastic`.
FIG4B_RETARDATION_TIMES = (1.0, 10.0, 30.0)


def fig4b_viscoelastic(runs: Runs, facts: dict):
    """Fig. 4b with a Kelvin-Voigt coating of the same long-time modulus: the central gap
    vs time and the profile at 100 s for retardation times tau = 1, 10, 30 s against the
    elastic coating; the wimple's onset (a 0.1 nm feature, every 0.25 s from 40 s) per tau."""
    base = fig4b_scenario()
    times = _dense_times(40.0, base.protocol.end_time)
    cases = [("elastic", base, dict(color="black", label="elastic"))]
    colors = ("tab:blue", "tab:orange", "tab:red")
    for tau, color in zip(FIG4B_RETARDATION_TIMES, colors, strict=True):
        coating = dc.replace(base.coating, rheology="kelvin_voigt", retardation_time=tau)
        cases.append((f"kv_tau{tau:g}s", dc.replace(base, coating=coating),
                      dict(color=color, label=f"Kelvin-Voigt, $\\tau$ = {tau:g} s")))
    fig = _new_figure((6.4, 6.0))
    top, bottom = fig.subplots(2, 1)
    t_show = 100.0
    for key, sc, st in cases:
        res = runs(variant(sc, profile_times=times, name=f"fig4b-visco-{key}"))
        t_on = onset_time(res.profiles)
        p = _profile_at(res, t_show)
        f = profile_features(p.r, p.gap)
        facts[f"fig4b_viscoelastic_{key}"] = {
            "onset_s": t_on, "shape_at_100s": p.shape_class,
            "central_gap_at_100s_nm": float(p.gap[0] * 1e9),
            "min_gap_at_100s_nm": float(p.gap.min() * 1e9),
            "r_d1_at_100s_um": None if f.primary_radius is None else f.primary_radius * 1e6,
            "central_gap_at_end_nm": float(res.central_gap[-1] * 1e9)}
        onset = "no onset" if t_on is None else f"onset {t_on:.2f} s"
        top.plot(res.time, _nm(res.central_gap), **{**st, "label": f"{st['label']} ({onset})"})
        sel = p.r <= 150e-6
        bottom.plot(_um(p.r[sel]), _nm(p.gap[sel]), **st)
    top.set_xlabel("t (s)")
    top.set_ylabel("central gap h(0) (nm)")
    top.set_yscale("log")
    top.legend(fontsize=7)
    top.grid(alpha=0.3)
    top.set_title("Fig. 4b with a viscoelastic (Kelvin-Voigt) coating, same long-time E",
                  fontsize=10)
    bottom.set_xlabel(r"radial position r ($\mu$m)")
    bottom.set_ylabel(f"h(r) at {t_show:g} s (nm)")
    bottom.grid(alpha=0.3)
    return fig


#: Figure name -> (function, one-line description).
FIGURES: dict[str, tuple[Callable[[Runs, dict], Any], str]] = {
    "fig3a": (fig3a, "wimple profiles through time, T ~ 0.3"),
    "fig3b": (fig3b, "dimple radii vs time since first observed"),
    "fig4a": (fig4a, "central gap vs time, T ~ 0.8 (inset: force vs 1/h)"),
    "fig4b": (fig4b, "central gap vs time, T ~ 0.3 (inset: force vs 1/h)"),
    "fig5a": (fig5a, "profiles at 95.2 s, Fig. 4a parameters"),
    "fig5b": (fig5b, "profiles at 71.2 s, Fig. 4b parameters"),
    "fig6a": (fig6a, "constant-force relaxation with a Stefan-Reynolds fit"),
    "fig6a_vdw": (fig6a_vdw, "Fig. 6a with van der Waals: flat-disk Stefan-Reynolds and model"),
    "fig4b_viscoelastic": (fig4b_viscoelastic,
                           "Fig. 4b with Kelvin-Voigt coatings: onset and profiles vs tau"),
    "figS4": (figS4, "sensitivity of the 71.2 s profile to hs and delta"),
}


@dataclass
class FigureSet:
    """What :func:`make_figures` produced: PNG paths, measured facts, total simulation time."""

    paths: list[Path]
    facts: dict
    simulation_time: float


def make_figures(output: PathLike, names: Sequence[str] | None = None, *,
                 radial_nodes: int | None = None,
                 log: Callable[[str], None] | None = None) -> FigureSet:
    """Draw the figures ``names`` (default: all of :data:`FIGURES`) into ``output/<name>.png``
    (the directory is created). ``radial_nodes`` overrides the scenarios' grid size."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    names = list(FIGURES) if names is None else list(names)
    unknown = [n for n in names if n not in FIGURES]
    if unknown:
        raise KeyError(f"unknown figure(s) {unknown} (valid: {', '.join(FIGURES)})")
    out = Path(output)
    out.mkdir(parents=True, exist_ok=True)
    runs = Runs(radial_nodes, log)
    facts: dict[str, Any] = {}
    paths = []
    for name in names:
        func, _ = FIGURES[name]
        fig = func(runs, facts)
        path = out / f"{name}.png"
        fig.savefig(path, dpi=DPI)
        paths.append(path)
        if log is not None:
            log(f"wrote {path} ({path.stat().st_size / 1e3:.0f} kB)")
    return FigureSet(paths, facts, runs.wall_time)


def facts_json(facts: dict) -> str:
    """The measured facts as indented JSON."""
    return json.dumps(facts, indent=2, sort_keys=True)
