"""Size limits (issue #28): a file too big is refused in one line, naming the size, the limit and
how to raise it, before the memory is used; a population of millions of observers is evaluated
in bounded memory."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import tracemalloc

import jax
import numpy as np
import pytest

from jaxarrival.cli.common import run_cli
from jaxarrival.cli.evaluate import main as evaluate_main
from jaxarrival.config import load_config
from jaxarrival.errors import InputError
from jaxarrival.geo.runway import read_runway
from jaxarrival.io.atomic import atomic_write_json
from jaxarrival.limits import Limits
from jaxarrival.populations import load_population
from jaxarrival.populations.ascii_grid import read_ascii_grid
from jaxarrival.populations.base import iter_lines
from jaxarrival.populations.points import read_csv

RUNWAY = {"threshold_x_m": 0.0, "threshold_y_m": 0.0, "runway_heading_deg": 90.0}
RUNWAYS_HEADER = ('"id","airport_ref","airport_ident","length_ft","width_ft","surface","lighted","closed",'
                  '"le_ident","le_latitude_deg","le_longitude_deg","le_elevation_ft","le_heading_degT",'
                  '"le_displaced_threshold_ft","he_ident","he_latitude_deg","he_longitude_deg",'
                  '"he_elevation_ft","he_heading_degT","he_displaced_threshold_ft"\n')


def evaluate(argv, capsys) -> tuple[int, str]:
    """``python -m jaxarrival.evaluate *argv`` in this process: (exit status, stderr); the
    process's x64 setting is put back."""
    x64 = jax.config.jax_enable_x64
    try:
        with pytest.raises(SystemExit) as done:
            run_cli(evaluate_main, list(argv))
    finally:
        jax.config.update("jax_enable_x64", x64)
    return done.value.code, capsys.readouterr().err


def refused(argv, capsys, tmp_path, *words) -> str:
    """The evaluate command refuses ``argv``: exit 2, one line with each of ``words``, no output."""
    out = tmp_path / "out.json"
    code, err = evaluate([*argv, f"output={out}"], capsys)
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    for word in words:
        assert word in lines[0], (word, lines[0])
    assert not out.exists() and not [p for p in tmp_path.iterdir() if p.name.startswith(".out.json")]
    return lines[0]


def write_csv(path, n: int) -> None:
    rows = "\n".join(f"{-40000 + 10 * i},{i % 7 * 100},{1 + i % 3}" for i in range(n))
    path.write_text(f"x_m,y_m,residents\n{rows}\n")


# --------------------------------------------------------------------------------------------
# The settings


def test_defaults_are_the_documented_ones():
    for name in ("config", "evaluate"):
        typed, _ = load_config(name, [])
        assert Limits.from_config(typed.limits) == Limits()
    assert Limits() == Limits(max_input_file_mb=1024, max_observers=10_000_000, max_raster_cells=50_000_000)


@pytest.mark.parametrize("override, words", [
    ("limits.max_obsevers=5", "limits.max_obsevers"),
    ("limits.max_observers=0", "limits.max_observers: must be a whole number >= 1"),
    ("limits.max_raster_cells=1.5", "limits.max_raster_cells"),
    ("limits.max_input_file_mb=-1", "limits.max_input_file_mb: must be positive"),
])
def test_a_bad_limit_is_one_line(override, words):
    with pytest.raises(InputError, match=words.replace(".", r"\.")) as err:
        load_config("evaluate", [override])
    assert "\n" not in str(err.value)


# --------------------------------------------------------------------------------------------
# Refusals from the command line: one line, exit status 2, nothing written


def test_csv_of_too_many_rows_is_refused_with_its_count(tmp_path, capsys):
    pop = tmp_path / "obs.csv"
    write_csv(pop, 40)
    refused(["population=file", f"population.path={pop}", "limits.max_observers=25"], capsys, tmp_path,
            f"{pop}: 40 observers, more than limits.max_observers = 25",
            "(raise it: limits.max_observers=40)")


@pytest.mark.parametrize("end", ["\n", "\r\n"])
def test_csv_of_too_many_rows_is_refused_before_any_is_parsed(tmp_path, monkeypatch, end):
    import jaxarrival.populations.points as points

    def unparsed(*args, **kwargs):
        raise AssertionError("a row was parsed before the row count")

    monkeypatch.setattr(points, "finite_fields", unparsed)
    pop = tmp_path / "obs.csv"
    pop.write_bytes(("x_m,y_m,residents" + end + end.join(["1,2,3"] * 30) + end + end).encode())
    with pytest.raises(InputError, match="30 observers, more than limits.max_observers = 29"):
        read_csv(pop, Limits(max_observers=29))


