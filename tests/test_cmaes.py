"""Tests for jaxarrival.search.cmaes: Hansen 2016 parameters, the bound transform, the update alone,
convergence through a driver-like lax.scan (sphere, rotated ellipsoid, Rosenbrock, a bound optimum,
a constrained optimum), NaN safety, determinism, restarts in place, seeds, checkpoints."""

from __future__ import annotations

import functools
import math

import jaxarrival  # noqa: F401  (before jax)
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxarrival.model.feasibility import FEASIBILITY_TOLERANCE
from jaxarrival.search import cmaes as cm
from jaxarrival.search.base import Fitness

D, R, G = 6, 4, 400
P = cm.default_population_size(D)  # 9
CENTRE = np.linspace(0.3, 0.7, D)
_Q = np.linalg.qr(np.random.default_rng(0).normal(size=(D, D)))[0]
HESSIAN = _Q @ np.diag(10.0 ** (4 * np.arange(D) / (D - 1))) @ _Q.T  # condition 1e4, rotated
ON_BOUND = CENTRE.copy()
ON_BOUND[0], ON_BOUND[1] = 0.0, 1.0


def _feasible(obj):
    return obj, jnp.zeros_like(obj)


def _rosenbrock(x):
    z = 1.0 + 4.0 * (x - 0.6)  # optimum at x = 0.6
    a, b = z[..., :-1], z[..., 1:]
    return _feasible(jnp.sum(100 * (b - a ** 2) ** 2 + (1 - a) ** 2, -1))


def _chaos(x):  # NaN and inf objectives and violations in parts of the box
    obj = jnp.where(x[..., 0] > 0.6, jnp.nan,
                    jnp.where(x[..., 1] < 0.3, jnp.inf, jnp.sum((x - CENTRE) ** 2, -1)))
    viol = jnp.where(x[..., 2] > 0.7, jnp.nan, jnp.where(x[..., 3] < 0.2, jnp.inf, 0.0))
    return obj, viol


PROBLEMS = {  # name -> (R, P, D) candidates -> (objective, violation), each (R, P)
    "sphere": lambda x: _feasible(jnp.sum((x - CENTRE) ** 2, -1)),
    "ellipsoid": lambda x: _feasible(jnp.einsum("rpi,ij,rpj->rp", x - CENTRE,
                                                jnp.asarray(HESSIAN, x.dtype), x - CENTRE)),
    "rosenbrock": _rosenbrock,
    "bound": lambda x: _feasible(jnp.sum((x - ON_BOUND) ** 2, -1)),
    "constrained": lambda x: (jnp.sum(x, -1), jnp.maximum(0.5 - x[..., 0], 0.0)),
    "chaos": _chaos,
    "all_nan": lambda x: (jnp.full(x.shape[:-1], jnp.nan, x.dtype),) * 2,
    "constant": lambda x: _feasible(jnp.zeros(x.shape[:-1], x.dtype)),
}
NAMES = list(PROBLEMS)


def _as(dtype, f):
    return lambda x: tuple(jnp.asarray(a, dtype) for a in f(x))


def any_nan(tree) -> jax.Array:
    return jnp.any(jnp.stack([jnp.any(jnp.isnan(a)) for a in jax.tree.leaves(tree)
                              if jnp.issubdtype(a.dtype, jnp.floating)]))


@pytest.fixture(scope="module")
def setup():
    """One strategy and ONE compiled driver for every problem (lax.switch on the problem index)."""
    s = cm.make_cmaes(restarts=R, population_size=P, n_free=D)
    traces = {"n": 0}

    def step(carry, key):  # the driver's loop body: ask -> evaluate -> tell
        state, problem = carry
        x, state = s.ask(key, state)
        obj, viol = jax.lax.switch(problem, [_as(x.dtype, PROBLEMS[n]) for n in NAMES], x)
        state = s.tell(state, x, Fitness(obj, viol, 2.0 * obj))
        trace = dict(lo=x.min(), hi=x.max(), best=state.best_objective, mean=state.mean,
                     C=state.C, sigma=state.sigma, restarts=state.restart_count,
                     stalled=cm.stalled(state), nan=any_nan(state), metrics=s.metrics(state))
        return (state, problem), trace

    @jax.jit
    def drive(key, state, problem):
        traces["n"] += 1
        (state, _), trace = jax.lax.scan(step, (state, problem), jax.random.split(key, G))
        return state, trace

    cache = {}

    def run(name, seed=1, state=None):
        if state is not None:
            return drive(jax.random.PRNGKey(seed), state, NAMES.index(name))
        if (name, seed) not in cache:
            state0 = s.init(jax.random.PRNGKey(seed + 100))
            cache[name, seed] = drive(jax.random.PRNGKey(seed), state0, NAMES.index(name))
        return cache[name, seed]

    jitted = dict(init=jax.jit(s.init), ask=jax.jit(s.ask), tell=jax.jit(s.tell))
    return dict(s=s, run=run, traces=traces, **jitted)


