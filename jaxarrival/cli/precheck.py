"""Checks of the optimiser's command line before Hydra starts: one line and exit status 2.

Hydra parses the command line (its own argument parser and override grammar); these checks
compose the configuration of every value of every sweep first, so that a typo is one line
rather than a sweep stopped half-way, and they refuse an output directory that cannot be
written, or that another run holds locked, before Hydra writes its ``.hydra/`` files there.
A launcher whose Hydra plugin is not installed is one line that names the package to install.
"""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path

from hydra._internal.utils import get_args_parser  # Hydra's own parser of its command line
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import HydraException
from omegaconf import OmegaConf

from jaxarrival.config import compose_config
from jaxarrival.errors import InputError
from jaxarrival.io import rundir


def parse_command_line(argv: list[str]):
    """(overrides as Hydra parsed them, multirun?) of the optimiser's command line.

    Raises:
        InputError: a command line Hydra's parsers refuse.
    """
    try:
        args = get_args_parser().parse_args(argv)
        return OverridesParser.create().parse_overrides(args.overrides), bool(args.multirun)
    except HydraException as err:
        raise InputError(" ".join(str(err).split())) from None
    except SystemExit:  # argparse has printed its usage line
        raise InputError("the command line: see python -m jaxarrival.optimize --help") from None


def override_lists(overrides) -> list[list[str]]:
    """Override lists that cover every value of every sweep (the others at their first value)."""
    choices = [[f"{ov.get_key_element()}={v}" for v in ov.sweep_string_iterator()] or [None]
               if ov.is_sweep_override() else [ov.input_line] for ov in overrides]
    firsts = [c[0] for c in choices]
    lists = [[o for o in firsts if o is not None]]
    for i, values in enumerate(choices):
        for v in values[1:]:
            lists.append([o for o in firsts[:i] + [v] + firsts[i + 1:] if o is not None])
    return lists


# hydra/launcher=NAME (ours in conf/hydra/launcher/, or the plugins' own) -> (the plugin's module,
# the package that provides it). Without the plugin, Hydra's own message is a missing config
# ("Could not load 'hydra/launcher/submitit_slurm'") or, for ray, a RecursionError.
LAUNCHER_PLUGINS = {
    "parallel": ("hydra_plugins.hydra_joblib_launcher", "hydra-joblib-launcher"),
    "joblib": ("hydra_plugins.hydra_joblib_launcher", "hydra-joblib-launcher"),
    "ray": ("hydra_plugins.hydra_ray_launcher", "hydra-ray-launcher"),
    "ray_aws": ("hydra_plugins.hydra_ray_launcher", "hydra-ray-launcher"),
    "slurm": ("hydra_plugins.hydra_submitit_launcher", "hydra-submitit-launcher"),
    "submitit_slurm": ("hydra_plugins.hydra_submitit_launcher", "hydra-submitit-launcher"),
    "submitit_local": ("hydra_plugins.hydra_submitit_launcher", "hydra-submitit-launcher"),
}


def _installed(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def check_launcher(overrides) -> None:
    """Refuse ``hydra/launcher=NAME`` when the Hydra plugin behind NAME is not installed.

    Raises:
        InputError: ``hydra/launcher=ray needs hydra-ray-launcher, which is not installed
            (pip install hydra-ray-launcher)``.
    """
    for ov in overrides:
        if ov.get_key_element() != "hydra/launcher":
            continue
        names = list(ov.sweep_string_iterator()) if ov.is_sweep_override() else [ov.value()]
        for name in map(str, names):
            module, package = LAUNCHER_PLUGINS.get(name, (None, None))
            if module is not None and not _installed(module):
                raise InputError(f"hydra/launcher={name} needs {package}, which is not installed "
                                 f"(pip install {package})")


def check_output_dir(hydra_cfg, multirun: bool) -> None:
    """Refuse a run (or sweep) directory that cannot be created or written, or (a single run
    into an existing directory) one that another run holds locked.

    Raises:
        InputError: naming the setting (hydra.run.dir / hydra.sweep.dir) and the path.
    """
    key = "hydra.sweep.dir" if multirun else "hydra.run.dir"
    raw = OmegaConf.to_container(hydra_cfg, resolve=False)  # ${hydra:...} needs a running job
    value = str(raw["sweep" if multirun else "run"]["dir"])
    path = Path(value.split("${", 1)[0] or ".")
    if not path.is_absolute():
        path = Path.cwd() / path
    probe = path
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir() or not os.access(probe, os.W_OK | os.X_OK):
        raise InputError(f"{key}: cannot write to {value} ({probe} is not a writable directory)")
    if not multirun and "${" not in value and path.is_dir():
        # another run writing there: refuse before Hydra writes its .hydra/ files and log into it
        with rundir.lock_run_dir(path):
            pass


def precheck(argv: list[str]) -> None:
    """Every check of the command line before Hydra starts.

    Raises:
        InputError: the first problem, in one line.
    """
    overrides, multirun = parse_command_line(argv)
    check_launcher(overrides)
    lists = override_lists(overrides)
    check_output_dir(compose_config("config", lists[0], return_hydra_config=True).hydra, multirun)
    for job in lists[1:]:
        compose_config("config", job)
