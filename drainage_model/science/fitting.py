"""Least-squares fit of model parameters (the shifted plane h_s, optionally Young's modulus E) to
measured drainage curves, as the paper does for h_s: one value shared by several experiments
(Wang & Frechette 2018, "we use the drainage data from multiple experiments ... and select a
single shifted plane value").

Data files (:func:`read_curve`) hold the columns ``time`` and ``central_gap`` and optionally
``hydrodynamic_force``, in one of two forms:

* our own ``timeseries.csv`` (:mod:`drainage_model.scenario.csv_io`, SI, read with
  :func:`~drainage_model.scenario.csv_io.read_timeseries`); its comment header also carries the
  scenario, used when no scenario file is given;
* a plain CSV whose header names carry units in brackets, e.g.
  ``time [s],central_gap [nm],hydrodynamic_force [mN]`` (parsed with pint through
  :func:`drainage_model.scenario.units.to_si`). Bare names are accepted when a ``# units: name
  [unit], ...`` comment line gives the units. Other columns are ignored. Spreadsheet exports
  are read as they come (python's :mod:`csv`: a UTF-8 byte-order mark, quoted names, a ``;``
  or tab delimiter, comment and blank lines); a decimal comma is an error, never a number.

Model. Each file has its scenario; the fitted parameters replace the same dotted parameters in
every one of them. The residuals are ``(model - data)/sigma`` at the data times, for the central
gap (``sigma_gap``) and, with ``use_force``, for the force (``sigma_force``); the sigmas only
weight the two observables against each other. The model values come from
:func:`~drainage_model.solver.simulation.simulate` with ``profile_times`` = the data times (the
integrator's own interpolant, no resampling), on coarser numerics than a production run
(``radial_nodes = 120``, ``rtol = 1e-6`` by default: the fit evaluates the model tens of times).
If a model run reaches contact before the last data time, its later gaps are 0.

Start. Starting values (``initial``, SI, or the scenario's) must lie in each parameter's
plausible range (:attr:`FitParameter.plausible`), which catches a bare number in the wrong unit.
When h_s is fitted, a coarse bracketing scan of h_s on the grid 0, 1, 3, 10, 30, ... nm walks
downhill from the start before the local fit; the local fit starts at the lowest point found
(never on the bound h_s = 0, where the trust-region steps vanish).

Uncertainty. ``scipy.optimize.least_squares`` (trust-region reflective, bounds ``h_s >= 0``,
``E > 0``) with a forward-difference Jacobian whose steps are large against the solver's
tolerance-level noise. The covariance is ``s^2 (J^T J)^-1`` at the optimum with the residual
variance ``s^2 = sum(r^2)/(m - n)``; the 95 % interval is ``value +- t_{0.975, m-n} stderr``
(Wald), unless that crosses the parameter's bound: then it is the profile-likelihood interval
(the parameters where the cost, the others re-fitted, exceeds its minimum by at most
``t^2 s^2``), which stays inside the bound.

Checks. The fit is flagged (:attr:`FitResult.warnings`; ``drainage fit`` exits with status 1)
when it did not converge, when a standard error is infinite, or when the residual rms of an
observable exceeds :data:`RMS_WARNING_FACTOR` times the larger of its sigma and the data's own
scatter (:func:`data_scatter`, from third differences).
"""

from __future__ import annotations

import dataclasses as dc
import json
import math
import os
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..scenario.errors import ParameterError

__all__ = [
    "FIT_PARAMETERS",
    "MeasuredCurve",
    "FitResult",
    "FitError",
    "ModelRunError",
    "read_curve",
    "model_curve",
    "fit_curves",
    "plot_fit",
    "write_fit_json",
    "parse_initial",
    "data_scatter",
]

PathLike = str | os.PathLike[str]


@dataclass(frozen=True)
class FitParameter:
    """A fittable parameter: its dotted scenario name, dimension, SI unit, display unit, the
    internal scale (the optimiser works on value/scale), lower bound (SI), the minimum
    finite-difference step (SI) and the plausible range of starting values (SI, ``plausible``;
    it catches a bare number in the wrong unit, e.g. ``shifted_plane=10`` read as 10 m)."""

    name: str
    dotted: str
    dimension: str
    unit: str
    display_unit: str
    scale: float
    lower: float
    min_step: float
    plausible: tuple[float, float] = (0.0, math.inf)


