"""Fuzzed readers (issue #28): every file jaxarrival reads, given hypothesis-made bytes and
near-valid mutations of a valid file, either reads as a valid object (every number finite, the
shapes consistent: no NaN accepted) or is refused with one :class:`InputError` line that names
the file; never another exception, never a hang, never a file written. A few mutated files also
go through the command lines: exit status 2, one ``error:`` line on stderr, nothing written.

Reproducible: derandomised (the same examples on every run), no example database; a failure
prints the example (and its reproduction blob). Bounded: ``max_examples`` per reader, a deadline
per example and an alarm per reader call (a parse that hangs fails as a hang). The plain
regressions at the end are the bugs this fuzzing found, each fixed in its reader.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import signal
import subprocess
import sys
from datetime import timedelta
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import HealthCheck, Verbosity, given, settings
from hypothesis import strategies as st

from helpers import CONV, KEY, STATE, TinyState, digests, save_tiny_checkpoint, write_small_grid
from jaxarrival.cli.evaluate import read_trajectory
from jaxarrival.errors import InputError
from jaxarrival.geo.frame import RunwayFrame
from jaxarrival.geo.runway import read_runway
from jaxarrival.io import rundir
from jaxarrival.populations.lonlat import read_lonlat_csv
from jaxarrival.populations.maps import read_map_file
from jaxarrival.populations.points import read_csv
from jaxarrival.populations.rasters import read_geotiff, read_raster, read_raster_in_frame
from jaxarrival.study.spec import StudySettings, load_spec
from jaxarrival.operations.track import read_track
from jaxarrival.traffic.file import read_traffic
from jaxarrival.traffic.run import read_routes

pytestmark = pytest.mark.slow

EXAMPLES = int(os.environ.get("JAXARRIVAL_FUZZ_EXAMPLES", "300"))  # near-valid files per reader
SLOW_READERS = {"prj": 5}  # a fifth: PROJ parses each .prj and builds a transformer
FUZZ = settings(max_examples=EXAMPLES, deadline=timedelta(seconds=3), derandomize=True, database=None,
                print_blob=True, verbosity=Verbosity.normal,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                       HealthCheck.function_scoped_fixture])
HANG_S = 20  # one reader call longer than this is a hang

PLACE = {"threshold_x_m": 110000.0, "threshold_y_m": 480000.0, "runway_heading_deg": 270.0}
FRAME = RunwayFrame(52.3, 4.76, 0.0, 270.0, "EHAM 27")

# --------------------------------------------------------------------------------------------
# Valid files, one per reader

MAP_TEXT = b"..1.\n.2..\n3..1\n"
MAP_GEOMETRY = {"x_min_m": -60000.0, "y_max_m": 20000.0, "cell_dx_m": 2000.0, "cell_dy_m": 2000.0,
                "symbols": {".": 0.0, "1": 3000.0, "2": 6000.0, "3": 9000.0}}
POINTS_CSV = b"x_m,y_m,residents\n-40000,0,10\n-30000,2500.5,0\n-20000,-1e3,3.5\n"
LONLAT_CSV = b"lat,lon,pop\n52.31,4.80,120\n52.28,4.90,0\n52.35,4.85,7.5\n"
ASC = (b"ncols 4\nnrows 3\nxllcorner 100000\nyllcorner 470000\ncellsize 1000\nNODATA_value -9999\n"
       b"0 1 2 3\n4 -9999 6 7\n8 9 10.5 0\n")
GEO_ASC = (b"ncols 3\nnrows 2\nxllcorner 4.70\nyllcorner 52.25\ncellsize 0.05\nNODATA_value -9999\n"
           b"1 2 3\n4 -9999 6\n")
PRJ = (b'GEOGCS["WGS 84",DATUM["WGS_1984",SPHEROID["WGS 84",6378137,298.257223563]],'
       b'PRIMEM["Greenwich",0],UNIT["degree",0.0174532925199433]]\n')
RUNWAYS_CSV = (
    b'"id","airport_ref","airport_ident","length_ft","width_ft","surface","lighted","closed","le_ident",'
    b'"le_latitude_deg","le_longitude_deg","le_elevation_ft","le_heading_degT","le_displaced_threshold_ft",'
    b'"he_ident","he_latitude_deg","he_longitude_deg","he_elevation_ft","he_heading_degT",'
    b'"he_displaced_threshold_ft"\n'
    b'239398,2434,"EGLL",12001,164,"ASP",1,0,"09R",51.46478,-0.486808,75,90,1013,"27L",51.464957,'
    b'-0.434048,77,270,\n'
    b'1,1,"XNOH",1000,10,"ASP",1,0,"18",47.0,8.0,1000,,,"36",46.99,8.0,1000,,\n')
TRAJECTORY_JSON = json.dumps({"x_m": [-57869.0, -40000.0, -25000.0, -11341.0],
                              "y_m": [12000.0, 9000.0, 3000.0, 0.0],
                              "h_m": [3048.0, 2500.0, 1500.0, 609.6]}).encode()
ROUTES_JSON = json.dumps({"routes": {"east": {"b747_400": {"x_m": [-57869.0, -30000.0, -11341.0],
                                                           "y_m": [12000.0, 5000.0, 0.0],
                                                           "h_m": [3048.0, 1800.0, 609.6]}}}}).encode()
ROUTES_CSV = (b"route,aircraft,x_m,y_m,h_m\neast,b747_400,-57869,12000,3048\n"
              b"east,b747_400,-30000,5000,1800\neast,b747_400,-11341,0,609.6\n")
ROUTE_FLIGHTS = [SimpleNamespace(route=SimpleNamespace(name="east"), aircraft="b747_400")]
TRAFFIC_YAML = b"""routes:
  - name: east
    operation: arrival
    point: {x_m: -57869.0, y_m: 12000.0}
    movements:
      - {aircraft: b747_400, count: 4}
      - {aircraft: "737800", count: 9, hour: 23}
  - name: south
    operation: departure
    point: {bearing_deg: 180.0, distance_nm: 20}
    procedure: ICAO_B
    movements: [{aircraft: 737800, count: 2}]
