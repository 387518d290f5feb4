"""Evaluators: batched == single, float32 fast path vs float64, no recompilation, input errors."""

from __future__ import annotations

import jax
import jax.monitoring
import jax.numpy as jnp
import numpy as np
import pytest

from jaxarrival.errors import InputError
from jaxarrival.evaluate.batch import deal_scored
from jaxarrival.evaluate import (
    as_observers, control_points_from_normalised, evaluate_trajectory, make_batch_evaluator,
    make_trajectory_evaluator, normalised_from_control_points, straight_line_control_points,
    tile_observers,
)

ORDER, SMALL_K = 6, 41


@pytest.fixture(scope="module")
def individuals(model, trajectories):
    """(9, 15) normalised individuals: the three hard-coded paths, 4 near the feasible one, 2
    anywhere. Nine is odd: the evaluator pads it to a multiple of the device count."""
    rng = np.random.default_rng(7)
    named = [normalised_from_control_points(trajectories[k], model)
             for k in ("feasible", "straight", "curved")]
    near = np.clip(named[0] + 0.05 * rng.standard_normal((4, named[0].size)), 0.0, 1.0)
    anywhere = rng.uniform(0.0, 1.0, (2, named[0].size))
    return np.concatenate([np.stack(named), near, anywhere])


@pytest.fixture(scope="module")
def small(model, few_observers):
    """Batched and single evaluators in both precisions at K = 41 on 47 observers; the float64
    batch evaluator goes over the observers in three tiles of 16 (the last one padded), the
    float64 single evaluator in four tiles of 12 (one padded), the float32 ones in one tile."""
    out = {}
    for dt, tile, single_tile in ((jnp.float32, 2048, 16384), (jnp.float64, 20, 13)):
        obs = as_observers(few_observers, dt)
        out[dt] = (make_batch_evaluator(ORDER, SMALL_K, obs, model, dtype=dt, chunk=4,
                                        observer_tile=tile),
                   make_trajectory_evaluator(ORDER, SMALL_K, obs, model, dtype=dt,
                                             observer_tile=single_tile))
    return out


@pytest.mark.parametrize("dtype, rtol", [(jnp.float64, 1e-12), (jnp.float32, 2e-5)],
                         ids=["float64", "float32"])
@pytest.mark.slow
def test_batched_evaluator_equals_single_trajectory_evaluator(model, small, individuals,
                                                              few_observers, dtype, rtol):
    batch, single = small[dtype]
    p = jnp.asarray(individuals, dtype)
    j, mv, tf = (np.asarray(a) for a in batch.evaluate(p))
    assert j.shape == mv.shape == tf.shape == (len(individuals),)
    assert j.dtype == dtype
    cps = np.asarray(batch.to_control_points(p), dtype=np.float64)  # the same points, same dtype
    assert cps.shape == (len(individuals), 3, ORDER + 1)
    for i, cp in enumerate(cps):
        rep = evaluate_trajectory(cp, few_observers, model, nodes=SMALL_K, evaluator=single)
        assert j[i] == pytest.approx(rep.awakenings, rel=rtol, abs=1e-6)
        assert tf[i] == pytest.approx(rep.flight_time_s, rel=rtol)
        assert mv[i] == pytest.approx(rep.max_violation, rel=rtol, abs=rtol)
        assert bool(mv[i] <= model.feasibility_tolerance) == rep.feasible
    assert np.all(np.isfinite(j)) and np.all(j > 0)
    # the population is not a constant: the evaluator sees every individual
    assert np.unique(np.round(j, 3)).size == len(individuals)


# --------------------------------------------------------------------------------------------
# Precision on the real grid (K = 201, 1 728 observers)

@pytest.fixture(scope="module")
def real(model, baseline):
    return {
        "f64": make_trajectory_evaluator(ORDER, 201, as_observers(baseline, jnp.float64), model,
                                         dtype=jnp.float64),
        "f32": make_trajectory_evaluator(ORDER, 201, as_observers(baseline, jnp.float32), model,
                                         dtype=jnp.float32),
        "batch32": make_batch_evaluator(ORDER, 201, baseline, model),  # the optimizer's path
    }


