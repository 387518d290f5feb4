"""Kinds that register themselves: a strategy and an objective added from this file alone.

Nothing in the package names the toy strategy or the toy objective: they are defined here,
registered through the public registries, given a config node through Hydra's ConfigStore (what
a YAML file in ``conf/optimizer/`` would be), and then the config loader, the checks, the search
and the run directory take them like the built-in ones.
"""

from __future__ import annotations

import dataclasses
import json
from typing import NamedTuple

import jaxarrival  # noqa: F401  (before jax: one CPU device per core)
import jax
import jax.numpy as jnp
import pytest
from hydra.core.config_store import ConfigStore

from helpers import write_small_grid
from jaxarrival.cli.optimize import optimize
from jaxarrival.config import load_config, schemas
from jaxarrival.errors import InputError, require
from jaxarrival.model.feasibility import ranking
from jaxarrival.registry import KINDS, OBJECTIVES, kinds, lookup, register_kind, register_objective
from jaxarrival.config.schemas import OptimizerCfg
from jaxarrival.search.base import Elite, Fitness, Metrics, Strategy
from jaxarrival.search.objectives import Objective

SMALL = ["parameterization.order=4", "parameterization.nodes=21", "optimizer.restarts=2",
         "optimizer.population_size=8", "optimizer.checkpoint_every=2", "figures=false",
         "optimizer.polish.enabled=false", "population=file"]


# --------------------------------------------------------------------------------------------
# A toy strategy: Gaussian steps around each restart's best point (a (1, P) evolution strategy)


@dataclasses.dataclass
class ToyCfg(OptimizerCfg):
    strategy: str = "toy"
    step: float = 0.1


class ToyState(NamedTuple):
    best_x: jax.Array            # (R, D)
    best_objective: jax.Array    # (R,)
    best_violation: jax.Array    # (R,)
    best_flight_time: jax.Array  # (R,)
    last_share: jax.Array        # (R,) feasible share of the last generation


def check_toy(opt: ToyCfg, cfg=None) -> None:
    require(0.0 < opt.step <= 1.0, "optimizer.step", opt.step, "must be in (0, 1]")


def toy_from_config(opt: ToyCfg, n_free: int, tol: float) -> Strategy:
    R, P, D, step = opt.restarts, opt.population_size, n_free, opt.step

    def init(key, seeds=None):
        x = jax.random.uniform(key, (R, D), jnp.float32)
        if seeds is not None:
            x = x.at[0].set(seeds[0])
        inf = jnp.full((R,), jnp.inf, jnp.float32)
        return ToyState(x, inf, inf, inf, jnp.zeros(R, jnp.float32))

    def ask(key, state):
        noise = step * jax.random.normal(key, (R, P, D), jnp.float32)
        return jnp.clip(state.best_x[:, None, :] + noise, 0.0, 1.0), state

    def tell(state, x, fit: Fitness):
        obj = jnp.concatenate([state.best_objective[:, None], fit.objective], axis=1)
        viol = jnp.concatenate([state.best_violation[:, None], fit.violation], axis=1)
        i = jnp.argmin(ranking(obj, viol, tol), axis=1)            # best of the old and the new
        pick = lambda a: jnp.take_along_axis(a, i[:, None], axis=1)[:, 0]  # noqa: E731
        xs = jnp.concatenate([state.best_x[:, None, :], x], axis=1)
        ft = jnp.concatenate([state.best_flight_time[:, None], fit.flight_time], axis=1)
        return ToyState(jnp.take_along_axis(xs, i[:, None, None], axis=1)[:, 0], pick(obj),
                        pick(viol), pick(ft), jnp.mean(fit.violation <= tol, axis=1, dtype=jnp.float32))

    def best(state):
        return Elite(state.best_x, state.best_objective, state.best_violation, state.best_flight_time)

    def metrics(state):
        feasible = jnp.where(state.best_violation <= tol, state.best_objective, jnp.inf)
        return Metrics(feasible, feasible, state.last_share, state.best_violation)

    return Strategy(name="toy", init=init, ask=ask, tell=tell, best=best, metrics=metrics,
                    restarts=R, population_size=P, n_free=D, state_type=ToyState)


