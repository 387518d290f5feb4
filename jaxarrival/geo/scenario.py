"""The scenario's two end points in the runway frame, from the ``scenario`` settings.

The paper's scenario gives each end in the runway frame (docs/model.md section 1); a runway
scenario places them from the runway it reads (:mod:`jaxarrival.geo`). The model
(:func:`jaxarrival.model.build_model`) and the config checks both take the end points from here
(geometry only: no model, so that the config may use it).
"""

from __future__ import annotations

import dataclasses
from typing import Any, NamedTuple, Optional

from jaxarrival.errors import InputError, require
from jaxarrival.geo.approach import glide_slope_intercept_x_m
from jaxarrival.geo.frame import compass_word
from jaxarrival.geo.runway import runway_frame_from_config
from jaxarrival.parsing import is_finite_number
from jaxarrival.units import FT_TO_M, NM_TO_M


class EndPoint(NamedTuple):
    """One end of the arrival in the runway frame, as the model takes it."""

    x_m: float
    y_m: float
    h_ft: float   # above the threshold
    v_kt: Optional[float]  # None: the final point at the aircraft's approach speed (ANP)
    setting: dict  # {"x": ..., "y": ..., "h": ...}: the setting that placed each coordinate


class ScenarioEnds(NamedTuple):
    initial: EndPoint
    final: EndPoint
    frame: Any  # jaxarrival.geo.RunwayFrame of a runway scenario, None for a runway-frame one


_FRAME_KEYS = ("x_m", "y_m", "h_ft")
_RUNWAY_INITIAL_KEYS = ("bearing_deg", "angle_off_centreline_deg", "distance_nm", "latitude_deg", "longitude_deg",
                        "h_ft", "altitude_ft")
_RUNWAY_FINAL_KEYS = ("glide_path_deg", "threshold_crossing_height_ft", "intercept_height_ft")


def _set_keys(pt, keys) -> list[str]:
    return [k for k in keys if getattr(pt, k, None) is not None]


def _finite(pt, key: str, where: str) -> float:
    v = getattr(pt, key, None)
    if v is None:
        raise InputError(f"{where}.{key}: missing value")
    require(is_finite_number(v), f"{where}.{key}", v, "must be finite")
    return float(v)


