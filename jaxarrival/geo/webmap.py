"""``map.html``: the run on a web map (folium / Leaflet), drawn without a network.

Layers, each toggled in the layer control: the population (one circle per observer, shaded by
its residents), the population data's extent (if given), the route coloured by flap
configuration, and the SEL and LAmax contours. A key in the corner says what each colour and
shade means; its numbers are the ones that drew the layers. Leaflet 1.9.4 is inlined from
``jaxarrival/data/leaflet`` (vendored, BSD 2-Clause) in place of folium's CDN links, and the key
is plain HTML, so the page draws offline; only the OpenStreetMap basemap tiles need a network.
folium is an optional extra (``pip install 'jaxarrival[map]'``), imported here only.
"""

from __future__ import annotations

import html
from collections.abc import Mapping, Sequence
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
CONTOUR_FILL_OPACITY = 0.12
POPULATION_COLOUR = "#555555"
POPULATION_KEY_SHADES = 5
"""How many shades the key shows: residents evenly spaced from the least to the most populous
circle drawn."""
EXTENT_COLOUR = "#d62728"
EXTENT_DASH = "8 6"
EXTENT_WORDS = "population data ends here: outside it nobody is counted"
LAYER_NAMES = {"population": "Population", "route": "Route (by flap configuration)",
               "sel_db": "SEL contours", "lamax_db": "LAmax contours", "extent": "Population data extent"}
KEY_ID = "jaxarrival-key"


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


def configuration_colour(index: int) -> str:
    """The route colour of flap configuration ``index`` (0 clean), on the map and in its key."""
    return CONFIGURATION_COLOURS[int(index) % len(CONFIGURATION_COLOURS)]


def population_opacity(residents: float, top: float) -> float:
    """Fill opacity of an observer's circle: in proportion to its residents, 0.75 at ``top`` (the
    most populous observer drawn), 0.15 towards none."""
    return 0.15 + 0.6 * residents / top


def population_key_residents(residents: np.ndarray) -> list[float]:
    """The residents per observer the key shows a shade of: from the least to the most populous
    circle drawn (observers with none are not drawn), ``POPULATION_KEY_SHADES`` evenly spaced."""
    res = np.asarray(residents, np.float64)
    drawn = res[res > 0]
    if not drawn.size:
        return []
    return [float(v) for v in np.unique(np.linspace(drawn.min(), drawn.max(), POPULATION_KEY_SHADES))]


def contour_styles(contours: Mapping | None) -> list[tuple[str, str, list[tuple[dict, float, str]]]]:
    """How the contours are drawn: [(metric, layer name, [(feature, level, colour), ...])], each
    metric's levels from low to high, coloured in that order (``CONTOUR_COLOURS``). A level never
    reached (no polygons) keeps its colour and is not drawn."""
    if contours is None:
        return []
    level = lambda f: f["properties"].get("level_db", f["properties"].get("level"))  # noqa: E731
    metrics = list(dict.fromkeys(f["properties"]["metric"] for f in contours["features"]))
    out = []
    for metric in metrics:
        feats = sorted((f for f in contours["features"] if f["properties"]["metric"] == metric), key=level)
        out.append((metric, LAYER_NAMES.get(metric, f"{metric.upper()} contours"),
                    [(f, float(level(f)), CONTOUR_COLOURS[i % len(CONTOUR_COLOURS)]) for i, f in enumerate(feats)]))
    return out


def _closed_ring(extent_lonlat) -> np.ndarray:
    ring = np.asarray(extent_lonlat, np.float64)
    if ring.ndim != 2 or ring.shape[1] != 2 or len(ring) < 3 or not np.all(np.isfinite(ring)):
        raise InputError(f"extent_lonlat: a ring of at least 3 finite (lon, lat) points, got shape {ring.shape}")
    return ring if np.array_equal(ring[0], ring[-1]) else np.vstack([ring, ring[:1]])


def _count_text(v: float) -> str:
    return f"{v:,.0f}" if abs(v) >= 100 else f"{v:.3g}"


def _swatch(style: str) -> str:
    return f'<span style="display:inline-block;width:22px;margin-right:6px;vertical-align:middle;{style}"></span>'