FIT_PARAMETERS: dict[str, FitParameter] = {
    # h_s: slip lengths reported for smooth and rough walls are nm to a few um; 100 um is far
    # beyond the film thicknesses (~ um) the model describes.
    "shifted_plane": FitParameter("shifted_plane", "fluid.shifted_plane", "length", "m", "nm",
                                  1e-9, 0.0, 0.05e-9, (0.0, 100e-6)),
    # E: soft gels (~100 Pa) to stiff solids (~TPa).
    "youngs_modulus": FitParameter("youngs_modulus", "coating.youngs_modulus", "pressure", "Pa",
                                   "MPa", 1e6, 1e-3, 1e3, (100.0, 10e12)),
    # a viscoelastic coating's retardation (Kelvin-Voigt) or relaxation (standard linear
    # solid) time: ms to hours (the scenario must have that rheology)
    "retardation_time": FitParameter("retardation_time", "coating.retardation_time", "time",
                                     "s", "s", 1.0, 0.0, 1e-4, (1e-6, 1e6)),
    "relaxation_time": FitParameter("relaxation_time", "coating.relaxation_time", "time", "s",
                                    "s", 1.0, 0.0, 1e-4, (1e-6, 1e6)),
}
#: Relative forward-difference step (of the parameter value), floored by ``min_step``.
FD_RELATIVE_STEP = 2e-3
#: Coarse grid (nm) of the bracketing scan of h_s before the local fit (:func:`fit_curves`).
SHIFTED_PLANE_SCAN_NM: tuple[float, ...] = (0.0, 1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1e3, 3e3,
                                            1e4, 3e4, 1e5)
#: A fit is flagged (warning, exit status 1) when an observable's residual rms exceeds this
#: factor times max(the data's own scatter, that observable's sigma).
RMS_WARNING_FACTOR = 5.0
#: A data file whose largest central gap exceeds this factor times the scenario's
#: ``apparatus.initial_gap`` is rejected (a column in the wrong unit, or the wrong scenario).
GAP_PLAUSIBILITY_FACTOR = 100.0

COLUMN_DIMENSIONS = {"time": "time", "central_gap": "length", "hydrodynamic_force": "force"}
_HEADER_NAME = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(?:\[(.*)\])?\s*$")


class FitError(ValueError):
    """Bad fit input (data file, parameter name, scenario count)."""


class ModelRunError(FitError):
    """A model run inside the fit failed (the solver gave up)."""


# ------------------------------------------------------------------------------- data files
@dataclass
class MeasuredCurve:
    """One measured drainage curve (SI): strictly increasing ``time``, ``central_gap`` and
    optionally ``hydrodynamic_force``; ``source`` names the file; ``scenario`` is the scenario
    stored in the file's header (our own format) or ``None``."""

    time: np.ndarray
    central_gap: np.ndarray
    hydrodynamic_force: np.ndarray | None = None
    source: str = ""
    scenario: Any = None

    def __post_init__(self) -> None:
        self.time = np.asarray(self.time, dtype=float)
        self.central_gap = np.asarray(self.central_gap, dtype=float)
        where = f"{self.source}: " if self.source else ""
        if self.time.ndim != 1 or self.time.size < 2:
            raise FitError(f"{where}need at least 2 data rows")
        if self.central_gap.shape != self.time.shape:
            raise FitError(f"{where}time and central_gap have different lengths")
        cols = [("time", self.time), ("central_gap", self.central_gap)]
        if self.hydrodynamic_force is not None:
            self.hydrodynamic_force = np.asarray(self.hydrodynamic_force, dtype=float)
            if self.hydrodynamic_force.shape != self.time.shape:
                raise FitError(f"{where}hydrodynamic_force has a different length")
            cols.append(("hydrodynamic_force", self.hydrodynamic_force))
        for name, col in cols:
            if not np.all(np.isfinite(col)):
                raise FitError(f"{where}column {name!r} has non-finite values")
        if self.time[0] < 0.0:
            raise FitError(f"{where}times must be >= 0 s (t = 0: motor start)")
        if np.any(np.diff(self.time) <= 0.0):
            raise FitError(f"{where}times must be strictly increasing")


def read_curve(path: PathLike) -> MeasuredCurve:
    """Read a measured drainage curve (see the module docstring for the two formats).

    The file is read by :func:`~drainage_model.scenario.csv_io.read_csv_table` (python's
    :mod:`csv`: BOM, quoted names, ``,``/``;``/tab delimiter, comment and blank lines). Only
    the columns ``time``, ``central_gap`` and ``hydrodynamic_force`` are read; any other
    column (a sample name, a note, a column whose name is not ``name [unit]``) is ignored.
    Errors are :class:`FitError` naming the file, and for a bad cell its line and column."""
    from ..scenario.csv_io import (
        TIMESERIES_COLUMNS,
        CsvFormatError,
        comment_units,
        read_csv_table,
        read_scenario_header,
        read_timeseries,
    )
    from ..scenario.units import to_si

    path = Path(path)
    try:
        table = read_csv_table(path)
        parsed: dict[str, tuple[int, str | None]] = {}
        for i, text in enumerate(table.names):
            m = _HEADER_NAME.match(text)
            if not m or m.group(1) not in COLUMN_DIMENSIONS:
                continue  # another column: ignored
            name = m.group(1)
            if name in parsed:
                raise FitError(f"{path}: column {name!r} appears twice (line "
                               f"{table.header_line}: {list(table.names)})")
            parsed[name] = (i, None if m.group(2) is None else m.group(2).strip())
        if set(TIMESERIES_COLUMNS) <= set(table.names):  # our own format, SI
            cols = read_timeseries(path)
            try:
                scenario = read_scenario_header(path)
            except (ParameterError, ValueError):
                scenario = None
            return MeasuredCurve(cols["time"], cols["central_gap"], cols["hydrodynamic_force"],
                                 source=str(path), scenario=scenario)
        for name in ("time", "central_gap"):
            if name not in parsed:
                raise FitError(f"{path}: missing column {name!r} (found "
                               f"{list(table.names)}; write e.g. 'time [s]')")
        units = comment_units(table.comments, _HEADER_NAME)
        col = {}
        for name, (i, unit) in parsed.items():
            unit = unit if unit is not None else units.get(name)
            if unit is None:
                raise FitError(f"{path}: no unit for column {name!r}: write it as "
                               f"'{name} [unit]' (e.g. 'time [s]', 'central_gap [nm]')")
            factor = to_si(f"1 {unit}", COLUMN_DIMENSIONS[name],
                           f"{path}: column {table.names[i]!r}")
            col[name] = table.numbers(i) * factor
    except CsvFormatError as exc:
        raise FitError(str(exc)) from None
    if len(table.rows) < 2:
        raise FitError(f"{path}: need at least 2 data rows (found {len(table.rows)})")
    return MeasuredCurve(col["time"], col["central_gap"], col.get("hydrodynamic_force"),
                         source=str(path))


