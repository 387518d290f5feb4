"""Geography: the runway frame as a local projection, runways from OurAirports, exports.

* ``frame``: :class:`RunwayFrame`, the runway frame of docs/model.md section 1 (origin at the
  threshold, x in the landing direction, y to the left) as an azimuthal equidistant projection
  centred at the threshold (pyproj), turned so that +x is the runway's true course; any
  coordinate system <-> the frame.
* ``runway``: a runway end by its identifier from an OurAirports-format ``runways.csv``, and the
  frame of a ``scenario.runway`` config (either that or the threshold itself).
* ``approach``: the glide-slope intercept (the final point of a runway scenario; the start
  point, by bearing and distance or a fix, is :meth:`RunwayFrame.bearing_distance` /
  :meth:`RunwayFrame.from_lonlat`, placed by :func:`jaxarrival.config.scenario_end_points`).
* ``export``: ``trajectory.geojson``, ``contours.geojson`` and ``route.kml`` from a run's arrays;
  ``webmap``: ``map.html`` (folium, an optional extra; Leaflet inlined from ``data/leaflet``).

The room comes first in the chain (geo -> config -> populations -> model -> ...): it knows
nothing of the model, only of coordinates, and imports no JAX. pyproj (a core dependency) is
imported with the room; folium, for ``map.html`` only, when a map is drawn.
"""

from jaxarrival.geo.frame import RunwayFrame
from jaxarrival.geo.runway import read_runway, runway_frame_from_config

__all__ = ["RunwayFrame", "read_runway", "runway_frame_from_config"]
