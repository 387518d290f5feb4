"""A night's traffic (traffic=FILE): the file, the night metrics against hand computation and an
independent NumPy recomputation, the fused night evaluator against the float64 report, the CLIs
end to end, bad input."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest

from helpers import run_main, write_small_grid
from jaxarrival.config import EvaluateConfig, load_config
from jaxarrival.errors import InputError
from jaxarrival.evaluate import as_observers, evaluate_trajectory, make_batch_evaluator
from jaxarrival.evaluate import straight_line_control_points
from jaxarrival.model import build_model
from jaxarrival.populations import load_population
from jaxarrival.traffic.file import read_traffic
from jaxarrival.traffic.metrics import (
    HSDRelation,
    awakened_at_least_once,
    exposure,
    hsd_percent,
    l_night_db,
    number_above,
)
from jaxarrival.traffic.night import (
    build_flights,
    evaluate_flights,
    make_layout,
    make_night_evaluator,
    night_params,
    night_report,
)

SMALL = ["parameterization.order=4", "parameterization.nodes=41", "population=file",
         "population.path=grid.csv"]

NIGHT = """\
routes:
  - name: east
    operation: arrival
    point: {x_m: -57869.0, y_m: 12000.0}
    movements:
      - {aircraft: b747_400, count: 3, hour: 23}
      - {aircraft: "737800", count: 5}
  - name: north
    operation: arrival
    point: {x_m: -40000.0, y_m: 24000.0}
    movements:
      - {aircraft: "737800", count: 2}
"""


def write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def night_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("night")
    write_small_grid(d / "grid.csv")
    write(d / "night.yaml", NIGHT)
    return d


@pytest.fixture(scope="module")
def flights(night_dir, monkeypatch_module):
    monkeypatch_module.chdir(night_dir)
    traffic = read_traffic(night_dir / "night.yaml")
    return traffic, build_flights(traffic, SMALL, EvaluateConfig, "evaluate")


@pytest.fixture(scope="module")
def monkeypatch_module():
    with pytest.MonkeyPatch.context() as mp:
        yield mp


@pytest.fixture(scope="module")
def pop(flights, night_dir):
    return load_population(flights[1][0].cfg.population, None)


# ------------------------------------------------------------------------------------------
# The traffic file


def test_yaml_and_csv_give_the_same_traffic(tmp_path):
    y = read_traffic(write(tmp_path / "n.yaml", NIGHT))
    c = read_traffic(write(tmp_path / "n.csv", (
        "route,operation,x_m,y_m,aircraft,count,hour\n"
        "east,arrival,-57869,12000,b747_400,3,23\n"
        "east,arrival,-57869,12000,737800,5,\n"
        "north,arrival,-40000,24000,737800,2,\n")))
    assert y.routes == c.routes
    assert y.movements == 10
    assert [(r.name, t, n) for r, t, n in y.pairs()] == [("east", "b747_400", 3), ("east", "737800", 5),
                                                          ("north", "737800", 2)]


@pytest.mark.parametrize("text, match", [
    ("routes: []\n", r"no routes"),
    ("routes:\n  - {name: a, operation: arrival, point: {x_m: 0, y_m: 0}, movements: []}\n",
     r"route 'a': has no movements"),
    ("routes:\n  - {name: a, operation: arrival, point: {x_m: 0, y_m: 0}, movements: [{aircraft: b747_400, count: 0}]}\n",
     r"route 'a': has no movements \(every count is 0\)"),
    ("routes:\n  - {name: a, operation: arrival, point: {x_m: 0, y_m: 0}, movements: [{aircraft: b747_400, count: 2.5}]}\n",
     r"movements\[0\]\.count: must be a whole number >= 0, got 2\.5"),
    ("routes:\n  - {name: a, operation: arrival, point: {x_m: 0, y_m: 0}, movements: [{aircraft: b747_400, count: -1}]}\n",
     r"count: must be a whole number >= 0, got -1"),
    ("routes:\n  - {name: a, operation: holding, point: {x_m: 0, y_m: 0}, movements: [{aircraft: b747_400, count: 1}]}\n",
     r"route 'a': operation 'holding' is not built \(known: arrival, departure\)"),
    ("routes:\n  - {name: a, operation: arrival, point: {x_m: 0}, movements: [{aircraft: b747_400, count: 1}]}\n",
     r"point needs a position"),
    ("routes:\n  - {name: a, operation: arrival, point: {x_m: 0, y_m: 0}, movements: [{aircraft: b747_400, count: 1, hour: 24}]}\n",
     r"hour: must be a whole number from 0 to 23, got 24"),
    ("routes:\n  - {name: a, operation: arrival, point: {x_m: 0, y_m: 0}, speed: 3, movements: [{aircraft: b747_400, count: 1}]}\n",
     r"route 'a': unknown key 'speed'"),
    ("routes:\n  - {name: a, operation: arrival, point: {x_m: 0, y_m: 0}, movements: [{aircraft: b747_400, count: 1}]}\n"
     "  - {name: a, operation: arrival, point: {x_m: 0, y_m: 0}, movements: [{aircraft: b747_400, count: 1}]}\n",
     r"route name 'a' is given twice"),
    ("routes: [\n", r"not valid YAML"),
])
def test_bad_traffic_files_are_one_line(tmp_path, text, match):
    with pytest.raises(InputError, match=match) as err:
        read_traffic(write(tmp_path / "bad.yaml", text))
    assert "\n" not in str(err.value) and str(err.value).startswith("traffic file ")


SHARED = """\
routes:
  - name: east
    operation: arrival
    point: {x_m: -57869.0, y_m: 12000.0}
    share: {tracks: 2, split: [0.7, 0.3]}
    movements:
      - {aircraft: b747_400, count: 3, hour: 23}
      - {aircraft: "737800", count: 5}
      - {aircraft: "737800", count: 2, hour: 1}
  - name: north
    operation: arrival
    point: {x_m: -40000.0, y_m: 24000.0}
    share: {tracks: 2, respite: [[23, 0, 1, 2], [3, 4, 5, 6]]}
    movements:
      - {aircraft: "737800", count: 2, hour: 23}
      - {aircraft: "737800", count: 1, hour: 2}
      - {aircraft: b747_400, count: 3, hour: 4}
