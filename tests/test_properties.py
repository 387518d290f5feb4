"""Property tests (hypothesis): never NaN, anywhere in the search box and beyond it.

docs/model.md section 6: inside jitted code nothing raises; a trajectory whose numbers are
not finite is infeasible with max_violation = +inf. Any control points (coincident ones, paths
that reverse, that touch the ground) give finite or +inf values, never NaN.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from jaxarrival.evaluate import (
    as_observers, control_points_from_normalised, evaluate_trajectory, make_batch_evaluator,
    make_trajectory_evaluator,
)
from jaxarrival.model.noise import NoiseOptions, Segments, lamax_db, sel_db

ORDER, NODES, BATCH = 4, 21, 6
N_FREE = 3 * (ORDER - 1)
SETTINGS = settings(max_examples=40, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@pytest.fixture(scope="module")
def obs_xy():
    """12 observers, some right under the end points and on the runway axis."""
    return np.array([
        [-57869.0, 12000.0, 3000.0], [-11341.0, 0.0, 3000.0], [0.0, 0.0, 0.0],
        [-30000.0, 5000.0, 6000.0], [-75000.0, -25000.0, 3000.0], [-40000.0, 25000.0, 3000.0],
        [-20000.0, -10000.0, 3000.0], [-5000.0, 2000.0, 3000.0], [-60000.0, 0.0, 3000.0],
        [-50000.0, 11000.0, 3000.0], [-15000.0, -500.0, 3000.0], [5000.0, 0.0, 3000.0],
    ])


@pytest.fixture(scope="module")
def evaluators(model, obs_xy):
    out = {}
    for name, dt in (("32", jnp.float32), ("64", jnp.float64)):
        obs = as_observers(obs_xy, dt)
        out["batch" + name] = make_batch_evaluator(ORDER, NODES, obs, model, dtype=dt, chunk=3)
        out["single" + name] = make_trajectory_evaluator(ORDER, NODES, obs, model, dtype=dt)
    return out


def _special_values(model):
    """Normalised coordinates of the end points and of the box edges: coincident points."""
    lo, hi = model.box.lo, model.box.hi
    ends = model.end_points_m
    return sorted({0.0, 1.0, 0.5, *((ends[i, j] - lo[i]) / (hi[i] - lo[i])
                                    for i in range(3) for j in range(2))})


def _p_strategy(model):
    coord = st.one_of(st.floats(0.0, 1.0, allow_nan=False), st.sampled_from(_special_values(model)))
    row = st.lists(coord, min_size=N_FREE, max_size=N_FREE)
    # repeat one individual's coordinates inside it: coincident interior control points
    return st.lists(row, min_size=BATCH, max_size=BATCH).map(np.asarray)


def _assert_never_nan(j, mv, tf, tol):
    j, mv, tf = np.asarray(j, np.float64), np.asarray(mv, np.float64), np.asarray(tf, np.float64)
    assert not np.any(np.isnan(j)) and not np.any(np.isnan(mv)) and not np.any(np.isnan(tf))
    assert np.all(j >= 0.0) and np.all(tf >= 0.0)
    # +inf awakenings (non-finite physics) must come with max_violation = +inf: infeasible
    assert np.all(np.isinf(mv[np.isinf(j)]))
    assert not np.any(mv[np.isinf(j)] <= tol)


def _check_single(run, cp, obs_xy, model):
    rep = evaluate_trajectory(cp, obs_xy, model, nodes=NODES, evaluator=run)
    values = [rep.awakenings, rep.max_violation, rep.flight_time_s]
    assert not any(math.isnan(v) for v in values)
    assert not np.any(np.isnan(rep.sel_db)) and not np.any(np.isnan(rep.lamax_db))
    if not math.isfinite(rep.awakenings) or not math.isfinite(rep.max_violation):
        assert rep.max_violation == math.inf and not rep.feasible
        assert rep.awakenings == math.inf
    if not all(np.all(np.isfinite(getattr(rep.states, k))) for k in rep.states._fields):
        # non-finite physics: infeasible with +inf, never a NaN verdict
        assert rep.max_violation == math.inf and not rep.feasible
    return rep


@pytest.mark.slow
@pytest.mark.parametrize("dtype", ["32", "64"])
def test_batched_evaluator_never_nan_in_the_box(model, evaluators, obs_xy, dtype):
    batch, single = evaluators["batch" + dtype], evaluators["single" + dtype]

    @SETTINGS
    @given(p=_p_strategy(model), dup=st.integers(0, N_FREE - 1))
    def check(p, dup):
        p = p.copy()
        # make two interior control points of the first individual coincide in x, y and h
        k = dup % (ORDER - 1)
        for c in range(3):
            p[0, c * (ORDER - 1) + (k + 1) % (ORDER - 1)] = p[0, c * (ORDER - 1) + k]
        j, mv, tf = batch.evaluate(p)
        _assert_never_nan(j, mv, tf, model.feasibility_tolerance)
        # the single-trajectory report of the first individual is never NaN either and, in
        # float64, reaches the same verdict (float32 may round an extreme case either way)
        cp = np.asarray(control_points_from_normalised(jnp.asarray(p[0], batch.dtype), model, ORDER),
                        np.float64)
        rep = _check_single(single, cp, obs_xy, model)
        if dtype == "64":
            assert np.isinf(rep.max_violation) == np.isinf(float(mv[0]))
            assert (rep.max_violation <= model.feasibility_tolerance) == bool(
                mv[0] <= model.feasibility_tolerance)

    check()


def test_single_evaluator_never_nan_for_any_control_points(model, evaluators, obs_xy):
    """Control points in metres, anywhere in (and beyond) the box, with exact coincidences."""
    run = evaluators["single64"]
    lo, hi = model.box.lo, model.box.hi
    span = hi - lo

    @SETTINGS
    @given(u=hnp.arrays(np.float64, (3, ORDER + 1), elements=st.floats(-0.2, 1.2)),
           same=st.lists(st.integers(0, ORDER), min_size=0, max_size=ORDER + 1))
    def check(u, same):
        cp = lo[:, None] + span[:, None] * u
        for i in same:  # exact coincidences with the first point (zero path speed if adjacent)
            cp[:, i] = cp[:, 0]
        _check_single(run, cp, obs_xy, model)

    check()


@pytest.mark.slow
def test_all_control_points_identical_is_infeasible_with_inf(model, evaluators, obs_xy):
    """Zero path speed: the physics is not finite -> infeasible, max_violation = awakenings = +inf."""
    point = np.array([-30000.0, 1000.0, 1500.0])
    for dt in ("32", "64"):
        rep = evaluate_trajectory(np.repeat(point[:, None], ORDER + 1, axis=1), obs_xy, model,
                                  nodes=NODES, evaluator=evaluators["single" + dt])
        assert rep.max_violation == math.inf and rep.awakenings == math.inf and not rep.feasible
        assert np.all(np.isinf(rep.sel_db)) and not np.any(np.isnan(rep.sel_db))
    # through the batch evaluator: every interior point on the start point -> zero speed at tau=0
    lo, hi = model.box.lo, model.box.hi
    start = (model.end_points_m[:, 0] - lo) / (hi - lo)
    p = np.repeat(start, ORDER - 1)[None, :].repeat(BATCH, axis=0)
    cp0 = np.asarray(control_points_from_normalised(jnp.asarray(p[0]), model, ORDER))
    assert np.array_equal(cp0[:, 1], cp0[:, 0]), "float64 p -> P must hit the start exactly"
    j, mv, tf = evaluators["batch64"].evaluate(p)
    assert np.all(np.isinf(np.asarray(mv))) and np.all(np.isinf(np.asarray(j)))


# --------------------------------------------------------------------------------------------
# Noise kernels on arbitrary segments

_sel = jax.jit(sel_db, static_argnums=(4,))
_lmax = jax.jit(lamax_db, static_argnums=(4,))


@pytest.mark.parametrize("dtype", [jnp.float32, jnp.float64], ids=["float32", "float64"])
def test_noise_kernels_finite_on_any_segments(model, dtype):
    params = model.cast(dtype).noise
    opts = [NoiseOptions("doc29", "dp"), NoiseOptions("simple", "doc29"), NoiseOptions("doc29", "doc29")]

    @SETTINGS
    @given(nodes=hnp.arrays(np.float64, (6, 3), elements=st.floats(-3000.0, 3000.0)),
           thrust=st.floats(500.0, 60000.0), speed=st.floats(40.0, 200.0),
           mu=st.floats(-1.5, 1.5), ground=st.booleans(), vertical=st.booleans())
    def check(nodes, thrust, speed, mu, ground, vertical):
        nodes = nodes.copy()
        nodes[:, 2] = np.abs(nodes[:, 2]) * (0.0 if ground else 1.0)
        nodes[2] = nodes[1]                      # a zero-length segment
        if vertical:
            nodes[4, :2] = nodes[3, :2]          # a vertical segment
        d = np.diff(nodes, axis=0)
        lam = np.linalg.norm(d, axis=1)
        hor = np.linalg.norm(d[:, :2], axis=1)
        u = np.divide(d, lam[:, None], out=np.zeros_like(d), where=lam[:, None] > 0)
        uh = np.divide(d[:, :2], hor[:, None], out=np.zeros_like(d[:, :2]), where=hor[:, None] > 0)
        n = len(lam)
        seg = Segments(*(jnp.asarray(a, dtype) for a in (
            nodes[:-1, 0], nodes[:-1, 1], nodes[:-1, 2], u[:, 0], u[:, 1], u[:, 2], lam,
            uh[:, 0], uh[:, 1], np.full(n, thrust), np.full(n, speed), np.full(n, mu))))
        # observers at the segment start points (on the ground below them) and nearby
        ox = jnp.asarray(np.concatenate([nodes[:, 0], nodes[:, 0] + 10.0]), dtype)
        oy = jnp.asarray(np.concatenate([nodes[:, 1], nodes[:, 1] - 700.0]), dtype)
        for o in opts:
            assert np.all(np.isfinite(np.asarray(_sel(seg, ox, oy, params, o))))
            assert np.all(np.isfinite(np.asarray(_lmax(seg, ox, oy, params, o))))

    check()