# --------------------------------------------------------------------------------------------
# Parameters and operators alone


def test_cma_params_by_hand():
    p = cm.cma_params(2, 6)
    w = np.log(3.5) - np.log(np.arange(1, 7))  # Hansen 2016 eq. 49
    assert p.mu == 3
    np.testing.assert_allclose(p.weights[:3], w[:3] / w[:3].sum(), rtol=1e-12)
    assert math.isclose(p.weights[:3].sum(), 1.0, rel_tol=1e-12)
    assert math.isclose(p.mu_eff, 2.028611, abs_tol=1e-6)
    assert math.isclose(p.c_sigma, 4.028611 / 9.028611, abs_tol=1e-6)
    assert math.isclose(p.d_sigma, 1.0 + p.c_sigma, abs_tol=1e-12)  # sqrt((mu_eff-1)/3) < 1
    assert math.isclose(p.c_c, (4 + 2.028611 / 2) / (6 + 2.028611), abs_tol=1e-6)
    assert math.isclose(p.c_1, 2 / (3.3 ** 2 + 2.028611), abs_tol=1e-6)
    assert math.isclose(p.c_mu, 2 * (0.028611 + 1 / 2.028611) / (16 + 2.028611), abs_tol=1e-6)
    # negative weights: alpha_mu_eff^- = 1 + 2 * 2.431919 / (2.028611 + 2) is the smallest
    assert np.all(p.weights[3:] < 0) and np.all(np.diff(p.weights) < 0)
    assert math.isclose(p.weights[3:].sum(), -(1 + 2 * 2.431919 / 4.028611), abs_tol=1e-5)
    assert math.isclose(p.chi_n, math.sqrt(2) * (1 - 1 / 8 + 1 / 84), rel_tol=1e-12)
    assert cm.default_population_size(15) == 12 and cm.default_population_size(6) == 9


def test_transform_in_box_identity_periodic_and_inverse():
    x = jnp.linspace(-7.0, 7.0, 20001)
    y = jax.jit(cm.transform)(x)
    assert 0.0 <= float(y.min()) < 1e-9 and 1 - 1e-9 < float(y.max()) <= 1.0
    inner = (x >= 0.05) & (x <= 0.95)
    np.testing.assert_array_equal(y[inner], x[inner])
    np.testing.assert_allclose(jax.jit(cm.transform)(x + cm.PERIOD), y, atol=1e-12)
    assert float(jnp.max(jnp.abs(jnp.diff(y)))) <= float(x[1] - x[0]) + 1e-12  # 1-Lipschitz
    u = jnp.linspace(0.0, 1.0, 1001)
    np.testing.assert_allclose(jax.jit(lambda v: cm.transform(cm.inverse_transform(v)))(u), u,
                               atol=1e-12)
    np.testing.assert_allclose(cm.transform(jnp.array([-0.05, 1.05, 2.15])), [0.0, 1.0, 0.0],
                               atol=1e-15)