"""


def test_a_shared_entry_splits_its_movements_between_tracks(tmp_path):
    """share: tracks from one point; split by shares (Sainte-Lague, per type: 3 -> 2 + 1,
    7 -> 5 + 2) or by a respite schedule (each movement on the track of its hour)."""
    t = read_traffic(write(tmp_path / "s.yaml", SHARED))
    assert [r.name for r in t.routes] == ["east.1", "east.2", "north.1", "north.2"]
    assert {r.group for r in t.routes} == {"east", "north"} and t.movements == 16
    assert {r.point for r in t.routes[:2]} == {t.routes[0].point}
    east1, east2, north1, north2 = t.routes
    assert (east1.count("b747_400"), east2.count("b747_400")) == (2, 1)
    assert (east1.count("737800"), east2.count("737800")) == (5, 2)
    assert [(m.count, m.hour) for m in east2.movements if m.aircraft == "737800"] == [(1, None), (1, 1)]
    assert north1.types == ("737800",) and north1.count("737800") == 3
    assert north2.types == ("b747_400",) and {m.hour for m in north2.movements} == {4}
    assert dict(east1.share) == {"tracks": 2, "split": (0.7, 0.3)}
    even = read_traffic(write(tmp_path / "e.yaml", SHARED.replace("split: [0.7, 0.3]", "split: [1, 1]")))
    assert [r.count("737800") for r in even.routes[:2]] == [4, 3]


@pytest.mark.parametrize("share, match", [
    ("{tracks: 1}", r"share.tracks: must be a whole number from 2 to 8, got 1"),
    ("{split: [1, 1]}", r"share.tracks is missing"),
    ("{tracks: 2, split: [1]}", r"share.split: must list 2 shares >= 0"),
    ("{tracks: 2, split: [1, -1]}", r"share.split: must list 2 shares >= 0"),
    ("{tracks: 2, split: [1, 0]}", r"share: track 2 of 2 gets no movements"),
    ("{tracks: 2, split: [1, 1], respite: [[23], [0]]}", r"give split .* or respite .*, not both"),
    ("{tracks: 2, respite: [[23, 0], [0]]}", r"share.respite: hour 0 is given to tracks 1 and 2"),
    ("{tracks: 2, respite: [[23]]}", r"share.respite: must list 2 lists of hours"),
    ("{tracks: 2, respite: [[23], [3]]}", r"movements\[1\]: a respite schedule needs every movement's hour"),
    ("{tracks: 2, respite: [[0], [3]]}", r"movements\[0\]: hour 23 is in no track's respite hours"),
    ("{tracks: 2, speed: 1}", r"share: unknown key 'speed'"),
])
def test_bad_shares_are_one_line(tmp_path, share, match):
    text = ("routes:\n  - {name: a, operation: arrival, point: {x_m: 0, y_m: 0}, share: " + share
            + ", movements: [{aircraft: b747_400, count: 1, hour: 23}, {aircraft: b747_400, count: 1}]}\n")
    with pytest.raises(InputError, match=match) as err:
        read_traffic(write(tmp_path / "bad.yaml", text))
    assert "\n" not in str(err.value) and str(err.value).startswith("traffic file ")


@pytest.mark.slow
def test_a_shared_night_is_evaluated_and_reported(night_dir, monkeypatch):
    """A shared entry's tracks are routes of the night: evaluate flies them, the report gives
    each track's movements and the shared entries; a respite hour outside the night is one line."""
    from jaxarrival.cli.evaluate import main as evaluate_main
    monkeypatch.chdir(night_dir)
    write(night_dir / "shared.yaml", SHARED)
    assert evaluate_main(["traffic=shared.yaml", *SMALL, "output=shared.json"]) == 0
    res = json.loads((night_dir / "shared.json").read_text())
    assert list(res["routes"]) == ["east.1", "east.2", "north.1", "north.2"]
    assert res["routes"]["east.2"]["shares_entry"] == "east" and res["traffic"]["movements"] == 16
    east = res["traffic"]["shared_entries"]["east"]
    assert east["tracks"] == 2 and east["split"] == [0.7, 0.3]
    assert east["tracks_flown"]["east.1"]["movements"] == {"b747_400": 2, "737800": 5}
    north = res["traffic"]["shared_entries"]["north"]
    assert north["respite"] == [[23, 0, 1, 2], [3, 4, 5, 6]]
    assert north["tracks_flown"]["north.2"] == {"movements": {"b747_400": 3}, "hours": [4],
                                                "awakenings": res["routes"]["north.2"]["awakenings"]}
    assert sum(r["movements"] for r in res["routes"].values()) == 16
    write(night_dir / "late.yaml", SHARED.replace("[3, 4, 5, 6]", "[3, 4, 5, 6, 12]"))
    with pytest.raises(InputError, match=r"route 'north': share.respite: hour 12 is outside the night"):
        from jaxarrival.traffic.run import load_traffic
        typed = load_config("evaluate", ["traffic=late.yaml", *SMALL])[0]
        load_traffic(typed, ["traffic=late.yaml", *SMALL], EvaluateConfig, "evaluate")


