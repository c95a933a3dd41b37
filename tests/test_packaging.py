"""Packaging: the wheel carries what ``build-fmus``, ``build-ssp`` and ``examples`` need.

Fast checks of the pieces (pyproject mapping, the locator, the staged package, ``drainage
examples``). The end-to-end check -- build the wheel, install it in a fresh venv, build FMUs
and SSP archives from outside the checkout, simulate an FMU in a venv with only the host
packages -- is ``.ci/wheel_check``, run by ``.ci/run`` after the tests.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from drainage_model.cli import main
from drainage_model.cosim import fmu_build
from drainage_model.scenario import bundled

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))


def test_pyproject_lists_every_subpackage_and_maps_the_shipped_folders():
    setup = PYPROJECT["tool"]["setuptools"]
    on_disk = {".".join(p.parent.relative_to(ROOT).parts)
               for p in (ROOT / "drainage_model").rglob("__init__.py")}
    mapped = {f"drainage_model._data.{name}" for name in bundled.BUNDLED_DIRS}
    assert set(setup["packages"]) == on_disk | mapped
    assert setup["package-dir"] == {f"drainage_model._data.{n}": n for n in bundled.BUNDLED_DIRS}
    for name in bundled.BUNDLED_DIRS:
        assert (ROOT / name).is_dir(), name


def test_license_is_an_spdx_expression_with_a_setuptools_that_reads_it():
    assert PYPROJECT["project"]["license"] == "MIT"
    assert "setuptools>=77" in PYPROJECT["build-system"]["requires"]  # PEP 639


def test_checkout_folders_are_found_and_bad_names_rejected():
    for name in bundled.BUNDLED_DIRS:
        assert bundled.bundled_dir(name) == ROOT / name
    assert fmu_build.fmu_source_dir() == ROOT / "fmu_src"
    with pytest.raises(ValueError, match="unknown bundled folder 'fmu'; valid: fmu_src, ssp"):
        bundled.bundled_dir("fmu")


def test_package_data_wins_over_the_checkout(tmp_path, monkeypatch):
    (tmp_path / "_data" / "examples").mkdir(parents=True)
    monkeypatch.setattr(bundled.resources, "files", lambda package: tmp_path)
    assert bundled.bundled_dir("examples") == tmp_path / "_data" / "examples"


def test_missing_folder_names_both_places(tmp_path, monkeypatch):
    monkeypatch.setattr(bundled.resources, "files", lambda package: tmp_path)
    monkeypatch.setattr(bundled, "_CHECKOUT", tmp_path / "site-packages")
    with pytest.raises(FileNotFoundError, match=r"ssp/ \(reviewed SSP source trees\) not found"):
        bundled.bundled_dir("ssp")


def test_staged_package_has_no_byte_code_or_shipped_data(tmp_path, monkeypatch):
    fake = tmp_path / "site" / "drainage_model"
    for rel in ("__init__.py", "cosim/__init__.py", "cosim/__pycache__/x.cpython-311.pyc",
                "_data/fmu_src/DriveMotor.py", "_data/examples/fig4a.toml", "stray.pyc"):
        (fake / rel).parent.mkdir(parents=True, exist_ok=True)
        (fake / rel).write_text("")
    monkeypatch.setattr(fmu_build, "_PACKAGE_DIR", fake)
    staged = fmu_build.stage_package(tmp_path / "stage")
    assert staged == tmp_path / "stage" / "drainage_model"
    files = sorted(p.relative_to(staged).as_posix() for p in staged.rglob("*") if p.is_file())
    assert files == ["__init__.py", "cosim/__init__.py"]


def test_examples_lists_and_copies(tmp_path, capsys):
    assert main(["examples"]) == 0
    listed = capsys.readouterr().out.splitlines()
    assert any(line.startswith(str(ROOT / "examples" / "fig4a.toml")) for line in listed)
    out = tmp_path / "ex"
    assert main(["examples", "--output", str(out), "--quiet"]) == 0
    assert capsys.readouterr().out == ""
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(p.name for p in (ROOT / "examples").glob("*.toml"))
    assert (out / "fig4a.toml").read_bytes() == (ROOT / "examples" / "fig4a.toml").read_bytes()
    assert main(["examples", "--output", str(out), "-q"]) == 0  # identical files: fine


def test_examples_refuses_to_overwrite_an_edited_file(tmp_path, capsys):
    out = tmp_path / "ex"
    assert main(["examples", "-o", str(out), "-q"]) == 0
    (out / "fig4b.toml").write_text("# edited\n")
    assert main(["examples", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "fig4b.toml exists and differs from the shipped fig4b.toml" in err
    assert "--force" in err
    assert (out / "fig4b.toml").read_text() == "# edited\n"
    assert main(["examples", "-o", str(out), "--force", "-q"]) == 0
    assert (out / "fig4b.toml").read_bytes() == (ROOT / "examples" / "fig4b.toml").read_bytes()


def test_the_version_has_one_source():
    """``drainage_model.__version__`` is pyproject's version (through the installed metadata,
    or the file in an uninstalled tree), and no other module spells it."""
    import drainage_model

    version = PYPROJECT["project"]["version"]
    assert drainage_model.__version__ == version
    quoted = (f'"{version}"', f"'{version}'")
    for path in (ROOT / "drainage_model").rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        assert not any(q in text for q in quoted), path
