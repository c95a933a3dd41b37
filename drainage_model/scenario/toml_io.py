"""Scenario files (TOML) and flat dotted parameter maps.

File format (every key optional; omitted keys take the Fig. 4b values of
:class:`~drainage_model.scenario.parameters.Scenario`, except ``profile_times`` (default: none)
and ``output_interval`` (default 0.5 s, or ``end_time`` if shorter), so that no default makes a
valid file invalid; quantities are numbers in SI or strings with units)::

    name = "fig4b"                     # optional; default: the file name without .toml
    [geometry]
    sphere_radius = "19.1 mm"
    [coating]
    model = "layered"                  # "layered" | "half_space" | "rigid"
    thickness = "54 um"                # layered only
    youngs_modulus = "1.05 MPa"        # not for rigid
    poisson_ratio = 0.5                # not for rigid
    rheology = "elastic"               # | "kelvin_voigt" | "standard_linear_solid" | "prony"
    retardation_time = "2 s"           # kelvin_voigt: tau = eta_s/E (or solid_viscosity)
    instantaneous_modulus = "3 MPa"    # standard_linear_solid: E_0 (youngs_modulus = E_inf)
    relaxation_time = "1 s"            # standard_linear_solid: tau_R of E(t)
    prony_terms = [{modulus = "0.5 MPa", relaxation_time = "0.1 s"}]  # prony (or "terms.csv")
    [fluid]
    viscosity = "0.2 Pa*s"
    shifted_plane = "35 nm"
    slip_length = "0 nm"               # Navier slip
    slip_walls = "both"                # "one" | "both"
    [apparatus]
    spring_constant = "165.3 N/m"      # "inf": prescribed motion; "none": no spring (free
    initial_gap = "1974 nm"            #  sphere: needs a mass, and has no motor)
    mass = "0 g"                       # > 0: a sphere with inertia
    initial_velocity = "0 mm/s"        # with a mass only (> 0 approach)
    applied_force = "0 mN"             # constant force toward the flat (e.g. buoyant weight)
    [surface_forces]                   # all off by default
    hamaker_constant = "4e-19 J"       # van der Waals, > 0 attractive (0: none)
    retardation_length = "100 nm"      # optional: Gregory's retarded form (default none)
    equilibrium_gap = "0.3 nm"         # optional: 9-3 law repulsive core (default none)
    salt_concentration = "1 mM"        # or debye_length = "9.6 nm", not both
    valence = 1                        # z of the symmetric z:z salt
    temperature = "25 degC"
    relative_permittivity = 78.4
    surface_potentials = ["-50 mV", "-50 mV"]  # sphere, flat (default none: no double layer)
    double_layer = "superposition"     # | "constant_potential" | "constant_charge"
    [protocol]
    drive_velocity = "62 nm/s"
    motor_stop_time = "50 s"           # optional: constant-force drainage afterwards
    end_time = "120 s"
    output_interval = "0.5 s"
    profile_times = ["71.2 s"]
    # motor programs instead of drive_velocity/motor_stop_time (one of the two), see
    # drainage_model.scenario.motor_program:
    # segments = [{velocity = "62 nm/s", duration = "30 s"}, {hold = "10 s"},
    #             {to_position = "0 nm", velocity = "100 nm/s"}]
    # trajectory = "motor.csv"         # relative to this file; time + position or velocity
    # trajectory_interpolation = "linear"  # | "previous" (a velocity column, held)
    # oscillation = {amplitude = "1 nm", frequency = "10 Hz", phase = "0 rad"}  # on any
    [numerics]
    accuracy = "0.1 nm"                # target error of h(r, t) in the contact zone
    rtol = "auto"                      # default: chosen from accuracy (or a number)
    atol = "1e-12 m"
    radial_nodes = "auto"              # default: chosen from accuracy (or an integer)
    outer_radius = "1.91 mm"           # default 0.1 * sphere_radius
    on_contact = "stop"                # "stop" | "continue"
    on_accuracy_miss = "warn"          # | "error": a run that misses the accuracy fails
    max_steps = 200000

With ``coating.model = "rigid"`` omitted elastic keys become ``None`` (not used); with
``"half_space"`` an omitted thickness becomes ``None``; with ``apparatus.spring_constant =
"none"`` an omitted ``protocol.drive_velocity`` is 0 (no spring, no motor). Optional quantities
may also be given as the string ``"none"``.

Legal but suspicious input in a file gives a
:class:`~drainage_model.scenario.errors.PlausibilityWarning` (see :func:`plausibility_messages`):
a bare number outside its parameter's plausible band (SI is assumed, so ``thickness = 54`` is
54 m), a key ignored by the coating model, a motor stop at or after the end time. A sweep file
given where a scenario is expected is refused with a hint to use ``drainage sweep``.

The flat form (:func:`flatten_scenario`, :func:`scenario_from_flat`) uses dotted names,
``"geometry.sphere_radius"``, ``"coating.model"``, ..., plus ``"name"``; the FMU adapter uses
them as its parameter names and :func:`parameter_specs` gives their units and descriptions.
``protocol.segments`` is a tuple of stored segments (``("hold", 10.0)``, ...; tables accepted),
and the oscillation appears by its members ``protocol.oscillation.amplitude``, ``.frequency``
and ``.phase`` (what a sweep grid varies).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import numbers
import os
import sys
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

from .errors import ParameterError, PlausibilityWarning, ScenarioFileError, format_value
from .lubrication_range import initial_gap_message
from .lubrication_range import length_text as _length_text
from .parameters import (
    PRONY_MAX_TERMS,
    SECTIONS,
    Oscillation,
    Scenario,
    drive_velocity_beside_program,
)
from .units import DIMENSIONS, to_si, unit_factor

__all__ = [
    "ParameterSpec",
    "parameter_specs",
    "load_scenario",
    "scenario_from_dict",
    "scenario_to_dict",
    "scenario_to_toml",
    "save_scenario",
    "flatten_scenario",
    "scenario_from_flat",
    "bare_number_message",
    "plausibility_messages",
    "warn_implausible",
]

PathLike = str | os.PathLike[str]


@dataclass(frozen=True)
class ParameterSpec:
    """One scenario parameter: dotted ``name``, its ``section`` and ``key``, the ``kind``
    (``"quantity"``, ``"number"``, ``"quantity_list"``, ``"int"``, ``"choice"``, ``"str"``),
    physical ``dimension`` and SI ``unit`` (``""`` if none), whether ``None`` is allowed,
    the allowed ``choices``, a one-line ``description``, the ``default`` (SI, of the built-in
    scenario), the ``plausible`` band ``(lo, hi, text)`` of ``|value|`` (SI; ``None``: no band)
    and the user unit a bare number most likely meant (``unit_hint``)."""

    name: str
    section: str
    key: str
    kind: str
    dimension: str | None
    unit: str
    optional: bool
    choices: tuple[str, ...]
    description: str
    default: Any
    plausible: tuple[float, float, str] | None = None
    unit_hint: str = ""


def _build_specs() -> dict[str, ParameterSpec]:
    defaults = Scenario.default()
    specs: dict[str, ParameterSpec] = {
        "name": ParameterSpec("name", "", "name", "str", None, "", False, (),
                              "scenario name", defaults.name)
    }
    for section, cls in SECTIONS.items():
        default_obj = getattr(defaults, section)
        for f in dataclasses.fields(cls):
            meta = f.metadata
            dim = meta.get("dimension")
            name = f"{section}.{f.name}"
            if meta.get("kind") == "oscillation":
                specs.update(_table_specs(section, f, Oscillation))
                continue
            if meta.get("kind") == "prony_terms":
                specs.update(_prony_specs(section, f))
                continue
            specs[name] = ParameterSpec(
                name=name,
                section=section,
                key=f.name,
                kind=meta.get("kind", "number"),
                dimension=dim,
                unit=DIMENSIONS.get(dim, "") if dim else "",
                optional=bool(meta.get("optional", False)),
                choices=tuple(meta.get("choices", ())),
                description=meta.get("doc", ""),
                default=getattr(default_obj, f.name),
                plausible=meta.get("plausible"),
                unit_hint=meta.get("unit_hint", ""),
            )
    return specs


def _table_specs(section: str, f: dataclasses.Field, cls: type) -> dict[str, ParameterSpec]:
    """A table-valued field (``protocol.oscillation``): its own spec (kind ``"oscillation"``,
    the TOML key: a table, or none) and one flat spec per member (``protocol.oscillation.
    amplitude``, ..., optional quantities; all none = no oscillation), which are what
    :func:`parameter_specs`, :func:`flatten_scenario` and sweeps use."""
    name = f"{section}.{f.name}"
    out = {name: ParameterSpec(name, section, f.name, f.metadata["kind"], None, "", True, (),
                               f.metadata.get("doc", ""), None)}
    for member in dataclasses.fields(cls):
        dim = member.metadata.get("dimension")
        dotted = f"{name}.{member.name}"
        out[dotted] = ParameterSpec(
            name=dotted, section=section, key=f"{f.name}.{member.name}", kind="quantity",
            dimension=dim, unit=DIMENSIONS.get(dim, dim or ""), optional=True, choices=(),
            description=member.metadata.get("doc", "") + f" (none: no {f.name})",
            default=None, plausible=member.metadata.get("plausible"),
            unit_hint=member.metadata.get("unit_hint", ""))
    return out


#: Flat (and FMU) form of ``coating.prony_terms``: ``coating.prony_modulus_k`` and
#: ``coating.prony_relaxation_time_k``, k = 1 .. PRONY_MAX_TERMS (0: no term k).
_PRONY_MEMBERS = (("modulus", "pressure", "prony_modulus_{k}", "Prony relaxation modulus E_{k}"),
                  ("relaxation_time", "time", "prony_relaxation_time_{k}",
                   "Prony relaxation time tau_{k}"))


def _prony_specs(section: str, f: dataclasses.Field) -> dict[str, ParameterSpec]:
    """``coating.prony_terms`` (kind ``"prony_terms"``: a list of tables or a CSV file in a
    scenario file) and its flat members, one modulus and one relaxation time per term
    (quantities, default 0 = no such term): FMI 2.0 has no table parameters, so the FMU,
    sweeps and the CSV headers use these."""
    name = f"{section}.{f.name}"
    out = {name: ParameterSpec(name, section, f.name, "prony_terms", None, "", False, (),
                               f.metadata.get("doc", ""), ())}
    for k in range(1, PRONY_MAX_TERMS + 1):
        for _member, dim, key, doc in _PRONY_MEMBERS:
            dotted = f"{section}.{key.format(k=k)}"
            out[dotted] = ParameterSpec(
                name=dotted, section=section, key=key.format(k=k), kind="quantity",
                dimension=dim, unit=DIMENSIONS[dim], optional=True, choices=(),
                description=doc.format(k=k) + " of coating.prony_terms (rheology 'prony'; "
                "0: no term)", default=0.0)
    return out


def _is_prony_member(key: str) -> bool:
    return key.startswith(("prony_modulus_", "prony_relaxation_time_"))


_SPECS = _build_specs()
#: Table-valued fields (their members are the flat parameters).
_TABLE_KINDS = ("oscillation", "prony_terms")
#: Keys of [protocol] that make a motor program (no spring: no motor).
_PROGRAM_KEYS = ("segments", "trajectory")


def parameter_specs() -> list[ParameterSpec]:
    """All scenario parameters in file order (``"name"`` first): the flat names of
    :func:`flatten_scenario` (a table such as ``protocol.oscillation`` by its members,
    ``protocol.oscillation.amplitude``, ...)."""
    return [s for s in _SPECS.values() if s.kind not in _TABLE_KINDS]


# ------------------------------------------------------------------------------- conversion
def _suggest(word: str, options: list[str]) -> str:
    close = difflib.get_close_matches(word, options, n=1)
    return f"; did you mean {close[0]!r}?" if close else ""


def _unknown(dotted: str, word: str, options: list[str], where: str) -> ScenarioFileError:
    valid = ", ".join(options)
    return ScenarioFileError(
        dotted,
        f"unknown {where} {dotted!r}{_suggest(word, options)} (valid: {valid})",
        value=dotted,
        valid=valid,
    )


def _convert(spec: ParameterSpec, value: Any) -> Any:
    """A file/flat value -> the SI value the dataclass expects (range checks happen there)."""
    if value is None:
        return None
    kind = spec.kind
    if spec.optional and isinstance(value, str) and (
            value.strip().lower() == "none"
            or (value.strip().lower() == "auto" and spec.default is None)):
        # "auto" reads better for the numerics chosen from the accuracy; it is not a word for
        # the "none" of a parameter whose default is a value (no spring is "none", not "auto")
        return None
    if kind in ("quantity", "number"):
        return to_si(value, spec.dimension or "dimensionless", spec.name)
    if kind == "quantity_list":
        if isinstance(value, (str, int, float)) and not isinstance(value, bool):
            value = [value]
        if not isinstance(value, (list, tuple)):
            example = _LIST_EXAMPLES.get(spec.dimension or "", "[\"71.2 s\"]")
            what = "times" if spec.dimension == "time" else f"{spec.dimension} quantities"
            raise ParameterError(spec.name, value, f"a list of {what} such as {example}",
                                 valid_label="values", requirement="must be a list")
        return tuple(to_si(v, spec.dimension or "dimensionless", f"{spec.name}[{i}]")
                     for i, v in enumerate(value))
    if kind == "prony_terms":
        return _convert_prony(value)
    if kind == "str" and not isinstance(value, str):
        raise ParameterError(spec.name, value, "a string", valid_label="values",
                             requirement="must be a string")
    return value  # int / choice: validated by the dataclass


def _convert_prony(value: Any) -> Any:
    """``coating.prony_terms`` from a file or flat map: a CSV file name (columns ``modulus``
    and ``relaxation_time``, units in brackets, e.g. ``modulus [MPa]``; bare names are SI), or
    a list of ``{modulus, relaxation_time}`` tables / pairs with unit strings or SI numbers;
    the dataclass checks the values."""
    if isinstance(value, (str, os.PathLike)):
        return _read_prony_csv(value)
    if isinstance(value, Mapping) or not isinstance(value, (list, tuple)):
        return value  # refused by the dataclass, which names the forms
    out = []
    for i, term in enumerate(value, 1):
        where = f"coating.prony_terms[{i}]"
        if isinstance(term, Mapping):
            term = dict(term)
            for key, dim in (("modulus", "pressure"), ("relaxation_time", "time")):
                if key in term and term[key] is not None:
                    term[key] = to_si(term[key], dim, f"{where}.{key}")
            out.append(term)
        elif isinstance(term, (list, tuple)) and len(term) == 2:
            out.append((to_si(term[0], "pressure", f"{where}.modulus"),
                         to_si(term[1], "time", f"{where}.relaxation_time")))
        else:
            out.append(term)
    return tuple(out)


def _read_prony_csv(path: Any) -> tuple[tuple[float, float], ...]:
    """The Prony terms of a CSV file (see :func:`_convert_prony`): UTF-8 (a byte-order mark
    allowed), ``#`` comment and blank lines skipped, a ``,``, ``;`` or tab delimiter; errors
    name the file and line. (Read here with :mod:`csv`: this module may not import
    :mod:`.csv_io`, which imports it.)"""
    import csv
    import re

    name = "coating.prony_terms"
    what = "a CSV file with columns modulus and relaxation_time"

    def fail(requirement: str) -> ParameterError:
        return ParameterError(name, os.fspath(path), what, valid_label="values",
                              requirement=requirement)

    try:
        with open(path, encoding="utf-8-sig") as fh:
            text = fh.read()
    except (OSError, UnicodeDecodeError) as exc:
        raise fail(f"cannot be read: {exc}") from None
    lines = [(i, line) for i, line in enumerate(text.splitlines(), 1)
             if line.strip() and not line.lstrip().startswith("#")]
    if not lines:
        raise fail("has no header row")
    header = lines[0][1]
    delimiter = next((d for d in (";", "\t", ",") if d in header), ",")
    rows = list(csv.reader([line for _, line in lines], delimiter=delimiter))
    columns: dict[str, tuple[int, float]] = {}
    for i, cell in enumerate(rows[0]):
        m = re.fullmatch(r"\s*([A-Za-z_]+)\s*(?:\[(.*)\])?\s*", cell)
        if not m or m.group(1) not in ("modulus", "relaxation_time"):
            continue
        dim = "pressure" if m.group(1) == "modulus" else "time"
        factor = 1.0 if not m.group(2) else to_si(f"1 {m.group(2)}", dim,
                                                  f"{name} ({path}: {cell.strip()})")
        columns[m.group(1)] = (i, factor)
    missing = [c for c in ("modulus", "relaxation_time") if c not in columns]
    if missing:
        raise fail(f"has no column {' or '.join(missing)} (found {rows[0]}; e.g. "
                   "'modulus [MPa]', 'relaxation_time [s]')")
    terms = []
    for (number, _), row in zip(lines[1:], rows[1:], strict=True):
        if not any(c.strip() for c in row):
            continue
        values = []
        for key in ("modulus", "relaxation_time"):
            i, factor = columns[key]
            cell = row[i].strip() if i < len(row) else ""
            try:
                values.append(float(cell) * factor)
            except ValueError:
                raise fail(f"line {number}, column {key!r}: cannot read {cell!r} as a "
                           "number") from None
        terms.append((values[0], values[1]))
    return tuple(terms)


#: Example lists of the ``quantity_list`` parameters in error messages, by dimension.
_LIST_EXAMPLES = {"time": "[\"71.2 s\"]", "potential": "[\"-50 mV\", \"-30 mV\"]"}


def _coating_fill(converted: dict[str, Any]) -> None:
    model = converted.get("model", "layered")
    if model == "rigid":
        for key in ("thickness", "youngs_modulus", "poisson_ratio"):
            converted.setdefault(key, None)
    elif model == "half_space":
        converted.setdefault("thickness", None)


#: Top-level keys of a sweep file (:mod:`drainage_model.science.sweep`), not of a scenario.
SWEEP_FILE_KEYS = ("base", "fixed", "grid", "cases")


def scenario_from_dict(data: Mapping[str, Any], *, source: str | None = None,
                       default_name: str | None = None, warn: bool = False,
                       base_dir: PathLike | None = None) -> Scenario:
    """Build a :class:`Scenario` from nested tables (the TOML layout, see module docstring).

    Unknown tables or keys raise :class:`ScenarioFileError` naming the key (a sweep file says
    so); invalid values raise :class:`ParameterError` naming the dotted parameter (and saying
    when the value is a default, not in ``data``). ``source`` (a file name) is prefixed to
    messages. ``default_name`` is used when ``data`` has no ``name``. With ``warn`` (what
    :func:`load_scenario` does for a user's file; off for tables a program made, such as
    :func:`scenario_to_dict` output), legal but implausible values give
    :class:`PlausibilityWarning` (:func:`warn_implausible`). A relative
    ``protocol.trajectory`` is resolved against ``base_dir`` (:func:`load_scenario`: the
    file's folder; default: the working directory).
    """
    try:
        scenario, given = _scenario_from_dict(data, default_name, base_dir)
    except ParameterError as exc:
        if source:
            raise exc.with_source(source) from None
        raise
    if warn:
        warn_implausible(scenario, given, source=source)
    return scenario


def _defaulted(exc: ParameterError, given: Mapping[str, Any]) -> ParameterError:
    """``exc`` with a note if the parameter it names was not given (its default is invalid in
    this combination, e.g. the default h0 = 1974 nm under a 0.1 mm sphere): the user must see
    that the fix is to set the key, not to change one they wrote."""
    dotted = exc.name.split("[", 1)[0]
    if dotted not in _SPECS or dotted in given or exc.source or any(
            dotted.startswith(key + ".") for key in given):  # a member of a table given
        return exc
    note = (f" ({dotted} is not set in the file: this is its default value; set it for this "
            "scenario)")
    return type(exc)._rebuild({**exc._state(), "message": exc.message + note}, None)


def _resolve_trajectory(converted: dict[str, Any], base_dir: PathLike | None) -> None:
    """A relative ``trajectory`` path made relative to ``base_dir`` (the scenario file's
    folder); the protocol stores it absolute."""
    path = converted.get("trajectory")
    if base_dir is not None and isinstance(path, str) and path.strip() and not \
            os.path.isabs(os.path.expanduser(path)):
        converted["trajectory"] = os.path.join(os.fspath(base_dir), path)


def _scenario_from_dict(data: Mapping[str, Any], default_name: str | None,
                        base_dir: PathLike | None = None) -> tuple[Scenario, dict[str, Any]]:
    """The scenario and the dotted keys given in ``data`` with their raw values."""
    if not isinstance(data, Mapping):
        raise ScenarioFileError("scenario", "a scenario must be a table of tables",
                                value=data, valid="a mapping")
    top_level = ["name", *SECTIONS]
    sweep_keys = [str(k) for k in data if k in SWEEP_FILE_KEYS]
    if sweep_keys and any(k not in top_level for k in data):
        found = ", ".join(repr(k) for k in sweep_keys)
        raise ScenarioFileError(
            sweep_keys[0],
            f"this is a sweep file (top-level {found}), not a scenario: use "
            "'drainage sweep SWEEP.toml --output DIR'",
            value=sweep_keys[0], valid=", ".join(top_level),
        )
    for key in data:
        if key not in top_level:
            raise _unknown(str(key), str(key), top_level, "table or key")
    kwargs: dict[str, Any] = {}
    given: dict[str, Any] = {}
    if "name" in data:
        kwargs["name"] = _convert(_SPECS["name"], data["name"])
    elif default_name:
        kwargs["name"] = default_name
    for section, cls in SECTIONS.items():
        table = data.get(section, {})
        if not isinstance(table, Mapping):
            raise ScenarioFileError(
                section, f"{section!r} must be a table ([{section}]), got {table!r}",
                value=table, valid="a table",
            )
        keys = [f.name for f in dataclasses.fields(cls)]
        converted: dict[str, Any] = {}
        for key, value in table.items():
            dotted = f"{section}.{key}"
            if key not in keys:
                raise _unknown(dotted, str(key), keys, "key")
            if dotted == "coating.prony_terms" and isinstance(value, str) and \
                    base_dir is not None and not os.path.isabs(os.path.expanduser(value)):
                value = os.path.join(os.fspath(base_dir), value)  # relative to the file
            converted[key] = _convert(_SPECS[dotted], value)
            given[dotted] = value
        if section == "coating":
            _coating_fill(converted)
        if section == "protocol":
            _resolve_trajectory(converted, base_dir)
            program = next((k for k in _PROGRAM_KEYS if converted.get(k)), None)
            if program is not None and "drive_velocity" in table:
                raise drive_velocity_beside_program(table["drive_velocity"],
                                                    f"protocol.{program}")
        if section == "protocol" and kwargs["apparatus"].spring_constant is None and not any(
                converted.get(k) for k in _PROGRAM_KEYS):
            # a sphere on no spring has no motor: an omitted drive velocity is 0 (the default
            # 62 nm/s would make the file invalid); a motor key given is checked by Scenario
            # (a motor program too: no 0 here, which would hide it behind drive_velocity)
            converted.setdefault("drive_velocity", 0.0)
        try:
            kwargs[section] = cls(**converted)
        except ParameterError as exc:
            raise _defaulted(exc, given) from None
    try:
        return Scenario(**kwargs), given
    except ParameterError as exc:
        raise _defaulted(exc, given) from None


def load_scenario(path: PathLike) -> Scenario:
    """Read a scenario TOML file (see module docstring for the format).

    Raises :class:`ScenarioFileError` for malformed TOML (message names the file and the line),
    unknown keys or wrong types, :class:`ParameterError` for invalid values (prefixed with the
    file name) and :class:`OSError` if the file cannot be read. Legal but implausible values
    give :class:`PlausibilityWarning` (:func:`plausibility_messages`).
    """
    path = Path(path)
    with open(path, "rb") as fh:
        raw = fh.read()
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ScenarioFileError(str(path), f"{path}: not UTF-8 text ({exc.reason})",
                                value=str(path), valid="a UTF-8 TOML file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioFileError(str(path), f"{path}: malformed TOML: {exc}",
                                value=str(path), valid="a TOML document") from None
    return scenario_from_dict(data, source=str(path), default_name=path.stem, warn=True,
                              base_dir=path.parent)


# ------------------------------------------------------------------------------ serialisation
def scenario_to_dict(scenario: Scenario) -> dict[str, Any]:
    """Nested tables of SI numbers and strings, suitable for ``tomli_w`` and accepted back by
    :func:`scenario_from_dict`. ``None`` is omitted where it is the default (e.g.
    ``motor_stop_time``) and written as ``"none"`` where the default is a value (e.g.
    ``apparatus.spring_constant = "none"``, no spring), so that the file loads back to the same
    scenario."""
    out: dict[str, Any] = {"name": scenario.name}
    for section in SECTIONS:
        obj = getattr(scenario, section)
        table: dict[str, Any] = {}
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            if value is None:
                if f.default is not None:
                    table[f.name] = "none"
                continue
            if f.name == "drive_velocity" and section == "protocol" and \
                    obj.program_kind != "constant":
                continue  # not used by a motor program (its default loads back)
            if f.metadata.get("kind") == "segments":  # the TOML form: inline tables
                table[f.name] = [_segment_table(seg) for seg in value]
                continue
            if dataclasses.is_dataclass(value):  # protocol.oscillation
                table[f.name] = dataclasses.asdict(value)
                continue
            if f.metadata.get("kind") == "prony_terms":
                if value:
                    table[f.name] = [{"modulus": e, "relaxation_time": tau}
                                     for e, tau in value]
                continue
            if section == "coating" and f.name in _RHEOLOGY_SCALARS and value == 0.0:
                continue  # not given (the default)
            table[f.name] = list(value) if isinstance(value, tuple) else value
        out[section] = table
    return out


#: The viscoelastic coating keys whose 0 means "not given" (left out of a written file).
_RHEOLOGY_SCALARS = ("retardation_time", "solid_viscosity", "instantaneous_modulus",
                     "relaxation_time")


def _segment_table(segment: tuple) -> dict[str, Any]:
    """A stored segment (``("velocity", V, duration)``, ...) in its TOML form."""
    kind = segment[0]
    if kind == "velocity":
        return {"velocity": segment[1], "duration": segment[2]}
    if kind == "hold":
        return {"hold": segment[1]}
    return {"to_position": segment[1], "velocity": segment[2]}


def scenario_to_toml(scenario: Scenario) -> str:
    """The scenario as a TOML document in SI units (loads back to an equal scenario)."""
    import tomli_w

    header = (
        "# drainage-model scenario, SI units (m, Pa, Pa*s, N/m, s, kg, J, V, mol/m^3, K); "
        "strings such as \"54 um\" are accepted too\n"
    )
    return header + tomli_w.dumps(scenario_to_dict(scenario))


def save_scenario(scenario: Scenario, path: PathLike) -> None:
    """Write :func:`scenario_to_toml` to ``path``."""
    Path(path).write_text(scenario_to_toml(scenario), encoding="utf-8")


def flatten_scenario(scenario: Scenario) -> dict[str, Any]:
    """``{"name": ..., "geometry.sphere_radius": 0.0191, "coating.model": "layered", ...}``:
    every parameter under its dotted name, SI values, ``None`` kept, ``profile_times`` a
    tuple, ``protocol.segments`` a tuple of stored segments (``("hold", 10.0)``, ...), and
    ``protocol.oscillation`` by its members ``protocol.oscillation.amplitude``,
    ``.frequency``, ``.phase`` (all ``None``: no oscillation)."""
    flat: dict[str, Any] = {"name": scenario.name}
    for section in SECTIONS:
        obj = getattr(scenario, section)
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            if f.metadata.get("kind") == "prony_terms":
                for k in range(1, PRONY_MAX_TERMS + 1):
                    # a term not in the series: none (0 in the FMU), not written to headers
                    term = value[k - 1] if k <= len(value) else (None, None)
                    for j, (_member, _dim, key, _doc) in enumerate(_PRONY_MEMBERS):
                        flat[f"{section}.{key.format(k=k)}"] = term[j]
                continue
            if f.metadata.get("kind") in _TABLE_KINDS:
                for member in dataclasses.fields(Oscillation):
                    flat[f"{section}.{f.name}.{member.name}"] = (
                        None if value is None else getattr(value, member.name))
                continue
            flat[f"{section}.{f.name}"] = value
    return flat


def scenario_from_flat(values: Mapping[str, Any], base: Scenario | None = None) -> Scenario:
    """Apply dotted-name values to ``base`` (default :meth:`Scenario.default`).

    Values are SI numbers or unit strings (``"54 um"``); ``None`` is allowed for optional
    parameters. ``scenario_from_flat(flatten_scenario(s)) == s``. Unknown names raise
    :class:`ScenarioFileError`; the result is validated as a whole.

    The oscillation is given whole (``"protocol.oscillation"``: a table, an
    :class:`~drainage_model.scenario.parameters.Oscillation` or ``None``) or by members
    (``"protocol.oscillation.frequency"``, ...: these replace the base's values, or make a new
    oscillation with amplitude and frequency given; members that are all ``None``, with no
    whole table given, mean no oscillation). A relative ``protocol.trajectory`` is resolved
    against the working directory.
    """
    base = Scenario.default() if base is None else base
    updates: dict[str, dict[str, Any]] = {section: {} for section in SECTIONS}
    name = base.name
    options = list(_SPECS)
    members: dict[str, Any] = {}
    prony: dict[str, Any] = {}
    for dotted, value in values.items():
        spec = _SPECS.get(dotted)
        if spec is None:
            raise _unknown(str(dotted), str(dotted), options, "parameter")
        if dotted == "name":
            name = _convert(spec, value)
        elif "." in spec.key:  # a member of protocol.oscillation
            members[spec.key.split(".", 1)[1]] = _convert(spec, value)
        elif spec.section == "coating" and _is_prony_member(spec.key):
            prony[spec.key] = _convert(spec, value)
        else:
            updates[spec.section][spec.key] = _convert(spec, value)
    if members:
        _apply_oscillation_members(updates["protocol"], members, base.protocol.oscillation)
    if prony:
        _apply_prony_members(updates["coating"], prony, base.coating.prony_terms)
    if updates["apparatus"].get("spring_constant", base.apparatus.spring_constant) is None:
        # a sphere on no spring has no motor: the motor keys not given here are off (the
        # base's motor program does not apply); a motor key given is checked by Scenario
        program = updates["protocol"]
        for key, off in (("segments", ()), ("trajectory", None), ("oscillation", None)):
            program.setdefault(key, off)
        if not any(program.get(k) for k in _PROGRAM_KEYS):
            program.setdefault("drive_velocity", 0.0)
        program.setdefault("motor_stop_time", None)
    sections = {
        section: dataclasses.replace(getattr(base, section), **changes) if changes
        else getattr(base, section)
        for section, changes in updates.items()
    }
    return Scenario(name=name, **sections)


def _apply_prony_members(coating: dict[str, Any], members: dict[str, Any],
                         base: tuple[tuple[float, float], ...]) -> None:
    """Merge flat ``coating.prony_modulus_k`` / ``prony_relaxation_time_k`` values into the
    coating updates: they replace term k of the base's series (a whole ``coating.prony_terms``
    given too wins, and its members must then be unset); a term with both members 0 (or none)
    is no term, one with a single member set is an error naming the other."""
    given = {k: v for k, v in members.items() if v not in (None, 0.0)}
    if "prony_terms" in coating:
        if given:
            key = sorted(given)[0]
            raise ParameterError(f"coating.{key}", given[key], "0 when coating.prony_terms "
                                 "is given", requirement="cannot be combined with "
                                 "coating.prony_terms (give the series one way)")
        return
    pairs = [list(base[k]) if k < len(base) else [0.0, 0.0] for k in range(PRONY_MAX_TERMS)]
    for key, value in members.items():
        member, k = key.rsplit("_", 1)
        pairs[int(k) - 1][0 if member == "prony_modulus" else 1] = (
            0.0 if value is None else value)
    terms = []
    for k, (e, tau) in enumerate(pairs, 1):
        if e == 0.0 and tau == 0.0:
            continue
        if e == 0.0 or tau == 0.0:
            missing, other = (("prony_modulus", tau) if e == 0.0
                              else ("prony_relaxation_time", e))
            raise ParameterError(f"coating.{missing}_{k}", 0.0, "> 0 (term given)",
                                 requirement=f"must be > 0: term {k} of the Prony series has "
                                             f"only its other member set ({other!r} SI; both "
                                             "0: no term)")
        terms.append((e, tau))
    coating["prony_terms"] = tuple(terms)


def _apply_oscillation_members(protocol: dict[str, Any], members: dict[str, Any],
                               base: Oscillation | None) -> None:
    """Merge flat ``protocol.oscillation.<member>`` values into the protocol updates (see
    :func:`scenario_from_flat`)."""
    given = {k: v for k, v in members.items() if v is not None}
    if "oscillation" in protocol:  # the whole table wins over members set to none
        whole = Oscillation.from_value(protocol["oscillation"])
        if not given:
            return
        base = whole
    if not given:
        protocol["oscillation"] = None
        return
    start = dataclasses.asdict(base) if base is not None else {}
    protocol["oscillation"] = Oscillation.from_value({**start, **given})



# ------------------------------------------------------------------------------- plausibility
def _is_bare_number(value: Any) -> bool:
    """A number, or a string that is a plain number ("54"): no unit, so SI is assumed."""
    if isinstance(value, bool):
        return False
    if isinstance(value, numbers.Real):
        return True
    if isinstance(value, str):
        try:
            float(value.strip())
        except ValueError:
            return False
        return True
    if isinstance(value, (list, tuple)):
        return any(_is_bare_number(v) for v in value)
    return False


def _given(value: Any) -> bool:
    """A key written with a value (not ``None`` / ``"none"``)."""
    return value is not None and not (isinstance(value, str) and value.strip().lower() == "none")


def _band_message(spec: ParameterSpec, raw: Any, value: float) -> str | None:
    if spec.plausible is None:
        return None
    lo, hi, text = spec.plausible
    size = abs(value)
    if size == 0.0 or not math.isfinite(size) or lo <= size <= hi:
        return None
    what = spec.description.split(" (")[0]
    message = (f"{spec.name} = {format_value(raw)} is a bare number, read in SI as "
               f"{format_value(value, spec.unit)}: implausible for the {what} (plausible: "
               f"{text})")
    if spec.unit_hint and isinstance(raw, (int, float, str)):
        try:
            meant = value * unit_factor(spec.unit_hint)
        except Exception:  # an unknown hint unit must not hide the warning
            meant = math.nan
        if lo <= abs(meant) <= hi:
            number = raw.strip() if isinstance(raw, str) else format_value(raw)
            return (f"{message}; did you mean \"{number} {spec.unit_hint}\"? Write the unit "
                    "to silence this warning")
    return message + "; write the unit to silence this warning"


#: A value written with its unit is warned about only this far outside its plausible band:
#: a unit makes a slip unlikely, but "4e10 J" for a Hamaker constant (1e27 times the band) is
#: no physical value, and the solver's failure on it would not name the parameter.
FAR_OUTSIDE_BAND = 1e3


def _far_band_message(spec: ParameterSpec, raw: Any, value: Any) -> str | None:
    """The warning for a value with a unit more than :data:`FAR_OUTSIDE_BAND` times outside
    its parameter's plausible band (``None`` within, for 0, or without a band)."""
    if spec.plausible is None or not isinstance(raw, str) or isinstance(value, bool) or \
            not isinstance(value, numbers.Real):
        return None
    lo, hi, text = spec.plausible
    size = abs(float(value))
    if size == 0.0 or not math.isfinite(size) or \
            lo / FAR_OUTSIDE_BAND <= size <= hi * FAR_OUTSIDE_BAND:
        return None
    what = spec.description.split(" (")[0]
    return (f"{spec.name} = {format_value(raw)} ({format_value(float(value), spec.unit)}) is "
            f"more than {FAR_OUTSIDE_BAND:g} times outside the plausible range for the {what} "
            f"(plausible: {text}): check the value and its unit")