@pytest.mark.slow
def test_a_departure_route_flies_its_procedure_along_its_track(night_dir, monkeypatch):
    """A departure route's ``track:`` (waypoints, or a CSV beside the traffic file) is the
    ground track evaluate flies its procedure along: the same night as the single-flight
    evaluate of that procedure and track."""
    from jaxarrival.cli.evaluate import main as evaluate_main
    monkeypatch.chdir(night_dir)
    write(night_dir / "west.csv", "x_m,y_m,radius_m\n-9000,0,\n-40000,-20000,\n")
    route = ("routes:\n  - name: west\n    operation: departure\n    point: {x_m: -57869.0, y_m: 12000.0}\n"
             "    procedure: ICAO_B\n    track: TRACK\n    movements: [{aircraft: \"737800\", count: 3}]\n")
    write(night_dir / "dep_inline.yaml", route.replace("TRACK", "[{x_m: -9000, y_m: 0}, {x_m: -40000, y_m: -20000}]"))
    write(night_dir / "dep_file.yaml", route.replace("TRACK", "west.csv"))
    nights = []
    for name in ("dep_inline", "dep_file"):
        assert evaluate_main([f"traffic={name}.yaml", *SMALL, f"output={name}.json"]) == 0
        nights.append(json.loads((night_dir / f"{name}.json").read_text()))
    assert nights[0]["night"]["awakenings"] == nights[1]["night"]["awakenings"]
    assert nights[0]["flights"][0]["source"] == "procedure ICAO_B along its track"
    assert nights[1]["flights"][0]["source"].endswith("west.csv")
    one = ["operation=departure", "aircraft=anp", "aircraft.anp_id=737800", "procedure=ICAO_B",
           "track=west.csv", "scenario.initial.x_m=-57869.0", "scenario.initial.y_m=12000.0", *SMALL,
           "output=dep_one.json"]
    assert evaluate_main(one) == 0
    single = json.loads((night_dir / "dep_one.json").read_text())
    assert nights[1]["flights"][0]["awakenings_per_movement"] == pytest.approx(single["awakenings"], rel=1e-12)
    write(night_dir / "dep_bad.yaml", route.replace("    procedure: ICAO_B\n", "").replace("TRACK", "west.csv"))
    with pytest.raises(InputError, match=r"route 'west': track: the ground track the route's procedure"):
        read_traffic(night_dir / "dep_bad.yaml")


def test_the_split_search_finds_the_best_whole_split():
    """best_split's coordinate descent against brute force on a separable objective of the
    counts (each type's share cost convex), and it starts from (never ends above) the even split."""
    import itertools
    from types import SimpleNamespace
    from jaxarrival.traffic.split import best_split

    share = (("tracks", 3), ("split", "optimise"))
    routes = [SimpleNamespace(name=f"e.{k + 1}", group="e", share=share) for k in range(3)]
    flights = [SimpleNamespace(route=routes[k], aircraft=a) for k in range(3) for a in ("A", "B")]
    weights = {"A": (1.0, 2.1, 0.55), "B": (3.3, 1.0, 1.45)}  # one best split

    def cost(counts):
        return sum(weights[f.aircraft][int(f.route.name[-1]) - 1] * c**2 for f, c in zip(flights, counts))

    def night(counts):
        return SimpleNamespace(flights=tuple(SimpleNamespace(count=c) for c in counts), value=cost(counts))

    start = [2, 1, 2, 1, 1, 1]  # 5 of A and 3 of B, evenly
    rep, counts, record = best_split(night(start), flights, lambda r: r.value, lambda r, c: night(c))
    brute = min((cost([a[0], b[0], a[1], b[1], a[2], b[2]]), a, b)
                for a in itertools.product(range(6), repeat=3) if sum(a) == 5
                for b in itertools.product(range(4), repeat=3) if sum(b) == 3)
    assert rep.value == brute[0] <= cost(start)
    assert sum(counts[0::2]) == 5 and sum(counts[1::2]) == 3
    assert record["entries"]["e"]["even_split"] == {"A": [2, 2, 1], "B": [1, 1, 1]}
    assert record["entries"]["e"]["split_found"] == {"A": list(brute[1]), "B": list(brute[2])}