# ------------------------------------------------------------------------------------ model
def fit_numerics(scenario, radial_nodes: int | None, rtol: float | None):
    """``scenario`` with the fit's (coarser) numerics."""
    changes = {}
    if radial_nodes is not None:
        changes["radial_nodes"] = int(radial_nodes)
    if rtol is not None:
        changes["rtol"] = float(rtol)
    if not changes:
        return scenario
    return dc.replace(scenario, numerics=dc.replace(scenario.numerics, **changes))


def model_curve(scenario, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, Any]:
    """Central gap and force of ``scenario`` at ``times`` (strictly increasing, >= 0): one
    :func:`simulate` run with ``profile_times = times`` and ``end_time = times[-1]``. After a
    contact the gap is 0 and the force stays at its contact value. Returns ``(gap, force,
    result)``."""
    from ..physics.radial_grid import RadialGrid
    from ..solver.simulation import simulate

    times = np.asarray(times, dtype=float)
    end = float(times[-1])
    pr = dc.replace(scenario.protocol, end_time=end, output_interval=end,
                    profile_times=tuple(times.tolist()))
    # the model evaluations of a fit need no error estimate of their own (no companion run);
    # an elastic coating is never swapped for the rigid wall's ODE mid-fit (a stiff one would
    # be, under an accuracy target): the objective must keep its dependence on E and delta
    shortcuts = None if scenario.coating.model == "rigid" else False
    run = simulate(dc.replace(scenario, protocol=pr), error_estimate=False, shortcuts=shortcuts)
    gap = np.zeros(times.size)
    force = np.zeros(times.size)
    if run.profiles:
        weights = RadialGrid(run.profiles[0].r).force_weights  # the solver's W (p_N = 0)
        got = np.array([p.time for p in run.profiles])
        idx = np.searchsorted(times, got)
        gap[idx] = [p.gap[0] for p in run.profiles]
        force[idx] = [weights @ p.pressure[: weights.size] for p in run.profiles]
        n = len(run.profiles)
        if n < times.size:  # contact before the end: the gap is closed
            force[n:] = run.hydrodynamic_force[-1]
    elif run.contact is not None:
        force[:] = run.hydrodynamic_force[-1]
    return gap, force, run


