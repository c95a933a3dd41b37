"""FMU state of the drainage-model FMUs: whole-state capture/restore with shape and dtype
checks, serialised as an in-memory ``.npz`` with a format tag and a version (never pickle:
a host may hand back a state blob from anywhere, and unpickling a crafted one runs code).
"""

from __future__ import annotations

import io
import math
import traceback
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["STATE_FORMAT", "SlaveStateMixin", "decode_state", "encode_state"]

#: Format tag written into every serialised FMU state.
STATE_FORMAT = "drainage-model/fmu-state"


def _check_array(key: str, value: Any) -> np.ndarray:
    array = np.asarray(value)
    if array.dtype.hasobject or array.dtype.kind not in "biufcU":
        raise TypeError(f"state entry {key!r} has unsupported dtype {array.dtype}")
    return array


def encode_state(model: str, version: int, arrays: Mapping[str, np.ndarray]) -> bytes:
    """Serialise a flat ``{name: array}`` state to ``.npz`` bytes with a format header.

    Only numeric, boolean and unicode arrays are accepted; nothing is pickled.
    """
    payload = {"__format__": np.array(STATE_FORMAT), "__model__": np.array(model),
               "__version__": np.array(int(version), dtype=np.int64)}
    for key, value in arrays.items():
        if key.startswith("__"):
            raise KeyError(f"state key {key!r} is reserved")
        payload[key] = _check_array(key, value)
    buffer = io.BytesIO()
    np.savez(buffer, allow_pickle=False, **payload)
    return buffer.getvalue()


def decode_state(data: bytes, model: str, version: int) -> dict[str, np.ndarray]:
    """Inverse of :func:`encode_state`; raises ``ValueError`` on anything unexpected."""
    try:
        with np.load(io.BytesIO(bytes(data)), allow_pickle=False) as npz:
            arrays = {key: npz[key] for key in npz.files}
    except Exception as exc:  # zip/npy format errors, pickled members, ...
        raise ValueError(f"not a serialised {model} state ({type(exc).__name__}: {exc})") from None
    header = {key: arrays.pop(key, None) for key in ("__format__", "__model__", "__version__")}
    if header["__format__"] is None or str(header["__format__"]) != STATE_FORMAT:
        raise ValueError(f"not a serialised {model} state (format tag missing or wrong)")
    if str(header["__model__"]) != model:
        raise ValueError(f"state belongs to model {str(header['__model__'])!r}, not {model!r}")
    if header["__version__"] is None or int(header["__version__"]) != version:
        raise ValueError(f"state format version {header['__version__']} is not {version}")
    for key, value in arrays.items():
        _check_array(key, value)
    return arrays


class _InvalidState(dict):
    """Returned by ``_fmu_state_from_bytes`` for a blob that was refused (pythonfmu calls it on
    the class, so it cannot log); ``_set_fmu_state`` logs the reason and refuses it."""

    def __init__(self, reason: str):
        super().__init__()
        self.reason = reason



