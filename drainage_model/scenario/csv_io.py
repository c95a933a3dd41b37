"""CSV output of a simulation result (SI units, full ``repr`` precision).

``timeseries.csv`` columns (one row per output time)::

    time,central_gap,hydrodynamic_force,separation,spring_deflection,motor_position,minimum_gap,minimum_gap_radius

``profiles.csv`` columns (one row per radial node and profile time)::

    time,r,gap,pressure,deformation

Both files start with ``#`` comment lines: a title, the column units, then the scenario as
``# key = value`` lines with dotted names and SI values (``# coating.thickness = 5.4e-05``) and
a few result facts (``# result.shape_class = "wimple"``). Stripped of ``"# "``, the
``key = value`` lines form a TOML document; :func:`read_scenario_header` uses that to recover
the scenario. Numbers are written with ``%.17g`` (round-trip exact).
"""

from __future__ import annotations

import io
import json
import math
import os
import re
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

__all__ = [
    "TIMESERIES_COLUMNS",
    "PROFILE_COLUMNS",
    "TIMESERIES_UNITS",
    "PROFILE_UNITS",
    "write_timeseries",
    "write_profiles",
    "read_timeseries",
    "read_profiles",
    "read_scenario_header",
]

PathLike = str | os.PathLike[str]

TIMESERIES_COLUMNS: tuple[str, ...] = (
    "time",
    "central_gap",
    "hydrodynamic_force",
    "separation",
    "spring_deflection",
    "motor_position",
    "minimum_gap",
    "minimum_gap_radius",
)
TIMESERIES_UNITS: dict[str, str] = {
    "time": "s",
    "central_gap": "m",
    "hydrodynamic_force": "N",
    "separation": "m",
    "spring_deflection": "m",
    "motor_position": "m",
    "minimum_gap": "m",
    "minimum_gap_radius": "m",
}
PROFILE_COLUMNS: tuple[str, ...] = ("time", "r", "gap", "pressure", "deformation")
PROFILE_UNITS: dict[str, str] = {
    "time": "s", "r": "m", "gap": "m", "pressure": "Pa", "deformation": "m",
}

_FMT = "%.17g"
_KEY_LINE = re.compile(r"^[A-Za-z_][A-Za-z0-9_.\-]* = ")


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("drainage-model")
    except Exception:  # not installed (running from a source tree)
        return "unknown"


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)  # a valid TOML basic string
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        x = float(value)
        if math.isnan(x):
            return "nan"
        return repr(x)  # 'inf' / '-inf' are TOML floats too
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return json.dumps(str(value))


def _scenario_lines(scenario: Any) -> list[str]:
    if scenario is None:
        return []
    from .toml_io import flatten_scenario

    return [f"{key} = {_toml_value(value)}"
            for key, value in flatten_scenario(scenario).items() if value is not None]


def _result_lines(result: Any) -> list[str]:
    lines = []
    shape = getattr(result, "shape_class", None)
    if shape is not None:
        lines.append(f"result.shape_class = {_toml_value(str(shape))}")
    radii = getattr(result, "dimple_radii", None)
    if radii is not None:
        lines.append(f"result.dimple_radii = {_toml_value([float(r) for r in radii])}")
    contact = getattr(result, "contact", None)
    if contact is not None:
        lines.append(f"result.contact_time = {_toml_value(float(contact.time))}")
        lines.append(f"result.contact_radius = {_toml_value(float(contact.radius))}")
    stats = getattr(result, "stats", None) or {}
    for key, value in stats.items():
        if isinstance(value, (bool, str, int, float, np.integer, np.floating)):
            lines.append(f"result.stats.{key} = {_toml_value(value)}")
    return lines


def _write(path: PathLike, title: str, units: dict[str, str], columns: Sequence[str],
           result: Any, data: np.ndarray) -> None:
    header = [f"drainage-model {_version()} {title}",
              "units: " + ", ".join(f"{c} [{units[c]}]" for c in columns)]
    header += _scenario_lines(getattr(result, "scenario", None))
    header += _result_lines(result)
    with open(path, "w", encoding="utf-8", newline="\n") as fh:
        for line in header:
            fh.write(f"# {line}\n")
        fh.write(",".join(columns) + "\n")
        if data.size:
            np.savetxt(fh, data, fmt=_FMT, delimiter=",")


