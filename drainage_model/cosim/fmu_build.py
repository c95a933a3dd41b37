"""Build the three FMI 2.0 co-simulation FMUs with pythonfmu (``drainage build-fmus``).

Each FMU is built from its script in ``fmu_src/`` (``SoftContactDrainage.py``, ``DriveMotor.py``,
``CantileverSpring.py``; class = modelIdentifier = file name) with the ``drainage_model``
package bundled into its ``resources/`` folder, and with ``canGetAndSetFMUstate`` and
``canSerializeFMUstate`` (``--handle-state --serialize-state``).

Every build runs ``python -m pythonfmu build`` in a fresh interpreter: the builder imports
the script and puts its folder on ``sys.path``, and pythonfmu module names are global per
process, so building in the caller's process would leave a ``DriveMotor`` module behind that
shadows the one inside the FMU when the caller later loads it.

The FMUs are not self-contained: they run in the importer's Python interpreter (a non-Python
importer needs ``LD_PRELOAD=libpython3.x.so``), which must provide numpy, scipy and pythonfmu.
Built FMUs are build products: never commit them.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterable
from pathlib import Path

__all__ = ["FMU_NAMES", "build_fmus", "fmu_source_dir"]

#: modelIdentifier of each FMU = class name = script stem.
FMU_NAMES = ("SoftContactDrainage", "DriveMotor", "CantileverSpring")

_PACKAGE_DIR = Path(__file__).resolve().parents[1]  # drainage_model/


def fmu_source_dir() -> Path:
    """``fmu_src/`` of the source tree (next to the package)."""
    return _PACKAGE_DIR.parent / "fmu_src"


def build_fmus(output_dir: str | os.PathLike, names: Iterable[str] = FMU_NAMES, *,
               source_dir: str | os.PathLike | None = None, validate: bool = True) -> list[Path]:
    """Build the FMUs into ``output_dir`` and return their paths (in the order of ``names``).

    ``validate``: run :func:`fmpy.validation.validate_fmu` on each FMU and raise
    ``RuntimeError`` listing the problems if any is found.
    """
    out = Path(output_dir).resolve()  # pythonfmu builds with the output as working dir
    out.mkdir(parents=True, exist_ok=True)
    src = Path(source_dir) if source_dir is not None else fmu_source_dir()
    paths = []
    for name in names:
        if name not in FMU_NAMES:
            raise ValueError(f"unknown FMU {name!r}; known: {', '.join(FMU_NAMES)}")
        script = src / f"{name}.py"
        if not script.is_file():
            raise FileNotFoundError(f"FMU source {script} not found")
        target = out / f"{name}.fmu"
        if target.exists():
            target.unlink()
        cmd = [sys.executable, "-m", "pythonfmu", "build", "-f", str(script), "-d", str(out),
               "--handle-state", "--serialize-state", str(_PACKAGE_DIR)]
        env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
        proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=str(out))
        if proc.returncode != 0 or not target.is_file():
            raise RuntimeError(f"pythonfmu build of {name} failed (exit code {proc.returncode}):"
                               f"\n{proc.stdout}\n{proc.stderr}")
        if validate:
            from fmpy.validation import validate_fmu

            problems = validate_fmu(str(target))
            if problems:
                raise RuntimeError(f"{target} is not a valid FMU:\n  " + "\n  ".join(problems))
        paths.append(target)
    return paths