def bare_number_message(dotted: str, raw: Any, value: float, label: str | None = None
                        ) -> str | None:
    """The plausibility warning of a scenario file for ``raw`` given as the parameter
    ``dotted`` (e.g. a command-line option, named ``label``): a bare number outside the
    parameter's plausible band; ``None`` otherwise."""
    spec = _SPECS[dotted]
    if not _is_bare_number(raw):
        return None
    if label is not None:
        spec = dataclasses.replace(spec, name=label)
    return _band_message(spec, raw, float(value))


def _ignored_force_keys(scenario: Scenario, given: Mapping[str, Any]) -> list[str]:
    """Force keys given that have no effect: an applied force under prescribed motion, the
    van der Waals modifiers without a Hamaker constant."""
    messages = []
    raw = given.get("apparatus.applied_force")
    if scenario.apparatus.prescribed_motion and scenario.apparatus.applied_force != 0.0 \
            and _given(raw):
        messages.append(
            f"apparatus.applied_force = {format_value(raw)} is ignored with "
            "apparatus.spring_constant = inf (prescribed motion: the motor carries the "
            "sphere whatever the force): remove it or give a finite spring constant")
    if scenario.surface_forces.hamaker_constant == 0.0:
        for key in ("retardation_length", "equilibrium_gap"):
            raw = given.get(f"surface_forces.{key}")
            if _given(raw):
                messages.append(
                    f"surface_forces.{key} = {format_value(raw)} is ignored with "
                    "surface_forces.hamaker_constant = 0 (no van der Waals force): remove it "
                    "or give the Hamaker constant")
    return messages