"""
TRAFFIC_SHARED_YAML = b"""routes:
  - name: east
    operation: arrival
    point: {x_m: -57869.0, y_m: 12000.0}
    share: {tracks: 2, split: [0.7, 0.3]}
    movements:
      - {aircraft: b747_400, count: 4, hour: 23}
      - {aircraft: "737800", count: 9}
  - name: west
    operation: departure
    point: {x_m: -57869.0, y_m: -12000.0}
    procedure: ICAO_A
    track: [{x_m: -9000, y_m: 0}, {x_m: -40000, y_m: -20000, radius_m: 5000}]
    share: {tracks: 2, respite: [[23, 0, 1], [2, 3, 4]]}
    movements: [{aircraft: 737800, count: 2, hour: 0}, {aircraft: A320-211, count: 1, hour: 3}]
"""
TRACK_CSV = b"x_m,y_m,radius_m\n-9000,0,\n-20000,-8000,4000\n-57869,12000,\n"
WAYPOINTS_CSV = (b"name,leg,x_m,y_m,rf_centre_x_m,rf_centre_y_m,rf_radius_nm\n"
                 b"JA00,IF,1732.0,0.0,,,\nJA01,TF,-8000.0,0.0,,,\n"
                 b"JA02,RF,-12000.0,-4000.0,-8000.0,-4000.0,2.1598\nJA03,TF,-12000.0,-40000.0,,,\n")
TRAFFIC_CSV = (b"route,operation,x_m,y_m,aircraft,count,hour\neast,arrival,-57869,12000,b747_400,4,\n"
               b"east,arrival,-57869,12000,737800,9,23\nnorth,arrival,-40000,24000,b747_400,2,\n")
STUDY_YAML = b"""name: fuzz_small
overrides: [optimizer=small, figures=false]
axes:
  aircraft.anp_id: [737800, A320-211]
  optimizer.seed: [0, 1]
