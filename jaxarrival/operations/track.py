"""A given ground track for an ANP default departure profile (docs/departures.md section 5).

Doc 29 flies a procedural profile along a ground track of straight segments joined by circular
arcs (ECAC Doc 29 vol. 2: the profile's distance is measured along the ground track; a turn's
bank angle is a coordinated turn's, tan(phi) = V^2 / (g r), V the speed, r the arc's radius).
Here a track is a list of fly-by waypoints after lift-off, each interior one with the radius of
its arc (:func:`jaxarrival.procedure.legs.make_path`: arcs tangent to both legs, as a PBN RF
leg or a fly-by turn flies them). A waypoint without a radius gets the smallest radius whose
coordinated turn keeps within the departure's bank limit all along its arc (ICAO Doc 8168
PANS-OPS vol. II part III section 2 chapter 1, 1.2.4.2: 15, 20, 25 deg with height; the model's
``constraints.bank_limits``) at the profile's height and true airspeed there, in still air.

Two forms, each read by :func:`read_track`:

* a CSV of waypoints: columns ``x_m``, ``y_m`` (the flight's frame: the paper's, or a runway's,
  a departure's turned round as everywhere) or ``latitude_deg``, ``longitude_deg`` (a runway
  scenario), and optionally ``radius_m`` (empty: the bank limit's);
* a procedure's ``waypoints.csv`` (``python -m jaxarrival.procedure``; it has a ``leg`` column):
  its TF and RF legs become fly-by waypoints (each RF leg's waypoint where the tangents at its
  ends meet) with the RF radii, so a designed procedure can be flown with ICAO_A or ICAO_B.

A traffic file's departure route takes the same as ``track:`` (a file, or a list of mappings
with those keys) beside ``procedure:``.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import NamedTuple

import numpy as np

from jaxarrival.errors import InputError
from jaxarrival.parsing import read_text

POINT_KEYS = ("x_m", "y_m", "latitude_deg", "longitude_deg", "radius_m")
MAX_WAYPOINTS = 200


class GroundTrack(NamedTuple):
    """Fly-by waypoints after lift-off in the flight's frame, with the radius of each interior
    waypoint's turn (NaN: the bank limit's at the profile's height and speed there)."""

    points_m: np.ndarray   # (W, 2) x, y, m; the last is where the track ends
    radii_m: np.ndarray    # (W - 1,) radius of the turn at points_m[:-1], m (NaN: default)
    source: str            # what it was read from, for reports
    last_radius_m: float = math.nan  # the radius given at the last waypoint: an arrival's track
                                     # turns there toward its final point


def _num(text, where: str) -> float:
    if isinstance(text, bool):
        raise InputError(f"{where}: not a number: {text!r}")
    try:
        v = float(text)
    except (TypeError, ValueError):
        raise InputError(f"{where}: not a number: {text!r}") from None
    if not math.isfinite(v):
        raise InputError(f"{where}: must be finite, got {text!r}")
    return v


def track_points(rows: list[dict], where: str, frame) -> GroundTrack:
    """A track from waypoint mappings (keys :data:`POINT_KEYS`; values numbers or text).

    Args:
        rows: the waypoints in flying order.
        where: the file or setting, for messages.
        frame: the flight's runway frame (``model.frame``; None: the paper's frame).
    """
    if not rows:
        raise InputError(f"{where}: a ground track needs at least one waypoint")
    if len(rows) > MAX_WAYPOINTS:
        raise InputError(f"{where}: {len(rows)} waypoints, at most {MAX_WAYPOINTS}")
    pts, radii = [], []
    for i, r in enumerate(rows):
        at = f"{where}: waypoint {i + 1}"
        if not isinstance(r, dict):
            raise InputError(f"{at}: must be a mapping of {', '.join(POINT_KEYS)}")
        unknown = sorted(set(map(str, r)) - set(POINT_KEYS))
        if unknown:
            raise InputError(f"{at}: unknown key {unknown[0]!r} (known: {', '.join(POINT_KEYS)})")
        given = {k: v for k, v in r.items() if v not in (None, "")}
        if {"x_m", "y_m"} <= set(given):
            xy = (_num(given["x_m"], f"{at}.x_m"), _num(given["y_m"], f"{at}.y_m"))
        elif {"latitude_deg", "longitude_deg"} <= set(given):
            if frame is None:
                raise InputError(f"{at}: latitude and longitude need a runway scenario "
                                 "(scenario=runway or ourairports); the paper's frame takes x_m, y_m")
            lat, lon = _num(given["latitude_deg"], f"{at}.latitude_deg"), _num(given["longitude_deg"], f"{at}.longitude_deg")
            if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
                raise InputError(f"{at}: latitude {lat} / longitude {lon} out of range")
            x, y = frame.from_lonlat(np.array([lon]), np.array([lat]))
            xy = (float(np.asarray(x)[0]), float(np.asarray(y)[0]))
        else:
            raise InputError(f"{at}: needs x_m and y_m, or latitude_deg and longitude_deg")
        rad = given.get("radius_m")
        rad = math.nan if rad is None else _num(rad, f"{at}.radius_m")
        if not (math.isnan(rad) or rad > 0):
            raise InputError(f"{at}.radius_m: must be > 0 m, got {rad}")
        pts.append(xy)
        radii.append(rad)
    return GroundTrack(np.asarray(pts, float), np.asarray(radii[:-1], float), where, float(radii[-1]))


