"""A night's traffic file: route groups, each flown by a night's movements (docs/traffic.md).

A route group is one ground track from an entry point (an arrival) or to an exit point (a
departure); its movements are the aircraft types that fly it in the night period, each with a
count and optionally the hour. Two forms, the same content:

YAML::

    routes:
      - name: east                      # unique
        operation: arrival              # arrival or departure (conf/operation)
        point: {x_m: -57869.0, y_m: 12000.0}   # scenario.initial's keys: the entry (arrival)
                                        # or the exit (departure) of this route
        procedure: ICAO_B               # optional, a departure: the ANP profile evaluate flies
        movements:
          - {aircraft: b747_400, count: 4}        # a conf/aircraft option (the paper's table) ...
          - {aircraft: "737800", count: 9, hour: 23}  # ... or an ANP ACFT_ID

CSV (one row per movement line; a route's rows repeat its operation and point)::

    route,operation,x_m,y_m,aircraft,count,hour
    east,arrival,-57869,12000,b747_400,4,
    east,arrival,-57869,12000,737800,9,23

The point's keys are those of ``scenario.initial`` (x_m, y_m, h_ft, v_kt in the paper's frame;
angle_off_centreline_deg or bearing_deg and distance_nm, or latitude_deg and longitude_deg; h_ft or
altitude_ft; v_kt in a runway scenario).
Every problem is one :class:`InputError` line naming the file, the route and the key.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

import yaml

from jaxarrival.errors import InputError
from jaxarrival.parsing import is_finite_number, read_text

# libyaml's parser where PyYAML has it (the same safe constructor): the pure-Python one takes
# seconds over a few kB of unclosed brackets ("[[[[..."), libyaml refuses them at once
SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

POINT_KEYS = ("x_m", "y_m", "h_ft", "v_kt", "bearing_deg", "angle_off_centreline_deg", "distance_nm",
              "latitude_deg", "longitude_deg", "altitude_ft")
"""The keys a route's point may give: those of ``scenario.initial`` (config.schemas.EndPointCfg)."""
ROUTE_KEYS = ("name", "operation", "point", "procedure", "track", "share", "movements")
SHARE_KEYS = ("tracks", "split", "respite")
MAX_TRACKS = 8
MAX_SHARED_MOVEMENTS = 100_000  # a shared route's movements, split one at a time
MOVEMENT_KEYS = ("aircraft", "count", "hour")
TOP_KEYS = ("routes",)


@dataclass(frozen=True)
class Movement:
    """Movements of one type in the night: ``count`` flights (a whole number >= 0)."""

    aircraft: str            # a conf/aircraft option (the paper's table) or an ANP ACFT_ID
    count: int
    hour: int | None = None  # the hour of the day (0-23) they fly in, if given


@dataclass(frozen=True)
class Route:
    """A route group: one ground track and the movements that fly it."""

    name: str
    operation: str                 # arrival or departure
    point: tuple                   # ((key, value), ...) of scenario.initial
    movements: tuple[Movement, ...]
    procedure: str | None = None   # the ANP procedural profile evaluate flies without a route
    track: object = None           # with procedure: its ground track (a CSV path, or waypoint
                                   # mappings as ((key, value), ...) tuples; None: straight out)
    group: str | None = None       # a shared entry's name: this is one of its tracks (``share``)
    share: tuple = ()              # ((key, value), ...) of the group's share setting, as read

    @property
    def types(self) -> tuple[str, ...]:
        """The route's aircraft types that fly in the night (count > 0), in order of first
        appearance; each flies its own profile."""
        optimise = dict(self.share).get("split") == "optimise"  # every type flies every track
        return tuple(t for t in dict.fromkeys(m.aircraft for m in self.movements)
                     if self.count(t) > 0 or optimise)

    def count(self, aircraft: str) -> int:
        """Movements of ``aircraft`` on this route in the night."""
        return sum(m.count for m in self.movements if m.aircraft == aircraft)


@dataclass(frozen=True)
class Traffic:
    """A night's traffic: route groups in file order."""

    routes: tuple[Route, ...]
    path: str = ""

    @property
    def movements(self) -> int:
        return sum(m.count for r in self.routes for m in r.movements)

    def pairs(self) -> list[tuple[Route, str, int]]:
        """(route, aircraft type, count) of every route and type, in file order."""
        return [(r, t, r.count(t)) for r in self.routes for t in r.types]


