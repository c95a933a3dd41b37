"""Process-level helpers of the pythonfmu and pythonfmu3 FMUs (no pythonfmu import, so that
both FMI versions use them): error lines on stderr, the references pythonfmu's error path
drops, the exit guard of the native library and the per-instantiation re-import of the slave
script. See :mod:`drainage_model.cosim.fmi_support` for the measured behaviour they answer."""

from __future__ import annotations

import atexit
import ctypes
import glob
import os
import sys
import threading
import urllib.parse
from collections.abc import Callable, Iterable
from typing import Any

__all__ = ["balance_script_globals", "drop_repeated_resources_path", "forget_slave_script",
           "guard_pythonfmu_exit"]


#: Fallback of :func:`_donate_references` when the C API is not reachable through ctypes:
#: plain references, never released (see there for the residual risk).
_FATAL_KEEPALIVE: list[tuple[Any, ...]] = []


def _donate_references(objects: Iterable[Any]) -> None:
    """Give pythonfmu one extra reference to each of ``objects`` (instance, log queue, class).

    pythonfmu 0.7.0 (``PySlaveInstance::handle_py_exception`` -> ``cleanPyObject``) drops its
    references to the instance, its class and its log queue when a callback raises, but keeps
    the pointers: later calls (``fmi2Terminate``, ``fmi2GetReal``) use them, and
    ``fmi2FreeInstance`` drops them a second time. One donated reference per exception makes
    the counts balance: the objects stay alive until ``fmi2FreeInstance`` and are freed
    there, as without an error; an instance that is never freed leaks, as it would anyway.
    ``Py_IncRef`` rather than a Python container: a container's reference is released again
    at interpreter shutdown, after ``fmi2FreeInstance`` already freed the object (valgrind:
    invalid reads in the garbage collector and in ``list_dealloc``). The container
    (``_FATAL_KEEPALIVE``) is only the fallback for a process whose C API ctypes cannot reach.
    """
    objects = tuple(objects)
    try:
        incref = ctypes.pythonapi.Py_IncRef
        incref.argtypes = [ctypes.py_object]
        incref.restype = None
        for obj in objects:
            incref(obj)
    except Exception:  # no C API symbols in the process: keep them alive instead
        _FATAL_KEEPALIVE.append(objects)


def _print_error(text: str) -> None:
    """``text`` on ``sys.stderr``, flushed; never raises (pythonfmu 0.7.0 forwards log
    messages only with debug logging on, so this is what a user sees by default)."""
    try:
        stream = sys.stderr
        if stream is not None:
            print(text, file=stream, flush=True)
    except Exception:
        pass


#: Native FMU libraries whose exit hook is registered: real path -> ctypes handle (the handle
#: also keeps the library mapped until the hook has run).
_EXIT_GUARDED: dict[str, ctypes.CDLL] = {}
#: Libraries whose ``finalizePythonInterpreter`` the exit hook called (real paths; tests).
_EXIT_RELEASED: list[str] = []


def _release_pythonfmu_state(path: str, reset: Callable[[], None]) -> None:
    """atexit hook: release pythonfmu's global ``PyState`` of library ``path`` (see
    :func:`guard_pythonfmu_exit`). Only in the main thread (thread id = process id), i.e.
    when the host itself runs the interpreter: when pythonfmu started Python (a non-Python
    importer), ``Py_Finalize`` and hence this hook run in pythonfmu's worker thread from
    inside ``~PyState``, and resetting the pointer there would destroy it re-entrantly."""
    try:
        if threading.get_native_id() != os.getpid():
            return
        reset()
        _EXIT_RELEASED.append(path)
    except Exception:
        pass


def _resources_path(resources: str) -> str:
    """pythonfmu's ``resources`` argument as a file system path (pythonfmu strips a
    ``file://`` prefix and decodes ``%20`` only; other URI forms are decoded here)."""
    if resources.startswith("file:"):
        parsed = urllib.parse.urlparse(resources)
        return urllib.parse.unquote(parsed.path)
    return resources