# -------------------------------------------------------------------------------------- fit
@dataclass
class FitResult:
    """Fitted values (SI), standard errors, 95 % intervals and the fit's bookkeeping.

    ``interval[i]`` says how ``ci95[i]`` was found: ``"wald"`` (value +- t stderr) or
    ``"profile"`` (profile likelihood, used when the Wald interval crosses the parameter's
    bound). ``warnings`` is empty for a fit that converged, determines its parameters and
    describes the data (residual rms within :data:`RMS_WARNING_FACTOR` of the scatter);
    otherwise it says what is wrong and the ``drainage fit`` command exits with status 1."""

    names: list[str]
    values: np.ndarray
    stderr: np.ndarray
    ci95: np.ndarray          # shape (n, 2)
    covariance: np.ndarray    # SI
    initial: np.ndarray
    residual_rms: float       # in units of sigma (the gap's sigma for gap-only fits)
    n_points: int
    dof: int
    nfev: int
    success: bool
    message: str
    curves: list[MeasuredCurve]
    scenarios: list[Any]      # the fitted scenarios, one per curve
    model_gap: list[np.ndarray] = field(default_factory=list)
    model_force: list[np.ndarray] = field(default_factory=list)
    sigma_gap: float = 1e-9
    use_force: bool = False
    wall_time: float = 0.0
    interval: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    scan_start: np.ndarray | None = None  # start of the local fit after the scan (SI)

    @property
    def ok(self) -> bool:
        """True when the fit has no warnings."""
        return not self.warnings

    def as_dict(self) -> dict[str, dict[str, Any]]:
        """``{"shifted_plane": {"value", "stderr", "ci95_low", "ci95_high", "interval", "unit",
        "initial"}, ...}`` in SI (the content of ``fit.json``)."""
        out = {}
        for i, name in enumerate(self.names):
            out[name] = {"value": float(self.values[i]), "stderr": float(self.stderr[i]),
                         "ci95_low": float(self.ci95[i, 0]), "ci95_high": float(self.ci95[i, 1]),
                         "interval": self.interval[i] if self.interval else "wald",
                         "unit": FIT_PARAMETERS[name].unit, "initial": float(self.initial[i])}
        return out

    def summary(self) -> str:
        """The fit in user units, as ``drainage fit`` prints it (warnings not included)."""
        from ..scenario.units import format_quantity

        lines = [f"fit of {len(self.curves)} curve(s), {self.n_points} residuals, "
                 f"{len(self.names)} parameter(s): {self.nfev} model evaluations, "
                 f"{self.wall_time:.1f} s" + ("" if self.success else f" ({self.message})")]
        for i, name in enumerate(self.names):
            u = FIT_PARAMETERS[name].display_unit
            how = " (profile likelihood)" if self.interval and self.interval[i] == "profile" \
                else ""
            lines.append(
                f"  {name} = {format_quantity(self.values[i], u, 5)} "
                f"+- {format_quantity(self.stderr[i], u, 3)} (1 sigma); 95 % interval{how} "
                f"[{format_quantity(self.ci95[i, 0], u, 5)}, "
                f"{format_quantity(self.ci95[i, 1], u, 5)}]")
        if self.use_force:
            lines.append(f"  residual rms: {self.residual_rms:.3g} (gap and force residuals "
                         "in units of their sigmas)")
        else:
            lines.append("  residual rms: "
                         + format_quantity(self.residual_rms * self.sigma_gap, "nm", 3))
        return "\n".join(lines)


class _Problem:
    """Residuals and forward-difference Jacobian of the fit, with a cache by parameter vector."""

    def __init__(self, curves, scenarios, specs, use_force, sigma_gap, sigma_force, log):
        self.curves = curves
        self.scenarios = scenarios
        self.specs = specs
        self.use_force = use_force
        self.sigma_gap = sigma_gap
        self.sigma_force = sigma_force
        self.log = log
        self.nfev = 0
        self._cache: dict[tuple, tuple[np.ndarray, list, list]] = {}
        self.scale = np.array([s.scale for s in specs])

    def scenario(self, i: int, x_si: np.ndarray):
        from ..scenario.toml_io import scenario_from_flat

        return scenario_from_flat({s.dotted: float(v) for s, v in zip(self.specs, x_si,
                                                                      strict=True)},
                                  base=self.scenarios[i])

    def evaluate(self, x: np.ndarray):
        key = tuple(float(v) for v in x)
        if key not in self._cache:
            from ..solver.stepper import DrainageSolverError

            x_si = np.asarray(x) * self.scale
            res, gaps, forces = [], [], []
            for i, c in enumerate(self.curves):
                try:
                    gap, force, _ = model_curve(self.scenario(i, x_si), c.time)
                except DrainageSolverError as exc:
                    raise ModelRunError(f"model run failed for {c.source or f'curve {i}'} at "
                                        f"{self._text(x_si)}: {exc}") from None
                gaps.append(gap)
                forces.append(force)
                res.append((gap - c.central_gap) / self.sigma_gap)
                if self.use_force and c.hydrodynamic_force is not None:
                    res.append((force - c.hydrodynamic_force) / self.sigma_force)
            self.nfev += 1
            if self.log is not None:
                r = np.concatenate(res)
                self.log(f"  eval {self.nfev}: {self._text(x_si)}, "
                         f"rms {math.sqrt(np.mean(r**2)):.4g}")
            self._cache[key] = (np.concatenate(res), gaps, forces)
        return self._cache[key]

    def _text(self, x_si) -> str:
        return ", ".join(f"{s.name} = {v:.6g} {s.unit}"
                         for s, v in zip(self.specs, x_si, strict=True))

    def residuals(self, x: np.ndarray) -> np.ndarray:
        return self.evaluate(x)[0]

    def cost(self, x: np.ndarray) -> float:
        """Sum of squared residuals at ``x`` (scaled units)."""
        r = self.residuals(np.asarray(x, dtype=float))
        return float(r @ r)

    def jacobian(self, x: np.ndarray, columns: Sequence[int] | None = None) -> np.ndarray:
        f0 = self.residuals(x)
        columns = range(x.size) if columns is None else columns
        J = np.empty((f0.size, len(columns)))
        for k, j in enumerate(columns):
            spec = self.specs[j]
            step = max(FD_RELATIVE_STEP * abs(x[j]), spec.min_step / spec.scale)
            xp = np.array(x, dtype=float)
            xp[j] += step
            J[:, k] = (self.residuals(xp) - f0) / step
        return J