def read_traffic(path: str | Path, operations=("arrival", "departure")) -> Traffic:
    """Read and check a traffic file (``.yaml``/``.yml`` or ``.csv``).

    Args:
        path: the file.
        operations: the operation kinds that exist (a route naming another is refused).

    Raises:
        InputError: a missing, unreadable or malformed file; a route with no movements; an
            unknown key or operation; counts that are not whole and non-negative; an hour outside
            0-23; repeated route names; a point without a position.
    """
    p = Path(path)
    where = f"traffic file {path}"
    if not p.is_file():
        raise InputError(f"{where}: no such file")
    text = read_text(p, "traffic file")
    suffix = p.suffix.lower()
    if suffix in (".yaml", ".yml"):
        raw = _yaml_routes(text, where)
    elif suffix == ".csv":
        raw = _csv_routes(text, where)
    else:
        raise InputError(f"{where}: expected a .yaml, .yml or .csv file, got {p.suffix or 'no suffix'!r}")
    routes = tuple(t for i, r in enumerate(raw) for t in _tracks(_route(r, i, where, operations), r, where))
    if not routes:
        raise InputError(f"{where}: no routes")
    names = [r.name for r in routes]
    for n in names:
        if names.count(n) > 1:
            raise InputError(f"{where}: route name {n!r} is given twice (a shared route's tracks "
                             "are named <name>.1, <name>.2, ...)")
    return Traffic(routes=routes, path=str(path))


def _yaml_routes(text: str, where: str) -> list:
    try:
        data = yaml.load(text, Loader=SAFE_LOADER)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        at = f" (line {mark.line + 1})" if mark is not None else ""
        raise InputError(f"{where}: not valid YAML{at}") from None
    except RecursionError:
        raise InputError(f"{where}: not valid YAML (nested too deeply)") from None
    except ValueError as err:  # a date like 2001-02-30, an integer of over 4300 digits
        raise InputError(f"{where}: not valid YAML ({err})") from None
    if not isinstance(data, dict):
        raise InputError(f"{where}: expected a mapping with key 'routes', got {type(data).__name__}")
    _no_unknown(data, TOP_KEYS, where)
    routes = data.get("routes")
    if not isinstance(routes, list):
        raise InputError(f"{where}: routes must be a list of route groups, got {type(routes).__name__}")
    return routes


def _csv_routes(text: str, where: str) -> list:
    try:
        rows = list(csv.reader(io.StringIO(text)))
    except csv.Error as err:
        raise InputError(f"{where}: damaged, not CSV ({err})") from None
    rows = [r for r in rows if r and any(c.strip() for c in r)]
    if not rows:
        raise InputError(f"{where}: empty file, expected a header row")
    header = [h.strip() for h in rows[0]]
    known = ("route", "operation", "aircraft", "count", "hour", "procedure") + POINT_KEYS
    for h in header:
        if h not in known:
            raise InputError(f"{where}: unknown column {h!r} (known: {', '.join(known)})")
    if len(set(header)) != len(header):
        raise InputError(f"{where}: repeated column in header {header}")
    for need in ("route", "operation", "aircraft", "count"):
        if need not in header:
            raise InputError(f"{where}: missing column {need!r}")
    routes: dict[str, dict] = {}
    for i, r in enumerate(rows[1:], start=2):
        if len(r) != len(header):
            raise InputError(f"{where}: line {i} has {len(r)} values, the header has {len(header)}")
        cell = {h: c.strip() for h, c in zip(header, r)}
        name = cell["route"]
        point = {k: _csv_number(cell[k], f"{where}: line {i}, {k}") for k in POINT_KEYS
                 if k in cell and cell[k] != ""}
        route = routes.setdefault(name, {"name": name, "operation": cell["operation"], "point": point,
                                         "procedure": cell.get("procedure") or None, "movements": []})
        if route["operation"] != cell["operation"] or route["point"] != point:
            raise InputError(f"{where}: line {i}: route {name!r} has another operation or point "
                             "than on its first line")
        move = {"aircraft": cell["aircraft"], "count": _csv_number(cell["count"], f"{where}: line {i}, count")}
        if cell.get("hour"):
            move["hour"] = _csv_number(cell["hour"], f"{where}: line {i}, hour")
        route["movements"].append(move)
    return list(routes.values())


def _no_unknown(mapping: dict, known, where: str) -> None:
    """One InputError line for the first key of ``mapping`` not in ``known``."""
    unknown = sorted(set(map(str, mapping)) - set(known))
    if unknown:
        raise InputError(f"{where}: unknown key {unknown[0]!r} (known: {', '.join(known)})")