@pytest.fixture(scope="module")
def toy_kinds():
    """Register the toy strategy (schema, checks, builder, config node) and the toy objective."""
    register_kind("optimizer", "toy", ToyCfg, check=check_toy, build=toy_from_config)
    ConfigStore.instance().store(group="optimizer", name="toy",
                                 node=ToyCfg(population_size=8, restarts=2, generations=6, step=0.15))
    register_objective(Objective("flight_time_min", "min", lambda f: f.flight_time / 60.0,
                                 lambda rep: rep.flight_time_s / 60.0,
                                 description="flight time in minutes (a test's objective)"))
    yield
    KINDS.pop(("optimizer", "toy"), None)
    OBJECTIVES.pop("flight_time_min", None)


def test_built_in_kinds_are_found_without_a_list():
    assert {"ga", "cmaes", "de"} <= set(kinds("optimizer"))
    assert {"table", "anp"} <= set(kinds("aircraft"))
    found = {(g, n) for g, n, _ in schemas()}
    assert ("optimizer", "cmaes") in found and ("aircraft", "anp") in found
    with pytest.raises(InputError, match=r"^optimizer\.strategy: must be one of .*got 'nonesuch'$"):
        lookup("optimizer", "nonesuch")


def test_a_toy_strategy_is_typed_and_checked(toy_kinds):
    typed, _ = load_config("config", ["optimizer=toy", "optimizer.step=0.2"])
    assert type(typed.optimizer) is ToyCfg and typed.optimizer.step == 0.2
    assert ("optimizer", "toy", ToyCfg) in set(schemas())
    with pytest.raises(InputError, match=r"optimizer\.step: must be in \(0, 1\], got 2\.0"):
        load_config("config", ["optimizer=toy", "optimizer.step=2.0"])
    with pytest.raises(InputError, match="optimizer.sigma0"):  # a key the toy has not
        load_config("config", ["optimizer=toy", "+optimizer.sigma0=0.3"])


@pytest.mark.slow
def test_a_toy_strategy_runs_end_to_end(toy_kinds, tmp_path):
    write_small_grid(tmp_path / "grid.csv")
    typed, config = load_config("config", ["optimizer=toy", *SMALL,
                                           f"population.path={tmp_path / 'grid.csv'}"])
    result = optimize(typed, tmp_path / "run", config)
    saved = json.loads((tmp_path / "run" / "result.json").read_text())
    assert result["strategy"] == saved["strategy"] == "toy"
    assert saved["stop_reason"] == "6 generations" and saved["evaluations"] == 6 * 16
    assert len(saved["restarts"]["awakenings"]) == 2
    assert saved["awakenings"] > 0


@pytest.mark.slow
def test_a_toy_objective_makes_a_front(toy_kinds, tmp_path):
    write_small_grid(tmp_path / "grid.csv")
    typed, config = load_config("config", [
        "optimizer=cmaes", *SMALL, f"population.path={tmp_path / 'grid.csv'}",
        "objectives=[awakenings,flight_time_min]", "pareto.slots=4", "pareto.population_size=8",
        "pareto.anchor_slots.awakenings=1", "pareto.evaluations_per_slot=64", "pareto.archive=8"])
    saved = optimize(typed, tmp_path / "run", config)
    front = saved["pareto"]
    assert front["objectives"] == ["awakenings", "flight_time_min"]
    for point in front["points"]:  # the float64 value is the report's flight time in minutes
        assert point["flight_time_min"] == pytest.approx(point["flight_time_s"] / 60.0, rel=1e-12)
    with pytest.raises(InputError, match="objectives"):
        load_config("config", ["objectives=[awakenings,flight_time_hours]"])