def _scan_shifted_plane(prob: _Problem, x0: np.ndarray, j: int) -> np.ndarray:
    """Coarse bracketing scan of h_s (index ``j``, in nm) before the local fit, the other
    parameters held at ``x0``: walk the grid :data:`SHIFTED_PLANE_SCAN_NM` (with the start
    inserted) from the start downhill while the cost falls (ties go toward smaller h_s: a
    plateau of runs that all reach contact early). Returns the start of the local fit: the
    lowest point found, or, when that is the bound h_s = 0, half way to the next grid point,
    so that the trust-region iteration does not start on its bound (where its steps, scaled
    by the distance to the bound, vanish: a start at h_s = 0 used to stop there)."""
    grid = sorted(set(SHIFTED_PLANE_SCAN_NM) | {float(x0[j])})

    costs: dict[int, float] = {}

    def cost(i: int) -> float:
        if i not in costs:
            x = np.array(x0, dtype=float)
            x[j] = grid[i]
            try:
                costs[i] = prob.cost(x)
            except ModelRunError:  # a grid point the solver cannot run is no minimum
                costs[i] = math.inf
        return costs[i]

    i = grid.index(float(x0[j]))
    best = cost(i)
    step = 0
    if i > 0 and cost(i - 1) <= best:
        step = -1
    elif i + 1 < len(grid) and cost(i + 1) < best:
        step = 1
    while step:
        best = cost(i + step)
        i += step
        nxt = i + step
        if not 0 <= nxt < len(grid):
            break
        c = cost(nxt)
        if c < best or (step < 0 and c == best):
            continue
        break
    x = np.array(x0, dtype=float)
    x[j] = grid[i] if grid[i] > 0.0 else 0.5 * grid[1]
    return x


def _profile_interval(prob: _Problem, x_opt: np.ndarray, j: int, lower: float,
                      delta: float, half_width: float) -> tuple[float, float]:
    """95 % profile-likelihood interval of parameter ``j`` (scaled units): the set of
    ``theta >= lower`` where the profile cost (the cost with the other parameters re-fitted)
    exceeds its minimum by at most ``delta = t^2 s^2`` (the likelihood-ratio form of the
    Student interval, equal to the Wald interval for a linear model; Bates & Watts 1988,
    Nonlinear Regression Analysis, ch. 6). Ends are found by Brent's method to 1 % of
    ``half_width`` (the Wald half width); an end at the bound is the bound itself."""
    from scipy.optimize import brentq, least_squares

    x_opt = np.asarray(x_opt, dtype=float)
    others = [k for k in range(x_opt.size) if k != j]
    lows = np.array([prob.specs[k].lower / prob.specs[k].scale for k in others])
    inner = {"y": x_opt[others]}

    def profile(theta: float) -> float:
        x = x_opt.copy()
        x[j] = theta
        if not others:
            return prob.cost(x)

        def full(y):
            z = x.copy()
            z[others] = y
            return z

        r = least_squares(lambda y: prob.residuals(full(y)), np.maximum(inner["y"], lows),
                          jac=lambda y: prob.jacobian(full(y), others), bounds=(lows, np.inf),
                          method="trf", x_scale="jac", xtol=1e-4, ftol=1e-6, max_nfev=20)
        inner["y"] = r.x
        return float(r.fun @ r.fun)

    s_min = profile(x_opt[j])

    def g(theta: float) -> float:
        return profile(theta) - s_min - delta

    xtol = 0.01 * half_width
    lo = lower
    if g(lower) > 0.0:
        lo = brentq(g, lower, x_opt[j], xtol=xtol, maxiter=30)
    inner["y"] = x_opt[others]
    hi = x_opt[j] + half_width
    for _ in range(8):
        if g(hi) > 0.0:
            break
        hi = x_opt[j] + 2.0 * (hi - x_opt[j])
    else:
        return lo, math.inf
    hi = brentq(g, x_opt[j], hi, xtol=xtol, maxiter=30)
    return lo, hi


def data_scatter(values: np.ndarray) -> float:
    """Scatter (standard deviation) of the noise on a smooth measured curve, from the data
    alone: the median absolute deviation of its third differences, which remove a locally
    quadratic trend, scaled to a standard deviation (1.4826 MAD for Gaussian noise, and
    var(third difference) = 20 sigma^2 for white noise). 0 for fewer than 8 points."""
    y = np.asarray(values, dtype=float)
    if y.size < 8:
        return 0.0
    d3 = np.diff(y, 3)
    return float(1.4826 * np.median(np.abs(d3 - np.median(d3))) / math.sqrt(20.0))


