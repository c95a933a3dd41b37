"""Disk cache of the elastic matrix (cold start): once per machine, never wrong.

* a matrix served from disk is bit-identical to a fresh build (any ``E``);
* a damaged, foreign or stale file (truncated, garbage, wrong key, wrong grid, NaN, wrong
  shape/dtype, pickled member) is ignored, rebuilt and overwritten, without an exception;
* concurrent writers and readers of one entry (Dask workers) all get the same bits, and the
  final file is valid; no temporary file is left behind;
* ``DRAINAGE_CACHE_DIR=off`` writes nothing anywhere; an unwritable location falls back to the
  in-process cache; the default location follows the platform conventions.

Every test points ``DRAINAGE_CACHE_DIR`` at its own ``tmp_path`` (the session-wide directory of
``tests/conftest.py`` is never the user's real cache either).
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from drainage_model.physics import elastic_cache as ec
from drainage_model.physics import elastic_disk_cache as dk
from drainage_model.physics.elastic_matrix import DEFAULT_MAX_XI_POINTS, build_influence_matrix
from drainage_model.physics.radial_grid import stretched_grid

R = stretched_grid(1.91e-3, 60, 5e-4).r  # 61 nodes: small, but above MIN_NODES_HALF_SPACE
LAYERED = dict(model="layered", poisson_ratio=0.5, thickness=54e-6)
HALF = dict(model="half_space", poisson_ratio=0.5)


@pytest.fixture
def cache_dir(tmp_path, monkeypatch):
    """A fresh disk cache in ``tmp_path`` and an empty in-process cache."""
    root = tmp_path / "cache"
    monkeypatch.setenv(dk.ENV_VAR, str(root))
    ec.clear_cache()
    yield root / "elastic"
    ec.clear_cache()


def _path(r, model="layered", nu=0.5, delta=54e-6, max_xi=DEFAULT_MAX_XI_POINTS) -> Path:
    return dk.entry_path(dk.disk_cache_dir(), dk.entry_key(r, model, nu, delta, max_xi))


def _fresh(r, E=1.05e6, **kw) -> np.ndarray:
    return build_influence_matrix(r, youngs_modulus=E, **kw)


def _files(root: Path) -> list[Path]:
    return sorted(p for p in root.rglob("*") if p.is_file()) if root.exists() else []


# ------------------------------------------------------------------ bit identity
@pytest.mark.parametrize("kw", [LAYERED, HALF], ids=["layered", "half_space"])
def test_disk_hit_is_bit_identical_to_a_fresh_build(cache_dir, kw):
    cold = ec.cached_influence_matrix(R, youngs_modulus=1.05e6, **kw)
    assert ec.cache_info().disk_writes == 1
    assert [p.name for p in _files(cache_dir)] == [
        _path(R, kw["model"], 0.5, kw.get("thickness")).name]
    ec.clear_cache()  # a new process: the in-process LRU is empty, the disk is warm
    for E in (1.05e6, 3.3e7):
        warm = ec.cached_influence_matrix(R, youngs_modulus=E, **kw)
        assert warm.tobytes() == _fresh(R, E, **kw).tobytes()
    info = ec.cache_info()
    assert (info.disk_hits, info.misses, info.hits, info.disk_writes) == (1, 1, 1, 0)
    assert cold.tobytes() == _fresh(R, **kw).tobytes()
    assert not warm.flags.writeable


def test_entry_holds_its_key_and_grid_and_no_pickle(cache_dir):
    ec.cached_influence_matrix(R, youngs_modulus=1e6, **LAYERED)
    path = _path(R)
    key = dk.entry_key(R, "layered", 0.5, 54e-6, DEFAULT_MAX_XI_POINTS)
    assert path.name == hashlib.sha256(key.encode()).hexdigest() + ".npz"
    with np.load(path, allow_pickle=False) as z:
        assert sorted(z.files) == ["S", "key", "r"]
        assert str(z["key"]) == key and z["r"].tobytes() == R.astype("<f8").tobytes()
        assert z["S"].dtype == np.dtype("<f8") and z["S"].shape == (R.size, R.size)
    for field in ("format=1", "kernel=1", "kernel_source=", "numpy=", "scipy=", "machine=",
                  "cpu=", "model=layered", f"nu={0.5.hex()}", f"delta={54e-6.hex()}",
                  f"max_xi_points={DEFAULT_MAX_XI_POINTS}", f"n={R.size}", "grid="):
        assert field in key


def test_key_separates_every_input():
    r2 = R.copy()
    r2[7] = np.nextafter(r2[7], 1.0)
    keys = {
        dk.entry_key(R, "layered", 0.5, 54e-6, 16384),
        dk.entry_key(r2, "layered", 0.5, 54e-6, 16384),
        dk.entry_key(R, "layered", np.nextafter(0.5, 0.0), 54e-6, 16384),
        dk.entry_key(R, "layered", 0.5, np.nextafter(54e-6, 1.0), 16384),
        dk.entry_key(R, "layered", 0.5, 54e-6, 8192),
        dk.entry_key(R, "half_space", 0.5, None, 16384),
    }
    assert len(keys) == 6
    # the half-space matrix depends on neither nu nor the xi quadrature limit: one entry
    assert (dk.entry_key(R, "half_space", 0.3, None, 1)
            == dk.entry_key(R, "half_space", 0.5, None, 16384))


def test_kernel_version_bump_invalidates(cache_dir, monkeypatch):
    ec.cached_influence_matrix(R, youngs_modulus=1e6, **LAYERED)
    ec.clear_cache()
    try:
        with monkeypatch.context() as mp:
            mp.setattr(dk, "ELASTIC_KERNEL_VERSION", dk.ELASTIC_KERNEL_VERSION + 1)
            dk._environment_key.cache_clear()
            ec.cached_influence_matrix(R, youngs_modulus=1e6, **LAYERED)
            assert ec.cache_info().disk_hits == 0 and len(_files(cache_dir)) == 2
    finally:
        dk._environment_key.cache_clear()


def test_a_smaller_xi_limit_still_refuses(cache_dir):
    """``max_xi_points`` is in the key: a disk entry never bypasses the thin-layer refusal."""
    from drainage_model.scenario.errors import ParameterError

    ec.cached_influence_matrix(R, youngs_modulus=1e6, **LAYERED)
    ec.clear_cache()
    with pytest.raises(ParameterError):
        ec.cached_influence_matrix(R, youngs_modulus=1e6, max_xi_points=32, **LAYERED)


def test_tiny_half_space_grids_skip_the_disk(cache_dir):
    r = np.linspace(0.0, 1e-3, dk.MIN_NODES_HALF_SPACE - 1)
    ec.cached_influence_matrix(r, youngs_modulus=1e6, **HALF)
    assert _files(cache_dir) == []
    ec.cached_influence_matrix(r, youngs_modulus=1e6, **LAYERED)  # layered: always worth it
    assert len(_files(cache_dir)) == 1


# ------------------------------------------------------------------ damaged or foreign files
def _savez(path: Path, **members) -> None:
    with open(path, "wb") as f:
        np.savez(f, **members)


def _good_members():
    S = np.ones((R.size, R.size))  # the right shape and dtype; the corruption is elsewhere
    key = dk.entry_key(R, "layered", 0.5, 54e-6, DEFAULT_MAX_XI_POINTS)
    return dict(S=S, r=R.copy(), key=np.array(key))


def _corrupt(kind: str, path: Path) -> None:
    good = _good_members()
    if kind == "truncated":
        data = path.read_bytes()
        path.write_bytes(data[: len(data) // 2])
    elif kind == "empty":
        path.write_bytes(b"")
    elif kind == "garbage":
        path.write_bytes(np.random.default_rng(0).bytes(5000))
    elif kind == "flipped_payload_byte":  # the zip CRC catches it
        data = bytearray(path.read_bytes())
        data[len(data) // 2] ^= 0x40
        path.write_bytes(bytes(data))
    elif kind == "wrong_key":
        _savez(path, **{**good, "key": np.array(str(good["key"]).replace("kernel=1", "kernel=0"))})
    elif kind == "wrong_grid":
        r = R.copy()
        r[3] = np.nextafter(r[3], 1.0)
        _savez(path, **{**good, "r": r})
    elif kind == "nan":
        S = good["S"].copy()
        S[2, 5] = np.nan
        _savez(path, **{**good, "S": S})
    elif kind == "wrong_shape":
        _savez(path, **{**good, "S": good["S"][:-1]})
    elif kind == "wrong_dtype":
        _savez(path, **{**good, "S": good["S"].astype(np.float32)})
    elif kind == "extra_member":
        _savez(path, **good, extra=np.zeros(1))
    elif kind == "pickled_member":
        _savez(path, **{**good, "key": np.array([str(good["key"])], dtype=object)})
    elif kind == "directory":
        path.unlink()
        path.mkdir()
    else:
        raise AssertionError(kind)


@pytest.mark.parametrize("kind", [
    "truncated", "empty", "garbage", "flipped_payload_byte", "wrong_key", "wrong_grid", "nan",
    "wrong_shape", "wrong_dtype", "extra_member", "pickled_member",
])
def test_bad_entry_is_ignored_rebuilt_and_overwritten(cache_dir, kind, caplog):
    ec.cached_influence_matrix(R, youngs_modulus=1e6, **LAYERED)
    path = _path(R)
    _corrupt(kind, path)
    ec.clear_cache()
    with caplog.at_level("DEBUG", logger=dk.__name__):
        K = ec.cached_influence_matrix(R, youngs_modulus=1e6, **LAYERED)
    assert K.tobytes() == _fresh(R, E=1e6, **LAYERED).tobytes()
    info = ec.cache_info()
    assert (info.disk_hits, info.disk_writes) == (0, 1)
    assert any("ignoring elastic cache entry" in rec.message for rec in caplog.records)
    # overwritten with a valid entry
    S = dk.load_unit_matrix(R, "layered", 0.5, 54e-6, DEFAULT_MAX_XI_POINTS)
    assert S is not None and (S / (1e6 / (1 - 0.25))).tobytes() == K.tobytes()
    assert [p.name for p in _files(cache_dir)] == [path.name]  # no temporary file left


def test_unreadable_entry_path_never_raises(cache_dir):
    ec.cached_influence_matrix(R, youngs_modulus=1e6, **LAYERED)
    _corrupt("directory", _path(R))  # np.load raises IsADirectoryError; os.replace fails too
    ec.clear_cache()
    K = ec.cached_influence_matrix(R, youngs_modulus=1e6, **LAYERED)
    assert K.tobytes() == _fresh(R, E=1e6, **LAYERED).tobytes()
    assert ec.cache_info().disk_writes == 0
    assert not any(p.suffix == ".tmp" for p in cache_dir.iterdir())


# ------------------------------------------------------------------ concurrency
_WORKER = textwrap.dedent("""
    import hashlib, sys, time
    from pathlib import Path
    import numpy as np
    from drainage_model.physics import elastic_cache as ec
    from drainage_model.physics import elastic_disk_cache as dk
    from drainage_model.physics.radial_grid import stretched_grid

    r = stretched_grid(1.91e-3, 60, 5e-4).r
    go = Path(sys.argv[1])
    while not go.exists():  # start together
        time.sleep(0.005)
    K = ec.cached_influence_matrix(r, model="layered", youngs_modulus=1e6, poisson_ratio=0.5,
                                   thickness=54e-6)
    S_bits = dk.load_unit_matrix(r, "layered", 0.5, 54e-6, 16384)
    for _ in range(25):  # hammer the entry: every read must see a complete file
        assert dk.store_unit_matrix(r, "layered", 0.5, 54e-6, 16384, S_bits)
        L = dk.load_unit_matrix(r, "layered", 0.5, 54e-6, 16384)
        assert L is not None and L.tobytes() == S_bits.tobytes()
    print(hashlib.sha256(K.tobytes()).hexdigest())
