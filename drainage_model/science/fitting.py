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
  [unit],
  ...`` comment line gives the units. Other columns are ignored.

Model. Each file has its scenario; the fitted parameters replace the same dotted parameters in
every one of them. The residuals are ``(model - data)/sigma`` at the data times, for the central
gap (``sigma_gap``) and, with ``use_force``, for the force (``sigma_force``); the sigmas only
weight the two observables against each other. The model values come from
:func:`~drainage_model.solver.simulation.simulate` with ``profile_times`` = the data times (the
integrator's own interpolant, no resampling), on coarser numerics than a production run
(``radial_nodes = 120``, ``rtol = 1e-6`` by default: the fit evaluates the model tens of times).
If a model run reaches contact before the last data time, its later gaps are 0.

Uncertainty. ``scipy.optimize.least_squares`` (trust-region reflective, bounds ``h_s >= 0``,
``E > 0``) with a forward-difference Jacobian whose steps are large against the solver's
tolerance-level noise. The covariance is ``s^2 (J^T J)^-1`` at the optimum with the residual
variance ``s^2 = sum(r^2)/(m - n)``; the 95 % interval is ``value +- t_{0.975, m-n} stderr``.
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
]

PathLike = str | os.PathLike[str]


@dataclass(frozen=True)
class FitParameter:
    """A fittable parameter: its dotted scenario name, dimension, SI unit, display unit, the
    internal scale (the optimiser works on value/scale), lower bound (SI) and the minimum
    finite-difference step (SI)."""

    name: str
    dotted: str
    dimension: str
    unit: str
    display_unit: str
    scale: float
    lower: float
    min_step: float


FIT_PARAMETERS: dict[str, FitParameter] = {
    "shifted_plane": FitParameter("shifted_plane", "fluid.shifted_plane", "length", "m", "nm",
                                  1e-9, 0.0, 0.05e-9),
    "youngs_modulus": FitParameter("youngs_modulus", "coating.youngs_modulus", "pressure", "Pa",
                                   "MPa", 1e6, 1e-3, 1e3),
}
#: Relative forward-difference step (of the parameter value), floored by ``min_step``.
FD_RELATIVE_STEP = 2e-3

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


def _comment_units(lines: list[str]) -> dict[str, str]:
    for line in lines:
        text = line.lstrip("#").strip()
        if text.lower().startswith("units:"):
            units = {}
            for part in text[6:].split(","):
                m = _HEADER_NAME.match(part)
                if m and m.group(2) is not None:
                    units[m.group(1)] = m.group(2).strip()
            return units
    return {}


