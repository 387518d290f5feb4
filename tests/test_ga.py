"""Tests for jaxarrival.search.ga: feasibility rules, bounded operators, elitism, determinism, resume."""

from __future__ import annotations

import pathlib

import jaxarrival  # noqa: F401  (before jax: one CPU device per core)
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from helpers import small_model, small_observers
from jaxarrival.search import ga as G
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

    def counting(p):  # runs at trace time only: counts compilations of the GA's functions
        calls["n"] += 1
        return ev.evaluate(p)

    ga = G.make_ga(counting, restarts=R, population_size=P, n_free=ev.n_free, elite=2,
                   tournament=2)
    params = G.ga_params(ev.n_free)
    line = normalised_from_control_points(straight_line_control_points(model, ORDER), model)
    state0 = ga.init(jax.random.PRNGKey(0), params, seeds=line[None])
    ten, metrics_ten = ga.run_chunk(state0, params, 10)
    return dict(model=model, ev=ev, ga=ga, params=params, line=line, state0=state0, ten=ten,
                metrics_ten=metrics_ten, calls=calls)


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
    state = G.GAState(population=jnp.zeros((2, 5, 1)), awakenings=awak, violation=viol,
                      flight_time=jnp.zeros((2, 5)), key=jax.random.PRNGKey(0),
                      generation=jnp.zeros((), jnp.int32))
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
_sbx = jax.jit(G._sbx)
_mutation = jax.jit(G._mutation)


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
    winners = G._winners(jnp.asarray(rng.random((16, 64)), jnp.float32), awak, viol, 1e-9)
    np.testing.assert_array_equal(np.asarray(winners), 3)  # best feasible
    singles = np.asarray(G._winners(jnp.asarray(rng.random((400, 1)), jnp.float32), awak, viol, 1e-9))
    assert set(singles.tolist()) == set(range(8))  # size 1 is random selection
    # the key-taking public form gives the best of its entrants as well
    assert np.all(np.asarray(G.tournament_select(jax.random.PRNGKey(0), awak, viol, 16, size=64)) == 3)


# --------------------------------------------------------------------------------------------
# The GA


def test_init(setup):
    s, line = setup["state0"], setup["line"]
    D = setup["ev"].n_free
    assert s.population.shape == (R, P, D) and s.population.dtype == jnp.float32
    assert s.awakenings.shape == s.violation.shape == s.flight_time.shape == (R, P)
    assert s.key.dtype == jnp.uint32 and s.key.shape == (2,)
    assert s.generation.dtype == jnp.int32 and int(s.generation) == 0
    pop = np.asarray(s.population)
    assert np.all((pop >= 0.0) & (pop <= 1.0))
    np.testing.assert_allclose(pop[:, 0], np.broadcast_to(line, (R, D)), rtol=1e-6)
    assert not np.allclose(pop[0, 1:], pop[1, 1:])  # restarts draw different random points
    # the stored fitness is the evaluator's
    j, v, t = setup["ev"].evaluate(s.population.reshape(R * P, D))
    np.testing.assert_array_equal(np.asarray(s.awakenings).ravel(), np.asarray(j))
    np.testing.assert_array_equal(np.asarray(s.violation).ravel(), np.asarray(v))


def test_seed_cloud():
    point = np.array([0.0, 0.5, 1.0, 0.3])
    cloud = G.seed_cloud(7, point, 20, 0.1)
    assert cloud.shape == (20, 4)
    np.testing.assert_array_equal(cloud[0], point)
    assert np.all((cloud >= 0.0) & (cloud <= 1.0))
    assert 0.03 < np.std(cloud[1:, 1]) < 0.2
    np.testing.assert_array_equal(cloud, G.seed_cloud(7, point, 20, 0.1))
    assert not np.array_equal(cloud, G.seed_cloud(8, point, 20, 0.1))


def test_init_rejects_bad_seeds(setup):
    with pytest.raises(ValueError, match="seeds"):
        setup["ga"].init(0, setup["params"], seeds=np.zeros((P + 1, setup["ev"].n_free)))
    with pytest.raises(ValueError, match="seeds"):
        setup["ga"].init(0, setup["params"], seeds=np.zeros((1, 5)))