def _key_html(configurations: Mapping[int, list[str]], n_routes: int, shades: Sequence[tuple[float, float]],
              contours: list, extent: bool, outside_note: str | None) -> str:
    """The key: a fixed box of plain HTML (no script, nothing fetched), each row tagged with the
    value it shows (``data-*``) so that a test reads it back."""
    esc = html.escape
    rows = []
    if outside_note:
        rows.append(f'<div data-key="outside-note" style="margin-bottom:4px;max-width:260px">'
                    f"{esc(outside_note)}</div>")
    if configurations:
        what = "Route" if n_routes == 1 else f"Routes ({n_routes})"
        rows.append(f"<b>{what}, by flap configuration</b>")
        for i, names in sorted(configurations.items()):
            c = configuration_colour(i)
            label = " / ".join(names)
            rows.append(f'<div data-key="configuration" data-index="{i}" data-name="{esc(label)}" '
                        f'data-colour="{c}">{_swatch(f"height:4px;background:{c}")}{esc(label)}</div>')
    rows.append("<b>Population</b>, residents per observer/cell")
    if shades:
        for v, opacity in shades:
            dot = _swatch(f"height:10px;width:10px;margin:0 12px 0 6px;border-radius:50%;"
                          f"background:{POPULATION_COLOUR};opacity:{opacity:.3f}")
            rows.append(f'<div data-key="population" data-residents="{v!r}" data-opacity="{opacity!r}">'
                        f"{dot}{_count_text(v)}</div>")
        rows.append('<div style="color:#666">shade in proportion; none drawn where nobody lives</div>')
    else:
        rows.append('<div style="color:#666">nobody to draw</div>')
    if extent:
        rows.append(f'<div data-key="extent" style="max-width:260px">'
                    f'{_swatch(f"height:0;border-top:2px dashed {EXTENT_COLOUR}")}{EXTENT_WORDS}</div>')
    for metric, name, levels in contours:
        unit = "dB(A)" if metric.endswith("_db") else "events"
        fill = f"{round(255 * CONTOUR_FILL_OPACITY):02x}"  # the layer's fill, as #rrggbbaa
        rows.append(f"<b>{esc(name)}</b>, at least")
        for feat, lv, c in levels:
            box = _swatch(f"height:10px;border:1.5px solid {c};background:{c}{fill}")
            reached = "" if feat["geometry"]["coordinates"] else " (not reached)"
            rows.append(f'<div data-key="contour" data-metric="{esc(metric)}" data-level="{lv!r}" '
                        f'data-colour="{c}">{box}{lv:g} {unit}{reached}</div>')
    return (f'<div id="{KEY_ID}" style="position:fixed;bottom:24px;right:8px;z-index:1000;background:white;'
            'padding:6px 8px;font:12px/1.5 sans-serif;border-radius:4px;max-height:70vh;overflow:auto;'
            'box-shadow:0 1px 4px rgba(0,0,0,0.3)">' + "\n".join(rows) + "</div>")


POPULATION_CIRCLE = {"radius": 3, "weight": 0, "color": POPULATION_COLOUR, "fill": True,
                     "fillColor": POPULATION_COLOUR}
"""Leaflet options of every observer's circle (its fill opacity apart: by its residents)."""


def _population_circles(rows: list):
    """One element that draws a circle per observer (``rows``: [lat, lon, fill opacity,
    residents as shown], degrees), each with its tooltip, from one array in a loop: the same
    ``L.circleMarker`` layers as folium's own, without folium's ~1 ms and ~850 bytes a circle
    (1.8 s and 1.3 MB for a paper map's 1 592, ten times that for a large real population)."""
    import json

    from branca.element import MacroElement  # folium's own dependencies
    from jinja2 import Template

    class PopulationCircles(MacroElement):
        _template = Template("""
            {% macro script(this, kwargs) %}
            (function (group, options, rows) {
                for (var i = 0; i < rows.length; i++) {
                    var r = rows[i];
                    L.circleMarker([r[0], r[1]], Object.assign({}, options, {fillOpacity: r[2]}))
                        .bindTooltip("<div>" + r[3] + " residents</div>", {sticky: true})
                        .addTo(group);
                }
            })({{ this._parent.get_name() }}, {{ this.options }}, {{ this.rows }});
            {% endmacro %}
        """)

        def __init__(self):
            super().__init__()
            self._name = "PopulationCircles"
            self.options = json.dumps(POPULATION_CIRCLE)
            self.rows = json.dumps(rows)

    return PopulationCircles()