@pytest.mark.slow
def test_an_optimised_split_is_never_worse_than_the_even_one(night_dir, monkeypatch):
    """split: optimise designs the tracks for the even split, then splits anew: the night is at
    least as good as the even split's on the objective, and evaluate takes the split back from
    routes.json."""
    from jaxarrival.cli.evaluate import main as evaluate_main
    monkeypatch.chdir(night_dir)
    write(night_dir / "opt.yaml", NIGHT.replace("    movements:\n      - {aircraft: b747_400",
                                                "    share: {tracks: 2, split: optimise}\n    movements:\n"
                                                "      - {aircraft: b747_400", 1))
    argv = ["traffic=opt.yaml", *SMALL, "optimizer.max_evaluations=240", "figures=false",
            "hydra.run.dir=opt"]
    code, err = run_main(argv, night_dir)
    assert code == 0, err
    res = json.loads((night_dir / "opt" / "result.json").read_text())
    split = res["search"]["split"]["entries"]["east"]
    assert split["even_split"] == {"b747_400": [2, 1], "737800": [3, 2]}
    found = res["traffic"]["shared_entries"]["east"]["tracks_flown"]
    assert sum(t["movements"]["b747_400"] for t in found.values()) == 3
    assert [found[f"east.{k}"]["movements"]["737800"] for k in (1, 2)] == split["split_found"]["737800"]
    # the even split's night: the same routes without their movements
    routes = json.loads((night_dir / "opt" / "routes.json").read_text())
    even = {"routes": {r: {a: {k: v for k, v in cp.items() if k != "movements"} for a, cp in t.items()}
                       for r, t in routes["routes"].items()}}
    write(night_dir / "even_routes.json", json.dumps(even))
    assert evaluate_main(["traffic=opt.yaml", *SMALL, "trajectory=even_routes.json", "output=even.json"]) == 0
    assert evaluate_main(["traffic=opt.yaml", *SMALL, "trajectory=opt/routes.json", "output=again.json"]) == 0
    even_night = json.loads((night_dir / "even.json").read_text())
    again = json.loads((night_dir / "again.json").read_text())
    assert res["objective_value"] <= even_night["objective_value"]
    assert again["objective_value"] == pytest.approx(res["objective_value"], rel=1e-12)
    assert again["traffic"]["shared_entries"] == res["traffic"]["shared_entries"]
    code, err = run_main([*argv[:-1], "objectives=[hsd,fuel_kg]", "hydra.run.dir=opt_front"], night_dir)
    assert code == 2 and "share.split: optimise chooses the split for one objective" in err


def test_an_unknown_type_names_the_route(night_dir, monkeypatch):
    monkeypatch.chdir(night_dir)
    path = write(night_dir / "unknown.yaml", NIGHT.replace('"737800", count: 2', '"B999", count: 2'))
    with pytest.raises(InputError, match=r"route 'north', aircraft 'B999': aircraft.anp_id"):
        build_flights(read_traffic(path), SMALL, EvaluateConfig, "evaluate")


# ------------------------------------------------------------------------------------------
# The metrics, by hand


def test_night_metrics_by_hand():
    sel = jnp.asarray([[80.0, 60.0], [70.0, -jnp.inf]])
    counts = jnp.asarray([10.0, 2.0])
    e = np.asarray(exposure(sel, counts))
    assert np.allclose(e, [10 * 1e8 + 2 * 1e7, 10 * 1e6])
    ln = np.asarray(l_night_db(jnp.asarray(e), 28800.0))
    assert ln[0] == pytest.approx(10 * math.log10((1e9 + 2e7) / 28800.0), abs=1e-9)
    assert ln[1] == pytest.approx(70.0 - 10 * math.log10(28800.0), abs=1e-9)  # 25.4 dB
    rel = HSDRelation()
    pct = np.asarray(hsd_percent(jnp.asarray(ln), rel))
    assert pct[0] == pytest.approx(19.4312 - 0.9336 * ln[0] + 0.0126 * ln[0] ** 2, abs=1e-9)
    assert pct[1] == 0.0  # below 40 dB
    assert float(hsd_percent(jnp.asarray(40.0), rel)) == pytest.approx(19.4312 - 37.344 + 20.16)
    assert float(l_night_db(jnp.asarray([0.0]), 28800.0)[0]) == -math.inf
    lmax = jnp.asarray([[75.0, 65.0], [61.0, 59.0]])
    assert np.asarray(number_above(lmax, counts, 60.0)).tolist() == [12.0, 10.0]
    assert np.asarray(number_above(lmax, counts, 70.0)).tolist() == [10.0, 0.0]
    from jaxarrival.model.cost import CostOptions, DoseResponse
    dose, opts = DoseResponse(), CostOptions(indoor_reduction_db=20.5)
    p = [1 / (1 + math.exp(-(-6.8884 + 0.04444 * (s - 20.5)))) for s in (80.0, 70.0)]
    once = float(awakened_at_least_once(sel[:, :1], counts, dose, opts)[0])
    assert once == pytest.approx(1 - (1 - p[0]) ** 10 * (1 - p[1]) ** 2, rel=1e-12)


# ------------------------------------------------------------------------------------------
# The night: layout, the report against NumPy, the fused evaluator against the report


def test_layout_shares_a_route_track(flights):
    _, fl = flights
    shared, own = make_layout(fl, 4, "shared"), make_layout(fl, 4, "own")
    assert shared.n_free == (2 * 3 + 2 * 3) + (2 * 3 + 3)  # east: xy + 2 types' h; north: xy + h
    assert np.array_equal(shared.index[0][:2], shared.index[1][:2])      # east's types share x, y
    assert not np.array_equal(shared.index[0][2], shared.index[1][2])    # not h
    assert own.n_free == 3 * 9
    one = make_layout(fl[2:], 4)                                          # one flight: its vector
    assert np.array_equal(one.index[0].reshape(-1), np.arange(9))


