"""Fixtures of the FMI 3.0 FMU tests: the three FMI 3.0 FMUs and the FMI 2.0
SoftContactDrainage (for the cross-version bit-identity), built once per session with
:func:`drainage_model.cosim.fmu_build.build_fmus`. The pytest process leaves through
``os._exit`` (``tests/conftest.py``)."""

from __future__ import annotations

from pathlib import Path

import pytest


def pytest_collection_modifyitems(config, items):
    here = Path(__file__).parent
    for item in items:
        if here in Path(str(item.fspath)).parents:
            item.add_marker(pytest.mark.fmu)


def pytest_configure(config):
    config.addinivalue_line("markers", "fmu: builds and runs real FMUs (pythonfmu + fmpy)")


@pytest.fixture(scope="session")
def fmus3(tmp_path_factory) -> dict[str, Path]:
    """``{name: path}`` of the FMI 3.0 FMUs, built (and validated) by
    ``drainage build-fmus --fmi-version 3``."""
    pytest.importorskip("pythonfmu3")
    from drainage_model.cli import main

    out = tmp_path_factory.mktemp("fmu3")
    assert main(["build-fmus", "--fmi-version", "3", "--output", str(out), "--quiet"]) == 0
    return {p.stem: p for p in sorted(out.glob("*.fmu"))}


@pytest.fixture(scope="session")
def drainage_fmu2(tmp_path_factory) -> Path:
    """The FMI 2.0 SoftContactDrainage FMU."""
    from drainage_model.cosim.fmu_build import build_fmus

    return build_fmus(tmp_path_factory.mktemp("fmu2"), ["SoftContactDrainage"])[0]


@pytest.fixture(scope="session")
def fmus2(tmp_path_factory, drainage_fmu2) -> dict[str, Path]:
    """``{name: path}`` of the FMI 2.0 SoftContactDrainage, DriveMotor and CantileverSpring."""
    from drainage_model.cosim.fmu_build import build_fmus

    paths = build_fmus(tmp_path_factory.mktemp("fmu2_units"), ["DriveMotor", "CantileverSpring"])
    return {"SoftContactDrainage": drainage_fmu2, **{p.stem: p for p in paths}}
