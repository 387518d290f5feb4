"""Tests for jaxarrival.search.ga: feasibility rules, bounded operators, elitism, determinism, resume."""

from __future__ import annotations


import jaxarrival  # noqa: F401  (before jax: one CPU device per core)
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from helpers import small_model, small_observers
from jaxarrival.search import ga as G
from jaxarrival.search.driver import make_runner
from jaxarrival.evaluate import (
    make_batch_evaluator, normalised_from_control_points, straight_line_control_points,
)

ORDER, NODES = 4, 21
R, P = 3, 8


@pytest.fixture(scope="module")
def setup():
    model = small_model(ORDER, NODES)
    ev = make_batch_evaluator(ORDER, NODES, small_observers(), model)
    calls = {"n": 0}

    def counting(p):  # runs at trace time only: counts compilations of the fused chunk
        calls["n"] += 1
        return ev.evaluate(p)

    params = G.ga_params(ev.n_free)
    ga = G.make_ga(restarts=R, population_size=P, n_free=ev.n_free, params=params, elite=2,
                   tournament=2)
    runner = make_runner(ga, counting)
    line = normalised_from_control_points(straight_line_control_points(model, ORDER), model)
    carry0 = runner.init(jax.random.PRNGKey(0), line[None])
    first, _ = runner.run_chunk(carry0, 1)  # the initial population, evaluated
    ten, metrics_ten = runner.run_chunk(first, 10)
    return dict(model=model, ev=ev, ga=ga, runner=runner, params=params, line=line,
                carry0=carry0, first=first, ten=ten, metrics_ten=metrics_ten, calls=calls)


def tree_equal(a, b) -> bool:
    return all(np.array_equal(np.asarray(x), np.asarray(y))
               for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)))


# --------------------------------------------------------------------------------------------
# Feasibility rules


def test_compare_hand_cases():
    inf, nan = np.inf, np.nan
    #            a_awak  a_viol   b_awak  b_viol  a better?
    cases = [(900.0, 0.0, 100.0, 0.01, True),     # feasible beats infeasible, whatever J
             (100.0, 0.01, 900.0, 0.0, False),
             (100.0, -0.2, 200.0, -0.5, True),   # both feasible: fewer awakenings
             (200.0, -0.5, 100.0, -0.2, False),
             (100.0, 0.0, 100.0, -0.3, False),   # tie on J: not better
             (900.0, 0.02, 100.0, 0.05, True),   # both infeasible: smaller violation
             (100.0, 0.05, 900.0, 0.02, False),
             (100.0, 1e-9, 200.0, 0.0, True),    # on the tolerance: feasible
             (100.0, 2e-9, 200.0, 0.0, False),   # beyond it: infeasible
             (inf, inf, 100.0, 5.0, False),      # not computable is the worst
             (100.0, 5.0, inf, inf, True),
             (nan, 0.0, 100.0, 0.0, False),      # NaN counts as +inf
             (100.0, 0.0, nan, 0.0, True),
             (100.0, nan, 100.0, 3.0, False),
             (inf, inf, inf, inf, False)]
    a_j, a_v, b_j, b_v, want = (np.array(c) for c in zip(*cases))
    got = np.asarray(G.compare(a_j, a_v, b_j, b_v))
    np.testing.assert_array_equal(got, want.astype(bool))
    # antisymmetric where both are not ties
    rev = np.asarray(G.compare(b_j, b_v, a_j, a_v))
    assert not np.any(got & rev)


def test_compare_tolerance_argument():
    assert bool(G.compare(100.0, 0.005, 200.0, 0.0, tol=0.01))
    assert not bool(G.compare(100.0, 0.005, 200.0, 0.0))


