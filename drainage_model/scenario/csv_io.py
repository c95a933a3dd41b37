"""CSV output of a simulation result (SI units, full ``repr`` precision).

``timeseries.csv`` columns (one row per output time)::

    time,central_gap,hydrodynamic_force,separation,spring_deflection,motor_position,minimum_gap,minimum_gap_radius

``profiles.csv`` columns (one row per radial node and profile time)::

    time,r,gap,pressure,deformation

Both files start with ``#`` comment lines: a title, the column units, then the scenario as
``# key = value`` lines with dotted names and SI values (``# coating.thickness = 5.4e-05``) and
a few result facts (``# result.shape_class = "wimple"``). Stripped of ``"# "``, the
``key = value`` lines form a TOML document; :func:`read_scenario_header` uses that to recover
the scenario. Numbers are written with ``%.17g`` (round-trip exact). Each file is written
atomically (:func:`~drainage_model.scenario.atomic.atomic_open`): a run killed or a disk that
fills while it writes leaves no truncated file under the output's name.

Reading (:func:`read_csv_table`, under :func:`read_timeseries`, :func:`read_profiles` and the
fit's data files) goes through python's :mod:`csv` module and accepts what spreadsheet
exports contain: a UTF-8 byte-order mark, quoted header names, extra non-numeric columns,
comment and blank lines, and a ``;`` or tab delimiter found from the header line. Errors name
the file, the line and the column.
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .atomic import atomic_open

__all__ = [
    "TIMESERIES_COLUMNS",
    "OPTIONAL_TIMESERIES_UNITS",
    "PROFILE_COLUMNS",
    "TIMESERIES_UNITS",
    "PROFILE_UNITS",
    "write_timeseries",
    "write_profiles",
    "read_timeseries",
    "read_profiles",
    "read_scenario_header",
    "read_csv_table",
    "CsvTable",
    "CsvFormatError",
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
#: Columns written after :data:`TIMESERIES_COLUMNS` when the run has them: the surface-force
#: part of the force (scenarios with ``[surface_forces]``; the spring balances
#: ``hydrodynamic_force + surface_force``), and for a free sphere (``apparatus.mass > 0``)
#: its approach velocity and the energy budget (stored kinetic, elastic, spring and surface
#: energies, the viscous dissipation and the external work since t = 0).
OPTIONAL_TIMESERIES_UNITS: dict[str, str] = {
    "surface_force": "N",
    "sphere_velocity": "m/s",
    "kinetic_energy": "J",
    "elastic_energy": "J",
    "spring_energy": "J",
    "surface_energy": "J",
    "dissipated_energy": "J",
    "external_work": "J",
}
PROFILE_COLUMNS: tuple[str, ...] = ("time", "r", "gap", "pressure", "deformation")
PROFILE_UNITS: dict[str, str] = {
    "time": "s", "r": "m", "gap": "m", "pressure": "Pa", "deformation": "m",
}

_FMT = "%.17g"
_KEY_LINE = re.compile(r"^[A-Za-z_][A-Za-z0-9_.\-]* = ")


def _version() -> str:
    from .package_version import package_version

    return package_version()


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
        kind = str(getattr(contact, "kind", "closed"))
        lines.append(f"result.contact_kind = {_toml_value(kind)}")
    estimate = getattr(result, "error_estimate", None)
    if estimate is not None:  # the run's own error estimate (SI; force relative to max |F|)
        import dataclasses

        for f in dataclasses.fields(estimate):
            value = getattr(estimate, f.name)
            if value is not None:  # e.g. contact_time: only where both runs met a contact
                lines.append(f"result.error_estimate.{f.name} = {_toml_value(value)}")
    rebound = getattr(result, "rebound", None)
    if rebound is not None:  # a free sphere's impact (SI; NaN: not reached in the run)
        for name in ("turning_time", "least_separation", "minimum_gap", "contact_time",
                     "exit_velocity", "restitution"):
            lines.append(f"result.rebound.{name} = {_toml_value(float(getattr(rebound, name)))}")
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
    with atomic_open(path, "w", encoding="utf-8", newline="\n") as fh:  # never half a file
        for line in header:
            fh.write(f"# {line}\n")
        fh.write(",".join(columns) + "\n")
        if data.size:
            np.savetxt(fh, data, fmt=_FMT, delimiter=",")


def _column(obj: Any, name: str) -> np.ndarray:
    return np.asarray(getattr(obj, name), dtype=float).reshape(-1)


def write_timeseries(result: Any, path: PathLike) -> None:
    """Write ``result``'s time series to ``path`` (columns :data:`TIMESERIES_COLUMNS`, SI)."""
    series = getattr(result, "series", None) or {}
    names = TIMESERIES_COLUMNS + tuple(c for c in OPTIONAL_TIMESERIES_UNITS if c in series)
    cols = [np.asarray(series[c], dtype=float).reshape(-1) if c in series
            else _column(result, c) for c in names]
    lengths = {c.size for c in cols}
    if len(lengths) != 1:
        sizes = ", ".join(f"{n}={c.size}" for n, c in zip(names, cols, strict=True))
        raise ValueError(f"result arrays have different lengths ({sizes})")
    table = np.column_stack(cols) if cols[0].size else np.empty((0, len(cols)))
    _write(path, "time series", {**TIMESERIES_UNITS, **OPTIONAL_TIMESERIES_UNITS}, names,
           result, table)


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


