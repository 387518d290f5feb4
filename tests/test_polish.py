"""Tests for jaxarrival.search.polish: the differentiable objective and the never-worse, never-NaN polish."""

from __future__ import annotations

import jaxarrival  # noqa: F401  (before jax: one CPU device per core)
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from helpers import small_model, small_observers
from jaxarrival.search import ga as G
from jaxarrival.search.driver import make_runner
from jaxarrival.evaluate import (
    make_batch_evaluator, normalised_from_control_points, straight_line_control_points,
)
from jaxarrival.search.polish import make_objective, make_polisher, smooth_violation

ORDER, NODES, N_FREE = 4, 21, 9
R = 4  # rows per polish call (one compiled shape for every test)
TOL = 1e-9


pytestmark = pytest.mark.slow  # compiles gradients of the whole model


def degenerate_point(model) -> np.ndarray:
    """Every free control point on the start point: zero path speed at tau = 0 (not flyable)."""
    lo, hi = model.box.lo, model.box.hi
    start = (model.end_points_m[:, 0] - lo) / (hi - lo)
    return np.repeat(start, ORDER - 1)


@pytest.fixture(scope="module")
def setup():
    model = small_model(ORDER, NODES)
    obs = small_observers()
    ev = make_batch_evaluator(ORDER, NODES, obs, model)
    polish = make_polisher(ORDER, NODES, obs, model, steps=50, learning_rate=5e-3, penalty=1e3,
                           evaluator=ev)
    # starting points: the GA's best after a few generations, polished once (so that some are
    # feasible), and a point the physics cannot fly
    line = normalised_from_control_points(straight_line_control_points(model, ORDER), model)
    ga = G.make_ga(restarts=R - 1, population_size=16, n_free=N_FREE)
    runner = make_runner(ga, ev.evaluate)
    carry, _ = runner.run_chunk(runner.init(jax.random.PRNGKey(0), line[None]), 21)
    best = ga.best(carry.state).x
    p_ga = jnp.concatenate([best, jnp.asarray(degenerate_point(model), jnp.float32)[None]])
    first = polish(p_ga)
    return dict(model=model, obs=obs, ev=ev, polish=polish, p_ga=p_ga, first=first)


def check_not_worse(ev, p0, result):
    """The promises of the polish, checked with the batched evaluator."""
    p0 = np.asarray(p0, np.float32)  # host arrays: the evaluator compiles once per placement
    p, j, v, gain = (np.asarray(a) for a in result)
    assert p.shape == p0.shape
    assert np.all(np.isfinite(p)) and np.all((p >= 0.0) & (p <= 1.0))
    assert not np.any(np.isnan(j)) and not np.any(np.isnan(v)) and np.all(np.isfinite(gain))
    j0, v0, _ = (np.asarray(a) for a in ev.evaluate(jnp.asarray(p0)))
    j1, v1, _ = (np.asarray(a) for a in ev.evaluate(jnp.asarray(p)))
    np.testing.assert_array_equal(j1, j)  # the reported values are the evaluator's
    np.testing.assert_array_equal(v1, v)
    assert not np.any(np.asarray(G.compare(j0, v0, j1, v1, TOL))), "polish returned a worse point"
    feasible0 = v0 <= TOL
    assert np.all(v1[feasible0] <= TOL), "polish made a feasible point infeasible"
    assert np.all(j1[feasible0] <= j0[feasible0])
    assert np.all(gain >= 0.0)
    both = feasible0 & (v1 <= TOL)
    np.testing.assert_allclose(gain[both], j0[both] - j1[both], rtol=1e-6, atol=1e-3)
    assert np.all(gain[~both] == 0.0)
    unchanged = ~np.asarray(G.compare(j1, v1, j0, v0, TOL))
    np.testing.assert_array_equal(p[unchanged], p0[unchanged])
    return j0, v0, j1, v1