def test_ranking_and_best_of():
    awak = jnp.array([[500.0, 300.0, 100.0, 400.0, jnp.nan],
                      [10.0, 20.0, 30.0, 40.0, 50.0]])
    viol = jnp.array([[0.0, -0.1, 0.3, -0.2, 0.0],
                      [0.5, 0.2, 0.1, jnp.inf, 0.3]])
    order = np.asarray(G.ranking(awak, viol))
    np.testing.assert_array_equal(order[0], [1, 3, 0, 4, 2])  # NaN J (feasible) after every finite
    np.testing.assert_array_equal(order[1], [2, 1, 4, 0, 3])  # all infeasible: by violation
    state = G.GAState(population=jnp.zeros((2, 5, 1)), objective=awak, violation=viol,
                      flight_time=jnp.zeros((2, 5)), generation=jnp.zeros((), jnp.int32))
    np.testing.assert_array_equal(np.asarray(G.best_of(state)), [1, 2])


def test_ranking_agrees_with_compare():
    rng = np.random.default_rng(3)
    awak = jnp.asarray(rng.choice([100.0, 200.0, 300.0, np.inf], 40))
    viol = jnp.asarray(rng.choice([-0.1, 0.0, 0.1, 0.2, np.inf], 40))
    order = np.asarray(G.ranking(awak, viol))
    a, v = awak[order], viol[order]
    # no later entry is strictly better than an earlier one
    later_better = np.asarray(G.compare(a[None, :], v[None, :], a[:, None], v[:, None]))
    assert not np.any(np.triu(later_better, k=1))


# --------------------------------------------------------------------------------------------
# Operators


@jax.jit
def _vary(key, x1, x2, prob, eta):
    c1, c2 = G.sbx_crossover(key, x1, x2, prob, eta)
    return c1, c2, G.polynomial_mutation(key, x1, prob, eta)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), eta=st.sampled_from([0.0, 0.5, 2.0, 15.0, 100.0]),
       prob=st.sampled_from([0.0, 0.3, 1.0]))
def test_operators_keep_bounds(seed, eta, prob):
    rng = np.random.default_rng(seed)
    x1 = rng.choice([0.0, 1.0, 1e-7, 1.0 - 1e-7, 0.5], size=(64, 9))
    x1 = np.where(rng.random((64, 9)) < 0.5, x1, rng.random((64, 9)))
    x2 = np.where(rng.random((64, 9)) < 0.2, x1, rng.random((64, 9)))  # some equal genes
    x1, x2 = jnp.asarray(x1, jnp.float32), jnp.asarray(x2, jnp.float32)
    outs = _vary(jax.random.PRNGKey(seed), x1, x2, jnp.float32(prob), jnp.float32(eta))
    for out in outs:
        out = np.asarray(out)
        assert np.all(np.isfinite(out))
        assert np.all((out >= 0.0) & (out <= 1.0))
    if prob == 0.0:  # nothing crosses over, nothing mutates
        for out, ref in zip(outs, (x1, x2, x1)):
            np.testing.assert_array_equal(np.asarray(out), np.asarray(ref))


# The statistical tests feed the operators NumPy uniforms (the private forms that the GA's step
# uses), which saves compiling a PRNG call per shape.
_sbx = jax.jit(G.sbx)
_mutation = jax.jit(G.mutation)


def test_sbx_children_keep_identical_genes_and_spread_with_eta():
    rng = np.random.default_rng(1)
    n, d = 2000, 3
    x1 = jnp.full((n, d), 0.4)
    x2 = jnp.full((n, d), 0.6).at[:, 2].set(0.4)  # gene 2 identical in both parents
    u = [jnp.asarray(rng.random(shape), jnp.float32) for shape in ((n, 1), (n, d), (n, d), (n, d))]
    spread = []
    for eta in (1.0, 30.0):
        c1, c2 = _sbx(*u, x1, x2, 1.0, eta)
        np.testing.assert_array_equal(np.asarray(c1[:, 2]), np.float32(0.4))
        np.testing.assert_array_equal(np.asarray(c2[:, 2]), np.float32(0.4))
        # a gene takes part with probability 1/2; the others keep their parent's value
        moved = np.asarray(c1[:, 0] != x1[:, 0])
        assert 0.45 < moved.mean() < 0.55
        spread.append(float(jnp.std(c1[:, 0][moved])))
        # SBX is symmetric about the parents' mean (no clipping this far from the bounds at eta 30)
        if eta == 30.0:
            np.testing.assert_allclose(np.asarray(c1 + c2)[:, :2], 1.0, atol=1e-5)
    assert spread[0] > spread[1] > 0.0  # larger eta: children nearer the parents