@pytest.mark.slow
def test_float32_fast_path_matches_float64_on_the_real_grid(model, real, trajectories, baseline):
    names = ("feasible", "curved", "straight")
    p = np.stack([normalised_from_control_points(trajectories[k], model) for k in names])
    j32_batch, mv32_batch, tf32_batch = (np.asarray(a) for a in real["batch32"].evaluate(p))
    for i, name in enumerate(names):
        cp = trajectories[name]
        r64 = evaluate_trajectory(cp, baseline, model, nodes=201, evaluator=real["f64"])
        r32 = evaluate_trajectory(cp, baseline, model, nodes=201, evaluator=real["f32"])
        assert r64.sel_db.dtype == np.float64 and r32.sel_db.dtype == np.float32
        assert r64.awakenings > 1000.0
        # SEL per observer: fast float32 kernels vs the exact float64 ones
        np.testing.assert_allclose(r32.sel_db, r64.sel_db, rtol=0, atol=0.05)
        np.testing.assert_allclose(r32.lamax_db, r64.lamax_db, rtol=0, atol=0.05)
        # awakenings within 0.1 %, single and batched float32
        assert r32.awakenings == pytest.approx(r64.awakenings, rel=1e-3)
        assert j32_batch[i] == pytest.approx(r64.awakenings, rel=1e-3)
        assert tf32_batch[i] == pytest.approx(r64.flight_time_s, rel=1e-5)
        assert mv32_batch[i] == pytest.approx(r64.max_violation, abs=1e-4)
        assert r32.feasible == r64.feasible == (name == "feasible")


# --------------------------------------------------------------------------------------------
# Compilation


class _CompileCounter:
    """Counts jaxpr traces and XLA backend compilations (jax.monitoring events) while active."""

    def __init__(self):
        self.events: list[str] = []

    def _listen(self, name, *_args, **_kwargs):
        if name in ("/jax/core/compile/backend_compile_duration",
                    "/jax/core/compile/jaxpr_trace_duration"):
            self.events.append(name)

    def __enter__(self):
        jax.monitoring.register_event_duration_secs_listener(self._listen)
        return self

    def __exit__(self, *exc):
        jax.monitoring.unregister_event_duration_listener(self._listen)


@pytest.mark.slow
def test_second_call_does_not_recompile(model, small, individuals, few_observers):
    batch, single = small[jnp.float32]
    jax.block_until_ready(batch.evaluate(individuals))  # warm (compiled by now or here)
    cp = straight_line_control_points(model, ORDER)
    evaluate_trajectory(cp, few_observers, model, nodes=SMALL_K, evaluator=single)
    with _CompileCounter() as counter:
        jax.block_until_ready(batch.evaluate(individuals * 0.9 + 0.05))  # new values, same shape
        jax.block_until_ready(batch.evaluate(jnp.asarray(individuals[::-1], jnp.float32)))
        evaluate_trajectory(cp + 100.0, few_observers, model, nodes=SMALL_K, evaluator=single)
    assert counter.events == []
    # the counter does see a compilation when there is one
    with _CompileCounter() as counter:
        jax.jit(lambda x: x * 3.0 + 1.0)(jnp.arange(7.0))
    assert "/jax/core/compile/backend_compile_duration" in counter.events
    assert "/jax/core/compile/jaxpr_trace_duration" in counter.events