def test_objective_matches_batch_evaluator(setup):
    objective = jax.jit(jax.vmap(make_objective(ORDER, NODES, setup["obs"], setup["model"])))
    p = jnp.concatenate([setup["p_ga"], setup["first"].p_best,
                         jax.random.uniform(jax.random.PRNGKey(3), (4, N_FREE))])
    out = objective(p)
    j, v, _ = (np.asarray(a) for a in setup["ev"].evaluate(p))
    # the near-singular point (row R-1 and its copy) may be finite in one and not the other
    # (float32 round-off of a near-zero path speed); the evaluator's verdict is what counts
    assert not np.isfinite(j[R - 1]) and not np.isfinite(v[R - 1])
    rows = np.asarray(out.finite) & np.isfinite(j)
    rows[[R - 1, 2 * R - 1]] = False
    assert rows.sum() >= 2 * R - 2
    np.testing.assert_allclose(np.asarray(out.awakenings)[rows], j[rows], rtol=1e-5)
    np.testing.assert_allclose(np.asarray(out.max_violation)[rows], v[rows], rtol=1e-5, atol=1e-6)
    # the smooth violation is zero exactly where every node is inside its bounds
    sv = np.asarray(jax.vmap(smooth_violation)(out.violations))
    np.testing.assert_array_equal(sv[rows] == 0.0, v[rows] <= 0.0)


def test_objective_over_observer_tiles_equals_one_tile(setup):
    """30 observers in 4 tiles of 8 (2 padded): same awakenings and gradient as one tile."""
    whole = make_objective(ORDER, NODES, setup["obs"], setup["model"])
    tiled = make_objective(ORDER, NODES, setup["obs"], setup["model"], observer_tile=8)
    p = setup["first"].p_best[0]
    (j1, g1), (j2, g2) = (jax.jit(jax.value_and_grad(lambda q, f=f: f(q).awakenings))(p)
                          for f in (whole, tiled))
    assert float(j2) == pytest.approx(float(j1), rel=1e-5)
    np.testing.assert_allclose(np.asarray(g2), np.asarray(g1), rtol=1e-4, atol=1e-4 * float(
        np.max(np.abs(np.asarray(g1)))))


def test_objective_gradient_float64_matches_finite_differences(setup):
    with jax.enable_x64(True):
        objective = make_objective(ORDER, NODES, setup["obs"], setup["model"], dtype=jnp.float64)
        f = jax.jit(lambda p: objective(p).awakenings + 1e3 * smooth_violation(objective(p).violations))
        g = jax.jit(jax.grad(lambda p: objective(p).awakenings
                             + 1e3 * smooth_violation(objective(p).violations)))
        p = jnp.asarray(setup["p_ga"][0], jnp.float64)
        grad = np.asarray(g(p))
        assert np.all(np.isfinite(grad)) and np.any(grad != 0.0)
        rng = np.random.default_rng(0)
        for _ in range(3):
            d = jnp.asarray(rng.normal(size=N_FREE))
            h = 1e-6
            fd = (float(f(p + h * d)) - float(f(p - h * d))) / (2 * h)
            assert fd == pytest.approx(float(grad @ np.asarray(d)), rel=2e-3, abs=1e-3)


def test_polish_never_worse_from_the_ga(setup):
    j0, v0, j1, v1 = check_not_worse(setup["ev"], setup["p_ga"], setup["first"])
    assert not np.isfinite(v1[R - 1])  # the unflyable point stays as it was, without NaN
    np.testing.assert_array_equal(np.asarray(setup["first"].p_best[R - 1]),
                                  np.asarray(setup["p_ga"][R - 1]))
    # the polish does something on this problem: some point improves by the feasibility rules
    assert np.asarray(G.compare(j1, v1, j0, v0, TOL)).any()


def test_polish_never_worse_from_feasible_points(setup):
    p0 = setup["first"].p_best
    assert np.any(np.asarray(setup["first"].violation) <= TOL), "fixture: no feasible start"
    result = setup["polish"](p0)
    j0, v0, j1, v1 = check_not_worse(setup["ev"], p0, result)
    feasible0 = v0 <= TOL
    assert np.all(v1[feasible0] <= TOL)


@settings(max_examples=12, deadline=None)
@given(hnp.arrays(np.float64, (R, N_FREE),
                  elements=st.sampled_from([0.0, 1.0, 0.5, 1e-6]) | st.floats(0.0, 1.0)))
def test_polish_never_nan_never_worse_anywhere(setup, p0):
    p0 = np.asarray(p0, np.float32)
    p0[0] = degenerate_point(setup["model"])
    check_not_worse(setup["ev"], p0, setup["polish"](p0))


def test_polish_rejects_bad_input(setup):
    with pytest.raises(ValueError, match="p0"):
        setup["polish"](np.zeros((2, N_FREE + 1)))
    with pytest.raises(ValueError, match="steps"):
        make_polisher(ORDER, NODES, setup["obs"], setup["model"], steps=0, learning_rate=1e-3,
                      penalty=1.0, evaluator=setup["ev"])