def test_mutation_rate_and_eta():
    rng = np.random.default_rng(2)
    x = jnp.full((4000, 10), 0.5)
    mask, u = (jnp.asarray(rng.random(x.shape), jnp.float32) for _ in range(2))
    y = _mutation(mask, u, x, 0.1, 20.0)
    share = float(jnp.mean(y != x))
    assert 0.08 < share < 0.12
    small = float(jnp.mean(jnp.abs(_mutation(mask, u, x, 1.0, 100.0) - x)))
    large = float(jnp.mean(jnp.abs(_mutation(mask, u, x, 1.0, 1.0) - x)))
    assert 0.0 < small < large
    # at a bound the mutation can only move inward
    edge = _mutation(mask, u, jnp.zeros_like(x), 1.0, 1.0)
    assert float(edge.min()) == 0.0 and float(edge.max()) > 0.5


def test_tournament_picks_the_best_of_its_entrants():
    awak = jnp.array([50.0, 10.0, 30.0, 20.0, 40.0, 60.0, 70.0, 80.0])
    viol = jnp.array([0.0, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])  # index 1 infeasible
    rng = np.random.default_rng(0)
    winners = G.tournament_winners(jnp.asarray(rng.random((16, 64)), jnp.float32), awak, viol, 1e-9)
    np.testing.assert_array_equal(np.asarray(winners), 3)  # best feasible
    singles = np.asarray(G.tournament_winners(jnp.asarray(rng.random((400, 1)), jnp.float32), awak, viol, 1e-9))
    assert set(singles.tolist()) == set(range(8))  # size 1 is random selection
    # the key-taking public form gives the best of its entrants as well
    assert np.all(np.asarray(G.tournament_select(jax.random.PRNGKey(0), awak, viol, 16, size=64)) == 3)


# --------------------------------------------------------------------------------------------
# The GA


@pytest.mark.slow
def test_init_and_first_tell(setup):
    s0, s1, line = setup["carry0"].state, setup["first"].state, setup["line"]
    D = setup["ev"].n_free
    assert s0.population.shape == (R, P, D) and s0.population.dtype == jnp.float32
    assert s0.objective.shape == s0.violation.shape == s0.flight_time.shape == (R, P)
    assert int(s0.generation) == 0 and np.all(np.isinf(np.asarray(s0.objective)))
    assert setup["carry0"].key.dtype == jnp.uint32 and setup["carry0"].key.shape == (2,)
    pop = np.asarray(s0.population)
    assert np.all((pop >= 0.0) & (pop <= 1.0))
    np.testing.assert_allclose(pop[:, 0], np.broadcast_to(line, (R, D)), rtol=1e-6)
    assert not np.allclose(pop[0, 1:], pop[1, 1:])  # restarts draw different random points
    # the first ask is the initial population itself; the first tell stores the evaluator's fitness
    assert int(s1.generation) == 1
    np.testing.assert_array_equal(np.asarray(s1.population), pop)
    j, v, _ = setup["ev"].evaluate(s0.population.reshape(R * P, D))
    np.testing.assert_array_equal(np.asarray(s1.objective).ravel(), np.asarray(j))
    np.testing.assert_array_equal(np.asarray(s1.violation).ravel(), np.asarray(v))


def test_seed_cloud():
    point = np.array([0.0, 0.5, 1.0, 0.3])
    cloud = G.seed_cloud(7, point, 20, 0.1)
    assert cloud.shape == (20, 4)
    np.testing.assert_array_equal(cloud[0], point)
    assert np.all((cloud >= 0.0) & (cloud <= 1.0))
    assert 0.03 < np.std(cloud[1:, 1]) < 0.2
    np.testing.assert_array_equal(cloud, G.seed_cloud(7, point, 20, 0.1))
    assert not np.array_equal(cloud, G.seed_cloud(8, point, 20, 0.1))


