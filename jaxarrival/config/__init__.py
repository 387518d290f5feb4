"""Configuration: the schemas, the loader and the value checks.

- :mod:`jaxarrival.config.schemas`: the dataclasses of the groups every run has; each kind's
  own schema (a strategy's, an aircraft kind's) lives beside that kind and registers itself in
  :mod:`jaxarrival.registry`.
- :mod:`jaxarrival.config.compose`: Hydra's compose API + overrides -> a typed, checked config
  (:func:`load_config`), one line for anything wrong.
- :mod:`jaxarrival.config.checks`: the value checks.

Library code takes the typed objects these return, never a DictConfig.
"""

from __future__ import annotations

from typing import Iterator

from jaxarrival.config.checks import (
    anchor_counts,
    check_geo_outputs,
    check_model_config,
    check_objectives_config,
    check_optimizer_config,
    check_shared_settings,
)
from jaxarrival.config.compose import (
    CONF_DIR,
    CONF_MODULE,
    CONF_PATH,
    check_config,
    compose_config,
    config_from_record,
    load_config,
    typed_config,
)
from jaxarrival.config.schemas import (
    EvaluateConfig,
    GeoOutputsCfg,
    ModelConfig,
    OptimizeConfig,
    ParetoCfg,
    PopulationCfg,
    ScenarioCfg,
)
from jaxarrival.registry import GROUPS, kinds

__all__ = [
    "CONF_DIR", "CONF_MODULE", "CONF_PATH", "EvaluateConfig", "GeoOutputsCfg", "ModelConfig",
    "OptimizeConfig", "ParetoCfg", "PopulationCfg", "ScenarioCfg", "anchor_counts",
    "check_config", "check_geo_outputs", "check_model_config", "check_objectives_config",
    "check_optimizer_config", "check_shared_settings", "compose_config", "config_from_record", "load_config", "schemas",
    "typed_config",
]


def schemas() -> Iterator[tuple[str, str, type]]:
    """Every schema a config can be merged into: ``(group, option or kind, dataclass)``.

    The top-level configs first (``("", "config", OptimizeConfig)``, ``("", "evaluate",
    EvaluateConfig)``), then each registered kind of each kind group (``("optimizer", "cmaes",
    CMAESOptimizerCfg)``, ...). The configuration reference of the docs is generated from these.
    """
    yield "", "config", OptimizeConfig
    yield "", "evaluate", EvaluateConfig
    for group in sorted(GROUPS):
        for name, kind in sorted(kinds(group).items()):
            yield group, name, kind.schema
