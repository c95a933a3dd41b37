r"""Reduced modulus of a coating bonded to a rigid substrate from spherical indentation, with
Shull's finite-thickness corrections, as in the supplementary of Wang & Frechette (2018), eq.
S1-S6.

Sources: K. R. Shull, *Contact mechanics and the adhesion of soft solids*, Mater. Sci. Eng. R
36, 1-45 (2002), doi:10.1016/S0927-796X(01)00039-0; K. R. Shull, D. Ahn, W.-L. Chen, C. M.
Flanigan and A. J. Crosby, *Axisymmetric adhesion tests of soft materials*, Macromol. Chem.
Phys. 199, 489-511 (1998), doi:10.1002/(SICI)1521-3935(19980401)199:4<489::AID-MACP489>3.0.CO;2-A.

Notation and signs. A rigid sphere of radius ``R`` indents a layer of thickness ``delta``
(Poisson ratio ``nu``, reduced modulus ``E* = E/(1 - nu^2)``); ``a`` is the contact radius,
``sigma`` the indentation (the displacement of the sphere into the layer, positive inward) and
``F`` the force (positive when the sphere pushes, negative -- tensile -- in an adhesive
contact pulled on). ``x = a/delta``.

Correction factors (eq. S1-S3, :func:`shull_factors`):

.. math::

    f_p = 1 + \beta x^3, \qquad f_\sigma = 0.4 + 0.6 e^{-1.8 x}, \qquad
    \frac{1}{f_c} = 1 + \left(\frac{0.75}{x + x^3} + \frac{2.8 (1 - 2\nu)}{x}\right)^{-1}
                  = 1 + \frac{x}{0.75/(1 + x^2) + 2.8(1 - 2\nu)},

with ``beta = 0.33`` for full friction at the indenter and 0.15 without friction
(:data:`FRICTION_BETA`; ``f_sigma`` and ``f_c`` do not depend on the friction). ``f_p`` corrects
the Hertz load ``P_H = 4 E* a^3/(3R)``, ``f_sigma`` the Hertz indentation ``a^2/R`` and ``f_c``
the compliance of the contact.

Model (the corrected JKR relation, Shull 2002):

.. math::

    \sigma = \frac{a^2}{R} f_\sigma + C (F - P'), \qquad P' = \frac{4 E^* a^3}{3 R} f_p,
    \qquad C = \frac{f_c}{2 E^* a}.

The compliance is ``f_c/(2 E* a)``: ``1/(2 E* a)`` is the flat-punch compliance of a
half-space, so that with all factors 1 (``a/delta -> 0``) the relation is JKR's,
``sigma = a^2/R + (F - P_H)/(2 E* a)``. Multiplying by ``2 E* a`` gives eq. S5, linear in E*:

.. math::

    X E^* = Y, \qquad X = 2a\left(\sigma - \frac{a^2}{R} f_\sigma\right)
                         + f_c \frac{4 a^3}{3 R} f_p, \qquad Y = f_c F

(:func:`regression_variables`; ``X`` in m^2, ``Y`` in N).

*The printed eq. S4 has ``delta`` where ``a`` belongs* (``f_c/(2 E* delta)``): that form is not
the one eq. S5 was rearranged from (S5 carries the factor ``2a``), and it does not reduce to
JKR as ``a/delta -> 0`` (its adhesive term vanishes as ``delta -> infinity``). We implement the
consistent ``a``-form; the ``delta``-form is available as ``compliance_length="thickness"``
for comparison only. The two agree for non-adhesive data (``F = P'``, where the bracket
``sigma - a^2 f_sigma/R`` is 0) and differ when adhesion makes ``F < P'``: adhesive data made with
the ``a``-form and analysed with the ``delta``-form give E* low by 30 % on the loading branch of
a 147 um film (R = 3.175 mm, E* = 1.39 MPa, adhesion energy 0.05 J/m^2, zero load to
a/delta = 1.5), and anywhere from a few % to about 70 % low for other films and ranges
(``tests/science/test_indentation.py``). (The printed S5 also writes ``delta`` for the
indentation and ``a/h`` for ``a/delta``: Shull's symbols.)

Fit (:func:`fit_indentation`). Least squares through the origin: ``E* = sum(XY)/sum(X^2)``.
With the residuals ``r = Y - E* X`` and one fitted parameter, the residual variance is
``s^2 = sum(r^2)/(n - 1)`` and the standard error of the slope ``s/sqrt(sum(X^2))`` (for errors
in ``Y`` that are independent with a common variance: ``Var(sum(XY)/sum(X^2)) =
Var(Y) sum(X^2)/sum(X^2)^2``). Errors in the measured ``a`` and ``sigma`` enter ``X`` too; the
formula neglects them: they bias the slope low by about ``sum(Var X_i)/sum(X_i^2)`` (regression
dilution), which matters when the noise of ``2a sigma`` is not small against ``X``. ``E = E*(1 -
nu^2)`` and its standard error scale by the same factor.

Calibrated range. The factors are empirical fits (Shull et al. 1998; Shull 2002), not
asymptotes of the thin-layer limit: ``f_p`` does not depend on ``nu``, for instance, while a
compressible thin layer and an incompressible one stiffen with different powers of
``a/delta``. We take ``a/delta <= 2`` (:data:`CALIBRATED_MAX_CONTACT_RATIO`) as their
calibrated range -- the range over which the factors are tabulated and checked, up to the point
where ``f_p`` is already 3.6 and ``f_c`` (nu = 0.5) 0.07, i.e. where the corrections dominate the
Hertz terms -- and warn (:attr:`IndentationFit.warnings`) when data go beyond it: E* is then
an extrapolation of the fits.

Adhesive forward model (:func:`shull_forward`, for tests and synthetic data): for an adhesion
energy ``w``, Shull's energy release rate ``G = -(P' - F)^2/2 dC/dA`` (``A = pi a^2``) with the
compliance above, ``G = (P' - F)^2 (f_c - x f_c')/(8 pi E* a^3)``, set equal to ``w`` on the
branch ``F <= P'``; the indentation then follows from the ``a``-form of S4. ``w = 0`` gives
``F = P'`` (the corrected Hertz contact); ``a/delta -> 0`` gives JKR.
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

__all__ = [
    "CALIBRATED_MAX_CONTACT_RATIO",
    "COLUMN_DIMENSIONS",
    "FRICTION_BETA",
    "IndentationData",
    "IndentationFit",
    "IndentationFitError",
    "ShullFactors",
    "fit_indentation",
    "plot_indentation",
    "read_indentation_csv",
    "regression_variables",
    "shull_factors",
    "shull_forward",
    "write_indentation_json",
]

PathLike = str | os.PathLike[str]

#: beta of f_p = 1 + beta (a/delta)^3 (Shull 2002): full friction or no friction at the indenter.
FRICTION_BETA: dict[str, float] = {"full": 0.33, "frictionless": 0.15}
#: Largest a/delta for which the correction factors are taken as calibrated (module docstring).
CALIBRATED_MAX_CONTACT_RATIO = 2.0
#: Columns of an indentation CSV and their physical dimensions.
COLUMN_DIMENSIONS: dict[str, str] = {"force": "force", "indentation": "length",
                                     "contact_radius": "length"}
_HEADER = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(?:\[(.*)\]|\((.*)\))?\s*$")


class IndentationFitError(ValueError):
    """Bad indentation input (a file, a column, a value or a parameter); the message names it."""


class ShullFactors(NamedTuple):
    """Shull's correction factors at ``a/delta`` (floats or arrays, eq. S1-S3)."""

    f_p: Any
    f_sigma: Any
    f_c: Any