def read_curve(path: PathLike) -> MeasuredCurve:
    """Read a measured drainage curve (see the module docstring for the two formats)."""
    from ..scenario.csv_io import TIMESERIES_COLUMNS, read_scenario_header, read_timeseries
    from ..scenario.units import to_si

    path = Path(path)
    with open(path, encoding="utf-8") as fh:
        raw = fh.read().splitlines()
    comments = [ln for ln in raw if ln.lstrip().startswith("#")]
    body = [ln for ln in raw if ln.strip() and not ln.lstrip().startswith("#")]
    if not body:
        raise FitError(f"{path}: no header row")
    header = [h.strip() for h in body[0].split(",")]
    parsed = []
    for h in header:
        m = _HEADER_NAME.match(h)
        if not m:
            raise FitError(f"{path}: cannot read column name {h!r} (write e.g. 'time [s]')")
        parsed.append((m.group(1), None if m.group(2) is None else m.group(2).strip()))
    names = [n for n, _ in parsed]
    bare = all(u is None for _, u in parsed)
    if bare and all(c in names for c in TIMESERIES_COLUMNS):
        cols = read_timeseries(path)  # our own format, SI
        try:
            scenario = read_scenario_header(path)
        except (ParameterError, ValueError):
            scenario = None
        return MeasuredCurve(cols["time"], cols["central_gap"], cols["hydrodynamic_force"],
                             source=str(path), scenario=scenario)
    units = _comment_units(comments)
    for name in ("time", "central_gap"):
        if name not in names:
            raise FitError(f"{path}: missing column {name!r} (found {header})")
    factors = {}
    for (name, unit), text in zip(parsed, header, strict=True):
        if name not in COLUMN_DIMENSIONS:
            continue
        unit = unit if unit is not None else units.get(name)
        if unit is None:
            raise FitError(f"{path}: no unit for column {name!r}: write it as "
                           f"'{name} [unit]' (e.g. 'time [s]', 'central_gap [nm]')")
        factors[name] = to_si(f"1 {unit}", COLUMN_DIMENSIONS[name],
                              f"{path}: column {text!r}")
    if len(body) < 3:
        raise FitError(f"{path}: need at least 2 data rows")
    try:
        data = np.loadtxt(body[1:], delimiter=",", ndmin=2, dtype=float)
    except ValueError as exc:
        raise FitError(f"{path}: cannot read the numbers ({' '.join(str(exc).split())})") \
            from None
    if data.shape[1] != len(names):
        raise FitError(f"{path}: {data.shape[1]} values per row, {len(names)} column names")
    col = {n: data[:, i] * factors[n] for i, n in enumerate(names) if n in factors}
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
    run = simulate(dc.replace(scenario, protocol=pr))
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
    """Fitted values (SI), standard errors, 95 % intervals and the fit's bookkeeping."""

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

    def as_dict(self) -> dict[str, dict[str, Any]]:
        """``{"shifted_plane": {"value", "stderr", "ci95_low", "ci95_high", "unit",
        "initial"}, ...}`` in SI (the content of ``fit.json``)."""
        out = {}
        for i, name in enumerate(self.names):
            out[name] = {"value": float(self.values[i]), "stderr": float(self.stderr[i]),
                         "ci95_low": float(self.ci95[i, 0]), "ci95_high": float(self.ci95[i, 1]),
                         "unit": FIT_PARAMETERS[name].unit, "initial": float(self.initial[i])}
        return out

    def summary(self) -> str:
        from ..scenario.units import format_quantity

        lines = [f"fit of {len(self.curves)} curve(s), {self.n_points} residuals, "
                 f"{len(self.names)} parameter(s): {self.nfev} model evaluations, "
                 f"{self.wall_time:.1f} s" + ("" if self.success else f" ({self.message})")]
        for i, name in enumerate(self.names):
            u = FIT_PARAMETERS[name].display_unit
            lines.append(
                f"  {name} = {format_quantity(self.values[i], u, 5)} "
                f"+- {format_quantity(self.stderr[i], u, 3)} (1 sigma); 95 % interval "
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

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        f0 = self.residuals(x)
        J = np.empty((f0.size, x.size))
        for j, spec in enumerate(self.specs):
            step = max(FD_RELATIVE_STEP * abs(x[j]), spec.min_step / spec.scale)
            xp = np.array(x, dtype=float)
            xp[j] += step
            J[:, j] = (self.residuals(xp) - f0) / step
        return J


def fit_curves(curves: Sequence[MeasuredCurve], scenarios: Sequence[Any],
               parameters: Sequence[str] = ("shifted_plane",), *,
               initial: Mapping[str, float] | None = None, radial_nodes: int | None = 120,
               rtol: float | None = 1e-6, use_force: bool = False, sigma_gap: float = 1e-9,
               sigma_force: float = 1e-6, max_nfev: int = 60,
               log: Callable[[str], None] | None = None) -> FitResult:
    """Fit ``parameters`` (keys of :data:`FIT_PARAMETERS`), shared by all curves, by least
    squares. ``scenarios``: one per curve (or one for all). ``initial``: starting values (SI)
    by name; default: the first scenario's values. ``radial_nodes``/``rtol`` set the inner
    simulations' numerics (``None``: keep the scenario's)."""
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
    scenarios = [fit_numerics(s, radial_nodes, rtol) for s in scenarios]
    initial = dict(initial or {})
    for key in initial:
        if key not in names:
            raise FitError(f"initial value for {key!r}, which is not fitted (fitted: "
                           f"{', '.join(names)})")
    from ..scenario.toml_io import flatten_scenario

    flat0 = flatten_scenario(scenarios[0])
    x0_si = np.array([float(initial.get(s.name, flat0[s.dotted])) for s in specs])
    for s, v in zip(specs, x0_si, strict=True):
        if not v >= s.lower:
            raise FitError(f"initial {s.name} = {v!r} {s.unit} is below its bound {s.lower!r}")
    if use_force and not any(c.hydrodynamic_force is not None for c in curves):
        raise FitError("use_force: no data file has a hydrodynamic_force column")
    prob = _Problem(curves, scenarios, specs, use_force, sigma_gap, sigma_force, log)
    scale = prob.scale
    lower = np.array([s.lower for s in specs]) / scale
    x0 = x0_si / scale
    res = least_squares(prob.residuals, x0, jac=prob.jacobian, bounds=(lower, np.inf),
                        method="trf", x_scale="jac", xtol=1e-6, ftol=1e-8, gtol=1e-10,
                        max_nfev=max_nfev)
    m, n = res.fun.size, res.x.size
    dof = max(m - n, 1)
    s2 = float(res.fun @ res.fun) / dof
    J = res.jac
    # covariance (scaled units) via SVD: robust when J^T J is nearly singular
    _, sv, vt = np.linalg.svd(J, full_matrices=False)
    tiny = np.finfo(float).eps * max(J.shape) * (sv[0] if sv.size else 0.0)
    if sv.size == n and np.all(sv > tiny):
        cov = (vt.T / sv**2) @ vt * s2
    else:  # a parameter the data do not determine
        cov = np.full((n, n), np.inf)
    cov_si = cov * np.outer(scale, scale)
    values = res.x * scale
    stderr = np.sqrt(np.diag(cov_si))
    q = float(student_t.ppf(0.975, dof))
    ci = np.column_stack([values - q * stderr, values + q * stderr])
    _, gaps, forces = prob.evaluate(res.x)
    fitted = [prob.scenario(i, values) for i in range(len(curves))]
    return FitResult(names=names, values=values, stderr=stderr, ci95=ci, covariance=cov_si,
                     initial=x0_si, residual_rms=math.sqrt(float(np.mean(res.fun**2))),
                     n_points=m, dof=dof, nfev=prob.nfev, success=bool(res.success),
                     message=str(res.message), curves=curves, scenarios=fitted,
                     model_gap=gaps, model_force=forces, sigma_gap=sigma_gap,
                     use_force=use_force, wall_time=time.perf_counter() - wall0)


# ------------------------------------------------------------------------------------ output
def plot_fit(result: FitResult, path: PathLike) -> Path:
    """Data vs fitted model (central gap, log scale) and the residuals, one colour per file."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    from ..scenario.units import format_quantity

    fig = Figure(figsize=(6.4, 5.6), dpi=110, layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=[2.4, 1])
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
    top.set_yscale("log")
    top.set_ylabel("central gap h(0) (nm)")
    fitted = ", ".join(
        f"{n} = {format_quantity(result.values[i], FIT_PARAMETERS[n].display_unit, 4)} "
        f"$\\pm$ {format_quantity(result.stderr[i], FIT_PARAMETERS[n].display_unit, 2)}"
        for i, n in enumerate(result.names))
    top.set_title(f"fit: {fitted}".replace("_", " "), fontsize=9)
    top.legend(fontsize=7)
    top.grid(alpha=0.3, which="both")
    bottom.axhline(0.0, color="0.4", lw=0.8)
    bottom.set_xlabel("time (s)")
    bottom.set_ylabel("data - fit (nm)")
    bottom.grid(alpha=0.3)
    path = Path(path)
    fig.savefig(path, dpi=110)
    return path


def write_fit_json(result: FitResult, path: PathLike) -> Path:
    """``fit.json``: :meth:`FitResult.as_dict` as JSON (SI)."""
    path = Path(path)
    path.write_text(json.dumps(result.as_dict(), indent=2) + "\n", encoding="utf-8")
    return path


def parse_initial(items: Sequence[str]) -> dict[str, float]:
    """``["shifted_plane=10 nm", ...]`` -> ``{"shifted_plane": 1e-08}`` (SI)."""
    from ..scenario.units import to_si

    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or name not in FIT_PARAMETERS:
            raise FitError(f"--initial {item!r}: expected NAME=VALUE with NAME one of "
                           f"{', '.join(FIT_PARAMETERS)}")
        out[name] = to_si(value.strip(), FIT_PARAMETERS[name].dimension, f"initial {name}")
    return out
