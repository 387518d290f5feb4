"""A runway end from an OurAirports-format ``runways.csv`` (public domain, ourairports.com/data).

One row per runway with both ends: ``airport_ident``, ``le_ident``, ``le_latitude_deg``,
``le_longitude_deg``, ``le_elevation_ft``, ``le_heading_degT``, ``le_displaced_threshold_ft`` and
the same for the ``he_`` end (WGS 84 degrees, feet, true degrees).
"""

from __future__ import annotations

import csv
import math
import os
from typing import Any

import pyproj

from jaxarrival.errors import InputError
from jaxarrival.parsing import file_sha256
from jaxarrival.geo.frame import RunwayFrame
from jaxarrival.units import FT_TO_M

_END_COLUMNS = ("ident", "latitude_deg", "longitude_deg", "elevation_ft", "heading_degT",
                "displaced_threshold_ft")
REQUIRED_COLUMNS = ("airport_ident",) + tuple(f"{e}_{c}" for e in ("le", "he") for c in _END_COLUMNS)
MAX_LINE_CHARS = 1 << 16
"""The longest line of a runways.csv read (OurAirports' are under 300 characters)."""


def _bounded_lines(fh, shown: str):
    """The lines of ``fh``, each read with at most :data:`MAX_LINE_CHARS` characters: a file of
    any size (a gigabyte, one line of it) is read in bounded memory."""
    while True:
        line = fh.readline(MAX_LINE_CHARS + 1)
        if not line:
            return
        if len(line) > MAX_LINE_CHARS:
            raise InputError(f"scenario.runway.runways_csv: {shown}: a line longer than {MAX_LINE_CHARS} "
                             "characters (expected the OurAirports runways.csv layout)")
        yield line


def _field(row: dict, column: str, shown: str) -> float | None:
    """A row's number in ``column``: None where the file leaves it empty (OurAirports does, for
    a heading or a displacement it lacks).

    Raises:
        InputError: a field that is not a finite number, naming the file and the column (a
            damaged value is not taken for an empty one).
    """
    text = (row.get(column) or "").strip()
    if not text:
        return None
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not math.isfinite(v):
        raise InputError(f"scenario.runway.runways_csv: {shown}, airport {row.get('airport_ident')!r}, "
                         f"column {column}: {text!r} is not a finite number")
    return v


