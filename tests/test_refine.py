"""The multilevel search (issue 22): degree elevation is exact, the levels' maps are the elevation
in normalised coordinates, and the multilevel CMA-ES advances through its levels on schedule,
keeps the coordinates beyond its level at zero, never loses its best, and runs end to end into
result.json's ``refinement`` (and resumes bit-identically)."""

from __future__ import annotations

import json
import logging
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import run_main, write_small_grid

from jaxarrival.model.bernstein import basis_matrices, elevation_matrix
from jaxarrival.search.base import Fitness
from jaxarrival.search.driver import StopRule, run_search
from jaxarrival.search.refine import (
    level_fidelity,
    level_orders,
    level_shares,
    level_space,
    levels_of,
    make_refine,
    normalised_elevation,
    set_budget,
)

ENDS = np.array([[-57869.0, -11341.0], [12000.0, 0.0], [3048.0, 609.6]])
LO = np.array([-75000.0, -25000.0, 0.0])
HI = np.array([0.0, 25000.0, 3500.0])


@pytest.mark.parametrize("n,m", [(2, 3), (4, 6), (6, 12), (5, 5)])
def test_elevation_gives_the_same_curve(n, m):
    """A curve of order n and its elevation to m agree at every tau (and so do the derivatives)."""
    rng = np.random.default_rng(n * 31 + m)
    P = rng.normal(size=(n + 1, 3))
    E = elevation_matrix(n, m)
    assert E.shape == (m + 1, n + 1)
    np.testing.assert_allclose(E.sum(axis=1), 1.0, atol=1e-15)
    assert np.all(E >= 0)
    for a, b in zip(basis_matrices(n, 57)[1:], basis_matrices(m, 57)[1:]):
        np.testing.assert_allclose(b @ (E @ P), a @ P, atol=1e-12)


def test_elevation_refuses_a_lower_order():
    with pytest.raises(ValueError, match="elevation_matrix"):
        elevation_matrix(6, 5)


def test_normalised_map_is_the_elevation_of_the_control_points():
    """z_m = A z_n + b in normalised coordinates is exactly the elevation of the control points."""
    rng = np.random.default_rng(7)
    n, m = 6, 10
    z = rng.uniform(size=3 * (n - 1))
    A, b = normalised_elevation(n, m, ENDS, LO, HI)

    def points(zz, order):
        inner = LO[:, None] + (HI - LO)[:, None] * zz.reshape(3, order - 1)
        return np.concatenate([ENDS[:, :1], inner, ENDS[:, 1:]], axis=1)

    np.testing.assert_allclose(points(A @ z + b, m), points(z, n) @ elevation_matrix(n, m).T,
                               rtol=0, atol=1e-9)


def test_level_space_chains_the_levels():
    """Going up level by level equals going to the finest order directly; columns beyond a
    level's dimension are zero."""
    space = level_space((4, 6, 8), ENDS, LO, HI)
    assert space.dims == (9, 15, 21)
    rng = np.random.default_rng(3)
    z = np.zeros(21)
    z[:9] = rng.uniform(size=9)
    direct = space.to_top[0] @ z + space.top_offset[0]
    z1 = space.up[0] @ z + space.up_offset[0]
    z2 = space.up[1] @ z1 + space.up_offset[1]
    np.testing.assert_allclose(z2, direct, atol=1e-12)
    np.testing.assert_allclose(space.to_top[1] @ z1 + space.top_offset[1], direct, atol=1e-12)
    assert np.all(space.to_top[0][:, 9:] == 0)
    assert level_orders(6, 2, 12) == (6, 8, 10, 12)
    assert level_orders(6, 4, 12) == (6, 10, 12)
    assert level_orders(12, 2, 12) == (12,)


def _quadratic(target):
    """A toy objective over the finest order's box: distance to a point, feasible when x_0 < 0.9."""
    t = jnp.asarray(target, jnp.float32)

    def evaluate(x):
        obj = 1000.0 * jnp.sum((x - t) ** 2, axis=-1)
        viol = x[:, 0] - 0.9
        return obj, viol, jnp.ones_like(obj)

    return evaluate


@pytest.fixture(scope="module")
def toy_run():
    """A 3-level search of a toy objective to its end (96 generations of 2 slots x 8)."""
    space = level_space((3, 4, 5), ENDS, LO, HI)
    strategy = make_refine(space=space, restarts=2, population_size=8, shares=(0.5, 0.25, 0.25))
    target = np.full(space.dims[-1], 0.5)
    quadratic = _quadratic(target)
    traces = {"n": 0}

    def evaluate(x):  # counts its traces: one compilation serves every level
        traces["n"] += 1
        return quadratic(x)

    seen = []
    run = run_search(strategy, evaluate, StopRule(96, None, None, None, 1e-4), jax.random.PRNGKey(0),
                     checkpoint_every=8, on_chunk=lambda c, rows: seen.append(jax.device_get(c.state)))
    assert traces["n"] == 1  # the levels change the state's values, never its shapes
    return space, strategy, run, seen


def test_levels_advance_on_the_schedule(toy_run):
    space, strategy, run, seen = toy_run
    state = jax.device_get(run.carry.state)
    assert int(state.budget) == 96
    assert int(state.level) == 2
    ends = np.asarray(state.level_end)
    # each level ends at its share of the budget at the latest (sooner where every slot converged)
    assert 0 < ends[0] <= 48 and ends[0] < ends[1] <= 72 and ends[2] == -1
    levels = [int(s.level) for s in seen]
    assert levels == sorted(levels)  # never back


def test_coordinates_beyond_the_level_stay_zero(toy_run):
    space, strategy, run, seen = toy_run
    for s in seen:
        lvl = int(s.level)
        d = space.dims[lvl]
        assert np.all(np.asarray(s.mean)[:, d:] == 0.0)
        assert np.all(np.asarray(s.p_sigma)[:, d:] == 0.0)
        C = np.asarray(s.C)
        np.testing.assert_array_equal(C[:, d:, d:], np.broadcast_to(np.eye(C.shape[1] - d), C[:, d:, d:].shape))
        np.testing.assert_array_equal(C[:, :d, d:], 0.0)
        assert np.all(np.isfinite(np.asarray(s.best_objective)[np.isfinite(np.asarray(s.best_objective))]))


