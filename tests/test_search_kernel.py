"""The fused float32 search kernel (model/noise/search.py search_sel_db): its arithmetic pieces and its
accuracy contract against the exact float64 path (issue 12).

Contract: the float32 search evaluator's awakenings within 1e-4 (relative) of float64 on random
feasible trajectories of all three maps and on a 100 000-observer grid, and the same
feasibility verdict wherever the float64 margin exceeds 1e-5.
"""

from __future__ import annotations

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import FEASIBLE_CP, REPO

from jaxarrival.evaluate import make_batch_evaluator, normalised_from_control_points
from jaxarrival.evaluate.kernel import (
    Observers,
    control_points_from_normalised,
    finish,
    make_kernel,
    physics,
    tile_observers,
)
from jaxarrival.model.noise import (
    NoiseOptions,
    exp2_bits,
    log2_bits,
    recip_bits,
    search_sel_db,
    sel_db,
)
from jaxarrival.populations import builtin_map

ORDER, K = 6, 201
REL_AWAKENINGS = 1e-4
MARGIN = 1e-5
MAPS = ("baseline", "case1", "case2")


# --------------------------------------------------------------------------------------------
# The bit-level elementary functions

def test_log2_exp2_recip_bits_against_numpy():
    rng = np.random.default_rng(0)
    x = np.exp(rng.uniform(-80.0, 80.0, 20000)).astype(np.float32)
    x = np.concatenate([x, np.float32([1.0, 2.0, 0.5, 900.0, 1e-30, 3e38])])
    got = np.asarray(jax.jit(log2_bits)(jnp.asarray(x)), np.float64)
    np.testing.assert_allclose(got, np.log2(x.astype(np.float64)), rtol=1e-7, atol=2e-7)
    y = np.concatenate([rng.uniform(-130.0, 130.0, 20000), [-126.0, 0.0, 0.5, -0.5, 127.0]])
    got = np.asarray(jax.jit(exp2_bits)(jnp.asarray(y, jnp.float32)), np.float64)
    want = 2.0 ** np.clip(y.astype(np.float32).astype(np.float64), -126.0, 127.0)
    np.testing.assert_allclose(got, want, rtol=4e-7, atol=0)
    r = np.exp(rng.uniform(-80.0, 80.0, 20000)).astype(np.float32)
    got = np.asarray(jax.jit(recip_bits)(jnp.asarray(r)), np.float64)
    np.testing.assert_allclose(got * r.astype(np.float64), 1.0, rtol=3e-7)


# --------------------------------------------------------------------------------------------
# Awakenings: float32 search path vs the float64 report path, observers as arguments (one
# compilation per precision and observer count, shared by the three maps)

