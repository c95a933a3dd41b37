"""What the masters' FMI 2.0 and FMI 3.0 unit adapters share: variables by name, the FMU
state calls and the release of the instance (both fmpy slave classes name these alike)."""

from __future__ import annotations

import shutil
from typing import Any

__all__ = ["FmuUnitBase"]


class FmuUnitBase:
    """Base of the adapters; a subclass sets ``name``, ``variables``, ``fmu`` (an fmpy slave),
    ``instantiated`` and ``unzipdir``."""

    name: str
    variables: dict[str, Any]
    fmu: Any
    instantiated: bool
    unzipdir: str

    def var(self, name: str):
        """The model variable ``name`` (KeyError naming the component if there is none)."""
        try:
            return self.variables[name]
        except KeyError:
            raise KeyError(f"{self.name} has no variable {name!r}") from None

    def get_state(self) -> Any:
        return self.fmu.getFMUState()

    def set_state(self, state: Any) -> None:
        self.fmu.setFMUState(state)

    def free_state(self, state: Any) -> None:
        self.fmu.freeFMUState(state)

    def close(self) -> None:
        """Terminate (errors ignored: the instance may have failed), free, remove the files."""
        try:
            if self.instantiated:
                try:
                    self.fmu.terminate()
                except Exception:
                    pass
                self.fmu.freeInstance()
                self.instantiated = False
        finally:
            shutil.rmtree(self.unzipdir, ignore_errors=True)
