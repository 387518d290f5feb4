"""Where the population data ends: footprints, the route flown outside them, the box clipped."""

from __future__ import annotations

import numpy as np
import pytest

from jaxarrival.errors import InputError
from jaxarrival.populations import builtin_map
from jaxarrival.populations.base import Population
from jaxarrival.populations.extent import clip_box, footprint, inside, outside_data, outside_words
from jaxarrival.units import NM_TO_M

BOX = {"x_min_m": -75000.0, "x_max_m": 0.0, "y_min_m": -25000.0, "y_max_m": 25000.0, "h_min_m": 0.0}


def square(x0, x1, y0, y1, name="sq"):
    return Population(np.array([0.5 * (x0 + x1)]), np.array([0.5 * (y0 + y1)]), np.ones(1),
                      (x0, x1, y0, y1), name, None)


def test_a_map_footprint_is_its_extent():
    pop = builtin_map("baseline")
    ring = footprint(pop)
    assert ring.shape == (5, 2) and np.array_equal(ring[0], ring[-1])
    x0, x1, y0, y1 = pop.extent_m
    assert (ring[:, 0].min(), ring[:, 0].max(), ring[:, 1].min(), ring[:, 1].max()) == (x0, x1, y0, y1)


def test_inside_by_hand():
    ring = footprint(square(-10.0, 10.0, -5.0, 5.0))
    assert inside(ring, [0.0, 9.9, -9.9, 11.0, 0.0, 0.0], [0.0, 4.9, -4.9, 0.0, 5.1, -6.0]).tolist() == [
        True, True, True, False, False, False]
    diamond = np.array([[0.0, 1.0], [1.0, 0.0], [0.0, -1.0], [-1.0, 0.0], [0.0, 1.0]])
    assert inside(diamond, [0.4, 0.6, 0.0], [0.4, 0.6, 0.99]).tolist() == [True, False, True]


def test_outside_data_of_a_straight_route():
    # data from x = -40 km to +10 km; a route from -60 km to 0 at 100 m/s: 20 km, 200 s outside
    pop = square(-40000.0, 10000.0, -20000.0, 20000.0)
    x = np.linspace(-60000.0, 0.0, 601)
    t = (x - x[0]) / 100.0
    rep = outside_data(pop, t, x, np.zeros_like(x))
    assert rep["track_m"] == pytest.approx(20000.0, abs=1e-6) and rep["time_s"] == pytest.approx(200.0, abs=1e-9)
    assert rep["track_nm"] == pytest.approx(20000.0 / NM_TO_M) and rep["share_of_time"] == pytest.approx(1 / 3)
    assert outside_words(rep) == "the route flies 10.8 NM (3.3 min, 33 % of its time) outside the population data"
    inside_only = outside_data(pop, t[400:], x[400:], np.zeros(201))
    assert inside_only["segments"] == 0 and outside_words(inside_only) == ""


def test_clip_box_to_a_rectangle_with_margin():
    pop = square(-60000.0, 8000.0, -20000.0, 30000.0)
    keep = np.array([[-50000.0, -11341.0], [12000.0, 0.0]])
    b = clip_box(pop, BOX, 5000.0, keep)
    assert (b["x_min_m"], b["x_max_m"], b["y_min_m"], b["y_max_m"]) == (-55000.0, 0.0, -15000.0, 25000.0)
    assert b["h_min_m"] == 0.0  # passed through
    with pytest.raises(InputError, match=r"population.clip_box: .* cannot hold the route's end points"):
        clip_box(pop, BOX, 5000.0, np.array([[-58000.0], [0.0]]))


def test_clip_box_inside_a_turned_footprint():
    # a square of 100 km turned by 20 deg: every side of the clipped box lies inside it with the margin
    a = np.radians(20.0)
    c = np.array([[-50000.0, 50000.0], [50000.0, 50000.0], [50000.0, -50000.0], [-50000.0, -50000.0]])
    ring = (c @ np.array([[np.cos(a), np.sin(a)], [-np.sin(a), np.cos(a)]])) + [-30000.0, 0.0]
    ring = np.vstack([ring, ring[:1]])
    pop = square(-1.0, 1.0, -1.0, 1.0)._replace(footprint_m=ring, extent_m=(
        ring[:, 0].min(), ring[:, 0].max(), ring[:, 1].min(), ring[:, 1].max()))
    keep = np.array([[-57000.0, -11341.0], [12000.0, 0.0]])
    b = clip_box(pop, {**BOX, "x_min_m": -100000.0, "y_min_m": -60000.0, "y_max_m": 60000.0}, 2000.0, keep)
    s = np.linspace(0.0, 1.0, 200)
    xs = np.concatenate([np.full(200, b["x_min_m"]), np.full(200, b["x_max_m"]),
                         b["x_min_m"] + (b["x_max_m"] - b["x_min_m"]) * s, b["x_min_m"] + (b["x_max_m"] - b["x_min_m"]) * s])
    ys = np.concatenate([b["y_min_m"] + (b["y_max_m"] - b["y_min_m"]) * s] * 2 + [np.full(200, b["y_min_m"]),
                                                                              np.full(200, b["y_max_m"])])
    assert inside(ring, xs, ys).all()
    from jaxarrival.populations.extent import distance_to_edge
    assert distance_to_edge(ring, xs, ys).min() >= 2000.0 - 1e-6
    assert b["x_min_m"] <= keep[0].min() and b["x_max_m"] >= keep[0].max()
    assert b["y_max_m"] - b["y_min_m"] > 40000.0  # not shrunk to nothing


def test_detour_against_the_straight_line():
    from types import SimpleNamespace

    from jaxarrival.io.rundir import detour_dict, detour_words

    def rep(xs, ys, t, fuel, awakenings, feasible=True):
        return SimpleNamespace(states=SimpleNamespace(x_m=np.asarray(xs, float), y_m=np.asarray(ys, float)),
                               flight_time_s=t, fuel_kg=fuel, awakenings=awakenings, feasible=feasible)

    # a dog-leg of 3 + 4 km against the 5 km straight line
    route = rep([0.0, 3000.0, 3000.0], [0.0, 0.0, 4000.0], 834.0, 900.0, 4000.0)
    line = rep([0.0, 3000.0], [0.0, 4000.0], 208.0, 400.0, 9000.0, feasible=False)
    d = detour_dict(route, line)
    assert d["route"]["track_nm"] == pytest.approx(7000.0 / NM_TO_M)
    assert d["straight_line"]["track_nm"] == pytest.approx(5000.0 / NM_TO_M)
    assert d["extra"] == pytest.approx({"flight_time_s": 626.0, "track_nm": 2000.0 / NM_TO_M, "fuel_kg": 500.0})
    assert d["awakenings_saved"] == 5000.0 and d["straight_line"]["feasible"] is False
    words = detour_words(d)
    assert "834 s (+626 s), 3.8 NM (+1.1 NM), 900 kg fuel (+500 kg)" in words and "5000 fewer awakenings" in words
    assert "against the straight line (not flyable), for" in words
    assert "constraints.flight_time_max_s" in words
    no_fuel = detour_dict(rep([0, 1], [0, 0], 10.0, None, 1.0), rep([0, 1], [0, 0], 9.0, None, 2.0))
    assert no_fuel["extra"]["fuel_kg"] is None and "kg" not in detour_words(no_fuel)
