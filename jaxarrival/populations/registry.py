"""The population readers by ``population.kind``: each reader module registers its kinds here.

A kind is one function from a :class:`PopulationRequest` to a :class:`Population` and the
settings it reads; :func:`jaxarrival.populations.load_population` looks the kind up and never
lists the kinds itself, so that a new reader is one module (and one ``conf/population`` file)
that calls :func:`register_reader` when it is imported. The kinds of the shipped readers:
``builtin`` and ``map`` (:mod:`.maps`), ``csv`` (:mod:`.points`), ``points`` (:mod:`.lonlat`),
``raster`` (:mod:`.rasters`).

The helpers below are the checks several kinds share, each with the one-line message the
loader has always given.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any, NamedTuple

from jaxarrival.errors import InputError
from jaxarrival.limits import Limits
from jaxarrival.populations.base import MISSING, Population

GEOMETRY_KEYS: tuple[str, ...] = ("x_min_m", "y_max_m", "cell_dx_m", "cell_dy_m", "symbols")
"""The settings of a character map's geometry (:func:`jaxarrival.populations.read_map_text`)."""

RUNWAY_KEYS: tuple[str, ...] = ("threshold_x_m", "threshold_y_m", "runway_heading_deg")
"""The settings that place a raster in map coordinates (:func:`jaxarrival.populations.read_raster`)."""

COMMON_KEYS: tuple[str, ...] = ("kind", "margin_m", "clip_box")
"""Settings of every kind (``margin_m``: the coverage check's, not a reader's)."""


class PopulationRequest(NamedTuple):
    """A ``population`` config, split up for its reader (unset values left out or None)."""

    kind: str
    settings: dict[str, Any]   # every setting as given (``???``: unset)
    path: Any                  # population.path, None when unset
    geometry: dict[str, Any]   # the GEOMETRY_KEYS that are set, in that order
    runway: dict[str, Any]     # the RUNWAY_KEYS that are set, in that order
    crs: Any                   # population.crs, None when unset
    frame: Any                 # the scenario's jaxarrival.geo.RunwayFrame, None: runway frame
    limits: Limits = Limits()  # the size limits of the files read (config ``limits``)


@dataclass(frozen=True)
class PopulationReader:
    """One kind: its reader and the settings it reads (beyond :data:`COMMON_KEYS`)."""

    read: Callable[[PopulationRequest], Population]
    settings: frozenset[str]


READERS: dict[str, PopulationReader] = {}
"""The registered kinds, by name."""


def register_reader(kind: str, read: Callable[[PopulationRequest], Population],
                    settings: Iterable[str]) -> None:
    """Make ``population.kind: <kind>`` read with ``read``; ``settings``: the keys it reads.

    Raises:
        ValueError: ``kind`` is registered already.
    """
    if kind in READERS:
        raise ValueError(f"population kind {kind!r} is registered already")
    READERS[kind] = PopulationReader(read=read, settings=frozenset(settings))


def known_settings() -> frozenset[str]:
    """Every setting some registered kind reads."""
    return frozenset(COMMON_KEYS).union(*(r.settings for r in READERS.values()))


def unset(value: Any) -> bool:
    """Whether a setting is unset (None or omegaconf's ``???``)."""
    return value is None or value == MISSING


def reject_runway(req: PopulationRequest) -> None:
    """InputError when a threshold setting is given to a kind that does not read it."""
    if not req.runway:
        return
    key = next(iter(req.runway))
    users = [kind for kind, reader in READERS.items() if key in reader.settings]
    raise InputError(
        f"population.{key}: {req.runway[key]!r} is set but population.kind is {req.kind!r}; "
        f"only kind {' or '.join(repr(k) for k in users)} uses it"
    )


def require_path(req: PopulationRequest) -> str:
    """``population.path`` as a string, or InputError."""
    if unset(req.path):
        raise InputError(f"population.path: required for kind {req.kind!r} (set population.path=FILE)")
    return str(req.path)


def reject_crs(req: PopulationRequest) -> None:
    """InputError when ``population.crs`` is given to a kind that does not read it."""
    if not unset(req.crs):
        users = " or ".join(repr(kind) for kind, reader in READERS.items() if "crs" in reader.settings)
        raise InputError(f"population.crs: {req.crs!r} is set but population.kind is {req.kind!r}; only kind "
                         f"{users} uses it (a points CSV is WGS 84 latitude/longitude)")
