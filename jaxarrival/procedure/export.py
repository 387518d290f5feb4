"""A procedure's files (docs/procedures.md section 5): ``procedure/`` of a run directory.

- ``waypoints.csv``: one row per fix in flying order: name, the leg that ends there (IF, TF,
  RF), runway-frame x, y (m) and, in a runway scenario, latitude and longitude (WGS 84), the
  course (deg: true in a runway scenario, else from the frame's +x toward +y), the leg's length
  (NM), an RF leg's centre and radius (NM) and turn direction, the altitude constraint (kind,
  lower and upper bound in ft: above mean sea level in a runway scenario, as published; above
  the threshold in the paper's frame) and the speed constraint (kind, kt IAS);
- ``procedure.json``: the summary (legs, deviation, criteria, the re-flown evaluation beside
  the optimum's, the settings) and the same fixes;
- ``trajectory.csv``: the re-flown path's node columns (as a run's ``trajectory.csv``);
- ``procedure.png``: the optimum and the procedure, ground track and profile;
- ``legs.geojson`` (RFC 7946: each leg a LineString, each fix a Point), ``procedure.kml`` and
  ``map.html`` (both routes on the map, needs folium). The paper's frame is no place on Earth:
  these three draw it where ``pbn.paper_frame`` puts it (:func:`paper_frame`, by default its
  threshold at 0 N 0 E, x toward the east), say so in their names, and give each fix's frame
  x, y and altitude above the threshold as ``waypoints.csv`` does.
"""

from __future__ import annotations

import csv
import io
import logging
import math
from pathlib import Path as FsPath
from typing import TYPE_CHECKING

import numpy as np

from jaxarrival.io.atomic import atomic_write_json, atomic_write_text
from jaxarrival.io.report import TRAJECTORY_COLUMNS, trajectory_columns
from jaxarrival.procedure.legs import leg_table, sample
from jaxarrival.units import FT_TO_M, NM_TO_M

if TYPE_CHECKING:
    from jaxarrival.geo.frame import RunwayFrame

DIR = "procedure"
WAYPOINT_COLUMNS = (
    "name", "leg", "x_m", "y_m", "latitude_deg", "longitude_deg", "course_deg", "leg_length_nm",
    "rf_centre_x_m", "rf_centre_y_m", "rf_centre_latitude_deg", "rf_centre_longitude_deg",
    "rf_radius_nm", "turn", "altitude_constraint", "altitude_min_ft", "altitude_max_ft",
    "speed_constraint", "speed_kt",
)


def paper_frame(at) -> RunwayFrame:
    """The paper's frame drawn on the Earth for the geographic files (``pbn.paper_frame``).

    Args:
        at: ``pbn.paper_frame`` (latitude_deg, longitude_deg, course_true_deg).

    Returns:
        A :class:`jaxarrival.geo.RunwayFrame` at elevation 0 (altitudes are heights above the
        threshold) whose name says that it is the paper's frame and where it is drawn.
    """
    from jaxarrival.geo.frame import RunwayFrame
    lat, lon, course = float(at.latitude_deg), float(at.longitude_deg), float(at.course_true_deg)
    return RunwayFrame(latitude_deg=lat, longitude_deg=lon, elevation_m=0.0, course_true_deg=course,
                       name=(f"the paper's runway frame (no place on Earth: drawn at {lat:g}, {lon:g}, "
                             f"x toward {course % 360.0:g} deg true)"),
                       source="pbn.paper_frame")


def _course_deg(course_rad: float, frame) -> float:
    """A course in the runway frame as a true course (runway scenario) or frame degrees."""
    if frame is None:
        return round(math.degrees(course_rad) % 360.0, 3)
    return round((float(frame.course_true_deg) - math.degrees(course_rad)) % 360.0, 3)


def _up(ft, by):
    return None if ft is None else round(ft + by, 1)