def test_best_never_gets_worse_and_levels_record_it(toy_run):
    space, strategy, run, seen = toy_run
    best = [float(np.min(np.where(np.asarray(s.best_violation) <= 0, np.asarray(s.best_objective), np.inf)))
            for s in seen]
    assert all(b2 <= b1 for b1, b2 in zip(best, best[1:]))
    state = jax.device_get(run.carry.state)
    lb = np.asarray(state.level_best_objective)
    assert lb[1] <= lb[0] and lb[2] <= lb[1]
    assert math.isclose(lb[2], best[-1], rel_tol=0, abs_tol=0)
    # the finer orders can get closer to the target than the coarsest one
    assert lb[2] < lb[0]


def test_levels_summary(toy_run):
    space, strategy, run, seen = toy_run
    levels = levels_of(jax.device_get(run.carry.state), space.orders, 16)
    assert levels.points.shape == (3, space.dims[-1])
    fake = [dict(awakenings=float(v), feasible=True, max_violation=-0.1, flight_time_s=1.0)
            for v in (30.0, 20.0, 10.0)]
    summary = levels.summary(fake, 0)
    assert summary["orders"] == [3, 4, 5]
    assert [r["order"] for r in summary["levels"]] == [3, 4, 5]
    assert sum(r["generations"] for r in summary["levels"]) == 96
    assert summary["stopped_refining"].startswith("reached the finest order")
    assert summary["winning_order"] in (3, 4, 5)
    assert summary["gain_over_first_level"] == pytest.approx(2 / 3)


def test_seeds_are_the_first_candidates():
    space = level_space((3, 5), ENDS, LO, HI)
    strategy = make_refine(space=space, restarts=2, population_size=4, shares=(0.5, 0.5))
    seed = np.full((1, space.dims[-1]), 0.3, np.float32)
    state = strategy.init(jax.random.PRNGKey(1), seed)
    x, state = jax.jit(strategy.ask)(jax.random.PRNGKey(2), state)  # compiled: faster than eager
    np.testing.assert_allclose(np.asarray(x[:, 0]), np.broadcast_to(seed, (2, space.dims[-1])))
    fit = Fitness(*(jnp.ones((2, 4)) for _ in range(3)))
    state = jax.jit(strategy.tell)(state, x, fit)
    assert np.all(np.isfinite(np.asarray(state.mean)))


def _small_refine_args(tmp_path, *extra):
    """A refine run of orders 4 and 6 on 21 nodes over a small grid, 240 evaluations."""
    write_small_grid(tmp_path / "grid.csv")
    return ["optimizer=refine", "optimizer.restarts=2", "optimizer.population_size=6",
            "optimizer.max_evaluations=240", "parameterization.order=4", "optimizer.max_order=6",
            "parameterization.nodes=21", "figures=false", "population=file",
            "population.path=grid.csv", f"hydra.run.dir={tmp_path / 'run'}", *extra]


@pytest.mark.slow
def test_refine_end_to_end_into_result_json(tmp_path):
    """optimizer=refine through the command line: result.json's refinement names every level,
    the winning order and why it stopped; the route is of the finest order."""
    code, err = run_main(_small_refine_args(tmp_path, "optimizer.checkpoint_every=5"), tmp_path)
    assert code == 0, err
    result = json.loads((tmp_path / "run" / "result.json").read_text())
    ref = result["refinement"]
    assert ref["orders"] == [4, 6]
    assert [r["order"] for r in ref["levels"]][0] == 4
    assert ref["winning_order"] in (4, 6)
    # an arrival's last level refines the best route in one slot (of all 12 candidates here);
    # the budget is checked after each chunk, and a chunk ends where the level's shape changes
    assert sum(r["evaluations"] for r in ref["levels"]) == result["evaluations"] >= 240
    assert [(r["slots"], r["population_size"]) for r in ref["levels"]] == [(2, 6), (1, 12)]
    assert ref["levels"][-1]["iterations"] == ref["levels"][-1]["generations"]
    assert len(result["control_points_m"]["x_m"]) == 7  # order 6: every reported route
    assert ref["stopped_refining"]
    assert result["strategy"] == "refine"


@pytest.mark.slow
def test_refine_with_coarse_levels_end_to_end(tmp_path):
    """optimizer.coarse_nodes and last_nodes through the command line: the levels run, the config
    and each level state their nodes, and the reported route is evaluated on
    parameterization.nodes (feasible or not, finite)."""
    args = _small_refine_args(tmp_path, "optimizer.checkpoint_every=7", "optimizer.coarse_nodes=9",
                              "optimizer.last_nodes=15", "optimizer.last_share=0.3", "pbn.enabled=false")
    code, err = run_main(args, tmp_path)
    assert code == 0, err
    result = json.loads((tmp_path / "run" / "result.json").read_text())
    assert result["config"]["optimizer"]["coarse_nodes"] == 9
    assert result["config"]["optimizer"]["last_nodes"] == 15
    assert result["config"]["parameterization"]["nodes"] == 21
    ref = result["refinement"]
    assert [r["search_nodes"] for r in ref["levels"]] == [9] * (len(ref["orders"]) - 1) + [15]
    # the budget is checked after each chunk, and a chunk ends where the fidelity changes
    assert sum(r["evaluations"] for r in ref["levels"]) == result["evaluations"] >= 240
    assert math.isfinite(result["awakenings"]) or not result["feasible"]


def test_budget_generations_of_each_rule():
    from jaxarrival.search.driver import budget_generations

    rule = lambda g=None, e=None, s=None: StopRule(g, e, s, None, 1e-4)  # noqa: E731
    assert budget_generations(rule(), 16) is None
    assert budget_generations(rule(g=50), 16) == 50
    assert budget_generations(rule(e=1000), 16) == 63  # whole generations, rounded up
    assert budget_generations(rule(g=50, e=1000), 16) == 50
    assert budget_generations(rule(s=10.0), 16) is None  # no speed known yet
    # 30 generations done, 4 s of the 10 spent: 6 s left at 5 per second
    assert budget_generations(rule(s=10.0), 16, done=30, rate=5.0, elapsed=4.0) == 60
    assert budget_generations(rule(s=10.0, e=800), 16, done=30, rate=5.0, elapsed=4.0) == 50
    assert budget_generations(rule(s=10.0), 16, done=30, rate=5.0, elapsed=12.0) == 30