def scenario_end_points(sc, *, reverse_course: bool = False) -> ScenarioEnds:
    """The two end points of a scenario in the runway frame.

    A runway-frame scenario (no ``scenario.runway``, the paper's) gives x_m, y_m, h_ft and v_kt
    of each end. A runway scenario (``conf/scenario/runway.yaml``) places them from the runway
    (:mod:`jaxarrival.geo`): the initial point at ``distance_nm`` from the threshold in the
    direction ``angle_off_centreline_deg`` (degrees clockwise, seen from above, from the extended
    centreline on the route's side: an arrival's approach side, the landing aircraft's left
    positive; a departure's climb-out side) or the true ``bearing_deg``, or at a fix
    ``latitude_deg``, ``longitude_deg``; its height ``h_ft`` above the threshold or
    ``altitude_ft`` above mean sea level; the final point at the glide-slope intercept (``glide_path_deg``,
    ``threshold_crossing_height_ft``, ``intercept_height_ft`` above the threshold).

    ``reverse_course``: a runway scenario's frame is turned round (x along the reverse of the
    runway's heading), as a departure from that runway end takes it (its climb-out toward -x,
    as in the paper's frame).

    Raises:
        InputError: a missing, extra or bad setting (one line naming it).
    """
    for end in ("initial", "final"):
        pt = getattr(sc, end)
        if end == "final" and pt.v_kt is None:
            continue  # the aircraft's approach speed (an ANP type; check_model_config)
        require(is_finite_number(pt.v_kt), f"scenario.{end}.v_kt", pt.v_kt, "must be finite")
        require(pt.v_kt > 0, f"scenario.{end}.v_kt", pt.v_kt, "must be positive")
    if sc.runway is None:
        ends = []
        for end in ("initial", "final"):
            pt = getattr(sc, end)
            extra = [k for k in _set_keys(pt, _RUNWAY_INITIAL_KEYS + _RUNWAY_FINAL_KEYS) if k not in _FRAME_KEYS]
            if extra:
                raise InputError(f"scenario.{end}.{extra[0]}: only a runway scenario uses it "
                                 "(set scenario.runway, e.g. scenario=runway)")
            x, y, h = (_finite(pt, k, f"scenario.{end}") for k in _FRAME_KEYS)
            ends.append(EndPoint(x, y, h, None if pt.v_kt is None else float(pt.v_kt),
                                 {"x": f"scenario.{end}.x_m", "y": f"scenario.{end}.y_m",
                                  "h": f"scenario.{end}.h_ft"}))
        return ScenarioEnds(ends[0], ends[1], None)

    frame = runway_frame_from_config(sc.runway)
    if reverse_course:
        frame = dataclasses.replace(frame, course_true_deg=frame.course_true_deg + 180.0, reversed=True)
    elevation_ft = frame.elevation_m / FT_TO_M
    ini, fin = sc.initial, sc.final
    for end, pt, allowed in (("initial", ini, _RUNWAY_INITIAL_KEYS), ("final", fin, _RUNWAY_FINAL_KEYS)):
        extra = [k for k in _set_keys(pt, _FRAME_KEYS + _RUNWAY_INITIAL_KEYS + _RUNWAY_FINAL_KEYS)
                 if k not in allowed]
        if extra:
            raise InputError(f"scenario.{end}.{extra[0]}: a runway scenario places its {end} point with "
                             f"{', '.join(allowed)} (not {extra[0]})")
    by_bearing = _set_keys(ini, ("bearing_deg", "angle_off_centreline_deg"))
    by_fix = _set_keys(ini, ("latitude_deg", "longitude_deg"))
    if len(by_bearing) > 1:
        raise InputError("scenario.initial.bearing_deg: give the start's direction as a true bearing or as "
                         "angle_off_centreline_deg, not both (set the other to null)")
    if by_bearing and by_fix:
        raise InputError(f"scenario.initial.{by_fix[0]}: give the start point by {by_bearing[0]} and distance_nm "
                         f"or by latitude_deg and longitude_deg, not both (set scenario.initial.{by_bearing[0]}=null "
                         "scenario.initial.distance_nm=null)")
    if by_fix:
        lat, lon = _finite(ini, "latitude_deg", "scenario.initial"), _finite(ini, "longitude_deg", "scenario.initial")
        require(-90 < lat < 90, "scenario.initial.latitude_deg", lat, "must be in (-90, 90)")
        require(-180 <= lon <= 180, "scenario.initial.longitude_deg", lon, "must be in [-180, 180]")
        x, y = (float(v) for v in frame.from_lonlat(lon, lat))
        named = {"x": "scenario.initial.longitude_deg", "y": "scenario.initial.latitude_deg"}
    else:
        if not by_bearing:
            raise InputError("scenario.initial.angle_off_centreline_deg: missing value (a runway scenario's start "
                             "point: angle_off_centreline_deg or a true bearing_deg, and distance_nm from the "
                             "threshold; or latitude_deg and longitude_deg)")
        key = by_bearing[0]
        bearing = _finite(ini, key, "scenario.initial")
        if key == "angle_off_centreline_deg":  # clockwise from the extended centreline, the route's side
            require(-180.0 < bearing < 180.0, "scenario.initial.angle_off_centreline_deg", bearing,
                    "must be in (-180, 180) (degrees clockwise from the extended centreline)")
            # (the reverse course first: 270 + 180 -> 90, + 11.7 -> 101.7 exactly, as a bearing_deg of
            # 101.7 gives it, so that the same start gives the same numbers to the last bit)
            bearing = ((frame.course_true_deg + 180.0) % 360.0 + bearing) % 360.0
        distance = _finite(ini, "distance_nm", "scenario.initial")
        require(distance > 0, "scenario.initial.distance_nm", distance, "must be positive")
        x, y = frame.bearing_distance(bearing, distance * NM_TO_M)
        named = {"x": "scenario.initial.distance_nm", "y": f"scenario.initial.{key}"}
    heights = _set_keys(ini, ("h_ft", "altitude_ft"))
    if len(heights) != 1:
        raise InputError("scenario.initial.h_ft: give the start's height above the threshold (h_ft) or its "
                         "altitude above mean sea level (altitude_ft), " + ("not both (set the other to null)"
                                                                           if heights else "one of them"))
    height = _finite(ini, heights[0], "scenario.initial")
    named["h"] = f"scenario.initial.{heights[0]}"
    initial = EndPoint(x, y, height if heights[0] == "h_ft" else height - elevation_ft, float(ini.v_kt), named)
    gp, tch, hi = (_finite(fin, k, "scenario.final") for k in _RUNWAY_FINAL_KEYS)
    x_f = glide_slope_intercept_x_m(gp, tch, hi)
    final = EndPoint(x_f, 0.0, hi, None if fin.v_kt is None else float(fin.v_kt),
                     {"x": "scenario.final.intercept_height_ft", "y": "scenario.final.intercept_height_ft",
                      "h": "scenario.final.intercept_height_ft"})
    return ScenarioEnds(initial, final, frame)