def guard_pythonfmu_exit(resources: str | None, model_identifier: str) -> bool:
    """Avoid the abort at process exit of pythonfmu 0.7.0's native library (Linux).

    ``PySlaveInstance.cpp`` keeps its interpreter guard in a global
    ``std::shared_ptr<PyState> pyState``. At ``exit()`` the C++ static destructor of that
    ``shared_ptr`` runs first (``__cxa_atexit``) and frees the ``PyState`` block (128 bytes);
    then ``_dl_fini`` runs the library's ``__attribute__((destructor)) onLibraryUnload()`` ->
    ``finalizePythonInterpreter()`` -> ``pyState = nullptr`` on the destroyed ``shared_ptr``,
    which releases the freed block a second time (valgrind: invalid read in
    ``finalizePythonInterpreter`` from ``_dl_fini``). Depending on the heap this corrupts
    glibc's free lists ("corrupted double-linked list", exit code 134) in a fraction of the
    runs of every process that instantiated such an FMU, whatever the master does.

    The fix registers a Python ``atexit`` hook that calls the library's exported
    ``finalizePythonInterpreter()`` once, during ``Py_FinalizeEx`` and so before any C exit
    handler: the ``PyState`` is released while the ``shared_ptr`` is alive and leaves it
    empty, and both exit-time destructors become no-ops. In a Python host the ``PyState`` owns
    nothing (the interpreter was running before the FMU), so releasing it early is harmless.

    ``resources`` is the instance's resources location, ``model_identifier`` the library's
    name. The library is looked up with ``RTLD_NOLOAD`` among the FMU's ``binaries/*/``: only
    the copy already loaded (the one running this code) is found, nothing is ever loaded (at
    build time, or for an in-process instance, there is none). The ctypes handle keeps the
    library mapped until the hook has run, even if the master unloads the FMU.

    Returns True when a hook is (or already was) registered for this library. Never raises.
    A no-op returning False on other platforms: on Windows pythonfmu resets the pointer from
    ``DllMain(DLL_PROCESS_DETACH)``, before the CRT destroys the static, and pythonfmu 0.7.0
    has no macOS build.
    """
    try:
        if not sys.platform.startswith("linux") or not resources:
            return False
        fmu_root = os.path.dirname(os.path.normpath(_resources_path(str(resources))))
        pattern = os.path.join(glob.escape(fmu_root), "binaries", "*", f"{model_identifier}.so")
        for candidate in sorted(glob.glob(pattern)):
            path = os.path.realpath(candidate)
            if path in _EXIT_GUARDED:
                return True
            try:
                lib = ctypes.CDLL(path, mode=os.RTLD_NOLOAD | os.RTLD_NOW)
                reset = lib.finalizePythonInterpreter
            except (OSError, AttributeError):  # not loaded here, or not a pythonfmu library
                continue
            reset.argtypes = []
            reset.restype = None
            _EXIT_GUARDED[path] = lib
            atexit.register(_release_pythonfmu_state, path, reset)
            return True
        return False
    except Exception:
        return False


def _slave_module_name(resources: str) -> str | None:
    """The slave script's module name, from the ``slavemodule.txt`` that pythonfmu and
    pythonfmu3 write into ``resources/`` (None when there is none)."""
    try:
        path = os.path.join(_resources_path(str(resources)), "slavemodule.txt")
        with open(path, encoding="utf-8") as fh:
            name = fh.readline().strip()
        return name or None
    except OSError:
        return None


def forget_slave_script(resources: str | None) -> bool:
    """Drop the FMU's slave script module from ``sys.modules`` once the instance exists, so
    that the next instantiation of this model imports the script anew.

    pythonfmu imports the script by module name (``PyImport_ImportModule``, the name in
    ``resources/slavemodule.txt``) from the FMU's ``resources/``, and fmpy deletes an FMU's
    extracted folder after ``simulate_fmu``. A cached script would keep a ``drainage_model``
    copy whose folder is gone (or one that another FMU replaced), so a later instance fails on
    its first lazy import ("No module named drainage_model.scenario.toml_io"). Imported anew,
    the script drops such stale packages itself (the block at its top) and imports the copy of
    its own folder. Only a script that lives in ``resources`` is dropped (never a module the
    host imported); returns whether it was. Never raises.
    """
    try:
        name = _slave_module_name(resources) if resources else None
        module = sys.modules.get(name) if name else None
        if module is None or "." in name:
            return False
        folder = os.path.dirname(os.path.realpath(getattr(module, "__file__", "") or ""))
        if folder != os.path.realpath(_resources_path(str(resources))):
            return False
        del sys.modules[name]
        return True
    except Exception:
        return False


def drop_repeated_resources_path(resources: str | None) -> int:
    """Remove the repeats of the FMU's ``resources`` folder from ``sys.path``; returns how
    many were removed. Never raises.

    pythonfmu 0.7.0 and pythonfmu3 insert the folder at ``sys.path[0]`` at every
    instantiation and never remove it (``PySlaveInstance`` constructor: ``PyList_Insert``),
    so 1000 instantiations leave 1000 copies, each searched by every later import that misses
    the earlier entries. The first entry (the one just inserted, where imports look first) is
    kept; the native code's own reference to its string stays (about 100 bytes per
    instantiation, see ``docs/reliability.md``).
    """
    try:
        if not resources or not sys.path:
            return 0
        first = sys.path[0]
        if os.path.realpath(first) != os.path.realpath(_resources_path(str(resources))):
            return 0
        repeats = [i for i, entry in enumerate(sys.path) if i and entry == first]
        for i in reversed(repeats):
            del sys.path[i]
        return len(repeats)
    except Exception:
        return 0


def balance_script_globals(namespace: dict[str, Any], local_namespace: dict[str, Any]) -> bool:
    """Called at the end of an FMI 2.0 slave script with ``globals()`` and ``locals()``: give
    the script module's dictionary back the reference pythonfmu takes from it.

    pythonfmu's ``findClass`` (``PySlaveInstance.cpp``, 0.6.5 to 0.7.0) imports the script
    module, then executes the script's text a second time with the module's dictionary as
    globals and a fresh dictionary as locals (to find the slave class among the classes it
    defines), and ends with ``Py_DECREF(pGlobals)`` on the dictionary it got from
    ``PyModule_GetDict``, a borrowed reference. Each instantiation so drops one reference
    the module owns. A script that defines functions or classes hides this (they hold
    references to the dictionary, and ``findClass`` never frees what the second execution
    defined: it leaks the list of each class's ``__mro__``); a script that only imports its
    class, as ours do so that nothing is defined per instantiation, would have its module
    dictionary freed under the live module (a crash). Only the second execution
    (``locals()`` is not ``globals()``) gives one reference (:func:`_donate_references`);
    the import itself and pythonfmu's builder execute the script with one namespace and give
    none. Returns whether it gave one.
    """
    if local_namespace is namespace:
        return False
    _donate_references((namespace,))
    return True