def _column(obj: Any, name: str) -> np.ndarray:
    return np.asarray(getattr(obj, name), dtype=float).reshape(-1)


def write_timeseries(result: Any, path: PathLike) -> None:
    """Write ``result``'s time series to ``path`` (columns :data:`TIMESERIES_COLUMNS`, SI)."""
    cols = [_column(result, c) for c in TIMESERIES_COLUMNS]
    lengths = {c.size for c in cols}
    if len(lengths) != 1:
        sizes = ", ".join(f"{n}={c.size}" for n, c in zip(TIMESERIES_COLUMNS, cols, strict=True))
        raise ValueError(f"result arrays have different lengths ({sizes})")
    table = np.column_stack(cols) if cols[0].size else np.empty((0, len(cols)))
    _write(path, "time series", TIMESERIES_UNITS, TIMESERIES_COLUMNS, result, table)


def write_profiles(result: Any, path: PathLike) -> None:
    """Write ``result.profiles`` to ``path``: one row per radial node and profile time
    (columns :data:`PROFILE_COLUMNS`, SI). No profiles gives the header only."""
    blocks = []
    for profile in getattr(result, "profiles", None) or []:
        r = _column(profile, "r")
        fields = [_column(profile, c) for c in ("gap", "pressure", "deformation")]
        if any(f.size != r.size for f in fields):
            raise ValueError(f"profile at t = {profile.time!r} s has arrays of unequal length")
        blocks.append(np.column_stack([np.full(r.size, float(profile.time)), r, *fields]))
    data = np.vstack(blocks) if blocks else np.empty((0, len(PROFILE_COLUMNS)))
    _write(path, "radial profiles", PROFILE_UNITS, PROFILE_COLUMNS, result, data)


def _read_columns(path: PathLike, required: Iterable[str]) -> dict[str, np.ndarray]:
    with open(path, encoding="utf-8") as fh:
        lines = [line for line in fh if line.strip() and not line.lstrip().startswith("#")]
    if not lines:
        raise ValueError(f"{path}: no header row")
    names = [n.strip() for n in lines[0].split(",")]
    missing = [c for c in required if c not in names]
    if missing:
        raise ValueError(f"{path}: missing columns {missing} (found {names})")
    if len(lines) > 1:
        data = np.loadtxt(io.StringIO("".join(lines[1:])), delimiter=",", ndmin=2, dtype=float)
    else:
        data = np.empty((0, len(names)))
    if data.shape[1] != len(names):
        raise ValueError(f"{path}: {data.shape[1]} values per row, {len(names)} column names")
    return {name: data[:, i].copy() for i, name in enumerate(names)}


def read_timeseries(path: PathLike) -> dict[str, np.ndarray]:
    """Columns of a ``timeseries.csv`` as float arrays keyed by column name."""
    return _read_columns(path, TIMESERIES_COLUMNS)


def read_profiles(path: PathLike) -> dict[str, np.ndarray]:
    """Columns of a ``profiles.csv`` as float arrays; select one profile with
    ``mask = cols["time"] == t``."""
    return _read_columns(path, PROFILE_COLUMNS)


def read_scenario_header(path: PathLike):
    """The :class:`~drainage_model.scenario.parameters.Scenario` stored in a CSV file's comment
    header,
    or ``None`` if the file has none."""
    from .toml_io import scenario_from_flat, tomllib

    lines = []
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            if not line.startswith("#"):
                break
            text = line[1:].strip()
            if _KEY_LINE.match(text):
                lines.append(text)
    data = tomllib.loads("\n".join(lines))
    data.pop("result", None)
    flat: dict[str, Any] = {}
    for key, value in data.items():
        if isinstance(value, dict):
            flat.update({f"{key}.{k}": v for k, v in value.items()})
        else:
            flat[key] = value
    if not flat:
        return None
    return scenario_from_flat(_defaults_for_missing(flat))


def _defaults_for_missing(flat: dict[str, Any]) -> dict[str, Any]:
    """Optional parameters omitted from the header were ``None``."""
    from .toml_io import parameter_specs

    out = dict(flat)
    for spec in parameter_specs():
        if spec.optional and spec.name not in out:
            out[spec.name] = None
    return out