def waypoint_rows(proc, frame, place=None) -> list[dict]:
    """The fixes as rows of :data:`WAYPOINT_COLUMNS` (module docstring).

    Args:
        frame: the run's runway frame (true courses, altitudes above mean sea level), or None:
            the paper's frame (frame courses, heights above the threshold).
        place: the frame whose longitudes and latitudes the rows give; None: ``frame``. The
            paper's frame drawn on the Earth (:func:`paper_frame`) for its geographic files.
    """
    place = frame if place is None else place
    path = proc.fit.path
    rows = []
    # altitudes above mean sea level in a runway scenario (as published), else above the threshold
    up_ft = 0.0 if frame is None else float(frame.elevation_m) / FT_TO_M
    for j, f in enumerate(proc.fixes):
        row = dict.fromkeys(WAYPOINT_COLUMNS, "")
        row.update(name=f.name, leg=f.leg, x_m=round(float(f.xy[0]), 2), y_m=round(float(f.xy[1]), 2),
                   course_deg=_course_deg(f.course_rad, frame),
                   leg_length_nm="" if j == 0 else round(float(path.lengths[j - 1]) / NM_TO_M, 4),
                   altitude_constraint=f.alt_kind, altitude_min_ft=_up(f.alt_lo_ft, up_ft),
                   altitude_max_ft=_up(f.alt_hi_ft, up_ft),
                   speed_constraint=f.speed_kind, speed_kt=f.speed_kt)
        if place is not None:
            lon, lat = place.to_lonlat(np.array([f.xy[0]]), np.array([f.xy[1]]))
            row.update(latitude_deg=round(float(lat[0]), 8), longitude_deg=round(float(lon[0]), 8))
        if f.leg == "RF":
            i = (j - 2) // 2  # fixes: IF, TF(A_1), RF(B_1), TF(A_2), RF(B_2), ...
            cx, cy = path.centres[i]
            row.update(rf_centre_x_m=round(float(cx), 2), rf_centre_y_m=round(float(cy), 2),
                       rf_radius_nm=round(float(path.radii[i]) / NM_TO_M, 4),
                       turn="L" if path.turn[i] > 0 else "R")
            if place is not None:
                lon, lat = place.to_lonlat(np.array([cx]), np.array([cy]))
                row.update(rf_centre_latitude_deg=round(float(lat[0]), 8),
                           rf_centre_longitude_deg=round(float(lon[0]), 8))
        rows.append(row)
    return rows


def _csv(rows, columns) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(columns), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in columns})
    return buf.getvalue()


def leg_polylines(path, per_km: float = 2.0) -> list[np.ndarray]:
    """Each leg as an (P, 2) polyline in the runway frame, m (arcs sampled ``per_km``, >= 8)."""
    bounds = leg_table(path)[3]
    out = []
    for a, b in zip(bounds[:-1], bounds[1:]):
        n = max(8, int(math.ceil((b - a) / 1000.0 * per_km)) + 1)
        out.append(sample(path, np.linspace(a, b, n))[0])
    return out


def legs_geojson(proc, frame, *, drawn_only: bool = False) -> dict:
    """legs.geojson: each leg a LineString (lon, lat), each fix a Point with its constraints.

    Args:
        frame: the run's runway frame, or (``drawn_only``) the paper's frame where it is drawn
            (:func:`paper_frame`): the fixes' properties are then those of the paper's frame
            (frame courses, heights above the threshold) and the collection says where it is drawn.
    """
    feats = []
    kinds = ["TF" if i % 2 == 0 else "RF" for i in range(len(proc.fit.path.lengths))]
    for i, (line, kind) in enumerate(zip(leg_polylines(proc.fit.path), kinds)):
        lon, lat = frame.to_lonlat(line[:, 0], line[:, 1])
        feats.append({"type": "Feature", "properties": {"leg": kind, "to": proc.fixes[i + 1].name,
                                                        "length_nm": float(proc.fit.path.lengths[i]) / NM_TO_M},
                      "geometry": {"type": "LineString", "coordinates": [[float(a), float(b)]
                                                                         for a, b in zip(lon, lat)]}})
    for row in waypoint_rows(proc, None if drawn_only else frame, place=frame):
        props = {k: (None if row[k] == "" else row[k]) for k in WAYPOINT_COLUMNS
                 if k not in ("latitude_deg", "longitude_deg")}
        feats.append({"type": "Feature", "properties": props,
                      "geometry": {"type": "Point", "coordinates": [row["longitude_deg"], row["latitude_deg"]]}})
    out = {"type": "FeatureCollection", "features": feats}
    if drawn_only:  # a foreign member (RFC 7946 section 6.1): where the frame was put, and that it was
        out["drawn_frame"] = {"name": frame.name, "latitude_deg": frame.latitude_deg,
                              "longitude_deg": frame.longitude_deg, "x_axis_true_deg": frame.course_true_deg,
                              "setting": frame.source}
    return out