output: studies/fuzz_small
study: {engine: local, workers: 1, poll_s: 0.5, num_cpus_per_job: 2}
"""
RESULT_JSON = json.dumps({"awakenings": 12.5, "feasible": True, "flight_time_s": 900.0}).encode()
TRAJECTORY_CSV = (b"t_s,x_m,y_m,h_m,configuration,configuration_index\n0,-57869,12000,3048,clean,0\n"
                  b"10,-50000,11000,3000,clean,0\n")
CONVERGENCE_CSV = (b"generation,restart,best_feasible,median_feasible,feasible_share,best_violation\n"
                   b"0,0,inf,inf,0,0.5\n1,0,120.5,130,0.25,0\n")


def geotiff_bytes(tmp: Path) -> bytes:
    """A small float32 GeoTIFF in metres (EPSG:28992) with a nodata value."""
    import rasterio
    from rasterio.transform import from_origin

    path = tmp / "made.tif"
    values = np.array([[0, 1, 2, 3], [4, -9999, 6, 7], [8, 9, 10.5, 0]], np.float32)
    with rasterio.open(path, "w", driver="GTiff", height=3, width=4, count=1, dtype="float32",
                       crs="EPSG:28992", transform=from_origin(100000, 473000, 1000, 1000),
                       nodata=-9999) as ds:
        ds.write(values, 1)
    data = path.read_bytes()
    path.unlink()
    return data


def checkpoint_bytes(tmp: Path) -> bytes:
    path = tmp / "made.npz"
    save_tiny_checkpoint(path)
    data = path.read_bytes()
    path.unlink()
    return data


# --------------------------------------------------------------------------------------------
# What a reader may return: everything finite, shapes that agree


def finite(*values) -> bool:
    return all(np.all(np.isfinite(np.asarray(v, np.float64))) for v in values)


def valid_population(pop) -> None:
    n = pop.x_m.shape
    assert len(n) == 1 and n[0] >= 1 and pop.y_m.shape == n and pop.residents.shape == n
    assert finite(pop.x_m, pop.y_m, pop.residents, pop.extent_m), pop
    assert np.all(pop.residents >= 0) and 0 < np.sum(pop.residents) < math.inf
    x0, x1, y0, y1 = pop.extent_m
    assert x0 <= x1 and y0 <= y1
    if pop.footprint_m is not None:
        assert pop.footprint_m.ndim == 2 and pop.footprint_m.shape[1] == 2 and finite(pop.footprint_m)


def valid_frame(frame) -> None:
    assert isinstance(frame, RunwayFrame)
    assert finite(frame.latitude_deg, frame.longitude_deg, frame.elevation_m, frame.course_true_deg,
                  frame.displaced_threshold_ft)
    assert -90 < frame.latitude_deg < 90 and -180 <= frame.longitude_deg <= 180
    assert 0 <= frame.course_true_deg < 360


def valid_control_points(cp) -> None:
    assert cp.ndim == 2 and cp.shape[0] == 3 and cp.shape[1] >= 3 and finite(cp), cp


def valid_routes(routes) -> None:
    for cp in routes.values():
        valid_control_points(cp)


def valid_track(track) -> None:
    pts, radii = np.asarray(track.points_m), np.asarray(track.radii_m)
    assert pts.ndim == 2 and pts.shape[1] == 2 and pts.shape[0] >= 1 and np.all(np.isfinite(pts))
    assert radii.shape == (pts.shape[0] - 1,) and np.all(np.isnan(radii) | (radii > 0))


def valid_traffic(traffic) -> None:
    assert traffic.routes
    for route in traffic.routes:
        assert route.name.strip() == route.name and route.name
        assert route.operation in ("arrival", "departure")
        assert route.point and finite([v for _, v in route.point])
        assert route.movements and sum(m.count for m in route.movements) > 0
        for m in route.movements:
            assert isinstance(m.count, int) and m.count >= 0 and m.aircraft.strip() == m.aircraft
            assert m.hour is None or (isinstance(m.hour, int) and 0 <= m.hour <= 23)


def valid_study(spec) -> None:
    assert re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9._-]*", spec.name)
    assert spec.axes and all(values for _, values in spec.axes)
    for f in ("num_cpus_per_job", "poll_s"):
        assert isinstance(getattr(spec.settings, f), float) and finite(getattr(spec.settings, f))
    assert isinstance(spec.settings, StudySettings) and spec.settings.workers >= 1
    assert "\0" not in str(spec.output)


def valid_checkpoint(out) -> None:
    state, key, conv = out  # a damage nobody reads (zip metadata): the very arrays written
    assert np.array_equal(state.population, STATE.population) and np.array_equal(key, KEY)
    assert np.array_equal(conv, CONV)


def anything(out) -> None:
    """The run directory's own files (result.json, trajectory.csv, ...) may hold inf and NaN (a
    quantity the model does not have is NaN, a restart without a feasible individual inf): what
    they promise is the one-line refusal, checked around the call."""


# --------------------------------------------------------------------------------------------
# The check around every call


class Hang(Exception):
    """A reader call ran longer than HANG_S."""


@contextlib.contextmanager
def time_limit(seconds: float):
    def alarm(signum, frame):
        raise Hang(f"a reader call ran longer than {seconds} s")

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def check_read(path: Path, data: bytes, read, valid, named: str | None = None) -> None:
    """Write ``data`` to ``path``, read it: a valid object, or one InputError line naming the file
    (``named``: the path the message names, when that is another file of the reader's); no other
    exception, no hang, nothing written in the folder."""
    path.write_bytes(data)
    before = digests(path.parent)
    try:
        with time_limit(HANG_S), np.errstate(all="ignore"):
            out = read(path)
    except InputError as err:
        message = str(err)
        assert message and len(message.splitlines()) == 1 and "\n" not in message, repr(message)
        assert str(named or path) in message, message
    else:
        valid(out)
    assert digests(path.parent) == before, "a reader wrote or changed a file"


# --------------------------------------------------------------------------------------------
# Mutations of a valid file

SPECIAL_NUMBERS = [b"nan", b"NaN", b"-nan", b"inf", b"-inf", b"Infinity", b".nan", b".inf", b"1e400",
                   b"-1e400", b"1e-400", b"-0", b"", b" ", b"9" * 400, b"9" * 5000, b"-" + b"9" * 40,
                   b"0x1F", b"1_000", "\uff11\uff12".encode(), "\u0661".encode(), b"1e", b"--1",
                   b"1.7976931348623157e308", b"4294967296", b"-9999", b"true", b"null", b"[]", b"{}",
                   b"2001-02-30", b"[" * 3000, b'"a\\nb"', b"1e308"]
NUMBER = re.compile(rb"-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?")
NOISE = [b"\x00", b"\xef\xbb\xbf", b"\r", b"\r\n", b"\n", b",", b";", b"\t", b'"', b"'", b":", b"-",
         b"#", b"[", b"{", b"\xff", b"\xc3", "\u2028".encode(), b"\x0b", b"\x85", b"!!python/object "]


@st.composite
def mutated(draw, valid: bytes) -> bytes:
    """``valid`` with one to four near-valid damages."""
    data = valid
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["flip", "delete", "insert", "truncate", "number", "number", "line",
                                     "column", "bom", "crlf", "cr", "nul", "long", "noise"]))
        n = len(data)
        at = draw(st.integers(0, max(n - 1, 0)))
        if kind == "flip" and n:
            data = data[:at] + bytes([data[at] ^ (1 << draw(st.integers(0, 7)))]) + data[at + 1:]
        elif kind == "delete":
            data = data[:at] + data[at + draw(st.integers(1, 16)):]
        elif kind == "insert":
            data = data[:at] + draw(st.binary(min_size=1, max_size=12)) + data[at:]
        elif kind == "truncate":
            data = data[:at]
        elif kind == "number":
            spans = [m.span() for m in NUMBER.finditer(data)]
            if spans:
                a, b = draw(st.sampled_from(spans))
                data = data[:a] + draw(st.sampled_from(SPECIAL_NUMBERS)) + data[b:]
        elif kind == "line":  # a header key or row dropped or given twice
            lines = data.split(b"\n")
            i = draw(st.integers(0, len(lines) - 1))
            if draw(st.booleans()):
                lines.insert(i, lines[i])
            else:
                del lines[i]
            data = b"\n".join(lines)
        elif kind == "column":  # a CSV column dropped or given twice on every line
            lines = [line.split(b",") for line in data.split(b"\n")]
            j = draw(st.integers(0, 8))
            drop = draw(st.booleans())
            for cells in lines:
                if j < len(cells):
                    if drop:
                        del cells[j]
                    else:
                        cells.insert(j, cells[j])
            data = b"\n".join(b",".join(cells) for cells in lines)
        elif kind == "bom":
            data = b"\xef\xbb\xbf" + data
        elif kind == "crlf":
            data = data.replace(b"\n", b"\r\n")
        elif kind == "cr":
            data = data.replace(b"\n", b"\r")
        elif kind == "nul":
            data = data[:at] + b"\x00" * draw(st.integers(1, 3)) + data[at:]
        elif kind == "long":  # a very long line
            token = draw(st.sampled_from([b"1,", b"9", b"a", b" 1"]))
            data = data[:at] + token * (20000 // len(token)) + data[at:]
        elif kind == "noise":
            data = data[:at] + draw(st.sampled_from(NOISE)) + data[at:]
    return data


@st.composite
def one_number(draw, valid: bytes) -> bytes:
    """``valid`` with one number replaced by a special value (NaN, inf, 1e400, 5000 digits, ...)."""
    a, b = draw(st.sampled_from([m.span() for m in NUMBER.finditer(valid)]))
    return valid[:a] + draw(st.sampled_from(SPECIAL_NUMBERS)) + valid[b:]


def near_valid(valid: bytes):
    return st.one_of(one_number(valid), mutated(valid))


def random_bytes():
    return st.one_of(st.binary(max_size=600),
                     st.text(max_size=300).map(lambda t: t.encode("utf-8", "surrogatepass")))


# --------------------------------------------------------------------------------------------
# The readers


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


def _folder(work: Path, name: str) -> Path:
    folder = work / name
    folder.mkdir(exist_ok=True)
    return folder


READERS = {
    # name: (file name, valid bytes (or a maker), read(path), valid(out))
    "population_csv": ("pop.csv", POINTS_CSV, read_csv, valid_population),
    "population_map": ("map.txt", MAP_TEXT, lambda p: read_map_file(p, **MAP_GEOMETRY), valid_population),
    "lonlat_csv": ("points.csv", LONLAT_CSV, lambda p: read_lonlat_csv(p, FRAME), valid_population),
    "ascii_grid": ("pop.asc", ASC, lambda p: read_raster(p, **PLACE), valid_population),
    "geotiff": ("pop.tif", geotiff_bytes, lambda p: read_geotiff(p, **PLACE), valid_population),
    "runways_csv": ("runways.csv", RUNWAYS_CSV, lambda p: read_runway(p, "EGLL", "27L"), valid_frame),
    "trajectory_json": ("trajectory.json", TRAJECTORY_JSON, lambda p: read_trajectory(str(p)),
                        valid_control_points),
    "routes_json": ("routes.json", ROUTES_JSON, lambda p: read_routes(str(p), ROUTE_FLIGHTS), valid_routes),
    "routes_csv": ("routes.csv", ROUTES_CSV, lambda p: read_routes(str(p), ROUTE_FLIGHTS), valid_routes),
    "traffic_yaml": ("night.yaml", TRAFFIC_YAML, read_traffic, valid_traffic),
    "traffic_csv": ("night.csv", TRAFFIC_CSV, read_traffic, valid_traffic),
    "traffic_shared_yaml": ("shared.yaml", TRAFFIC_SHARED_YAML, read_traffic, valid_traffic),
    "track_csv": ("track.csv", TRACK_CSV, lambda p: read_track(p, None), valid_track),
    "waypoints_csv": ("waypoints.csv", WAYPOINTS_CSV, lambda p: read_track(p, None), valid_track),
    "study_yaml": ("study.yaml", STUDY_YAML, load_spec, valid_study),
    "checkpoint": ("checkpoint.npz", checkpoint_bytes,
                   lambda p: rundir.load_checkpoint(p, "ga", TinyState, "abc"), valid_checkpoint),
    "result_json": ("result.json", RESULT_JSON, rundir.read_result, anything),
    "trajectory_csv": ("trajectory.csv", TRAJECTORY_CSV, rundir.read_trajectory_csv, anything),
    "observers_csv": ("observers.csv", POINTS_CSV, rundir.read_observers_csv, anything),
    "convergence_csv": ("convergence.csv", CONVERGENCE_CSV, rundir.read_convergence_csv, anything),
}


def _reader(name: str, work: Path):
    file_name, valid, read, check = READERS[name]
    folder = _folder(work, name)
    if callable(valid):
        valid = valid(folder)
    path = folder / file_name
    path.write_bytes(valid)
    check(read(path))  # the valid file reads (and whatever the reader imports is imported)
    return path, valid, read, check


@pytest.mark.parametrize("name", list(READERS))
def test_reader_survives_near_valid_mutations(work, name):
    path, valid, read, check = _reader(name, work)

    @settings(FUZZ, max_examples=EXAMPLES // SLOW_READERS.get(name, 1))
    @given(data=near_valid(valid))
    def fuzz(data):
        check_read(path, data, read, check)

    fuzz()


@pytest.mark.parametrize("name", list(READERS))
def test_reader_survives_random_bytes(work, name):
    path, _, read, check = _reader(name, work)

    @settings(FUZZ, max_examples=max(EXAMPLES // 3, 10))
    @given(data=random_bytes())
    def fuzz(data):
        check_read(path, data, read, check)

    fuzz()


def test_prj_beside_an_ascii_grid_survives_mutations(work):
    """The ``.prj`` beside a grid that says nothing of its coordinate system (a runway scenario
    reprojects it): damaged, it is refused in one line naming it, or it still reads."""
    folder = _folder(work, "prj")
    grid, prj = folder / "pop.asc", folder / "pop.prj"
    grid.write_bytes(GEO_ASC)
    prj.write_bytes(PRJ)
    read = lambda _: read_raster_in_frame(grid, FRAME)  # noqa: E731
    valid_population(read(prj))

    @settings(FUZZ, max_examples=EXAMPLES // SLOW_READERS["prj"])
    @given(data=st.one_of(near_valid(PRJ), random_bytes()))
    def fuzz(data):
        path = prj
        path.write_bytes(data)
        before = digests(folder)
        try:
            with time_limit(HANG_S), np.errstate(all="ignore"):
                out = read(path)
        except InputError as err:
            message = str(err)
            assert len(message.splitlines()) == 1, repr(message)
            assert str(prj) in message, message
        else:
            valid_population(out)
        assert digests(folder) == before

    fuzz()


# --------------------------------------------------------------------------------------------
# The command lines: exit status 2, one error line, nothing written


def _cli(module: str, args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", module, *args], cwd=cwd, capture_output=True, text=True,
                          env={**os.environ, "PYTHONUNBUFFERED": "1"}, timeout=240)


def _refused(res: subprocess.CompletedProcess, named: Path) -> None:
    out = res.stdout + res.stderr
    assert res.returncode == 2, out
    assert "Traceback" not in out, out
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    assert str(named.name) in lines[0], lines[0]


# a few damages per entry point, each one the fuzzing above found or one of its kinds
POPULATION_DAMAGES = [b"x_m,y_m,residents\n-40000,0,10\n-30000,0,1e400\n",
                      b"x_m,y_m,residents\n-40000,0,1e308\n-30000,0,1e308\n",
                      b"x_m,y_m\xff,residents\n-40000,0,10\n"]
RUNWAY_DAMAGES = [RUNWAYS_CSV.replace(b"51.464957", b"95.1"),
                  RUNWAYS_CSV.replace(b"-0.434048,77,270", b"-0.434048,77,nan")]
TRAFFIC_DAMAGES = [TRAFFIC_YAML.replace(b"count: 4", b"count: " + b"9" * 400),
                   TRAFFIC_YAML.replace(b"aircraft: b747_400", b"aircraft: .inf"),
                   b"routes: 2001-02-30\n"]
STUDY_DAMAGES = [STUDY_YAML.replace(b"poll_s: 0.5", b"poll_s: .nan"), b"[" * 3000,
                 STUDY_YAML.replace(b"name: fuzz_small", b"name: 2001-02-30")]


def _unchanged(folder: Path, before: dict[str, str]) -> None:
    assert digests(folder) == before, "a refused command wrote or changed a file"


@pytest.mark.parametrize("i", range(len(POPULATION_DAMAGES)))
def test_evaluate_refuses_a_damaged_population_file(tmp_path, i):
    (tmp_path / "pop.csv").write_bytes(POPULATION_DAMAGES[i])
    before = digests(tmp_path)
    res = _cli("jaxarrival.evaluate", ["population=file", "population.path=pop.csv", "output=out.json"], tmp_path)
    _refused(res, tmp_path / "pop.csv")
    _unchanged(tmp_path, before)


@pytest.mark.parametrize("i", range(len(RUNWAY_DAMAGES)))
def test_runway_scenario_refuses_a_damaged_runways_csv(tmp_path, i):
    (tmp_path / "runways.csv").write_bytes(RUNWAY_DAMAGES[i])
    before = digests(tmp_path)
    res = _cli("jaxarrival.evaluate", ["scenario=ourairports", "scenario.runway.runways_csv=runways.csv",
                                       "scenario.runway.airport=EGLL", "scenario.runway.ident=27L",
                                       "output=out.json"], tmp_path)
    _refused(res, tmp_path / "runways.csv")
    _unchanged(tmp_path, before)


@pytest.mark.parametrize("i", range(len(TRAFFIC_DAMAGES)))
def test_evaluate_refuses_a_damaged_traffic_file(tmp_path, i):
    (tmp_path / "night.yaml").write_bytes(TRAFFIC_DAMAGES[i])
    before = digests(tmp_path)
    res = _cli("jaxarrival.evaluate", ["traffic=night.yaml", "output=out.json"], tmp_path)
    _refused(res, tmp_path / "night.yaml")
    _unchanged(tmp_path, before)


@pytest.mark.parametrize("i", range(len(STUDY_DAMAGES)))
def test_study_refuses_a_damaged_study_file(tmp_path, i):
    (tmp_path / "study.yaml").write_bytes(STUDY_DAMAGES[i])
    before = digests(tmp_path)
    res = _cli("jaxarrival.study", ["study.yaml"], tmp_path)
    _refused(res, tmp_path / "study.yaml")
    _unchanged(tmp_path, before)


def test_resume_refuses_a_damaged_checkpoint(tmp_path):
    """A tiny run, its checkpoint damaged three ways: resume refuses each in one line and
    changes nothing in the run directory."""
    write_small_grid(tmp_path / "grid.csv")
    args = ["optimizer=small", "optimizer.generations=2", "optimizer.polish.enabled=false", "figures=false",
            "population=file", "population.path=grid.csv", "pbn.enabled=false"]
    run = tmp_path / "run"
    res = _cli("jaxarrival.optimize", [*args, f"hydra.run.dir={run}"], tmp_path)
    assert res.returncode == 0, res.stdout + res.stderr
    ckpt = run / rundir.CHECKPOINT
    good = ckpt.read_bytes()
    for damaged in (good[: len(good) // 2], good[:200] + b"\x00" * 64 + good[264:], b"PK\x03\x04" + b"\x00" * 40):
        ckpt.write_bytes(damaged)
        before = digests(run)
        res = _cli("jaxarrival.optimize", [*args, f"resume={run}"], tmp_path)
        _refused(res, ckpt)
        _unchanged(run, before)


# --------------------------------------------------------------------------------------------
# Regressions: the bugs the fuzzing found, each a fixed example (a traceback before the fix)


def _refusal(read, path: Path, data: bytes, words: str) -> None:
    path.write_bytes(data)
    with pytest.raises(InputError) as err:
        read(path)
    message = str(err.value)
    assert len(message.splitlines()) == 1 and str(path) in message and words in message, message


def test_routes_json_with_an_int_beyond_a_float_is_refused(tmp_path):
    # was OverflowError from np.asarray(..., float64): found by the fuzzing under hypothesis 6.177
    _refusal(lambda p: read_routes(str(p), ROUTE_FLIGHTS), tmp_path / "routes.json",
             ('{"routes": {"east": {"b747_400": {"x_m": [' + "9" * 400 + ', -30000.0, -11341.0], '
              '"y_m": [12000.0, 5000.0, 0.0], "h_m": [3048.0, 1800.0, 609.6]}}}}').encode(),
             "routes.east.b747_400: needs x_m, y_m, h_m lists of numbers")


def test_trajectory_json_with_an_int_beyond_a_float_is_refused(tmp_path):
    big = "9" * 400  # was OverflowError from math.isfinite
    _refusal(lambda p: read_trajectory(str(p)), tmp_path / "t.json",
             f'{{"x_m": [1, 2, {big}], "y_m": [1, 2, 3], "h_m": [1, 2, 3]}}'.encode(), "x_m[2] is not finite")
    _refusal(lambda p: read_trajectory(str(p)), tmp_path / "t.json",  # was ValueError (4300 digits)
             f'{{"x_m": [1, 2, {"9" * 5000}], "y_m": [1, 2, 3], "h_m": [1, 2, 3]}}'.encode(), "not valid JSON")
    _refusal(rundir.read_result, tmp_path / "result.json", f'{{"awakenings": {"9" * 5000}}}'.encode(),
             "not valid JSON")


def test_traffic_file_numbers_beyond_a_float_and_bad_yaml_are_refused(tmp_path):
    path = tmp_path / "night.yaml"
    # each was a traceback: OverflowError, OverflowError, ValueError, ValueError, RecursionError
    _refusal(read_traffic, path, TRAFFIC_YAML.replace(b"count: 4", b"count: " + b"9" * 400), "count: must be")
    _refusal(read_traffic, path, TRAFFIC_YAML.replace(b"aircraft: b747_400", b"aircraft: .inf"),
             "aircraft must name a type")
    _refusal(read_traffic, path, TRAFFIC_YAML.replace(b"count: 4", b"count: " + b"9" * 5000), "not valid YAML")
    _refusal(read_traffic, path, b"routes: 2001-02-30\n", "not valid YAML (day is out of range")
    _refusal(read_traffic, path, b"[" * 3000, "not valid YAML")  # was seconds in pure-Python PyYAML
    _refusal(read_traffic, path, TRAFFIC_YAML.replace(b"x_m: -57869.0", b"x_m: " + b"9" * 400), "point.x_m")


def test_study_file_non_finite_settings_and_bad_yaml_are_refused(tmp_path):
    path = tmp_path / "study.yaml"
    _refusal(load_spec, path, STUDY_YAML.replace(b"poll_s: 0.5", b"poll_s: .nan"),
             "study.poll_s: expected a number, got nan")
    _refusal(load_spec, path, STUDY_YAML.replace(b"poll_s: 0.5", b"poll_s: " + b"9" * 400), "study.poll_s")
    _refusal(load_spec, path, STUDY_YAML.replace(b"name: fuzz_small", b"name: 2001-02-30"), "not valid YAML")
    _refusal(load_spec, path, b"[" * 3000, "not valid YAML")
    _refusal(load_spec, path, STUDY_YAML.replace(b"name: fuzz_small", b'name: "fuzz_small\\n"'), "name:")
    _refusal(load_spec, path, STUDY_YAML.replace(b"output: studies/fuzz_small", b'output: "a\\0b"'), "output")


def test_runways_csv_out_of_range_or_damaged_numbers_name_the_file(tmp_path):
    path = tmp_path / "runways.csv"
    read = lambda p: read_runway(p, "EGLL", "27L")  # noqa: E731
    # was 'scenario.runway.latitude_deg: must be a finite number, got nan', the file unnamed
    _refusal(read, path, RUNWAYS_CSV.replace(b"51.464957", b"95.1"), "not a latitude in (-90, 90)")
    # was read as no heading (the course taken from the other end)
    _refusal(read, path, RUNWAYS_CSV.replace(b"-0.434048,77,270", b"-0.434048,77,nan"),
             "column he_heading_degT: 'nan' is not a finite number")


def test_message_with_a_line_break_from_the_file_stays_one_line(tmp_path):
    path = tmp_path / "runways.csv"
    _refusal(lambda p: read_runway(p, "EGLL", "XX"), path, RUNWAYS_CSV.replace(b'"09R"', b'"0\n9R"'),
             "it has: 0\\n9R, 27L")
    path = tmp_path / "study.yaml"
    _refusal(load_spec, path, STUDY_YAML + b'"x\\ny": 1\n', "x\\ny: unknown key")
    assert str(InputError("a\nb\rc\x85d\u2028e")) == "a\\nb\\rc\\x85d\\u2028e"


def test_residents_adding_up_beyond_a_float_are_refused(tmp_path):
    # each count finite, the total inf: was accepted (the cost inf for every trajectory)
    _refusal(read_csv, tmp_path / "pop.csv", b"x_m,y_m,residents\n1,2,1e308\n3,4,1e308\n", "add up to more")
    _refusal(lambda p: read_lonlat_csv(p, FRAME), tmp_path / "points.csv",
             b"lat,lon,pop\n52.3,4.7,1e308\n52.3,4.8,1e308\n", "add up to more")
    _refusal(lambda p: read_raster(p, **PLACE), tmp_path / "pop.asc",
             ASC.replace(b"0 1 2 3", b"0 1e308 1e308 3"), "add up to more")


def test_ascii_grid_with_a_huge_ncols_is_refused_before_the_array_is_made(tmp_path):
    # was MemoryError: the (nrows, ncols) array was made before the rows were counted (with a
    # cell limit above the header's claim, so that the rows are counted at all)
    from jaxarrival.limits import Limits

    _refusal(lambda p: read_raster(p, **PLACE, limits=Limits(max_raster_cells=10**13)), tmp_path / "pop.asc",
             ASC.replace(b"ncols 4", b"ncols 1000000000000"), "4 values, but ncols is 1000000000000")
