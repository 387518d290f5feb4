"""The end points of an arrival from a runway: the glide-slope intercept and the start point.

The final point is where the glide path, a straight line at the glide-path angle through the
threshold crossing height over the threshold (ICAO Annex 10 Vol. I 3.1.5: the ILS reference
datum, 15 m / 50 ft), reaches the intercept height: on the extended centreline at
x = -(H_intercept - TCH) / tan(glide path), y = 0, h = H_intercept above the threshold. With
3 deg, 50 ft and 2 000 ft that is 11 341 m, the paper's final point (docs/model.md section 1).
"""

from __future__ import annotations

import math

from jaxarrival.errors import InputError
from jaxarrival.units import FT_TO_M


def glide_slope_intercept_x_m(glide_path_deg: float, threshold_crossing_height_ft: float,
                              intercept_height_ft: float, *, setting: str = "scenario.final") -> float:
    """x (metres, negative: before the threshold) where the glide path reaches the intercept height.

    Args:
        glide_path_deg: glide-path angle, degrees, in (0, 10).
        threshold_crossing_height_ft: height of the glide path over the threshold, feet, >= 0.
        intercept_height_ft: intercept height above the threshold, feet, above the TCH.
    """
    for key, v in (("glide_path_deg", glide_path_deg),
                   ("threshold_crossing_height_ft", threshold_crossing_height_ft),
                   ("intercept_height_ft", intercept_height_ft)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise InputError(f"{setting}.{key}: must be a finite number, got {v!r}")
    if not 0.0 < glide_path_deg < 10.0:
        raise InputError(f"{setting}.glide_path_deg: must be in (0, 10) degrees, got {glide_path_deg!r}")
    if threshold_crossing_height_ft < 0.0:
        raise InputError(f"{setting}.threshold_crossing_height_ft: must be >= 0, got {threshold_crossing_height_ft!r}")
    if not intercept_height_ft > threshold_crossing_height_ft:
        raise InputError(f"{setting}.intercept_height_ft: must be above threshold_crossing_height_ft = "
                         f"{threshold_crossing_height_ft!r}, got {intercept_height_ft!r}")
    rise_m = (intercept_height_ft - threshold_crossing_height_ft) * FT_TO_M
    return -rise_m / math.tan(math.radians(glide_path_deg))