def _fit_warnings(curves, gaps, forces, use_force, sigma_gap, sigma_force, names, stderr,
                  success, message) -> list[str]:
    from ..scenario.units import format_quantity

    out = []
    if not success:
        out.append(f"the fit did not converge ({message})")
    for name, err in zip(names, stderr, strict=True):
        if not math.isfinite(err):
            out.append(f"{name} is not determined by the data (its standard error is {err}): "
                       "fit fewer parameters or add curves")
    checks = [("central gap", "nm", sigma_gap,
               [(g, c.central_gap) for g, c in zip(gaps, curves, strict=True)])]
    if use_force:
        checks.append(("force", "uN", sigma_force,
                       [(f, c.hydrodynamic_force) for f, c in zip(forces, curves, strict=True)
                        if c.hydrodynamic_force is not None]))
    for label, unit, sigma, pairs in checks:
        diff = np.concatenate([m - d for m, d in pairs])
        rms = math.sqrt(float(np.mean(diff**2)))
        n = np.array([d.size for _, d in pairs], dtype=float)
        var = np.array([data_scatter(d) ** 2 for _, d in pairs])
        scatter = math.sqrt(float(n @ var / n.sum()))
        limit = RMS_WARNING_FACTOR * max(scatter, sigma)
        if not rms <= limit:
            out.append(
                f"{label} residual rms {format_quantity(rms, unit, 3)} is "
                f"{rms / max(scatter, sigma):.3g} times max(the data's scatter "
                f"{format_quantity(scatter, unit, 3)}, sigma {format_quantity(sigma, unit, 3)})"
                f" (limit {RMS_WARNING_FACTOR:g}): the model does not describe the data "
                "(a wrong start, scenario or column unit?)")
    return out


#: The coating rheology whose input each viscoelastic fit parameter is.
_RHEOLOGY_OF = {"retardation_time": "kelvin_voigt", "relaxation_time": "standard_linear_solid"}


def _check_rheology(names: Sequence[str], scenarios: Sequence[Any]) -> None:
    """A viscoelastic time is fitted only where the scenario's rheology uses it (else the
    start value would look invalid while the cause is the rheology)."""
    for name in names:
        needed = _RHEOLOGY_OF.get(name)
        if needed is None:
            continue
        for s in scenarios:
            rheology = getattr(s.coating, "rheology", "elastic")
            if rheology != needed:
                raise FitError(
                    f"cannot fit {name}: the scenario's coating.rheology = {rheology!r} has "
                    f"no coating.{name} (it is the input of coating.rheology = {needed!r}; "
                    "set that rheology, and a start value, in the scenario)")


def _check_start(specs: Sequence[FitParameter], x0_si: np.ndarray, origin: Sequence[str]) -> None:
    for s, v, where in zip(specs, x0_si, origin, strict=True):
        lo, hi = s.plausible
        if not (v >= s.lower and lo <= v <= hi):
            raise FitError(f"initial {s.name} = {float(v)!r} {s.unit} ({where}) is outside the "
                           f"plausible range [{lo:g} {s.unit}, {hi:g} {s.unit}]")


