"""From the optimum to a PBN procedure (jaxarrival/procedure; docs/procedures.md)."""

from __future__ import annotations

import importlib.util
import json
import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from jaxarrival.procedure.fit import Criteria, Track, check, fit_legs, leg_speeds, min_radius
from jaxarrival.procedure.legs import distance_to_path, make_path, sample

ROOT = Path(__file__).resolve().parent.parent


def test_fillet_geometry_is_tangent_and_of_the_right_length():
    path = make_path([0.0, 0.0], [[10000.0, 0.0]], [10000.0, 10000.0], [2000.0])
    assert path.valid and path.turns == 1
    assert math.isclose(path.turn[0], math.pi / 2)                   # a left turn of 90 deg
    np.testing.assert_allclose(path.arc_start[0], [8000.0, 0.0])      # r tan(45 deg) before W_1
    np.testing.assert_allclose(path.arc_end[0], [10000.0, 2000.0])
    np.testing.assert_allclose(path.centres[0], [8000.0, 2000.0])
    assert math.isclose(path.total_length_m, 8000 + math.pi * 1000 + 8000)
    xy, course, kappa = sample(path, np.array([8000.0 + math.pi * 500.0]))  # the arc's middle
    assert math.isclose(np.hypot(*(xy[0] - path.centres[0])), 2000.0, rel_tol=1e-12)
    assert math.isclose(course[0], math.pi / 4) and math.isclose(kappa[0], 1 / 2000.0)
    # continuity at every leg end
    b = np.cumsum(path.lengths)[:-1]
    p1, _, _ = sample(path, b - 1e-6)
    p2, _, _ = sample(path, b + 1e-6)
    np.testing.assert_allclose(p1, p2, atol=1e-4)


def test_distance_to_path_against_brute_force():
    path = make_path([0.0, 0.0], [[10000.0, 0.0], [12000.0, 9000.0]], [2000.0, 15000.0], [1500.0, 2500.0])
    dense, _, _ = sample(path, np.linspace(0.0, path.total_length_m, 200001))
    pts = np.random.default_rng(0).uniform([-2000, -3000], [16000, 17000], size=(100, 2))
    brute = np.hypot(pts[:, None, 0] - dense[None, :, 0], pts[:, None, 1] - dense[None, :, 1]).min(1)
    np.testing.assert_allclose(distance_to_path(path, pts), brute, atol=0.2)


def test_leg_speeds_are_the_extremes_over_each_leg():
    """Each arc's and each straight leg's largest ground speed and each arc's smallest bank
    limit over the track points between the leg's ends (the last leg's reaching the last point)."""
    path = make_path([0.0, 0.0], [[10000.0, 0.0], [12000.0, 9000.0]], [2000.0, 15000.0], [1500.0, 2500.0])
    s = np.linspace(0.0, path.total_length_m, 400)
    xy, course, _ = sample(path, s)
    rng = np.random.default_rng(2)
    track = Track(xy, s, course, rng.uniform(60.0, 140.0, s.size), rng.uniform(0.3, 0.5, s.size))
    track.ground_speed[-1] = 200.0  # the fastest point is the last: the last leg must see it
    arc, tf, bank = leg_speeds(path, track)

    def near(p):
        return int(np.argmin(np.hypot(xy[:, 0] - p[0], xy[:, 1] - p[1])))

    a = [near(p) for p in path.arc_start]
    b = [near(p) for p in path.arc_end]
    np.testing.assert_array_equal(arc, [track.ground_speed[i:j + 1].max() for i, j in zip(a, b)])
    np.testing.assert_array_equal(bank, [track.bank_max_rad[i:j + 1].min() for i, j in zip(a, b)])
    bounds = list(zip([0, *b], [*a, s.size - 1]))
    np.testing.assert_array_equal(tf, [track.ground_speed[i:j + 1].max() for i, j in bounds])
    assert tf[-1] == 200.0


def _track_of(path, v=120.0, bank_deg=25.0):
    s = np.linspace(0.0, path.total_length_m, 1001)
    xy, course, _ = sample(path, s)
    return Track(xy, s, np.unwrap(course), np.full(s.shape, v), np.full(s.shape, math.radians(bank_deg)))


CRIT = Criteria(tolerance_m=185.2, tailwind_ms=0.0, roll_time_s=5.0, max_turn_rad=math.radians(120), max_turns=4)


