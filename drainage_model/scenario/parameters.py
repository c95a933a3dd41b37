"""Frozen, validated scenario parameters in SI units.

One dataclass per physical group, each validated at construction (``__post_init__``), so an
invalid object cannot exist; :func:`dataclasses.replace` re-validates. Every rejection is a
:class:`~drainage_model.scenario.errors.ParameterError` naming the dotted parameter, the value and
the
valid range.

Symbols (Wang & Frechette 2018, eq. 1-7): ``R`` sphere radius, ``delta`` coating thickness,
``E`` Young's modulus, ``nu`` Poisson ratio, ``E* = E/(1 - nu^2)`` reduced modulus, ``eta``
viscosity, ``h_s`` shifted no-slip plane, ``k`` spring constant, ``h0`` initial central gap,
``V`` drive velocity (> 0 approach, < 0 retraction). The default :class:`Scenario` is the paper's
Fig. 4b case.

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
from dataclasses import dataclass, field, fields
from typing import Any

from .errors import ParameterError

__all__ = [
    "COATING_MODELS",
    "ON_CONTACT_CHOICES",
    "SLIP_WALLS_CHOICES",
    "DEFAULT_ACCURACY",
    "MAX_ACCURACY",
    "MIN_ACCURACY",
    "MAX_RADIAL_NODES",
    "MIN_RADIAL_NODES",
    "MAX_GAP_TO_RADIUS",
    "DEFAULT_OUTER_RADIUS_FACTOR",
    "DEFAULT_OUTPUT_INTERVAL",
    "FIG4B_PROFILE_TIMES",
    "Geometry",
    "Coating",
    "Fluid",
    "Apparatus",
    "Protocol",
    "Numerics",
    "Scenario",
    "DimensionlessGroups",
    "SECTIONS",
]

COATING_MODELS = ("layered", "half_space", "rigid")
SLIP_WALLS_CHOICES = ("one", "both")
ON_CONTACT_CHOICES = ("stop", "continue")

MIN_RADIAL_NODES = 20
#: Default target error of h(r, t) in the contact zone (m): well below what interferometry
#: resolves (~1 nm), and at least as accurate as the fixed 200-node grid it replaced.
DEFAULT_ACCURACY = 1e-10
#: Accuracy bounds (m): below 1e-13 m the gap's own rounding (h is a sum of terms ~h0) and the
#: pressure solve limit what can be attained; above 1 um nothing of the film is resolved.
MIN_ACCURACY, MAX_ACCURACY = 1e-13, 1e-6
#: Memory limit: the solver keeps dense N x N float64 matrices (elastic influence matrix,
#: Jacobian, LU factors); at N = 4000 each one is 4000^2 * 8 B = 128 MB.
MAX_RADIAL_NODES = 4000
#: r_max = 0.1 R unless ``numerics.outer_radius`` is given (the paper's "r < 0.1R").
DEFAULT_OUTER_RADIUS_FACTOR = 0.1
#: The lubrication approximation needs h << R; h0 above 1 % of R is refused (this also catches
#: unit slips such as "1974 um" for "1974 nm").
MAX_GAP_TO_RADIUS = 0.01
#: ``Protocol.output_interval`` when not given: 0.5 s, or the end time if the run is shorter.
DEFAULT_OUTPUT_INTERVAL = 0.5
#: Profile times of the built-in Fig. 4b scenario (:meth:`Scenario.default`), the paper's
#: Fig. 5b; not a default of :class:`Protocol` (a shorter run would be invalid).
FIG4B_PROFILE_TIMES: tuple[float, ...] = (71.2,)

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
    """The surface force apparatus: cantilever spring and starting gap (eq. 6).

    ``spring_constant = inf`` means prescribed motion (the gap follows the motor exactly).
    """

    spring_constant: float = field(
        default=165.3,
        metadata=_meta("stiffness", "quantity", "spring constant k (inf: prescribed motion)",
                       **_band(1e-4, 1e7, "1e-4 to 1e7 N/m, or inf")),
    )
    initial_gap: float = field(
        default=1974e-9, metadata=_meta("length", "quantity", "initial central gap h0",
                                        **_band(1e-10, 1e-3, "0.1 nm to 1 mm", "nm"))
    )

    def __post_init__(self) -> None:
        _set(self, "spring_constant",
             _positive("apparatus.spring_constant", self.spring_constant, "N/m", hi_incl=True))
        _set(self, "initial_gap", _positive("apparatus.initial_gap", self.initial_gap, "m"))

    @property
    def prescribed_motion(self) -> bool:
        """True for an infinitely stiff spring."""
        return math.isinf(self.spring_constant)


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
    """

    drive_velocity: float = field(
        default=62e-9,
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
    contact zone (h <= min h + 500 nm) at every output and profile time, space and time
    discretisation together; the solver chooses the grid and the time tolerance that meet it
    and reports its estimate (``Result.error_estimate``). ``radial_nodes`` (between
    :data:`MIN_RADIAL_NODES` and :data:`MAX_RADIAL_NODES`; dense N x N matrices) and ``rtol``
    (local error tolerance of the adaptive time stepper) override that choice when given
    (``None``: chosen from ``accuracy``); ``atol`` (m) is the stepper's absolute tolerance on
    the gap. ``outer_radius``: ``r_max`` where ``p = 0``; ``None`` means ``0.1 R``.
    ``on_contact``: ``"stop"`` the run when the gap closes, or ``"continue"``. ``max_steps``:
    cap on accepted + rejected time steps.
    """

    accuracy: float = field(
        default=DEFAULT_ACCURACY,
        metadata=_meta("length", "quantity", "target error of h(r, t) in the contact zone",
                       **_band(1e-13, 1e-6, "0.1 pm to 1 µm", "nm")),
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
    max_steps: int = field(default=200000, metadata=_meta(None, "int", "maximum time steps"))

    def __post_init__(self) -> None:
        _set(self, "accuracy", _number("numerics.accuracy", self.accuracy, "m",
                                       lo=MIN_ACCURACY, hi=MAX_ACCURACY, hi_incl=True))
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
    ``k = inf`` or ``V = 0``), ``hs_hat = h_s / h0``. Scales: ``length_scale = sqrt(R h0)``
    (radial), ``time_scale = h0 / |V|`` (``None`` for ``V = 0``), ``pressure_scale = eta R |V| /
    h0^2``.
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
    "protocol": Protocol,
    "numerics": Numerics,
}


@dataclass(frozen=True)
class Scenario:
    """A complete, validated run description (SI). ``Scenario()`` is the paper's Fig. 4b case:
    delta = 54 um, E = 1.05 MPa, nu = 0.5, R = 19.1 mm, h0 = 1974 nm, V = 62 nm/s,
    eta = 0.2 Pa s, k = 165.3 N/m, h_s = 35 nm, 120 s, output every 0.5 s, profile at 71.2 s
    (the profile time belongs to this built-in case: a bare ``Protocol()`` asks for none).

    Cross-field checks: ``r_max <= R`` (the paraboloid needs r < R) and ``h0 <= 0.01 R``
    (lubrication, :data:`MAX_GAP_TO_RADIUS`).
    """

    geometry: Geometry = field(default_factory=Geometry)
    coating: Coating = field(default_factory=Coating)
    fluid: Fluid = field(default_factory=Fluid)
    apparatus: Apparatus = field(default_factory=Apparatus)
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
                            f"{gap_limit:.6g} m (lubrication needs h0 << R; check the unit)",
            )

    @classmethod
    def default(cls) -> Scenario:
        """The paper's Fig. 4b scenario (stratified coating with a 35 nm shifted plane)."""
        return cls()

    @property
    def outer_radius(self) -> float:
        """``r_max`` in metres (``numerics.outer_radius`` or ``0.1 R``)."""
        return self.numerics.outer_radius_for(self.geometry)

    def dimensionless(self) -> DimensionlessGroups:
        """T, kappa, beta and hs_hat of this scenario (see :class:`DimensionlessGroups`)."""
        R = self.geometry.sphere_radius
        h0 = self.apparatus.initial_gap
        eta = self.fluid.viscosity
        k = self.apparatus.spring_constant
        speed = abs(self.protocol.drive_velocity)
        c = self.coating
        T = c.thickness / math.sqrt(R * h0) if c.model == "layered" and c.thickness else None
        e_star = c.reduced_modulus
        kappa = None if math.isinf(e_star) else eta * speed * R**1.5 / (e_star * h0**2.5)
        beta = None
        if speed > 0.0 and math.isfinite(k):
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