# --------------------------------------------------------------------------------- factors
def _check_poisson(nu: float) -> float:
    nu = float(nu)
    if not 0.0 <= nu <= 0.5:
        raise IndentationFitError(f"poisson ratio = {nu!r} is invalid: must be in [0, 0.5]")
    return nu


def _beta(friction: str) -> float:
    if friction not in FRICTION_BETA:
        raise IndentationFitError(f"friction = {friction!r} is invalid: must be one of "
                                  f"{', '.join(repr(k) for k in FRICTION_BETA)}")
    return FRICTION_BETA[friction]


def _check_length(value: float, name: str) -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise IndentationFitError(f"{name} = {v!r} m is invalid: must be > 0 m and finite")
    return v


def shull_factors(a_over_delta: Any, nu: float = 0.5, friction: str = "full") -> ShullFactors:
    """``(f_p, f_sigma, f_c)`` at ``a_over_delta`` (>= 0, scalar or array) for Poisson ratio
    ``nu`` and ``friction`` ``"full"`` (beta = 0.33) or ``"frictionless"`` (beta = 0.15), eq.
    S1-S3. ``f_c`` is evaluated as ``1/(1 + x/(0.75/(1 + x^2) + 2.8(1 - 2 nu)))``, the same
    expression as S3 without its ``0 * inf`` at ``x = 0`` (all factors are 1 there)."""
    nu = _check_poisson(nu)
    beta = _beta(friction)
    x = np.asarray(a_over_delta, dtype=float)
    if np.any(~np.isfinite(x)) or np.any(x < 0.0):
        raise IndentationFitError(f"a/delta = {a_over_delta!r} is invalid: must be >= 0 "
                                  "and finite")
    f_p = 1.0 + beta * x**3
    f_sigma = 0.4 + 0.6 * np.exp(-1.8 * x)
    f_c = 1.0 / (1.0 + x / (0.75 / (1.0 + x**2) + 2.8 * (1.0 - 2.0 * nu)))
    if x.ndim == 0:
        return ShullFactors(float(f_p), float(f_sigma), float(f_c))
    return ShullFactors(f_p, f_sigma, f_c)