def test_a_time_budget_plans_each_evaluator_at_its_own_speed():
    """With coarse levels a time budget is spent at each evaluator's speed: the shares stay
    shares of the generations, and the total is what the time left allows at both speeds (not
    at the coarse speed alone, which would leave the fine level a sliver of its share)."""
    from jaxarrival.search.driver import fill_rates, timed_budget_generations

    space = level_space((3, 4, 5), ENDS, LO, HI)
    strategy = make_refine(space=space, restarts=2, population_size=8, shares=(0.4, 0.45, 0.15),
                           fidelity=level_fidelity(3))
    state = jax.device_get(strategy.init(jax.random.PRNGKey(0)))
    # evaluator 0 (fine) scores the last level, 1 (coarse) the first two
    np.testing.assert_array_equal(strategy.fidelity_plan(state, 1000), [150, 850])
    np.testing.assert_array_equal(strategy.fidelity_plan(state, 0), [0, 0])
    rates = np.array([1.0, 4.0])  # generations per second: the coarse evaluator 4 times faster
    rule = StopRule(None, None, 100.0, None, 1e-4)
    plan = lambda t: strategy.fidelity_plan(state, t)  # noqa: E731
    need = lambda t: float(np.sum(plan(t) / rates))  # noqa: E731
    total = timed_budget_generations(rule, 16, 0, 0.0, rates, plan)
    assert need(total) <= 100.0 < need(total + 1)  # the most that fits
    assert 270 <= total <= 280  # 100 s / (0.85 / 4 + 0.15 / 1) s per generation = 276
    # 20 s spent: the rest fits 80 s
    assert need(timed_budget_generations(rule, 16, 0, 20.0, rates, plan)) <= 80.0
    # the evaluation budget still caps it
    assert timed_budget_generations(rule._replace(evaluations=1600), 16, 0, 0.0, rates, plan) == 100
    # at the last level only its own evaluator's speed counts
    late = state._replace(level=np.int32(2), generation=np.int32(300))
    assert strategy.fidelity_plan(late, 400).tolist() == [100, 0]
    assert timed_budget_generations(rule, 16, 300, 40.0, rates,
                                    lambda t: strategy.fidelity_plan(late, t)) == 360
    # an evaluator not yet run is taken at the others' speed scaled by the costs per evaluation
    np.testing.assert_allclose(fill_rates({1: 4.0}, (200, 50)), [1.0, 4.0])
    np.testing.assert_allclose(fill_rates({1: 4.0, 0: 0.5}, (200, 50)), [0.5, 4.0])
    assert fill_rates({}, (200, 50)) is None


def test_corridor_seeds_follow_the_empty_corridor():
    """On a map with one empty corridor, the first track runs inside it; every route is in the
    box, holds the right shape and has heights between the ends'."""
    from types import SimpleNamespace

    from jaxarrival.search.tracks import corridor_seeds, fit_track

    xs, ys = np.meshgrid(np.arange(-80e3, 10e3, 2500.0), np.arange(-30e3, 30e3, 1250.0))
    # populated everywhere but a corridor y in [8, 14] km west of x = -20 km and a diagonal
    # band down to the final point
    corridor = ((ys > 8e3) & (ys < 14e3) & (xs < -20e3)) | (np.abs(ys - (xs + 11e3) * (-12.0 / 9.0)) < 3e3)
    pop = SimpleNamespace(x_m=xs.ravel(), y_m=ys.ravel(),
                          residents=np.where(corridor, 0.0, 3000.0).ravel())
    z = corridor_seeds(pop, ENDS, LO, HI, 6, 2)
    assert z.shape == (2, 15) and np.all((z >= 0) & (z <= 1))
    inner = LO[:, None] + (HI - LO)[:, None] * z[0].reshape(3, 5)
    west = inner[0] < -25e3
    assert np.all((inner[1][west] > 7e3) & (inner[1][west] < 15e3))  # along the corridor
    assert np.all((inner[2] <= ENDS[2, 0]) & (inner[2] >= ENDS[2, 1]))
    # the fit holds the ends and stays near a straight polyline
    line = np.stack([np.linspace(-50e3, -10e3, 9), np.linspace(10e3, 0.0, 9)], axis=1)
    cp = fit_track(line, 6)
    np.testing.assert_allclose(cp[:, 0], line[0])
    np.testing.assert_allclose(cp[:, -1], line[-1])
    np.testing.assert_allclose(cp[1], np.interp(cp[0], line[:, 0], line[:, 1]), atol=1.0)


def test_refine_starts_slots_on_the_given_routes():
    space = level_space((3, 5), ENDS, LO, HI)
    starts = np.full((1, space.dims[0]), 0.4)
    strategy = make_refine(space=space, restarts=3, population_size=4, shares=(0.5, 0.5),
                           starts=starts, start_sigma=0.05)
    state = strategy.init(jax.random.PRNGKey(0))
    np.testing.assert_allclose(np.asarray(state.best_z)[0, :space.dims[0]], 0.4, atol=1e-6)
    np.testing.assert_allclose(np.asarray(state.sigma), [0.05, 0.25, 0.25])
    with pytest.raises(ValueError, match="starts"):
        make_refine(space=space, restarts=3, population_size=4, shares=(0.5, 0.5),
                    starts=np.zeros((4, space.dims[0])))


def test_slots_that_do_not_share_keep_their_own_routes():
    """share=False (a front's slots): a level's end elevates each slot's own route; no slot
    takes up another's."""
    space = level_space((3, 4), ENDS, LO, HI)
    strategy = make_refine(space=space, restarts=3, population_size=6, shares=(0.5, 0.5), share=False)
    targets = jnp.asarray(np.linspace(0.3, 0.7, 3)[:, None] * np.ones((1, space.dims[-1])), jnp.float32)

    def evaluate(x):  # slot r's candidates are scored against target r: three different problems
        t = jnp.repeat(targets, 6, axis=0)
        obj = 1000.0 * jnp.sum((x - t) ** 2, axis=-1)
        return obj, jnp.full_like(obj, -1.0), jnp.ones_like(obj)

    run = run_search(strategy, evaluate, StopRule(40, None, None, None, 1e-4), jax.random.PRNGKey(3),
                     checkpoint_every=10)
    state = jax.device_get(run.carry.state)
    assert int(state.level) == 1
    x = np.asarray(state.best_x)
    # each slot's route is nearest its own target
    d = np.linalg.norm(x[:, None, :] - np.asarray(targets)[None], axis=-1)
    assert list(np.argmin(d, axis=1)) == [0, 1, 2]


