"""Hydra's launcher plugins for sweeps: a missing plugin is one line naming the package."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

from jaxarrival.cli import precheck as precheck_module
from jaxarrival.config import compose_config
from jaxarrival.errors import InputError

REPO = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize("launcher, package", [("ray", "hydra-ray-launcher"),
                                               ("slurm", "hydra-submitit-launcher")])
def test_missing_launcher_plugin_is_one_line(monkeypatch, launcher, package):
    monkeypatch.setattr(precheck_module, "_installed", lambda module: False)
    with pytest.raises(InputError) as err:
        precheck_module.precheck(["-m", f"hydra/launcher={launcher}", "population=baseline,case1"])
    assert str(err.value) == (f"hydra/launcher={launcher} needs {package}, which is not "
                              f"installed (pip install {package})")


@pytest.mark.skipif(importlib.util.find_spec("hydra_plugins.hydra_ray_launcher") is not None,
                    reason="hydra-ray-launcher is installed")
def test_missing_ray_launcher_from_the_command_line(tmp_path):
    res = subprocess.run([sys.executable, "-m", "jaxarrival.optimize", "-m", "hydra/launcher=ray",
                          "population=baseline,case1", f"hydra.sweep.dir={tmp_path}"],
                         cwd=REPO, capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    assert res.stderr.strip().splitlines() == [
        "error: hydra/launcher=ray needs hydra-ray-launcher, which is not installed "
        "(pip install hydra-ray-launcher)"]


def test_ray_launcher_config_composes():
    # conf/hydra/launcher/ray.yaml once listed `defaults: [ray]`, itself: a RecursionError
    cfg = compose_config("config", ["hydra/launcher=ray"], return_hydra_config=True)
    assert cfg.hydra.launcher._target_ == "hydra_plugins.hydra_ray_launcher.ray_launcher.RayLauncher"
    assert cfg.hydra.launcher.ray.init.address is None