def test_make_ga_rejects_bad_structure(setup):
    ev = setup["ev"]
    with pytest.raises(ValueError, match="elite"):
        G.make_ga(ev, restarts=1, population_size=4, n_free=ev.n_free, elite=4)
    with pytest.raises(ValueError, match="population_size"):
        G.make_ga(ev, restarts=1, population_size=1, n_free=ev.n_free, elite=0)
    with pytest.raises(ValueError, match="mutation_prob"):
        G.ga_params(ev.n_free, mutation_prob=1.5)


def test_run_chunk_shapes_bounds_metrics(setup):
    s, m = setup["ten"], setup["metrics_ten"]
    assert int(s.generation) == 10
    pop = np.asarray(s.population)
    assert np.all((pop >= 0.0) & (pop <= 1.0)) and np.all(np.isfinite(pop))
    for field in m:
        assert field.shape == (10, R)
    # the last metrics describe the final state
    ok = np.asarray(s.violation) <= 1e-9
    feas = np.where(ok, np.asarray(s.awakenings), np.inf)
    np.testing.assert_array_equal(np.asarray(m.best_feasible[-1]), feas.min(axis=1))
    np.testing.assert_allclose(np.asarray(m.feasible_share[-1]), ok.mean(axis=1))
    np.testing.assert_array_equal(np.asarray(m.best_violation[-1]), np.asarray(s.violation).min(axis=1))
    for r in range(R):
        want = np.median(feas[r][ok[r]]) if ok[r].any() else np.inf
        np.testing.assert_allclose(float(m.median_feasible[-1, r]), want, rtol=1e-6)
    # the population is kept sorted best first, so best_of is index 0
    np.testing.assert_array_equal(np.asarray(G.best_of(s)), 0)


def test_elitism_never_loses_the_best(setup):
    ga, params = setup["ga"], setup["params"]
    s = setup["state0"]
    best_j = [np.asarray(s.awakenings[jnp.arange(R), G.best_of(s)])]
    best_v = [np.asarray(s.violation[jnp.arange(R), G.best_of(s)])]
    s, m = ga.run_chunk(s, params, 10)
    # the best individual by the feasibility rules, generation by generation
    feasible = np.isfinite(np.asarray(m.best_feasible))
    best_j += list(np.where(feasible, np.asarray(m.best_feasible), np.inf))
    best_v += list(np.where(feasible, 0.0, np.asarray(m.best_violation)))
    best_j, best_v = np.array(best_j), np.array(best_v)
    worse = np.asarray(G.compare(best_j[:-1], best_v[:-1], best_j[1:], best_v[1:]))
    assert not worse.any(), "a generation lost its best individual"
    # and the GA makes progress on this small problem
    assert bool(G.compare(best_j[-1], best_v[-1], best_j[0], best_v[0]).any())


def test_same_key_same_result_different_key_different_population(setup):
    ga, params = setup["ga"], setup["params"]
    again = ga.run_chunk(ga.init(jax.random.PRNGKey(0), params, seeds=setup["line"][None]), params, 10)
    assert tree_equal(again[0], setup["ten"])
    assert tree_equal(again[1], setup["metrics_ten"])
    other = ga.init(jax.random.PRNGKey(1), params, seeds=setup["line"][None])
    assert not np.array_equal(np.asarray(other.population), np.asarray(setup["state0"].population))
    assert not np.array_equal(np.asarray(other.key), np.asarray(setup["state0"].key))


def test_chunked_equals_unchunked_and_resume_from_saved_state(setup, tmp_path):
    ga, params = setup["ga"], setup["params"]
    half, m1 = ga.run_chunk(setup["state0"], params, 5)
    # checkpoint without pickle, reload, continue
    for name, value in half._asdict().items():
        np.save(tmp_path / f"{name}.npy", np.asarray(value), allow_pickle=False)
    loaded = G.GAState(**{name: jnp.asarray(np.load(tmp_path / f"{name}.npy", allow_pickle=False))
                          for name in G.GAState._fields})
    compiled = setup["calls"]["n"]
    full, m2 = ga.run_chunk(loaded, params, 5)
    assert setup["calls"]["n"] == compiled  # a state from NumPy does not recompile
    assert tree_equal(full, setup["ten"])
    metrics = jax.tree.map(lambda a, b: jnp.concatenate([a, b]), m1, m2)
    assert tree_equal(metrics, setup["metrics_ten"])
    # one generation at a time gives the same too
    s = setup["state0"]
    for _ in range(5):
        s, _ = ga.step(s, params)
    assert tree_equal(s, half)