@pytest.mark.slow
def test_refine_in_a_front_run(tmp_path):
    """A front run with the multilevel default: its slots do not share routes (share_routes is
    null), and asking them to is refused in one line."""
    write_small_grid(tmp_path / "grid.csv")
    args = ["optimizer=refine", "optimizer.population_size=6", "optimizer.max_order=6",
            "parameterization.order=4", "parameterization.nodes=21", "figures=false",
            "population=file", "population.path=grid.csv", "objectives=[awakenings,fuel_kg]",
            "pareto.slots=4", "pareto.anchor_slots.awakenings=2", "pareto.anchor_slots.fuel_kg=1",
            "pareto.evaluations_per_slot=360", "optimizer.checkpoint_every=5",
            "pareto.chosen_points=2", f"hydra.run.dir={tmp_path / 'run'}"]
    code, err = run_main(args, tmp_path)
    assert code == 0, err
    result = json.loads((tmp_path / "run" / "result.json").read_text())
    assert result["strategy"] == "refine+pareto" and result["pareto"]["points"]
    code, err = run_main([*args, "optimizer.share_routes=true"], tmp_path)
    assert code == 2 and "optimizer.share_routes" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("overrides,setting", [
    (["optimizer.max_order=4"], "optimizer.max_order"),
    (["optimizer.max_order=21"], "optimizer.max_order"),
    (["optimizer.order_step=0"], "optimizer.order_step"),
    (["parameterization.nodes=12"], "parameterization.nodes"),
    (["optimizer.first_share=0"], "optimizer.first_share"),
    (["optimizer.sigma_refine=2"], "optimizer.sigma_refine"),
    (["optimizer.sigma_ratio=0.5"], "optimizer.sigma_ratio"),
    (["optimizer.keep_within=-1"], "optimizer.keep_within"),
    (["optimizer.corridor_seeds=9"], "optimizer.corridor_seeds"),
    (["optimizer.coarse_nodes=13"], "optimizer.coarse_nodes"),
    (["optimizer.coarse_nodes=true"], "optimizer.coarse_nodes"),
    (["optimizer.last_nodes=13"], "optimizer.last_nodes"),
    (["optimizer.last_nodes=101.5"], "optimizer.last_nodes"),
    (["optimizer.coarse_nodes=61", "optimizer.last_nodes=51"], "optimizer.last_nodes"),
    (["optimizer.last_share=0"], "optimizer.last_share"),
    (["optimizer.first_share=0.7", "optimizer.last_share=0.4"], "optimizer.last_share"),
    (["optimizer.last_restarts=0"], "optimizer.last_restarts"),
    (["optimizer.last_restarts=9"], "optimizer.last_restarts"),
    (["optimizer.last_restarts=true"], "optimizer.last_restarts"),
    (["optimizer.last_population_size=3"], "optimizer.last_population_size"),
    (["optimizer.last_restarts=3"], "optimizer.last_restarts"),  # 3 does not divide 8 x 16
    (["optimizer.give_up=0"], "optimizer.give_up"),
    (["optimizer.feasibility_margin=-1e-6"], "optimizer.feasibility_margin"),
    (["optimizer.feasibility_margin=0.01"], "optimizer.feasibility_margin"),
    (["optimizer.give_up=abc"], "optimizer.give_up"),
    (["optimizer.inherit_shape=1"], "optimizer.inherit_shape"),
    (["optimizer.inherit_shape=-0.1"], "optimizer.inherit_shape"),
    (["optimizer.inherit_shape=abc"], "optimizer.inherit_shape"),
    (["optimizer.restarts=1", "optimizer.population_size=5", "optimizer.last_restarts=1",
      "optimizer.last_population_size=4"], "optimizer.last_population_size"),  # 5: no lambda 4..
    (["objectives=[awakenings,fuel_kg]", "optimizer.share_routes=true"], "optimizer.share_routes"),
])
def test_refine_settings_are_checked(overrides, setting):
    from jaxarrival.config import check_config, load_config
    from jaxarrival.errors import InputError

    with pytest.raises(InputError, match=setting.replace(".", r"\.")):
        typed, _ = load_config("config", ["optimizer=refine", *overrides])
        check_config(typed)


def test_a_front_run_scores_every_level_on_the_fine_nodes(monkeypatch, caplog):
    """optimizer.coarse_nodes is for one-objective runs (a departure's default has it): a front's
    archive compares the values of every level, so its slots are built without coarse levels,
    and the run says so in its log; the same settings with one objective keep them."""
    from jaxarrival.config import check_config, load_config
    from jaxarrival.search import assemble
    from jaxarrival.search.base import SearchSpace

    built = []
    make = assemble.make_strategy
    monkeypatch.setattr(assemble, "make_strategy",
                        lambda opt, *a: built.append((opt.coarse_nodes, opt.last_nodes, opt.last_restarts,
                                                      opt.last_population_size)) or make(opt, *a))
    args = ["optimizer=refine", "optimizer.coarse_nodes=51", "optimizer.last_nodes=101",
            "optimizer.last_restarts=1", "optimizer.last_population_size=32",
            "parameterization.order=3", "optimizer.max_order=5", "optimizer.order_step=1"]
    space = SearchSpace(order=3, ends_m=ENDS, lo=LO, hi=HI, nodes=201)
    n_free = level_space((3, 4, 5), ENDS, LO, HI).dims[-1]
    front, _ = load_config("config", [*args, "objectives=[awakenings,fuel_kg]"])
    one, _ = load_config("config", args)
    assert front.optimizer.coarse_nodes == one.optimizer.coarse_nodes == 51
    with caplog.at_level(logging.INFO, logger="jaxarrival.optimize"):
        assemble.make_search_strategy(front, n_free, 1e-9, space)
    single = assemble.make_search_strategy(one, n_free, 1e-9, space)
    assert built == [(None, None, None, None), (51, 101, 1, 32)]
    assert single.fidelity is not None  # the one-objective run keeps its coarse levels
    assert single.shapes == ((1, 32, 4), (8, 16, 1))  # and its last level of one slot
    assert "scores every level on parameterization.nodes (201)" in caplog.text
    assert "this front's last level keeps its" in caplog.text
    # as many nodes as parameterization.nodes or more (a departure's 51 on a 41-node run): none
    for nodes in (51, 41):
        few, _ = load_config("config", [*args, f"parameterization.nodes={nodes}",
                                        "optimizer.last_restarts=null", "optimizer.last_population_size=null"])
        check_config(few)
        assert assemble.make_search_strategy(few, n_free, 1e-9, space._replace(nodes=nodes)).fidelity is None


# --------------------------------------------------------------------------------------------
# Coarse levels on their own evaluator (optimizer.coarse_nodes)


