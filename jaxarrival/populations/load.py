"""The population a ``conf/population/*.yaml`` config asks for: the reader of its kind."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from omegaconf import OmegaConf

from jaxarrival.errors import InputError
from jaxarrival.limits import Limits
from jaxarrival.populations.base import Population
from jaxarrival.populations.registry import (
    GEOMETRY_KEYS,
    READERS,
    RUNWAY_KEYS,
    PopulationRequest,
    known_settings,
    unset,
)


# --------------------------------------------------------------------------------------------
# Configuration


def _as_plain_mapping(cfg: Any) -> dict[str, Any]:
    """A plain dict of the config, omegaconf nodes and dataclasses included (``???`` kept)."""
    if type(cfg).__module__.startswith("omegaconf"):
        cfg = OmegaConf.to_container(cfg, resolve=True, throw_on_missing=False)
    elif dataclasses.is_dataclass(cfg) and not isinstance(cfg, type):
        cfg = dataclasses.asdict(cfg)
    if not isinstance(cfg, Mapping):
        raise InputError(f"population: expected a mapping of settings, got {type(cfg).__name__}")
    return dict(cfg)


def load_population(cfg: Any, frame: Any = None, limits: Limits = Limits()) -> Population:
    """The population a ``conf/population/*.yaml`` config asks for.

    Keys: ``kind`` (a registered kind, :mod:`jaxarrival.populations.registry`: ``builtin``,
    ``csv``, ``map``, ``raster`` or ``points``); ``name`` (built-in map name);
    ``path`` (the file for ``csv``, ``map`` and ``raster``); ``x_min_m``, ``y_max_m``,
    ``cell_dx_m``, ``cell_dy_m``, ``symbols`` (map geometry: required for ``map``, the paper's by
    default for ``builtin``, ignored for ``csv`` and ``raster``); ``threshold_x_m``,
    ``threshold_y_m``, ``runway_heading_deg`` (required for ``raster``, see :func:`read_raster`;
    an error for any other kind); ``crs`` (``raster`` in a runway scenario: the raster's
    coordinate system when the file does not say it, see :func:`read_raster_in_frame`);
    ``margin_m`` (used by :func:`warn_if_box_uncovered`, ignored
    here). A relative path is taken from the current working directory; the caller handles
    Hydra's.

    A runway scenario (``frame`` given) places a ``raster`` without threshold settings and the
    ``points`` of a latitude/longitude CSV (:func:`read_lonlat_csv`) with pyproj; the
    runway-frame kinds (``builtin``, ``csv``, ``map``) are read as they are.

    Args:
        cfg: a mapping, an omegaconf DictConfig or a dataclass instance with those keys.
        frame: the scenario's :class:`jaxarrival.geo.RunwayFrame` (``Model.frame``), or None
            for a runway-frame scenario.
        limits: the size limits of the file read (the config's ``limits``, :mod:`jaxarrival.limits`).

    Returns:
        The Population.

    Raises:
        InputError: an unknown key or kind, a missing setting, a path given for a built-in map,
            a file over a size limit, or any error of the reader.
    """
    settings = _as_plain_mapping(cfg)
    known = known_settings()
    unknown = sorted(str(key) for key in settings if key not in known)
    if unknown:
        raise InputError(
            f"population.{unknown[0]}: unknown setting (known: {', '.join(sorted(known))})"
        )
    kind = settings.get("kind")
    reader = READERS.get(kind) if isinstance(kind, str) else None
    if reader is None:
        raise InputError(f"population.kind: unknown kind {kind!r} (known: {', '.join(sorted(READERS))})")
    path, crs = settings.get("path"), settings.get("crs")
    return reader.read(PopulationRequest(
        kind=kind, settings=settings, path=None if unset(path) else path,
        geometry={key: settings[key] for key in GEOMETRY_KEYS if not unset(settings.get(key))},
        runway={key: settings[key] for key in RUNWAY_KEYS if not unset(settings.get(key))},
        crs=None if unset(crs) else crs, frame=frame, limits=limits,
    ))