@pytest.mark.parametrize("reader", ["points", "lonlat"])
def test_csv_of_too_many_rows_is_refused_before_its_text_is_read(tmp_path, monkeypatch, reader):
    """A 20-million-row CSV within the byte limit is counted a line at a time from the file, not
    from its text (which, with its bytes while decoded, peaked at 1.0 GiB)."""
    import jaxarrival.populations.lonlat as lonlat
    import jaxarrival.populations.points as points
    from jaxarrival.geo import RunwayFrame

    module = {"points": points, "lonlat": lonlat}[reader]

    def unread(*args, **kwargs):
        raise AssertionError("the text was read before the row count")

    monkeypatch.setattr(module, "read_text", unread)
    pop = tmp_path / "obs.csv"
    header, row = ("x_m,y_m,residents", "1,2,3") if reader == "points" else ("lat,lon,pop", "52.3,4.7,10")
    pop.write_text(header + "\n" + "\n\n".join([row] * 30) + "\n")  # blank lines: not observers
    frame = RunwayFrame(latitude_deg=52.3, longitude_deg=4.76, elevation_m=0.0, course_true_deg=180.0)
    read = ((lambda lim: points.read_csv(pop, lim)) if reader == "points"
            else (lambda lim: lonlat.read_lonlat_csv(pop, frame, limits=lim)))
    with pytest.raises(InputError, match="30 observers, more than limits.max_observers = 29"):
        read(Limits(max_observers=29))
    with pytest.raises(AssertionError, match="the text was read"):  # 59 line feeds, 30 rows: read
        read(Limits(max_observers=30))


def test_csv_of_old_mac_lines_is_counted_when_the_limit_is_reached(tmp_path):
    pop = tmp_path / "obs.csv"
    pop.write_bytes(("x_m,y_m,residents\r" + "1,2,3\r" * 30).encode())  # no \n to count
    with pytest.raises(InputError, match="30 observers, more than limits.max_observers = 29"):
        read_csv(pop, Limits(max_observers=29))
    assert read_csv(pop, Limits(max_observers=30)).x_m.size == 30


def test_csv_over_the_file_size_limit_is_refused_before_it_is_read(tmp_path, capsys, monkeypatch):
    pop = tmp_path / "obs.csv"
    write_csv(pop, 100)  # about 2 kB
    import jaxarrival.populations.points as points

    def unread(*args, **kwargs):
        raise AssertionError("read before the size check")

    monkeypatch.setattr(points, "read_text", unread)
    refused(["population=file", f"population.path={pop}", "limits.max_input_file_mb=0.001"], capsys, tmp_path,
            f"population CSV {pop}: {pop.stat().st_size} bytes, more than limits.max_input_file_mb = 0.001 MiB",
            "(raise it: limits.max_input_file_mb=1)")


def test_ascii_grid_header_of_1e10_cells_is_refused_by_its_size(tmp_path, capsys):
    grid = tmp_path / "huge.asc"
    grid.write_text("ncols 100000\nnrows 100000\nxllcorner 0\nyllcorner 0\ncellsize 100\n1 2 3\n")
    refused(["population=raster", f"population.path={grid}", "population.threshold_x_m=0",
             "population.threshold_y_m=0", "population.runway_heading_deg=90"], capsys, tmp_path,
            f"{grid}: 100000 x 100000 = 1e+10 cells, more than limits.max_raster_cells = 5e+07",
            "(raise it: limits.max_raster_cells=10000000000)")


def test_ascii_grid_header_beyond_any_float_is_refused_in_one_line(tmp_path, capsys):
    """Found by tests/test_fuzz_readers.py: a 400-digit ncols overflowed the message's float."""
    grid = tmp_path / "huge.asc"
    grid.write_text(f"ncols {'9' * 400}\nnrows 3\nxllcorner 0\nyllcorner 0\ncellsize 100\n1 2 3\n")
    refused(["population=raster", f"population.path={grid}", "population.threshold_x_m=0",
             "population.threshold_y_m=0", "population.runway_heading_deg=90"], capsys, tmp_path,
            f"{grid}: 3 x a 400-digit number = a 401-digit number cells, more than limits.max_raster_cells",
            "(no limit can be set that high: the file's header is wrong)")


