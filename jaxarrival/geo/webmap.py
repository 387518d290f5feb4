"""``map.html``: the run on a web map (folium / Leaflet), drawn without a network.

Layers, each toggled in the layer control: the population (one circle per observer, shaded by
its residents), the route coloured by flap configuration, and the SEL and LAmax contours. Leaflet
1.9.4 is inlined from ``jaxarrival/data/leaflet`` (vendored, BSD 2-Clause) in place of folium's
CDN links, so the layers draw offline; only the OpenStreetMap basemap tiles need a network.
folium is an optional extra (``pip install 'jaxarrival[map]'``), imported here only.
"""

from __future__ import annotations

import html
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from jaxarrival.errors import InputError
from jaxarrival.geo.frame import RunwayFrame

LEAFLET_DIR = Path(__file__).resolve().parent.parent / "data" / "leaflet"
CONFIGURATION_COLOURS = ("#ff0000", "#ffd700", "#0000ff", "#008000", "#000000",
                         "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22")
"""Route colour of each flap configuration, clean first: the paper's (figures 6-8: red, gold, blue,
green, black), as in the PNG figures (``jaxarrival.viz.style``), then matplotlib's tab colours."""
CONTOUR_COLOURS = ("#fde725", "#5ec962", "#21918c", "#3b528b", "#440154")
LAYER_NAMES = {"population": "Population", "route": "Route (by flap configuration)",
               "sel_db": "SEL contours", "lamax_db": "LAmax contours"}


def _folium():
    try:
        import folium  # optional extra: folium (pip install 'jaxarrival[map]')
    except ImportError:
        raise InputError("map.html needs folium, which is not installed (pip install 'jaxarrival[map]'); "
                         "trajectory.geojson, contours.geojson and route.kml need nothing extra") from None
    return folium


def _runs(index: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) of each run of equal configuration index; runs share their boundary node."""
    cuts = np.flatnonzero(np.diff(index) != 0) + 1
    starts = np.concatenate([[0], cuts])
    stops = np.concatenate([cuts + 1, [len(index)]])
    return [(int(a), int(min(b, len(index)))) for a, b in zip(starts, stops)]


def make_map(frame: RunwayFrame, route, observers: Mapping[str, np.ndarray],
             contours: Mapping | None = None, *, title: str = "") -> str:
    """The HTML of the map.

    Args:
        frame: the runway frame.
        route: node columns: x_m, y_m, h_m, configuration (names), configuration_index (K,); or
            a list of (label, node columns), one per route of a night (each its own layer).
        observers: x_m, y_m, residents (N,) in the runway frame.
        contours: a GeoJSON FeatureCollection from :func:`jaxarrival.geo.export.contours_geojson`.
        title: shown above the map.

    Returns:
        A self-contained HTML page (Leaflet inlined).
    """
    folium = _folium()
    routes = [(None, route)] if isinstance(route, Mapping) else list(route)
    m = folium.Map(location=[frame.latitude_deg, frame.longitude_deg], zoom_start=10, tiles=None,
                   control_scale=True)
    m.default_js, m.default_css = [], []  # Leaflet is inlined below, nothing else is needed
    m.glyphicons_css = ""  # folium >= 1.0 inlines a marker font sheet that fetches from a CDN: no markers here
    folium.TileLayer("OpenStreetMap", name="OpenStreetMap (needs a network)").add_to(m)

    pop = folium.FeatureGroup(name=LAYER_NAMES["population"], show=True)
    res = np.asarray(observers["residents"], np.float64)
    lon_o, lat_o = frame.to_lonlat(observers["x_m"], observers["y_m"])
    top = float(res.max()) if res.size and res.max() > 0 else 1.0
    for lo, la, r in zip(lon_o.tolist(), lat_o.tolist(), res.tolist()):
        if r <= 0:
            continue
        folium.CircleMarker([la, lo], radius=3, weight=0, color="#555555", fill=True, fill_color="#555555",
                            fill_opacity=0.15 + 0.6 * r / top, tooltip=f"{r:.0f} residents").add_to(pop)
    pop.add_to(m)

    if contours is not None:
        metrics = list(dict.fromkeys(f["properties"]["metric"] for f in contours["features"]))
        for metric in metrics:
            feats = [f for f in contours["features"] if f["properties"]["metric"] == metric]
            group = folium.FeatureGroup(name=LAYER_NAMES.get(metric, f"{metric.upper()} contours"),
                                        show=(metric == metrics[0]))
            level = lambda f: f["properties"].get("level_db", f["properties"].get("level"))  # noqa: E731
            for i, feat in enumerate(sorted(feats, key=level)):
                if not feat["geometry"]["coordinates"]:
                    continue
                colour = CONTOUR_COLOURS[i % len(CONTOUR_COLOURS)]
                folium.GeoJson(feat, name=feat["properties"]["label"], tooltip=feat["properties"]["label"],
                               style_function=lambda _f, c=colour: {"color": c, "weight": 1.5, "fillColor": c,
                                                                   "fillOpacity": 0.12}).add_to(group)
            group.add_to(m)

    for label, one in routes:
        lon_r, lat_r = frame.to_lonlat(one["x_m"], one["y_m"])
        name = LAYER_NAMES["route"] if label is None else f"{label} (by flap configuration)"
        line = folium.FeatureGroup(name=name, show=True)
        index = np.asarray(one["configuration_index"]).astype(np.int64)
        names = [str(n) for n in np.asarray(one["configuration"])]
        what = "" if label is None else f"{label}: "
        for a, b in _runs(index):
            colour = CONFIGURATION_COLOURS[int(index[a]) % len(CONFIGURATION_COLOURS)]
            h0, h1 = float(one["h_m"][a]), float(one["h_m"][b - 1])
            folium.PolyLine(list(zip(lat_r[a:b].tolist(), lon_r[a:b].tolist())), color=colour, weight=4,
                            opacity=0.9, tooltip=f"{what}{names[a]}: {h0:.0f} m to {h1:.0f} m above the "
                                                 "threshold").add_to(line)
        line.add_to(m)
    marks = folium.FeatureGroup(name="Runway threshold", show=True)
    folium.CircleMarker([frame.latitude_deg, frame.longitude_deg], radius=5, color="#444444", fill=True,
                        tooltip=f"threshold {frame.name}").add_to(marks if len(routes) > 1 else line)
    if len(routes) > 1:
        marks.add_to(m)
    folium.LayerControl(collapsed=False).add_to(m)
    lon_r, lat_r = frame.to_lonlat(np.concatenate([np.asarray(r["x_m"], float) for _, r in routes]),
                                   np.concatenate([np.asarray(r["y_m"], float) for _, r in routes]))
    lats = np.concatenate([lat_r, [frame.latitude_deg]])
    lons = np.concatenate([lon_r, [frame.longitude_deg]])
    m.fit_bounds([[float(lats.min()), float(lons.min())], [float(lats.max()), float(lons.max())]],
                 padding=(30, 30))  # the route and the threshold in view
    if title:
        m.get_root().html.add_child(folium.Element(
            f'<div style="position:fixed;top:8px;left:60px;z-index:1000;background:white;padding:4px 8px;'
            f'font:14px sans-serif;border-radius:4px">{html.escape(title)}</div>'))
    js = (LEAFLET_DIR / "leaflet.js").read_text(encoding="utf-8")
    css = (LEAFLET_DIR / "leaflet.css").read_text(encoding="utf-8")
    m.get_root().header.add_child(folium.Element(f"<style>{css}</style>\n<script>{js}</script>"), index=0)
    return m.get_root().render()
