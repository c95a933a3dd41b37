"""The package's version, from its one source: ``pyproject.toml`` (via the installed metadata).

The installed distribution's metadata, or, in a source tree that is not installed, the file
itself; ``"0+unknown"`` for a copy of the package with neither (e.g. one bundled into an FMU).
The package root's ``__version__``, the CSV headers and ``drainage --version`` all read this.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

DISTRIBUTION = "drainage-model"


@lru_cache(maxsize=1)
def package_version() -> str:
    """The version string of the ``drainage-model`` distribution (module doc)."""
    from importlib import metadata

    try:
        return metadata.version(DISTRIBUTION)
    except metadata.PackageNotFoundError:
        pass
    pyproject = Path(__file__).resolve().parents[2] / "pyproject.toml"
    if pyproject.is_file():
        try:
            import tomllib
        except ModuleNotFoundError:  # Python < 3.11
            import tomli as tomllib
        with pyproject.open("rb") as f:
            project = tomllib.load(f).get("project", {})
        if project.get("name") == DISTRIBUTION and "version" in project:
            return str(project["version"])
    return "0+unknown"
