"""Build the co-simulation FMUs (``drainage build-fmus``): FMI 2.0 with pythonfmu, or FMI 3.0
with pythonfmu3 (``--fmi-version 3``: scripts ``fmu_src/fmi3_<name>.py`` on the same model cores,
see ``docs/cosim/fmi3.md``).

Each FMU is built from its script in ``fmu_src/`` (``SoftContactDrainage.py``, ``DriveMotor.py``,
``CantileverSpring.py``, and ``SphereInertia.py``: a free sphere's inertia, for a contact
driven by a separate mass; class = modelIdentifier = file name) with the ``drainage_model``
package bundled into its ``resources/`` folder, and with ``canGetAndSetFMUstate`` and
``canSerializeFMUstate`` (``--handle-state --serialize-state``).

The scripts come from :func:`fmu_source_dir`: the package data ``drainage_model/_data/fmu_src``
of an installed wheel, or ``fmu_src/`` of the source checkout (editable install); see
:mod:`drainage_model.scenario.bundled`. What is bundled is a clean copy of the imported
``drainage_model`` package (:func:`stage_package`: Python sources only, without
``__pycache__`` and without the shipped ``_data`` folder), so a build from a wheel install and
one from a checkout carry the same files.

Every build runs ``python -m pythonfmu build`` in a fresh interpreter: the builder imports
the script and puts its folder on ``sys.path``, and pythonfmu module names are global per
process, so building in the caller's process would leave a ``DriveMotor`` module behind that
shadows the one inside the FMU when the caller later loads it.

The FMUs are not self-contained: they run in the importer's Python interpreter (a non-Python
importer needs ``LD_PRELOAD=libpython3.x.so``). pythonfmu and ``drainage_model`` travel inside
each FMU; the interpreter must provide :data:`HOST_REQUIREMENTS` (numpy, scipy,
threadpoolctl; on Python 3.10 also tomli), plus the importer itself (e.g. fmpy). Built FMUs are
build products: never commit them.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Iterable
from pathlib import Path

from ..scenario.bundled import bundled_dir

__all__ = ["FMI3_NAMES", "FMU_NAMES", "HOST_REQUIREMENTS", "build_fmus", "fmu_source_dir",
           "stage_package"]

#: modelIdentifier of each FMU = class name = script stem.
FMU_NAMES = ("SoftContactDrainage", "DriveMotor", "CantileverSpring", "SphereInertia")
#: the FMUs built as FMI 3.0 (pythonfmu3; script ``fmi3_<name>.py``, class = modelIdentifier)
FMI3_NAMES = ("SoftContactDrainage", "DriveMotor", "CantileverSpring")

#: Python packages the host interpreter of a built FMU must provide (besides the importer):
#: what the bundled ``drainage_model`` imports when the FMU is instantiated and stepped (pint
#: is not among them: FMU parameters are SI numbers). Python 3.10 also needs ``tomli``
#: (``scenario.toml_io``). Checked by ``.ci/wheel_check``: an fmpy simulation in a venv with
#: only these and fmpy, without drainage-model, pythonfmu or pint.
HOST_REQUIREMENTS = ("numpy", "scipy", "threadpoolctl")

_PACKAGE_DIR = Path(__file__).resolve().parents[1]  # drainage_model/ as imported
#: names never bundled into an FMU: byte code, and the shipped data (FMU scripts, SSP sources,
#: examples) that a wheel install keeps in drainage_model/_data/
_NOT_BUNDLED = ("__pycache__", "*.pyc", "*.pyo", "_data")


def fmu_source_dir() -> Path:
    """Folder of the FMU scripts: installed package data or ``fmu_src/`` of the checkout."""
    return bundled_dir("fmu_src")


def stage_package(dest: str | os.PathLike) -> Path:
    """Copy the imported ``drainage_model`` package to ``dest/drainage_model`` without byte code
    and shipped data, and return the copy: what pythonfmu bundles into ``resources/``."""
    target = Path(dest) / _PACKAGE_DIR.name
    shutil.copytree(_PACKAGE_DIR, target, ignore=shutil.ignore_patterns(*_NOT_BUNDLED))
    return target


def build_fmus(output_dir: str | os.PathLike, names: Iterable[str] | None = None, *,
               source_dir: str | os.PathLike | None = None, validate: bool = True,
               fmi_version: int = 2) -> list[Path]:
    """Build the FMUs into ``output_dir`` and return their paths (in the order of ``names``;
    default: all of :data:`FMU_NAMES` for FMI 2.0, of :data:`FMI3_NAMES` for FMI 3.0).

    ``fmi_version`` 2 builds with pythonfmu from ``<name>.py``, 3 with pythonfmu3 from
    ``fmi3_<name>.py`` (same model cores, :mod:`drainage_model.cosim.fmu_models`).

    ``validate``: run :func:`fmpy.validation.validate_fmu` on each FMU and raise
    ``RuntimeError`` listing the problems if any is found.
    """
    out = Path(output_dir).resolve()  # pythonfmu builds with the output as working dir
    out.mkdir(parents=True, exist_ok=True)
    src = Path(source_dir) if source_dir is not None else fmu_source_dir()
    if fmi_version not in (2, 3):
        raise ValueError(f"fmi_version = {fmi_version!r} is not supported (valid: 2 or 3)")
    known = FMU_NAMES if fmi_version == 2 else FMI3_NAMES
    names = list(known if names is None else names)
    prefix, tool = ("", "pythonfmu") if fmi_version == 2 else ("fmi3_", "pythonfmu3")
    for name in names:
        if name not in known:
            raise ValueError(f"unknown FMI {fmi_version} FMU {name!r}; known: "
                             f"{', '.join(known)}")
        if not (src / f"{prefix}{name}.py").is_file():
            raise FileNotFoundError(f"FMU source {src / f'{prefix}{name}.py'} not found")
    paths = []
    with tempfile.TemporaryDirectory(prefix="drainage_fmu_") as stage:
        package = stage_package(stage)
        for name in names:
            target = out / f"{name}.fmu"
            if target.exists():
                target.unlink()
            cmd = [sys.executable, "-m", tool, "build", "-f", str(src / f"{prefix}{name}.py"),
                   "-d", str(out), "--handle-state", "--serialize-state", str(package)]
            env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
            proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=str(out))
            if proc.returncode != 0 or not target.is_file():
                raise RuntimeError(f"{tool} build of {name} failed (exit code "
                                   f"{proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
            if validate:
                from fmpy.validation import validate_fmu

                problems = validate_fmu(str(target))
                if problems:
                    raise RuntimeError(f"{target} is not a valid FMU:\n  "
                                       + "\n  ".join(problems))
            paths.append(target)
    return paths
