"""The solver's error: the integration could not proceed."""

from __future__ import annotations


class DrainageSolverError(RuntimeError):
    """The integration could not proceed (step too small, step budget exhausted, ...)."""