def _csv_number(text: str, where: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise InputError(f"{where}: not a number: {text!r}") from None


def _finite(value) -> bool:
    """Whether ``value`` is an int or float (not a bool) that a float holds finitely."""
    return not isinstance(value, bool) and isinstance(value, (int, float)) and is_finite_number(value)


def _number(value, where: str) -> float:
    if not _finite(value):
        raise InputError(f"{where}: must be a finite number, got {value!r}")
    return float(value)


def _whole(value, where: str, low: int, high: int | None = None) -> int:
    if not _finite(value) or value != int(value) or value < low or (high is not None and value > high):
        span = f"a whole number >= {low}" if high is None else f"a whole number from {low} to {high}"
        raise InputError(f"{where}: must be {span}, got {value!r}")
    return int(value)


def _route(raw, i: int, where: str, operations) -> Route:
    if not isinstance(raw, dict):
        raise InputError(f"{where}: routes[{i}] must be a mapping, got {type(raw).__name__}")
    name = raw.get("name")
    if not isinstance(name, str) or not name.strip():
        raise InputError(f"{where}: routes[{i}].name: every route needs a name")
    here = f"{where}: route {name!r}"
    _no_unknown(raw, ROUTE_KEYS, here)
    op = raw.get("operation")
    if op not in operations:
        raise InputError(f"{here}: operation {op!r} is not built (known: {', '.join(operations)})")
    point = raw.get("point")
    if not isinstance(point, dict) or not point:
        raise InputError(f"{here}: point must be a mapping of scenario.initial keys "
                         f"({', '.join(POINT_KEYS)})")
    bad = sorted(set(map(str, point)) - set(POINT_KEYS))
    if bad:
        raise InputError(f"{here}: point.{bad[0]} is not a key of scenario.initial "
                         f"(known: {', '.join(POINT_KEYS)})")
    values = tuple((k, _number(point[k], f"{here}: point.{k}")) for k in POINT_KEYS if k in point)
    keys = {k for k, _ in values}
    if not ({"x_m", "y_m"} <= keys or {"bearing_deg", "distance_nm"} <= keys
            or {"latitude_deg", "longitude_deg"} <= keys):
        raise InputError(f"{here}: point needs a position: x_m and y_m (paper frame), bearing_deg "
                         "and distance_nm, or latitude_deg and longitude_deg (runway scenario)")
    procedure = raw.get("procedure")
    if procedure is not None and (not isinstance(procedure, str) or not procedure.strip()):
        raise InputError(f"{here}: procedure: an ANP procedural profile name (a departure's DEFAULT, "
                         f"ICAO_A, ICAO_B; an approach's DEFAULT), got {procedure!r}")
    track = raw.get("track")
    if track is not None:
        if procedure is None:
            raise InputError(f"{here}: track: the ground track the route's procedure is flown "
                             "along; it needs procedure:")
        if isinstance(track, str) and track.strip():
            track = str(Path(where.removeprefix("traffic file ")).parent / track) \
                if not Path(track).is_absolute() else track
        elif isinstance(track, list) and track and all(isinstance(w, dict) for w in track):
            track = tuple(tuple((str(k), v) for k, v in w.items()) for w in track)
        else:
            raise InputError(f"{here}: track: a CSV file (relative to the traffic file) or a "
                             "list of waypoints (x_m, y_m or latitude_deg, longitude_deg; radius_m)")
    moves = raw.get("movements")
    if not isinstance(moves, list) or not moves:
        raise InputError(f"{here}: has no movements (movements: a list of aircraft and count)")
    out = []
    for j, m in enumerate(moves):
        at = f"{here}: movements[{j}]"
        if not isinstance(m, dict):
            raise InputError(f"{at}: must be a mapping of aircraft, count and hour")
        _no_unknown(m, MOVEMENT_KEYS, at)
        ac = m.get("aircraft")
        if _finite(ac):
            ac = str(int(ac)) if float(ac) == int(ac) else str(ac)  # 737800 written unquoted
        if not isinstance(ac, str) or not ac.strip():
            raise InputError(f"{at}: aircraft must name a type (a conf/aircraft option or an ANP id)")
        if "count" not in m:
            raise InputError(f"{at}: count is missing")
        count = _whole(m["count"], f"{at}.count", 0)
        hour = None if m.get("hour") is None else _whole(m["hour"], f"{at}.hour", 0, 23)
        out.append(Movement(aircraft=ac.strip(), count=count, hour=hour))
    if sum(m.count for m in out) == 0:
        raise InputError(f"{here}: has no movements (every count is 0)")
    return Route(name=name.strip(), operation=op, point=values, movements=tuple(out),
                 procedure=procedure, track=track)


def split_movements(movements, shares) -> list[list[Movement]]:
    """Each track's movements when ``movements`` are split in proportion to ``shares``: every
    type's movements, line after line, one at a time to the track of the largest
    share / (2 a + 1), a its movements so far (Sainte-Lague's divisor method, ties to the earlier
    track), so a type's total is split in proportion and each movement keeps its line's hour."""
    out: list[list[Movement]] = [[] for _ in shares]
    given: dict[str, list[int]] = {}
    for m in movements:
        a = given.setdefault(m.aircraft, [0] * len(shares))
        here = [0] * len(shares)
        for _ in range(m.count):
            k = max(range(len(shares)), key=lambda t: (float(shares[t]) / (2 * a[t] + 1), -t))
            a[k] += 1
            here[k] += 1
        for k, c in enumerate(here):
            if c:
                out[k].append(Movement(m.aircraft, c, m.hour))
    return out


def _tracks(route: Route, raw: dict, where: str) -> tuple[Route, ...]:
    """``route`` itself, or with ``share`` its tracks: ``tracks`` routes from the same point,
    named <name>.1 ... <name>.N, that share its movements: split by ``split``'s shares
    (:func:`split_movements`; even by default), evenly with every type on every track for
    ``split: optimise`` (:mod:`jaxarrival.traffic.split` splits them anew), or each movement on
    the track whose ``respite`` hours hold its hour (a respite schedule)."""
    share = raw.get("share")
    if share is None:
        return (route,)
    here = f"{where}: route {route.name!r}: share"
    if not isinstance(share, dict):
        raise InputError(f"{here}: must be a mapping of tracks and split or respite")
    _no_unknown(share, SHARE_KEYS, here)
    if "tracks" not in share:
        raise InputError(f"{here}.tracks is missing (how many tracks share the movements)")
    n = _whole(share["tracks"], f"{here}.tracks", 2, MAX_TRACKS)
    total = sum(m.count for m in route.movements)
    if total > MAX_SHARED_MOVEMENTS:
        raise InputError(f"{here}: {total} movements to share; a night's route shares at most "
                         f"{MAX_SHARED_MOVEMENTS}")
    if "split" in share and "respite" in share:
        raise InputError(f"{here}: give split (each track's share) or respite (each track's hours), not both")
    moves: list[list[Movement]] = [[] for _ in range(n)]
    if "respite" in share:
        hours = share["respite"]
        if not isinstance(hours, list) or len(hours) != n or not all(isinstance(h, list) and h for h in hours):
            raise InputError(f"{here}.respite: must list {n} lists of hours, one per track, got {hours!r}")
        owner: dict[int, int] = {}
        for k, hs in enumerate(hours):
            for j, h in enumerate(hs):
                hour = _whole(h, f"{here}.respite[{k}][{j}]", 0, 23)
                if hour in owner:
                    raise InputError(f"{here}.respite: hour {hour} is given to tracks {owner[hour] + 1} and {k + 1}")
                owner[hour] = k
        for j, m in enumerate(route.movements):
            if m.hour is None:
                raise InputError(f"{where}: route {route.name!r}: movements[{j}]: a respite schedule "
                                 "needs every movement's hour")
            if m.hour not in owner:
                raise InputError(f"{where}: route {route.name!r}: movements[{j}]: hour {m.hour} is "
                                 f"in no track's respite hours")
            moves[owner[m.hour]].append(m)
        setting = (("tracks", n), ("respite", tuple(tuple(int(h) for h in hs) for hs in hours)))
    elif share.get("split") == "optimise":  # designed for the even split, then split anew
        moves = split_movements(route.movements, [1.0] * n)
        for ms in moves:  # every type on every track, so that the split can move any movement
            for a in dict.fromkeys(m.aircraft for m in route.movements):
                if not any(m.aircraft == a for m in ms):
                    ms.append(Movement(a, 0, None))
        setting = (("tracks", n), ("split", "optimise"))
    else:
        split = share.get("split", [1.0] * n)
        if (not isinstance(split, list) or len(split) != n or not all(_finite(w) and w >= 0 for w in split)
                or sum(split) <= 0):
            raise InputError(f"{here}.split: must list {n} shares >= 0 (not all 0), one per track, "
                             f"or be optimise, got {split!r}")
        moves = split_movements(route.movements, split)
        setting = (("tracks", n), ("split", tuple(float(w) / float(sum(split)) for w in split)))
    out = []
    for k, ms in enumerate(moves):
        if sum(m.count for m in ms) == 0 and dict(setting).get("split") != "optimise":
            raise InputError(f"{here}: track {k + 1} of {n} gets no movements")
        out.append(Route(name=f"{route.name}.{k + 1}", operation=route.operation, point=route.point,
                         movements=tuple(ms), procedure=route.procedure, track=route.track,
                         group=route.name, share=setting))
    return tuple(out)
