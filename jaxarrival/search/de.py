"""Plain differential evolution, DE/rand/1/bin (Storn & Price 1997), behind the strategy interface.

The reference the GA and CMA-ES are measured against (``scripts/bench_search.py``): for each
target i, three distinct other members r0, r1, r2 (uniform), mutant x_r0 + F (x_r1 - x_r2),
binomial crossover with the target (each gene from the mutant with probability CR, one random gene
always), a gene beyond a bound put half-way between the target's gene and that bound (bounce-back),
and one-to-one survival by the feasibility rules (Deb 2000). The state is the GA's
(:class:`jaxarrival.search.ga.GAState`); as there, the first ask returns the initial population.
"""

from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp

from jaxarrival.config.schemas import OptimizerCfg
from jaxarrival.errors import require
from jaxarrival.model.feasibility import FEASIBILITY_TOLERANCE, clean
from jaxarrival.parsing import is_finite_number
from jaxarrival.registry import register_kind
from jaxarrival.search.base import Fitness, Strategy
from jaxarrival.search.ga import GAState, make_ga, survive_one_to_one


def rand_1_bin(u, pop, f, cr):
    """(P, D) trials of one population (P, D) from uniforms u (P * P + P * D + P,) in [0, 1)."""
    P, D = pop.shape
    pick = u[: P * P].reshape(P, P)
    pick = jnp.where(jnp.eye(P, dtype=bool), 2.0, pick)  # never the target itself
    r = jnp.argsort(pick, axis=1)[:, :3]                   # three distinct partners per target
    mutant = pop[r[:, 0]] + f * (pop[r[:, 1]] - pop[r[:, 2]])
    u_cr = u[P * P: P * P + P * D].reshape(P, D)
    j_rand = jnp.minimum((u[P * P + P * D:] * D).astype(jnp.int32), D - 1)
    take = (u_cr < cr) | (jnp.arange(D)[None, :] == j_rand[:, None])
    trial = jnp.where(take, mutant, pop)
    trial = jnp.where(trial < 0.0, 0.5 * pop, trial)
    trial = jnp.where(trial > 1.0, 0.5 * (pop + 1.0), trial)
    return jnp.clip(trial, 0.0, 1.0)


def make_de(*, restarts: int, population_size: int, n_free: int, f: float = 0.5, cr: float = 0.9,
            tol: float = FEASIBILITY_TOLERANCE, dtype=jnp.float32) -> Strategy:
    """DE/rand/1/bin with R restarts side by side (population_size >= 4).

    Raises:
        ValueError: population_size < 4 (DE/rand/1 needs three partners besides the target).
    """
    R, P, D = int(restarts), int(population_size), int(n_free)
    if P < 4:
        raise ValueError(f"optimizer.population_size: DE/rand/1 needs at least 4, got {P}")
    # init, best and metrics are the GA's (same state); ask and tell are DE's
    base = make_ga(restarts=R, population_size=P, n_free=D, params=None, tol=tol, dtype=dtype)
    f, cr = jnp.asarray(f, dtype), jnp.asarray(cr, dtype)
    n_random = P * P + P * D + P

    def ask(key, state: GAState):
        u = jax.random.uniform(key, (R, n_random), dtype)
        trial = jax.vmap(lambda ui, pop: rand_1_bin(ui, pop, f, cr))(u, state.population)
        return jnp.where(state.generation == 0, state.population, trial), state

    def tell(state: GAState, candidates, fitness: Fitness) -> GAState:
        new_fit = tuple(clean(jnp.asarray(a, dtype)) for a in fitness)
        fit = (state.objective, state.violation, state.flight_time)
        pop, fit = jax.vmap(lambda p, a, c, b: survive_one_to_one(p, a, c, b, tol, 0))(
            state.population, fit, candidates, new_fit)
        return GAState(pop, *fit, generation=state.generation + 1)

    return base._replace(name="de", ask=ask, tell=tell)


STATE_TYPE = GAState


def from_config(opt, n_free: int, tol: float) -> Strategy:
    """The DE of an ``optimizer=de`` config (:class:`jaxarrival.config.DEOptimizerCfg`)."""
    return make_de(restarts=opt.restarts, population_size=opt.population_size, n_free=n_free,
                   f=opt.differential_weight, cr=opt.crossover_prob, tol=tol)


# --------------------------------------------------------------------------------------------
# Settings: conf/optimizer/de.yaml


@dataclass
class DEOptimizerCfg(OptimizerCfg):
    """conf/optimizer/de.yaml: plain DE/rand/1/bin (:mod:`jaxarrival.search.de`), the reference."""

    strategy: str = "de"
    differential_weight: float = 0.5
    crossover_prob: float = 0.9


def check_de(opt: DEOptimizerCfg, cfg=None) -> None:
    """Value checks of ``optimizer=de`` (one-line InputError naming the setting)."""
    require(is_finite_number(opt.differential_weight) and 0.0 < opt.differential_weight <= 2.0,
            "optimizer.differential_weight", opt.differential_weight, "must be in (0, 2]")
    require(is_finite_number(opt.crossover_prob) and 0.0 <= opt.crossover_prob <= 1.0,
            "optimizer.crossover_prob", opt.crossover_prob, "must be in [0, 1]")


register_kind("optimizer", "de", DEOptimizerCfg, check=check_de, build=from_config)