def fit_curves(curves: Sequence[MeasuredCurve], scenarios: Sequence[Any],
               parameters: Sequence[str] = ("shifted_plane",), *,
               initial: Mapping[str, float] | None = None, radial_nodes: int | None = 120,
               rtol: float | None = 1e-6, use_force: bool = False, sigma_gap: float = 1e-9,
               sigma_force: float = 1e-6, max_nfev: int = 60, scan: bool = True,
               log: Callable[[str], None] | None = None) -> FitResult:
    """Fit ``parameters`` (keys of :data:`FIT_PARAMETERS`), shared by all curves, by least
    squares. ``scenarios``: one per curve (or one for all). ``initial``: starting values (SI)
    by name; default: the first scenario's values; either must lie in the parameter's
    ``plausible`` range. ``radial_nodes``/``rtol`` set the inner simulations' numerics
    (``None``: keep the scenario's). ``scan``: when h_s is fitted, a coarse bracketing scan
    of h_s (:func:`_scan_shifted_plane`) picks the local fit's start, so that a start at
    h_s = 0 or an order of magnitude off works. ``max_nfev`` bounds the local fit's
    iterations. Problems with the result (not converged, a parameter undetermined, a
    residual far above the data's scatter) are listed in :attr:`FitResult.warnings`."""
    import time

    from scipy.optimize import least_squares
    from scipy.stats import t as student_t

    wall0 = time.perf_counter()
    curves = list(curves)
    if not curves:
        raise FitError("no data curves given")
    scenarios = list(scenarios)
    if len(scenarios) == 1 and len(curves) > 1:
        scenarios = scenarios * len(curves)
    if len(scenarios) != len(curves):
        raise FitError(f"{len(scenarios)} scenarios for {len(curves)} data files: give one "
                       "scenario for all files or one per file")
    names = list(dict.fromkeys(parameters))
    if not names:
        raise FitError("nothing to fit: give at least one parameter")
    for name in names:
        if name not in FIT_PARAMETERS:
            raise FitError(f"cannot fit {name!r} (valid: {', '.join(FIT_PARAMETERS)})")
    specs = [FIT_PARAMETERS[n] for n in names]
    if "youngs_modulus" in names and any(s.coating.model == "rigid" for s in scenarios):
        raise FitError("cannot fit youngs_modulus with a rigid coating")
    _check_rheology(names, scenarios)
    for i, (c, s) in enumerate(zip(curves, scenarios, strict=True)):
        top = float(np.max(c.central_gap))
        h0 = s.apparatus.initial_gap
        if top > GAP_PLAUSIBILITY_FACTOR * h0:
            raise FitError(f"{c.source or f'curve {i + 1}'}: central_gap up to {top:.4g} m is "
                           f"{top / h0:.3g} times the scenario's apparatus.initial_gap = "
                           f"{h0:.4g} m (at most {GAP_PLAUSIBILITY_FACTOR:g} times is "
                           "plausible): check the column's unit (e.g. nm written as [m]) "
                           "and the scenario")
    scenarios = [fit_numerics(s, radial_nodes, rtol) for s in scenarios]
    initial = dict(initial or {})
    for key in initial:
        if key not in names:
            raise FitError(f"initial value for {key!r}, which is not fitted (fitted: "
                           f"{', '.join(names)})")
    from ..scenario.toml_io import flatten_scenario

    flat0 = flatten_scenario(scenarios[0])
    x0_si = np.array([float(initial.get(s.name, flat0[s.dotted])) for s in specs])
    _check_start(specs, x0_si, ["given" if s.name in initial else f"the scenario's {s.dotted}"
                                for s in specs])
    if use_force and not any(c.hydrodynamic_force is not None for c in curves):
        raise FitError("use_force: no data file has a hydrodynamic_force column")
    prob = _Problem(curves, scenarios, specs, use_force, sigma_gap, sigma_force, log)
    scale = prob.scale
    lower = np.array([s.lower for s in specs]) / scale
    x0 = x0_si / scale
    start = x0
    if scan and "shifted_plane" in names:
        start = _scan_shifted_plane(prob, x0, names.index("shifted_plane"))
    # never start on a bound (without the scan, e.g. E alone): nudge inside by 1e-3 (scaled)
    start = np.maximum(start, lower + 1e-3 * np.maximum(np.abs(start), 1.0) * (start <= lower))
    res = least_squares(prob.residuals, start, jac=prob.jacobian, bounds=(lower, np.inf),
                        method="trf", x_scale="jac", xtol=1e-6, ftol=1e-8, gtol=1e-10,
                        max_nfev=max_nfev)
    x_opt, fun, J = res.x, res.fun, res.jac
    at_bound = (x_opt > lower) & (x_opt - lower <= 1e-9)
    if at_bound.any():  # TRF approaches an active bound only asymptotically: snap onto it
        snapped = np.where(at_bound, lower, x_opt)
        if prob.cost(snapped) <= float(fun @ fun):
            x_opt, fun = snapped, prob.residuals(snapped)
            J = prob.jacobian(snapped)
    m, n = fun.size, x_opt.size
    dof = max(m - n, 1)
    s2 = float(fun @ fun) / dof
    # covariance (scaled units) via SVD: robust when J^T J is nearly singular
    _, sv, vt = np.linalg.svd(J, full_matrices=False)
    tiny = np.finfo(float).eps * max(J.shape) * (sv[0] if sv.size else 0.0)
    if sv.size == n and np.all(sv > tiny):
        cov = (vt.T / sv**2) @ vt * s2
    else:  # a parameter the data do not determine
        cov = np.full((n, n), np.inf)
    cov_si = cov * np.outer(scale, scale)
    values = x_opt * scale
    stderr = np.sqrt(np.diag(cov_si))
    q = float(student_t.ppf(0.975, dof))
    ci = np.column_stack([values - q * stderr, values + q * stderr])
    how = ["wald"] * n
    for j in range(n):
        if np.isfinite(stderr[j]) and ci[j, 0] < specs[j].lower:
            # the Wald interval crosses the bound: profile likelihood instead
            half = q * stderr[j] / scale[j]
            lo, hi = _profile_interval(prob, x_opt, j, lower[j], q * q * s2, half)
            ci[j] = [lo * scale[j], hi * scale[j]]
            how[j] = "profile"
        ci[j, 0] = max(ci[j, 0], specs[j].lower)
    _, gaps, forces = prob.evaluate(x_opt)
    fitted = [prob.scenario(i, values) for i in range(len(curves))]
    warnings = _fit_warnings(curves, gaps, forces, use_force, sigma_gap, sigma_force, names,
                             stderr, bool(res.success), str(res.message))
    return FitResult(names=names, values=values, stderr=stderr, ci95=ci, covariance=cov_si,
                     initial=x0_si, residual_rms=math.sqrt(float(np.mean(fun**2))),
                     n_points=m, dof=dof, nfev=prob.nfev, success=bool(res.success),
                     message=str(res.message), curves=curves, scenarios=fitted,
                     model_gap=gaps, model_force=forces, sigma_gap=sigma_gap,
                     use_force=use_force, wall_time=time.perf_counter() - wall0,
                     interval=how, warnings=warnings, scan_start=start * scale)


