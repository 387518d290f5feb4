"""Composing: ``conf/`` (package data) + overrides -> a typed config (Hydra parses, we check).

Hydra composes the YAML files of ``conf/`` with the command line's overrides (its compose API,
or ``@hydra.main`` in the optimiser's app); :func:`typed_config` merges the result into the
schemas, choosing each kind group's schema from the registry (:mod:`jaxarrival.registry`), so an
unknown key, a wrong type or a missing value is one line naming the key; the checks
(:mod:`jaxarrival.config.checks`) then look at the values. Library code takes the typed objects,
never a DictConfig.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hydra import compose, initialize_config_module
from hydra.errors import HydraException, MissingConfigException
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from jaxarrival.config.checks import (
    check_geo_outputs,
    check_model_config,
    check_objectives_config,
    check_optimizer_config,
    check_pbn,
)
from jaxarrival.config.schemas import EvaluateConfig, OptimizeConfig
from jaxarrival.errors import InputError
from jaxarrival.registry import GROUPS, lookup


def one_line(err: OmegaConfBaseException, data: Any = None) -> str:
    key = getattr(err, "full_key", None)
    msg = str(err).splitlines()[0] if str(err) else type(err).__name__
    if key and "." not in key and data is not None:
        # inside a list of structured configs OmegaConf names only the last key: find the path
        key = _path_of(data, key, getattr(err, "value", None)) or key
    return f"{key}: {msg}" if key else msg


def _path_of(data: Any, key: str, value: Any, prefix: str = "") -> str | None:
    """The first ``a.b[i].key`` in ``data`` (nested dicts and lists) where ``key`` holds ``value``."""
    items = (data.items() if isinstance(data, dict)
             else enumerate(data) if isinstance(data, list) else ())
    for k, v in items:
        here = f"{prefix}[{k}]" if isinstance(data, list) else (f"{prefix}.{k}" if prefix else str(k))
        if k == key and isinstance(data, dict) and v == value and prefix:
            return here
        found = _path_of(v, key, value, here)
        if found:
            return found
    return None


def typed_config(cfg: DictConfig | dict, schema: type = EvaluateConfig, *, drop=("hydra",)) -> Any:
    """Merge a composed config into its schema and return the dataclass object.

    Raises:
        InputError: unknown key, wrong type or missing value (one line naming the key). Values
            still marked ``???`` that the chosen options do not need (e.g. population.path for a
            built-in map) are left as they are.
    """
    try:
        data = OmegaConf.to_container(cfg, resolve=True) if isinstance(cfg, DictConfig) else dict(cfg)
    except OmegaConfBaseException as err:
        raise InputError(one_line(err)) from None
    for key in drop:
        data.pop(key, None)
    # a path given as ??? for a population kind that needs it is reported by the population reader
    pop = data.get("population")
    if isinstance(pop, dict) and pop.get("path") == "???":
        pop["path"] = None if pop.get("kind") == "builtin" else "???"
    try:
        base = OmegaConf.structured(schema)
        for group in GROUPS.values():  # each kind group: the chosen kind's schema
            section = data.get(group.name)
            if group.name in base and isinstance(section, dict):
                kind = lookup(group.name, section.get(group.key, group.default))
                base[group.name] = OmegaConf.structured(kind.schema)
        merged = OmegaConf.merge(base, data)
        if isinstance(pop, dict) and pop.get("path") == "???":
            raise InputError(f"population.path: required for population kind '{pop.get('kind')}' "
                             "(set population.path=FILE)")
        missing = sorted(OmegaConf.missing_keys(merged))
        if missing:
            raise InputError(f"{missing[0]}: missing value")
        return OmegaConf.to_object(merged)
    except OmegaConfBaseException as err:
        raise InputError(one_line(err, data)) from None


CONF_MODULE = "jaxarrival.conf"
"""The Hydra config groups, shipped inside the package (a wheel works from any directory)."""
CONF_PATH = f"pkg://{CONF_MODULE}"
CONF_DIR = str(Path(__file__).resolve().parent.parent / "conf")
"""The same folder on disk (to list a group's options in an error message)."""


def compose_config(config_name: str, overrides: list[str], *, return_hydra_config: bool = False):
    """Compose ``conf/<config_name>.yaml`` with command-line overrides (Hydra's compose API).

    Also from inside a running Hydra app (the optimiser's, whose GlobalHydra is set): a traffic
    run composes each flight's configuration there.

    Raises:
        InputError: a malformed override, an unknown key or an unknown group option, in one line.
    """
    from hydra.core.global_hydra import GlobalHydra
    try:
        if GlobalHydra.instance().is_initialized():
            return compose(config_name, overrides=overrides, return_hydra_config=return_hydra_config)
        with initialize_config_module(config_module=CONF_MODULE, version_base="1.3"):
            return compose(config_name, overrides=overrides, return_hydra_config=return_hydra_config)
    except MissingConfigException as err:
        raise InputError(_missing_option(err, overrides)) from None
    except (HydraException, OmegaConfBaseException) as err:
        if "Could not find" in str(err):  # an unknown group option (pkg:// search path)
            raise InputError(_missing_option(err, overrides)) from None
        raise InputError(" ".join(str(err).split())) from None


def _missing_option(err, overrides: list[str]) -> str:
    options = list(getattr(err, "options", None) or [])
    group = None
    for ov in overrides:
        key, _, value = ov.partition("=")
        key = key.lstrip("+~")
        if "." not in key and (Path(CONF_DIR) / key).is_dir():
            known = sorted(p.stem for p in (Path(CONF_DIR) / key).glob("*.yaml"))
            if value not in known:
                group, options = key, known
                return f"{group}: unknown option '{value}' (known: {', '.join(options)})"
    return " ".join(str(err).split())


def load_config(config_name: str = "config", overrides=()):
    """Compose ``conf/<config_name>.yaml`` with overrides, type it and check its values.

    The one path from a config name and overrides to a validated config, for the scripts, the
    notebooks and the tests (the Hydra apps get their DictConfig from Hydra and type and check it
    the same way).

    Args:
        config_name: "config" (model and optimiser: :class:`OptimizeConfig`) or "evaluate"
            (the model: :class:`EvaluateConfig`).
        overrides: Hydra overrides (``key=value``, ``group=option``).

    Returns:
        (typed config, resolved plain dict).

    Raises:
        InputError: a bad override, key, type or value, in one line.
    """
    schema = OptimizeConfig if config_name == "config" else EvaluateConfig
    cfg = compose_config(config_name, list(overrides))
    typed = typed_config(cfg, schema)
    check_config(typed)
    return typed, OmegaConf.to_container(cfg, resolve=True)


def config_from_record(saved: dict, schema: type = OptimizeConfig) -> Any:
    """The typed, checked config that a run's record describes: its ``config.json``, or the
    ``config`` of its result.json or of evaluate's report.

    A record states only what the run used (:func:`jaxarrival.io.report.used_settings`): the
    settings it left out (a single-objective run's ``pareto``, a flight's ``night``, a switched-off
    part's details, an ANP aircraft's unused idle settings) take today's defaults, which the run
    did not read; an ANP aircraft's ``noise.npd`` (the table it used, with its source) gives way
    to the default one, which an ANP aircraft does not read either. Settings newer than the record
    (``pbn``, ``night`` of an older run) take their defaults the same way.

    Args:
        saved: the record (a plain dict; ``inputs``, ``runway`` and ``resume`` are left out; not
            changed).
        schema: :class:`OptimizeConfig` or :class:`EvaluateConfig`.

    Raises:
        InputError: a record that is no configuration of this version, in one line.
    """
    import copy

    data = {k: copy.deepcopy(v) for k, v in saved.items() if k not in ("inputs", "runway", "resume")}
    base = OmegaConf.to_container(compose_config("config" if schema is OptimizeConfig else "evaluate", []),
                                  resolve=True)

    def fill(into: dict, defaults: dict) -> None:
        for key, value in defaults.items():
            if key not in into:
                into[key] = copy.deepcopy(value)
            elif isinstance(into[key], dict) and isinstance(value, dict) and into[key] == {"enabled": False}:
                into[key] = {**copy.deepcopy(value), "enabled": False}

    fill(data, {k: v for k, v in base.items() if k not in ("aircraft", "hydra")})
    for group, part in (("constraints", "established"), ("optimizer", "polish")):
        section, default = data.get(group), (base.get(group) or {}).get(part)
        if isinstance(section, dict) and isinstance(default, dict):
            fill(section, {part: default})
    noise = data.get("noise")
    if isinstance(noise, dict) and isinstance(noise.get("npd"), dict) and "source" in noise["npd"]:
        noise["npd"] = copy.deepcopy((base.get("noise") or {}).get("npd"))
    scenario = data.get("scenario")
    if isinstance(scenario, dict) and "final" not in scenario:  # a departure's record: no final
        kind = ["scenario=runway"] if scenario.get("runway") else []  # point (the default one's)
        scenario["final"] = OmegaConf.to_container(compose_config("config", kind).scenario.final, resolve=True)
    typed = typed_config(data, schema)
    check_config(typed)
    return typed


def check_config(typed) -> None:
    """Check every value of a typed config: the model's and, for an optimiser config, the rest.

    Raises:
        InputError: the first bad value, in one line.
    """
    check_model_config(typed)
    if isinstance(typed, OptimizeConfig):
        check_optimizer_config(typed.optimizer, typed)
        check_geo_outputs(typed.geo_outputs)
        check_pbn(typed.pbn)
        check_objectives_config(typed)
