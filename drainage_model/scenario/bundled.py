"""Where the files shipped with the package live: FMU scripts, SSP sources, example scenarios.

The repository keeps them at its top level (``fmu_src/``, ``ssp/``, ``examples/``). A wheel
carries the same folders as package data, ``drainage_model/_data/<name>/`` (``pyproject.toml``
maps them there with ``[tool.setuptools.package-dir]``), so that ``drainage build-fmus``,
``drainage build-ssp`` and ``drainage examples`` work from any installed copy.

:func:`bundled_dir` looks for the package data first (``importlib.resources``: a wheel or any
non-editable install) and then for the top-level folder of the source checkout the package was
imported from (an editable install or ``PYTHONPATH=.``: setuptools' editable finder cannot
expose folders mapped below a regular package, so there the checkout is the source). The
checkout is recognised by its ``pyproject.toml``, so an unrelated ``site-packages/examples``
is never taken for ours.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

__all__ = ["BUNDLED_DIRS", "bundled_dir", "example_files"]

#: folder name -> what it holds (the keys are the top-level folders of the repository).
BUNDLED_DIRS = {
    "fmu_src": "pythonfmu slave scripts of the FMUs",
    "ssp": "reviewed SSP source trees",
    "examples": "example scenario and sweep files (TOML)",
}

_PACKAGE = "drainage_model"
_CHECKOUT = Path(__file__).resolve().parents[2]  # the folder holding drainage_model/


def bundled_dir(name: str) -> Path:
    """Folder of the shipped files ``name`` (a key of :data:`BUNDLED_DIRS`).

    Raises ``ValueError`` for an unknown name and ``FileNotFoundError`` naming both places
    looked at when neither holds the folder (an install made without the package data).
    """
    if name not in BUNDLED_DIRS:
        raise ValueError(f"unknown bundled folder {name!r}; valid: {', '.join(BUNDLED_DIRS)}")
    packaged = resources.files(_PACKAGE) / "_data" / name
    if isinstance(packaged, Path) and packaged.is_dir():
        return packaged
    checkout = _CHECKOUT / name
    if checkout.is_dir() and (_CHECKOUT / "pyproject.toml").is_file():
        return checkout
    raise FileNotFoundError(
        f"{name}/ ({BUNDLED_DIRS[name]}) not found: neither package data {packaged} nor a "
        f"source checkout {checkout}; reinstall drainage-model from a wheel or a checkout")


def example_files() -> list[Path]:
    """The example files (``*.toml`` of ``examples/``), sorted by name."""
    return sorted(bundled_dir("examples").glob("*.toml"))
