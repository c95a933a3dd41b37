"""Frozen, validated scenario parameters in SI units.

One dataclass per physical group, each validated at construction (``__post_init__``), so an
invalid object cannot exist; :func:`dataclasses.replace` re-validates. Every rejection is a
:class:`~drainage_model.scenario.errors.ParameterError` naming the dotted parameter, the value and
the
valid range.

Symbols (Wang & Frechette 2018, eq. 1-7): ``R`` sphere radius, ``delta`` coating thickness,
``E`` Young's modulus, ``nu`` Poisson ratio, ``E* = E/(1 - nu^2)`` reduced modulus, ``eta``
viscosity, ``h_s`` shifted no-slip plane, ``k`` spring constant, ``h0`` initial central gap,
``V`` drive velocity (> 0 approach, < 0 retraction). Beyond the paper: ``m`` sphere mass and
``U0`` its initial velocity (:class:`Apparatus`; ``k = None`` is no spring), and the surface
forces of :class:`SurfaceForces` (Hamaker constant ``A``, 9-3 equilibrium gap ``z0``, Debye length,
surface potentials ``psi1, psi2``). The default :class:`Scenario` is the paper's Fig. 4b case
(no surface forces, a massless sphere).

Field metadata (``dataclasses.fields(cls)[i].metadata``) carries the physical dimension
(``"length"``, ``"pressure"``, ...; see :data:`drainage_model.scenario.units.DIMENSIONS`), the kind
of
value and a one-line description; :mod:`drainage_model.scenario.toml_io` builds the scenario-file
schema from it. Quantities also carry a *plausible* band (``plausible = (lo, hi, text)``, SI, on
``|value|``; 0 is never implausible) and a user unit (``unit_hint``): a bare number outside the
band in a scenario or sweep file is legal but almost surely a unit slip (SI is assumed, so
``thickness = 54`` is 54 m), and the loader warns (:class:`~.errors.PlausibilityWarning`).

Defaults never make a valid input invalid: the dataclass defaults are the Fig. 4b values except
for the two that depend on the run length, ``Protocol.profile_times`` (default: none) and
``Protocol.output_interval`` (default: 0.5 s, or ``end_time`` if shorter). Only the built-in
scenario (:meth:`Scenario.default`, ``Scenario()``) asks for the paper's profile at 71.2 s.
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from dataclasses import replace as dataclass_replace
from typing import Any

from .errors import ParameterError
from .lubrication_range import MAX_GAP_TO_RADIUS, lubrication_error

__all__ = [
    "COATING_MODELS",
    "RHEOLOGY_MODELS",
    "PRONY_MAX_TERMS",
    "DOUBLE_LAYER_MODELS",
    "ON_CONTACT_CHOICES",
    "SLIP_WALLS_CHOICES",
    "DEFAULT_ACCURACY",
    "DEFAULT_CONTACT_ZONE_DEPTH",
    "MAX_ACCURACY",
    "MIN_ACCURACY",
    "MAX_RADIAL_NODES",
    "MIN_RADIAL_NODES",
    "MAX_GAP_TO_RADIUS",
    "MAX_SURFACE_POTENTIAL",
    "MAX_VALENCE",
    "DEFAULT_OUTER_RADIUS_FACTOR",
    "DEFAULT_OUTPUT_INTERVAL",
    "FIG4B_PROFILE_TIMES",
    "Geometry",
    "Coating",
    "Fluid",
    "Apparatus",
    "SurfaceForces",
    "DEFAULT_DRIVE_VELOCITY",
    "SEGMENT_KINDS",
    "TRAJECTORY_INTERPOLATIONS",
    "Oscillation",
    "segment_breakpoints",
    "Protocol",
    "Numerics",
    "Scenario",
    "DimensionlessGroups",
    "SECTIONS",
]

COATING_MODELS = ("layered", "half_space", "rigid")
#: ``coating.rheology``: an elastic layer, or one with memory (creep form in
#: :mod:`drainage_model.physics.viscoelastic`).
RHEOLOGY_MODELS = ("elastic", "kelvin_voigt", "standard_linear_solid", "prony")
#: Most terms of ``coating.prony_terms`` (the flat/FMU form has this many modulus/time pairs).
PRONY_MAX_TERMS = 5
SLIP_WALLS_CHOICES = ("one", "both")
ON_CONTACT_CHOICES = ("stop", "continue")
#: ``numerics.on_accuracy_miss``: a run whose error estimate misses ``numerics.accuracy``
#: (or could compare nothing) is returned with a warning, or is an error.
ON_ACCURACY_MISS_CHOICES = ("warn", "error")
#: ``surface_forces.double_layer``: how two charged surfaces interact across the electrolyte
#: (see :class:`SurfaceForces` and :mod:`drainage_model.physics.surface_forces`).
DOUBLE_LAYER_MODELS = ("superposition", "constant_potential", "constant_charge")
#: Largest ``|psi|`` of a surface potential (V): far beyond what Poisson-Boltzmann describes
#: (|z e psi / kT| = 39 at 25 degC), so a larger value is a unit slip ("-50" for "-50 mV").
MAX_SURFACE_POTENTIAL = 1.0
#: Largest valence ``z`` of the symmetric z:z salt.
MAX_VALENCE = 4

MIN_RADIAL_NODES = 20
#: Default target error of h(r, t) in the contact zone (m): well below what interferometry
#: resolves (~1 nm), and at least as accurate as the fixed 200-node grid it replaced.
DEFAULT_ACCURACY = 1e-10
#: The contact zone where ``numerics.accuracy`` is measured: h <= min h + this depth (m);
#: the region an interferometer images and the paper's profiles show.
DEFAULT_CONTACT_ZONE_DEPTH = 500e-9
#: Accuracy bounds (m): below 1e-13 m the gap's own rounding (h is a sum of terms ~h0) and the
#: pressure solve limit what can be attained; above 1 um nothing of the film is resolved.
MIN_ACCURACY, MAX_ACCURACY = 1e-13, 1e-6
#: Memory limit: the solver keeps dense N x N float64 matrices (elastic influence matrix,
#: Jacobian, LU factors); at N = 4000 each one is 4000^2 * 8 B = 128 MB.
MAX_RADIAL_NODES = 4000
#: r_max = 0.1 R unless ``numerics.outer_radius`` is given (the paper's "r < 0.1R").
DEFAULT_OUTER_RADIUS_FACTOR = 0.1
#: ``Protocol.output_interval`` when not given: 0.5 s, or the end time if the run is shorter.
DEFAULT_OUTPUT_INTERVAL = 0.5
#: Profile times of the built-in Fig. 4b scenario (:meth:`Scenario.default`), the paper's
#: Fig. 5b; not a default of :class:`Protocol` (a shorter run would be invalid).
FIG4B_PROFILE_TIMES: tuple[float, ...] = (71.2,)
#: ``Protocol.drive_velocity`` default (Fig. 4b, 62 nm/s); a motor program (``segments`` or
#: ``trajectory``) needs this default (the shorthand is then unused).
DEFAULT_DRIVE_VELOCITY = 62e-9
#: Kinds of ``Protocol.segments`` entries, as stored: ``("velocity", V, duration)``,
#: ``("hold", duration)``, ``("to_position", X, speed)``.
SEGMENT_KINDS = ("velocity", "hold", "to_position")
#: ``Protocol.trajectory_interpolation``: ``"linear"`` (a position column, linear in position
#: between the rows) or ``"previous"`` (a velocity column held from each row to the next).
TRAJECTORY_INTERPOLATIONS = ("linear", "previous")

def _meta(dimension: str | None, kind: str, doc: str, **extra: Any) -> dict[str, Any]:
    return {"dimension": dimension, "kind": kind, "doc": doc, **extra}


def _band(lo: float, hi: float, text: str, unit_hint: str = "") -> dict[str, Any]:
    """Metadata of a plausible band: ``lo <= |value| <= hi`` (SI; ``text`` in user units) and
    the unit a user most likely meant for a bare number (``unit_hint``, e.g. ``"um"``)."""
    return {"plausible": (lo, hi, text), "unit_hint": unit_hint}


def _fnum(x: float) -> str:
    """Bound text: ``0``, ``0.5``, ``1e-12``, ``inf``."""
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    text = repr(float(x))  # shortest round-trip form: the bound is shown exactly
    return text[:-2] if text.endswith(".0") else text


def _interval(lo: float, hi: float, lo_incl: bool, hi_incl: bool) -> str:
    lo_incl = lo_incl and math.isfinite(lo)
    return f"{'[' if lo_incl else '('}{_fnum(lo)}, {_fnum(hi)}{']' if hi_incl else ')'}"


def _with_unit(x: float, unit: str) -> str:
    return f"{_fnum(x)} {unit}" if unit else _fnum(x)


def _number(
    name: str,
    value: Any,
    unit: str = "",
    *,
    lo: float = -math.inf,
    hi: float = math.inf,
    lo_incl: bool = True,
    hi_incl: bool = False,
    optional: bool = False,
    note: str = "",
) -> float | None:
    """Validate a real number in the interval ``lo..hi``; returns it as a Python float.

    ``hi = inf`` with ``hi_incl = False`` means "finite". ``note`` is appended to the
    requirement (e.g. why the bound exists).
    """
    valid = _interval(lo, hi, lo_incl, hi_incl)
    if optional:
        valid += " or none"
    suffix = f" ({note})" if note else ""
    if value is None:
        if optional:
            return None
        raise ParameterError(name, value, valid, requirement="must be given" + suffix, unit=unit)
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        unit_text = f" in {unit}" if unit else ""
        raise ParameterError(
            name, value, valid, requirement=f"must be a real number{unit_text}" + suffix, unit=unit
        )
    x = float(value)
    if math.isnan(x):
        raise ParameterError(name, x, valid, requirement="must be a number, not NaN", unit=unit)
    if math.isinf(lo) and x == lo:
        raise ParameterError(name, x, valid, requirement="must be finite" + suffix, unit=unit)
    if x < lo or (x == lo and not lo_incl):
        op = ">=" if lo_incl else ">"
        raise ParameterError(
            name, x, valid, requirement=f"must be {op} {_with_unit(lo, unit)}" + suffix, unit=unit
        )
    if x > hi or (x == hi and not hi_incl):
        if math.isinf(hi):
            req = "must be finite"
        else:
            req = f"must be {'<=' if hi_incl else '<'} {_with_unit(hi, unit)}"
        raise ParameterError(name, x, valid, requirement=req + suffix, unit=unit)
    return x


def _positive(name: str, value: Any, unit: str, **kw: Any) -> float | None:
    return _number(name, value, unit, lo=0.0, lo_incl=False, **kw)


def _nonnegative(name: str, value: Any, unit: str, **kw: Any) -> float | None:
    return _number(name, value, unit, lo=0.0, lo_incl=True, **kw)


def _integer(name: str, value: Any, lo: int, hi: int | None = None, note: str = "") -> int:
    hi_text = str(hi) if hi is not None else "inf"
    valid = f"integers [{lo}, {hi_text}{']' if hi is not None else ')'}"
    suffix = f" ({note})" if note else ""
    ok_type = isinstance(value, numbers.Integral) and not isinstance(value, bool)
    if not ok_type and isinstance(value, numbers.Real) and not isinstance(value, bool):
        ok_type = math.isfinite(float(value)) and float(value).is_integer()
    if not ok_type:
        raise ParameterError(name, value, valid, requirement="must be an integer")
    n = int(value)
    if n < lo:
        raise ParameterError(name, n, valid, requirement=f"must be >= {lo}")
    if hi is not None and n > hi:
        raise ParameterError(name, n, valid, requirement=f"must be <= {hi}" + suffix)
    return n


def _choice(name: str, value: Any, choices: tuple[str, ...]) -> str:
    valid = " | ".join(repr(c) for c in choices)
    if not isinstance(value, str) or value not in choices:
        raise ParameterError(name, value, valid, requirement="must be one of the valid values",
                             valid_label="values")
    return value


def _set(obj: Any, attr: str, value: Any) -> None:
    object.__setattr__(obj, attr, value)


_PRONY_FORMS = "[{modulus = 2e5, relaxation_time = 0.1}, ...] (SI; units in a scenario file)"


def _prony_terms(raw: Any, *, required: bool) -> tuple[tuple[float, float], ...]:
    """``coating.prony_terms`` as a tuple of ``(E_i, tau_i)`` pairs (Pa, s): each term a
    mapping ``{modulus, relaxation_time}`` or a pair; moduli and times > 0 and finite, times
    strictly increasing (unsorted or repeated times are errors naming the term), at most
    :data:`PRONY_MAX_TERMS` terms, at least one when ``required``."""
    name = "coating.prony_terms"
    if raw is None:
        raw = ()
    if isinstance(raw, (str, bytes, Mapping)) or not hasattr(raw, "__iter__"):
        raise ParameterError(name, raw, _PRONY_FORMS, valid_label="values",
                             requirement="must be a list of Prony terms (a CSV file is read by "
                                         "the scenario loader)")
    terms = []
    for i, term in enumerate(raw, 1):
        where = f"{name}[{i}]"
        if isinstance(term, Mapping):
            unknown = sorted(set(term) - {"modulus", "relaxation_time"})
            if unknown or len(term) != 2:
                raise ParameterError(where, dict(term), "{modulus, relaxation_time}",
                                     valid_label="values",
                                     requirement="must have the keys modulus and "
                                                 "relaxation_time" + (
                                                     f" (unknown: {', '.join(unknown)})"
                                                     if unknown else ""))
            modulus, tau = term["modulus"], term["relaxation_time"]
        else:
            try:
                modulus, tau = term
            except (TypeError, ValueError):
                raise ParameterError(where, term, _PRONY_FORMS, valid_label="values",
                                     requirement="must be a table {modulus, relaxation_time} "
                                                 "or a pair (E_i, tau_i)") from None
        modulus = _positive(f"{where}.modulus", modulus, "Pa")
        tau = _positive(f"{where}.relaxation_time", tau, "s")
        if terms and not tau > terms[-1][1]:
            what = "repeats" if tau == terms[-1][1] else "is not after"
            raise ParameterError(
                f"{where}.relaxation_time", tau, f"> {_fnum(terms[-1][1])} s", unit="s",
                requirement=f"{what} the previous term's relaxation time "
                            f"{_fnum(terms[-1][1])} s (the terms must have strictly "
                            "increasing relaxation times; merge repeated ones by adding "
                            "their moduli)")
        terms.append((modulus, tau))
    if len(terms) > PRONY_MAX_TERMS:
        raise ParameterError(name, len(terms), f"1 to {PRONY_MAX_TERMS} terms",
                             valid_label="values",
                             requirement=f"has {len(terms)} terms, at most {PRONY_MAX_TERMS} "
                                         "are supported")
    if required and not terms:
        raise ParameterError(name, [], f"1 to {PRONY_MAX_TERMS} terms", valid_label="values",
                             requirement="must not be empty with coating.rheology = 'prony' "
                                         "(give the relaxation terms E_i, tau_i)")
    return tuple(terms)


# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Geometry:
    """Sphere-on-flat geometry. The sphere surface is the paraboloid ``r^2 / (2R)``."""

    sphere_radius: float = field(
        default=19.1e-3, metadata=_meta("length", "quantity", "sphere radius R",
                                        **_band(1e-6, 1.0, "1 µm to 1 m", "mm"))
    )

    def __post_init__(self) -> None:
        _set(self, "sphere_radius", _positive("geometry.sphere_radius", self.sphere_radius, "m"))


@dataclass(frozen=True)
class Coating:
    """The soft coating on the flat (eq. 3-4).

    ``model``: ``"layered"`` (thickness ``delta`` bonded to a rigid substrate, kernel X(xi
    delta)), ``"half_space"`` (``delta -> inf``; ``thickness`` is ignored) or ``"rigid"`` (no
    deformation; the elastic keys are ignored). Ignored keys may be ``None``; if given they
    must still be positive (``inf`` allowed) so that no NaN or sign error hides in a file.

    ``rheology`` (not with ``"rigid"``): ``"elastic"`` (default), or a linear
    viscoelastic layer with a time-independent ``poisson_ratio``, in the parameters users know
    (Young's moduli; the solver uses E* = E/(1 - nu^2) of each, see
    :mod:`drainage_model.physics.viscoelastic` for the creep form it integrates):

    * ``"kelvin_voigt"``: ``youngs_modulus`` is the long-time E, with ``retardation_time``
      tau or ``solid_viscosity`` eta_s = E tau (one of the two); instantaneously rigid;
    * ``"standard_linear_solid"``: ``youngs_modulus`` = E_inf (relaxed),
      ``instantaneous_modulus`` = E_0 > E_inf and the *relaxation* time ``relaxation_time``
      of E(t) = E_inf + (E_0 - E_inf) exp(-t/tau_R) (its retardation time, tau_R E_0/E_inf, is
      derived: the two differ);
    * ``"prony"``: ``youngs_modulus`` = E_inf and ``prony_terms``, the relaxation series
      E(t) = E_inf + sum E_i exp(-t/tau_i) as ``(E_i, tau_i)`` pairs (tables
      ``{modulus, relaxation_time}`` accepted; a CSV file in a scenario file), 1 to
      :data:`PRONY_MAX_TERMS` terms with strictly increasing times.

    The scalar keys are 0 when not given (``None`` is read as 0: the FMU convention); a key
    the rheology does not use is ignored (the scenario loader warns).
    """

    model: str = field(
        default="layered",
        metadata=_meta(None, "choice", "coating model", choices=COATING_MODELS),
    )
    thickness: float | None = field(
        default=54e-6,
        metadata=_meta("length", "quantity", "coating thickness delta (layered model)",
                       optional=True, **_band(1e-9, 1.0, "1 nm to 1 m", "um")),
    )
    youngs_modulus: float | None = field(
        default=1.05e6,
        metadata=_meta("pressure", "quantity", "Young's modulus E (not rigid)", optional=True,
                       **_band(1e3, 1e12, "1 kPa to 1 TPa", "MPa")),
    )
    poisson_ratio: float | None = field(
        default=0.5,
        metadata=_meta("dimensionless", "number", "Poisson ratio nu in [0, 0.5] (not rigid)",
                       optional=True),
    )
    rheology: str = field(
        default="elastic",
        metadata=_meta(None, "choice", "coating rheology (memory of the layer; not rigid)",
                       choices=RHEOLOGY_MODELS),
    )
    retardation_time: float | None = field(
        default=0.0,
        metadata=_meta("time", "quantity", "Kelvin-Voigt retardation time tau = eta_s/E "
                       "(kelvin_voigt; 0: not given)", optional=True),
    )
    solid_viscosity: float | None = field(
        default=0.0,
        metadata=_meta("viscosity", "quantity", "Kelvin-Voigt solid viscosity eta_s, instead "
                       "of retardation_time (kelvin_voigt; 0: not given)", optional=True),
    )
    instantaneous_modulus: float | None = field(
        default=0.0,
        metadata=_meta("pressure", "quantity", "instantaneous (glassy) Young's modulus E_0 > "
                       "youngs_modulus = E_inf (standard_linear_solid; 0: not given)",
                       optional=True, **_band(1e3, 1e12, "1 kPa to 1 TPa", "MPa")),
    )
    relaxation_time: float | None = field(
        default=0.0,
        metadata=_meta("time", "quantity", "stress relaxation time tau_R of E(t) "
                       "(standard_linear_solid; 0: not given)", optional=True),
    )
    prony_terms: tuple[tuple[float, float], ...] = field(
        default=(),
        metadata=_meta(None, "prony_terms", "relaxation Prony series E(t) = youngs_modulus + "
                       "sum E_i exp(-t/tau_i): a list of {modulus, relaxation_time} tables, "
                       "or a CSV file (prony)"),
    )

    def __post_init__(self) -> None:
        model = _choice("coating.model", self.model, COATING_MODELS)
        elastic = model != "rigid"
        layered = model == "layered"

        ignored = {"optional": True, "hi_incl": True,
                   "note": f"if given; the value is ignored by model {model!r}"}

        if layered:
            t = _positive("coating.thickness", self.thickness, "m")
        else:
            t = _positive("coating.thickness", self.thickness, "m", **ignored)
        if elastic:
            e = _positive("coating.youngs_modulus", self.youngs_modulus, "Pa")
            nu = _number("coating.poisson_ratio", self.poisson_ratio, lo=0.0, hi=0.5,
                         hi_incl=True)
        else:
            e = _positive("coating.youngs_modulus", self.youngs_modulus, "Pa",
                          **ignored)
            nu = _number("coating.poisson_ratio", self.poisson_ratio, lo=0.0, hi=0.5,
                         hi_incl=True, optional=True,
                         note=f"if given; the value is ignored by model {model!r}")
        _set(self, "thickness", t)
        _set(self, "youngs_modulus", e)
        _set(self, "poisson_ratio", nu)
        self._check_rheology(model, e)

    def _check_rheology(self, model: str, e: float | None) -> None:
        """Validate the viscoelastic keys: the keys of the chosen rheology must be
        > 0 (0 or none: not given), the others >= 0 (ignored); E_0 > E_inf; a Prony series
        non-empty with strictly increasing relaxation times."""
        rheology = _choice("coating.rheology", self.rheology, RHEOLOGY_MODELS)
        if model == "rigid" and rheology != "elastic":
            raise ParameterError("coating.rheology", rheology, "'elastic' with coating.model "
                                 "= 'rigid'", valid_label="values",
                                 requirement="needs a deformable coating ('layered' or "
                                             "'half_space'): a rigid wall has no rheology")
        scalars = {"retardation_time": "s", "solid_viscosity": "Pa*s",
                   "instantaneous_modulus": "Pa", "relaxation_time": "s"}
        values = {}
        for key, unit in scalars.items():
            raw = getattr(self, key)
            raw = 0.0 if raw is None else raw
            values[key] = _nonnegative(f"coating.{key}", raw, unit,
                                       note="0 means not given")
            if math.isinf(values[key]):
                raise ParameterError(f"coating.{key}", values[key], "[0, inf)", unit=unit,
                                     requirement="must be finite")
            _set(self, key, values[key])
        terms = _prony_terms(self.prony_terms, required=rheology == "prony")
        _set(self, "prony_terms", terms)

        def need(key: str, hint: str = "") -> None:
            if values[key] <= 0.0:
                unit = scalars[key]
                raise ParameterError(
                    f"coating.{key}", values[key], "(0, inf)", unit=unit,
                    requirement=f"must be > 0 {unit} (required by coating.rheology = "
                                f"{rheology!r}){hint}")

        if rheology == "kelvin_voigt":
            tau, eta = values["retardation_time"], values["solid_viscosity"]
            if tau > 0.0 and eta > 0.0:
                raise ParameterError(
                    "coating.solid_viscosity", eta, "0 when coating.retardation_time is given",
                    unit="Pa*s", requirement="cannot be combined with coating.retardation_time"
                    " (give one: tau = eta_s / E)")
            if tau == 0.0 and eta == 0.0:
                hint = ("; coating.relaxation_time is given, but a Kelvin-Voigt solid creeps "
                        "with its retardation time tau = eta_s/E (it has no relaxation time)"
                        if values["relaxation_time"] > 0 else
                        "; or give coating.solid_viscosity")
                need("retardation_time", hint)
        elif rheology == "standard_linear_solid":
            hint = ("; coating.retardation_time is given, but the standard linear solid takes "
                    "the relaxation time tau_R of E(t) (its retardation time is tau_R E_0/E_inf, "
                    "derived)" if values["retardation_time"] > 0 else "")
            need("instantaneous_modulus")
            need("relaxation_time", hint)
            e0 = values["instantaneous_modulus"]
            if e is not None and not e0 > e:
                raise ParameterError(
                    "coating.instantaneous_modulus", e0, f"> coating.youngs_modulus = {e!r} Pa",
                    unit="Pa", requirement=f"must be > coating.youngs_modulus = {_fnum(e)} Pa "
                    "(the relaxed modulus E_inf; E(t) relaxes from E_0 down to E_inf)")

    @property
    def viscoelastic(self) -> bool:
        """True for a rheology with memory (``rheology`` not ``"elastic"``)."""
        return self.rheology != "elastic"

    @property
    def effective_retardation_time(self) -> float:
        """Kelvin-Voigt: ``retardation_time``, or ``solid_viscosity / youngs_modulus``."""
        if self.retardation_time:
            return float(self.retardation_time)
        assert self.youngs_modulus is not None
        return float(self.solid_viscosity) / self.youngs_modulus

    @property
    def reduced_modulus(self) -> float:
        """``E* = E / (1 - nu^2)`` in Pa; ``inf`` for the rigid model."""
        if self.model == "rigid":
            return math.inf
        assert self.youngs_modulus is not None and self.poisson_ratio is not None
        return self.youngs_modulus / (1.0 - self.poisson_ratio**2)


@dataclass(frozen=True)
class Fluid:
    """Newtonian fluid and the hydrodynamic boundary condition.

    ``shifted_plane`` ``h_s``: the no-slip plane shifted into the rough wall, mobility
    ``(h + h_s)^3 / (12 eta)`` (eq. 2). ``slip_length`` ``b``: Navier slip on one or both walls
    (``slip_walls``); 0 = no slip.
    """

    viscosity: float = field(
        default=0.2, metadata=_meta("viscosity", "quantity", "dynamic viscosity eta",
                                    **_band(1e-5, 1e3, "1e-5 to 1000 Pa*s", "mPa*s"))
    )
    shifted_plane: float = field(
        default=35e-9, metadata=_meta("length", "quantity", "shifted no-slip plane h_s",
                                      **_band(0.0, 1e-3, "0 to 1 mm", "nm"))
    )
    slip_length: float = field(
        default=0.0, metadata=_meta("length", "quantity", "Navier slip length b",
                                    **_band(0.0, 1e-3, "0 to 1 mm", "nm"))
    )
    slip_walls: str = field(
        default="both",
        metadata=_meta(None, "choice", "walls with Navier slip", choices=SLIP_WALLS_CHOICES),
    )

    def __post_init__(self) -> None:
        _set(self, "viscosity", _positive("fluid.viscosity", self.viscosity, "Pa*s"))
        _set(self, "shifted_plane", _nonnegative("fluid.shifted_plane", self.shifted_plane, "m"))
        _set(self, "slip_length", _nonnegative("fluid.slip_length", self.slip_length, "m"))
        _set(self, "slip_walls", _choice("fluid.slip_walls", self.slip_walls, SLIP_WALLS_CHOICES))


@dataclass(frozen=True)
class Apparatus:
    """The surface force apparatus: cantilever spring, starting gap and the sphere (eq. 6).

    ``spring_constant = inf`` means prescribed motion (the gap follows the motor exactly);
    ``spring_constant = None`` (TOML ``"none"``) means no spring and no motor: a free sphere,
    which needs a ``mass > 0`` (and, at the :class:`Scenario` level, ``protocol.drive_velocity
    = 0`` and no ``motor_stop_time``).

    ``mass`` ``m`` (kg): 0 (the default) is the paper's massless, quasi-static sphere (the
    spring balances the film force at every instant); ``m > 0`` adds inertia, ``m dU/dt =
    F_spring + F_applied - F_film`` with ``U = -dD/dt`` the approach velocity, starting at
    ``initial_velocity`` (> 0 approach; must be 0 for a massless sphere, which has no velocity
    of its own). A mass needs a spring that can deflect: with ``spring_constant = inf`` the
    sphere is carried by the motor and a mass would have no effect, so that is refused.
    ``applied_force`` (N): a constant force pushing the sphere toward the flat (e.g. its
    buoyant weight ``(4/3) pi R^3 (rho_s - rho_f) g``; < 0 pulls it away); it has no effect
    under prescribed motion.
    """

    spring_constant: float | None = field(
        default=165.3,
        metadata=_meta("stiffness", "quantity",
                       "spring constant k (inf: prescribed motion; none: no spring, a free "
                       "sphere)", optional=True,
                       **_band(1e-4, 1e7, "1e-4 to 1e7 N/m, inf or none")),
    )
    initial_gap: float = field(
        default=1974e-9, metadata=_meta("length", "quantity", "initial central gap h0",
                                        **_band(1e-10, 1e-3, "0.1 nm to 1 mm", "nm"))
    )
    mass: float = field(
        default=0.0,
        metadata=_meta("mass", "quantity", "sphere mass m (0: massless, quasi-static sphere)",
                       **_band(1e-9, 10.0, "1 µg to 10 kg, or 0", "g")),
    )
    initial_velocity: float = field(
        default=0.0,
        metadata=_meta("velocity", "quantity",
                       "initial approach velocity U0 of the sphere (> 0 approach; needs a "
                       "mass > 0)", **_band(1e-15, 10.0, "1 fm/s to 10 m/s, or 0", "mm/s")),
    )
    applied_force: float = field(
        default=0.0,
        metadata=_meta("force", "quantity",
                       "constant force on the sphere toward the flat (e.g. buoyant weight)",
                       **_band(1e-12, 10.0, "1 pN to 10 N, or 0", "mN")),
    )

    def __post_init__(self) -> None:
        k = _positive("apparatus.spring_constant", self.spring_constant, "N/m", hi_incl=True,
                      optional=True)
        _set(self, "spring_constant", k)
        _set(self, "initial_gap", _positive("apparatus.initial_gap", self.initial_gap, "m"))
        m = _nonnegative("apparatus.mass", self.mass, "kg")
        assert m is not None
        _set(self, "mass", m)
        if k is None and m == 0.0:
            raise ParameterError(
                "apparatus.mass", m, "(0, inf)", unit="kg",
                requirement="must be > 0 kg with apparatus.spring_constant = none (a sphere on "
                            "no spring needs a mass > 0: a massless sphere with no spring has "
                            "no equation of motion)",
            )
        if k is not None and math.isinf(k) and m > 0.0:
            raise ParameterError(
                "apparatus.mass", m, "[0, 0]", unit="kg",
                requirement="must be 0 kg with apparatus.spring_constant = inf (prescribed "
                            "motion carries the sphere with the motor, so a mass has no "
                            "effect; give a finite spring_constant, or none for a free sphere)",
            )
        u0 = _number("apparatus.initial_velocity", self.initial_velocity, "m/s")
        if m == 0.0 and u0 != 0.0:
            raise ParameterError(
                "apparatus.initial_velocity", u0, "[0, 0]", unit="m/s",
                requirement="must be 0 m/s for a massless sphere (apparatus.mass = 0: only a "
                            "sphere with inertia has a velocity of its own; set apparatus.mass)",
            )
        _set(self, "initial_velocity", u0)
        _set(self, "applied_force",
             _number("apparatus.applied_force", self.applied_force, "N"))

    @property
    def prescribed_motion(self) -> bool:
        """True for an infinitely stiff spring (not for no spring, ``None``)."""
        return self.spring_constant is not None and math.isinf(self.spring_constant)

    @property
    def free_sphere(self) -> bool:
        """True for a sphere with inertia (``mass > 0``), with or without a spring."""
        return self.mass > 0.0


@dataclass(frozen=True)
class SurfaceForces:
    """Surface forces across the film: a disjoining pressure ``Pi(h)`` of the true gap ``h``
    (> 0 repulsive), added to the film pressure in the normal stress on the coating. All off
    by default (the paper's model has none); the equations are in
    :mod:`drainage_model.physics.surface_forces`.

    van der Waals: ``hamaker_constant`` ``A`` (J; > 0 attractive, < 0 repulsive, 0: none),
    ``Pi = -A/(6 pi h^3)``; ``retardation_length`` ``lambda`` (m; ``None``: non-retarded) uses
    Gregory's (1981) retarded form (``lambda ~ 100 nm``); ``equilibrium_gap`` ``z0`` (m;
    ``None``: none) adds the repulsive core of the 9-3 law, ``Pi = (A/6 pi h^3)[(z0/h)^6 - 1]``,
    so that the gap cannot close (adhesion energy ``A/(16 pi z0^2)``). The core regularises an
    attraction only: ``z0`` with ``A < 0`` is refused.

    Electrical double layer: ``surface_potentials`` ``[psi1, psi2]`` (V, each in [-1, 1] V;
    empty: none) of the two surfaces across a symmetric ``valence``:``valence`` salt, screened
    over the Debye length, given either directly (``debye_length``) or from the salt
    (``salt_concentration`` in mol/m^3, "1 mM" = 1 mol/m^3, with ``temperature`` and
    ``relative_permittivity``), not both. ``double_layer``: ``"superposition"`` (weak overlap,
    any potentials), ``"constant_potential"`` or ``"constant_charge"`` (linearised
    Poisson-Boltzmann, Hogg-Healy-Fuerstenau). A screening length without potentials is legal
    and gives no force.
    """

    hamaker_constant: float = field(
        default=0.0,
        metadata=_meta("energy", "quantity",
                       "Hamaker constant A (> 0 attractive van der Waals, < 0 repulsive, "
                       "0: none)", **_band(1e-22, 1e-17, "1e-22 to 1e-17 J", "zJ")),
    )
    retardation_length: float | None = field(
        default=None,
        metadata=_meta("length", "quantity",
                       "retardation length lambda of van der Waals, Gregory 1981 (none: "
                       "non-retarded)", optional=True,
                       **_band(1e-9, 1e-5, "1 nm to 10 µm (typically 100 nm)", "nm")),
    )
    equilibrium_gap: float | None = field(
        default=None,
        metadata=_meta("length", "quantity",
                       "equilibrium gap z0 of the 9-3 law repulsive core (none: no core)",
                       optional=True, **_band(1e-11, 1e-8, "0.01 to 10 nm", "nm")),
    )
    debye_length: float | None = field(
        default=None,
        metadata=_meta("length", "quantity",
                       "Debye screening length 1/kappa (none: from salt_concentration)",
                       optional=True, **_band(1e-10, 1e-6, "0.1 nm to 1 µm", "nm")),
    )
    salt_concentration: float | None = field(
        default=None,
        metadata=_meta("concentration", "quantity",
                       "concentration of the z:z salt (none: debye_length given)",
                       optional=True, **_band(1e-3, 5e3, "1 µM to 5 M", "mM")),
    )
    valence: int = field(
        default=1,
        metadata=_meta(None, "int", f"valence z of the symmetric z:z salt (1 to {MAX_VALENCE})"),
    )
    temperature: float = field(
        default=298.15,
        metadata=_meta("temperature", "quantity", "temperature T of the electrolyte",
                       **_band(150.0, 600.0, "150 to 600 K")),
    )
    relative_permittivity: float = field(
        default=78.4,
        metadata=_meta("dimensionless", "number",
                       "relative permittivity of the liquid (water: 78.4 at 25 degC)",
                       **_band(1.0, 1000.0, "1 to 1000")),
    )
    surface_potentials: tuple[float, ...] = field(
        default=(),
        metadata=_meta("potential", "quantity_list",
                       "surface potentials [psi1, psi2] of sphere and flat (default none: no "
                       "double layer)", **_band(1e-4, 0.3, "0.1 to 300 mV", "mV")),
    )
    double_layer: str = field(
        default="superposition",
        metadata=_meta(None, "choice", "double-layer interaction model",
                       choices=DOUBLE_LAYER_MODELS),
    )

    def __post_init__(self) -> None:
        a = _number("surface_forces.hamaker_constant", self.hamaker_constant, "J")
        _set(self, "hamaker_constant", a)
        _set(self, "retardation_length",
             _positive("surface_forces.retardation_length", self.retardation_length, "m",
                       optional=True))
        z0 = _positive("surface_forces.equilibrium_gap", self.equilibrium_gap, "m",
                       optional=True)
        if z0 is not None and a is not None and a < 0.0:
            raise ParameterError(
                "surface_forces.equilibrium_gap", z0, "none", unit="m",
                requirement=f"must be none with surface_forces.hamaker_constant = {a!r} J < 0 "
                            "(the 9-3 repulsive core regularises an attraction; a repulsive "
                            "van der Waals force needs none)",
                valid_label="values",
            )
        _set(self, "equilibrium_gap", z0)
        debye = _positive("surface_forces.debye_length", self.debye_length, "m", optional=True)
        salt = _positive("surface_forces.salt_concentration", self.salt_concentration,
                         "mol/m^3", optional=True)
        if debye is not None and salt is not None:
            raise ParameterError(
                "surface_forces.debye_length", debye, "none when salt_concentration is given",
                unit="m", valid_label="values",
                requirement=f"must not be given together with surface_forces."
                            f"salt_concentration = {salt!r} mol/m^3 (the Debye length follows "
                            "from the salt: give one of the two)",
            )
        _set(self, "debye_length", debye)
        _set(self, "salt_concentration", salt)
        _set(self, "valence", _integer("surface_forces.valence", self.valence, 1, MAX_VALENCE,
                                       note="a symmetric z:z salt"))
        _set(self, "temperature",
             _positive("surface_forces.temperature", self.temperature, "K"))
        _set(self, "relative_permittivity",
             _positive("surface_forces.relative_permittivity", self.relative_permittivity, ""))
        psi = self._validated_potentials()
        if psi and debye is None and salt is None:
            raise ParameterError(
                "surface_forces.surface_potentials", psi,
                "none, or two potentials with surface_forces.debye_length or "
                "surface_forces.salt_concentration", valid_label="values",
                requirement="need a screening length: give surface_forces.debye_length or "
                            "surface_forces.salt_concentration (a double layer without an "
                            "electrolyte is not defined)",
            )
        _set(self, "surface_potentials", psi)
        _set(self, "double_layer", _choice("surface_forces.double_layer", self.double_layer,
                                           DOUBLE_LAYER_MODELS))

    def _validated_potentials(self) -> tuple[float, ...]:
        raw = self.surface_potentials
        name = "surface_forces.surface_potentials"
        lim = _fnum(MAX_SURFACE_POTENTIAL)
        valid = f"none, or two potentials [psi1, psi2] in [-{lim}, {lim}] V"
        if isinstance(raw, (str, bytes)) or not hasattr(raw, "__iter__"):
            raise ParameterError(name, raw, valid, valid_label="values",
                                 requirement="must be a list of two potentials")
        values = list(raw)
        if len(values) not in (0, 2):
            raise ParameterError(
                name, values, valid, valid_label="values",
                requirement=f"must have exactly 2 values [psi1, psi2] (sphere, flat), got "
                            f"{len(values)}",
            )
        out = []
        for i, value in enumerate(values):
            v = _number(f"{name}[{i}]", value, "V", lo=-MAX_SURFACE_POTENTIAL,
                        hi=MAX_SURFACE_POTENTIAL, hi_incl=True,
                        note="a surface potential is at most about 0.3 V; check the unit, "
                             "e.g. \"-50 mV\"")
            assert v is not None
            out.append(v)
        return tuple(out)

    @property
    def van_der_waals(self) -> bool:
        """True if the van der Waals force is on (``hamaker_constant != 0``)."""
        return self.hamaker_constant != 0.0

    @property
    def electric_double_layer(self) -> bool:
        """True if the double-layer force is on (surface potentials given)."""
        return len(self.surface_potentials) == 2

    @property
    def active(self) -> bool:
        """True if any surface force is on (van der Waals or double layer)."""
        return self.van_der_waals or self.electric_double_layer


# --------------------------------------------------------------------------- motor programs
def _si(name: str, value: Any, dimension: str) -> Any:
    """A unit string (``"62 nm/s"``) as its SI float; numbers and anything else unchanged
    (the range checks follow)."""
    if isinstance(value, str):
        from .units import to_si

        return to_si(value, dimension, name)
    return value


@dataclass(frozen=True)
class Oscillation:
    """A sinusoidal motor oscillation superposed on the motor program:
    ``X(t) = X_program(t) + amplitude * sin(2 pi frequency t + phase)``.

    ``amplitude`` (m, > 0), ``frequency`` (Hz, > 0, the ordinary frequency, not the angular
    one), ``phase`` (rad, finite, default 0). With a phase the motor does not start at 0:
    ``X(0) = amplitude * sin(phase)`` (the gap starts at ``h0 - X(0)``). Unit strings are
    accepted (``"1 nm"``, ``"10 Hz"``, ``"90 deg"``; a converted value is rounded to 15
    significant digits).
    """

    amplitude: float = field(
        metadata=_meta("length", "quantity", "oscillation amplitude a (> 0)"))
    frequency: float = field(
        metadata=_meta("Hz", "quantity", "oscillation frequency f in Hz (> 0)"))
    phase: float = field(
        default=0.0, metadata=_meta("rad", "quantity", "oscillation phase in rad (default 0)",
                                    **_band(1e-300, 2.0 * math.pi,
                                            "|phase| up to 2 pi rad (360 deg)", "deg")))

    def __post_init__(self) -> None:
        name = "protocol.oscillation"
        _set(self, "amplitude", _positive(f"{name}.amplitude",
                                          _si(f"{name}.amplitude", self.amplitude, "length"),
                                          "m"))
        _set(self, "frequency", _positive(f"{name}.frequency",
                                          _si(f"{name}.frequency", self.frequency, "Hz"), "Hz"))
        _set(self, "phase", _number(f"{name}.phase", _si(f"{name}.phase", self.phase, "rad"),
                                    "rad"))

    @property
    def angular_frequency(self) -> float:
        """``omega = 2.0 * math.pi * frequency`` (rad/s), exactly as the motor program uses
        it."""
        return 2.0 * math.pi * self.frequency

    @classmethod
    def from_value(cls, value: Any) -> Oscillation | None:
        """An :class:`Oscillation` from itself, ``None`` (or ``"none"``) or a table
        ``{amplitude = ..., frequency = ..., phase = ...}`` (unit strings or SI numbers)."""
        name = "protocol.oscillation"
        if value is None or isinstance(value, cls):
            return value
        if isinstance(value, str) and value.strip().lower() == "none":
            return None
        valid = "none, or a table {amplitude = \"1 nm\", frequency = \"10 Hz\", phase = 0}"
        if not isinstance(value, Mapping):
            raise ParameterError(name, value, valid, valid_label="values",
                                 requirement="must be a table with amplitude and frequency")
        keys = [f.name for f in fields(cls)]
        for key in value:
            if key not in keys:
                raise ParameterError(f"{name}.{key}", value[key], ", ".join(keys),
                                     valid_label="keys",
                                     requirement=f"is not a key of {name} (keys: "
                                                 f"{', '.join(keys)})")
        for key in ("amplitude", "frequency"):
            if value.get(key) is None:
                raise ParameterError(f"{name}.{key}", None, valid, valid_label="values",
                                     requirement="must be given")
        phase = value.get("phase")
        return cls(value["amplitude"], value["frequency"], 0.0 if phase is None else phase)


_SEGMENT_FORMS = ('{velocity = "62 nm/s", duration = "30 s"}, {hold = "10 s"} or '
                  '{to_position = "0 nm", velocity = "100 nm/s"}')
_SEGMENT_KEYS = {frozenset({"velocity", "duration"}): "velocity",
                 frozenset({"hold"}): "hold",
                 frozenset({"to_position", "velocity"}): "to_position"}


def _segment(i: int, raw: Any) -> tuple:
    """One entry of ``protocol.segments`` in its stored form (SI): ``("velocity", V,
    duration)``, ``("hold", duration)`` or ``("to_position", X, speed)``; the table form
    (TOML), the stored form itself and lists (a CSV header) are accepted."""
    name = f"protocol.segments[{i}]"
    if isinstance(raw, Mapping):
        kind = _SEGMENT_KEYS.get(frozenset(raw))
        if kind is None:  # name the missing or the extra key of the form meant
            meant = ("hold" if "hold" in raw else "to_position" if "to_position" in raw
                     else "velocity" if {"velocity", "duration"} & set(raw) else None)
            if meant is None:
                raise ParameterError(name, dict(raw), _SEGMENT_FORMS, valid_label="forms",
                                     requirement=f"has the keys {sorted(map(str, raw))}: a "
                                                 "segment is one of the valid forms")
            keys = next(k for k, v in _SEGMENT_KEYS.items() if v == meant)
            extra = sorted(str(k) for k in raw if k not in keys)
            if extra:
                raise ParameterError(f"{name}.{extra[0]}", raw[extra[0]], ", ".join(sorted(
                    keys)), valid_label="keys", requirement=f"is not a key of a {meant!r} "
                    f"segment (valid forms {_SEGMENT_FORMS})")
            missing = sorted(keys - set(raw))[0]
            raise ParameterError(f"{name}.{missing}", None, _SEGMENT_FORMS,
                                 valid_label="forms",
                                 requirement=f"must be given (a {meant!r} segment)")
        if kind == "velocity":
            values = (raw["velocity"], raw["duration"])
        elif kind == "hold":
            values = (raw["hold"],)
        else:
            values = (raw["to_position"], raw["velocity"])
    elif isinstance(raw, (tuple, list)) and raw and raw[0] in SEGMENT_KINDS:
        kind, values = raw[0], tuple(raw[1:])
        if len(values) != (1 if kind == "hold" else 2):
            raise ParameterError(name, list(raw), _SEGMENT_FORMS, valid_label="forms",
                                 requirement=f"has {len(values)} values after {kind!r}")
    else:
        raise ParameterError(name, raw, _SEGMENT_FORMS, valid_label="forms",
                             requirement="must be a table, one of the valid forms")
    if kind == "hold":
        duration = _positive(f"{name}.hold", _si(f"{name}.hold", values[0], "time"), "s")
        return ("hold", duration)
    if kind == "velocity":
        v = _number(f"{name}.velocity", _si(f"{name}.velocity", values[0], "velocity"), "m/s")
        duration = _positive(f"{name}.duration", _si(f"{name}.duration", values[1], "time"),
                             "s")
        return ("velocity", v, duration)
    x = _number(f"{name}.to_position", _si(f"{name}.to_position", values[0], "length"), "m")
    speed = _number(f"{name}.velocity", _si(f"{name}.velocity", values[1], "velocity"), "m/s")
    if speed == 0.0:
        raise ParameterError(f"{name}.velocity", speed, "(-inf, 0) or (0, inf)", unit="m/s",
                             requirement="must not be 0 m/s (a move to a position needs a "
                                         "speed; its sign is taken from the direction)")
    return ("to_position", x, abs(speed))


def segment_breakpoints(segments: tuple[tuple, ...]) -> tuple[list[float], list[float],
                                                                list[float]]:
    """The motion of validated ``segments`` from ``X(0) = 0``: breakpoint times ``t_0 = 0 <
    t_1 < ...``, the positions there and the velocity from each breakpoint to the next, one
    entry per segment plus the end of the last (whose velocity is 0: the motor holds after
    the program). Positions accumulate as a velocity-driven motor does, ``X_{k+1} = X_k + V_k
    (t_{k+1} - t_k)``, so a ``to_position`` segment ends at its target to rounding. Raises
    :class:`ParameterError` for a ``to_position`` segment that does not move or a segment too
    short to advance the time."""
    times, positions, velocities = [0.0], [0.0], []
    for i, seg in enumerate(segments):
        name = f"protocol.segments[{i}]"
        t, x = times[-1], positions[-1]
        if seg[0] == "velocity":
            v, t_next = seg[1], t + seg[2]
            key, value, unit = "duration", seg[2], "s"
        elif seg[0] == "hold":
            v, t_next = 0.0, t + seg[1]
            key, value, unit = "hold", seg[1], "s"
        else:
            target, speed = seg[1], seg[2]
            if target == x:
                raise ParameterError(f"{name}.to_position", target, f"!= {x!r} m", unit="m",
                                     requirement=f"must differ from the motor position X = "
                                                 f"{x!r} m where the segment starts (a move "
                                                 "needs a distance; use hold to wait)")
            v = speed if target > x else -speed
            t_next = t + abs(target - x) / speed
            key, value, unit = "to_position", target, "m"
        if not (t_next > t and math.isfinite(t_next)):
            raise ParameterError(f"{name}.{key}", value, "a segment that advances the time",
                                 unit=unit, valid_label="values",
                                 requirement=f"gives a segment too short to advance the time "
                                             f"from t = {t!r} s (or an infinite one)")
        velocities.append(v)
        times.append(t_next)
        positions.append(x + v * (t_next - t))
    velocities.append(0.0)
    return times, positions, velocities


def drive_velocity_beside_program(value: Any, which: str) -> ParameterError:
    """The error for a ``protocol.drive_velocity`` given beside a motor program (``which``:
    ``"protocol.segments"`` or ``"protocol.trajectory"``), whatever its value: the program
    sets the velocity and the shorthand is unused. :class:`Protocol` can tell only a value
    other than the default; a scenario file tells any value written (the loaders)."""
    return ParameterError(
        "protocol.drive_velocity", value, "none: not given (the program sets the velocity)",
        unit="m/s" if isinstance(value, numbers.Real) else "", valid_label="value",
        requirement=f"cannot be combined with {which} (the shorthand program "
                    "drive_velocity/motor_stop_time or a motor program, not both: "
                    "remove drive_velocity, or give the velocity in the program)")


@dataclass(frozen=True)
class Protocol:
    """Motor program and output times.

    The motor moves at ``drive_velocity`` from ``t = 0`` (from rest, surfaces at ``h0``) until
    ``motor_stop_time`` (``None``: never stops), after which the motor is held: constant-force
    drainage through the spring. Output every ``output_interval`` (times ``k * dt``, plus
    ``end_time`` if it is not on that grid); full radial profiles at ``profile_times``.

    The defaults fit any ``end_time``: ``output_interval = None`` (the default) means
    :data:`DEFAULT_OUTPUT_INTERVAL` = 0.5 s, or ``end_time`` if that is shorter (the stored
    value is always a number), and ``profile_times`` defaults to none. (The built-in Fig. 4b
    scenario, :meth:`Scenario.default`, asks for :data:`FIG4B_PROFILE_TIMES`.)

    Motor programs (positions are the motor displacement ``X``, m, positive = toward the
    coating, ``X(0) = 0``; :func:`drainage_model.scenario.motor_program.motor_program_for`
    turns a protocol into its piecewise-linear
    :class:`~drainage_model.scenario.motor_program.MotorProgram`):

    * the shorthand ``drive_velocity`` + ``motor_stop_time`` (``X = V t``, then ``V t_stop``);
    * ``segments``: a sequence of segments from ``t = 0``, each (TOML form)
      ``{velocity = "62 nm/s", duration = "30 s"}``, ``{hold = "10 s"}`` or ``{to_position =
      "0 nm", velocity = "100 nm/s"}`` (the speed's sign is taken from the direction; 0 is
      refused); durations > 0. Stored in SI as ``("velocity", V, duration)``, ``("hold",
      duration)``, ``("to_position", X, speed)`` (tuples; the table form, these tuples and
      lists are accepted). After the last segment the motor holds;
    * ``trajectory``: a recorded CSV (columns ``time`` and ``position`` -- or
      ``motor_position`` -- or ``velocity``, units in the header, ``time [s],position [nm]``),
      read when the program is built (not here: a missing file is an error then). A relative
      path is resolved when the protocol is made: against the scenario file's folder by
      :func:`~drainage_model.scenario.toml_io.load_scenario`, else against the working
      directory; the absolute path is stored. ``trajectory_interpolation``: ``"linear"`` (a
      position column, linear between the rows) or ``"previous"`` (a velocity column, each
      row's velocity held until the next row: zero-order hold); after the last row the motor
      holds;
    * ``oscillation``: an :class:`Oscillation` (or a table ``{amplitude = "1 nm", frequency =
      "10 Hz", phase = "0 rad"}``) superposed on any of these, ``X(t) = X_program(t) + a
      sin(2 pi f t + phase)``.

    ``segments``, ``trajectory`` and the shorthand are mutually exclusive: with segments or a
    trajectory, ``drive_velocity`` must keep its default (:data:`DEFAULT_DRIVE_VELOCITY`; a
    scenario file must not give it at all, :func:`drive_velocity_beside_program`) and
    ``motor_stop_time`` must be none. A program may be longer than ``end_time`` (the rest is
    not used) or end before it (the motor then holds).
    """

    drive_velocity: float = field(
        default=DEFAULT_DRIVE_VELOCITY,
        metadata=_meta("velocity", "quantity", "motor velocity V (> 0 approach, < 0 retraction)",
                       **_band(1e-15, 1e-3, "|V| from 1 fm/s to 1 mm/s, or 0", "nm/s")),
    )
    motor_stop_time: float | None = field(
        default=None,
        metadata=_meta("time", "quantity", "time the motor stops (none: never)", optional=True),
    )
    end_time: float = field(default=120.0, metadata=_meta("time", "quantity", "end time"))
    output_interval: float | None = field(
        default=None,
        metadata=_meta("time", "quantity",
                       "time between output rows (default 0.5 s, at most end_time)"),
    )
    profile_times: tuple[float, ...] = field(
        default=(),
        metadata=_meta("time", "quantity_list",
                       "times of the radial profiles (increasing; default none)"),
    )
    segments: tuple[tuple, ...] = field(
        default=(),
        metadata=_meta(None, "segments",
                       "piecewise motor program: velocity/duration, hold and to_position "
                       "segments from t = 0 (default none)"),
    )
    trajectory: str | None = field(
        default=None,
        metadata=_meta(None, "path",
                       "recorded motor trajectory, a CSV file with time and position or "
                       "velocity columns, units in the header (none: no trajectory)",
                       optional=True),
    )
    trajectory_interpolation: str = field(
        default="linear",
        metadata=_meta(None, "choice",
                       "trajectory between rows: linear in position, or the previous row's "
                       "velocity (zero-order hold)", choices=TRAJECTORY_INTERPOLATIONS),
    )
    oscillation: Oscillation | None = field(
        default=None,
        metadata=_meta(None, "oscillation",
                       "sinusoidal oscillation a sin(2 pi f t + phase) superposed on the "
                       "motor program (none: no oscillation)", optional=True),
    )

    def __post_init__(self) -> None:
        _set(self, "drive_velocity", _number("protocol.drive_velocity", self.drive_velocity, "m/s"))
        end = _positive("protocol.end_time", self.end_time, "s")
        assert end is not None
        _set(self, "end_time", end)
        if self.output_interval is None:  # the default: never longer than the run
            _set(self, "output_interval", min(DEFAULT_OUTPUT_INTERVAL, end))
        _set(self, "output_interval",
             _positive("protocol.output_interval", self.output_interval, "s", hi=end,
                       hi_incl=True, note="at most protocol.end_time"))
        _set(self, "motor_stop_time",
             _nonnegative("protocol.motor_stop_time", self.motor_stop_time, "s", optional=True))
        _set(self, "profile_times", self._validated_profile_times(end))
        self._validate_program()

    # ------------------------------------------------------------------ the motor program
    @property
    def program_kind(self) -> str:
        """``"segments"``, ``"trajectory"`` or ``"constant"`` (the shorthand ``drive_velocity``
        + ``motor_stop_time``); an oscillation may come on top of any."""
        if self.segments:
            return "segments"
        if self.trajectory is not None:
            return "trajectory"
        return "constant"

    def _validate_program(self) -> None:
        raw = self.segments
        name = "protocol.segments"
        if raw is None:
            raw = ()
        if isinstance(raw, (str, bytes, Mapping)) or not hasattr(raw, "__iter__"):
            raise ParameterError(name, raw, "a list of segments such as [" + _SEGMENT_FORMS
                                 + "]", valid_label="values",
                                 requirement="must be a list of segments")
        segments = tuple(_segment(i, seg) for i, seg in enumerate(raw))
        segment_breakpoints(segments)  # raises for a segment that does not move or advance
        _set(self, "segments", segments)

        path = self.trajectory
        if path is not None:
            try:
                path = os.fspath(path)
            except TypeError:
                path = None
            if not isinstance(path, str) or not path.strip() or "\0" in path:
                raise ParameterError("protocol.trajectory", self.trajectory,
                                     "the path of a CSV file, or none", valid_label="values",
                                     requirement="must be a file path (a non-empty string)")
            path = os.path.abspath(os.path.expanduser(path))
        _set(self, "trajectory", path)
        _set(self, "trajectory_interpolation",
             _choice("protocol.trajectory_interpolation", self.trajectory_interpolation,
                     TRAJECTORY_INTERPOLATIONS))
        _set(self, "oscillation", Oscillation.from_value(self.oscillation))

        if segments and path is not None:
            raise ParameterError(
                "protocol.trajectory", path, "none when protocol.segments is given",
                valid_label="values",
                requirement="cannot be combined with protocol.segments (one motor program: "
                            "segments or a recorded trajectory)")
        if segments or path is not None:
            which = "protocol.segments" if segments else "protocol.trajectory"
            if self.drive_velocity != DEFAULT_DRIVE_VELOCITY:
                raise drive_velocity_beside_program(self.drive_velocity, which)
            if self.motor_stop_time is not None:
                raise ParameterError(
                    "protocol.motor_stop_time", self.motor_stop_time, "none", unit="s",
                    valid_label="values",
                    requirement=f"cannot be combined with {which} (the motor holds after the "
                                "last segment or row; end the program there, or add a hold)")

    def _validated_profile_times(self, end: float) -> tuple[float, ...]:
        raw = self.profile_times
        name = "protocol.profile_times"
        valid = f"increasing times in [0, {_fnum(end)}] s"
        if isinstance(raw, (str, bytes)) or not hasattr(raw, "__iter__"):
            raise ParameterError(name, raw, valid, requirement="must be a list of times")
        times: list[float] = []
        for i, value in enumerate(raw):
            t = _number(f"{name}[{i}]", value, "s", lo=0.0, hi=end, hi_incl=True,
                        note="within [0, protocol.end_time]")
            assert t is not None
            if times and t <= times[-1]:
                raise ParameterError(
                    f"{name}[{i}]", t, valid, unit="s",
                    requirement=f"must be > {name}[{i - 1}] = {times[-1]!r} s "
                                "(times must be strictly increasing)",
                )
            times.append(t)
        return tuple(times)


@dataclass(frozen=True)
class Numerics:
    """Solver controls.

    ``accuracy`` (m): the target for the largest error of the film thickness h(r, t) over the
    contact zone (h <= min h + ``contact_zone_depth``, 500 nm by default) at every output and
    profile time, space and time discretisation together; the solver chooses the grid and the
    time tolerance that meet it and reports its estimate (``Result.error_estimate``).
    ``radial_nodes`` (between
    :data:`MIN_RADIAL_NODES` and :data:`MAX_RADIAL_NODES`; dense N x N matrices) and ``rtol``
    (local error tolerance of the adaptive time stepper) override that choice when given
    (``None``: chosen from ``accuracy``); ``atol`` (m) is the stepper's absolute tolerance on
    the gap. ``outer_radius``: ``r_max`` where ``p = 0``; ``None`` means ``0.1 R``.
    ``on_contact``: ``"stop"`` the run when the gap closes, or ``"continue"``.
    ``on_accuracy_miss``: a run whose estimate misses the accuracy is returned with a warning
    (``"warn"``: the CLI prints it) or is an ``"error"``. ``max_steps``: cap on
    accepted + rejected time steps.
    """

    accuracy: float = field(
        default=DEFAULT_ACCURACY,
        metadata=_meta("length", "quantity", "target error of h(r, t) in the contact zone",
                       **_band(1e-13, 1e-6, "0.1 pm to 1 µm", "nm")),
    )
    contact_zone_depth: float = field(
        default=DEFAULT_CONTACT_ZONE_DEPTH,
        metadata=_meta("length", "quantity",
                       "depth of the contact zone where the accuracy holds (h <= min h + depth)",
                       **_band(1e-9, 1e-4, "1 nm to 100 µm", "nm")),
    )
    rtol: float | None = field(
        default=None,
        metadata=_meta("dimensionless", "number", "relative tolerance (none: from accuracy)",
                       optional=True),
    )
    atol: float = field(
        default=1e-12, metadata=_meta("length", "quantity", "absolute tolerance on the gap",
                                      **_band(1e-18, 1e-6, "1e-18 m to 1 µm", "nm"))
    )
    radial_nodes: int | None = field(
        default=None,
        metadata=_meta(None, "int", "number of radial grid nodes (none: from accuracy)",
                       optional=True),
    )
    outer_radius: float | None = field(
        default=None,
        metadata=_meta("length", "quantity", "outer radius r_max (none: 0.1 R)", optional=True,
                       **_band(1e-6, 1.0, "1 µm to 1 m", "mm")),
    )
    on_contact: str = field(
        default="stop",
        metadata=_meta(None, "choice", "what to do when the gap closes",
                       choices=ON_CONTACT_CHOICES),
    )
    on_accuracy_miss: str = field(
        default="warn",
        metadata=_meta(None, "choice", "what a run that misses the accuracy does",
                       choices=ON_ACCURACY_MISS_CHOICES),
    )
    max_steps: int = field(default=200000, metadata=_meta(None, "int", "maximum time steps"))

    def __post_init__(self) -> None:
        _set(self, "accuracy", _number("numerics.accuracy", self.accuracy, "m",
                                       lo=MIN_ACCURACY, hi=MAX_ACCURACY, hi_incl=True))
        _set(self, "contact_zone_depth", _positive("numerics.contact_zone_depth",
                                                   self.contact_zone_depth, "m"))
        _set(self, "rtol", _number("numerics.rtol", self.rtol, lo=1e-12, hi=1e-1, hi_incl=True,
                                   optional=True))
        _set(self, "atol", _positive("numerics.atol", self.atol, "m"))
        if self.radial_nodes is not None:
            _set(self, "radial_nodes",
                 _integer("numerics.radial_nodes", self.radial_nodes, MIN_RADIAL_NODES,
                          MAX_RADIAL_NODES,
                          note="memory limit: the solver stores dense N x N float64 matrices, "
                               f"{MAX_RADIAL_NODES} nodes = "
                               f"{MAX_RADIAL_NODES**2 * 8 / 1e6:.0f} MB per matrix"))
        _set(self, "outer_radius",
             _positive("numerics.outer_radius", self.outer_radius, "m", optional=True))
        _set(self, "on_contact", _choice("numerics.on_contact", self.on_contact,
                                         ON_CONTACT_CHOICES))
        _set(self, "on_accuracy_miss", _choice("numerics.on_accuracy_miss",
                                               self.on_accuracy_miss, ON_ACCURACY_MISS_CHOICES))
        _set(self, "max_steps", _integer("numerics.max_steps", self.max_steps, 1))

    def outer_radius_for(self, geometry: Geometry) -> float:
        """``r_max`` in metres: ``outer_radius`` or, if ``None``, ``0.1 * sphere_radius``."""
        if self.outer_radius is not None:
            return self.outer_radius
        return DEFAULT_OUTER_RADIUS_FACTOR * geometry.sphere_radius


@dataclass(frozen=True)
class DimensionlessGroups:
    """The paper's dimensionless groups (eq. 7 of Wang & Frechette 2018).

    ``T = delta / sqrt(R h0)`` (``None`` unless layered), ``kappa = eta |V| R^{3/2} /
    (E* h0^{5/2})`` (``None`` for rigid), ``beta = k h0^2 / (6 pi eta R^2 |V|)`` (``None`` for
    ``k = inf``, no spring or ``V = 0``), ``hs_hat = h_s / h0``. Scales: ``length_scale =
    sqrt(R h0)`` (radial), ``time_scale = h0 / |V|`` (``None`` for ``V = 0``), ``pressure_scale
    = eta R |V| / h0^2``. With a motor program ``|V|`` is its fastest segment's speed.
    """

    T: float | None
    kappa: float | None
    beta: float | None
    hs_hat: float
    length_scale: float
    time_scale: float | None
    pressure_scale: float

    def as_dict(self) -> dict[str, float | None]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


SECTIONS: dict[str, type] = {
    "geometry": Geometry,
    "coating": Coating,
    "fluid": Fluid,
    "apparatus": Apparatus,
    "surface_forces": SurfaceForces,
    "protocol": Protocol,
    "numerics": Numerics,
}


@dataclass(frozen=True)
class Scenario:
    """A complete, validated run description (SI). ``Scenario()`` is the paper's Fig. 4b case:
    delta = 54 um, E = 1.05 MPa, nu = 0.5, R = 19.1 mm, h0 = 1974 nm, V = 62 nm/s,
    eta = 0.2 Pa s, k = 165.3 N/m, h_s = 35 nm, 120 s, output every 0.5 s, profile at 71.2 s
    (the profile time belongs to this built-in case: a bare ``Protocol()`` asks for none).

    Cross-field checks: ``r_max <= R`` (the paraboloid needs r < R), ``h0 <= 0.1 R``
    (lubrication, :data:`MAX_GAP_TO_RADIUS`; above 0.01 R the loaders warn with the estimated
    error, :mod:`~drainage_model.scenario.lubrication_range`), a gap ``h0 - X(0)`` > 0 at
    t = 0 (an oscillation's phase starts the motor at ``X(0) = a sin(phase)``; every other
    program at 0), and a sphere on no spring
    (``apparatus.spring_constant = None``) has no motor: ``protocol.drive_velocity = 0`` and no
    ``protocol.motor_stop_time``.
    """

    geometry: Geometry = field(default_factory=Geometry)
    coating: Coating = field(default_factory=Coating)
    fluid: Fluid = field(default_factory=Fluid)
    apparatus: Apparatus = field(default_factory=Apparatus)
    surface_forces: SurfaceForces = field(default_factory=SurfaceForces)
    protocol: Protocol = field(default_factory=lambda: Protocol(profile_times=FIG4B_PROFILE_TIMES))
    numerics: Numerics = field(default_factory=Numerics)
    name: str = "fig4b"

    def __post_init__(self) -> None:
        for section, cls in SECTIONS.items():
            value = getattr(self, section)
            if not isinstance(value, cls):
                raise ParameterError(
                    section, value, f"a {cls.__name__} instance",
                    requirement=f"must be a {cls.__name__}",
                )
        if not isinstance(self.name, str) or not self.name.strip() or "\n" in self.name:
            raise ParameterError("name", self.name, "a non-empty one-line string",
                                 requirement="must be a non-empty one-line string")
        radius = self.geometry.sphere_radius
        if self.numerics.outer_radius is not None and self.numerics.outer_radius > radius:
            raise ParameterError(
                "numerics.outer_radius", self.numerics.outer_radius,
                f"(0, {_fnum(radius)}] m", unit="m",
                requirement=f"must be <= geometry.sphere_radius = {radius!r} m "
                            "(the paraboloid r^2/2R needs r < R)",
            )
        gap_limit = MAX_GAP_TO_RADIUS * radius
        if self.apparatus.initial_gap > gap_limit:
            raise ParameterError(
                "apparatus.initial_gap", self.apparatus.initial_gap,
                f"(0, {gap_limit:.6g}] m", unit="m",
                requirement=f"must be <= {MAX_GAP_TO_RADIUS:g} * geometry.sphere_radius = "
                            f"{gap_limit:.6g} m (the lubrication approximation needs h0 << R: "
                            f"its force error is {lubrication_error(MAX_GAP_TO_RADIUS):.0%} "
                            f"there; check the unit)",
            )
        self._check_start_gap()
        if self.apparatus.spring_constant is None:
            no_motor = ("(a sphere on no spring has no motor: apparatus.spring_constant = none; "
                        "drive a free sphere by apparatus.initial_velocity or "
                        "apparatus.applied_force)")
            for key in ("segments", "trajectory", "oscillation"):
                program = getattr(self.protocol, key)
                if program:
                    raise ParameterError(
                        f"protocol.{key}", program, "none", valid_label="values",
                        requirement="must be none " + no_motor)
            if self.protocol.drive_velocity != 0.0:
                raise ParameterError(
                    "protocol.drive_velocity", self.protocol.drive_velocity, "[0, 0]",
                    unit="m/s", requirement="must be 0 m/s " + no_motor,
                )
            if self.protocol.motor_stop_time is not None:
                raise ParameterError(
                    "protocol.motor_stop_time", self.protocol.motor_stop_time, "none",
                    unit="s", valid_label="values", requirement="must be none " + no_motor,
                )

    def _check_start_gap(self) -> None:
        """The gap at t = 0, ``h0 - X(0)``, must be open: a phased oscillation starts the motor
        at ``X(0) = a sin(phase)`` (every program's own ``X(0)`` is 0)."""
        osc = self.protocol.oscillation
        if osc is None:
            return
        h0 = self.apparatus.initial_gap
        x0 = osc.amplitude * math.sin(osc.phase)
        if h0 - x0 > 0.0:
            return
        raise ParameterError(
            "protocol.oscillation.phase", osc.phase,
            f"amplitude * sin(phase) < apparatus.initial_gap = {h0 * 1e9:.6g} nm", unit="rad",
            valid_label="values",
            requirement=f"with protocol.oscillation.amplitude = {osc.amplitude * 1e9:.6g} nm "
                        f"starts the motor at X(0) = amplitude * sin(phase) = {x0 * 1e9:.6g} nm"
                        f", so the gap at t = 0 would be h0 - X(0) = {(h0 - x0) * 1e9:.6g} nm "
                        "(the surfaces would start pressed into each other; the gap must be "
                        "> 0: lower protocol.oscillation.amplitude, change "
                        "protocol.oscillation.phase, or raise apparatus.initial_gap)")

    @classmethod
    def default(cls) -> Scenario:
        """The paper's Fig. 4b scenario (stratified coating with a 35 nm shifted plane)."""
        return cls()

    @property
    def outer_radius(self) -> float:
        """``r_max`` in metres (``numerics.outer_radius`` or ``0.1 R``)."""
        return self.numerics.outer_radius_for(self.geometry)

    def dimensionless(self, speed: float | None = None) -> DimensionlessGroups:
        """T, kappa, beta and hs_hat of this scenario (see :class:`DimensionlessGroups`), at
        the speed ``|V|`` of ``protocol.drive_velocity`` or of the fastest of
        ``protocol.segments``; ``speed`` (m/s) gives it instead (a recorded trajectory's: the
        file is not read here, see
        :attr:`drainage_model.scenario.motor_program.MotorProgram.velocities`)."""
        R = self.geometry.sphere_radius
        h0 = self.apparatus.initial_gap
        eta = self.fluid.viscosity
        k = self.apparatus.spring_constant
        if speed is None:
            speed = abs(self.protocol.drive_velocity)
            if self.protocol.segments:  # a program: its fastest segment
                speed = max(abs(float(v)) for v in
                            segment_breakpoints(self.protocol.segments)[2])
        speed = abs(float(speed))
        if self.apparatus.free_sphere and self.apparatus.initial_velocity:
            speed = abs(self.apparatus.initial_velocity)  # a free sphere's own speed scale
        c = self.coating
        T = c.thickness / math.sqrt(R * h0) if c.model == "layered" and c.thickness else None
        e_star = c.reduced_modulus
        kappa = None if math.isinf(e_star) else eta * speed * R**1.5 / (e_star * h0**2.5)
        beta = None
        if speed > 0.0 and k is not None and math.isfinite(k):
            beta = k * h0**2 / (6.0 * math.pi * eta * R**2 * speed)
        return DimensionlessGroups(
            T=T,
            kappa=kappa,
            beta=beta,
            hs_hat=self.fluid.shifted_plane / h0,
            length_scale=math.sqrt(R * h0),
            time_scale=h0 / speed if speed > 0.0 else None,
            pressure_scale=eta * R * speed / h0**2,
        )

    def replace(self, changes: Mapping[str, Any]) -> Scenario:
        """A copy with parameters replaced by their dotted names, e.g.
        ``scenario.replace({"numerics.accuracy": 1e-10})``: SI values, each section validated
        and the scenario as a whole; an unknown name is a :class:`ParameterError`. (Unit
        strings and the flat members of ``protocol.oscillation`` or of the Prony series:
        :func:`~drainage_model.scenario.toml_io.scenario_from_flat`.)"""
        updates: dict[str, dict[str, Any]] = {}
        name = self.name
        for dotted, value in changes.items():
            if dotted == "name":
                name = value
                continue
            section, _, key = str(dotted).partition(".")
            cls = SECTIONS.get(section)
            if cls is None or key not in {f.name for f in fields(cls)}:
                raise ParameterError(
                    str(dotted), value, "a parameter's dotted name", valid_label="names",
                    message=f"{dotted!s} is not a parameter: a name is section.key with a "
                            "section of " + ", ".join(SECTIONS))
            updates.setdefault(section, {})[key] = value
        sections = {k: dataclass_replace(getattr(self, k), **v) for k, v in updates.items()}
        return dataclass_replace(self, name=name, **sections)
