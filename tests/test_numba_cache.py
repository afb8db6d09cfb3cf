"""The guard that clears numba's caches when a source of the package changed."""

from __future__ import annotations

import os

import pytest

from vofabrik._jit import numba_cache


def make_package(root):
    (root / "sub" / "__pycache__").mkdir(parents=True)
    (root / "__pycache__").mkdir()
    (root / "a.py").write_text("x = 1\n")
    (root / "sub" / "b.py").write_text("y = 2\n")
    caches = [
        root / "__pycache__" / "a.f-1.py311.nbi",
        root / "__pycache__" / "a.f-1.py311.1.nbc",
        root / "sub" / "__pycache__" / "b.g-3.py311.nbi",
    ]
    for f in caches:
        f.write_bytes(b"cache")
    return caches


def test_caches_survive_while_no_source_changes_and_go_when_one_does(tmp_path, monkeypatch):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    caches = make_package(tmp_path)
    stamp = tmp_path / "__pycache__" / "numba-sources.stamp"
    assert numba_cache.guard(tmp_path, stamp)  # no stamp yet: cleared, stamp written
    assert not any(f.exists() for f in caches) and stamp.exists()
    for f in caches:
        f.write_bytes(b"cache")  # compiled again
    assert not numba_cache.guard(tmp_path, stamp)  # nothing changed: kept
    assert all(f.exists() for f in caches)
    b = tmp_path / "sub" / "b.py"
    st = b.stat()
    os.utime(b, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000_000))  # an edit elsewhere
    assert numba_cache.guard(tmp_path, stamp)
    assert not any(f.exists() for f in caches)
    (tmp_path / "c.py").write_text("z = 3\n")  # a new module
    for f in caches:
        f.write_bytes(b"cache")
    assert numba_cache.guard(tmp_path, stamp)
    assert not any(f.exists() for f in caches)
    assert (tmp_path / "a.py").exists()  # sources are never touched


def test_a_moved_cache_folder_is_left_alone(tmp_path, monkeypatch):
    caches = make_package(tmp_path)
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "elsewhere"))
    assert not numba_cache.guard(tmp_path, tmp_path / "__pycache__" / "s.stamp")
    assert all(f.exists() for f in caches)


def test_the_package_stamp_matches_its_sources():
    """``import vofabrik`` ran the guard: the stamp describes the sources as they are now."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        pytest.skip("NUMBA_CACHE_DIR moves the caches: the guard is off")
    assert numba_cache.STAMP.read_text(encoding="utf-8") == numba_cache.fingerprint()