def recompute(sel, lmax, counts, residents, params, cost, dose):
    """The night's metrics in NumPy from per-event SEL and L_max (independent of the package)."""
    e = (counts[:, None] * 10.0 ** (sel / 10.0)).sum(0)
    ln = 10 * np.log10(e / params.period_s)
    low = params.hsd.lower_db
    pct = np.where(ln >= low, np.clip(19.4312 - 0.9336 * ln + 0.0126 * ln ** 2, 0, 100), 0.0)
    inside = sel - cost.indoor_reduction_db - 30.0
    fican = np.where(inside > 0, np.minimum(0.0087 * np.abs(inside) ** 1.79, 100.0), 0.0)
    aw = (counts[:, None] * fican * residents).sum() / 100.0
    pa = 1 / (1 + np.exp(-(-6.8884 + 0.04444 * (sel - cost.indoor_reduction_db))))
    once = 1 - np.prod((1 - pa) ** counts[:, None], axis=0)
    n60 = (counts[:, None] * (lmax > 60.0)).sum(0)
    return dict(hsd=(residents * pct).sum() / 100.0, aw=aw, ln=ln, once=(residents * once).sum(),
                n60=n60)


def test_night_report_agrees_with_numpy(flights, pop):
    _, fl = flights
    cps = [straight_line_control_points(f.model, 4) for f in fl]
    obs = as_observers(pop, jnp.float64)
    reps = evaluate_flights(fl, cps, obs, 41, ["straight line"] * len(fl))
    params = night_params(fl[0].cfg.night)
    # the grid's observers are 10 km apart, below 40 dB: a lower bound that some exceed
    params = params._replace(hsd=params.hsd._replace(lower_db=25.0))
    night = night_report(reps, np.asarray(pop.residents), params, fl)
    sel = np.stack([r.report.sel_db for r in reps])
    lmax = np.stack([r.report.lamax_db for r in reps])
    counts = np.array([3.0, 5.0, 2.0])
    ref = recompute(sel, lmax, counts, np.asarray(pop.residents), params, fl[0].model.cost_options,
                    fl[0].model.dose)
    assert night.hsd == pytest.approx(ref["hsd"], rel=1e-12) and night.hsd > 0
    assert night.awakenings == pytest.approx(ref["aw"], rel=1e-12)
    assert night.awakenings == pytest.approx(sum(c * r.report.awakenings for c, r in zip(counts, reps)),
                                             rel=1e-12)
    assert np.allclose(night.l_night_db, ref["ln"], rtol=0, atol=1e-10)
    assert night.awakened_once == pytest.approx(ref["once"], rel=1e-12)
    assert np.array_equal(night.n_above[60.0], ref["n60"])


def test_a_one_flight_night_is_the_flight(night_dir, monkeypatch, pop):
    monkeypatch.chdir(night_dir)
    path = write(night_dir / "one.yaml", "routes:\n  - {name: paper, operation: arrival, point: "
                 "{x_m: -57869.0, y_m: 12000.0}, movements: [{aircraft: b747_400, count: 1}]}\n")
    fl = build_flights(read_traffic(path), SMALL, EvaluateConfig, "evaluate")
    typed, _ = load_config("evaluate", SMALL)
    model = build_model(typed)
    cp = straight_line_control_points(model, 4)
    obs = as_observers(pop, jnp.float64)
    single = evaluate_trajectory(cp, obs, model, nodes=41, dtype=jnp.float64)
    night = night_report(evaluate_flights(fl, [cp], obs, 41, ["given"]), np.asarray(pop.residents),
                         night_params(fl[0].cfg.night), fl)
    assert night.awakenings == single.awakenings
    assert night.fuel_kg == single.fuel_kg and night.flight_time_s == single.flight_time_s
    assert np.array_equal(night.flights[0].report.sel_db, single.sel_db)


@pytest.mark.slow
def test_fused_night_evaluator_matches_the_float64_report(flights, pop):
    _, fl = flights
    layout = make_layout(fl, 4)
    params = night_params(fl[0].cfg.night)
    rng = np.random.default_rng(3)
    p = rng.uniform(0.3, 0.7, (3, layout.n_free))
    obs32 = as_observers(pop)
    hsd = make_night_evaluator(fl, layout, 41, obs32, params, "hsd")
    aw = make_night_evaluator(fl, layout, 41, obs32, params, "awakenings")
    h32, v32, t32 = (np.asarray(a) for a in hsd.evaluate(p))
    a32 = np.asarray(aw.evaluate(p)[0])
    from jaxarrival.traffic.run import flight_reports_of
    for i in range(len(p)):
        night = night_report(flight_reports_of(fl, layout, p[i], as_observers(pop, jnp.float64), 41, "x"),
                             np.asarray(pop.residents), params, fl)
        assert v32[i] == pytest.approx(night.max_violation, rel=1e-3, abs=1e-4)
        assert t32[i] == pytest.approx(night.flight_time_s, rel=1e-5)
        if math.isfinite(night.awakenings):
            assert a32[i] == pytest.approx(night.awakenings, rel=1e-3)
            assert h32[i] == pytest.approx(night.hsd, rel=1e-3, abs=1e-2)
    # a night's awakenings is the sum of its flights' (counts as weights), each as one flight's
    one = make_batch_evaluator(4, 41, obs32, fl[2].model)
    single = np.asarray(make_night_evaluator(fl[2:], make_layout(fl[2:], 4), 41, obs32, params,
                                             "awakenings").evaluate(p[:, -9:])[0])
    assert np.allclose(single, 2.0 * np.asarray(one.evaluate(p[:, -9:])[0]), rtol=1e-6)