def test_update_by_hand():
    p = cm.cma_params(3, 6)
    rng = np.random.default_rng(1)
    m, sigma, g = np.array([0.1, 0.2, 0.3]), 0.5, 0
    geno = m + sigma * rng.normal(size=(6, 3))
    order = np.array([2, 0, 5, 1, 4, 3])
    eye = np.eye(3)
    update = jax.jit(functools.partial(cm.update, p))
    mean, s2, C, ps, pc = update(jnp.asarray(m), jnp.asarray(sigma), jnp.asarray(eye),
                                 jnp.asarray(eye), jnp.ones(3), jnp.zeros(3), jnp.zeros(3),
                                 jnp.asarray(g), jnp.asarray(geno), jnp.asarray(order))
    y = (geno[order] - m) / sigma
    y_w = p.weights[:3] @ y[:3]
    np.testing.assert_allclose(mean, m + sigma * y_w, rtol=1e-12)
    ps_h = math.sqrt(p.c_sigma * (2 - p.c_sigma) * p.mu_eff) * y_w
    np.testing.assert_allclose(ps, ps_h, rtol=1e-12)
    np.testing.assert_allclose(
        s2, sigma * math.exp(min(1, p.c_sigma / p.d_sigma * (np.linalg.norm(ps_h) / p.chi_n - 1))),
        rtol=1e-12)
    h = np.linalg.norm(ps_h) / math.sqrt(1 - (1 - p.c_sigma) ** 2) < (1.4 + 2 / 4) * p.chi_n
    pc_h = h * math.sqrt(p.c_c * (2 - p.c_c) * p.mu_eff) * y_w
    np.testing.assert_allclose(pc, pc_h, rtol=1e-12)
    w_circ = np.where(p.weights >= 0, p.weights, p.weights * 3 / np.sum(y ** 2, -1))
    C_h = ((1 + p.c_1 * (1 - h) * p.c_c * (2 - p.c_c) - p.c_1 - p.c_mu * p.weights.sum()) * eye
           + p.c_1 * np.outer(pc_h, pc_h) + p.c_mu * np.einsum("i,ij,ik->jk", w_circ, y, y))
    np.testing.assert_allclose(C, C_h, rtol=1e-10)
    assert np.all(np.linalg.eigvalsh(np.asarray(C)) > 0)


def test_eigen_floor_and_symmetrise():
    C = jnp.array([[1.0, 2.0], [2.0, 1.0]]) + jnp.array([[0.0, 1e-3], [0.0, 0.0]])  # eig -1, 3
    eigen = jax.jit(cm.eigen)
    C2, B, d, cond = eigen(C)
    assert float(cond) == math.inf
    np.testing.assert_allclose(C2, C2.T)
    np.testing.assert_allclose(np.sort(np.asarray(d) ** 2), [3.0005 / cm.MAX_CONDITION, 3.0005],
                               rtol=1e-6)
    np.testing.assert_allclose((B * d ** 2) @ B.T, C2, atol=1e-12)
    _, _, d, cond = eigen(jnp.diag(jnp.array([4.0, 1.0])))
    assert float(cond) == 4.0 and sorted(np.asarray(d).tolist()) == [1.0, 2.0]


def test_inject_clips_far_steps_only():
    eye, m = jnp.eye(3), jnp.full(3, 0.5)
    pts = jnp.array([[0.55, 0.5, 0.45], [1.0, 0.0, 1.0]])
    g = jax.jit(cm.inject)(pts, m, jnp.asarray(0.05), eye, jnp.ones(3))
    np.testing.assert_allclose(g[0], pts[0], atol=1e-12)  # a step of length sqrt(2): kept
    step = np.linalg.norm((np.asarray(g[1]) - 0.5) / 0.05)
    assert math.isclose(step, math.sqrt(3) + 6 / 5, rel_tol=1e-9)


def test_improved_and_no_effect():
    inf, tol = math.inf, FEASIBILITY_TOLERANCE
    cases = [((1.0, 0.0, 2.0, 0.0), True), ((1.999, 0.0, 2.0, 0.0), True),
             ((2.0 - 1e-9, 0.0, 2.0, 0.0), False),  # below the relative margin 1e-6
             ((5.0, 0.0, 1.0, 0.1), True), ((1.0, 0.1, 5.0, 0.0), False),
             ((1.0, 0.1, 1.0, 0.2), True), ((1.0, 0.0, inf, inf), True),
             ((inf, inf, inf, inf), False), ((math.nan, 0.0, 1.0, 0.0), False)]
    args, want = (np.array(c) for c in zip(*cases))
    got = jax.jit(cm.improved, static_argnums=(4, 5))(*args.T, 1e-6, tol)
    np.testing.assert_array_equal(got, want)
    eye, m = jnp.eye(2, dtype=jnp.float32), jnp.full(2, 0.5, jnp.float32)
    one = jnp.ones(2, jnp.float32)
    no_effect = jax.jit(jax.vmap(cm.no_effect, (None, 0, None, None, None)))
    np.testing.assert_array_equal(no_effect(m, jnp.array([1e-3, 1e-9], jnp.float32), eye, eye, one),
                                  [False, True])


# --------------------------------------------------------------------------------------------
# Through a driver-like lax.scan


