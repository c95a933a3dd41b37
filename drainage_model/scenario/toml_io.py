"""Scenario files (TOML) and flat dotted parameter maps.

File format (every key optional; omitted keys take the Fig. 4b defaults of
:class:`~drainage_model.scenario.parameters.Scenario`; quantities are numbers in SI or strings with
units)::

    name = "fig4b"                     # optional; default: the file name without .toml
    [geometry]
    sphere_radius = "19.1 mm"
    [coating]
    model = "layered"                  # "layered" | "half_space" | "rigid"
    thickness = "54 um"                # layered only
    youngs_modulus = "1.05 MPa"        # not for rigid
    poisson_ratio = 0.5                # not for rigid
    [fluid]
    viscosity = "0.2 Pa*s"
    shifted_plane = "35 nm"
    slip_length = "0 nm"               # Navier slip
    slip_walls = "both"                # "one" | "both"
    [apparatus]
    spring_constant = "165.3 N/m"      # "inf": prescribed motion
    initial_gap = "1974 nm"
    [protocol]
    drive_velocity = "62 nm/s"
    motor_stop_time = "50 s"           # optional: constant-force drainage afterwards
    end_time = "120 s"
    output_interval = "0.5 s"
    profile_times = ["71.2 s"]
    [numerics]
    rtol = 1e-6
    atol = "1e-12 m"
    radial_nodes = 200
    outer_radius = "1.91 mm"           # default 0.1 * sphere_radius
    on_contact = "stop"                # "stop" | "continue"
    max_steps = 200000

With ``coating.model = "rigid"`` omitted elastic keys become ``None`` (not used); with
``"half_space"`` an omitted thickness becomes ``None``. Optional quantities may also be given as
the string ``"none"``.

The flat form (:func:`flatten_scenario`, :func:`scenario_from_flat`) uses dotted names,
``"geometry.sphere_radius"``, ``"coating.model"``, ..., plus ``"name"``; the FMU adapter uses
them as its parameter names and :func:`parameter_specs` gives their units and descriptions.
"""

from __future__ import annotations

import dataclasses
import difflib
import os
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

from .errors import ParameterError, ScenarioFileError
from .parameters import SECTIONS, Scenario
from .units import DIMENSIONS, to_si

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
]

PathLike = str | os.PathLike[str]


@dataclass(frozen=True)
class ParameterSpec:
    """One scenario parameter: dotted ``name``, its ``section`` and ``key``, the ``kind``
    (``"quantity"``, ``"number"``, ``"quantity_list"``, ``"int"``, ``"choice"``, ``"str"``),
    physical ``dimension`` and SI ``unit`` (``""`` if none), whether ``None`` is allowed,
    the allowed ``choices``, a one-line ``description`` and the ``default`` (SI)."""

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
            )
    return specs


_SPECS = _build_specs()


def parameter_specs() -> list[ParameterSpec]:
    """All scenario parameters in file order (``"name"`` first)."""
    return list(_SPECS.values())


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
    if kind in ("quantity", "number"):
        if spec.optional and isinstance(value, str) and value.strip().lower() == "none":
            return None
        return to_si(value, spec.dimension or "dimensionless", spec.name)
    if kind == "quantity_list":
        if isinstance(value, (str, int, float)) and not isinstance(value, bool):
            value = [value]
        if not isinstance(value, (list, tuple)):
            raise ParameterError(spec.name, value, "a list of times such as [\"71.2 s\"]",
                                 valid_label="values", requirement="must be a list")
        return tuple(to_si(v, spec.dimension or "dimensionless", f"{spec.name}[{i}]")
                     for i, v in enumerate(value))
    if kind == "str" and not isinstance(value, str):
        raise ParameterError(spec.name, value, "a string", valid_label="values",
                             requirement="must be a string")
    return value  # int / choice: validated by the dataclass


def _coating_fill(converted: dict[str, Any]) -> None:
    model = converted.get("model", "layered")
    if model == "rigid":
        for key in ("thickness", "youngs_modulus", "poisson_ratio"):
            converted.setdefault(key, None)
    elif model == "half_space":
        converted.setdefault("thickness", None)