def make_map(frame: RunwayFrame, route, observers: Mapping[str, np.ndarray],
             contours: Mapping | None = None, *, title: str = "", extent_lonlat=None,
             outside_note: str | None = None) -> str:
    """The HTML of the map.

    Args:
        frame: the runway frame.
        route: node columns: x_m, y_m, h_m, configuration (names), configuration_index (K,); or
            a list of (label, node columns), one per route of a night (each its own layer).
        observers: x_m, y_m, residents (N,) in the runway frame.
        contours: a GeoJSON FeatureCollection from :func:`jaxarrival.geo.export.contours_geojson`.
        title: shown above the map.
        extent_lonlat: (M, 2) ring of (lon, lat), WGS 84 degrees: where the population data ends,
            drawn dashed in its own layer (closed if it is not); None draws nothing.
        outside_note: one sentence for the key, e.g. how far the route flies outside the data.

    Returns:
        A self-contained HTML page (Leaflet inlined), with a key to the route's colours, the
        population's shades, the extent and the contour levels.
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
    rows = [[la, lo, population_opacity(r, top), f"{r:.0f}"]
            for lo, la, r in zip(lon_o.tolist(), lat_o.tolist(), res.tolist()) if r > 0]
    _population_circles(rows).add_to(pop)
    pop.add_to(m)
    shades = [(v, population_opacity(v, top)) for v in population_key_residents(res)]

    ring = None if extent_lonlat is None else _closed_ring(extent_lonlat)
    if ring is not None:
        extent = folium.FeatureGroup(name=LAYER_NAMES["extent"], show=True)
        folium.PolyLine([[float(la), float(lo)] for lo, la in ring], color=EXTENT_COLOUR, weight=2,
                        dash_array=EXTENT_DASH, opacity=0.9, tooltip=EXTENT_WORDS).add_to(extent)
        extent.add_to(m)

    styles = contour_styles(contours)
    for metric, name, levels in styles:
        group = folium.FeatureGroup(name=name, show=(metric == styles[0][0]))
        for feat, _, colour in levels:
            if not feat["geometry"]["coordinates"]:
                continue
            folium.GeoJson(feat, name=feat["properties"]["label"], tooltip=feat["properties"]["label"],
                           style_function=lambda _f, c=colour: {"color": c, "weight": 1.5, "fillColor": c,
                                                               "fillOpacity": CONTOUR_FILL_OPACITY}).add_to(group)
        group.add_to(m)

    configurations: dict[int, list[str]] = {}  # index -> the names flown with it (a night's types may differ)
    for label, one in routes:
        lon_r, lat_r = frame.to_lonlat(one["x_m"], one["y_m"])
        name = LAYER_NAMES["route"] if label is None else f"{label} (by flap configuration)"
        line = folium.FeatureGroup(name=name, show=True)
        index = np.asarray(one["configuration_index"]).astype(np.int64)
        names = [str(n) for n in np.asarray(one["configuration"])]
        what = "" if label is None else f"{label}: "
        for a, b in _runs(index):
            colour = configuration_colour(index[a])
            flown = configurations.setdefault(int(index[a]), [])
            if names[a] not in flown:
                flown.append(names[a])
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
    m.get_root().html.add_child(folium.Element(
        _key_html(configurations, len(routes), shades, styles, ring is not None, outside_note)))
    js = (LEAFLET_DIR / "leaflet.js").read_text(encoding="utf-8")
    css = (LEAFLET_DIR / "leaflet.css").read_text(encoding="utf-8")
    m.get_root().header.add_child(folium.Element(f"<style>{css}</style>\n<script>{js}</script>"), index=0)
    return m.get_root().render()