@pytest.mark.slow
def test_sphere(setup):
    state, trace = setup["run"]("sphere")
    assert np.all(np.asarray(state.best_objective) < 1e-6)
    np.testing.assert_allclose(state.best_x, np.broadcast_to(CENTRE, (R, D)), atol=1e-3)
    first = np.argmax(np.asarray(trace["best"]) < 1e-6, axis=0)
    assert np.all(first < 100)  # measured: about 60 generations (540 evaluations)
    assert state.mean.dtype == jnp.float32 and state.C.dtype == jnp.float32


@pytest.mark.slow
def test_rotated_ellipsoid_learns_the_hessian(setup):
    state, trace = setup["run"]("ellipsoid")
    assert np.all(np.asarray(state.best_objective) < 1e-6)
    # the learned C is the inverse Hessian up to a factor: compare at generation 120 in the slots
    # not yet restarted (the transform mirrors a coordinate whose genotype mean is in a mirrored
    # copy of the box, so the genotype Hessian is S H S with S = diag(+-1))
    g = 120
    fresh = np.asarray(trace["restarts"][g]) == 0
    assert fresh.sum() >= 3
    for r in np.flatnonzero(fresh):
        C, m = np.asarray(trace["C"][g, r], np.float64), np.asarray(trace["mean"][g, r])
        S = np.diag(np.where((m < -0.05) | (m > 1.05), -1.0, 1.0))
        L = np.linalg.cholesky(C)
        ev = np.linalg.eigvalsh(L.T @ S @ HESSIAN @ S @ L)
        assert ev.max() / ev.min() < 30.0  # 1e4 with C = I (sigma only); measured 2.5-11
        assert np.linalg.cond(C) > 1000.0
    first = np.argmax(np.asarray(trace["best"]) < 1e-6, axis=0)
    assert np.all(first < 250)  # measured 120-180 generations


@pytest.mark.slow
def test_rosenbrock(setup):
    state, _ = setup["run"]("rosenbrock")
    best = np.asarray(state.best_objective)
    assert np.sum(best < 1e-4) >= 2
    r = int(np.argmin(best))
    np.testing.assert_allclose(state.best_x[r], np.full(D, 0.6), atol=1e-3)


@pytest.mark.slow
def test_optimum_on_the_bound_and_candidates_in_the_box(setup):
    state, trace = setup["run"]("bound")
    assert np.all(np.asarray(state.best_objective) < 1e-6)
    x = np.asarray(state.best_x)
    assert np.all(x[:, 0] < 1e-3) and np.all(x[:, 1] > 1 - 1e-3)
    for name in NAMES:
        _, tr = setup["run"](name)
        assert float(tr["lo"].min()) >= 0.0 and float(tr["hi"].max()) <= 1.0, name


@pytest.mark.slow
def test_constrained_optimum_feasibility_rules(setup):
    state, trace = setup["run"]("constrained")
    assert np.all(np.asarray(state.best_violation) <= FEASIBILITY_TOLERANCE)
    np.testing.assert_allclose(state.best_objective, 0.5, atol=1e-5)
    np.testing.assert_allclose(state.best_x[:, 0], 0.5, atol=1e-5)
    assert np.all(np.asarray(state.best_x[:, 1:]) < 1e-4)
    met = trace["metrics"]
    np.testing.assert_array_equal(met.best_feasible[-1], state.best_objective)
    assert np.all(np.asarray(met.feasible_share[-1]) > 0)
    assert np.all(np.asarray(met.best_violation[-1]) == 0)
    np.testing.assert_array_equal(state.best_flight_time, 2.0 * state.best_objective)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["chaos", "all_nan"])
def test_nan_and_inf_never_reach_the_state(setup, name):
    state, trace = setup["run"](name)
    assert not np.any(np.asarray(trace["nan"])) and not bool(any_nan(state))
    for a in (state.mean, state.sigma, state.C, state.B, state.d, state.p_sigma, state.p_c):
        assert np.all(np.isfinite(np.asarray(a)))
    if name == "chaos":
        assert np.all(np.asarray(state.best_objective) < 1e-6)  # the optimum is in the clean part


