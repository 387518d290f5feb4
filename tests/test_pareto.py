"""The multi-objective search (jaxarrival.search.pareto): operators by hand, the whole strategy on
an analytic two-objective problem whose front is known, the config checks."""

from __future__ import annotations

import itertools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxarrival.errors import InputError
from jaxarrival.search import front, pareto
from jaxarrival.search.cmaes import make_cmaes
from jaxarrival.search.driver import make_runner
from jaxarrival.search.front import pareto_filter

# one compile each (op-by-op dispatch would compile every primitive on its own)
non_dominated = jax.jit(pareto.non_dominated)
crowding_distance = jax.jit(pareto.crowding_distance)
update_archive = jax.jit(pareto.update_archive)


def test_dominance_and_non_dominated_with_duplicates():
    f = jnp.array([[1.0, 3.0], [2.0, 2.0], [2.0, 2.0], [3.0, 3.0], [0.5, 9.0], [0.1, 0.1]])
    ok = jnp.array([True, True, True, True, True, False])  # the last dominates all but is infeasible
    nd = np.asarray(non_dominated(f, ok))
    assert nd.tolist() == [True, True, False, False, True, False]
    assert bool(pareto.dominates(jnp.array([1.0, 1.0]), jnp.array([1.0, 2.0])))
    assert not bool(pareto.dominates(jnp.array([1.0, 1.0]), jnp.array([1.0, 1.0])))
    np.testing.assert_array_equal(pareto_filter(np.asarray(f[:5])), nd[:5])


def test_crowding_distance_by_hand():
    f = jnp.array([[0.0, 4.0], [1.0, 2.0], [3.0, 1.0], [4.0, 0.0], [9.0, 9.0]])
    mask = jnp.array([True, True, True, True, False])
    d = np.asarray(crowding_distance(f, mask))
    assert np.isinf(d[0]) and np.isinf(d[3]) and d[4] == -np.inf
    # point 1: (3 - 0) / 4 + (4 - 1) / 4; point 2: (4 - 1) / 4 + (2 - 0) / 4
    np.testing.assert_allclose(d[1:3], [1.5, 1.25])


def test_archive_keeps_the_front_and_its_extremes():
    arch = pareto.Archive(jnp.zeros((3, 1)), jnp.full((3, 2), jnp.inf), jnp.zeros(3, bool))
    t = jnp.linspace(0.0, 1.0, 7)
    f = jnp.stack([t, 1.0 - t], 1)
    f = jnp.concatenate([f, jnp.array([[0.9, 0.9]])])          # dominated
    x = jnp.arange(8.0)[:, None]
    arch = update_archive(arch, x, f, jnp.ones(8, bool))
    assert int(arch.ok.sum()) == 3
    kept = sorted(np.asarray(arch.x[:, 0]).tolist())
    assert kept[0] == 0.0 and kept[-1] == 6.0                  # both ends of the front survive
    # an infeasible point never enters, however good
    arch2 = update_archive(arch, jnp.zeros((8, 1)) + 99.0, jnp.full((8, 2), -1.0), jnp.zeros(8, bool))
    assert 99.0 not in np.asarray(arch2.x[:, 0])[np.asarray(arch2.ok)]


def test_hypervolume_by_hand_2d_and_3d():
    assert front.hypervolume(np.array([[0.0, 1.0], [1.0, 0.0]]), np.array([2.0, 2.0])) == 3.0
    assert front.hypervolume(np.array([[3.0, 3.0]]), np.array([2.0, 2.0])) == 0.0
    pts = np.array([[0.0, 1.0, 1.0], [1.0, 0.0, 1.0], [1.0, 1.0, 0.0]])
    # inclusion-exclusion of the three boxes (volume 2 each) up to (2, 2, 2): 3 * 2 - 3 * 1 + 1
    assert front.hypervolume(pts, np.array([2.0, 2.0, 2.0])) == pytest.approx(4.0)
    rng = np.random.default_rng(0)
    pts = rng.uniform(0, 1, (6, 3))
    grid = np.stack(np.meshgrid(*[np.linspace(0, 1.2, 61)[:-1] + 0.01] * 3, indexing="ij"), -1)
    dominated = np.any(np.all(pts[:, None, None, None] <= grid[None], -1), 0)
    assert front.hypervolume(pts, np.array([1.2] * 3)) == pytest.approx(dominated.mean() * 1.2 ** 3,
                                                                         rel=0.05)