def test_ascii_grid_over_a_low_cell_limit_is_refused_before_its_cells_are_kept(tmp_path):
    grid = tmp_path / "g.asc"
    grid.write_text("ncols 4\nnrows 3\nxllcorner 0\nyllcorner 0\ncellsize 100\n"
                    + "1 2 3 4\n" * 2 + "1 2 x 4\n")  # a bad cell it never gets to
    with pytest.raises(InputError, match=r"3 x 4 = 12 cells, more than limits.max_raster_cells = 11 "
                                         r"\(raise it: limits.max_raster_cells=12\)"):
        read_ascii_grid(grid, **RUNWAY, limits=Limits(max_raster_cells=11))
    assert read_ascii_grid(_good_grid(tmp_path), **RUNWAY, limits=Limits(max_raster_cells=12)).x_m.size == 12


def _good_grid(tmp_path):
    grid = tmp_path / "ok.asc"
    grid.write_text("ncols 4\nnrows 3\nxllcorner 0\nyllcorner 0\ncellsize 100\n" + "1 2 3 4\n" * 3)
    return grid


def test_raster_of_more_observers_than_the_limit_is_refused(tmp_path):
    grid = _good_grid(tmp_path)
    with pytest.raises(InputError, match=r"12 observers, more than limits.max_observers = 11"):
        read_ascii_grid(grid, **RUNWAY, limits=Limits(max_observers=11))


def test_geotiff_over_the_cell_limit_is_refused_before_its_band_is_read(tmp_path, capsys, monkeypatch):
    rasterio = pytest.importorskip("rasterio")
    from rasterio.transform import from_origin

    tif = tmp_path / "pop.tif"
    with rasterio.open(tif, "w", driver="GTiff", height=20, width=30, count=1, dtype="float32",
                       transform=from_origin(-60000, 20000, 1000, 1000)) as dst:
        dst.write(np.ones((1, 20, 30), np.float32))

    def unread(self, *args, **kwargs):
        raise AssertionError("the band was read before the size check")

    monkeypatch.setattr(rasterio.io.DatasetReader, "read", unread)
    refused(["population=raster", f"population.path={tif}", "population.threshold_x_m=0",
             "population.threshold_y_m=0", "population.runway_heading_deg=90",
             "limits.max_raster_cells=599"], capsys, tmp_path,
            f"{tif}: 20 x 30 = 600 cells, more than limits.max_raster_cells = 599",
            "(raise it: limits.max_raster_cells=600)")


def test_geotiff_claiming_1e10_cells_is_refused_with_the_default_limit(tmp_path, capsys):
    rasterio = pytest.importorskip("rasterio")
    from rasterio.transform import from_origin

    tif = tmp_path / "huge.tif"  # 10^5 x 10^5 cells of which none is written: 0.5 MB on disk
    with rasterio.open(tif, "w", driver="GTiff", width=100_000, height=100_000, count=1, dtype="uint8",
                       tiled=True, blockxsize=512, blockysize=512, SPARSE_OK=True,
                       transform=from_origin(-80000, 30000, 1, 1)):
        pass
    assert tif.stat().st_size < 2 ** 20
    refused(["population=raster", f"population.path={tif}", "population.threshold_x_m=0",
             "population.threshold_y_m=0", "population.runway_heading_deg=90"], capsys, tmp_path,
            f"{tif}: 100000 x 100000 = 1e+10 cells, more than limits.max_raster_cells = 5e+07",
            "(raise it: limits.max_raster_cells=10000000000)")


@pytest.mark.parametrize("n", [22, pytest.param(1_000_000, marks=pytest.mark.slow)])
def test_trajectory_of_too_many_control_points_is_refused_by_its_count(tmp_path, capsys, n):
    traj = tmp_path / "traj.json"
    points = [0.0] * n
    traj.write_text(json.dumps({"x_m": points, "y_m": points, "h_m": points}))
    refused([f"trajectory={traj}"], capsys, tmp_path,
            f"x_m has {n} control points, more than 21 (order 20, the highest parameterization.order)")