# ------------------------------------------------------------------------------------------
# The CLIs


@pytest.mark.slow
def test_optimize_and_evaluate_a_night_end_to_end(night_dir, monkeypatch):
    argv = ["traffic=night.yaml", *SMALL, "optimizer.max_evaluations=480",
            "optimizer.population_size=12", "optimizer.checkpoint_every=10", "hydra.run.dir=run"]
    code, err = run_main(argv, night_dir)
    assert code == 0, err
    run = night_dir / "run"
    res = json.loads((run / "result.json").read_text())
    assert res["objective"] == "hsd" and res["search"]["strategy"] == "cmaes"
    assert res["config"]["night"]["design"] == "rounds"
    assert res["traffic"]["movements"] == 10 and len(res["flights"]) == 3
    assert res["config"]["optimizer"]["max_evaluations"] == 480  # optimizer=night, overridden
    f = res["flights"]
    assert f[0]["control_points_m"]["x_m"] == f[1]["control_points_m"]["x_m"]  # a shared track
    assert f[0]["control_points_m"]["h_m"] != f[1]["control_points_m"]["h_m"]
    assert res["night"]["awakenings"] == pytest.approx(sum(x["awakenings"] for x in f), rel=1e-12)
    for name in ("observers.csv", "routes.json", "routes.csv", "night.png", "convergence.csv",
                 "rounds.npz", "config.json"):
        assert (run / name).is_file(), name
    # rounds: the first is each route alone, the answer the best night of any round
    search = res["search"]
    assert search["design"] == "rounds" and len(search["rounds"]) == 2
    best = search["rounds"][search["best_round"] - 1]
    assert res["night"]["hsd"] == best["hsd"]
    key = lambda r: (not r["feasible"], r["hsd"] + 1e-6 * r["awakenings"])  # noqa: E731
    assert key(best) <= min(key(r) for r in search["rounds"])
    with open(run / "observers.csv") as fh:
        header = next(csv.reader(fh))
    assert {"l_night_db", "hsd", "n60", "n70", "sel_db:east/b747_400", "lamax_db:north/737800"} <= set(header)
    # evaluate takes the routes back and gives the same night
    from jaxarrival.cli.evaluate import main as evaluate_main
    monkeypatch.chdir(night_dir)
    assert evaluate_main(["traffic=night.yaml", *SMALL, "trajectory=run/routes.json",
                          "output=ev.json"]) == 0
    ev = json.loads((night_dir / "ev.json").read_text())
    for key in ("hsd", "awakenings", "fuel_kg", "n60_person_events"):
        assert ev["night"][key] == pytest.approx(res["night"][key], rel=1e-9), key
    # the recorded observers agree with a recomputation from their own per-event columns
    cols = {k: np.asarray(v, float) for k, v in _read_columns(run / "observers.csv").items()}
    sel = np.stack([cols[f"sel_db:{x['route']}/{x['aircraft']}"] for x in f])
    counts = np.array([x["movements"] for x in f], float)
    e = (counts[:, None] * 10.0 ** (sel / 10.0)).sum(0)
    assert np.allclose(cols["l_night_db"], 10 * np.log10(e / 28800.0), atol=1e-6)


def _read_columns(path):
    with open(path) as fh:
        rows = list(csv.reader(fh))
    return {h: [float(r[i]) for r in rows[1:]] for i, h in enumerate(rows[0])}


@pytest.mark.parametrize("extra, match", [
    (["aircraft=anp"], r"^error: aircraft: a traffic run takes each route's aircraft"),
    (["optimizer=refine"], r"^error: optimizer=refine: refines one route's order"),
    (["objectives=[awakenings,hsd]"], r"^error: objectives: a night.s front minimises one noise metric"),
    (["objectives=[fuel_kg,flight_time_s]"], r"^error: objectives: a night.s front needs its noise metric"),
    (["objective=lden"], r"^error: objective: must be one of hsd, awakenings"),
    (["objectives=[awakenings]"], r"^error: objectives=\['awakenings'\]: a traffic run's one objective is objective="),
    (["traffic=missing.yaml"], r"^error: traffic file .*missing.yaml: no such file"),
])
def test_bad_traffic_runs_are_one_line(night_dir, extra, match):
    argv = ["traffic=night.yaml", *SMALL, "optimizer.max_evaluations=24", "hydra.run.dir=bad", *extra]
    code, err = run_main(argv, night_dir)
    assert code == 2
    assert err.count("\n") == 1 and __import__("re").search(match, err), err


