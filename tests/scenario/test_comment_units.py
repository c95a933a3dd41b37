"""The one parser of ``# units: name [unit], ...`` comment lines (scenario/csv_io.py)."""

from __future__ import annotations

import re

from drainage_model.scenario.csv_io import comment_units

PARENS = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(?:\[(.*)\]|\((.*)\))?\s*$")


def test_first_units_line_in_brackets():
    comments = ["# a title", "# units: time [s], central_gap [nm], note", "units: time [ms]"]
    assert comment_units(comments) == {"time": "s", "central_gap": "nm"}


def test_no_units_line_and_the_case_of_the_keyword():
    assert comment_units(["# nothing here"]) == {}
    assert comment_units(["UNITS: force [ uN ]"]) == {"force": "uN"}


def test_a_caller_pattern_with_parentheses():
    line = ["# units: force (uN), indentation [um], contact_radius"]
    assert comment_units(line) == {"indentation": "um"}  # brackets only by default
    assert comment_units(line, PARENS) == {"force": "uN", "indentation": "um"}