def test_a_path_of_legs_is_found_again_within_the_tolerance():
    """A track that is itself two TF/RF turns: the fit needs no more than two turns and every
    criterion holds (the radii at least the bank limit's at 120 m/s: 3 149 m)."""
    truth = make_path([0.0, 0.0], [[20000.0, 0.0], [26000.0, 14000.0]], [40000.0, 20000.0], [5000.0, 4000.0])
    fit = fit_legs(_track_of(truth), CRIT)
    assert fit.path.turns <= 2
    dev, checks = check(fit.path, _track_of(truth), CRIT)
    assert dev <= 185.2 and all(v[2] for v in checks.values()), checks
    assert np.all(fit.path.radii >= min_radius(120.0, math.radians(25.0), CRIT) * (1 - 1e-9))


def test_a_turn_tighter_than_the_bank_limit_allows_is_not_copied():
    """A 1 500 m radius at 120 m/s needs 49 deg of bank: the fit's arcs keep to 25 deg, so the
    closest path it keeps is wider and says which criterion is not met."""
    truth = make_path([0.0, 0.0], [[20000.0, 0.0]], [20000.0, 20000.0], [1500.0])
    fit = fit_legs(_track_of(truth), CRIT._replace(max_turns=2))
    rmin = min_radius(120.0, math.radians(25.0), CRIT)
    assert np.all(fit.path.radii >= rmin * 0.99)
    assert fit.checks["deviation_m"][0] > 185.2 or fit.checks["rf_radius_m"][2]


@pytest.mark.slow
def test_a_helper_process_gives_the_fit_of_one_process(monkeypatch):
    """The numbers of turns searched two at a time, the second in a helper process, give the
    fit of one at a time here, bit for bit; where no helper starts, the fit is made here."""
    import pickle

    from jaxarrival.procedure import ahead

    truth = make_path([0.0, 0.0], [[20000.0, 0.0]], [20000.0, 20000.0], [1500.0])
    track, crit = _track_of(truth), CRIT._replace(max_turns=2)
    alone = fit_legs(track, crit, iters=300, helper=False)
    assert [t["turns"] for t in alone.tried if t["how"] == "searched"] == [1, 2]  # what the helper shares
    monkeypatch.setattr(ahead, "cores", lambda: 2)
    received = []
    receive = ahead._Helper.receive
    monkeypatch.setattr(ahead._Helper, "receive", lambda self: received.append(receive(self)) or received[-1])
    two = fit_legs(track, crit, iters=300)
    assert len(received) == 1 and received[0] is not ahead._FAILED  # the helper searched 2 turns
    assert pickle.dumps(two) == pickle.dumps(alone)
    monkeypatch.setattr(ahead.sys, "executable", "")  # no interpreter to start: all here
    assert pickle.dumps(fit_legs(track, crit, iters=300)) == pickle.dumps(alone) and len(received) == 1


def test_jobs_in_order_with_a_helper_that_fails_or_is_left_early(monkeypatch):
    from jaxarrival.procedure import ahead

    monkeypatch.setattr(ahead, "cores", lambda: 2)
    jobs = [(n,) for n in range(1, 8)]
    assert list(ahead.in_order(math.factorial, jobs)) == [math.factorial(n) for n in range(1, 8)]
    stopped = []
    stop = ahead._Helper.stop
    monkeypatch.setattr(ahead._Helper, "stop", lambda self: stopped.append(self._proc) or stop(self))
    with monkeypatch.context() as m:  # a helper that fails: its job and the rest are done here
        m.setattr(ahead._Helper, "receive", lambda self: ahead._FAILED)
        assert list(ahead.in_order(math.factorial, jobs)) == [math.factorial(n) for n in range(1, 8)]
    assert len(stopped) == 1 and stopped[0].poll() is not None
    stopped.clear()
    gen = ahead.in_order(math.factorial, jobs)
    assert next(gen) == 1
    gen.close()  # the caller has what it needs: the helper, one job ahead, is killed
    assert len(stopped) == 1 and stopped[0].poll() is not None


def test_a_fixed_final_course_is_kept():
    truth = make_path([-40000.0, 12000.0], [[-20000.0, 0.0]], [0.0, 0.0], [5000.0])
    fit = fit_legs(_track_of(truth), CRIT, course1=0.0)
    assert abs(fit.path.courses[-1]) < 1e-4
    assert fit.checks["last_course_deg"][2]


@pytest.fixture(scope="module")
def case1_run(tmp_path_factory):
    """A run directory holding the default case1 optimum (docs/results)."""
    d = tmp_path_factory.mktemp("case1_run")
    result = json.loads((ROOT / "docs/results/case1_result.json").read_text())
    (d / "result.json").write_text(json.dumps(result))
    (d / "config.json").write_text(json.dumps(result["config"]))
    return d