@pytest.mark.slow
def test_a_night_front_of_hsd_and_fuel(night_dir):
    argv = ["traffic=night.yaml", *SMALL, "objectives=[hsd,fuel_kg]", "pareto.slots=4",
            "pareto.anchor_slots.hsd=1", "pareto.anchor_slots.fuel_kg=1",
            "pareto.evaluations_per_slot=640", "optimizer.population_size=16", "figures=false",
            "night.hsd.lower_db=25", "hydra.run.dir=front"]
    code, err = run_main(argv, night_dir)
    assert code == 0, err
    run = night_dir / "front"
    res = json.loads((run / "result.json").read_text())
    front = res["pareto"]
    assert front["objectives"] == ["hsd", "fuel_kg"] and res["search"]["point"] == "knee of the front"
    pts = front["points"]
    assert pts, "no feasible night on the front"
    hsd = [p["hsd"] for p in pts]
    fuel = [p["fuel_kg"] for p in pts]
    assert hsd == sorted(hsd) and all(b <= a for a, b in zip(fuel, fuel[1:]))  # non-dominated
    assert res["night"]["hsd"] == pytest.approx(pts[front["knee"]]["hsd"], rel=1e-12)
    assert (run / "pareto.csv").is_file()
    for i in front["chosen"]:
        assert (run / "pareto" / f"point_{i}_routes.json").is_file()


@pytest.mark.slow
def test_a_night_of_arrivals_and_departures_at_a_real_runway(tmp_path):
    """EGLL 27L: arrivals and departures (each departure's frame turned round), every
    geographic file; a departure's procedure evaluated as one flight's."""
    import shutil
    (tmp_path / "pts.csv").write_text("lat,lon,pop\n51.47,-0.60,5000\n51.45,-0.30,3000\n"
                                      "51.50,-0.20,2000\n51.44,-0.75,4000\n")
    shutil.copy(Path(__file__).resolve().parent.parent / "jaxarrival" / "data" / "traffic" /
                "egll_night.yaml", tmp_path / "egll.yaml")
    common = ["scenario=runway", "population=points", "population.path=pts.csv",
              "traffic=egll.yaml", "parameterization.order=4", "parameterization.nodes=41"]
    argv = [*common, "optimizer.max_evaluations=96", "optimizer.population_size=12",
            "geo_outputs.contour_step_m=4000", "hydra.run.dir=run"]
    code, err = run_main(argv, tmp_path)
    assert code == 0, err
    run = tmp_path / "run"
    routes = json.loads((run / "routes.geojson").read_text())
    lines = {(f["properties"]["route"], f["properties"]["aircraft"]): f["geometry"]["coordinates"]
             for f in routes["features"]}
    assert len(lines) == 8
    # a departure lifts off within its ground roll west of the threshold (0.434 W) and climbs
    # west; an arrival ends east of the threshold
    west = lines[("west", "737800")]
    assert -0.434 - 0.05 < west[0][0] < -0.434 and west[-1][0] < -0.8
    assert lines[("east", "737800")][-1][0] > -0.434
    contours = json.loads((run / "contours.geojson").read_text())
    assert {f["properties"]["metric"] for f in contours["features"]} == {"l_night_db", "n60", "n70"}
    if __import__("importlib").util.find_spec("folium"):
        assert (run / "map.html").is_file()
    # evaluate: the departures fly their procedures; each as one flight's evaluate says
    from jaxarrival.cli.evaluate import main as evaluate_main
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(tmp_path)
        assert evaluate_main([*common, "output=ev.json"]) == 0
        ev = json.loads((tmp_path / "ev.json").read_text())
        west = next(f for f in ev["flights"] if f["route"] == "west" and f["aircraft"] == "737800")
        assert west["source"] == "procedure ICAO_B"
        typed, _ = load_config("evaluate", ["scenario=runway", "population=points",
                                            "population.path=pts.csv", "operation=departure",
                                            "aircraft=anp", "aircraft.anp_id=737800",
                                            "scenario.initial.bearing_deg=281.7",
                                            "scenario.initial.angle_off_centreline_deg=null",
                                            "parameterization.order=4", "parameterization.nodes=41"])
        model = build_model(typed)
        from jaxarrival.operations.profile import evaluate_procedure
        rep, _, _ = evaluate_procedure(typed, model, "ICAO_B", load_population(typed.population, model.frame))
    assert west["awakenings_per_movement"] == pytest.approx(rep.awakenings, rel=1e-9)