def test_trajectory_over_the_file_size_limit_is_refused(tmp_path, capsys):
    traj = tmp_path / "traj.json"
    traj.write_text(json.dumps({k: [1.0] * 21 for k in ("x_m", "y_m", "h_m")}) + " " * 2000)
    refused([f"trajectory={traj}", "limits.max_input_file_mb=0.001"], capsys, tmp_path,
            f"trajectory file {traj}: {traj.stat().st_size} bytes, more than limits.max_input_file_mb = 0.001 MiB")


def test_runways_csv_of_a_gigabyte_is_read_in_bounded_memory(tmp_path, capsys):
    runways = tmp_path / "runways.csv"
    with open(runways, "w") as fh:
        fh.write(RUNWAYS_HEADER)
        fh.truncate(2 ** 30)  # a gigabyte, sparse: one line of NUL bytes after the header
    tracemalloc.start()
    try:
        with pytest.raises(InputError, match="a line longer than 65536 characters") as err:
            read_runway(runways, "EDDF", "25C")
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 16 * 2 ** 20, peak  # bytes: the old reader held the gigabyte line
    assert "\n" not in str(err.value)
    refused(["scenario=ourairports", f"scenario.runway.runways_csv={runways}", "scenario.runway.airport=EDDF",
             "scenario.runway.ident=25C", "scenario.initial.angle_off_centreline_deg=0"], capsys, tmp_path,
            "scenario.runway.runways_csv", "a line longer than 65536 characters")


def test_runways_csv_streamed_still_finds_the_runway(tmp_path):
    sample = os.path.join(os.path.dirname(__file__), "..", "jaxarrival", "data", "examples",
                          "runways_sample.csv")
    frame = read_runway(sample, "EDDF", "25C")
    assert frame.ident == "25C" and frame.airport == "EDDF"


# --------------------------------------------------------------------------------------------
# Bounded memory


def test_csv_reader_keeps_eight_bytes_a_number(tmp_path):
    pop = tmp_path / "obs.csv"
    write_csv(pop, 50_000)  # 0.6 MB of text
    tracemalloc.start()
    try:
        got = read_csv(pop)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert got.x_m.size == 50_000 and got.x_m[3] == -39970.0 and got.residents[4] == 2.0
    # the text (and its bytes while it is decoded) and 3 x 8 bytes a row twice (the columns and
    # their arrays): 3.0 MiB; with a list of lines and a list of tuples of floats: 10.8 MiB
    assert peak < 5 * 2 ** 20, peak


def test_ascii_grid_keeps_its_lines_not_a_string_a_cell(tmp_path):
    from jaxarrival.populations.ascii_grid import parse_ascii_grid

    n = 300
    cells = np.random.default_rng(0).integers(0, 5000, (n, n))
    grid = tmp_path / "g.asc"
    grid.write_text(f"ncols {n}\nnrows {n}\nxllcorner 0\nyllcorner 0\ncellsize 100\n"
                    + "\n".join(" ".join(str(v) for v in row) for row in cells) + "\n")  # 0.4 MB
    tracemalloc.start()
    try:
        values = parse_ascii_grid(grid, "g")[0]
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert np.array_equal(values, cells)
    # the text, its lines and the (300, 300) values and masks: 1.9 MiB; with a str a cell
    # kept: 6.7 MiB (about 60 bytes a cell: 3.5 GiB at the default limits.max_raster_cells)
    assert peak < 3.5 * 2 ** 20, peak


def test_points_csv_over_the_observer_limit(tmp_path, monkeypatch):
    from jaxarrival.geo import RunwayFrame
    from jaxarrival.populations import lonlat

    pts = tmp_path / "pts.csv"
    pts.write_text("lat,lon,pop\n" + "52.3,4.7,10\n" * 6)
    frame = RunwayFrame(latitude_deg=52.3, longitude_deg=4.76, elevation_m=0.0, course_true_deg=180.0)
    assert lonlat.read_lonlat_csv(pts, frame, limits=Limits(max_observers=6)).x_m.size == 6

    def unparsed(*args, **kwargs):
        raise AssertionError("a row was parsed before the row count")

    monkeypatch.setattr(lonlat, "finite_fields", unparsed)
    with pytest.raises(InputError, match=r"6 observers, more than limits.max_observers = 5"):
        lonlat.read_lonlat_csv(pts, frame, limits=Limits(max_observers=5))