def _evaluator(model, dtype, n_obs, tile=4096):
    k = make_kernel(model, ORDER, K, dtype)
    opts = model.noise_options
    n_tiles = -(-n_obs // min(tile, n_obs))

    @jax.jit
    def run(p, ox, oy, residents):
        cp = control_points_from_normalised(p.astype(dtype), model, ORDER)
        st, viol, finite, seg = physics(k, cp)
        tiles = tile_observers(Observers(ox, oy, residents), -(-n_obs // n_tiles))

        def levels(t):
            if dtype == jnp.float32:
                return search_sel_db(seg, t[0], t[1], k.model.noise, opts, segment_block=2)
            return sel_db(seg, t[0], t[1], k.model.noise, opts)

        sel = jax.lax.map(levels, (tiles.x_m, tiles.y_m)).reshape(-1)
        return finish(k, st, viol, finite, sel, tiles.residents.reshape(-1))[:2]

    return run


def _map_trajectories(model, case, rng, n=3):
    """Random trajectories near feasible ones: the map's optimum (docs/results, on the boundary of
    its constraints), n random mixes of it with the hard-coded feasible path (margin 0.02) and
    n random perturbations of that path, (2n + 1, D) normalised; most are feasible."""
    best = np.asarray(json.loads((REPO / "docs" / "results" / f"{case}_result.json").read_text())
                      ["control_points_normalised"])
    inner = normalised_from_control_points(FEASIBLE_CP, model)
    w = rng.uniform(0.3, 1.0, (n, 1))
    mixes = w * inner + (1.0 - w) * best + 0.003 * rng.standard_normal((n, best.size))
    near = inner + 0.01 * rng.standard_normal((n, best.size))
    return np.clip(np.concatenate([best[None], mixes, near]), 0.0, 1.0)


def _compare(run32, run64, ps, obs, label):
    """Relative awakenings error on feasible trajectories; verdicts where the margin is clear."""
    args32 = [jnp.asarray(a, jnp.float32) for a in obs]
    args64 = [jnp.asarray(a, jnp.float64) for a in obs]
    n_feasible = 0
    for p in ps:
        j32, mv32 = (float(a) for a in run32(jnp.asarray(p, jnp.float32), *args32))
        j64, mv64 = (float(a) for a in run64(jnp.asarray(p, jnp.float64), *args64))
        assert np.isfinite(j32) and np.isfinite(j64), label
        if mv64 <= 0.0:
            n_feasible += 1
            assert abs(j32 / j64 - 1.0) <= REL_AWAKENINGS, (label, j32, j64)
        if abs(mv64) > MARGIN:
            assert (mv32 <= 0.0) == (mv64 <= 0.0), (label, mv32, mv64)
    return n_feasible


@pytest.fixture(scope="module")
def map_evaluators(model):
    n = builtin_map("baseline").x_m.size
    return _evaluator(model, jnp.float32, n), _evaluator(model, jnp.float64, n)


def test_awakenings_float32_within_1e4_of_float64_on_the_three_maps(model, map_evaluators):
    run32, run64 = map_evaluators
    rng = np.random.default_rng(12)
    total = 0
    for case in MAPS:
        pop = builtin_map(case)
        ps = _map_trajectories(model, case, rng)
        total += _compare(run32, run64, ps, (pop.x_m, pop.y_m, pop.residents), case)
    assert total >= 12  # of 21: the optima and most of the random trajectories are feasible


@pytest.mark.slow
def test_batch_evaluator_is_the_search_kernel(model, map_evaluators):
    """The float32 batch evaluator (the optimiser's) computes what the contract above checks."""
    pop = builtin_map("case2")
    ps = _map_trajectories(model, "case2", np.random.default_rng(3), n=1)
    ev = make_batch_evaluator(ORDER, K, pop, model)
    j_batch = np.asarray(ev.evaluate(ps)[0], np.float64)
    run32 = map_evaluators[0]
    obs = [jnp.asarray(a, jnp.float32) for a in (pop.x_m, pop.y_m, pop.residents)]
    j_one = np.array([float(run32(jnp.asarray(p, jnp.float32), *obs)[0]) for p in ps])
    np.testing.assert_allclose(j_batch, j_one, rtol=2e-6)


@pytest.mark.parametrize("overrides", [("noise.scaled_distance=doc29",), ("noise=simple",)],
                         ids=["doc29-scaled-distance", "simple"])
def test_sel_float32_search_kernel_other_noise_options(model_for, overrides):
    """The other noise options: per-observer SEL within 2e-3 dB of float64 near the optimum."""
    _, model = model_for(*overrides)
    opts = model.noise_options
    assert opts != NoiseOptions()
    pop = builtin_map("baseline")
    obs = np.stack([pop.x_m, pop.y_m], 1)[::13]

    def levels(dtype, search):
        k = make_kernel(model, ORDER, 21, dtype)

        @jax.jit
        def run(p):
            cp = control_points_from_normalised(p.astype(dtype), model, ORDER)
            seg = physics(k, cp)[3]
            ox, oy = (jnp.asarray(a, dtype) for a in obs.T)
            if search:
                return search_sel_db(seg, ox, oy, k.model.noise, opts, segment_block=3)
            return sel_db(seg, ox, oy, k.model.noise, opts)
        return run

    f32, f64 = levels(jnp.float32, True), levels(jnp.float64, False)
    for p in _map_trajectories(model, "baseline", np.random.default_rng(5), n=1):
        np.testing.assert_allclose(np.asarray(f32(jnp.asarray(p)), np.float64),
                                   np.asarray(f64(jnp.asarray(p))), rtol=0, atol=2e-3)


@pytest.mark.slow
def test_awakenings_float32_within_1e4_of_float64_on_100k_observers(model):
    """A regular 100 000-observer grid over 80 km x 60 km with the baseline map's density."""
    import sys
    sys.path.insert(0, str(REPO / "scripts"))
    from bench_scale import grid_observers

    obs = grid_observers(100_000, builtin_map("baseline"))
    n = obs.shape[0]
    run32, run64 = _evaluator(model, jnp.float32, n), _evaluator(model, jnp.float64, n)
    ps = _map_trajectories(model, "baseline", np.random.default_rng(100), n=1)
    assert _compare(run32, run64, ps, tuple(obs.T), "100k") >= 2


def test_unknown_kernel_is_refused(model, few_observers):
    with pytest.raises(ValueError, match="kernel: expected 'search' or 'reference', got 'fast'"):
        make_batch_evaluator(ORDER, 21, few_observers, model, kernel="fast")


@pytest.mark.parametrize("env, cpu512, want, warns", [
    ("", True, "--xla_cpu_prefer_vector_width=512", False),
    ("", False, "", False),
    ("256", True, "--xla_cpu_prefer_vector_width=256", False),
    ("wide", True, "", True),
])
def test_vector_width_request(monkeypatch, env, cpu512, want, warns):
    """512-bit vectors on an AVX-512 CPU unless JAXARRIVAL_CPU_VECTOR_WIDTH says otherwise."""
    import warnings

    import jaxarrival

    monkeypatch.setenv("JAXARRIVAL_CPU_VECTOR_WIDTH", env)
    monkeypatch.setattr(jaxarrival, "cpu_has_avx512", lambda: cpu512)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert jaxarrival.vector_width_flag() == want
    assert any("JAXARRIVAL_CPU_VECTOR_WIDTH must be 128, 256 or 512" in str(w.message)
               for w in caught) == warns
