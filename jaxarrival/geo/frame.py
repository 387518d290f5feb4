"""The runway frame as a local map projection (pyproj): any coordinate system <-> x, y metres.

docs/model.md section 1: origin at the runway threshold, x along the runway in the landing
direction (an arrival flies from x < 0 toward x = 0), y to the left, h up. Here that frame is
PROJ's azimuthal equidistant projection centred at the threshold on the WGS 84 ellipsoid
(``+proj=aeqd +lat_0 +lon_0``), whose easting E and northing N are turned by the runway's true
course psi::

    x =  E sin(psi) + N cos(psi)
    y = -E cos(psi) + N sin(psi)

The azimuthal equidistant projection keeps geodesic distance and azimuth from its centre
exactly, so a point at true bearing b and geodesic distance d from the threshold lies at
x = d cos(b - psi), y = -d sin(b - psi). Distances that do not run through the threshold are
stretched along the circles round it by about 1 + (d / R)^2 / 6 (2.6e-6 at 25 km, 4e-5 at
100 km), far below a census cell. No spherical formula of our own: the geodesy is PROJ's.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pyproj

from jaxarrival.errors import InputError
from jaxarrival.units import FT_TO_M

WGS84_GEOGRAPHIC = "EPSG:4326"  # latitude, longitude in degrees; always_xy: (lon, lat)


@functools.lru_cache(maxsize=64)
def _transformer(src: str, dst: str):
    return pyproj.Transformer.from_crs(pyproj.CRS.from_user_input(src), pyproj.CRS.from_user_input(dst),
                                       always_xy=True)


def crs_string(crs: Any, setting: str) -> str:
    """A coordinate system as PROJ understands it ('EPSG:32631', a WKT, a PROJ string, a pyproj
    or rasterio CRS) -> its WKT, or InputError naming ``setting``."""
    if hasattr(crs, "to_wkt") and not isinstance(crs, pyproj.CRS):
        crs = crs.to_wkt()  # rasterio's CRS
    try:
        return pyproj.CRS.from_user_input(crs).to_wkt()
    except (pyproj.exceptions.CRSError, TypeError, ValueError) as err:
        raise InputError(f"{setting}: not a coordinate system PROJ knows ({crs!r}: {str(err).splitlines()[0]})") from None


_COMPASS: tuple[str, ...] = ("north", "north-east", "east", "south-east", "south", "south-west", "west",
                             "north-west")


def compass_word(bearing_true_deg: float) -> str:
    """The nearest of the eight compass points of a true bearing: 'north', 'north-east', ..."""
    return _COMPASS[int(((float(bearing_true_deg) % 360.0) + 22.5) // 45.0) % 8]


@dataclass(frozen=True)
class RunwayFrame:
    """A runway threshold and its true course: the runway frame on the Earth.

    Attributes:
        latitude_deg, longitude_deg: the threshold, WGS 84 degrees.
        elevation_m: the threshold's elevation above mean sea level, metres (h = 0 there).
        course_true_deg: the landing direction, degrees clockwise from true north, in [0, 360).
        name: for messages and map labels (e.g. 'EGLL 27L').
        airport, ident: the OurAirports ``airport_ident`` and runway end it was read as, or None
            (the threshold given in the settings).
        displaced_threshold_ft: how far the landing threshold lies beyond the runway's end.
        source: where the threshold came from (the file and its SHA-256, or the settings).
        reversed: the frame turned round (x along the reverse of the runway end's course), as a
            departure from that end takes it.
        run_ahead_m: the runway ahead of the threshold along the end's course, metres (an
            OurAirports ``length_ft`` less the end's displaced threshold), or None: not known (a
            threshold given in the settings, a file without the length). A departure's ground
            roll must fit on it. Not part of :meth:`record`.
    """

    latitude_deg: float
    longitude_deg: float
    elevation_m: float
    course_true_deg: float
    name: str = "runway"
    airport: str | None = None
    ident: str | None = None
    displaced_threshold_ft: float = 0.0
    source: str = "scenario.runway settings"
    reversed: bool = False
    run_ahead_m: float | None = None

    def __post_init__(self):
        for key in ("latitude_deg", "longitude_deg", "elevation_m", "course_true_deg"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InputError(f"scenario.runway.{key}: must be a finite number, got {v!r}")
        if not -90.0 < self.latitude_deg < 90.0:
            raise InputError(f"scenario.runway.latitude_deg: must be in (-90, 90), got {self.latitude_deg!r}")
        if not -180.0 <= self.longitude_deg <= 180.0:
            raise InputError(f"scenario.runway.longitude_deg: must be in [-180, 180], got {self.longitude_deg!r}")
        object.__setattr__(self, "course_true_deg", float(self.course_true_deg) % 360.0)

    def record(self) -> dict:
        """What was read, for result.json and config.json: the threshold (WGS 84 degrees,
        elevation in ft and m), the runway end's true course (the direction of landing, or of
        take-off for a departure from it), the frame's x axis, the end's name and the source."""
        end_course = (self.course_true_deg - 180.0) % 360.0 if self.reversed else self.course_true_deg
        return {"name": self.name, "airport": self.airport, "ident": self.ident,
                "latitude_deg": self.latitude_deg, "longitude_deg": self.longitude_deg,
                "elevation_ft": self.elevation_m / FT_TO_M, "elevation_m": self.elevation_m,
                "course_true_deg": end_course, "frame_x_true_deg": self.course_true_deg,
                "displaced_threshold_ft": self.displaced_threshold_ft, "source": self.source}

    @classmethod
    def from_record(cls, record: dict) -> "RunwayFrame":
        """The frame of a :meth:`record` (result.json's ``runway``): x along ``frame_x_true_deg``."""
        return cls(latitude_deg=float(record["latitude_deg"]), longitude_deg=float(record["longitude_deg"]),
                   elevation_m=float(record["elevation_m"]),
                   course_true_deg=float(record.get("frame_x_true_deg", record["course_true_deg"])),
                   name=str(record.get("name") or "runway"))

    @property
    def proj(self) -> str:
        """The PROJ string of the (unturned) azimuthal equidistant projection at the threshold."""
        return (f"+proj=aeqd +lat_0={self.latitude_deg!r} +lon_0={self.longitude_deg!r} "
                "+x_0=0 +y_0=0 +datum=WGS84 +units=m +no_defs +type=crs")

    def _turn(self, east, north):
        psi = math.radians(self.course_true_deg)
        s, c = math.sin(psi), math.cos(psi)
        return east * s + north * c, -east * c + north * s

    def _unturn(self, x, y):
        psi = math.radians(self.course_true_deg)
        s, c = math.sin(psi), math.cos(psi)
        return x * s - y * c, x * c + y * s

    def from_crs(self, crs: Any, easting, northing, *, setting: str = "crs") -> tuple[np.ndarray, np.ndarray]:
        """Coordinates in any system -> runway frame x, y (metres).

        Args:
            crs: the system of the inputs (anything :func:`crs_string` takes).
            easting, northing: (...) its first and second axis in PROJ's x, y order (longitude,
                latitude in degrees for a geographic system).
            setting: named in the error when ``crs`` is not a coordinate system.

        Returns:
            (x_m, y_m): (...) float64. A point PROJ cannot project gives inf (never a NaN passed on
            silently: the callers refuse non-finite observers).
        """
        src = crs_string(crs, setting)
        e, n = _transformer(src, self.proj).transform(np.asarray(easting, np.float64),
                                                      np.asarray(northing, np.float64))
        return self._turn(np.asarray(e, np.float64), np.asarray(n, np.float64))

    def from_lonlat(self, longitude_deg, latitude_deg) -> tuple[np.ndarray, np.ndarray]:
        """WGS 84 longitude, latitude (degrees) -> runway frame x, y (metres), shapes broadcast."""
        return self.from_crs(WGS84_GEOGRAPHIC, longitude_deg, latitude_deg)

    def to_lonlat(self, x_m, y_m) -> tuple[np.ndarray, np.ndarray]:
        """Runway frame x, y (metres) -> WGS 84 longitude, latitude (degrees)."""
        e, n = self._unturn(np.asarray(x_m, np.float64), np.asarray(y_m, np.float64))
        lon, lat = _transformer(self.proj, crs_string(WGS84_GEOGRAPHIC, "crs")).transform(e, n)
        return np.asarray(lon, np.float64), np.asarray(lat, np.float64)

    def bearing_distance(self, bearing_true_deg: float, distance_m: float) -> tuple[float, float]:
        """The point at a true bearing and geodesic distance from the threshold, runway frame (m)."""
        geod = pyproj.Geod(ellps="WGS84")
        lon, lat, _ = geod.fwd(self.longitude_deg, self.latitude_deg, bearing_true_deg, distance_m)
        x, y = self.from_lonlat(lon, lat)
        return float(x), float(y)
