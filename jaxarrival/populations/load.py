"""The population a ``conf/population/*.yaml`` config asks for: dispatch over the readers."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from omegaconf import OmegaConf

from jaxarrival.errors import InputError
from jaxarrival.populations.base import MISSING, RUNWAY_HELP, Population
from jaxarrival.populations.maps import BUILTIN_MAPS, builtin_map, read_map_file
from jaxarrival.populations.points import read_csv
from jaxarrival.populations.lonlat import read_lonlat_csv
from jaxarrival.populations.rasters import RUNWAY_KEYS, read_raster, read_raster_in_frame

_KINDS: tuple[str, ...] = ("builtin", "csv", "map", "raster", "points")
_GEOMETRY_KEYS: tuple[str, ...] = ("x_min_m", "y_max_m", "cell_dx_m", "cell_dy_m", "symbols")
_CONFIG_KEYS: frozenset[str] = frozenset(
    {"kind", "name", "path", "margin_m", "crs", *_GEOMETRY_KEYS, *RUNWAY_KEYS}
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


def _unset(value: Any) -> bool:
    return value is None or value == MISSING


def load_population(cfg: Any, frame: Any = None) -> Population:
    """The population a ``conf/population/*.yaml`` config asks for.

    Keys: ``kind`` (``builtin``, ``csv``, ``map``, ``raster`` or ``points``); ``name`` (built-in map name);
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

    Returns:
        The Population.

    Raises:
        InputError: an unknown key or kind, a missing setting, a path given for a built-in map,
            or any error of the reader.
    """
    settings = _as_plain_mapping(cfg)
    unknown = sorted(str(key) for key in settings if key not in _CONFIG_KEYS)
    if unknown:
        raise InputError(
            f"population.{unknown[0]}: unknown setting (known: {', '.join(sorted(_CONFIG_KEYS))})"
        )
    kind = settings.get("kind")
    if kind not in _KINDS:
        raise InputError(f"population.kind: unknown kind {kind!r} (known: {', '.join(_KINDS)})")
    path = settings.get("path")
    geometry = {key: settings[key] for key in _GEOMETRY_KEYS if not _unset(settings.get(key))}
    runway = {key: settings[key] for key in RUNWAY_KEYS if not _unset(settings.get(key))}
    if kind != "raster" and runway:
        key = next(iter(runway))
        raise InputError(
            f"population.{key}: {runway[key]!r} is set but population.kind is {kind!r}; "
            "only kind 'raster' uses it"
        )

    if kind == "builtin":
        if not _unset(path):
            raise InputError(
                f"population.path: {path!r} is set but population.kind is 'builtin'; "
                "use population=file (a CSV) or population=map (a map text file)"
            )
        name = settings.get("name")
        if _unset(name):
            raise InputError(
                f"population.name: required for kind 'builtin' (known: {', '.join(BUILTIN_MAPS)})"
            )
        return builtin_map(str(name), **geometry)

    if _unset(path):
        raise InputError(f"population.path: required for kind {kind!r} (set population.path=FILE)")
    crs = settings.get("crs")
    if not _unset(crs) and kind != "raster":
        raise InputError(f"population.crs: {crs!r} is set but population.kind is {kind!r}; only kind "
                         "'raster' uses it (a points CSV is WGS 84 latitude/longitude)")
    if kind == "csv":
        return read_csv(str(path))
    if kind == "points":
        if frame is None:
            raise InputError("population.kind: 'points' (latitude/longitude) needs a runway scenario "
                             "(scenario=runway or scenario=ourairports) to place them")
        return read_lonlat_csv(str(path), frame)
    if kind == "raster" and not runway and frame is not None:
        return read_raster_in_frame(str(path), frame, crs=None if _unset(crs) else crs)
    if kind == "raster" and not _unset(crs):
        raise InputError(f"population.crs: {crs!r} is set with the threshold settings; the runway "
                         "frame from a threshold in map coordinates needs no coordinate system "
                         "(for a reprojection use a runway scenario and leave threshold_* unset)")
    if kind == "raster":
        missing = [key for key in RUNWAY_KEYS if key not in runway]
        if missing:
            raise InputError(
                f"population.{missing[0]}: required for kind 'raster' ({RUNWAY_HELP[missing[0]]}), "
                "unless the scenario is a runway scenario (then the raster is reprojected)"
            )
        return read_raster(str(path), **runway)
    missing = [key for key in _GEOMETRY_KEYS if key not in geometry]
    if missing:
        raise InputError(f"population.{missing[0]}: required for kind 'map'")
    return read_map_file(str(path), **geometry)
