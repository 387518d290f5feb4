"""The commands keep compiled kernels on disk (jaxarrival.cli.xla_cache): where, that it can be
turned off, that entries are written atomically and a damaged one mends itself, and that a kernel
loaded from the cache computes bit for bit what a freshly compiled one does."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from jaxarrival.cli.xla_cache import (CACHE_ENV, compilation_cache_dir, use_compilation_cache,
                                      write_entries_atomically)

REPO = Path(__file__).resolve().parent.parent
TRAJ = {"x_m": [-57869.0, -45000.0, -30000.0, -20000.0, -11341.0],
        "y_m": [12000.0, 10000.0, 6000.0, 2000.0, 0.0],
        "h_m": [3048.0, 2900.0, 2200.0, 1400.0, 609.6]}


@pytest.mark.parametrize("value, expected", [
    ("/data/xla", "/data/xla"), (" /data/xla ", "/data/xla"),
    ("off", None), ("0", None), ("", None), ("False", None), ("none", None),
])
def test_the_cache_folder_from_the_environment(monkeypatch, value, expected):
    monkeypatch.setenv(CACHE_ENV, value)
    assert compilation_cache_dir() == expected


def test_the_default_folder(monkeypatch, tmp_path):
    """Unset: $XDG_CACHE_HOME/jaxarrival/xla, unless JAX's own JAX_COMPILATION_CACHE_DIR names one."""
    monkeypatch.delenv(CACHE_ENV, raising=False)
    monkeypatch.delenv("JAX_COMPILATION_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert compilation_cache_dir() == str(tmp_path / "jaxarrival" / "xla")
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert compilation_cache_dir() == str(tmp_path / "home" / ".cache" / "jaxarrival" / "xla")
    monkeypatch.setenv("JAX_COMPILATION_CACHE_DIR", str(tmp_path / "jax"))
    assert compilation_cache_dir() is None
    assert not list(tmp_path.iterdir())  # nothing made by asking


def _lru(tmp_path):
    from jax._src.lru_cache import LRUCache
    assert write_entries_atomically()
    return LRUCache(str(tmp_path), max_size=-1)


def test_an_entry_is_written_whole_or_not_at_all(tmp_path, monkeypatch):
    """JAX's cache writes through a temporary renamed into place: a write that fails (a full
    disk) leaves neither a cut entry nor a temporary."""
    cache = _lru(tmp_path)
    cache.put("k1", b"x" * 1000)
    assert cache.get("k1") == b"x" * 1000 and sorted(p.name for p in tmp_path.iterdir()) == ["k1-cache"]
    umask = os.umask(0)
    os.umask(umask)
    assert (tmp_path / "k1-cache").stat().st_mode & 0o777 == 0o666 & ~umask  # as JAX's own entries

    real = os.fdopen

    def full_disk(fd, *args, **kwargs):
        f = real(fd, *args, **kwargs)

        def write(_data):
            raise OSError(28, "No space left on device")
        f.write = write
        return f
    monkeypatch.setattr(os, "fdopen", full_disk)
    with pytest.raises(OSError):
        cache.put("k2", b"y" * 1000)  # JAX catches this and compiles again next time
    assert sorted(p.name for p in tmp_path.iterdir()) == ["k1-cache"]


def test_a_damaged_entry_mends_itself(tmp_path):
    """JAX writes an entry only for a kernel it has just compiled, so one it could not read is
    written again (JAX's own put leaves it, and warns at every start)."""
    cache = _lru(tmp_path)
    cache.put("k", b"good")
    (tmp_path / "k-cache").write_bytes(b"cut")
    cache.put("k", b"good")
    assert cache.get("k") == b"good"


def test_stale_temporaries_are_removed(tmp_path):
    from jaxarrival.cli.xla_cache import STALE_S, TEMPORARY, remove_stale_temporaries
    old, new, other = (tmp_path / f"{TEMPORARY}a.tmp", tmp_path / f"{TEMPORARY}b.tmp", tmp_path / "k-cache")
    for p in (old, new, other):
        p.write_bytes(b"x")
    os.utime(old, (0, 0))
    remove_stale_temporaries(str(tmp_path))
    assert not old.exists() and new.exists() and other.exists()  # a live write is left alone
    assert STALE_S >= 600


def test_a_folder_that_cannot_be_made_means_no_cache(monkeypatch, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv(CACHE_ENV, str(blocker / "xla"))
    assert use_compilation_cache() is None
    monkeypatch.setenv(CACHE_ENV, "off")
    assert use_compilation_cache() is None


def _evaluate(tmp_path: Path, name: str, cache: str | None, *, quiet: bool = True) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("JAX_COMPILATION_CACHE")
           and not k.startswith("JAX_PERSISTENT_CACHE") and k != CACHE_ENV}
    if cache is None:  # the default folder
        env["XDG_CACHE_HOME"] = str(tmp_path / "home-cache")
    else:
        env[CACHE_ENV] = cache
    out = tmp_path / f"{name}.json"
    res = subprocess.run(
        [sys.executable, "-m", "jaxarrival.evaluate", f"trajectory={tmp_path / 'traj.json'}",
         "population=case1", f"output={out}", "parameterization.nodes=41"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    if quiet:
        assert "warning" not in res.stderr.lower(), res.stderr
    report = json.loads(out.read_text())
    assert report["config"].pop("output") == str(out)  # the one setting that differs
    return report


@pytest.mark.slow
def test_kernels_loaded_from_the_cache_compute_the_same_bits(tmp_path):
    """Compiled afresh (no cache), compiled into an empty cache, loaded from it: one report."""
    (tmp_path / "traj.json").write_text(json.dumps(TRAJ))
    cache = tmp_path / "xla"
    plain = _evaluate(tmp_path, "plain", "off")
    assert not cache.exists()
    filled = _evaluate(tmp_path, "filled", str(cache))
    entries = sorted(p.name for p in cache.iterdir())
    assert entries  # the kernels were kept
    loaded = _evaluate(tmp_path, "loaded", str(cache))
    assert sorted(p.name for p in cache.iterdir()) == entries  # all read back, none compiled anew
    assert plain == filled == loaded


@pytest.mark.slow
def test_the_default_folder_is_used_and_mends_a_damaged_entry(tmp_path):
    """Unset: the kernels go to $XDG_CACHE_HOME/jaxarrival/xla. Every entry cut in half (a disk
    fault): the next run computes the same report (JAX warns once and compiles again) and
    writes the entries again, so the run after it reads them all without a word."""
    (tmp_path / "traj.json").write_text(json.dumps(TRAJ))
    folder = tmp_path / "home-cache" / "jaxarrival" / "xla"
    plain = _evaluate(tmp_path, "plain", "off")
    first = _evaluate(tmp_path, "first", None)
    entries = sorted(folder.glob("*-cache"))
    assert entries and not list(folder.glob("*.tmp"))
    for p in entries:
        p.write_bytes(p.read_bytes()[: p.stat().st_size // 2])
    damaged = _evaluate(tmp_path, "damaged", None, quiet=False)
    mended = _evaluate(tmp_path, "mended", None)
    assert plain == first == damaged == mended
    assert all(p.stat().st_size > 0 for p in folder.glob("*-cache"))
