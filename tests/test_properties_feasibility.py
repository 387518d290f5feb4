"""Property tests (hypothesis, issue #5): the feasibility verdict and the awakenings.

* Anywhere in the search box and round a known feasible trajectory: never NaN; a float64
  "feasible" verdict means every constraint holds when re-checked from the float64 node histories
  against the configured limits; a float32 "feasible" verdict (the GA's) is float64-feasible up
  to float32 round-off only. The optimiser reports the float64 verdict (tests/test_reliability.py
  re-evaluates a run's result.json).
* Over random populations: 0 <= awakenings <= residents, linear in the residents (doubling every
  cell doubles the awakenings, any positive factor scales them), monotone when residents are added.

Order 6 (the feasible trajectory of conftest.py), K = 21; everything is compiled once per module.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from jaxarrival.model.cost import CostOptions, DoseResponse, awakenings
from jaxarrival.evaluate import (
    as_observers, control_points_from_normalised, evaluate_trajectory,
    make_batch_evaluator, make_trajectory_evaluator, normalised_from_control_points,
)
from jaxarrival.units import LBF_TO_N

ORDER, NODES, BATCH, N_OBS = 6, 21, 6, 16
N_FREE = 3 * (ORDER - 1)
SETTINGS = settings(max_examples=30, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
# float32 round-off of a normalised violation (measured: below 3e-6 round the feasible boundary)
FLOAT32_SLACK = 1e-5


@pytest.fixture(scope="module")
def setup(model_for, few_observers, feasible_cp):
    typed, model = model_for()
    ev = {
        "batch32": make_batch_evaluator(ORDER, NODES, as_observers(few_observers, jnp.float32), model,
                                        dtype=jnp.float32, chunk=3),
        "batch64": make_batch_evaluator(ORDER, NODES, as_observers(few_observers, jnp.float64), model,
                                        dtype=jnp.float64, chunk=3),
        "single64": make_trajectory_evaluator(ORDER, NODES, as_observers(few_observers, jnp.float64),
                                              model, jnp.float64),
    }
    p0 = normalised_from_control_points(feasible_cp, model)
    return typed, model, ev, p0


def _rows(p0):
    anywhere = st.lists(st.floats(0.0, 1.0, allow_nan=False), min_size=N_FREE, max_size=N_FREE)
    near = st.tuples(st.sampled_from([0.0, 0.003, 0.01, 0.03, 0.1]),
                     st.lists(st.floats(-1.0, 1.0), min_size=N_FREE, max_size=N_FREE)).map(
        lambda a: list(np.clip(p0 + a[0] * np.asarray(a[1]), 0.0, 1.0)))
    return st.lists(st.one_of(anywhere, near, near), min_size=BATCH, max_size=BATCH).map(np.asarray)


def _constraints_hold(rep, typed, model) -> None:
    """Every constraint of the configuration, checked from the float64 node histories."""
    st_, tol = rep.states, typed.constraints.feasibility_tolerance
    for name in st_._fields:
        assert np.all(np.isfinite(np.asarray(getattr(st_, name)))), name
    confs = typed.aircraft.configurations
    c = np.asarray(st_.configuration)
    lo = np.array([confs[i].alpha_min_deg for i in c])
    hi = np.array([confs[i].alpha_max_deg for i in c])
    slack = tol * (hi - lo) + 1e-12
    assert np.all(st_.alpha_deg >= lo - slack) and np.all(st_.alpha_deg <= hi + slack)
    t_lo = typed.aircraft.thrust_per_engine_min_lbf * LBF_TO_N
    t_hi = typed.aircraft.thrust_per_engine_max_lbf * LBF_TO_N
    thrust = np.asarray(st_.thrust_n) / typed.aircraft.engines
    slack = tol * (t_hi - t_lo) + 1e-9
    assert np.all(thrust >= t_lo - slack) and np.all(thrust <= t_hi + slack)
    bank = math.radians(typed.constraints.bank_max_deg)
    assert np.all(np.abs(st_.mu_rad) <= bank * (1 + tol) + 1e-15)
    g_lo, g_hi = (math.radians(typed.constraints.gamma_min_deg),
                  math.radians(typed.constraints.gamma_max_deg))
    slack = tol * (g_hi - g_lo) + 1e-15
    assert np.all(st_.gamma_rad >= g_lo - slack) and np.all(st_.gamma_rad <= g_hi + slack)
    if typed.constraints.flight_time_max_s is not None:
        assert rep.flight_time_s <= typed.constraints.flight_time_max_s * (1 + tol)
    # the end points are the scenario's
    assert np.allclose(rep.control_points_m[:, [0, -1]], model.end_points_m)


@pytest.mark.slow
def test_feasible_verdict_holds_in_float64(setup):
    typed, model, ev, p0 = setup
    tol = model.feasibility_tolerance
    seen = {"feasible64": 0, "feasible32": 0}

    @SETTINGS
    @given(p=_rows(p0))
    @example(p=np.repeat(p0[None, :], BATCH, axis=0))
    def check(p):
        j32, mv32, tf32 = (np.asarray(a, np.float64) for a in ev["batch32"].evaluate(p))
        j64, mv64, tf64 = (np.asarray(a, np.float64) for a in ev["batch64"].evaluate(p))
        for a in (j32, mv32, tf32, j64, mv64, tf64):
            assert not np.any(np.isnan(a))
        for i in np.flatnonzero((mv64 <= tol) | (mv32 <= tol)):
            cp = np.asarray(control_points_from_normalised(jnp.asarray(p[i], jnp.float64), model, ORDER))
            rep = evaluate_trajectory(cp, None, model, nodes=NODES, dtype=jnp.float64,
                                      evaluator=ev["single64"])
            assert rep.max_violation == pytest.approx(mv64[i], rel=1e-9, abs=1e-12)
            if mv64[i] <= tol:
                seen["feasible64"] += 1
                assert rep.feasible
                _constraints_hold(rep, typed, model)
                assert 0.0 <= rep.awakenings < math.inf
            if mv32[i] <= tol:
                # the GA's float32 verdict: right up to float32 round-off; the result's "feasible"
                # is this float64 re-evaluation
                seen["feasible32"] += 1
                assert rep.max_violation <= FLOAT32_SLACK

    check()
    assert seen["feasible64"] >= 10 and seen["feasible32"] >= 10, seen  # not vacuous


# --------------------------------------------------------------------------------------------
# Awakenings over random populations


@pytest.fixture(scope="module")
def awakenings_for(setup):
    """(control points, observers x, y, residents) -> awakenings, with the observers as arguments.

    The batch evaluator's per-trajectory body (evaluate.py's ``one``) with the observers passed in
    rather than compiled in, so that every random population reuses one compilation.
    """
    from jaxarrival.evaluate import kernel as ev_mod
    from jaxarrival.model.noise import sel_db

    _, model, _, _ = setup
    k = ev_mod.make_kernel(model, ORDER, NODES, jnp.float64)

    @jax.jit
    def run(cp, x, y, r):
        st_, viol, finite, seg = ev_mod.physics(k, cp)
        sel = sel_db(seg, x, y, k.model.noise, model.noise_options)
        return ev_mod.finish(k, st_, viol, finite, sel, r)[0]

    return lambda cp, x, y, r: float(run(*(jnp.asarray(a, jnp.float64) for a in (cp, x, y, r))))


def _population():
    coord = st.tuples(st.floats(-90e3, 20e3), st.floats(-35e3, 35e3))
    residents = st.one_of(st.just(0.0), st.floats(0.0, 1e5), st.floats(0.0, 1.0))
    return st.lists(st.tuples(coord, residents), min_size=N_OBS, max_size=N_OBS).map(
        lambda rows: (np.array([r[0][0] for r in rows]), np.array([r[0][1] for r in rows]),
                      np.array([r[1] for r in rows])))


def test_awakenings_bounded_linear_and_monotone_in_residents(setup, awakenings_for, feasible_cp):
    _, model, _, p0 = setup

    @SETTINGS
    @given(pop=_population(), which=st.sampled_from(["feasible", "anywhere"]),
           p=hnp.arrays(np.float64, N_FREE, elements=st.floats(0.0, 1.0)),
           factor=st.floats(1e-3, 1e3), extra=hnp.arrays(np.float64, N_OBS, elements=st.floats(0.0, 1e4)))
    def check(pop, which, p, factor, extra):
        x, y, r = pop
        cp = feasible_cp if which == "feasible" else np.asarray(
            control_points_from_normalised(jnp.asarray(p), model, ORDER))
        j = awakenings_for(cp, x, y, r)
        assert not math.isnan(j)
        j2 = awakenings_for(cp, x, y, 2.0 * r)
        jc = awakenings_for(cp, x, y, factor * r)
        jm = awakenings_for(cp, x, y, r + extra)
        if math.isinf(j):  # a trajectory the physics cannot fly: +inf, whatever the residents
            assert j > 0 and math.isinf(j2) and math.isinf(jc) and which == "anywhere"
            return
        total = float(np.sum(r))
        assert 0.0 <= j <= total * (1 + 1e-12)
        assert j2 == pytest.approx(2.0 * j, rel=1e-6, abs=1e-300)
        assert jc == pytest.approx(factor * j, rel=1e-6, abs=1e-300)
        assert jm >= j * (1 - 1e-12)
        assert awakenings_for(cp, x, y, np.zeros_like(r)) == 0.0

    check()


@pytest.mark.parametrize("kind", ["fican1997", "ansi2008"])
def test_cost_bounded_and_linear_for_any_levels(kind):
    """The dose-response sum on its own, for any SEL (+-inf included), both curves."""
    opts = CostOptions(dose_response=kind, indoor_reduction_db=20.5)
    f = jax.jit(lambda s, r: awakenings(s, r, DoseResponse(), opts))

    @SETTINGS
    @given(sel=hnp.arrays(np.float64, N_OBS, elements=st.one_of(
               st.floats(-1e3, 1e3), st.sampled_from([-math.inf, math.inf, 0.0, 50.5, 300.0]))),
           r=hnp.arrays(np.float64, N_OBS, elements=st.floats(0.0, 1e6)), factor=st.floats(1e-3, 1e3))
    def check(sel, r, factor):
        j = float(f(sel, r))
        assert 0.0 <= j <= float(np.sum(r)) * (1 + 1e-12)
        assert float(f(sel, 2.0 * r)) == pytest.approx(2.0 * j, rel=1e-6, abs=1e-300)
        assert float(f(sel, factor * r)) == pytest.approx(factor * j, rel=1e-6, abs=1e-300)

    check()