@pytest.mark.slow
def test_feasible_only_scores_the_feasible_candidates_alone_bit_for_bit(model, small, individuals,
                                                                       few_observers):
    """make_batch_evaluator(feasible_only=tol): a candidate within tol has the plain evaluator's
    three numbers bit for bit; every other one awakenings +inf, its max_violation and flight time
    as ever (the feasibility rules rank it by them alone)."""
    plain = small[jnp.float32][0].evaluate
    obs = as_observers(few_observers, jnp.float32)
    # chunk 4 of 9 candidates (padded to the devices): blocks mix scored and skipped candidates
    p = jnp.asarray(individuals, jnp.float32)
    j, mv, tf = (np.asarray(a) for a in plain(p))
    assert np.all(np.isfinite(j))
    tol = float(np.sort(mv)[4])  # 5 of the 9 within it, the others not
    only = make_batch_evaluator(ORDER, SMALL_K, obs, model, chunk=4, feasible_only=tol).evaluate
    for q in (p, p[::-1]):  # the scored ones first, last, in any order
        ref = [np.asarray(a) for a in plain(q)]
        j2, mv2, tf2 = (np.asarray(a) for a in only(q))
        scored = ref[1] <= tol
        assert scored.sum() == 5
        np.testing.assert_array_equal(j2[scored], ref[0][scored])
        assert np.all(np.isposinf(j2[~scored]))
        np.testing.assert_array_equal(mv2, ref[1])
        np.testing.assert_array_equal(tf2, ref[2])
    # a tolerance none keeps: no noise at all; one all keep: the plain evaluator's numbers
    none = make_batch_evaluator(ORDER, SMALL_K, obs, model, chunk=4,
                                feasible_only=float(mv.min()) - 1.0).evaluate(p)
    assert np.all(np.isposinf(np.asarray(none[0])))
    np.testing.assert_array_equal(np.asarray(none[1]), mv)
    every = make_batch_evaluator(ORDER, SMALL_K, obs, model, chunk=4,
                                 feasible_only=float(mv.max())).evaluate(p)
    for a, b in zip(every, (j, mv, tf)):
        np.testing.assert_array_equal(np.asarray(a), b)


@pytest.mark.parametrize("n_dev", [1, 2, 3])
def test_the_scored_rows_are_dealt_out_to_the_devices_in_turn(n_dev):
    """deal_scored: every row once (and padding rows, unscored), and each device's share holds
    its scored rows first, as many as another share's give or take one, in their order (split
    in consecutive shares, a batch whose first half is scored would give it all to one device)."""
    rng = np.random.default_rng(n_dev)
    for n in (1, 7, 9, 16, 32):
        for scored in (np.arange(n) < n // 2, rng.random(n) < 0.4, np.zeros(n, bool),
                       np.ones(n, bool)):
            rows, sc = (np.asarray(a) for a in deal_scored(jnp.asarray(scored), n_dev))
            pad = -n % n_dev
            assert len(rows) == len(sc) == n + pad
            uses = np.bincount(rows, minlength=n)
            assert uses.min() >= 1 and uses.sum() == n + pad and (pad or uses.max() == 1)
            np.testing.assert_array_equal(np.sort(rows[sc]), np.flatnonzero(scored))  # once each
            counts = sc.reshape(n_dev, -1).sum(1)
            assert counts.max() - counts.min() <= 1
            for r, s in zip(rows.reshape(n_dev, -1), sc.reshape(n_dev, -1)):
                k = int(s.sum())
                assert s[:k].all() and not s[k:].any()  # the scored first
                assert np.all(np.diff(r[:k]) > 0)       # in their order


# --------------------------------------------------------------------------------------------
# Small API pieces


def test_normalised_round_trip_and_end_points(model, trajectories):
    cp = trajectories["feasible"]
    p = normalised_from_control_points(cp, model)
    assert p.shape == (3 * (ORDER - 1),)
    assert np.all((p >= 0) & (p <= 1))
    back = np.asarray(control_points_from_normalised(jnp.asarray(p), model, ORDER))
    np.testing.assert_allclose(back, cp, rtol=0, atol=1e-9)
    # coordinate-major layout: x_1..x_5, y_1..y_5, h_1..h_5
    lo, hi = model.box.lo, model.box.hi
    assert p[0] == pytest.approx((cp[0, 1] - lo[0]) / (hi[0] - lo[0]))
    assert p[5] == pytest.approx((cp[1, 1] - lo[1]) / (hi[1] - lo[1]))
    assert p[14] == pytest.approx((cp[2, 5] - lo[2]) / (hi[2] - lo[2]))
    # batch of corners: p = 0 and 1 give the box, the end points stay the scenario's
    corners = np.asarray(control_points_from_normalised(jnp.asarray([np.zeros(15), np.ones(15)]),
                                                        model, ORDER))
    np.testing.assert_array_equal(corners[0, :, 1:-1], np.repeat(lo[:, None], 5, axis=1))
    np.testing.assert_array_equal(corners[1, :, 1:-1], np.repeat(hi[:, None], 5, axis=1))
    np.testing.assert_allclose(corners[:, :, 0], [[-57869.0, 12000.0, 3048.0]] * 2)
    np.testing.assert_allclose(corners[:, :, -1], [[-11341.0, 0.0, 609.6]] * 2)


