"""Whether the population covers the search box with the configured margin (docs/model.md section 10)."""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from typing import Any

from jaxarrival.errors import InputError
from jaxarrival.geo.frame import compass_word
from jaxarrival.populations.base import Population, km, finite_number

_BOX_KEYS: tuple[str, ...] = ("x_min_m", "x_max_m", "y_min_m", "y_max_m")
_SIDES: tuple[str, ...] = ("x_min_m", "x_max_m", "y_min_m", "y_max_m")
_SIDE_WORDS: dict[str, str] = {
    "x_min_m": "before the threshold (the side the approach comes from, x < 0)",
    "x_max_m": "beyond the threshold (past the runway, x > 0)",
    "y_min_m": "right of the extended centreline (as the aircraft lands, y < 0)",
    "y_max_m": "left of the extended centreline (as the aircraft lands, y > 0)",
}
# the side's outward direction in the runway frame, degrees clockwise from the landing course
_SIDE_TURN_DEG: dict[str, float] = {"x_min_m": 180.0, "x_max_m": 0.0, "y_min_m": 90.0, "y_max_m": -90.0}

_SHORTFALL_TOL_M = 1e-6  # below this a shortfall is round-off, not a gap in the map


class CoverageWarning(UserWarning):
    """The population does not cover the search box with the configured margin (docs/model.md §10)."""


# --------------------------------------------------------------------------------------------
# Coverage of the search box


def coverage_shortfall(pop: Population, box: Mapping[str, float], margin_m: float) -> dict[str, float]:
    """How far the search box reaches beyond the population's extent shrunk by a margin.

    docs/model.md section 10: on a map that does not cover the box with room to spare, the
    optimiser flies round the edge of the map, where nobody lives.

    Args:
        pop: the population; its ``extent_m`` is used.
        box: the search box in metres, keys ``x_min_m``, ``x_max_m``, ``y_min_m``, ``y_max_m``
            (other keys, e.g. ``h_min_m``, are ignored).
        margin_m: room to spare on every side, metres, >= 0.

    Returns:
        ``{side: metres}`` for each side of the box, named by its bound (``x_min_m``: before the
        threshold, ``x_max_m``: beyond it, ``y_min_m``: right of the extended centreline,
        ``y_max_m``: left of it, in that order), where the box reaches beyond ``extent`` shrunk
        by ``margin_m``; sides with no shortfall (or one below 1e-6 m, round-off) are left out,
        so ``{}`` means covered.

    Raises:
        InputError: a missing or non-finite box bound, min above max, or a negative margin.
    """
    margin = finite_number(margin_m, "population.margin_m")
    if margin < 0.0:
        raise InputError(f"population.margin_m: must be >= 0, got {margin_m!r}")
    if not isinstance(box, Mapping):
        raise InputError(f"box: expected a mapping with {', '.join(_BOX_KEYS)}, got {type(box).__name__}")
    bounds = {}
    for key in _BOX_KEYS:
        if key not in box:
            raise InputError(f"box.{key}: missing (need {', '.join(_BOX_KEYS)})")
        bounds[key] = finite_number(box[key], f"box.{key}")
    for axis in ("x", "y"):
        if bounds[f"{axis}_min_m"] > bounds[f"{axis}_max_m"]:
            raise InputError(
                f"box.{axis}_min_m: {bounds[f'{axis}_min_m']!r} is above "
                f"box.{axis}_max_m {bounds[f'{axis}_max_m']!r}"
            )
    x_min, x_max, y_min, y_max = pop.extent_m
    reach = {
        "x_min_m": (x_min + margin) - bounds["x_min_m"],
        "x_max_m": bounds["x_max_m"] - (x_max - margin),
        "y_min_m": (y_min + margin) - bounds["y_min_m"],
        "y_max_m": bounds["y_max_m"] - (y_max - margin),
    }
    return {side: float(reach[side]) for side in _SIDES if reach[side] > _SHORTFALL_TOL_M}


def side_words(side: str, frame: Any = None) -> str:
    """A box side in a planner's words: the runway's own terms, and on a real runway (``frame``,
    a :class:`jaxarrival.geo.RunwayFrame`) the compass direction it faces, e.g.
    'before the threshold (the side the approach comes from, x < 0), to the north (003 deg true)'.
    """
    words = _SIDE_WORDS[side]
    if frame is None:
        return words
    bearing = (frame.course_true_deg + _SIDE_TURN_DEG[side]) % 360.0
    return f"{words}, to the {compass_word(bearing)} ({bearing:03.0f} deg true) of {frame.name}"


def warn_if_box_uncovered(pop: Population, box: Mapping[str, float], margin_m: float, frame: Any = None) -> None:
    """Warn (:class:`CoverageWarning`), one warning per side, where the box is not covered.

    The side is named in the runway's terms (before or beyond the threshold, left or right of
    the extended centreline) and, on a real runway, by the compass direction it faces: the
    runway frame's axes point anywhere on the Earth, so "west" of the frame would mislead.

    Args:
        pop: the population.
        box: the search box, as in :func:`coverage_shortfall`.
        margin_m: room to spare on every side, metres.
        frame: the scenario's :class:`jaxarrival.geo.RunwayFrame`, or None (the paper's frame).

    Raises:
        InputError: as :func:`coverage_shortfall`.
    """
    for side, distance_m in coverage_shortfall(pop, box, margin_m).items():
        warnings.warn(
            f"population {pop.name!r} does not cover the search box "
            f"with the {km(float(margin_m))} margin: "
            f"the box (parameterization.box.{side}) reaches {km(distance_m)} beyond the data "
            f"{side_words(side, frame)}; the optimiser may route round the edge of the data, where "
            "nobody is counted (narrow the box or set population.clip_box=true; docs/model.md section 10)",
            CoverageWarning,
            stacklevel=2,
        )
