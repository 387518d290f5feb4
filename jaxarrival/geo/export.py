"""A run in geographic coordinates: ``trajectory.geojson``, ``contours.geojson``, ``route.kml``.

GeoJSON is RFC 7946: WGS 84 longitude, latitude (degrees) and, for the route, altitude in metres
above mean sea level (the threshold's elevation plus the runway-frame h); polygons closed, their
outer rings counter-clockwise and holes clockwise (the right-hand rule of RFC 7946 section 3.1.6).
KML is OGC KML 2.2 with ``altitudeMode`` absolute (Google Earth draws the 3-D route). Every
function takes plain arrays (a run's node columns, a grid of levels) and a
:class:`jaxarrival.geo.RunwayFrame`; nothing here knows the model.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any
from xml.sax.saxutils import escape

import contourpy
import numpy as np

from jaxarrival.geo.frame import RunwayFrame

NODE_PROPERTIES: tuple[str, ...] = (
    "t_s", "distance_m", "h_m", "v_i_kt", "v_t_kt", "gamma_deg", "chi_deg", "mu_deg", "alpha_deg",
    "thrust_per_engine_lbf", "configuration",
)
"""The node columns each trajectory point carries (plus ``altitude_m`` and any ``fuel*`` column)."""


def _plain(v: Any) -> Any:
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        v = float(v)
        return v if math.isfinite(v) else None  # JSON has no inf / NaN
    if isinstance(v, np.str_):
        return str(v)
    return v


def node_properties(columns: Mapping[str, np.ndarray]) -> list[str]:
    """The per-node property names present in ``columns``: NODE_PROPERTIES, then fuel columns."""
    names = [c for c in NODE_PROPERTIES if c in columns]
    return names + sorted(c for c in columns if c.startswith("fuel"))


def trajectory_geojson(frame: RunwayFrame, columns: Mapping[str, np.ndarray], *,
                       properties: Mapping[str, Any] | None = None) -> dict:
    """The route as a GeoJSON FeatureCollection.

    Args:
        frame: the runway frame of the run.
        columns: a run's node columns (``trajectory.csv``, :func:`jaxarrival.io.report.trajectory_columns`):
            x_m, y_m, h_m (K,) and any of :data:`NODE_PROPERTIES` and ``fuel*`` columns.
        properties: extra properties of the route feature (awakenings, flight time ...).

    Returns:
        A FeatureCollection: first a 3-D LineString (lon, lat, altitude above MSL in metres)
        whose properties hold the per-node arrays, then one Point feature per node with that
        node's values (a GIS labels points more easily than array properties).
    """
    x, y, h = (np.asarray(columns[k], np.float64) for k in ("x_m", "y_m", "h_m"))
    lon, lat = frame.to_lonlat(x, y)
    alt = h + frame.elevation_m
    coords = [[float(a), float(b), float(c)] for a, b, c in zip(lon, lat, alt)]
    names = node_properties(columns)
    per_node = {k: [_plain(v) for v in np.asarray(columns[k])] for k in names}
    per_node["altitude_m"] = [float(v) for v in alt]
    route_props = {"name": f"arrival to {frame.name}", "runway": frame.name, "nodes": len(coords),
                   **{k: _plain(v) for k, v in (properties or {}).items()}, **per_node}
    features = [{"type": "Feature", "geometry": {"type": "LineString", "coordinates": coords},
                 "properties": route_props}]
    for k, c in enumerate(coords):
        props = {"node": k, **{name: values[k] for name, values in per_node.items()}}
        features.append({"type": "Feature", "geometry": {"type": "Point", "coordinates": c}, "properties": props})
    return {"type": "FeatureCollection", "features": features}


def route_kml(frame: RunwayFrame, columns: Mapping[str, np.ndarray], *, name: str | None = None) -> str:
    """The route as a KML 2.2 document: one 3-D LineString, altitude absolute (MSL), extruded."""
    x, y, h = (np.asarray(columns[k], np.float64) for k in ("x_m", "y_m", "h_m"))
    lon, lat = frame.to_lonlat(x, y)
    alt = h + frame.elevation_m
    coords = " ".join(f"{a!r},{b!r},{c!r}" for a, b, c in zip(lon.tolist(), lat.tolist(), alt.tolist()))
    title = escape(name or f"arrival to {frame.name}")
    return ("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
            "<kml xmlns=\"http://www.opengis.net/kml/2.2\">\n<Document>\n"
            f"  <name>{title}</name>\n"
            "  <Style id=\"route\"><LineStyle><color>ff0000ff</color><width>3</width></LineStyle>"
            "<PolyStyle><color>400000ff</color></PolyStyle></Style>\n"
            f"  <Placemark>\n    <name>{title}</name>\n    <styleUrl>#route</styleUrl>\n"
            "    <LineString>\n      <extrude>1</extrude>\n      <tessellate>0</tessellate>\n"
            "      <altitudeMode>absolute</altitudeMode>\n"
            f"      <coordinates>{coords}</coordinates>\n    </LineString>\n  </Placemark>\n"
            "</Document>\n</kml>\n")


def _ring_area(ring: np.ndarray) -> float:
    """Signed area of a closed ring (shoelace; > 0 counter-clockwise)."""
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.sum(x[:-1] * y[1:] - x[1:] * y[:-1]))


def _oriented(ring: np.ndarray, ccw: bool) -> list[list[float]]:
    ring = np.asarray(ring, np.float64)
    if not np.array_equal(ring[0], ring[-1]):
        ring = np.vstack([ring, ring[:1]])
    if (_ring_area(ring) > 0) != ccw:
        ring = ring[::-1]
    return ring.tolist()


def level_polygons(x_m: np.ndarray, y_m: np.ndarray, level_db: np.ndarray, level: float) -> list[list[np.ndarray]]:
    """The regions of a grid where the level is at least ``level`` (contourpy, filled contours).

    Args:
        x_m: (nx,) grid x, runway frame, metres, increasing.
        y_m: (ny,) grid y, increasing.
        level_db: (ny, nx) levels at the grid points (non-finite: no level there).
        level: the contour level, dB.

    Returns:
        Polygons, each a list of (M, 2) runway-frame rings: the outer ring first, then its holes.
    """
    z = np.where(np.isfinite(level_db), level_db, -np.inf)
    top = float(np.max(z))
    if not top >= level:
        return []
    z = np.where(np.isfinite(z), z, level - 1000.0)
    gen = contourpy.contour_generator(np.asarray(x_m, np.float64), np.asarray(y_m, np.float64), z,
                                      fill_type=contourpy.FillType.OuterOffset)
    points, offsets = gen.filled(float(level), top + 1.0)
    out = []
    for pts, offs in zip(points, offsets):
        out.append([pts[offs[i]:offs[i + 1]] for i in range(len(offs) - 1)])
    return out


def contours_geojson(frame: RunwayFrame, x_m: np.ndarray, y_m: np.ndarray,
                     levels: Mapping[str, tuple[np.ndarray, Sequence[float]]]) -> dict:
    """Noise contours as a GeoJSON FeatureCollection of MultiPolygons.

    Args:
        frame: the runway frame.
        x_m, y_m: (nx,), (ny,) grid of observers, runway frame, metres, increasing.
        levels: {metric: (grid (ny, nx), contour levels)}, e.g. {"sel_db": (sel, [70, 80])}: a
            metric named ``*_db`` in dB, any other a count of events (a night's ``n60``).

    Returns:
        One feature per metric and level, ``properties`` {metric, level_db (a count's: level),
        label}: the area where
        the metric is at least that level (rings as lon/lat, outer counter-clockwise, holes
        clockwise). A level the grid never reaches gives a feature with no polygons (an empty
        MultiPolygon, which RFC 7946 allows).
    """
    features = []
    for metric, (grid, contour_levels) in levels.items():
        for level in contour_levels:
            polygons = []
            for rings in level_polygons(x_m, y_m, grid, float(level)):
                lonlat_rings = []
                for i, ring in enumerate(rings):
                    lon, lat = frame.to_lonlat(ring[:, 0], ring[:, 1])
                    lonlat_rings.append(_oriented(np.column_stack([lon, lat]), ccw=(i == 0)))
                polygons.append(lonlat_rings)
            if metric.endswith("_db"):
                props = {"metric": metric, "level_db": float(level),
                         "label": f"{metric.removesuffix('_db').upper()} {float(level):g} dB"}
            else:  # a count (a night's N-above): the area with at least that many events
                props = {"metric": metric, "level": float(level),
                         "label": f"{metric.upper()} {float(level):g} events"}
            features.append({"type": "Feature", "geometry": {"type": "MultiPolygon", "coordinates": polygons},
                             "properties": props})
    return {"type": "FeatureCollection", "features": features}


def contour_grid(box, step_m: float, margin_m: float = 5000.0):
    """(x (nx,), y (ny,)) metres: the grid of observers the contours come from, over the search
    box and the threshold, plus a margin (``box``: parameterization.box)."""
    x = np.arange(box.x_min_m - margin_m, max(box.x_max_m, 0.0) + margin_m + 0.5 * step_m, step_m)
    y = np.arange(box.y_min_m - margin_m, box.y_max_m + margin_m + 0.5 * step_m, step_m)
    return x, y