def test_knee_and_chosen_points():
    t = np.linspace(0, 1, 11)
    f = np.stack([t, (1 - t) ** 3], 1)  # convex front bulging towards the origin near small t
    k = front.knee_index(f)
    g = f / f.max(0)
    assert k == int(np.argmax(1 - g.sum(1))) and 0 < k < 10
    ch = front.chosen_indices(f, 4, k)
    assert len(ch) == 4 and 0 in ch and 10 in ch and k in ch and ch == sorted(set(ch))
    assert front.chosen_indices(f[:3], 5, 1) == [0, 1, 2]
    # a cluster at one end does not take two picks: the 4th is the farthest from the others
    clustered = np.array([[0.0, 1.0], [0.5, 0.2], [0.99, 0.0], [1.0, 0.0], [0.2, 0.7]])
    assert front.chosen_indices(clustered, 4, 1) == [0, 1, 3, 4]


def test_caps_and_slot_fitness():
    fr = pareto.cap_fractions(5, 1)
    np.testing.assert_allclose(fr[:, 0], [0.1, 0.3, 0.5, 0.7, 0.9])
    fr3 = pareto.cap_fractions(8, 2)
    assert fr3.shape == (8, 2) and np.all((fr3 > 0) & (fr3 < 1)) and len(set(map(tuple, fr3))) == 8
    arch = pareto.Archive(jnp.zeros((3, 1)), jnp.array([[1.0, 10.0], [5.0, 2.0], [0.0, 0.0]]),
                          jnp.array([True, True, False]))
    cap = pareto.caps(arch, jnp.array([[0.5]]))  # lo 2 (lowest f2), hi 10 (f2 at the lowest f1)
    np.testing.assert_allclose(np.asarray(cap), [[6.0]])
    f = jnp.array([[[1.0, 7.0]], [[1.0, 7.0]], [[1.0, 9.0]]])    # R = 3 slots, P = 1
    obj, viol = pareto.slot_fitness(f, jnp.zeros((3, 1)), jnp.array([[6.0]]), 2)
    np.testing.assert_allclose(np.asarray(obj)[:, 0], [1.0, 7.0, 1.0])   # anchors: own objective
    np.testing.assert_allclose(np.asarray(viol)[:, 0], [0.0, 0.0, 0.5])  # (9 - 6) / 6
    np.testing.assert_allclose(pareto.chebyshev_weights(np.array([[0.25]])), [[0.75, 0.25]])
    w3 = pareto.chebyshev_weights(np.array([[0.7, 0.2]]))
    np.testing.assert_allclose(w3, [[0.2, 0.5, 0.3]])
    bounds = pareto.ideal_nadir(arch)                            # lo (1, 2), hi (5, 10)
    np.testing.assert_allclose(np.asarray(bounds), [[1.0, 2.0], [5.0, 10.0]])
    obj, viol = pareto.chebyshev_slot_fitness(f, jnp.full((3, 1), 0.25), jnp.array([[0.5, 0.5]]),
                                              bounds, 2)
    g = 0.5 * np.array([(1.0 - 1.0) / 4, (9.0 - 2.0) / 8])       # slot 2's scaled objectives
    np.testing.assert_allclose(np.asarray(obj)[:, 0], [1.0, 7.0, g.max() + 0.05 * g.sum()], rtol=1e-6)
    np.testing.assert_allclose(np.asarray(viol), 0.25)           # only the model's constraints