def test_changing_numeric_params_does_not_recompile(setup):
    ga, calls = setup["ga"], setup["calls"]
    s = setup["state0"]
    ga.run_chunk(s, setup["params"], 5)  # compiled by the tests above or here
    before = calls["n"]
    other = G.ga_params(setup["ev"].n_free, crossover_prob=0.5, crossover_eta=3.0,
                        mutation_prob=0.3, mutation_eta=5.0)
    s2, _ = ga.run_chunk(s, other, 5)
    s3, _ = ga.run_chunk(s2, other._replace(crossover_eta=7), 5)  # a Python number is cast
    assert calls["n"] == before
    assert not np.array_equal(np.asarray(s2.population), np.asarray(ga.run_chunk(s, setup["params"], 5)[0].population))


def test_compare_de_script_runs(capsys):
    """scripts/compare_de.py end to end on a tiny problem (the examples run in the suite)."""
    import importlib.util

    path = pathlib.Path(__file__).resolve().parents[1] / "scripts" / "compare_de.py"
    spec = importlib.util.spec_from_file_location("compare_de", path)
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    rc = script.main(["--population", "case2", "--generations", "4", "--population-size", "8",
                      "--restarts", "2", "--chunk", "2", "--quiet",
                      f"parameterization.order={ORDER}", f"parameterization.nodes={NODES}"])
    assert rc == 0
    out = capsys.readouterr().out
    rows = [line for line in out.splitlines() if line.strip().startswith(("ga |", "de |"))]
    assert len(rows) == 2
    assert "80 evaluations" in out.replace("evaluations per method", "evaluations")


@pytest.mark.parametrize("survival, variation", [("comma", "sbx"), ("plus", "differential"),
                                                 ("one_to_one", "differential")])
def test_other_survival_and_variation(setup, survival, variation):
    """Each survival and variation keeps the bounds and never loses the best individual."""
    ev = setup["ev"]
    ga = G.make_ga(ev, restarts=2, population_size=P, n_free=ev.n_free, elite=2,
                   survival=survival, variation=variation)
    params = setup["params"]
    s0 = ga.init(5, params, seeds=setup["line"][None])
    s, m = ga.run_chunk(s0, params, 4)
    pop = np.asarray(s.population)
    assert np.all(np.isfinite(pop)) and np.all((pop >= 0.0) & (pop <= 1.0))
    b0 = G.best_of(s0)
    j = [np.asarray(s0.awakenings[jnp.arange(2), b0])]
    v = [np.asarray(s0.violation[jnp.arange(2), b0])]
    feasible = np.isfinite(np.asarray(m.best_feasible))
    j += list(np.where(feasible, np.asarray(m.best_feasible), np.inf))
    v += list(np.where(feasible, 0.0, np.asarray(m.best_violation)))
    j, v = np.array(j), np.array(v)
    assert not np.asarray(G.compare(j[:-1], v[:-1], j[1:], v[1:])).any()
    again, _ = ga.run_chunk(s0, params, 4)
    assert tree_equal(again, s)


def test_one_to_one_survival_never_makes_a_member_worse(setup):
    """DE's selection: member i is replaced only by its own trial, and only when not worse."""
    ev = setup["ev"]
    ga = G.make_ga(ev, restarts=2, population_size=P, n_free=ev.n_free, survival="one_to_one",
                   variation="differential")
    s = ga.init(3, setup["params"], seeds=setup["line"][None])
    replaced = 0
    for _ in range(3):
        new, _ = ga.step(s, setup["params"])
        worse = np.asarray(G.compare(s.awakenings, s.violation, new.awakenings, new.violation))
        assert not worse.any(), "one_to_one survival made a member worse"
        changed = np.any(np.asarray(new.population) != np.asarray(s.population), axis=-1)
        kept = ~changed
        np.testing.assert_array_equal(np.asarray(new.awakenings)[kept], np.asarray(s.awakenings)[kept])
        replaced += int(changed.sum())
        s = new
    assert replaced > 0
    with pytest.raises(ValueError, match="one_to_one"):
        G.make_ga(ev, restarts=1, population_size=P, n_free=ev.n_free, survival="one_to_one",
                  variation="sbx")