""")


def test_concurrent_writers_and_readers(cache_dir, tmp_path):
    go = tmp_path / "go"
    env = {**os.environ, dk.ENV_VAR: os.environ[dk.ENV_VAR]}
    procs = [subprocess.Popen([sys.executable, "-c", _WORKER, str(go)], env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(3)]
    go.touch()
    outs = [p.communicate(timeout=300) for p in procs]
    assert [p.returncode for p in procs] == [0, 0, 0], [e for _, e in outs]
    assert all(err == "" for _, err in outs), [e for _, e in outs]
    expected = hashlib.sha256(_fresh(R, E=1e6, **LAYERED).tobytes()).hexdigest()
    assert [o.strip() for o, _ in outs] == [expected] * 3
    assert [p.name for p in _files(cache_dir)] == [_path(R).name]  # valid, and no .tmp left
    S = dk.load_unit_matrix(R, "layered", 0.5, 54e-6, DEFAULT_MAX_XI_POINTS)
    assert S is not None


# ------------------------------------------------------------------ off, unwritable, location
@pytest.mark.parametrize("value", ["off", "OFF", " Off ", "0", "none", "false", "no"])
def test_off_writes_nothing_anywhere(tmp_path, monkeypatch, value):
    monkeypatch.setenv(dk.ENV_VAR, value)
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    monkeypatch.chdir(tmp_path)
    ec.clear_cache()
    try:
        assert dk.disk_cache_dir() is None
        K = ec.cached_influence_matrix(R, youngs_modulus=1e6, **LAYERED)
        assert K.tobytes() == _fresh(R, E=1e6, **LAYERED).tobytes()
        assert ec.cache_info().disk_writes == 0
        assert _files(tmp_path) == []
    finally:
        ec.clear_cache()


def test_unwritable_location_falls_back_to_memory(tmp_path, monkeypatch):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    monkeypatch.setenv(dk.ENV_VAR, str(blocker / "cache"))  # mkdir fails (also as root)
    ec.clear_cache()
    try:
        for _ in range(2):
            K = ec.cached_influence_matrix(R, youngs_modulus=1e6, **LAYERED)
            assert K.tobytes() == _fresh(R, E=1e6, **LAYERED).tobytes()
        info = ec.cache_info()
        assert (info.disk_writes, info.disk_hits, info.misses, info.hits) == (0, 0, 1, 1)
    finally:
        ec.clear_cache()


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() == 0,
                    reason="root ignores directory permissions")
def test_read_only_directory_falls_back_to_memory(cache_dir):
    cache_dir.mkdir(parents=True)
    cache_dir.chmod(0o500)
    try:
        K = ec.cached_influence_matrix(R, youngs_modulus=1e6, **LAYERED)
        assert K.tobytes() == _fresh(R, E=1e6, **LAYERED).tobytes()
        assert ec.cache_info().disk_writes == 0 and list(cache_dir.iterdir()) == []
    finally:
        cache_dir.chmod(0o700)


def test_failed_replace_leaves_no_temporary_file(cache_dir, monkeypatch):
    def refuse(src, dst):
        raise PermissionError(13, "Permission denied", str(dst))

    monkeypatch.setattr(dk.os, "replace", refuse)
    K = ec.cached_influence_matrix(R, youngs_modulus=1e6, **LAYERED)
    assert K.tobytes() == _fresh(R, E=1e6, **LAYERED).tobytes()
    assert ec.cache_info().disk_writes == 0
    assert list(cache_dir.iterdir()) == []


def test_default_locations(tmp_path, monkeypatch):
    monkeypatch.delenv(dk.ENV_VAR, raising=False)
    home = tmp_path / "home"
    monkeypatch.setenv("HOME", str(home))
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert dk.disk_cache_dir() == tmp_path / "xdg" / "drainage-model" / "elastic"
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/ignored")  # XDG: relative values are invalid
    assert dk.disk_cache_dir() == home / ".cache" / "drainage-model" / "elastic"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert dk.disk_cache_dir() == home / ".cache" / "drainage-model" / "elastic"
    monkeypatch.setenv(dk.ENV_VAR, "")  # empty counts as unset
    assert dk.disk_cache_dir() == home / ".cache" / "drainage-model" / "elastic"
    monkeypatch.setattr(sys, "platform", "darwin")
    assert dk.disk_cache_dir() == home / "Library" / "Caches" / "drainage-model" / "elastic"
    monkeypatch.setattr(sys, "platform", "win32")
    monkeypatch.setenv("LOCALAPPDATA", str(tmp_path / "Local"))
    assert dk.disk_cache_dir() == tmp_path / "Local" / "drainage-model" / "elastic"
    monkeypatch.setenv(dk.ENV_VAR, "~/elsewhere")
    assert dk.disk_cache_dir() == home / "elsewhere" / "elastic"