def procedure_kml(proc, frame, *, drawn_only: bool = False) -> str:
    """procedure.kml: the legs clamped to the ground, one placemark per fix (KML 2.2);
    ``drawn_only`` as :func:`legs_geojson`."""
    from xml.sax.saxutils import escape
    parts = []
    for line in leg_polylines(proc.fit.path):
        lon, lat = frame.to_lonlat(line[:, 0], line[:, 1])
        coords = " ".join(f"{a!r},{b!r},0" for a, b in zip(lon.tolist(), lat.tolist()))
        parts.append(f"  <Placemark><styleUrl>#leg</styleUrl><LineString><tessellate>1</tessellate>"
                     f"<coordinates>{coords}</coordinates></LineString></Placemark>\n")
    for row in waypoint_rows(proc, None if drawn_only else frame, place=frame):
        alt = row["altitude_constraint"]
        desc = escape(f"{row['leg']} {alt} {row['altitude_min_ft']}-{row['altitude_max_ft']} ft, "
                      f"{row['speed_constraint']} {row['speed_kt']} kt")
        parts.append(f"  <Placemark><name>{escape(row['name'])}</name><description>{desc}</description>"
                     f"<Point><coordinates>{row['longitude_deg']!r},{row['latitude_deg']!r},0</coordinates>"
                     f"</Point></Placemark>\n")
    return ("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<kml xmlns=\"http://www.opengis.net/kml/2.2\">\n"
            f"<Document>\n  <name>{escape(('procedure in ' if drawn_only else 'procedure to ') + frame.name)}</name>\n"
            "  <Style id=\"leg\"><LineStyle><color>ffff7f00</color><width>3</width></LineStyle></Style>\n"
            + "".join(parts) + "</Document>\n</kml>\n")


def _fmt(v) -> str:
    return "-" if v is None else f"{v:,.0f}".replace(",", " ")


def write_procedure(out_dir, proc, model, *, observers=None, figures: bool = True, map_html: bool = True,
                    paper_at=None) -> list[str]:
    """Write ``out_dir/procedure/`` (module docstring), each file atomically; the names written.

    Args:
        observers: x_m, y_m, residents (N,) for map.html.
        paper_at: ``pbn.paper_frame``: where the paper's frame is drawn in legs.geojson,
            procedure.kml and map.html (None: they are written in a runway scenario only).
    """
    d = FsPath(out_dir) / DIR
    d.mkdir(parents=True, exist_ok=True)
    frame = model.frame
    rows = waypoint_rows(proc, frame)
    atomic_write_text(d / "waypoints.csv", _csv(rows, WAYPOINT_COLUMNS))
    atomic_write_json(d / "procedure.json", {**proc.summary, "fixes": rows})
    cols = trajectory_columns(proc.report, model)
    atomic_write_text(d / "trajectory.csv", _csv(
        [{k: cols[k][i] for k in TRAJECTORY_COLUMNS} for i in range(cols["x_m"].shape[0])], TRAJECTORY_COLUMNS))
    written = ["waypoints.csv", "procedure.json", "trajectory.csv"]
    drawn_only = frame is None
    drawn = paper_frame(paper_at) if drawn_only and paper_at is not None else frame
    if drawn is not None:
        atomic_write_json(d / "legs.geojson", legs_geojson(proc, drawn, drawn_only=drawn_only))
        atomic_write_text(d / "procedure.kml", procedure_kml(proc, drawn, drawn_only=drawn_only))
        written += ["legs.geojson", "procedure.kml"]
        if map_html and observers is not None:
            from jaxarrival.errors import InputError
            from jaxarrival.geo.webmap import make_map
            title = f"optimum and procedure ({proc.summary['legs']} legs)"
            try:
                html = make_map(drawn, [("optimum", trajectory_columns(proc.optimum_report, model)),
                                        ("procedure", cols)], observers,
                                title=title + (f" in {drawn.name}" if drawn_only else ""))
            except InputError as err:  # folium is not installed: the other files need nothing extra
                logging.getLogger("jaxarrival.procedure").warning("procedure/map.html not written: %s", err)
                html = None
            if html is not None:
                atomic_write_text(d / "map.html", html)
                written.append("map.html")
    if figures:
        from jaxarrival.viz.procedure import save_procedure_figure
        s = proc.summary
        title = (f"{s['legs']} legs, deviation {s['deviation_nm']:.3f} NM; awakenings "
                 f"{_fmt(s['procedure']['awakenings'])} re-flown against {_fmt(s['optimum']['awakenings'])}"
                 f"{'' if s['procedure']['feasible'] else ' (re-flown: infeasible)'}")
        save_procedure_figure(d / "procedure.png", trajectory_columns(proc.optimum_report, model), cols,
                              leg_polylines(proc.fit.path), rows, title,
                              None if frame is None else float(frame.elevation_m) / FT_TO_M,
                              frame=frame)
        written.append("procedure.png")
    return [f"{DIR}/{w}" for w in written]
