"""The unit fast path (scenario/units.py) gives exactly what pint gives, for every unit of its
table and the magnitudes users write; anything else still goes to pint."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest

from drainage_model.scenario import units
from drainage_model.scenario.errors import ParameterError

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
# magnitudes as users write them: short decimals, exponents, signs
MAGNITUDES = ["1", "0.5", "19.1", "1974", "62", "165.3", "1.05", "0.2", "4e-19", "-50", "3.175",
              "2.5e3", "0.001", "7.25", "123.456", "-0.3", "1e-9", "54", "71.2", "9.81", "0.1"]


def _pint_si(text: str, si: str) -> float:
    """The pint path of to_si, with the fast path bypassed."""
    ureg = units._registry()
    q = ureg.Quantity(text)
    target = ureg.Quantity(1.0, si)
    assert q.dimensionality == target.dimensionality, text
    magnitude = float(q.to(target.units).magnitude)
    if q.units != target.units and math.isfinite(magnitude):
        magnitude = float(f"{magnitude:.15g}")
    return magnitude


@pytest.mark.parametrize("unit", sorted(units.FAST_UNITS))
def test_the_fast_path_is_pint_value_for_value(unit):
    si = units.FAST_UNITS[unit][1]
    for m in MAGNITUDES:
        for text in (f"{m} {unit}", f"{m}{unit}"):
            fast = units._fast_si(text, si)
            assert fast is not None, text
            if text == f"{m}{unit}" and "e" in m:
                continue  # pint's tokenizer reads "2.5e3J" as one bad number; a space is usual
            # the same float: both round the converted value to 15 significant digits, and
            # the factors are exact decimal powers (or pi/180, 60, 3600)
            assert fast == _pint_si(text.replace("µ", "u"), si), text


def test_what_the_table_does_not_know_goes_to_pint():
    assert units._fast_si("25 degC", "K") is None
    assert units._fast_si("1 mm", "s") is None  # a wrong dimension: pint's error message
    assert units.to_si("25 degC", "temperature", "x") == pytest.approx(298.15, rel=1e-15)
    assert units.to_si("2 ft", "length", "x") == pytest.approx(0.6096, rel=1e-15)
    with pytest.raises(ParameterError, match="has dimension"):
        units.to_si("54 Pa", "length", "geometry.sphere_radius")


def test_a_shipped_example_is_read_without_building_pints_registry():
    for path in sorted(EXAMPLES.glob("*.toml")):
        if path.name.startswith("sweep"):
            continue  # sweep files are read by `drainage sweep`, not as one scenario
        code = ("import sys; from drainage_model.scenario.toml_io import load_scenario; "
                f"load_scenario({str(path)!r}); print('pint' in sys.modules)")
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             check=True)
        assert out.stdout.strip() == "False", path.name
    assert out.stdout.strip() == "False"