@pytest.mark.slow
def test_an_interrupted_night_resumes_at_its_route(night_dir, tmp_path):
    """rounds.npz cut back to the end of the first round (as a kill there leaves it): resume
    searches the second round again and ends with the same night, bit for bit."""
    import shutil
    argv = ["traffic=night.yaml", *SMALL, "optimizer.max_evaluations=240",
            "optimizer.population_size=12", "optimizer.checkpoint_every=10", "figures=false"]
    code, err = run_main([*argv, "hydra.run.dir=whole"], night_dir)
    assert code == 0, err
    whole = json.loads((night_dir / "whole" / "result.json").read_text())
    cut = night_dir / "cut"
    shutil.copytree(night_dir / "whole", cut)
    (cut / "result.json").unlink()
    with np.load(cut / "rounds.npz") as z:
        saved = {k: z[k] for k in z.files}
    from jaxarrival.traffic.design import save_rounds
    first = saved["candidates"][0]
    rows = saved["convergence"]
    save_rounds(cut / "rounds.npz", first, 2, [first], rows[: len(rows) // 2],
                str(saved["config_sha256"]))
    code, err = run_main([*argv, "hydra.run.dir=cut", "resume=cut"], night_dir)
    assert code == 0, err
    again = json.loads((cut / "result.json").read_text())
    assert again["night"] == whole["night"]
    assert again["search"]["rounds"] == whole["search"]["rounds"]
    assert (cut / "routes.json").read_text() == (night_dir / "whole" / "routes.json").read_text()


@pytest.mark.slow
def test_a_one_flight_night_optimises_to_the_one_flight_run(night_dir):
    """A traffic file of one movement, minimising awakenings in one round with the one-flight
    run's optimiser, is that run: the same route and numbers, exactly."""
    write(night_dir / "one.yaml", "routes:\n  - {name: paper, operation: arrival, point: "
          "{x_m: -57869.0, y_m: 12000.0}, movements: [{aircraft: b747_400, count: 1}]}\n")
    common = ["parameterization.order=4", "parameterization.nodes=41", "population=file",
              "population.path=grid.csv", "optimizer=cmaes", "optimizer.max_evaluations=768",
              "optimizer.population_size=16", "optimizer.restarts=2", "figures=false"]
    code, err = run_main([*common, "hydra.run.dir=single"], night_dir)
    assert code == 0, err
    code, err = run_main([*common, "traffic=one.yaml", "objective=awakenings", "night.rounds=1",
                          "hydra.run.dir=one"], night_dir)
    assert code == 0, err
    single = json.loads((night_dir / "single" / "result.json").read_text())
    night = json.loads((night_dir / "one" / "result.json").read_text())
    flight = night["flights"][0]
    assert flight["control_points_m"] == single["control_points_m"]
    assert night["night"]["awakenings"] == single["awakenings"]
    assert flight["fuel_kg_per_movement"] == single["fuel_kg"]
    assert flight["flight_time_s"] == single["flight_time_s"]
    with open(night_dir / "one" / "observers.csv") as a, open(night_dir / "single" / "observers.csv") as b:
        ra, rb = list(csv.DictReader(a)), list(csv.DictReader(b))
    assert [r["sel_db:paper/b747_400"] for r in ra] == [r["sel_db"] for r in rb]


@pytest.mark.slow
def test_routes_that_do_not_interact_are_designed_as_alone(night_dir):
    """Minimising awakenings (a sum over events: the routes cannot interact), the rounds design
    every route exactly as a night of that route alone does: a route's searches draw from its
    name, and the fixed rest's awakenings (a constant) are left out of its search values."""
    common = [*SMALL, "objective=awakenings", "night.rounds=2", "optimizer.max_evaluations=192",
              "figures=false", "pbn.enabled=false"]
    code, err = run_main([*common, "traffic=night.yaml", "hydra.run.dir=together"], night_dir)
    assert code == 0, err
    together = json.loads((night_dir / "together" / "result.json").read_text())
    routes = read_traffic(night_dir / "night.yaml").routes
    for i, route in enumerate(routes):
        lines = NIGHT.split("  - name: ")
        write(night_dir / f"alone_{route.name}.yaml", "routes:\n  - name: " + lines[i + 1])
        code, err = run_main([*common, f"traffic=alone_{route.name}.yaml", f"hydra.run.dir=alone_{route.name}"],
                             night_dir)
        assert code == 0, err
        alone = json.loads((night_dir / f"alone_{route.name}" / "result.json").read_text())
        mine = [f for f in together["flights"] if f["route"] == route.name]
        assert [f["control_points_m"] for f in mine] == [f["control_points_m"] for f in alone["flights"]]
    assert len(together["flights"]) == 3


def test_an_hour_outside_the_night_is_one_line(night_dir):
    write(night_dir / "noon.yaml", NIGHT.replace("count: 3, hour: 23", "count: 3, hour: 12"))
    code, err = run_main(["traffic=noon.yaml", *SMALL, "hydra.run.dir=noon"], night_dir)
    assert code == 2 and err.count("\n") == 1
    assert "route 'east': hour 12 is outside the night period (night.start_hour 23" in err


@pytest.mark.slow
def test_a_night_objective_registers_itself(flights, pop):
    """A new night objective is one registration: the night's evaluator and reports find it."""
    from jaxarrival.traffic.metrics import NIGHT_OBJECTIVES, NightObjective, register_night_objective
    from jaxarrival.traffic.run import night_objective
    register_night_objective(NightObjective(
        "exposed_40", lambda e, w, r, params, tie: jnp.sum(r * (l_night_db(e, params.period_s) >= 40.0)),
        lambda rep, tie: float(np.sum(rep.residents * (rep.l_night_db >= 40.0)))))
    try:
        _, fl = flights
        layout = make_layout(fl, 4)
        params = night_params(fl[0].cfg.night)
        p = np.full((1, layout.n_free), 0.5)
        ev = make_night_evaluator(fl, layout, 41, as_observers(pop), params, "exposed_40")
        assert np.isfinite(np.asarray(ev.evaluate(p)[0])).all()
        from jaxarrival.traffic.run import flight_reports_of
        rep = night_report(flight_reports_of(fl, layout, p[0], as_observers(pop, jnp.float64), 41, "x"),
                           np.asarray(pop.residents), params, fl)
        assert night_objective(rep, "exposed_40") == float(np.sum(rep.residents * (rep.l_night_db >= 40)))
    finally:
        NIGHT_OBJECTIVES.pop("exposed_40")