def test_several_anchor_slots_per_objective():
    # anchors (2, 1): slots 0-1 minimise objective 0, slot 2 objective 1, slots 3-4 mix them
    np.testing.assert_array_equal(pareto.anchor_objectives(2, (2, 1)), [0, 0, 1])
    np.testing.assert_array_equal(pareto.anchor_objectives(3), [0, 1, 2])
    f = jnp.array([[[1.0, 7.0], [2.0, 5.0]], [[3.0, 4.0], [4.0, 3.0]], [[5.0, 2.0], [6.0, 1.0]],
                   [[1.0, 9.0], [2.0, 2.0]], [[3.0, 3.0], [0.5, 8.0]]])       # R = 5, P = 2
    viol = jnp.zeros((5, 2))
    obj, v = pareto.slot_fitness(f, viol, jnp.array([[6.0], [3.0]]), 2, (2, 1))
    np.testing.assert_allclose(np.asarray(obj)[:3], [[1.0, 2.0], [3.0, 4.0], [2.0, 1.0]])
    np.testing.assert_allclose(np.asarray(obj)[3:], [[1.0, 2.0], [3.0, 0.5]])  # objective 0
    np.testing.assert_allclose(np.asarray(v)[3:], [[0.5, 0.0], [0.0, 5.0 / 3.0]])  # caps 6, 3
    bounds = jnp.array([[0.0, 0.0], [10.0, 10.0]])
    obj, _ = pareto.chebyshev_slot_fitness(f, viol, jnp.array([[0.5, 0.5], [1.0, 0.0]]), bounds,
                                           2, (2, 1))
    np.testing.assert_allclose(np.asarray(obj)[:3], [[1.0, 2.0], [3.0, 4.0], [2.0, 1.0]])
    np.testing.assert_allclose(np.asarray(obj)[4], [0.3 + 0.05 * 0.3, 0.05 + 0.05 * 0.05], rtol=1e-6)
    inner = make_cmaes(restarts=3, population_size=4, n_free=3)
    with pytest.raises(ValueError, match="pareto.slots"):   # 3 anchors leave no mixing slot
        pareto.make_epsilon_front(inner, ["awakenings", "fuel_kg"], archive_size=4, tol=1e-9,
                                  anchors=(2, 1))
    with pytest.raises(ValueError, match="anchor_slots"):
        pareto.make_epsilon_front(inner, ["awakenings", "fuel_kg"], archive_size=4, tol=1e-9,
                                  anchors=(0, 1))


def _toy_front(strategy_size=(6, 8), generations=60):
    """f1 = |x - a|^2, f2 = |x - b|^2 in D = 3 with a hard constraint x0 <= 0.8: the front is the
    segment a-b (both inside the box and the constraint)."""
    R, P = strategy_size
    a, b = jnp.array([0.2, 0.2, 0.5]), jnp.array([0.7, 0.6, 0.5])
    inner = make_cmaes(restarts=R, population_size=P, n_free=3, sigma0=0.2)
    strat = pareto.make_epsilon_front(inner, ["awakenings", "fuel_kg"], archive_size=16, tol=1e-9)

    def evaluate(x):
        f1 = jnp.sum((x - a) ** 2, -1)
        f2 = jnp.sum((x - b) ** 2, -1)
        return f1, jnp.maximum(x[:, 0] - 0.8, 0.0), jnp.zeros_like(f1), f2

    runner = make_runner(strat, evaluate)
    carry, _ = runner.run_chunk(runner.init(jax.random.PRNGKey(0)), generations)
    return strat, carry, a, b


@pytest.mark.slow  # compiles a CMA-ES scan
def test_front_of_an_analytic_problem():
    strat, carry, a, b = _toy_front()
    x, f = front.front(carry.state)
    assert len(x) >= 10
    assert np.all(x[:, 0] <= 0.8 + 1e-9)
    # every front point lies near the segment a-b; its ends reach a and b
    ab = np.asarray(b - a)
    s = np.clip((x - np.asarray(a)) @ ab / (ab @ ab), 0, 1)
    off = np.linalg.norm(x - (np.asarray(a) + s[:, None] * ab), axis=1)
    assert off.mean() < 0.05 and off.max() < 0.15
    assert f[:, 0].min() < 1e-3 and f[:, 1].min() < 1e-3
    assert s.max() - s.min() > 0.9
    ref = np.asarray(carry.state.hypervolume_reference)
    assert np.all(np.isfinite(ref))
    # the exact front f2 = (|ab| - sqrt(f1))^2 bounds the hypervolume from above
    exact = np.stack([np.linspace(0, 1, 2001) ** 2 * (ab @ ab),
                      (1 - np.linspace(0, 1, 2001)) ** 2 * (ab @ ab)], 1)
    assert front.hypervolume(f, ref) <= front.hypervolume(exact, ref) + 1e-9
    assert front.hypervolume(f, ref) >= 0.9 * front.hypervolume(exact, ref)  # 16 points kept


def test_wrapper_rejects_bad_objectives():
    inner = make_cmaes(restarts=2, population_size=4, n_free=3)
    with pytest.raises(ValueError, match="pareto.slots"):
        pareto.make_epsilon_front(inner, ["awakenings", "fuel_kg"], archive_size=4, tol=1e-9)
    with pytest.raises(ValueError, match="objectives"):
        pareto.make_epsilon_front(inner, ["awakenings", "awakenings"], archive_size=4, tol=1e-9)