def place_words(frame, x_m: float, y_m: float) -> str:
    """Where a runway-frame point lies, in the runway's terms: '8.9 km beyond the threshold and
    1.1 km left of the extended centreline of EHAM 18R'."""
    along = "before" if x_m < 0 else "beyond"
    side = "left" if y_m > 0 else "right"
    return (f"{abs(x_m) / 1000:.1f} km {along} the threshold and {abs(y_m) / 1000:.1f} km {side} of the "
            f"extended centreline of {frame.name}")


def check_end_in_box(end: str, pt: EndPoint, box, frame, sc_end, what: str = "point") -> None:
    """A runway scenario's end point inside the search box, or one line in the runway's terms.

    Args:
        end: 'initial' or 'final'. pt: the :class:`EndPoint`. box: ``parameterization.box``.
        frame: the (possibly reversed) :class:`jaxarrival.geo.RunwayFrame`.
        sc_end: ``scenario.<end>`` (the value named in the message).
        what: the point's name in the message ('point', 'exit').

    Raises:
        InputError: naming the setting that placed the point, where it fell (before or beyond the
            threshold, left or right of the extended centreline), the box's bound it crosses, and
            the direction the route's side of the runway faces.
    """
    for ax, val in (("x", pt.x_m), ("y", pt.y_m), ("h", pt.h_ft * FT_TO_M)):
        lo, hi = getattr(box, f"{ax}_min_m"), getattr(box, f"{ax}_max_m")
        if lo <= val <= hi:
            continue
        key = pt.setting[ax]
        bound = f"{ax}_min_m" if val < lo else f"{ax}_max_m"
        limit = lo if val < lo else hi
        if ax == "h":
            where = (f"{pt.h_ft:.0f} ft above the threshold of {frame.name} (elevation "
                     f"{frame.elevation_m / FT_TO_M:.0f} ft)")
            reach = f"the box's {'floor' if val < lo else 'top'} is {limit / FT_TO_M:.0f} ft above it"
        else:
            where = place_words(frame, pt.x_m, pt.y_m)
            if ax == "x":
                reach = f"the box reaches {abs(limit) / 1000:.1f} km {'before' if limit < 0 else 'beyond'} the threshold"
            else:
                reach = f"the box reaches {abs(limit) / 1000:.1f} km {'left' if limit > 0 else 'right'} of it"
        approach = (frame.course_true_deg + 180.0) % 360.0
        hint = "" if ax == "h" else (f"; the extended centreline on the route's side runs {approach:03.0f} "
                                     f"deg true ({compass_word(approach)}) from the threshold")
        if ax != "h" and getattr(sc_end, "bearing_deg", None) is not None:
            hint += ("; bearing_deg is a true bearing: scenario.initial.angle_off_centreline_deg places the "
                    "start relative to this runway (set bearing_deg=null)")
        raise InputError(
            f"{key}: puts the {end} {what} {where}, outside the search box ({reach}: "
            f"parameterization.box.{bound} = {limit}){hint}, "
            f"got {getattr(sc_end, key.rsplit('.', 1)[1])!r}")


def runway_report(frame, end_points_m) -> dict:
    """The runway a run used and where its end points lie on the Earth (result.json ``runway``).

    Args:
        frame: the model's :class:`jaxarrival.geo.RunwayFrame` (a departure's is reversed).
        end_points_m: (3, 2) x, y, h of the initial and final point, runway frame, metres.

    Returns:
        :meth:`RunwayFrame.record` with ``points``: for ``initial`` and ``final`` the latitude,
        longitude, height above the threshold and altitude above MSL (ft), the geodesic distance
        (NM) and true bearing from the threshold and the angle off the extended centreline.
    """
    import pyproj

    rec = frame.record()
    geod = pyproj.Geod(ellps="WGS84")
    points = {}
    for name, col in (("initial", 0), ("final", 1)):
        x, y, h = (float(v) for v in end_points_m[:, col])
        lon, lat = (float(v) for v in frame.to_lonlat(x, y))
        az, _, d = geod.inv(frame.longitude_deg, frame.latitude_deg, lon, lat)
        off = (az - (frame.course_true_deg + 180.0) + 180.0) % 360.0 - 180.0
        points[name] = {"latitude_deg": lat, "longitude_deg": lon, "height_ft": h / FT_TO_M,
                        "altitude_ft": (h + frame.elevation_m) / FT_TO_M, "distance_nm": d / NM_TO_M,
                        "bearing_true_deg": az % 360.0, "angle_off_centreline_deg": off}
    rec["points"] = points
    return rec
