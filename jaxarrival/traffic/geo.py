"""A night's geographic files in a runway scenario: ``routes.geojson`` (every flight's 3-D path),
``contours.geojson`` (L_night and N-above) and ``map.html`` (all routes on one map)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from jaxarrival.geo.export import contours_geojson, trajectory_geojson
from jaxarrival.io.atomic import atomic_write_json, atomic_write_text
from jaxarrival.io.report import trajectory_columns
from jaxarrival.io.rundir import CONTOURS_GEOJSON, MAP_HTML, MAP_OBSERVERS_MAX
from jaxarrival.traffic.night import convert

ROUTES_GEOJSON = "routes.geojson"


def routes_geojson(rep, flights) -> dict:
    """Every flight as a 3-D LineString (lon, lat, altitude MSL), its per-node values and the
    flight's route, type, movements and numbers as properties."""
    features = []
    for fr, f in zip(rep.flights, flights):  # each flight in its own frame (lon, lat are one)
        one = trajectory_geojson(f.model.frame, trajectory_columns(fr.report, f.model), properties={
            "route": fr.route, "aircraft": fr.aircraft, "movements": fr.count, "source": fr.source,
            "awakenings_per_movement": fr.report.awakenings, "feasible": fr.report.feasible,
            "fuel_kg_per_movement": fr.report.fuel_kg})
        line = one["features"][0]
        line["properties"]["name"] = f"{f.route.operation} {fr.route} ({fr.aircraft}), {f.model.frame.name}"
        features.append(line)
    return {"type": "FeatureCollection", "features": features}


def write_night_geographic(out_dir: Path, frame, rep, flights, pop, grid, typed, result) -> list[str]:
    """Write routes.geojson, contours.geojson and (``geo_outputs.map_html``) map.html."""
    atomic_write_json(out_dir / ROUTES_GEOJSON, routes_geojson(rep, flights))
    gx, gy, metrics = grid
    levels = {"l_night_db": (metrics["l_night_db"], list(typed.night.l_night_levels_db))}
    for name, values in metrics.items():
        if name != "l_night_db":
            levels[name] = (values, list(typed.night.n_above_levels))
    contours = contours_geojson(frame, np.asarray(gx), np.asarray(gy), levels)
    atomic_write_json(out_dir / CONTOURS_GEOJSON, contours)
    written = [ROUTES_GEOJSON, CONTOURS_GEOJSON]
    geo = getattr(typed, "geo_outputs", None)
    if geo is not None and geo.map_html:
        from jaxarrival.geo.webmap import make_map
        res = np.asarray(pop.residents, np.float64)
        keep = np.argsort(-res, kind="stable")[:MAP_OBSERVERS_MAX]
        observers = {"x_m": np.asarray(pop.x_m)[keep], "y_m": np.asarray(pop.y_m)[keep], "residents": res[keep]}
        routes = []
        for fr, f in zip(rep.flights, flights):  # every route in the night's frame
            cols = dict(trajectory_columns(fr.report, f.model))
            cols["x_m"], cols["y_m"] = convert(cols["x_m"], cols["y_m"], f.model.frame, frame)
            routes.append((f"{fr.route} {fr.aircraft} x{fr.count}", cols))
        t = result["night"]
        title = (f"{frame.name}: {t['hsd']:.0f} highly sleep disturbed, {t['awakenings']:.0f} "
                 "expected awakenings")
        from jaxarrival.populations.extent import footprint
        ring = footprint(pop)
        extent = np.column_stack(frame.to_lonlat(ring[:, 0], ring[:, 1]))
        atomic_write_text(out_dir / MAP_HTML, make_map(frame, routes, observers, contours, title=title,
                                                       extent_lonlat=extent))
        written.append(MAP_HTML)
    return written