class SlaveStateMixin:
    """``fmi2Get/SetFMUstate`` and their serialisation for a guarded slave: parameters, inputs,
    time and the subclass's :meth:`_extra_state` arrays. A refused or failed call logs the
    reason and leaves the instance failed (see :mod:`drainage_model.cosim.fmi_support`)."""

    #: State format version; bump when the saved arrays change meaning.
    state_version = 1

    # -- FMU state --------------------------------------------------------------------------

    def _capture_state(self) -> dict[str, np.ndarray]:
        state: dict[str, np.ndarray] = {
            "time": np.array(self.time, dtype=np.float64),
            "start_time": np.array(self.start_time, dtype=np.float64),
        }
        for name, value in self._params.items():
            state["param/" + name] = np.array(value)
        for name, value in self._inputs.items():
            state["input/" + name] = np.array(value)
        for key, value in self._extra_state().items():
            state["x/" + key] = np.array(value, copy=True)
        return state

    def _get_fmu_state(self) -> dict[str, np.ndarray]:
        if self.failure is not None or not self.initialized:
            why = ("the instance is in the error state" if self.failure is not None
                   else "the instance is not initialised (call fmi2ExitInitializationMode)")
            message = f"fmi2GetFMUstate refused: {why}"
            self.refuse(message)
            return _InvalidState(message)  # setting it later is refused
        try:
            return self._capture_state()
        except Exception as exc:
            message = f"fmi2GetFMUstate failed: {type(exc).__name__}: {exc}"
            self.fail(message, traceback.format_exc())
            return _InvalidState(message)

    def _set_fmu_state(self, state: Any) -> bool:
        try:
            if isinstance(state, _InvalidState):
                raise ValueError(f"refused state: {state.reason}")
            if not isinstance(state, dict):
                raise TypeError(f"state is a {type(state).__name__}, not a dict")
            if not self.initialized:
                raise RuntimeError("fmi2SetFMUstate needs an initialised instance "
                                   "(call fmi2ExitInitializationMode first)")
            reference = self._capture_state()
            missing = sorted(set(reference) - set(state))
            unknown = sorted(set(state) - set(reference))
            if missing or unknown:
                raise ValueError(f"state keys do not match this model (missing {missing}, "
                                 f"unknown {unknown})")
            for key, ref in reference.items():
                got = np.asarray(state[key])
                shape_ok = (self._state_shape_ok(key[2:], got, ref) if key[:2] == "x/"
                            else got.shape == ref.shape)
                if got.dtype.kind != ref.dtype.kind or not shape_ok:
                    raise ValueError(f"state entry {key!r} has shape {got.shape} and dtype "
                                     f"{got.dtype}, expected {ref.shape} and {ref.dtype}")
            for name, value in self._params.items():
                saved = state["param/" + name].item()
                if saved != value and not (isinstance(value, float) and math.isnan(value)
                                           and math.isnan(saved)):
                    raise ValueError(f"state was saved with {name} = {saved!r}, this instance "
                                     f"has {value!r}")
            self._restore_extra_state(
                {key[2:]: np.array(state[key], copy=True) for key in state if key[:2] == "x/"})
            for name in self._inputs:
                self._inputs[name] = self._coerce(name, state["input/" + name].item())
            self.time = float(state["time"])
            self.start_time = float(state["start_time"])
            if self.failure is not None and self._failure_recoverable:
                self.warn(f"state restored at t = {self.time!r} s; cleared the error state "
                          f"after: {self.failure}")
                self.failure = None
            return True
        except Exception as exc:
            self.fail(f"fmi2SetFMUstate failed: {type(exc).__name__}: {exc}")
            return False

    # pythonfmu calls these two on the class, not on an instance.
    @classmethod
    def _fmu_state_to_bytes(cls, state: Any) -> bytes:
        if isinstance(state, _InvalidState):
            return b""
        try:
            return encode_state(cls.__name__, cls.state_version, state)
        except Exception:
            return b""  # decodes to a refused state; never raise into pythonfmu

    @classmethod
    def _fmu_state_from_bytes(cls, data: bytes) -> dict:
        try:
            return decode_state(data, cls.__name__, cls.state_version)
        except Exception as exc:
            return _InvalidState(str(exc))

    def _extra_state(self) -> dict[str, np.ndarray]:
        """Internal state beyond parameters, inputs and time, as arrays (copied by caller)."""
        return {}

    def _restore_extra_state(self, state: dict[str, np.ndarray]) -> None:
        """Restore what :meth:`_extra_state` returned (already shape/dtype checked)."""

    def _state_shape_ok(self, key: str, got: np.ndarray, reference: np.ndarray) -> bool:
        """Shape check of an :meth:`_extra_state` entry (key as returned there) against this
        instance's own; override for entries whose shape legitimately varies (the dtype kind is
        checked separately)."""
        return got.shape == reference.shape