#: The viscoelastic keys each rheology uses.
_RHEOLOGY_KEYS = {"elastic": (), "kelvin_voigt": ("retardation_time", "solid_viscosity"),
                  "standard_linear_solid": ("instantaneous_modulus", "relaxation_time"),
                  "prony": ("prony_terms",)}


def _ignored_rheology_keys(scenario: Scenario, given: Mapping[str, Any]) -> list[str]:
    """Viscoelastic keys given that the coating's rheology does not use (e.g. a
    ``retardation_time`` with the standard linear solid, whose input is the relaxation time:
    the most common mix-up)."""
    rheology = scenario.coating.rheology
    used = _RHEOLOGY_KEYS.get(rheology, ())
    messages = []
    for key in ("retardation_time", "solid_viscosity", "instantaneous_modulus",
                "relaxation_time", "prony_terms"):
        raw = given.get(f"coating.{key}")
        if key in used or not _given(raw) or (key != "prony_terms" and
                                              getattr(scenario.coating, key) == 0.0) or (
                key == "prony_terms" and not scenario.coating.prony_terms):
            continue
        users = [r for r, keys in _RHEOLOGY_KEYS.items() if key in keys]
        note = ""
        if key == "retardation_time" and rheology in ("standard_linear_solid", "prony"):
            note = ("; relaxation and retardation times differ: this rheology takes "
                    "relaxation times (of E(t)) and derives its retardation times")
        if key == "relaxation_time" and rheology == "kelvin_voigt":
            note = ("; a Kelvin-Voigt solid is given by its retardation time tau = eta_s/E")
        messages.append(
            f"coating.{key} = {format_value(raw)} is ignored by coating.rheology = "
            f"{rheology!r} (the key is used only by {', '.join(repr(u) for u in users)})"
            f"{note}: remove it or change the rheology")
    return messages