#: Delimiters recognised in a header line (``csv.Sniffer``; ``,`` when the header has none).
CSV_DELIMITERS = ",;\t"
_DECIMAL_COMMA = re.compile(r"^\s*[+-]?\d*,\d+(?:[eE][+-]?\d+)?\s*$")


class CsvFormatError(ValueError):
    """A CSV file that cannot be read; the message names the file, line and column."""


#: a column header ``name [unit]`` (the unit optional)
HEADER_NAME = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(?:\[(.*)\])?\s*$")


def comment_units(comments: Sequence[str], header: re.Pattern = HEADER_NAME) -> dict[str, str]:
    """Column units from the first ``# units: name [unit], name [unit], ...`` comment line
    (the ``#`` optional): ``{name: unit}`` for each entry that ``header`` matches with a unit
    (its group 1 the name, the first other group that matched the unit); ``{}`` without such
    a line. The unit line this package writes (:func:`write_timeseries`) reads back."""
    for line in comments:
        text = line.lstrip("#").strip()
        if text.lower().startswith("units:"):
            units = {}
            for part in text[6:].split(","):
                m = header.match(part)
                if m:
                    unit = next((g for g in m.groups()[1:] if g is not None), None)
                    if unit is not None:
                        units[m.group(1)] = unit.strip()
            return units
    return {}


@dataclass(frozen=True)
class CsvTable:
    """The text of a CSV file as read by :func:`read_csv_table`: column ``names`` (a UTF-8
    byte-order mark, quotes and surrounding blanks removed), ``rows`` of text fields with the
    1-based ``lines`` they come from, the ``comments`` (``#`` lines, ``#`` removed) and the
    ``delimiter`` found in the header line."""

    path: str
    names: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    lines: tuple[int, ...]
    comments: tuple[str, ...]
    delimiter: str
    header_line: int

    def index(self, name: str) -> int:
        """Position of column ``name``; :class:`CsvFormatError` if absent or repeated."""
        found = [i for i, n in enumerate(self.names) if n == name]
        if not found:
            raise CsvFormatError(f"{self.path}: missing column {name!r} (found "
                                 f"{list(self.names)})")
        if len(found) > 1:
            raise CsvFormatError(f"{self.path}: column {name!r} appears {len(found)} times "
                                 f"(line {self.header_line})")
        return found[0]

    def numbers(self, column: int | str) -> np.ndarray:
        """Column ``column`` (position or name) as floats. An empty or non-numeric cell is a
        :class:`CsvFormatError` naming the file, line and column; a decimal comma
        (``1,5``) is reported as such rather than read as another number."""
        i = self.index(column) if isinstance(column, str) else int(column)
        name = self.names[i]
        cells = [row[i] for row in self.rows]
        if not cells:
            return np.empty(0)
        try:  # fast path; "1_000" is accepted by numpy and float() but is no CSV number
            if not any("_" in c for c in cells):
                return np.array(cells, dtype=str).astype(float)
        except ValueError:
            pass
        for text, line in zip(cells, self.lines, strict=True):  # find the bad cell
            try:
                if "_" in text:
                    raise ValueError
                float(text)
            except ValueError:
                where = f"{self.path}: line {line}, column {name!r}"
                if not text:
                    raise CsvFormatError(f"{where}: empty cell, expected a number") from None
                hint = (" (a decimal comma? write numbers with a decimal point, e.g. 1.5)"
                        if _DECIMAL_COMMA.match(text) else "")
                raise CsvFormatError(f"{where}: cannot read {text!r} as a number{hint}") \
                    from None
        raise AssertionError("unreachable: a cell failed the fast path only")  # pragma: no cover