@pytest.mark.slow
def test_same_key_bit_identical_restarts_differ_no_recompile(setup):
    run = setup["run"]
    a, _ = run("rosenbrock")
    n = setup["traces"]["n"]
    b, _ = run("rosenbrock", state=setup["init"](jax.random.PRNGKey(101)))
    assert setup["traces"]["n"] == n  # the second call does not recompile
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    c, _ = run("rosenbrock", seed=2)
    assert not np.array_equal(a.best_x, c.best_x)
    s0 = setup["init"](jax.random.PRNGKey(0))
    m = np.asarray(s0.mean)
    assert len({tuple(row) for row in m}) == R and np.all((m >= 0.2) & (m <= 0.8))
    x, _ = setup["ask"](jax.random.PRNGKey(3), s0)
    assert len({tuple(np.asarray(row[0])) for row in x}) == R


@pytest.mark.slow
def test_stall_restarts_in_place_and_keeps_best(setup):
    state, trace = setup["run"]("constant")
    restarts = np.asarray(trace["restarts"])
    stall_n = 10 + math.ceil(30 * D / P)
    # generation k (from 0) has run_age k: the run stops at generation stall_n
    assert np.all(restarts[stall_n] == 1) and np.all(restarts[stall_n - 1] == 0)
    assert np.all(restarts[-1] == G // (stall_n + 1))
    g = stall_n  # the restarted state: sigma0, C = I, a new mean in the box
    np.testing.assert_array_equal(trace["sigma"][g], np.full(R, 0.25, np.float32))
    np.testing.assert_array_equal(trace["C"][g], np.broadcast_to(np.eye(D), (R, D, D)))
    assert not np.allclose(trace["mean"][g], trace["mean"][g - 1])
    # the best-ever is the first candidate of generation 0 (ties never replace it)
    state0 = setup["init"](jax.random.PRNGKey(101))
    x0, _ = setup["ask"](jax.random.split(jax.random.PRNGKey(1), G)[0], state0)
    np.testing.assert_allclose(state.best_x, x0[:, 0], atol=1e-6)  # eager vs jit: 1 ulp
    stalled = np.asarray(trace["stalled"])
    assert not stalled[stall_n - 1].any() and stalled[stall_n].all() and stalled[-1].all()
    _, sphere = setup["run"]("sphere")
    assert not np.asarray(sphere["stalled"][40]).any()


@pytest.mark.slow
def test_seeds_are_generation_zero_candidates(setup):
    seeds = np.array([[0.5] * D, [0.0, 1.0, 0.25, 0.75, 0.1, 0.9]], np.float32)
    state = setup["init"](jax.random.PRNGKey(0), seeds=seeds)
    x, state = setup["ask"](jax.random.PRNGKey(1), state)
    np.testing.assert_array_equal(x[:, :2], np.broadcast_to(seeds, (R, 2, D)))
    assert not np.any(np.all(np.asarray(x[:, 2:]) == seeds[0], axis=-1))
    obj = jnp.tile(jnp.where(jnp.arange(P) == 1, -1.0, 1.0).astype(jnp.float32), (R, 1))
    state = setup["tell"](state, x, Fitness(obj, jnp.zeros_like(obj), obj))
    np.testing.assert_array_equal(state.best_x, np.broadcast_to(seeds[1], (R, D)))
    x1, _ = setup["ask"](jax.random.PRNGKey(2), state)
    assert not np.any(np.all(np.asarray(x1) == seeds[0], axis=-1))
    assert np.all(np.isfinite(np.asarray(state.mean)))  # the far seed's step was clipped
    with pytest.raises(ValueError):
        setup["s"].init(jax.random.PRNGKey(0), seeds=np.zeros((P + 1, D)))


@pytest.mark.slow
def test_metrics_of_a_hand_made_generation(setup):
    s = setup["s"]
    state = setup["init"](jax.random.PRNGKey(0))
    x, state = setup["ask"](jax.random.PRNGKey(1), state)
    obj = jnp.tile(jnp.arange(P, dtype=jnp.float32), (R, 1))
    viol = jnp.tile(jnp.where(jnp.arange(P) % 3 == 0, 0.5, 0.0).astype(jnp.float32), (R, 1))
    state = setup["tell"](state, x, Fitness(obj, viol, obj))
    met = s.metrics(state)
    np.testing.assert_array_equal(met.best_feasible, np.ones(R))
    np.testing.assert_array_equal(met.median_feasible, np.full(R, 4.5))  # median of 1 2 4 5 7 8
    np.testing.assert_allclose(met.feasible_share, np.full(R, 6 / 9), rtol=1e-6)
    np.testing.assert_array_equal(met.best_violation, np.zeros(R))
    np.testing.assert_array_equal(state.best_x, x[:, 1])


@pytest.mark.slow
def test_checkpoint_roundtrip_resumes_exactly(setup, tmp_path):
    run = setup["run"]
    state, _ = run("sphere")
    np.savez(tmp_path / "ckpt.npz", **{k: np.asarray(v) for k, v in state._asdict().items()})
    with np.load(tmp_path / "ckpt.npz") as f:
        loaded = cm.CMAESState(**{k: jnp.asarray(f[k]) for k in cm.CMAESState._fields})
    a, _ = run("sphere", seed=5, state=state)
    b, _ = run("sphere", seed=5, state=loaded)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)