def test_map_of_more_cells_than_the_observer_limit_is_refused(tmp_path):
    from jaxarrival.populations.maps import PAPER_MAP_GEOMETRY

    grid = tmp_path / "map.txt"
    grid.write_text("....\n.##.\n....\n")
    cfg = {"kind": "map", "path": str(grid), **PAPER_MAP_GEOMETRY}
    with pytest.raises(InputError, match=r"12 observers, more than limits.max_observers = 11"):
        load_population(cfg, limits=Limits(max_observers=11))
    assert load_population(cfg, limits=Limits(max_observers=12)).x_m.size == 12
    with pytest.raises(InputError, match=r"population map .*: \d+ bytes, more than limits.max_input_file_mb"):
        load_population(cfg, limits=Limits(max_input_file_mb=1e-6))


def test_load_population_passes_the_limits_on(tmp_path):
    pop = tmp_path / "obs.csv"
    write_csv(pop, 7)
    cfg = {"kind": "csv", "path": str(pop)}
    assert load_population(cfg).x_m.size == 7
    with pytest.raises(InputError, match="more than limits.max_observers = 6"):
        load_population(cfg, limits=Limits(max_observers=6))


@pytest.mark.parametrize("text", ["", "a", "a\n", "a\r\nb", "a\rb\n\n", "\x0bx\x0cy\x1c\x1d\x1e\x85z",
                                  "a\u2028b\u2029", "\n\n", "x,y\r\n1,2\r"])
def test_iter_lines_is_splitlines(text):
    assert list(iter_lines(text)) == text.splitlines()


def test_json_written_as_it_is_encoded_is_json_dumps(tmp_path):
    data = {"a": [1.5, float("inf"), -float("inf")], "b": {"c": "\u00e9", "d": None, "e": [[], {}]},
            "f": list(range(70_000))}
    out = tmp_path / "x.json"
    atomic_write_json(out, data)
    assert out.read_bytes() == (json.dumps(data, indent=1) + "\n").encode()


PEAK_SCRIPT = textwrap.dedent("""
    import resource, subprocess, sys
    limit = int(sys.argv[1])
    def cap():
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    done = subprocess.run(sys.argv[2:], preexec_fn=cap, capture_output=True, text=True)
    peak_kib = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    print(done.stdout)
    print(done.returncode, peak_kib)
    sys.stderr.write(done.stderr[-2000:])
""")


@pytest.mark.slow
def test_three_million_observers_evaluate_in_4_gb(tmp_path):
    """The float64 report of 3 000 000 observers in a process that may use 4 GiB of address
    space; its peak resident memory stays under 2.5 GiB (3.2 GiB before the CSV reader and the
    JSON writer were bounded)."""
    n = 3_000_000
    rng = np.random.default_rng(0)
    pop = tmp_path / "pop.csv"
    with open(pop, "w") as fh:
        fh.write("x_m,y_m,residents\n")
        np.savetxt(fh, np.column_stack([rng.uniform(-80e3, 10e3, n), rng.uniform(-30e3, 30e3, n),
                                        rng.uniform(0.0, 10.0, n)]), fmt="%.1f", delimiter=",")
    out = tmp_path / "out.json"
    done = subprocess.run(
        [sys.executable, "-c", PEAK_SCRIPT, str(4 * 2 ** 30), sys.executable, "-m", "jaxarrival.evaluate",
         "population=file", f"population.path={pop}", f"output={out}"],
        capture_output=True, text=True, timeout=1800)
    *summary, last = done.stdout.strip().splitlines()
    code, peak_kib = (int(v) for v in last.split())
    assert code == 0, done.stderr
    assert peak_kib < 2.5 * 2 ** 20, peak_kib
    row = next(line for line in summary if line.startswith("pop.csv")).split()
    assert float(row[1]) > 0.0  # awakenings
    with open(out, "rb") as fh:  # the report's end: written whole
        fh.seek(-300, os.SEEK_END)
        assert fh.read().rstrip().endswith(b"}")


def test_a_run_config_leaves_the_limits_out():
    """Raising a limit to resume a run is not another run (config.json, the resume check)."""
    from jaxarrival.io.rundir import run_config

    cfg = run_config({"population": {"kind": "builtin"}, "limits": {"max_observers": 5}, "hydra": {}}, None)
    assert cfg == {"population": {"kind": "builtin"}}