@pytest.mark.slow
def test_init_rejects_bad_seeds(setup):
    ga = setup["ga"]
    with pytest.raises(ValueError, match="seeds"):
        ga.init(jax.random.PRNGKey(0), np.zeros((P + 1, setup["ev"].n_free)))
    with pytest.raises(ValueError, match="seeds"):
        ga.init(jax.random.PRNGKey(0), np.zeros((1, 5)))


@pytest.mark.slow
def test_make_ga_rejects_bad_structure(setup):
    D = setup["ev"].n_free
    with pytest.raises(ValueError, match="elite"):
        G.make_ga(restarts=1, population_size=4, n_free=D, elite=4)
    with pytest.raises(ValueError, match="population_size"):
        G.make_ga(restarts=1, population_size=1, n_free=D, elite=0)
    with pytest.raises(ValueError, match="mutation_prob"):
        G.ga_params(D, mutation_prob=1.5)
    with pytest.raises(ValueError, match="variation"):
        G.make_ga(restarts=1, population_size=4, n_free=D, variation="nonesuch")


@pytest.mark.slow
def test_chunk_shapes_bounds_metrics(setup):
    s, m = setup["ten"].state, setup["metrics_ten"]
    assert int(s.generation) == 11
    pop = np.asarray(s.population)
    assert np.all((pop >= 0.0) & (pop <= 1.0)) and np.all(np.isfinite(pop))
    for field in m:
        assert field.shape == (10, R)
    # the last metrics describe the final state
    ok = np.asarray(s.violation) <= 1e-9
    feas = np.where(ok, np.asarray(s.objective), np.inf)
    np.testing.assert_array_equal(np.asarray(m.best_feasible[-1]), feas.min(axis=1))
    np.testing.assert_allclose(np.asarray(m.feasible_share[-1]), ok.mean(axis=1))
    np.testing.assert_array_equal(np.asarray(m.best_violation[-1]), np.asarray(s.violation).min(axis=1))
    for r in range(R):
        want = np.median(feas[r][ok[r]]) if ok[r].any() else np.inf
        np.testing.assert_allclose(float(m.median_feasible[-1, r]), want, rtol=1e-6)
    # best() is each restart's best by the feasibility rules
    elite = setup["ga"].best(s)
    idx = np.asarray(G.best_of(s))
    np.testing.assert_array_equal(np.asarray(elite.x), pop[np.arange(R), idx])
    np.testing.assert_array_equal(np.asarray(elite.objective), np.asarray(s.objective)[np.arange(R), idx])


def _best_path(state0, metrics):
    """Best (objective, violation) of each restart: the start, then after each generation."""
    b = G.best_of(state0)
    j = [np.asarray(state0.objective[jnp.arange(state0.objective.shape[0]), b])]
    v = [np.asarray(state0.violation[jnp.arange(state0.objective.shape[0]), b])]
    feasible = np.isfinite(np.asarray(metrics.best_feasible))
    j += list(np.where(feasible, np.asarray(metrics.best_feasible), np.inf))
    v += list(np.where(feasible, 0.0, np.asarray(metrics.best_violation)))
    return np.array(j), np.array(v)


@pytest.mark.slow
def test_elitism_never_loses_the_best(setup):
    j, v = _best_path(setup["first"].state, setup["metrics_ten"])
    worse = np.asarray(G.compare(j[:-1], v[:-1], j[1:], v[1:]))
    assert not worse.any(), "a generation lost its best individual"
    # and the GA makes progress on this small problem
    assert bool(G.compare(j[-1], v[-1], j[0], v[0]).any())


@pytest.mark.slow
def test_same_seed_same_result_different_seed_different_population(setup):
    runner = setup["runner"]
    again = runner.run_chunk(runner.run_chunk(runner.init(jax.random.PRNGKey(0), setup["line"][None]), 1)[0], 10)
    assert tree_equal(again[0], setup["ten"])
    assert tree_equal(again[1], setup["metrics_ten"])
    other = runner.init(jax.random.PRNGKey(1), setup["line"][None])
    assert not np.array_equal(np.asarray(other.state.population),
                              np.asarray(setup["carry0"].state.population))