def _sniff_delimiter(header: str) -> str:
    import csv

    try:
        return csv.Sniffer().sniff(header, delimiters=CSV_DELIMITERS).delimiter
    except csv.Error:  # one column, or no recognisable delimiter
        return ","


def read_csv_table(path: PathLike) -> CsvTable:
    """Read a CSV file with python's :mod:`csv` module, as spreadsheets export them: a UTF-8
    byte-order mark, quoted fields (``"time [s]"``), blank lines, ``#`` comment lines (kept in
    :attr:`CsvTable.comments`), rows of empty cells (``,,,``) and a ``,``, ``;`` or tab
    delimiter, found from the header line (the first line that is neither blank nor a
    comment) with :class:`csv.Sniffer`. Every row must have as many fields as the header; the
    :class:`CsvFormatError` names the file and line (and says when decimal commas in a
    comma-separated file are the likely cause). Fields spanning lines are not supported."""
    import csv

    try:
        with open(path, encoding="utf-8-sig") as fh:  # universal newlines
            text = fh.read()
    except UnicodeDecodeError as exc:
        line = exc.object[: exc.start].count(b"\n") + 1
        raise CsvFormatError(f"{path}: line {line}: not UTF-8 text (byte "
                             f"{exc.object[exc.start]:#04x}); save the file as UTF-8 CSV") \
            from None
    names: list[str] | None = None
    rows: list[tuple[str, ...]] = []
    lines: list[int] = []
    comments: list[str] = []
    delimiter = ","
    header_line = 0
    numbered = []
    for number, line in enumerate(text.split("\n"), start=1):
        stripped = line.strip()
        if not stripped:
            continue
        if stripped.startswith("#"):
            comments.append(stripped[1:].strip())
            continue
        numbered.append((number, line))
    if numbered:
        delimiter = _sniff_delimiter(numbered[0][1])
    reader = csv.reader((line for _, line in numbered), delimiter=delimiter,
                        skipinitialspace=True)
    for k, ((number, _), fields) in enumerate(zip(numbered, reader, strict=False)):
        if reader.line_num != k + 1:  # a quoted field ran on into the next line(s)
            raise CsvFormatError(f"{path}: line {number}: a quoted field is not closed on "
                                 "its line")
        fields = [f.strip() for f in fields]
        if names is None:
            names, header_line = fields, number
            continue
        if not any(fields):
            continue  # a spreadsheet's empty row
        if len(fields) != len(names):
            hint = ""
            if delimiter == "," and len(fields) > len(names):
                hint = " (decimal commas? write numbers with a decimal point, e.g. 1.5)"
            raise CsvFormatError(f"{path}: line {number} has {len(fields)} fields, the header "
                                 f"(line {header_line}) has {len(names)}{hint}")
        rows.append(tuple(fields))
        lines.append(number)
    if names is None:
        raise CsvFormatError(f"{path}: no header row")
    return CsvTable(str(path), tuple(names), tuple(rows), tuple(lines), tuple(comments),
                    delimiter, header_line)


def _read_columns(path: PathLike, required: Iterable[str]) -> dict[str, np.ndarray]:
    """The columns of one of our own CSV files (read with :func:`read_csv_table`): the
    ``required`` ones must be numeric; other columns are included when every cell is a
    number and left out otherwise (e.g. a note added in a spreadsheet)."""
    table = read_csv_table(path)
    required = list(required)
    missing = [c for c in required if c not in table.names]
    if missing:
        raise CsvFormatError(f"{path}: missing columns {missing} (found {list(table.names)})")
    out = {}
    for i, name in enumerate(table.names):
        if name in required:
            table.index(name)  # not repeated
            out[name] = table.numbers(i)
        elif name and name not in out:
            try:
                out[name] = table.numbers(i)
            except CsvFormatError:
                pass
    return out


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
    with open(path, encoding="utf-8-sig") as fh:  # a spreadsheet may have added a BOM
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