@pytest.mark.parametrize("override, words", [
    ("objectives=[awakenings,noise]", "objectives"),
    ("objectives=[fuel_kg]", "objectives"),
    ("pareto.slots=2", "pareto.slots"),
    ("pareto.slots=8", "pareto.slots"),                  # 4 + 4 anchor slots leave no mixing slot
    ("pareto.anchor_slots.awakenings=0", "pareto.anchor_slots.awakenings"),
    ("+pareto.anchor_slots.noise=2", "pareto.anchor_slots.noise"),
    ("pareto.evaluations_per_slot=0", "pareto.evaluations_per_slot"),
    ("pareto.population_size=2", "pareto.population_size"),
    ("pareto.reference=[1.0]", "pareto.reference"),
    ("pareto.slot=3", "pareto.slot"),
])
def test_bad_front_config_is_one_line(override, words):
    from jaxarrival.config import load_config

    with pytest.raises(InputError, match=words.replace(".", r"\.")) as err:
        load_config("config", ["objectives=[awakenings,fuel_kg]", override])
    assert "\n" not in str(err.value)


def _fake_front_search(n=5):
    """A SearchResult-like object of a two-objective front (no search run)."""
    from types import SimpleNamespace

    reps = []
    for i in range(n):
        cp = np.zeros((3, 5))
        reps.append({"report": SimpleNamespace(awakenings=4000.0 + 100 * i, fuel_kg=590.0 - 2 * i,
                                               flight_time_s=500.0 + i, max_violation=-0.01,
                                               feasible=True, control_points_m=cp)})
    values = np.array([[r["report"].awakenings, r["report"].fuel_kg] for r in reps])
    front = dict(objectives=["awakenings", "fuel_kg"], values=values, knee=2, chosen=[0, 2, 4],
                 hypervolume=1.0, reference=np.array([5000.0, 600.0]), straight_line=[9000.0, 420.0],
                 slot_objective=np.zeros(3), slot_violation=np.zeros(3), caps=np.zeros((1, 1)),
                 archive_points=n)
    return SimpleNamespace(front=front, finalists=reps, points=np.linspace(0, 1, n * 9).reshape(n, 9))


def test_pareto_csv_round_trip_and_front_dict(tmp_path):
    from jaxarrival.io import rundir

    search = _fake_front_search()
    rundir.write_pareto_csv(tmp_path / "pareto.csv", search)
    cols = rundir.read_pareto_csv(tmp_path)
    assert cols["point"].tolist() == [0, 1, 2, 3, 4]
    np.testing.assert_array_equal(cols["fuel_kg"], [590.0, 588.0, 586.0, 584.0, 582.0])
    assert cols["knee"].tolist() == [False, False, True, False, False]
    assert cols["chosen"].tolist() == [True, False, True, False, True]
    np.testing.assert_array_equal(np.stack([cols[f"p{i}"] for i in range(9)], 1), search.points)
    d = rundir.front_dict(search, None)
    assert d["best_of_each_objective"] == {"awakenings": 0, "fuel_kg": 4}
    assert len(d["points"]) == 5 and d["knee"] == 2
    (tmp_path / "bad.csv").write_text("point,max_violation,feasible\n0,0.0,maybe\n")
    with pytest.raises(InputError, match="feasible"):
        rundir.read_pareto_csv(tmp_path / "bad.csv")


def test_front_figures_from_plain_data():
    from jaxarrival.viz.fronts import chosen_profiles, chosen_tracks, pareto_front

    search = _fake_front_search()
    from jaxarrival.io import rundir

    result = {"pareto": rundir.front_dict(search, None), "awakenings": 4200.0}
    fig = pareto_front(result)
    ax = fig.axes[0]
    assert "knee" in [t.get_text() for t in ax.texts]
    assert ax.get_xlabel().startswith("awakenings") and ax.get_ylabel().startswith("fuel")
    s = np.linspace(0, 1, 11)
    trajs = [{"x_m": -50e3 * (1 - s), "y_m": 1e3 * k * s * (1 - s), "h_m": 3000 * (1 - s),
              "v_i_kt": 250 - 100 * s, "thrust_per_engine_lbf": 5000 + 0 * s,
              "fuel_flow_kg_s": 0.3 + 0 * s} for k in range(3)]
    assert len(chosen_tracks(trajs, ["a", "b", "c"], None, result).axes[0].lines) >= 3
    assert len(chosen_profiles(trajs, ["a", "b", "c"], result).axes) == 4
    with pytest.raises(ValueError, match="pareto"):
        pareto_front({"awakenings": 1.0})
