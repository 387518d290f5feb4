"""The wheel works anywhere: built, installed into a new virtual environment, run from a temporary
directory (no checkout on the path, conf/ from the package data)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def wheel_env(tmp_path_factory):
    """(python, bin dir) of a new venv holding the built wheel. Its dependencies come from this
    environment's site-packages through a plain path entry (a .pth line: that folder's own .pth
    files, among them this checkout's editable hook, are not run), so no network is needed."""
    root = tmp_path_factory.mktemp("wheel")
    dist = root / "dist"
    # a copy of the sources: an in-tree build would leave build/ and *.egg-info in the checkout
    src = root / "src"
    shutil.copytree(REPO, src, ignore=shutil.ignore_patterns(
        ".venv", ".git", "build", "dist", "outputs", "multirun", "*.egg-info", "__pycache__",
        ".pytest_cache", ".hypothesis", "results"))
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                    "-q", "-w", str(dist), str(src)], check=True, capture_output=True, timeout=300)
    (wheel,) = dist.glob("jaxarrival-*.whl")
    env_dir = root / "venv"
    venv.EnvBuilder(with_pip=True).create(env_dir)  # ensurepip: offline
    py = env_dir / "bin" / "python"
    site = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          check=True, capture_output=True, text=True).stdout.strip()
    (Path(site) / "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run([str(py), "-m", "pip", "install", "--no-deps", "--no-index", "-q", str(wheel)],
                   check=True, capture_output=True, timeout=300)  # console scripts included
    return py, env_dir / "bin", root


def _env():
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    env["JAXARRIVAL_CPU_DEVICES"] = "1"
    return env


def test_wheel_carries_its_configs(wheel_env):
    py, _, root = wheel_env
    out = subprocess.run([str(py), "-c", "import jaxarrival, pathlib; p = pathlib.Path(jaxarrival.__file__)"
                          ".parent; print(p); print(sorted(x.name for x in (p / 'conf').iterdir()))"],
                         cwd=root, capture_output=True, text=True, check=True, env=_env()).stdout
    where, listing = out.splitlines()
    assert str(root) in where, f"jaxarrival imported from {where}, not the new venv"
    for group in ("aircraft", "optimizer", "population", "config.yaml", "evaluate.yaml"):
        assert group in listing


def test_wheel_console_scripts_run_from_anywhere(wheel_env, tmp_path):
    _, bin_dir, _ = wheel_env
    report = tmp_path / "report.json"
    res = subprocess.run([str(bin_dir / "jaxarrival-evaluate"), f"output={report}",
                          "parameterization.nodes=21"], cwd=tmp_path, capture_output=True, text=True,
                         env=_env(), timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    data = json.loads(report.read_text())
    assert len(data["observers"]) == 1728 and data["awakenings"] > 0
    res = subprocess.run([str(bin_dir / "jaxarrival-optimize"), "optimizer=nonesuch"], cwd=tmp_path,
                         capture_output=True, text=True, env=_env(), timeout=300)
    # the optimiser's console script composes the packaged configs: a bad option is one line
    assert res.returncode == 2 and res.stderr.count("\n") == 1 and "optimizer" in res.stderr
    assert "cmaes" in res.stderr and "small" in res.stderr  # the known options, from the wheel