def scenario_from_dict(data: Mapping[str, Any], *, source: str | None = None,
                       default_name: str | None = None) -> Scenario:
    """Build a :class:`Scenario` from nested tables (the TOML layout, see module docstring).

    Unknown tables or keys raise :class:`ScenarioFileError` naming the key; invalid values raise
    :class:`ParameterError` naming the dotted parameter. ``source`` (a file name) is prefixed to
    error messages. ``default_name`` is used when ``data`` has no ``name``.
    """
    try:
        return _scenario_from_dict(data, default_name)
    except ParameterError as exc:
        if source:
            raise exc.with_source(source) from None
        raise


def _scenario_from_dict(data: Mapping[str, Any], default_name: str | None) -> Scenario:
    if not isinstance(data, Mapping):
        raise ScenarioFileError("scenario", "a scenario must be a table of tables",
                                value=data, valid="a mapping")
    top_level = ["name", *SECTIONS]
    for key in data:
        if key not in top_level:
            raise _unknown(str(key), str(key), top_level, "table or key")
    kwargs: dict[str, Any] = {}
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
            converted[key] = _convert(_SPECS[dotted], value)
        if section == "coating":
            _coating_fill(converted)
        kwargs[section] = cls(**converted)
    return Scenario(**kwargs)


def load_scenario(path: PathLike) -> Scenario:
    """Read a scenario TOML file (see module docstring for the format).

    Raises :class:`ScenarioFileError` for malformed TOML (message names the file and the line),
    unknown keys or wrong types, :class:`ParameterError` for invalid values (prefixed with the
    file name) and :class:`OSError` if the file cannot be read.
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
    return scenario_from_dict(data, source=str(path), default_name=path.stem)


# ------------------------------------------------------------------------------ serialisation
def scenario_to_dict(scenario: Scenario) -> dict[str, Any]:
    """Nested tables of SI numbers and strings (``None`` values omitted), suitable for
    ``tomli_w`` and accepted back by :func:`scenario_from_dict`."""
    out: dict[str, Any] = {"name": scenario.name}
    for section in SECTIONS:
        obj = getattr(scenario, section)
        table: dict[str, Any] = {}
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            if value is None:
                continue
            table[f.name] = list(value) if isinstance(value, tuple) else value
        out[section] = table
    return out


def scenario_to_toml(scenario: Scenario) -> str:
    """The scenario as a TOML document in SI units (loads back to an equal scenario)."""
    import tomli_w

    header = (
        "# drainage-model scenario, SI units (m, Pa, Pa*s, N/m, s); strings such as "
        "\"54 um\" are accepted too\n"
    )
    return header + tomli_w.dumps(scenario_to_dict(scenario))


def save_scenario(scenario: Scenario, path: PathLike) -> None:
    """Write :func:`scenario_to_toml` to ``path``."""
    Path(path).write_text(scenario_to_toml(scenario), encoding="utf-8")


def flatten_scenario(scenario: Scenario) -> dict[str, Any]:
    """``{"name": ..., "geometry.sphere_radius": 0.0191, "coating.model": "layered", ...}``:
    every parameter under its dotted name, SI values, ``None`` kept, ``profile_times`` a
    tuple."""
    flat: dict[str, Any] = {"name": scenario.name}
    for section in SECTIONS:
        obj = getattr(scenario, section)
        for f in dataclasses.fields(obj):
            flat[f"{section}.{f.name}"] = getattr(obj, f.name)
    return flat


def scenario_from_flat(values: Mapping[str, Any], base: Scenario | None = None) -> Scenario:
    """Apply dotted-name values to ``base`` (default :meth:`Scenario.default`).

    Values are SI numbers or unit strings (``"54 um"``); ``None`` is allowed for optional
    parameters. ``scenario_from_flat(flatten_scenario(s)) == s``. Unknown names raise
    :class:`ScenarioFileError`; the result is validated as a whole.
    """
    base = Scenario.default() if base is None else base
    updates: dict[str, dict[str, Any]] = {section: {} for section in SECTIONS}
    name = base.name
    options = list(_SPECS)
    for dotted, value in values.items():
        spec = _SPECS.get(dotted)
        if spec is None:
            raise _unknown(str(dotted), str(dotted), options, "parameter")
        if dotted == "name":
            name = _convert(spec, value)
        else:
            updates[spec.section][spec.key] = _convert(spec, value)
    sections = {
        section: dataclasses.replace(getattr(base, section), **changes) if changes
        else getattr(base, section)
        for section, changes in updates.items()
    }
    return Scenario(name=name, **sections)