@pytest.mark.slow
def test_the_procedure_command_on_the_case1_optimum(case1_run):
    out = subprocess.run([sys.executable, "-m", "jaxarrival.procedure", str(case1_run)],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    d = case1_run / "procedure"
    summary = json.loads((d / "procedure.json").read_text())
    assert summary["legs"] <= 12 and summary["criteria_met"]
    assert summary["deviation_nm"] <= 0.1
    assert summary["procedure"]["feasible"] and summary["flyable_profile"]["worst_violation"] <= 0
    # the re-flown numbers are the model's: recompute the optimum's and compare
    result = json.loads((case1_run / "result.json").read_text())
    assert math.isclose(summary["optimum"]["awakenings"], result["awakenings"], rel_tol=1e-9)
    assert abs(summary["awakenings_change"]) < 0.01
    rows = (d / "waypoints.csv").read_text().splitlines()
    assert rows[0].startswith("name,leg,x_m,y_m") and len(rows) == summary["fix_count"] + 1 == len(summary["fixes"]) + 1
    assert rows[1].split(",")[1] == "IF" and rows[-1].split(",")[1] == "TF"
    traj = (d / "trajectory.csv").read_text().splitlines()
    assert len(traj) == result["config"]["parameterization"]["nodes"] + 1
    assert (d / "procedure.png").stat().st_size > 10000
    _check_paper_frame_files(d, summary)


def _check_paper_frame_files(d, summary):
    """The paper's frame drawn at pbn.paper_frame (0 N 0 E, x east): each file says so, and its
    points are the fixes of waypoints.csv mapped there, the legs joining them."""
    import csv
    import xml.etree.ElementTree as ET

    from jaxarrival.geo.frame import RunwayFrame
    frame = RunwayFrame(latitude_deg=0.0, longitude_deg=0.0, elevation_m=0.0, course_true_deg=90.0)
    fixes = list(csv.DictReader((d / "waypoints.csv").open()))
    assert all(f["latitude_deg"] == "" for f in fixes)  # the CSV stays in the frame: no place on Earth
    gj = json.loads((d / "legs.geojson").read_text())
    assert gj["drawn_frame"]["setting"] == "pbn.paper_frame" and "no place on Earth" in gj["drawn_frame"]["name"]
    lines = [f for f in gj["features"] if f["geometry"]["type"] == "LineString"]
    points = [f for f in gj["features"] if f["geometry"]["type"] == "Point"]
    assert len(points) == len(fixes) == summary["fix_count"] and len(lines) == len(fixes) - 1
    lon = np.array([p["geometry"]["coordinates"][0] for p in points])
    lat = np.array([p["geometry"]["coordinates"][1] for p in points])
    x, y = frame.from_lonlat(lon, lat)
    np.testing.assert_allclose(x, [float(f["x_m"]) for f in fixes], atol=0.01)
    np.testing.assert_allclose(y, [float(f["y_m"]) for f in fixes], atol=0.01)
    assert np.all(np.abs(lat) < 1.0) and np.all(np.abs(lon) < 1.0)  # near Null Island, x along the equator
    for p, f in zip(points, fixes):
        assert p["properties"]["name"] == f["name"] and p["properties"]["course_deg"] == float(f["course_deg"])
        assert p["properties"]["altitude_max_ft"] == float(f["altitude_max_ft"])  # above the threshold
    for line, p0, p1 in zip(lines, points[:-1], points[1:]):  # each leg from one fix to the next
        np.testing.assert_allclose(line["geometry"]["coordinates"][0], p0["geometry"]["coordinates"], atol=1e-6)
        np.testing.assert_allclose(line["geometry"]["coordinates"][-1], p1["geometry"]["coordinates"], atol=1e-6)
    kml = ET.parse(d / "procedure.kml").getroot()
    ns = {"k": "http://www.opengis.net/kml/2.2"}
    assert "no place on Earth" in kml.find("k:Document/k:name", ns).text
    assert len(kml.findall(".//k:Placemark", ns)) == len(lines) + len(points)
    if importlib.util.find_spec("folium") is not None:
        assert "no place on Earth" in (d / "map.html").read_text()


@pytest.mark.slow
def test_without_folium_map_html_is_named_not_written(case1_run, tmp_path, monkeypatch, caplog):
    """folium is an optional extra: the other files are written, and the log says map.html was not."""
    import logging

    import jaxarrival.geo.webmap as webmap
    from jaxarrival.cli.procedure import procedure_of_run
    from jaxarrival.errors import InputError

    def no_folium():
        raise InputError("map.html needs folium, which is not installed")
    monkeypatch.setattr(webmap, "_folium", no_folium)
    run = tmp_path / "run"
    shutil.copytree(case1_run, run, ignore=shutil.ignore_patterns("procedure"))
    with caplog.at_level(logging.WARNING, logger="jaxarrival.procedure"):
        _, written = procedure_of_run(run, figures=False)
    assert "procedure/legs.geojson" in written and "procedure/map.html" not in written
    assert not (run / "procedure" / "map.html").exists()
    assert any("map.html not written" in r.getMessage() and "folium" in r.getMessage() for r in caplog.records)


@pytest.mark.slow
@pytest.mark.parametrize("args, needle", [
    (["pbn.tolerance_nm=0"], "pbn.tolerance_nm"),
    (["pbn.vertical=smooth"], "pbn.vertical"),
    (["population=case2"], "only pbn.KEY=VALUE"),
])
def test_bad_settings_are_one_line(case1_run, tmp_path, args, needle):
    run = tmp_path / "run"
    shutil.copytree(case1_run, run, ignore=shutil.ignore_patterns("procedure"))
    out = subprocess.run([sys.executable, "-m", "jaxarrival.procedure", str(run), *args],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and needle in out.stderr and len(out.stderr.strip().splitlines()) == 1, out.stderr
    assert not (run / "procedure").exists()


@pytest.mark.parametrize("override, needle", [
    ("pbn.paper_frame.latitude_deg=90", "pbn.paper_frame.latitude_deg: must be in (-90, 90) degrees"),
    ("pbn.paper_frame.longitude_deg=181", "pbn.paper_frame.longitude_deg: must be in [-180, 180] degrees"),
    ("pbn.paper_frame.course_true_deg=inf", "pbn.paper_frame.course_true_deg: must be a finite number"),
])
def test_a_bad_paper_frame_placement_is_one_line(override, needle):
    from jaxarrival.config import load_config
    from jaxarrival.errors import InputError
    with pytest.raises(InputError, match=re.escape(needle)):
        load_config("config", [override])


def test_the_paper_frame_is_drawn_where_the_setting_puts_it():
    """x along the setting's true course, y to its left, lengths kept (azimuthal equidistant)."""
    from types import SimpleNamespace

    from jaxarrival.procedure.export import paper_frame
    f = paper_frame(SimpleNamespace(latitude_deg=0.0, longitude_deg=0.0, course_true_deg=90.0))
    lon, lat = f.to_lonlat(np.array([10000.0, 0.0]), np.array([0.0, 10000.0]))
    assert lat[0] == pytest.approx(0.0, abs=1e-9) and lon[0] > 0.08   # +x: east
    assert lon[1] == pytest.approx(0.0, abs=1e-9) and lat[1] > 0.08   # +y (left of east): north
    g = paper_frame(SimpleNamespace(latitude_deg=52.3, longitude_deg=4.76, course_true_deg=0.0))
    x, y = g.from_lonlat(*g.to_lonlat(np.array([30000.0]), np.array([-20000.0])))
    assert x[0] == pytest.approx(30000.0, abs=1e-6) and y[0] == pytest.approx(-20000.0, abs=1e-6)
    assert "no place on Earth" in g.name and g.elevation_m == 0.0


@pytest.mark.slow
def test_not_a_run_directory_is_one_line(tmp_path):
    out = subprocess.run([sys.executable, "-m", "jaxarrival.procedure", str(tmp_path)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "config.json" in out.stderr and len(out.stderr.strip().splitlines()) == 1


@pytest.mark.slow
def test_every_optimisation_writes_its_procedure(tmp_path):
    """pbn.enabled (the default): the run directory holds procedure/ and result.json its summary."""
    sys.path.insert(0, str(Path(__file__).parent))
    from helpers import SMALL, run_main, write_small_grid
    write_small_grid(tmp_path / "grid.csv")
    run = tmp_path / "run"
    argv = [a for a in SMALL if not a.startswith("pbn.")] + [f"hydra.run.dir={run}"]
    code, err = run_main(argv, tmp_path)
    assert code == 0, err
    result = json.loads((run / "result.json").read_text())
    summary = result["procedure"]
    assert "error" not in summary, summary
    assert 1 <= summary["legs"] <= 2 * summary["turns"] + 1
    assert math.isclose(summary["optimum"]["awakenings"], result["awakenings"], rel_tol=1e-9)
    for name in ("waypoints.csv", "procedure.json", "trajectory.csv"):
        assert (run / "procedure" / name).is_file(), name