def _fidelity_run(checkpoint_every):
    """The toy search with its first two levels on a biased 'coarse' evaluator (index 1)."""
    space = level_space((3, 4, 5), ENDS, LO, HI)
    strategy = make_refine(space=space, restarts=2, population_size=8, shares=(0.5, 0.25, 0.25),
                           fidelity=level_fidelity(3))
    fine = _quadratic(np.full(space.dims[-1], 0.5))
    calls = []

    def coarse(x):  # a different objective: its values must never be compared with fine ones
        obj, viol, ft = fine(x)
        calls.append(("coarse", x.shape))
        return 0.5 * obj, viol, ft

    def fine_counted(x):
        calls.append(("fine", x.shape))
        return fine(x)

    run = run_search(strategy, (fine_counted, coarse), StopRule(96, None, None, None, 1e-4),
                     jax.random.PRNGKey(0), checkpoint_every=checkpoint_every)
    return strategy, run, calls


@pytest.fixture(scope="module")
def fidelity_runs():
    return _fidelity_run(8), _fidelity_run(5)


def test_coarse_levels_use_their_evaluator_and_the_last_the_fine_one(fidelity_runs):
    (strategy, run, calls), _ = fidelity_runs
    assert {c[0] for c in calls} == {"coarse", "fine"}  # one trace of each (chunk functions)
    state = jax.device_get(run.carry.state)
    assert int(state.level) == 2 and int(np.asarray(strategy.fidelity(state))) == 0
    ends = np.asarray(state.level_end)
    # the convergence rows cover every generation once, chunks cut where the fidelity changes
    gens = run.convergence[:, 0].astype(int)
    assert gens.max() == 96 and len(gens) == 96 * 2
    np.testing.assert_array_equal(np.unique(gens), np.arange(1, 97))
    # the last level's bests are fine values: the elevated start was scored first, and the
    # best is at most the fine value of the best route of level 2 (never its halved coarse one)
    fine_obj = np.asarray(_quadratic(np.full(12, 0.5))(jnp.asarray(state.best_x))[0])
    np.testing.assert_allclose(np.asarray(state.best_objective), fine_obj, rtol=1e-5)
    level2_fine = float(_quadratic(np.full(12, 0.5))(jnp.asarray(state.level_best_x[1:2]))[0][0])
    assert float(np.min(state.best_objective)) <= level2_fine * (1 + 1e-6)
    assert ends[1] > ends[0] > 0


@pytest.mark.slow
def test_the_fine_level_scores_each_slots_route_itself_first():
    """Where the fidelity changes, each slot's first candidate is its best route exactly (not its
    round trip through the mean's genotype, which float32 rounding can push over a limit)."""
    # routes near the box's edge, where the bounds' transform does not round-trip exactly
    space = level_space((3, 4), ENDS, LO, HI)
    strategy = make_refine(space=space, restarts=2, population_size=8, shares=(0.5, 0.5),
                           fidelity=level_fidelity(2), mean_low=0.0, mean_high=0.04)
    fine = _quadratic(np.full(space.dims[-1], 0.01))
    state = set_budget(strategy.init(jax.random.PRNGKey(1)), 12)
    ask, tell = jax.jit(strategy.ask), jax.jit(strategy.tell)
    key = jax.random.PRNGKey(2)
    while int(state.level) == 0:
        key, k = jax.random.split(key)
        cand, state = ask(k, state)
        out = fine(cand.reshape(-1, cand.shape[-1]))
        state = tell(state, cand, Fitness(*(a.reshape(cand.shape[:2]) for a in out)))
    cand, _ = ask(key, state)
    np.testing.assert_array_equal(np.asarray(cand[:, 0]), np.asarray(state.best_x))
    assert not np.array_equal(np.asarray(cand[:, 1]), np.asarray(state.best_x))


# --------------------------------------------------------------------------------------------
# A last level of fewer slots (optimizer.last_restarts, optimizer.last_population_size)


def _last_slots_run(checkpoint_every, seen=None):
    """The toy search, 4 slots of 8 at the coarse levels and 1 slot of 16 at the last: two
    CMA-ES iterations of 16 candidates per generation of 32 evaluations there."""
    space = level_space((3, 4, 5), ENDS, LO, HI)
    strategy = make_refine(space=space, restarts=4, population_size=8, shares=(0.5, 0.25, 0.25),
                           fidelity=level_fidelity(3), last_restarts=1, last_population_size=16)
    fine = _quadratic(np.full(space.dims[-1], 0.5))
    calls = []

    def coarse(x):
        calls.append(("coarse", x.shape))
        obj, viol, ft = fine(x)
        return 0.5 * obj, viol, ft

    def fine_counted(x):
        calls.append(("fine", x.shape))
        return fine(x)

    run = run_search(strategy, (fine_counted, coarse), StopRule(96, None, None, None, 1e-4),
                     jax.random.PRNGKey(0), checkpoint_every=checkpoint_every,
                     on_chunk=None if seen is None else lambda c, rows: seen.append(jax.device_get(c.state)))
    return space, strategy, run, calls


@pytest.fixture(scope="module")
def last_slots_runs():
    seen = []
    return _last_slots_run(1, seen), _last_slots_run(7), seen


def test_a_last_level_of_fewer_slots_takes_more_steps_on_the_same_evaluations(last_slots_runs):
    (space, strategy, run, calls), _, seen = last_slots_runs
    D = space.dims[-1]
    assert strategy.shapes == ((1, 16, 2), (4, 8, 1))
    # the coarse levels score 4 x 8, the last level 1 x 16 (twice a generation)
    assert {c for c in calls} == {("coarse", (32, D)), ("fine", (16, D))}
    state = jax.device_get(run.carry.state)
    assert int(state.level) == 2 and int(state.sub_round) == 0
    gens = run.convergence[:, 0].astype(int)
    np.testing.assert_array_equal(np.unique(gens), np.arange(1, 97))
    assert len(gens) == 96 * 4
    ends = np.asarray(state.level_end)
    levels = levels_of(state, space.orders, 32, shapes=((4, 8, 1), (4, 8, 1), (1, 16, 2)))
    fake = [dict(awakenings=1.0, feasible=True, max_violation=-0.1, flight_time_s=1.0)] * 3
    rows = levels.summary(fake, 0)["levels"]
    assert [r["evaluations"] for r in rows] == [int(ends[0]) * 32, int(ends[1] - ends[0]) * 32,
                                                int(96 - ends[1]) * 32]
    assert [(r["slots"], r["population_size"]) for r in rows] == [(4, 8), (4, 8), (1, 16)]
    assert rows[2]["iterations"] == 2 * rows[2]["generations"]
    # slot 0 ran two CMA-ES iterations per generation of the last level (when it never restarted)
    if int(state.restart_count[0]) == int(seen[int(ends[1])].restart_count[0]):
        assert int(state.run_generation[0]) == 2 * (96 - int(ends[1]))


