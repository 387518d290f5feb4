"""The commands keep compiled kernels on disk when asked (jaxarrival.cli.common.use_compilation_cache):
where, that it is off unless asked, and that a kernel loaded from the cache computes bit for bit what a
freshly compiled one does."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from jaxarrival.cli.common import CACHE_ENV, compilation_cache_dir, use_compilation_cache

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


def test_no_cache_unless_asked(monkeypatch, tmp_path):
    monkeypatch.delenv(CACHE_ENV, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert compilation_cache_dir() is None and use_compilation_cache() is None
    assert not list(tmp_path.iterdir())


def test_a_folder_that_cannot_be_made_means_no_cache(monkeypatch, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv(CACHE_ENV, str(blocker / "xla"))
    assert use_compilation_cache() is None
    monkeypatch.setenv(CACHE_ENV, "off")
    assert use_compilation_cache() is None


def _evaluate(tmp_path: Path, name: str, cache: str) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("JAX_COMPILATION_CACHE")
           and not k.startswith("JAX_PERSISTENT_CACHE")}
    env[CACHE_ENV] = cache
    out = tmp_path / f"{name}.json"
    res = subprocess.run(
        [sys.executable, "-m", "jaxarrival.evaluate", f"trajectory={tmp_path / 'traj.json'}",
         "population=case1", f"output={out}", "parameterization.nodes=41"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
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