def test_straight_line_control_points(model):
    cp = straight_line_control_points(model, 4)
    assert cp.shape == (3, 5)
    np.testing.assert_allclose(cp[:, 0], [-57869.0, 12000.0, 3048.0])
    np.testing.assert_allclose(cp[:, -1], [-11341.0, 0.0, 609.6])
    np.testing.assert_allclose(np.diff(cp, 2, axis=1), 0.0, atol=1e-9)


def test_bad_inputs_raise_input_error(model, small):
    obs = np.array([[0.0, 0.0, 1.0]])
    cp = straight_line_control_points(model, 4)
    with pytest.raises(InputError, match="control_points_m"):
        evaluate_trajectory(cp[:2], obs, model, nodes=21)
    bad = cp.copy()
    bad[0, 2] = np.nan
    with pytest.raises(InputError, match="finite"):
        evaluate_trajectory(bad, obs, model, nodes=21)
    with pytest.raises(InputError, match="nodes"):
        evaluate_trajectory(cp, obs, model, nodes=5)
    with pytest.raises(InputError, match="observers"):
        as_observers(np.zeros((4, 2)))
    batch, _ = small[jnp.float32]
    with pytest.raises(InputError, match=r"\(P, 15\)"):
        batch.evaluate(np.zeros((3, 9)))
    with pytest.raises(InputError, match=r"\(P, 15\)"):
        batch.evaluate(np.zeros(15))


@pytest.mark.parametrize("n, tile, shape", [(47, 20, (3, 16)), (47, 13, (4, 12)), (47, 47, (1, 47)),
                                            (47, 10**6, (1, 47)), (1, 5, (1, 1)), (12, 4, (3, 4))])
def test_tile_observers_even_tiles_and_empty_padding(n, tile, shape):
    rng = np.random.default_rng(n + tile)
    obs = as_observers(np.stack([rng.uniform(-5e4, 0, n), rng.uniform(-2e4, 2e4, n),
                                 rng.uniform(1, 9, n)], 1), jnp.float64)
    tiles = tile_observers(obs, tile)
    assert tiles.x_m.shape == tiles.y_m.shape == tiles.residents.shape == shape
    for field, whole in zip(tiles, obs):
        np.testing.assert_array_equal(np.asarray(field).reshape(-1)[:n], np.asarray(whole))
    pad = np.asarray(tiles.residents).reshape(-1)[n:]
    assert pad.size < shape[0] and np.all(pad == 0.0)
    with pytest.raises(InputError, match="observer_tile"):
        tile_observers(obs, 0)


@pytest.mark.slow
@pytest.mark.parametrize("n_obs", [10, 200_000])
def test_any_number_of_observers_in_bounded_tiles(model, individuals, n_obs):
    """10 to 200 000 observers (K = 21, tiles of 4 096): awakenings are additive over observers,
    so the whole set equals the sum of its two halves evaluated apart, and the tiled single
    trajectory evaluator agrees with the batch one."""
    rng = np.random.default_rng(n_obs)
    obs = np.stack([rng.uniform(-80e3, 5e3, n_obs), rng.uniform(-30e3, 30e3, n_obs),
                    rng.uniform(0.0, 50.0, n_obs)], axis=1)
    p = jnp.asarray(individuals[:3], jnp.float64)
    half = n_obs // 2

    def awakenings(o):
        ev = make_batch_evaluator(ORDER, 21, o, model, dtype=jnp.float64, observer_tile=4096)
        return np.asarray(ev.evaluate(p)[0])

    whole, first, second = awakenings(obs), awakenings(obs[:half]), awakenings(obs[half:])
    assert np.all(np.isfinite(whole)) and np.all(whole >= 0.0)
    np.testing.assert_allclose(whole, first + second, rtol=1e-10)
    single = make_trajectory_evaluator(ORDER, 21, as_observers(obs, jnp.float64), model,
                                       dtype=jnp.float64, observer_tile=4096)
    out = single(np.asarray(control_points_from_normalised(p[0], model, ORDER)))
    assert out["sel_db"].shape == (n_obs,)
    assert float(out["awakenings"]) == pytest.approx(float(whole[0]), rel=1e-10)