def test_the_last_level_goes_on_from_the_best_route_and_leaves_the_others(last_slots_runs):
    (space, strategy, run, _), _, seen = last_slots_runs
    fine = _quadratic(np.full(space.dims[-1], 0.5))
    state = jax.device_get(run.carry.state)
    at = next(i for i, s in enumerate(seen) if int(s.level) == 2)  # seen[k]: after k generations
    switch, before = seen[at], seen[at - 1]  # just after the level-2 -> 3 switch, and before it
    assert at == int(state.level_end[1])
    # slot 0 begins on the best route of level 2 (the best of every slot there)
    top = int(np.argmin(np.where(np.asarray(before.best_violation) <= 1e-9,
                                 np.asarray(before.best_objective), np.inf)))
    np.testing.assert_array_equal(switch.best_x[0], state.level_best_x[1])
    np.testing.assert_allclose(switch.best_x[0], before.best_x[top], atol=1e-6)
    # ... and never loses it: its best is at most that route's fine value
    level2_fine = float(fine(jnp.asarray(state.level_best_x[1:2]))[0][0])
    assert float(state.best_objective[0]) <= level2_fine * (1 + 1e-6)
    # the slots the last level leaves out keep what they had when it began
    for field in ("mean", "sigma", "C", "best_x", "best_objective", "run_generation"):
        np.testing.assert_array_equal(np.asarray(getattr(state, field))[1:],
                                      np.asarray(getattr(switch, field))[1:])


@pytest.mark.slow
def test_the_last_levels_own_ask_and_tell_work_on_its_slots_alone(last_slots_runs):
    """The driver's ask and tell for the last level's evaluator draw and tell only its slot:
    the same step as the general ask and tell (to float32 rounding: other array shapes), the
    other slots untouched; the coarse levels' evaluator keeps the general pair."""
    (space, strategy, run, _), _, seen = last_slots_runs
    fine = _quadratic(np.full(space.dims[-1], 0.5))
    assert strategy.on_evaluator(1) == (strategy.ask, strategy.tell)
    ask_last, tell_last = strategy.on_evaluator(0)
    assert (ask_last, tell_last) != (strategy.ask, strategy.tell)
    state = jax.tree.map(jnp.asarray, seen[int(np.asarray(run.carry.state.level_end)[1]) + 3])
    assert int(state.level) == 2
    outs = []
    for ask, tell in ((strategy.ask, strategy.tell), (ask_last, tell_last)):
        ask, tell = jax.jit(ask), jax.jit(tell)  # compiled: far faster than op by op
        x, s = ask(jax.random.PRNGKey(5), state)
        obj, viol, ft = (np.full((4, 16), np.inf, np.float32) for _ in range(3))
        scored = fine(x[:1, :16].reshape(16, -1))
        for a, v in zip((obj, viol, ft), scored):
            a[:1] = np.asarray(v).reshape(1, 16)
        outs.append((np.asarray(x[:1]), jax.device_get(tell(s, x, Fitness(*map(jnp.asarray, (obj, viol, ft)))))))
    (x_gen, s_gen), (x_own, s_own) = outs
    np.testing.assert_allclose(x_own, x_gen, rtol=1e-5, atol=1e-6)
    for field in ("mean", "sigma", "C", "p_sigma", "best_x", "best_objective"):
        np.testing.assert_allclose(np.asarray(getattr(s_own, field))[:1], np.asarray(getattr(s_gen, field))[:1],
                                   rtol=1e-4, atol=1e-6)
        np.testing.assert_array_equal(np.asarray(getattr(s_own, field))[1:], np.asarray(getattr(state, field))[1:])
    for field in ("generation", "level", "sub_round", "run_generation", "restart_count"):
        np.testing.assert_array_equal(np.asarray(getattr(s_own, field)), np.asarray(getattr(s_gen, field)))


def test_a_last_level_of_fewer_slots_does_not_depend_on_the_chunking(last_slots_runs):
    (_, _, a, _), (_, _, b, _), _ = last_slots_runs
    for x, y in zip(jax.tree.leaves(jax.device_get(a.carry)), jax.tree.leaves(jax.device_get(b.carry))):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
    np.testing.assert_array_equal(a.convergence, b.convergence)


def test_the_last_levels_lambda_is_the_largest_that_divides_a_generation():
    from types import SimpleNamespace

    from jaxarrival.search.refine import last_level_shape

    def shape(R, P, r=None, p=None):
        return last_level_shape(SimpleNamespace(restarts=R, population_size=P, last_restarts=r,
                                                last_population_size=p))

    assert shape(8, 16) == (8, 16)
    assert shape(8, 16, 1, 32) == (1, 32)     # the arrivals' default: 4 iterations a generation
    assert shape(2, 8, 1, 32) == (1, 16)      # a small run: one iteration of all 16
    assert shape(5, 16, 1, 32) == (1, 20)     # 80 evaluations: 4 iterations of 20
    assert shape(8, 16, 2) == (2, 16)
    assert shape(8, 16, 1, 256) == (1, 128)
    assert shape(8, 16, 3, 32) == (3, 0)      # no lambda: refused by check_refine


def _wandering_restarts(give_up):
    """Restarts of a later level's runs that keep improving far above their slot's best: level 0
    finds 1.0 (candidate 0), then level 1's candidates all score about 100, a little lower each
    generation (so no run ever stalls)."""
    space = level_space((3, 4), ENDS, LO, HI)
    strategy = make_refine(space=space, restarts=2, population_size=8, shares=(0.1, 0.9),
                           give_up=give_up)
    state = set_budget(strategy.init(jax.random.PRNGKey(4)), 30)
    ask, tell = jax.jit(strategy.ask), jax.jit(strategy.tell)
    key = jax.random.PRNGKey(5)
    counts = []
    for g in range(30):
        key, k = jax.random.split(key)
        cand, state = ask(k, state)
        if int(state.level) == 0:
            obj = jnp.full((2, 8), 50.0).at[:, 0].set(1.0)
        else:
            obj = 100.0 - 0.05 * g + 0.001 * jnp.arange(8.0)[None, :] + jnp.zeros((2, 1))
        state = tell(state, cand, Fitness(obj, jnp.full((2, 8), -1.0), jnp.ones((2, 8))))
        counts.append(np.asarray(state.restart_count).copy())
    return np.asarray(counts), jax.device_get(state)