def test_build_errors():
    with pytest.raises(ValueError):
        cm.make_cmaes(restarts=0, population_size=8, n_free=3)
    with pytest.raises(ValueError):
        cm.make_cmaes(restarts=2, population_size=8, n_free=3, mean_low=0.9, mean_high=0.1)


def test_restart_in_place_off():
    s = cm.make_cmaes(restarts=2, population_size=6, n_free=3, stall_generations=3,
                      restart_in_place=False)

    def step(state, key):
        x, state = s.ask(key, state)
        obj = jnp.zeros((2, 6), jnp.float32)
        return s.tell(state, x, Fitness(obj, obj, obj)), None

    state, _ = jax.jit(lambda k: jax.lax.scan(step, s.init(k), jax.random.split(k, 8)))(
        jax.random.PRNGKey(1))
    assert np.all(np.asarray(cm.stalled(state)))  # best-ever not improved since generation 0
    assert np.all(np.asarray(state.run_age) == 7)  # the stop criterion holds, the caller decides
    assert np.all(np.asarray(state.restart_count) == 0)
    assert np.all(np.asarray(state.run_generation) == 8)


# --------------------------------------------------------------------------------------------
# IPOP: population growth at restarts, fixed shapes


@pytest.mark.slow
def test_ipop_slot_updates_once_per_lambda_k_samples_as_plain_cmaes():
    """A slot of lambda = 2P gathers two asks, then makes exactly the lambda = 2P update."""
    R2, P2, D2 = 2, 4, 3
    s = cm.make_cmaes(restarts=R2, population_size=P2, n_free=D2, population_growth=2)
    state = s.init(jax.random.PRNGKey(0))
    state = state._replace(level=jnp.asarray([1, 0], jnp.int32))  # slot 0: lambda 8, slot 1: 4
    rng = np.random.default_rng(3)
    genos, objs = [], []
    for step in range(2):
        before = state
        x, state = s.ask(jax.random.PRNGKey(10 + step), state)
        obj = jnp.asarray(rng.normal(size=(R2, P2)), jnp.float32)
        viol = jnp.where(obj > 1.0, 0.3, 0.0).astype(jnp.float32)
        genos.append(np.asarray(state.genotypes[0]))
        objs.append((np.asarray(obj[0]), np.asarray(viol[0])))
        state = s.tell(state, x, Fitness(obj, viol, obj))
        if step == 0:  # slot 0 waits, slot 1 updated
            np.testing.assert_array_equal(state.mean[0], before.mean[0])
            np.testing.assert_array_equal(state.C[0], before.C[0])
            assert not np.array_equal(state.mean[1], before.mean[1])
            assert state.fill.tolist() == [1, 0] and state.run_generation.tolist() == [0, 1]
    assert state.fill.tolist() == [0, 0] and state.run_generation.tolist() == [1, 2]
    geno = np.concatenate(genos)
    obj = np.concatenate([o for o, _ in objs])
    viol = np.concatenate([v for _, v in objs])
    from jaxarrival.model.feasibility import ranking
    order = np.asarray(ranking(jnp.asarray(obj), jnp.asarray(viol), FEASIBILITY_TOLERANCE))
    eye = jnp.eye(D2)
    mean, sigma, C, _, _ = cm.update(cm.cma_params(D2, 8), before.mean[0], before.sigma[0], eye,
                                     eye, jnp.ones(D2), jnp.zeros(D2), jnp.zeros(D2),
                                     jnp.asarray(0), jnp.asarray(geno), jnp.asarray(order))
    C, _, _, _ = cm.eigen(C)
    np.testing.assert_allclose(state.mean[0], cm._wrap(mean), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(state.sigma[0], sigma, rtol=1e-5)
    np.testing.assert_allclose(state.C[0], C, rtol=1e-4, atol=1e-6)


def test_ipop_restarts_double_lambda_up_to_the_cap():
    R2, P2, D2 = 2, 4, 3
    s = cm.make_cmaes(restarts=R2, population_size=P2, n_free=D2, population_growth=2,
                      max_population_size=4 * P2, stall_generations=3)

    def step(state, key):
        x, state = s.ask(key, state)
        obj = jnp.zeros((R2, P2), jnp.float32)  # flat: every run stops by TolHistFun
        # level and restarts as the generation was asked
        return s.tell(state, x, Fitness(obj, obj, obj)), (state.level, state.restart_count)

    G2 = 4 + 4 * 2 + 4 * 4 + 4 * 4  # a run is 4 updates: lambda 4, 8, 16, then 16 again
    state, (level, restarts) = jax.jit(
        lambda k: jax.lax.scan(step, s.init(k), jax.random.split(k, G2)))(jax.random.PRNGKey(2))
    level, restarts = np.asarray(level)[:, 0], np.asarray(restarts)[:, 0]
    assert level.tolist() == [0] * 4 + [1] * 8 + [2] * 16 + [2] * 16
    assert restarts.tolist() == [0] * 4 + [1] * 8 + [2] * 16 + [3] * 16  # before each tell
    assert np.asarray(state.restart_count).tolist() == [4, 4]
    assert state.buffer_genotypes.shape == (R2, 4 * P2, D2)
    with pytest.raises(ValueError):
        cm.make_cmaes(restarts=1, population_size=4, n_free=2, population_growth=1.5)
    with pytest.raises(ValueError):
        cm.make_cmaes(restarts=1, population_size=4, n_free=2, population_growth=2,
                      max_population_size=2)


# --------------------------------------------------------------------------------------------
# The eigendecompositions of the restarts, one after another (no deadlock on two CPU devices)


def test_eigen_all_is_vmap_of_eigen_bit_for_bit():
    a = jax.random.normal(jax.random.PRNGKey(3), (5, 7, 7))
    C = a @ jnp.swapaxes(a, -1, -2) + 1e-3 * jnp.eye(7)
    C = C.at[2].set(jnp.diag(jnp.array([1.0, 1e-20, 1, 1, 1, 1, 1])))  # one floored
    for got, want in zip(jax.jit(cm.eigen_all)(C), jax.jit(jax.vmap(cm.eigen))(C)):
        np.testing.assert_array_equal(np.asarray(got), np.asarray(want))


_TWO_DEVICES = """
import jaxarrival, jax
from jaxarrival.config import load_config
from jaxarrival.model import build_model
from jaxarrival.populations import load_population
from jaxarrival.search.assemble import plan_search, run_plan
assert len(jax.devices()) == 2
typed, _ = load_config("config", ["population=case2", "parameterization.nodes=51",
                                  "optimizer.max_evaluations=2560", "optimizer.checkpoint_every=5"])
model = build_model(typed)
run = run_plan(plan_search(typed, model=model, pop=load_population(typed.population, model.frame)))
print("done", run.stop_reason)
"""


@pytest.mark.slow
def test_search_on_two_cpu_devices_does_not_deadlock(tmp_path):
    # Before eigen_all, the replicated CMA-ES update ran a batched eigh on each device at once;
    # each waited for intra-op threads the other held, and at 51 nodes the search hung at once
    # (every try). A hang is the failure this checks; the limit is far above the ~15 s it takes.
    import os
    import subprocess
    import sys

    env = dict(os.environ, JAXARRIVAL_CPU_DEVICES="2", JAXARRIVAL_COMPILATION_CACHE="off")
    env.pop("XLA_FLAGS", None)
    try:
        out = subprocess.run([sys.executable, "-c", _TWO_DEVICES], capture_output=True, text=True,
                             timeout=300, env=env, cwd=tmp_path)
    except subprocess.TimeoutExpired:
        pytest.fail("the search on two CPU devices did not finish in 300 s (deadlock)")
    assert out.returncode == 0, out.stderr[-2000:]
    done = int(out.stdout.split()[1])  # the budget is checked after each chunk, and a chunk ends
    assert out.stdout.startswith("done") and 2560 <= done < 2560 + 1280  # where a level changes shape