PLAUSIBILITY_CHECKS = ("bands", "ignored", "times", "lubrication")


def plausibility_messages(scenario: Scenario, given: Mapping[str, Any], *,
                          checks: tuple[str, ...] = PLAUSIBILITY_CHECKS) -> list[str]:
    """Why the keys ``given`` (dotted name -> value as written) look like slips in the valid
    ``scenario``; empty if none. Legal input, so these are warnings, never errors:

    * ``"bands"``: a bare number (no unit: SI is assumed) outside its parameter's plausible
      band (:class:`ParameterSpec` ``plausible``; documented in the README), e.g.
      ``thickness = 54`` (54 m), and a coating thicker than the sphere radius when either is a
      bare number;
    * ``"ignored"``: a key that the coating model ignores (``thickness`` with
      ``"half_space"``, the elastic keys with ``"rigid"``), an ``apparatus.applied_force``
      under prescribed motion, ``surface_forces.retardation_length`` or ``equilibrium_gap``
      without a Hamaker constant;
    * ``"times"``: ``protocol.motor_stop_time`` at or after ``protocol.end_time`` (the motor
      never stops within the run), when either key is given;
    * ``"lubrication"``: a start gap above 0.01 R, with the estimated error of the
      lubrication approximation there (:func:`~drainage_model.scenario.lubrication_range.
      initial_gap_message`), whether given or not.

    ``checks`` selects which of these run (default: all).
    """
    messages: list[str] = []
    flat = flatten_scenario(scenario)
    out_of_band: set[str] = set()
    for dotted, raw in _with_table_members(given).items() if "bands" in checks else ():
        spec = _SPECS.get(dotted)
        if spec is None or flat.get(dotted) is None:
            continue
        if not _is_bare_number(raw):
            text = _far_band_message(spec, raw, flat[dotted])
            if text:
                messages.append(text)
                out_of_band.add(dotted)
            continue
        values = flat[dotted] if isinstance(flat[dotted], tuple) else (flat[dotted],)
        raws = raw if isinstance(raw, (list, tuple)) else [raw] * len(values)
        for raw_i, value in zip(raws, values, strict=False):
            if isinstance(value, numbers.Real) and _is_bare_number(raw_i):
                text = _band_message(spec, raw_i, float(value))
                if text:
                    messages.append(text)
                    out_of_band.add(dotted)
    c, g = scenario.coating, scenario.geometry
    bare_size = any(_is_bare_number(given.get(k)) for k in
                    ("coating.thickness", "geometry.sphere_radius"))
    if "bands" in checks and c.model == "layered" and c.thickness is not None and bare_size \
            and c.thickness > g.sphere_radius and not out_of_band & {
                "coating.thickness", "geometry.sphere_radius"}:
        messages.append(
            f"coating.thickness = {_length_text(c.thickness)} is larger than "
            f"geometry.sphere_radius = {_length_text(g.sphere_radius)}: implausible "
            "for a coating (plausible: at most the sphere radius; a bare number is read in "
            "SI); for a very thick layer use coating.model = \"half_space\"")
    if "ignored" in checks and c.model != "layered":
        keys = ("thickness",) if c.model == "half_space" else (
            "thickness", "youngs_modulus", "poisson_ratio")
        reason = ("an elastic half-space has no thickness" if c.model == "half_space"
                  else "a rigid wall has no elastic constants")
        for key in keys:
            raw = given.get(f"coating.{key}")
            users = "'layered'" if key == "thickness" else "'layered' and 'half_space'"
            if _given(raw):
                messages.append(
                    f"coating.{key} = {format_value(raw)} is ignored by coating.model = "
                    f"{c.model!r} ({reason}; the key is used only by {users}): remove it "
                    "or change the model")
    if "ignored" in checks:
        messages += _ignored_rheology_keys(scenario, given)
        messages += _ignored_force_keys(scenario, given)
        raw = given.get("protocol.trajectory_interpolation")
        if scenario.protocol.trajectory is None and _given(raw) and \
                scenario.protocol.trajectory_interpolation != "linear":  # not the default
            messages.append(
                f"protocol.trajectory_interpolation = {format_value(raw)} is ignored without "
                "protocol.trajectory: remove it or give the trajectory file")
    pr = scenario.protocol
    if ("times" in checks and pr.motor_stop_time is not None
            and pr.motor_stop_time >= pr.end_time
            and ("protocol.motor_stop_time" in given or "protocol.end_time" in given)):
        end = format_value(pr.end_time, "s")
        messages.append(
            f"protocol.motor_stop_time = {format_value(pr.motor_stop_time, 's')} is not "
            f"before protocol.end_time = {end}: the motor never stops within the run (a stop "
            f"takes effect in [0, {end}))")
    if "lubrication" in checks:
        text = initial_gap_message(scenario)
        if text:
            messages.append(text)
    return messages


def _with_table_members(given: Mapping[str, Any]) -> dict[str, Any]:
    """``given`` plus the members of a table given whole (``protocol.oscillation = {phase =
    90}`` also as ``protocol.oscillation.phase``), so that the bands check reaches them."""
    out = dict(given)
    for dotted, raw in given.items():
        if isinstance(raw, Mapping) and _SPECS.get(dotted) is not None and \
                _SPECS[dotted].kind in _TABLE_KINDS:
            for key, value in raw.items():
                out.setdefault(f"{dotted}.{key}", value)
    return out


def warn_implausible(scenario: Scenario, given: Mapping[str, Any], *,
                     source: str | None = None) -> list[str]:
    """Issue one :class:`PlausibilityWarning` per :func:`plausibility_messages` entry (prefixed
    with ``source``, a file name); returns the messages."""
    messages = plausibility_messages(scenario, given)
    prefix = f"{source}: " if source else ""
    for text in messages:
        warnings.warn(PlausibilityWarning(prefix + text), stacklevel=3)
    return messages