def test_a_later_levels_run_far_from_its_best_gives_up_and_restarts_around_it():
    # level 1's restart window: 10 + ceil(30 x 9 / 8) = 44 iterations; give_up 0.25: 11
    counts, state = _wandering_restarts(0.25)
    assert int(state.level) == 1 and int(state.level_end[0]) == 3
    assert counts[-1].min() >= 1  # every slot gave up its run at least once
    first = int(np.argmax(counts.max(axis=1) > 0))
    assert 3 + 10 <= first <= 3 + 12  # after 11 iterations of its run at level 1
    np.testing.assert_array_equal(state.best_objective, [1.0, 1.0])  # the bests stay
    never, _ = _wandering_restarts(None)
    assert never.max() == 0  # without it the improving runs go on


def _tell_both(strategies, state, g):
    """One ask of ``strategies[0]`` and the tell of each strategy on it, from the same state: level
    0 scores slot 0's candidate 0 at 1.0, slot 1's at 1.5 (slot 0 is the best), the rest 50;
    level 1 as :func:`_wandering_restarts`."""
    cand, state = jax.jit(strategies[0].ask)(jax.random.PRNGKey(100 + g), state)
    if int(state.level) == 0:
        obj = jnp.full((2, 8), 50.0).at[0, 0].set(1.0).at[1, 0].set(1.5)
    else:
        obj = 100.0 - 0.05 * g + 0.001 * jnp.arange(8.0)[None, :] + jnp.zeros((2, 1))
    fit = Fitness(obj, jnp.full((2, 8), -1.0), jnp.ones((2, 8)))
    return [jax.device_get(jax.jit(s.tell)(state, cand, fit)) for s in strategies]


def _shape(C, w):
    """What a run inheriting ``w`` of the learned C begins with: w C / (tr C / D) + (1 - w) I."""
    C = np.asarray(C, np.float64)
    return w * C / (np.trace(C) / len(C)) + (1.0 - w) * np.eye(len(C))


def test_a_later_level_begins_with_the_shape_learned_before_it_elevated():
    """optimizer.inherit_shape: where level 0 ends, each slot's C at level 1 is the elevation A C A^T
    of its source route's C (slot 1, not within keep_within: the best slot's), scaled to a mean
    eigenvalue of one, 0.8 of it and 0.2 of the identity; the means are those without it."""
    space = level_space((3, 4), ENDS, LO, HI)
    kw = dict(space=space, restarts=2, population_size=8, shares=(0.5, 0.5))
    inherit, plain = make_refine(**kw, inherit_shape=0.8), make_refine(**kw)
    start = inherit.init(jax.random.PRNGKey(3))
    stay, = _tell_both([inherit], set_budget(start, 1000), 0)   # level 0 goes on: C learned there
    ends = _tell_both([inherit, plain], set_budget(start, 2), 0)  # level 0 ends after 1 generation
    assert int(stay.level) == 0 and all(int(e.level) == 1 for e in ends)
    A = space.up[0][:9, :6]
    learned = np.asarray(stay.C, np.float64)[:, :6, :6]
    assert not np.allclose(learned[0], np.eye(6), atol=1e-3)  # (a shape to inherit)
    for slot, source in ((0, 0), (1, 0)):
        np.testing.assert_allclose(ends[0].C[slot], _shape(A @ learned[source] @ A.T, 0.8),
                                   rtol=1e-4, atol=1e-6)
    np.testing.assert_array_equal(ends[1].C, np.broadcast_to(np.eye(9), (2, 9, 9)))
    np.testing.assert_array_equal(ends[0].mean, ends[1].mean)
    np.testing.assert_array_equal(ends[0].sigma, ends[1].sigma)


def test_a_last_level_of_one_slot_begins_with_the_best_slots_elevated_shape():
    """With a last level of fewer slots, its slot goes on from the best slot's route (here slot 1)
    and begins with that slot's learned shape, elevated (a departure's default)."""
    space = level_space((3, 4), ENDS, LO, HI)
    kw = dict(space=space, restarts=2, population_size=8, shares=(0.5, 0.5), fidelity=(1, 0),
              last_restarts=1, last_population_size=16, inherit_shape=0.8)
    strategy = make_refine(**kw)
    start = strategy.init(jax.random.PRNGKey(3))
    cand, start = jax.jit(strategy.ask)(jax.random.PRNGKey(9), start)
    obj = jnp.full((2, 16), 50.0).at[0, 0].set(1.5).at[1, 0].set(1.0)  # (the first 8 are scored)
    fit = Fitness(obj, jnp.full((2, 16), -1.0), jnp.ones((2, 16)))
    stay, end = (jax.device_get(jax.jit(strategy.tell)(set_budget(start, b), cand, fit)) for b in (1000, 2))
    assert int(stay.level) == 0 and int(end.level) == 1
    A = space.up[0][:9, :6]
    learned = np.asarray(stay.C, np.float64)[1, :6, :6]
    assert not np.allclose(learned, np.asarray(stay.C, np.float64)[0, :6, :6], atol=1e-3)
    np.testing.assert_allclose(end.C[0], _shape(A @ learned @ A.T, 0.8), rtol=1e-4, atol=1e-6)


def test_a_later_levels_restart_keeps_the_shape_of_the_best_slots_run():
    """optimizer.inherit_shape with give_up: a run of level 1 that gives up restarts around the
    best route with 0.8 of the shape the best slot's run learned (what the same tell without the
    restart would hold), not the identity, at sigma_refine."""
    space = level_space((3, 4), ENDS, LO, HI)
    kw = dict(space=space, restarts=2, population_size=8, shares=(0.1, 0.9), inherit_shape=0.8)
    gives_up, goes_on = make_refine(**kw, give_up=0.25), make_refine(**kw)
    state = set_budget(gives_up.init(jax.random.PRNGKey(4)), 30)
    for g in range(30):
        out, ref = _tell_both([gives_up, goes_on], state, g)
        if int(out.level) == 1 and out.restart_count.max() > state.restart_count.max():
            break
        state = out
    else:
        pytest.fail("no run of level 1 gave up")
    assert int(out.level_end[0]) == 3 and ref.restart_count.max() == 0
    restarted = np.flatnonzero(out.restart_count > np.asarray(state.restart_count))
    for r in restarted:
        np.testing.assert_allclose(out.C[r], _shape(ref.C[0], 0.8), rtol=1e-4, atol=1e-6)
        assert np.isclose(np.trace(out.C[r]), 9.0, rtol=1e-5)
    np.testing.assert_allclose(out.sigma[restarted], 0.05)