# ------------------------------------------------------------------------------------ output
def plot_fit(result: FitResult, path: PathLike) -> Path:
    """Data vs fitted model and the residuals, one colour per file: the central gap (log
    scale) and, when the fit used the force (``use_force``), a second column with the
    hydrodynamic force (mN) of the files that have one."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    from ..scenario.units import format_quantity

    force_curves = [i for i, c in enumerate(result.curves)
                    if result.use_force and c.hydrodynamic_force is not None]
    ncols = 2 if force_curves else 1
    fig = Figure(figsize=(6.4 * ncols, 5.6), dpi=110, layout="constrained")
    axes = fig.subplots(2, ncols, sharex="col", height_ratios=[2.4, 1], squeeze=False)
    top, bottom = axes[0, 0], axes[1, 0]
    colors = ["tab:blue", "tab:red", "tab:green", "tab:purple", "tab:orange", "tab:brown"]
    for i, c in enumerate(result.curves):
        color = colors[i % len(colors)]
        label = Path(c.source).name if c.source else f"curve {i + 1}"
        every = max(1, c.time.size // 80)
        top.plot(c.time[::every], c.central_gap[::every] * 1e9, "o", ms=3, color=color,
                 alpha=0.6, label=f"data: {label}")
        ok = result.model_gap[i] > 0
        top.plot(c.time[ok], result.model_gap[i][ok] * 1e9, "-", color=color, lw=1.5,
                 label="fit")
        bottom.plot(c.time, (c.central_gap - result.model_gap[i]) * 1e9, ".", ms=3,
                    color=color)
        if i in force_curves:
            ftop, fbottom = axes[0, 1], axes[1, 1]
            ftop.plot(c.time[::every], c.hydrodynamic_force[::every] * 1e3, "o", ms=3,
                      color=color, alpha=0.6, label=f"data: {label}")
            ftop.plot(c.time, result.model_force[i] * 1e3, "-", color=color, lw=1.5,
                      label="fit")
            fbottom.plot(c.time, (c.hydrodynamic_force - result.model_force[i]) * 1e3, ".",
                         ms=3, color=color)
    top.set_yscale("log")
    top.set_ylabel("central gap h(0) (nm)")
    fitted = ", ".join(
        f"{n} = {format_quantity(result.values[i], FIT_PARAMETERS[n].display_unit, 4)} "
        f"$\\pm$ {format_quantity(result.stderr[i], FIT_PARAMETERS[n].display_unit, 2)}"
        for i, n in enumerate(result.names))
    title = f"fit: {fitted}".replace("_", " ")
    if force_curves:
        fig.suptitle(title, fontsize=9)
    else:
        top.set_title(title, fontsize=9)
    top.legend(fontsize=7)
    top.grid(alpha=0.3, which="both")
    bottom.axhline(0.0, color="0.4", lw=0.8)
    bottom.set_xlabel("time (s)")
    bottom.set_ylabel("data - fit (nm)")
    bottom.grid(alpha=0.3)
    if force_curves:
        ftop, fbottom = axes[0, 1], axes[1, 1]
        ftop.set_ylabel("hydrodynamic force F (mN)")
        ftop.legend(fontsize=7)
        ftop.grid(alpha=0.3)
        fbottom.axhline(0.0, color="0.4", lw=0.8)
        fbottom.set_xlabel("time (s)")
        fbottom.set_ylabel("data - fit (mN)")
        fbottom.grid(alpha=0.3)
    path = Path(path)
    fig.savefig(path, dpi=110)
    return path


def write_fit_json(result: FitResult, path: PathLike) -> Path:
    """``fit.json``: :meth:`FitResult.as_dict` as JSON (SI)."""
    path = Path(path)
    path.write_text(json.dumps(result.as_dict(), indent=2) + "\n", encoding="utf-8")
    return path


def parse_initial(items: Sequence[str]) -> dict[str, float]:
    """``["shifted_plane=10 nm", ...]`` -> ``{"shifted_plane": 1e-08}`` (SI). A bare number is
    SI (``shifted_plane=3.5e-8`` is 35 nm). A value outside the parameter's plausible range
    (:attr:`FitParameter.plausible`) is a :class:`FitError`, which for a bare number says in
    which unit it was read (``shifted_plane=10`` would be 10 m)."""
    from ..scenario.units import to_si

    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or name not in FIT_PARAMETERS:
            raise FitError(f"--initial {item!r}: expected NAME=VALUE with NAME one of "
                           f"{', '.join(FIT_PARAMETERS)}")
        spec = FIT_PARAMETERS[name]
        text = value.strip().strip("'\"")
        v = to_si(text, spec.dimension, f"initial {name}")
        lo, hi = spec.plausible
        if not (v >= spec.lower and lo <= v <= hi):
            try:
                float(text)
                bare = (f" (a bare number is SI: {v:g} {spec.unit}; write the unit, e.g. "
                        f"{name}='{text} {spec.display_unit}')")
            except ValueError:
                bare = ""
            raise FitError(f"--initial {item!r}: {name} = {v:g} {spec.unit} is outside the "
                           f"plausible range [{lo:g} {spec.unit}, {hi:g} {spec.unit}]{bare}")
        out[name] = v
    return out