def _f_c_derivative(x: np.ndarray, nu: float) -> np.ndarray:
    """d f_c / d x (analytic): with ``u = 0.75/(1 + x^2) + 2.8(1 - 2nu)``, ``f_c = u/(u + x)``."""
    u = 0.75 / (1.0 + x**2) + 2.8 * (1.0 - 2.0 * nu)
    du = -1.5 * x / (1.0 + x**2) ** 2
    return (du * (u + x) - u * (du + 1.0)) / (u + x) ** 2


def shull_forward(contact_radius: Any, *, reduced_modulus: float, radius: float,
                  thickness: float, poisson: float = 0.5, friction: str = "full",
                  adhesion_energy: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """``(force, indentation)`` (N, m) at the contact radii ``contact_radius`` (m) from the
    corrected JKR model of the module docstring (``a``-form compliance ``f_c/(2 E* a)``) for an
    adhesion energy ``adhesion_energy`` (J/m^2, >= 0). An analytic reference for tests and
    synthetic data: :func:`fit_indentation` recovers ``reduced_modulus`` from its output to
    rounding, for any ``adhesion_energy``."""
    a = np.asarray(contact_radius, dtype=float)
    E = float(reduced_modulus)
    R = _check_length(radius, "radius")
    delta = _check_length(thickness, "thickness")
    nu = _check_poisson(poisson)
    w = float(adhesion_energy)
    if not (math.isfinite(w) and w >= 0.0):
        raise IndentationFitError(f"adhesion energy = {w!r} J/m^2 is invalid: must be >= 0")
    if np.any(~(a > 0.0)) or np.any(~np.isfinite(a)):
        raise IndentationFitError("contact radius must be > 0 and finite")
    x = a / delta
    f_p, f_sigma, f_c = shull_factors(x, nu, friction)
    p_prime = 4.0 * E * a**3 * f_p / (3.0 * R)
    stiffening = f_c - x * _f_c_derivative(x, nu)  # -dC/dA * 4 pi E* a^3, > 0
    force = p_prime - np.sqrt(8.0 * math.pi * E * a**3 * w / stiffening)
    indentation = a**2 * f_sigma / R + f_c / (2.0 * E * a) * (force - p_prime)
    return force, indentation


def regression_variables(force: Any, indentation: Any, contact_radius: Any, *, radius: float,
                         thickness: float, poisson: float = 0.5, friction: str = "full",
                         compliance_length: str = "contact_radius",
                         ) -> tuple[np.ndarray, np.ndarray]:
    """``(X, Y)`` of eq. S5-S6, ``X E* = Y``: ``X = 2L(sigma - a^2 f_sigma/R) + f_c 4a^3
    f_p/(3R)`` (m^2) and ``Y = f_c F`` (N), with ``L = a`` (``compliance_length=
    "contact_radius"``, the consistent form) or ``L = delta`` (``"thickness"``, the printed
    S4, for comparison only). Inputs in SI, validated as in :func:`fit_indentation`."""
    F, s, a = _validated_arrays(force, indentation, contact_radius)
    R = _check_length(radius, "radius")
    delta = _check_length(thickness, "thickness")
    if compliance_length == "contact_radius":
        length = a
    elif compliance_length == "thickness":
        length = np.full_like(a, delta)
    else:
        raise IndentationFitError(f"compliance_length = {compliance_length!r} is invalid: "
                                  "must be 'contact_radius' or 'thickness'")
    f_p, f_sigma, f_c = shull_factors(a / delta, poisson, friction)
    X = 2.0 * length * (s - a**2 * f_sigma / R) + f_c * 4.0 * a**3 * f_p / (3.0 * R)
    Y = f_c * F
    return X, Y


def _validated_arrays(force: Any, indentation: Any, contact_radius: Any,
                      lines: Sequence[int] | None = None, source: str = ""
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The three columns as 1-d float arrays of equal length (>= 2), finite, with ``a > 0``.
    Errors name the column, the value and the row (``lines``: 1-based file lines; else the
    0-based index)."""
    where = f"{source}: " if source else ""
    cols = {}
    for name, values in (("force", force), ("indentation", indentation),
                         ("contact_radius", contact_radius)):
        try:
            arr = np.asarray(values, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise IndentationFitError(f"{where}column {name!r}: not numbers") from None
        cols[name] = arr
    sizes = {n: c.size for n, c in cols.items()}
    if len(set(sizes.values())) != 1:
        raise IndentationFitError(f"{where}columns have different lengths ({sizes})")
    n = cols["force"].size
    if n < 2:
        raise IndentationFitError(f"{where}need at least 2 data rows (found {n})")

    def row(i: int) -> str:
        return f"line {lines[i]}" if lines is not None else f"row {i}"

    for name, arr in cols.items():
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            i = int(bad[0])
            raise IndentationFitError(f"{where}{row(i)}, column {name!r}: {float(arr[i])!r} is "
                                      f"not a finite number ({bad.size} such value(s))")
    a = cols["contact_radius"]
    bad = np.flatnonzero(a <= 0.0)
    if bad.size:
        i = int(bad[0])
        raise IndentationFitError(f"{where}{row(i)}, column 'contact_radius': {float(a[i])!r} m "
                                  f"is invalid: the contact radius must be > 0 ({bad.size} "
                                  "such value(s))")
    return cols["force"], cols["indentation"], a


# ------------------------------------------------------------------------------------- fit
@dataclass(frozen=True, eq=False)
class IndentationFit:
    """Result of :func:`fit_indentation` (SI): the reduced modulus ``E*`` and Young's modulus
    ``E = E*(1 - nu^2)`` with their standard errors, the data and regression variables ``X``,
    ``Y`` (eq. S5-S6), the a/delta range and the ``warnings`` (data beyond
    :data:`CALIBRATED_MAX_CONTACT_RATIO`)."""

    reduced_modulus: float
    reduced_modulus_stderr: float
    youngs_modulus: float
    youngs_modulus_stderr: float
    poisson_ratio: float
    friction: str
    radius: float
    thickness: float
    points: int
    contact_ratio_min: float
    contact_ratio_max: float
    residual_rms: float        # N, of Y - E* X
    X: np.ndarray              # m^2
    Y: np.ndarray              # N
    force: np.ndarray
    indentation: np.ndarray
    contact_radius: np.ndarray
    calibrated_max: float = CALIBRATED_MAX_CONTACT_RATIO
    points_beyond_calibration: int = 0
    warnings: tuple[str, ...] = field(default_factory=tuple)
    source: str = ""

    @property
    def beta(self) -> float:
        return FRICTION_BETA[self.friction]

    def as_dict(self) -> dict[str, Any]:
        """The content of ``indent.json`` (SI)."""
        return {
            "reduced_modulus": {"value": self.reduced_modulus,
                                "stderr": self.reduced_modulus_stderr, "unit": "Pa"},
            "youngs_modulus": {"value": self.youngs_modulus,
                               "stderr": self.youngs_modulus_stderr, "unit": "Pa"},
            "poisson_ratio": self.poisson_ratio,
            "friction": self.friction,
            "beta": self.beta,
            "points": self.points,
            "contact_radius_to_thickness": {
                "min": self.contact_ratio_min, "max": self.contact_ratio_max,
                "calibrated_max": self.calibrated_max,
                "points_beyond_calibrated": self.points_beyond_calibration},
            "radius": {"value": self.radius, "unit": "m"},
            "thickness": {"value": self.thickness, "unit": "m"},
            "residual_rms": {"value": self.residual_rms, "unit": "N"},
            "model": "Shull finite-thickness corrections, Wang & Frechette (2018) eq. S5 with "
                     "the compliance f_c/(2 E* a); least squares X E* = Y through the origin",
            "warnings": list(self.warnings),
            "source": self.source,
        }

    def summary(self) -> str:
        """The fit in user units (MPa), as ``drainage indent`` prints it."""
        from ..scenario.units import format_quantity

        def pm(value: float, err: float) -> str:
            return (f"{format_quantity(value, 'MPa', 5)} +- "
                    f"{format_quantity(err, 'MPa', 2)} (1 sigma)")

        rows = [
            ("reduced modulus E*", pm(self.reduced_modulus, self.reduced_modulus_stderr)),
            ("Young's modulus E", pm(self.youngs_modulus, self.youngs_modulus_stderr)
             + f", E = E*(1 - nu^2), nu = {self.poisson_ratio:g}"),
            ("points", str(self.points)),
            ("a/delta range", f"{self.contact_ratio_min:.3g} .. {self.contact_ratio_max:.3g} "
                              f"(calibrated: <= {self.calibrated_max:g})"),
            ("corrections", f"Shull, {self.friction} friction (beta = {self.beta:g}), "
                            f"R = {format_quantity(self.radius, 'mm')}, "
                            f"delta = {format_quantity(self.thickness, 'um')}"),
            ("residual rms", format_quantity(self.residual_rms, "uN", 3) + " (of f_c F)"),
        ]
        width = max(len(label) for label, _ in rows)
        head = f"indentation fit of {self.source}" if self.source else "indentation fit"
        return "\n".join([head] + [f"  {label.ljust(width)}  {value}" for label, value in rows])


def fit_indentation(force: Any, indentation: Any, contact_radius: Any, *, radius: float,
                    thickness: float, poisson: float = 0.5, friction: str = "full",
                    compliance_length: str = "contact_radius", source: str = "",
                    _lines: Sequence[int] | None = None) -> IndentationFit:
    """Fit the reduced modulus E* (Pa) to indentation data (SI: force in N, indentation and
    contact radius in m; one value per row) with Shull's corrections (eq. S5-S6, module
    docstring): least squares of ``X E* = Y`` through the origin, standard error from the
    residual variance with ``n - 1`` degrees of freedom. ``radius`` is the sphere's, ``thickness``
    the coating's (m), ``poisson`` in [0, 0.5], ``friction`` ``"full"`` or ``"frictionless"``.

    Raises :class:`IndentationFitError` for fewer than 2 rows, a non-finite value, a contact
    radius <= 0, bad parameters, ``sum(X^2) = 0`` or a fitted E* <= 0 (message with the value).
    Data with a/delta > :data:`CALIBRATED_MAX_CONTACT_RATIO` are used, and reported in
    :attr:`IndentationFit.warnings`."""
    F, s, a = _validated_arrays(force, indentation, contact_radius, _lines, source)
    nu = _check_poisson(poisson)
    _beta(friction)
    R = _check_length(radius, "radius")
    delta = _check_length(thickness, "thickness")
    X, Y = regression_variables(F, s, a, radius=R, thickness=delta, poisson=nu,
                                friction=friction, compliance_length=compliance_length)
    where = f"{source}: " if source else ""
    sxx = float(X @ X)
    if not sxx > 0.0:
        raise IndentationFitError(f"{where}sum(X^2) = {sxx!r}: the data do not determine E*")
    slope = float(X @ Y) / sxx
    residual = Y - slope * X
    n = F.size
    s2 = float(residual @ residual) / (n - 1)
    stderr = math.sqrt(s2 / sxx)
    if not slope > 0.0:
        raise IndentationFitError(
            f"{where}the data give E* = {slope:.6g} Pa (<= 0): check the signs (force and "
            "indentation positive when the sphere pushes into the coating) and the column units")
    x = a / delta
    beyond = int(np.count_nonzero(x > CALIBRATED_MAX_CONTACT_RATIO))
    warnings = []
    if beyond:
        warnings.append(
            f"{where}{beyond} of {n} points have a/delta > {CALIBRATED_MAX_CONTACT_RATIO:g} "
            f"(largest {float(x.max()):.3g}), beyond the range where Shull's empirical "
            "correction factors are taken as calibrated: E* is an extrapolation")
    factor = 1.0 - nu**2
    return IndentationFit(
        reduced_modulus=slope, reduced_modulus_stderr=stderr,
        youngs_modulus=slope * factor, youngs_modulus_stderr=stderr * factor,
        poisson_ratio=nu, friction=friction, radius=R, thickness=delta, points=n,
        contact_ratio_min=float(x.min()), contact_ratio_max=float(x.max()),
        residual_rms=math.sqrt(float(residual @ residual) / n), X=X, Y=Y, force=F,
        indentation=s, contact_radius=a, points_beyond_calibration=beyond,
        warnings=tuple(warnings), source=source)


# ------------------------------------------------------------------------------- data file
@dataclass(frozen=True, eq=False)
class IndentationData:
    """Indentation data read from a CSV file (SI): ``force`` (N), ``indentation`` (m),
    ``contact_radius`` (m), the file ``lines`` the rows come from and the ``source`` path."""

    force: np.ndarray
    indentation: np.ndarray
    contact_radius: np.ndarray
    lines: tuple[int, ...]
    source: str

    def fit(self, **kwargs: Any) -> IndentationFit:
        """:func:`fit_indentation` on these data (errors name the file's lines)."""
        return fit_indentation(self.force, self.indentation, self.contact_radius,
                               source=self.source, _lines=self.lines, **kwargs)


def read_indentation_csv(path: PathLike) -> IndentationData:
    """Read indentation data: columns ``force``, ``indentation`` and ``contact_radius`` with
    their units in the header, in brackets or parentheses (``force [uN]``, ``indentation (um)``,
    any pint unit of the right dimension), or from a ``# units: force [uN], ...`` comment line.
    The file is read by :func:`~drainage_model.scenario.csv_io.read_csv_table` (python's
    :mod:`csv`, as spreadsheets export: UTF-8 byte-order mark, quoted names, CRLF, ``,``/``;``/
    tab delimiter, comment and blank lines); other columns are ignored. Errors are
    :class:`IndentationFitError` naming the file, and for a bad cell its line, column and
    value: a missing column or unit, a non-numeric or non-finite cell, a contact radius <= 0,
    fewer than 2 rows. Values are checked here; :func:`fit_indentation` does the rest."""
    from ..scenario.csv_io import CsvFormatError, comment_units, read_csv_table
    from ..scenario.errors import ParameterError
    from ..scenario.units import to_si

    path = Path(path)
    try:
        table = read_csv_table(path)
    except CsvFormatError as exc:
        raise IndentationFitError(str(exc)) from None
    parsed: dict[str, tuple[int, str | None]] = {}
    for i, text in enumerate(table.names):
        m = _HEADER.match(text)
        if not m or m.group(1) not in COLUMN_DIMENSIONS:
            continue
        name = m.group(1)
        if name in parsed:
            raise IndentationFitError(f"{path}: column {name!r} appears twice (line "
                                      f"{table.header_line}: {list(table.names)})")
        unit = m.group(2) if m.group(2) is not None else m.group(3)
        parsed[name] = (i, None if unit is None else unit.strip())
    missing = [n for n in COLUMN_DIMENSIONS if n not in parsed]
    if missing:
        raise IndentationFitError(
            f"{path}: missing column(s) {missing} (found {list(table.names)}; write e.g. "
            "'force [uN],indentation [um],contact_radius [um]')")
    units_in_comment = comment_units(table.comments, _HEADER)
    cols: dict[str, np.ndarray] = {}
    for name, (i, unit) in parsed.items():
        unit = unit if unit else units_in_comment.get(name)
        if not unit:
            example = "uN" if name == "force" else "um"
            raise IndentationFitError(f"{path}: no unit for column {table.names[i]!r}: write "
                                      f"it as '{name} [{example}]'")
        try:
            factor = to_si(f"1 {unit}", COLUMN_DIMENSIONS[name],
                           f"{path}: column {table.names[i]!r}")
            cols[name] = table.numbers(i) * factor
        except (CsvFormatError, ParameterError) as exc:
            raise IndentationFitError(str(exc)) from None
    if len(table.rows) < 2:
        raise IndentationFitError(f"{path}: need at least 2 data rows (found "
                                  f"{len(table.rows)})")
    F, s, a = _validated_arrays(cols["force"], cols["indentation"], cols["contact_radius"],
                                table.lines, str(path))
    return IndentationData(F, s, a, tuple(table.lines), str(path))


# ---------------------------------------------------------------------------------- output
def write_indentation_json(result: IndentationFit, path: PathLike) -> Path:
    """``indent.json``: :meth:`IndentationFit.as_dict` as JSON (SI)."""
    path = Path(path)
    path.write_text(json.dumps(result.as_dict(), indent=2) + "\n", encoding="utf-8")
    return path


def plot_indentation(result: IndentationFit, path: PathLike) -> Path:
    """``Y = f_c F`` (uN) vs ``X`` (um^2) with the fitted line ``Y = E* X`` (its slope in
    uN/um^2 is E* in MPa) and, below, the residuals; points beyond the calibrated a/delta range
    are drawn as open markers."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    from ..scenario.units import format_quantity

    X_um2 = result.X * 1e12
    Y_uN = result.Y * 1e6
    slope = result.reduced_modulus * 1e-6  # uN/um^2 = MPa
    x = result.contact_radius / result.thickness
    inside = x <= result.calibrated_max
    fig = Figure(figsize=(6.4, 5.6), dpi=110, layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=[2.4, 1])
    top.plot(X_um2[inside], Y_uN[inside], "o", ms=4, color="tab:blue",
             label=f"data, a/$\\delta$ $\\leq$ {result.calibrated_max:g}")
    if not inside.all():
        top.plot(X_um2[~inside], Y_uN[~inside], "o", ms=4, mfc="none", color="tab:red",
                 label=f"data, a/$\\delta$ > {result.calibrated_max:g} (extrapolated)")
    lo, hi = min(0.0, float(X_um2.min())), max(0.0, float(X_um2.max()))
    line = np.linspace(lo, hi, 50)
    top.plot(line, slope * line, "-", color="black", lw=1.2,
             label="fit Y = E* X")
    top.set_ylabel("Y = $f_c$ F (µN)")
    top.set_title(
        f"E* = {format_quantity(result.reduced_modulus, 'MPa', 4)} $\\pm$ "
        f"{format_quantity(result.reduced_modulus_stderr, 'MPa', 2)}, "
        f"E = {format_quantity(result.youngs_modulus, 'MPa', 4)} ($\\nu$ = "
        f"{result.poisson_ratio:g}), {result.points} points, a/$\\delta$ "
        f"{result.contact_ratio_min:.2g}..{result.contact_ratio_max:.2g}", fontsize=9)
    top.legend(fontsize=7)
    top.grid(alpha=0.3)
    bottom.axhline(0.0, color="0.4", lw=0.8)
    bottom.plot(X_um2, Y_uN - slope * X_um2, ".", ms=4,
                color="tab:blue")
    bottom.set_xlabel("X = 2a($\\sigma$ - $a^2 f_\\sigma$/R) + $f_c$ 4$a^3 f_p$/(3R)  (µm$^2$)")
    bottom.set_ylabel("Y - E* X (µN)")
    bottom.grid(alpha=0.3)
    path = Path(path)
    fig.savefig(path, dpi=110)
    return path