@pytest.mark.slow
def test_the_feasibility_margin_keeps_the_search_off_the_limits():
    """optimizer.feasibility_margin: a candidate that keeps its limits by less than the margin is
    not feasible to the search (float32), so its best stays feasible in float64."""
    import dataclasses

    from jaxarrival.config import load_config
    from jaxarrival.search import assemble
    from jaxarrival.search.base import SearchSpace

    typed, _ = load_config("config", ["optimizer=refine", "parameterization.order=3",
                                      "optimizer.max_order=4", "optimizer.order_step=1",
                                      "optimizer.restarts=2", "optimizer.population_size=8"])
    space = SearchSpace(order=3, ends_m=ENDS, lo=LO, hi=HI, nodes=201)
    n_free = level_space((3, 4), ENDS, LO, HI).dims[-1]
    best = {}
    for margin in (None, 1e-6):
        opt = dataclasses.replace(typed.optimizer, feasibility_margin=margin)
        s = assemble.make_strategy(opt, n_free, 1e-9, space)
        state = s.init(jax.random.PRNGKey(0))
        cand, state = jax.jit(s.ask)(jax.random.PRNGKey(1), state)  # compiled: faster than eager
        shape = cand.shape[:2]
        state = jax.jit(s.tell)(state, cand, Fitness(jnp.full(shape, 10.0), jnp.full(shape, -5e-7),
                                                     jnp.ones(shape)))
        best[margin] = np.asarray(s.metrics(state).best_feasible)
    np.testing.assert_array_equal(best[None], [10.0, 10.0])   # 5e-7 inside: feasible ...
    assert np.all(np.isinf(best[1e-6]))                       # ... but not 1e-6 inside


def test_a_last_level_of_fewer_slots_is_refused_where_it_cannot_be():
    space = level_space((3, 4), ENDS, LO, HI)
    for extra in (dict(last_restarts=3, last_population_size=8),   # 3 x 8 does not divide 16
                  dict(last_restarts=3),                            # more slots than the 2
                  dict(last_restarts=1, last_population_size=32)):  # more than a generation
        with pytest.raises(ValueError, match="last level"):
            make_refine(space=space, restarts=2, population_size=8, shares=(0.5, 0.5),
                        fidelity=level_fidelity(2), **extra)
    with pytest.raises(ValueError, match="fidelity"):
        make_refine(space=space, restarts=2, population_size=8, shares=(0.5, 0.5), last_restarts=1)


def test_coarse_levels_do_not_depend_on_the_chunking(fidelity_runs):
    (_, a, _), (_, b, _) = fidelity_runs
    for x, y in zip(jax.tree.leaves(jax.device_get(a.carry)), jax.tree.leaves(jax.device_get(b.carry))):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
    np.testing.assert_array_equal(a.convergence, b.convergence)


def test_level_shares():
    assert level_shares(3, 0.4) == pytest.approx([0.4, 0.3, 0.3])
    assert level_shares(3, 0.5, 0.14) == pytest.approx([0.5, 0.36, 0.14])
    assert level_shares(2, 0.6, 0.4) == [0.6, 0.4]
    assert level_shares(1, 0.4, 0.2) == [1.0]
    assert level_fidelity(3) == (1, 1, 0)


@pytest.mark.slow
def test_coarse_evaluator_checks_the_constraints_on_the_fine_nodes():
    from jaxarrival.config import load_config
    from jaxarrival.evaluate import make_batch_evaluator
    from jaxarrival.model import build_model
    from jaxarrival.populations import load_population

    typed, _ = load_config("evaluate", ["population=case1"])
    model = build_model(typed)
    pop = load_population(typed.population, model.frame)
    p = jax.random.uniform(jax.random.PRNGKey(1), (4, 15), minval=0.3, maxval=0.7)
    fine = make_batch_evaluator(6, 41, pop, model).evaluate(p)
    coarse = make_batch_evaluator(6, 14, pop, model).evaluate(p)
    checked = make_batch_evaluator(6, 14, pop, model, check_nodes=41).evaluate(p)
    np.testing.assert_array_equal(np.asarray(checked[1]), np.asarray(fine[1]))   # fine limits
    np.testing.assert_array_equal(np.asarray(checked[0]), np.asarray(coarse[0]))  # coarse noise


def test_finalise_reports_a_levels_route_that_beats_every_slot_when_fidelities_mix():
    from jaxarrival.search.base import Elite
    from jaxarrival.search.driver import Carry, SearchRun
    from jaxarrival.search.finalise import finalise
    from jaxarrival.search.refine import Levels

    slots = np.array([[0.3, 0.3], [0.4, 0.4]])
    level_points = np.array([[0.1, 0.1], [0.2, 0.2]])

    def reevaluate(points):  # the "float64" value: 1000 x the first coordinate, all feasible
        return [dict(report=None, awakenings=1000.0 * p[0], feasible=True, max_violation=-1.0,
                     flight_time_s=1.0, p=np.asarray(p)) for p in points]

    class Strat:
        @staticmethod
        def best(state):
            return Elite(x=slots, objective=np.array([300.0, 400.0]), violation=np.zeros(2),
                         flight_time=np.ones(2))

    run = SearchRun(carry=Carry(None, None), convergence=np.zeros((0, 6)), stop_reason="x",
                    search_seconds=0.0, generations_here=0, per_generation=4, strategy="refine")
    calls = []

    def stages(mixed):
        return lambda state: Levels(points=level_points, objectives=np.array([95.0, 190.0]), mixed=mixed,
                                    summary=lambda f, b, lvl=None: calls.append(lvl) or {"from": lvl})

    one = finalise(run, Strat, reevaluate, levels=stages(False))
    assert one.finalists[one.best_restart]["awakenings"] == 300.0 and calls[-1] is None
    mixed = finalise(run, Strat, reevaluate, levels=stages(True))
    assert mixed.finalists[mixed.best_restart]["awakenings"] == 100.0  # level 1's route
    np.testing.assert_array_equal(mixed.points[mixed.best_restart], level_points[0])
    assert mixed.search_objective == 95.0 and calls[-1] == 0
    np.testing.assert_array_equal(slots[0], [0.3, 0.3])  # the strategy's own arrays untouched