def read_runway(path: str | os.PathLike, airport: str, ident: str) -> RunwayFrame:
    """The landing threshold of runway ``ident`` at ``airport`` as a :class:`RunwayFrame`.

    The runway end named ``ident`` (``le_ident`` or ``he_ident``, letter case ignored) is where
    the aircraft lands; its course is that end's ``heading_degT``, or, where the file leaves it
    empty, the geodesic azimuth from this end to the other. A displaced threshold
    (``displaced_threshold_ft``) moves the threshold that distance along the course: the
    glide path and the frame start at the landing threshold, not the runway's end.

    Args:
        path: the CSV file; a relative path is taken from the working directory.
        airport: ``airport_ident`` (ICAO code as OurAirports spells it, e.g. 'EGLL').
        ident: the runway end, e.g. '27L'.

    Raises:
        InputError: unreadable file, missing column, no such airport or runway end (the message
            lists the ends the airport has), or no coordinates / elevation for that end.
    """
    shown = os.fspath(path)
    try:
        with open(path, encoding="utf-8-sig", newline="") as fh:
            reader = csv.DictReader(_bounded_lines(fh, shown))  # one row at a time
            header = reader.fieldnames or []
            missing = [c for c in REQUIRED_COLUMNS if c not in header]
            if missing:
                raise InputError(f"scenario.runway.runways_csv: {shown} lacks column {missing[0]!r} "
                                 "(expected the OurAirports runways.csv layout)")
            rows = [r for r in reader if (r.get("airport_ident") or "").strip().upper() == airport.strip().upper()]
    except FileNotFoundError:
        raise InputError(f"scenario.runway.runways_csv: {shown} not found (looked for {os.path.abspath(shown)})") from None
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise InputError(f"scenario.runway.runways_csv: {shown} cannot be read ({err})") from None
    if not rows:
        raise InputError(f"scenario.runway.airport: no runway of airport {airport!r} in {shown}")
    want = ident.strip().upper()
    for row in rows:
        for end, other in (("le", "he"), ("he", "le")):
            if (row.get(f"{end}_ident") or "").strip().upper() != want:
                continue
            def number(column: str) -> float | None:
                return _field(row, column, shown)

            lat, lon = number(f"{end}_latitude_deg"), number(f"{end}_longitude_deg")
            if lat is None or lon is None:
                raise InputError(f"scenario.runway.ident: runway {airport} {ident} in {shown} has no "
                                 "threshold coordinates; give the threshold's latitude_deg, longitude_deg, "
                                 "elevation_ft and heading_true_deg instead")
            if not (-90.0 < lat < 90.0 and -180.0 <= lon <= 180.0):
                raise InputError(f"scenario.runway.runways_csv: {shown}, runway {airport} {ident}: the "
                                 f"threshold ({lat!r}, {lon!r}) is not a latitude in (-90, 90) and a "
                                 "longitude in [-180, 180]")
            elevation_ft = number(f"{end}_elevation_ft")
            if elevation_ft is None:
                raise InputError(f"scenario.runway.ident: runway {airport} {ident} in {shown} has no "
                                 f"{end}_elevation_ft; give the threshold explicitly instead")
            geod = pyproj.Geod(ellps="WGS84")
            course = number(f"{end}_heading_degT")
            if course is None:
                lat2, lon2 = number(f"{other}_latitude_deg"), number(f"{other}_longitude_deg")
                if lat2 is None or lon2 is None:
                    raise InputError(f"scenario.runway.ident: runway {airport} {ident} in {shown} has no "
                                     "heading and no other end to take it from")
                course, _, _ = geod.inv(lon, lat, lon2, lat2)
            displaced_ft = number(f"{end}_displaced_threshold_ft") or 0.0
            if displaced_ft > 0.0:
                lon, lat, _ = geod.fwd(lon, lat, course, displaced_ft * FT_TO_M)
            if not (math.isfinite(course) and math.isfinite(lat) and math.isfinite(lon)) \
                    or not -90.0 < lat < 90.0:  # the other end at the threshold, a pole, a huge displacement
                raise InputError(f"scenario.runway.runways_csv: {shown}, runway {airport} {ident}: no "
                                 f"landing threshold follows from it (course {course!r}, displaced "
                                 f"{displaced_ft!r} ft)")
            end_ident = row[f"{end}_ident"].strip()
            length_ft = number("length_ft")  # optional column; the runway's whole length
            ahead = (None if length_ft is None or length_ft <= displaced_ft
                     else (length_ft - displaced_ft) * FT_TO_M)
            return RunwayFrame(latitude_deg=float(lat), longitude_deg=float(lon),
                               elevation_m=elevation_ft * FT_TO_M, course_true_deg=float(course),
                               name=f"{airport.strip().upper()} {end_ident}", airport=airport.strip().upper(),
                               ident=end_ident, displaced_threshold_ft=float(displaced_ft), run_ahead_m=ahead,
                               source=f"scenario.runway.runways_csv {os.path.abspath(shown)} (sha256 "
                                      f"{file_sha256(path, 'scenario.runway.runways_csv')})")
    ends = sorted({(r.get(f"{e}_ident") or "").strip() for r in rows for e in ("le", "he")} - {""})
    raise InputError(f"scenario.runway.ident: airport {airport} has no runway end {ident!r} in {shown} "
                     f"(it has: {', '.join(ends)})")


def runway_frame_from_config(runway: Any, *, setting: str = "scenario.runway") -> RunwayFrame:
    """The :class:`RunwayFrame` of a ``scenario.runway`` config.

    Either the threshold itself (``latitude_deg``, ``longitude_deg``, ``elevation_ft``,
    ``heading_true_deg``) or a runway end from an OurAirports-format file (``runways_csv``,
    ``airport``, ``ident``), never both.

    Raises:
        InputError: a missing, extra or bad setting, or any error of :func:`read_runway`.
    """
    get = (runway.get if isinstance(runway, dict) else lambda k: getattr(runway, k, None))
    direct = ("latitude_deg", "longitude_deg", "elevation_ft", "heading_true_deg")
    by_file = ("runways_csv", "airport", "ident")
    given_direct = [k for k in direct if get(k) is not None]
    given_file = [k for k in by_file if get(k) is not None]
    if given_direct and given_file:
        raise InputError(f"{setting}.{given_direct[0]}: set either the threshold ({', '.join(direct)}) "
                         f"or a runway from a file ({', '.join(by_file)}), not both")
    if given_file:
        for k in by_file:
            if get(k) is None:
                raise InputError(f"{setting}.{k}: required with {setting}.{given_file[0]}")
        return read_runway(str(get("runways_csv")), str(get("airport")), str(get("ident")))
    if not given_direct:
        raise InputError(f"{setting}: give a runway from a file ({setting}.runways_csv, airport, ident) "
                         f"or the threshold ({', '.join(direct)})")
    for k in direct:
        if get(k) is None:
            raise InputError(f"{setting}.{k}: required (or give runways_csv, airport and ident)")
    values = {}
    for k in direct:
        v = get(k)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise InputError(f"{setting}.{k}: must be a finite number, got {v!r}")
        values[k] = float(v)
    return RunwayFrame(latitude_deg=values["latitude_deg"], longitude_deg=values["longitude_deg"],
                       elevation_m=values["elevation_ft"] * FT_TO_M,
                       course_true_deg=values["heading_true_deg"],
                       name=str(get("name") or "runway"))
