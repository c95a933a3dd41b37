"""Stress tests: stability map sample, scale invariance, hostile inputs.

Every test here is marked ``stress``. The helper module :mod:`envelope` (scenarios from the
paper's dimensionless groups, the checked run) is shared with ``benchmarks/stability_map.py``,
the long sweep. Budget: the whole folder runs in about a minute on a 2-core machine (small
grids: 60-100 radial nodes, rtol 1e-5, end times of a few h0/V).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))


def pytest_collection_modifyitems(config, items):
    here = Path(__file__).parent
    for item in items:
        if here in Path(str(item.fspath)).parents:
            item.add_marker(pytest.mark.stress)


def pytest_configure(config):
    config.addinivalue_line("markers", "stress: stability map, invariance and hostile-input "
                                       "tests (tests/stress)")
    config.addinivalue_line("markers", "fmu: builds and runs real FMUs (pythonfmu + fmpy)")