def _procedure_waypoints(rows: list[dict], where: str) -> list[dict]:
    """Fly-by waypoints from a procedure's waypoints.csv rows (IF, TF, RF legs): each RF leg's
    waypoint is where the tangents at its ends meet (W = C + r / cos(A/2) u, u the unit vector
    from the centre C to the middle of the arc, A its turn), with its radius."""
    out, prev = [], None
    for i, r in enumerate(rows):
        at = f"{where}: line {i + 2}"
        leg = (r.get("leg") or "").strip().upper()
        x, y = _num(r.get("x_m"), f"{at}, x_m"), _num(r.get("y_m"), f"{at}, y_m")
        if leg == "IF":
            prev = (x, y)
            continue
        if prev is None:
            raise InputError(f"{at}: a procedure's waypoints begin with an IF fix")
        if leg == "TF":
            out.append({"x_m": x, "y_m": y})
        elif leg == "RF":
            cx, cy = _num(r.get("rf_centre_x_m"), f"{at}, rf_centre_x_m"), _num(r.get("rf_centre_y_m"), f"{at}, rf_centre_y_m")
            a, b = np.array(prev) - (cx, cy), np.array((x, y)) - (cx, cy)
            rad = 0.5 * (math.hypot(*a) + math.hypot(*b))
            half = 0.5 * math.acos(max(-1.0, min(1.0, float(a @ b) / max(math.hypot(*a) * math.hypot(*b), 1e-9))))
            mid = a + b
            if rad <= 0 or math.hypot(*mid) == 0 or math.cos(half) < 1e-6:
                raise InputError(f"{at}: an RF leg whose ends and centre make no turn")
            w = np.array((cx, cy)) + rad / math.cos(half) * mid / math.hypot(*mid)
            if out and "radius_m" not in out[-1]:  # the TF leg before ends where the arc begins
                out.pop()
            out.append({"x_m": float(w[0]), "y_m": float(w[1]), "radius_m": rad})
        else:
            raise InputError(f"{at}: leg {leg!r}: a procedure's legs are IF, TF or RF")
        prev = (x, y)
    if out and "radius_m" in out[-1]:  # a procedure ends on a fix: fly to the last RF's end
        out.append({"x_m": prev[0], "y_m": prev[1]})
    return out


def read_track(path: str | Path, frame) -> GroundTrack:
    """Read a ground track CSV (waypoints, or a procedure's waypoints.csv; see the module).

    Raises:
        InputError: a missing or malformed file, a waypoint without a position, a bad radius.
    """
    p = Path(path)
    where = f"track file {path}"
    if not p.is_file():
        raise InputError(f"{where}: no such file")
    text = read_text(p, "track file")
    try:
        rows = list(csv.DictReader(io.StringIO(text)))
    except csv.Error as err:
        raise InputError(f"{where}: damaged, not CSV ({err})") from None
    if not rows:
        raise InputError(f"{where}: no waypoints (expected a header row and one row per waypoint)")
    header = list(rows[0])
    if None in header or any(None in r for r in rows):
        raise InputError(f"{where}: a row has more values than the header")
    if "leg" in header:
        rows = _procedure_waypoints(rows, where)
    else:
        unknown = [h for h in header if h not in POINT_KEYS]
        if unknown:
            raise InputError(f"{where}: unknown column {unknown[0]!r} (known: {', '.join(POINT_KEYS)})")
    return track_points(rows, where, frame)


def track_of(value, where: str, frame) -> GroundTrack:
    """A track from a setting's value: a file path, or a list of waypoint mappings."""
    if isinstance(value, (str, Path)):
        return read_track(value, frame)
    if isinstance(value, list):
        return track_points(value, where, frame)
    raise InputError(f"{where}: a ground track is a CSV file or a list of waypoints, got {type(value).__name__}")


def bank_limit_rad(h_m, constraints):
    """The departure's bank limit (radians) at heights ``h_m`` above the field: PANS-OPS's by
    height (``constraints.bank_limits``), as a route's (:func:`jaxarrival.model.dynamics.violations`)."""
    h = np.asarray(h_m, float)
    out = np.full(h.shape, float(constraints.bank_max_rad))
    if constraints.bank_band_top_m is not None:
        for top, most in zip(constraints.bank_band_top_m[::-1], constraints.bank_band_max_rad[::-1]):
            out = np.where(h < top, float(most), out)
    return out


def track_record(given: GroundTrack, flown: GroundTrack, states) -> dict:
    """A report's account of a track flown: its source, the waypoints flown, each turn's radius
    (given, or the bank limit's) and the largest bank flown (degrees)."""
    mu = np.abs(np.asarray(states.mu_rad, float))
    radii = np.concatenate([given.radii_m, [given.last_radius_m]])[:flown.radii_m.shape[0]]
    return {"source": given.source, "waypoints_m": np.round(flown.points_m, 3).tolist(),
            "turn_radii_m": [float(r) for r in flown.radii_m],
            "turn_radius_given": [bool(np.isfinite(r)) for r in radii],
            "turn_radius_default": "a coordinated turn at the departure's bank limit, at the "
                                   "profile's height and true airspeed there: r = V^2 / (g tan phi)",
            "largest_bank_deg": float(np.degrees(mu.max())) if mu.size else 0.0}