@pytest.mark.slow
def test_chunked_equals_unchunked_and_resume_from_a_checkpoint(setup, tmp_path):
    from jaxarrival.io.rundir import load_checkpoint, save_checkpoint
    from jaxarrival.search.driver import Carry

    runner = setup["runner"]
    half, m1 = runner.run_chunk(setup["first"], 5)
    save_checkpoint(tmp_path / "c.npz", "ga", half.state, half.key, np.zeros((0, 6)))
    state, key, _ = load_checkpoint(tmp_path / "c.npz", "ga", G.GAState)
    compiled = setup["calls"]["n"]
    full, m2 = runner.run_chunk(Carry(state, key), 5)
    assert setup["calls"]["n"] == compiled  # a carry from NumPy does not recompile
    assert tree_equal(full, setup["ten"])
    metrics = jax.tree.map(lambda a, b: jnp.concatenate([a, b]), m1, m2)
    assert tree_equal(metrics, setup["metrics_ten"])


@pytest.mark.slow
def test_changing_numeric_params_changes_the_search(setup):
    D = setup["ev"].n_free
    other = G.ga_params(D, crossover_prob=0.5, crossover_eta=3.0, mutation_prob=0.3, mutation_eta=5.0)
    ga2 = G.make_ga(restarts=R, population_size=P, n_free=D, params=other)
    r2 = make_runner(ga2, setup["ev"].evaluate)
    s2, _ = r2.run_chunk(setup["first"], 5)
    s1, _ = setup["runner"].run_chunk(setup["first"], 5)
    assert not np.array_equal(np.asarray(s2.state.population), np.asarray(s1.state.population))


@pytest.mark.parametrize("survival, variation", [("comma", "sbx"), ("plus", "differential"),
                                                 ("one_to_one", "differential")])
@pytest.mark.slow
def test_other_survival_and_variation(setup, survival, variation):
    """Each survival and variation keeps the bounds and never loses the best individual."""
    ev = setup["ev"]
    ga = G.make_ga(restarts=2, population_size=P, n_free=ev.n_free, elite=2,
                   survival=survival, variation=variation)
    runner = make_runner(ga, ev.evaluate)
    first, _ = runner.run_chunk(runner.init(jax.random.PRNGKey(5), setup["line"][None]), 1)
    s, m = runner.run_chunk(first, 4)
    pop = np.asarray(s.state.population)
    assert np.all(np.isfinite(pop)) and np.all((pop >= 0.0) & (pop <= 1.0))
    j, v = _best_path(first.state, m)
    assert not np.asarray(G.compare(j[:-1], v[:-1], j[1:], v[1:])).any()
    again, _ = runner.run_chunk(first, 4)
    assert tree_equal(again, s)


@pytest.mark.slow
def test_one_to_one_survival_never_makes_a_member_worse(setup):
    """DE's selection: member i is replaced only by its own trial, and only when not worse."""
    s = setup["first"].state
    pop = s.population
    rng = np.random.default_rng(0)
    child = jnp.asarray(rng.random(pop.shape[1:]), jnp.float32)
    fit = (s.objective[0], s.violation[0], s.flight_time[0])
    child_fit = tuple(jnp.asarray(a, jnp.float32) for a in (
        rng.choice([100.0, 1e6], P), rng.choice([-0.1, 0.5], P), rng.random(P)))
    new_pop, new_fit = G.survive_one_to_one(pop[0], fit, child, child_fit, 1e-9, 0)
    worse = np.asarray(G.compare(fit[0], fit[1], new_fit[0], new_fit[1]))
    assert not worse.any(), "one_to_one survival made a member worse"
    changed = np.any(np.asarray(new_pop) != np.asarray(pop[0]), axis=-1)
    np.testing.assert_array_equal(np.asarray(new_pop)[changed], np.asarray(child)[changed])
    np.testing.assert_array_equal(np.asarray(new_fit[0])[~changed], np.asarray(fit[0])[~changed])
    with pytest.raises(ValueError, match="one_to_one"):
        G.make_ga(restarts=1, population_size=P, n_free=setup["ev"].n_free, survival="one_to_one",
                  variation="sbx")
