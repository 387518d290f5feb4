"""Real-coded genetic algorithm over the normalised free control points (docs/model.md section 11).

(About 520 lines, over the house's 500: a strategy is one module, its operators, state,
settings and their checks together, so that adding one is one module and one config file.)

The paper's method, behind the strategy interface of :mod:`jaxarrival.search.base`
(``init``/``ask``/``tell`` over a NamedTuple state, explicit keys). One generation is

1. ``ask``: tournament selection of parents per restart (feasibility rules, Deb 2000), then a
   variation: simulated-binary crossover (Deb & Agrawal 1995) or DE-style difference vectors from
   the tournament winners with binomial crossover, then bounded polynomial mutation (Deb & Goyal
   1996); every random number of a generation comes from ONE draw of the key;
2. the driver evaluates all restarts' children in one call of the batched evaluator;
3. ``tell``: survival: ``plus`` (mu + lambda), ``comma`` (elite parents + best children) or
   ``one_to_one`` (child i against member i, DE's selection).

The first ``ask`` returns the initial population itself (uniform in the box, ``seeds`` first),
and the first ``tell`` stores its fitness: the initial evaluation is one generation like the
others, so the driver needs no special case.

R restarts evolve side by side in the same call; they never exchange individuals, so they are
independent runs (the paper found repeated runs end in different optima). Structural choices
(R, P, D, elite, tournament size, variation, survival) are static and captured when
:func:`make_ga` builds the functions; the numeric settings (:class:`GAParams`) are arrays.
Operators are module-level pure functions; :data:`VARIATIONS` and :data:`SURVIVALS` name them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, Optional

import jax
import jax.numpy as jnp
import numpy as np

from jaxarrival.config.schemas import OptimizerCfg
from jaxarrival.errors import require
from jaxarrival.model.feasibility import FEASIBILITY_TOLERANCE, clean, compare, ranking
from jaxarrival.parsing import is_finite_number
from jaxarrival.registry import register_kind
from jaxarrival.search.base import Elite, Fitness, Metrics, Strategy


class GAParams(NamedTuple):
    """Numeric GA settings (scalars; arrays so that changing them does not recompile)."""

    crossover_prob: jax.Array  # () SBX: pair probability; differential: per-gene crossover rate CR
    crossover_eta: jax.Array   # () SBX distribution index (larger: children nearer the parents)
    mutation_prob: jax.Array   # () probability that a gene is mutated (default 1/D)
    mutation_eta: jax.Array    # () polynomial-mutation distribution index
    differential_weight: jax.Array = 0.5  # () F of the differential variation


class GAState(NamedTuple):
    """Everything a GA run needs to continue (checkpointed field by field)."""

    population: jax.Array   # (R, P, D) normalised free control points in [0, 1]
    objective: jax.Array    # (R, P) awakenings (+inf when not computable or not yet evaluated)
    violation: jax.Array    # (R, P) max_violation (<= tol: feasible; +inf: not computable)
    flight_time: jax.Array  # (R, P) seconds
    generation: jax.Array   # () int32 tells so far (0: the initial population is not evaluated)


def ga_params(n_free: int, crossover_prob: float = 0.9, crossover_eta: float = 15.0,
              mutation_prob: Optional[float] = None, mutation_eta: float = 20.0,
              differential_weight: float = 0.5, dtype=jnp.float32) -> GAParams:
    """GAParams with the usual defaults (Deb's NSGA-II settings); mutation_prob None means 1/D.

    Raises:
        ValueError: a probability outside [0, 1] or a negative distribution index.
    """
    mutation_prob = 1.0 / n_free if mutation_prob is None else mutation_prob
    for name, value in (("crossover_prob", crossover_prob), ("mutation_prob", mutation_prob)):
        if not 0.0 <= float(value) <= 1.0:
            raise ValueError(f"optimizer.{name}: must be in [0, 1], got {value!r}")
    for name, value in (("crossover_eta", crossover_eta), ("mutation_eta", mutation_eta)):
        if not float(value) >= 0.0:
            raise ValueError(f"optimizer.{name}: must be >= 0, got {value!r}")
    return GAParams(*(jnp.asarray(v, dtype) for v in (crossover_prob, crossover_eta,
                                                       mutation_prob, mutation_eta,
                                                       differential_weight)))


def best_of(state: GAState, tol: float = FEASIBILITY_TOLERANCE) -> jax.Array:
    """(R,) index of each restart's best individual by the feasibility rules (first of ties)."""
    return ranking(state.objective, state.violation, tol)[..., 0]


# --------------------------------------------------------------------------------------------
# Variation operators (each works on any leading shape, genes on the last axis)
#
# The operators take their uniform random numbers as arrays: one generation draws every number it
# needs, for every restart, in ONE call of the PRNG (on the CPU each threefry call site costs about
# a second of XLA compile time, so a dozen of them would dominate building the GA). The public
# key-taking forms below draw the numbers themselves and serve tests and notebooks.

_EPS = 1e-12


def unit_uniform(bits: jax.Array, dtype=jnp.float32) -> jax.Array:
    """uint32 random bits -> uniform floats in [0, 1) (23 mantissa bits; jax.random's recipe)."""
    float_bits = jax.lax.shift_right_logical(bits, jnp.uint32(9)) | jnp.uint32(0x3F800000)
    return (jax.lax.bitcast_convert_type(float_bits, jnp.float32) - 1.0).astype(dtype)


def _uniform(key, shape, dtype=jnp.float32) -> jax.Array:
    return unit_uniform(jax.random.bits(_raw_key(key), shape, jnp.uint32), dtype)


def tournament_winners(u, awak, viol, tol):
    """(n_select,) tournament winners of entrants drawn by u (n_select, size) in [0, 1).

    Each entrant is a uniform random member of the (P,) population; the winner is the best
    entrant by the feasibility rules (rank order, first of ties).
    """
    pop = awak.shape[-1]
    order = ranking(awak, viol, tol)
    rank = jnp.zeros((pop,), jnp.int32).at[order].set(jnp.arange(pop, dtype=jnp.int32))
    entrants = jnp.minimum((u * pop).astype(jnp.int32), pop - 1)
    best = jnp.argmin(rank[entrants], axis=-1)
    return jnp.take_along_axis(entrants, best[:, None], axis=-1)[:, 0]


def tournament_select(key, awak, viol, n_select: int, size: int, tol: float = FEASIBILITY_TOLERANCE):
    """Tournament selection with replacement: ``n_select`` winners of ``size`` random entrants.

    Args:
        awak, viol: (P,) fitness of one population.

    Returns:
        (n_select,) int32 indices of the winners (the best entrant by the feasibility rules).
    """
    return tournament_winners(_uniform(key, (n_select, size)), awak, viol, tol)


def _sbx_beta_q(u, beta, eta):
    """Deb's bounded SBX spread factor for one side: beta = 1 + 2 (distance to bound)/(y2 - y1)."""
    e1 = eta + 1.0
    alpha = 2.0 - beta ** (-e1)
    low = (u * alpha) ** (1.0 / e1)
    high_base = 1.0 / jnp.maximum(2.0 - u * alpha, _EPS)
    high = high_base ** (1.0 / e1)
    return jnp.where(u <= 1.0 / alpha, low, high)


def sbx(u_pair, u_gene, u_beta, u_swap, parent1, parent2, prob, eta):
    """SBX with its random numbers given: u_pair (..., 1), the others (..., D), all in [0, 1)."""
    pair = u_pair < prob
    gene = u_gene < 0.5
    swap = u_swap < 0.5
    y1 = jnp.minimum(parent1, parent2)
    y2 = jnp.maximum(parent1, parent2)
    diff = y2 - y1
    active = pair & gene & (diff > 1e-7)
    safe = jnp.where(active, diff, 1.0)
    beta_lo = 1.0 + 2.0 * jnp.maximum(y1, 0.0) / safe
    beta_hi = 1.0 + 2.0 * jnp.maximum(1.0 - y2, 0.0) / safe
    c1 = 0.5 * (y1 + y2 - _sbx_beta_q(u_beta, beta_lo, eta) * diff)
    c2 = 0.5 * (y1 + y2 + _sbx_beta_q(u_beta, beta_hi, eta) * diff)
    c1 = jnp.where(active & jnp.isfinite(c1), jnp.clip(c1, 0.0, 1.0), y1)
    c2 = jnp.where(active & jnp.isfinite(c2), jnp.clip(c2, 0.0, 1.0), y2)
    # where the gene takes no part each child keeps its own parent's value
    c1 = jnp.where(active, c1, parent1)
    c2 = jnp.where(active, c2, parent2)
    return jnp.where(active & swap, c2, c1), jnp.where(active & swap, c1, c2)


def sbx_crossover(key, parent1, parent2, prob, eta):
    """Simulated-binary crossover bounded to [0, 1] (Deb & Agrawal 1995, NSGA-II code form).

    Each pair is crossed over with probability ``prob``; within a crossed pair each gene takes
    part with probability 1/2 and the two children swap that gene with probability 1/2. The
    spread factor of each child is drawn from the polynomial distribution truncated so that the
    child stays inside the bounds.

    Args:
        parent1, parent2: (..., D) in [0, 1].
        prob, eta: () crossover probability and distribution index.

    Returns:
        two (..., D) children in [0, 1].
    """
    shape = parent1.shape
    n = int(np.prod(shape[:-1], dtype=np.int64))
    u = _uniform(key, (n * (1 + 3 * shape[-1]),), parent1.dtype)
    u_pair = u[:n].reshape(shape[:-1] + (1,))
    u_gene, u_beta, u_swap = (a.reshape(shape) for a in jnp.split(u[n:], 3))
    return sbx(u_pair, u_gene, u_beta, u_swap, parent1, parent2, prob, eta)


def mutation(u_mask, u, x, prob, eta):
    """Polynomial mutation with its random numbers given, (..., D) each."""
    mask = u_mask < prob
    e1 = eta + 1.0
    delta1 = jnp.clip(x, 0.0, 1.0)
    delta2 = 1.0 - delta1
    low_val = 2.0 * u + (1.0 - 2.0 * u) * (1.0 - delta1) ** e1
    high_val = 2.0 * (1.0 - u) + 2.0 * (u - 0.5) * (1.0 - delta2) ** e1
    dq_low = jnp.maximum(low_val, 0.0) ** (1.0 / e1) - 1.0
    dq_high = 1.0 - jnp.maximum(high_val, 0.0) ** (1.0 / e1)
    delta_q = jnp.where(u < 0.5, dq_low, dq_high)
    y = jnp.clip(x + delta_q, 0.0, 1.0)
    return jnp.where(mask & jnp.isfinite(y), y, x)


def polynomial_mutation(key, x, prob, eta):
    """Polynomial mutation bounded to [0, 1] (Deb & Goyal 1996, NSGA-II code form).

    Args:
        x: (..., D) in [0, 1].
        prob: () probability that a gene mutates; eta: () distribution index.

    Returns:
        (..., D) mutated copy in [0, 1].
    """
    u = _uniform(key, (2,) + x.shape, x.dtype)
    return mutation(u[0], u[1], x, prob, eta)


# --------------------------------------------------------------------------------------------
# Variations: (uniforms by name, population (P, D), parent indices (2 * pairs,), params) -> (P, D)


def _genes(parts, name, rows, n_free):
    return parts[name].reshape(rows, n_free)


def sbx_offspring(parts, pop, parents, params: GAParams):
    """SBX of consecutive parent pairs, then polynomial mutation: (P, D) children in [0, 1]."""
    P, D = pop.shape
    n_pairs = (P + 1) // 2
    mates = pop[parents].reshape(n_pairs, 2, D)
    c1, c2 = sbx(parts["pair"].reshape(n_pairs, 1), _genes(parts, "gene", n_pairs, D),
                 _genes(parts, "beta", n_pairs, D), _genes(parts, "swap", n_pairs, D),
                 mates[:, 0], mates[:, 1], params.crossover_prob, params.crossover_eta)
    children = jnp.stack([c1, c2], axis=1).reshape(2 * n_pairs, D)[:P]
    return mutation(_genes(parts, "mask", P, D), _genes(parts, "mutation", P, D), children,
                    params.mutation_prob, params.mutation_eta)


def differential_offspring(parts, pop, parents, params: GAParams):
    """Differential variation: child c = x_b + F (x_r1 - x_r2), binomially crossed with x_c.

    The base b is a tournament winner (feasibility rules), r1 and r2 are uniform random members;
    each gene comes from the mutant with probability ``crossover_prob`` and one random gene always
    does (DE's binomial crossover). A mutant gene beyond a bound is put half-way between the base
    and that bound. Polynomial mutation follows.
    """
    P, D = pop.shape
    u_idx = parts["de_idx"].reshape(3, P)
    idx = jnp.minimum((u_idx * P).astype(jnp.int32), P - 1)
    j_rand = jnp.minimum((u_idx[2] * D).astype(jnp.int32), D - 1)
    base = pop[parents[:P]]
    mutant = base + params.differential_weight * (pop[idx[0]] - pop[idx[1]])
    mutant = jnp.where(mutant < 0.0, 0.5 * base, mutant)
    mutant = jnp.where(mutant > 1.0, 0.5 * (base + 1.0), mutant)
    take = (_genes(parts, "de_cr", P, D) < params.crossover_prob) | (
        jnp.arange(D)[None, :] == j_rand[:, None])
    trial = jnp.clip(jnp.where(take, mutant, pop), 0.0, 1.0)
    return mutation(_genes(parts, "mask", P, D), _genes(parts, "mutation", P, D), trial,
                    params.mutation_prob, params.mutation_eta)


VARIATIONS = {"sbx": sbx_offspring, "differential": differential_offspring}


# --------------------------------------------------------------------------------------------
# Survivals: (population (P, D), fitness, children (P, D), their fitness, tol, elite) ->
# (next population, its fitness); fitness = (objective, violation, flight_time), each (P,)


def _take(pop, fit, order):
    return pop[order], tuple(f[order] for f in fit)


def survive_plus(pop, fit, child, child_fit, tol, elite):
    """mu + lambda: the best P of parents and children together, sorted best first."""
    del elite
    P = pop.shape[0]
    both = jnp.concatenate([pop, child])
    both_fit = tuple(jnp.concatenate([f, c]) for f, c in zip(fit, child_fit))
    return _take(both, both_fit, ranking(both_fit[0], both_fit[1], tol)[:P])


def survive_comma(pop, fit, child, child_fit, tol, elite):
    """The ``elite`` best parents and the best P - elite children, sorted best first."""
    P = pop.shape[0]
    order_p = ranking(fit[0], fit[1], tol)[:elite]
    order_c = ranking(child_fit[0], child_fit[1], tol)[: P - elite]
    new_pop = jnp.concatenate([pop[order_p], child[order_c]])
    new_fit = tuple(jnp.concatenate([f[order_p], c[order_c]]) for f, c in zip(fit, child_fit))
    return _take(new_pop, new_fit, ranking(new_fit[0], new_fit[1], tol))


def survive_one_to_one(pop, fit, child, child_fit, tol, elite):
    """DE's selection: child i replaces member i unless member i is strictly better.

    The population keeps its order (not sorted), keeps its diversity longer, never loses its best.
    """
    del elite
    keep = compare(fit[0], fit[1], child_fit[0], child_fit[1], tol)
    return (jnp.where(keep[:, None], pop, child),
            tuple(jnp.where(keep, f, c) for f, c in zip(fit, child_fit)))


SURVIVALS = {"plus": survive_plus, "comma": survive_comma, "one_to_one": survive_one_to_one}


# --------------------------------------------------------------------------------------------
# Metrics


def population_metrics(objective, violation, tol) -> Metrics:
    """:class:`Metrics` of (R, P) fitness arrays (the GA's population holds its best so far)."""
    objective, violation = clean(objective), clean(violation)
    ok = violation <= tol
    feas = jnp.where(ok, objective, jnp.inf)
    n_ok = jnp.sum(ok, axis=-1)
    srt = jnp.sort(feas, axis=-1)
    lo = jnp.take_along_axis(srt, jnp.maximum((n_ok - 1) // 2, 0)[:, None], axis=-1)[:, 0]
    hi = jnp.take_along_axis(srt, jnp.maximum(n_ok // 2, 0)[:, None], axis=-1)[:, 0]
    return Metrics(
        best_feasible=jnp.min(feas, axis=-1),
        median_feasible=jnp.where(n_ok > 0, 0.5 * (lo + hi), jnp.inf),
        feasible_share=n_ok.astype(objective.dtype) / objective.shape[-1],
        best_violation=jnp.min(violation, axis=-1),
    )


def seed_cloud(key, point, n: int, sigma: float) -> np.ndarray:
    """``n`` points scattered round ``point``: the point itself first, then point + sigma N(0, 1).

    For ``GA.init(..., seeds=...)``: a share of the initial population near a known trajectory
    (the straight line) instead of uniform over the box, where most paths are wild loops.

    Args:
        key: int seed or PRNG key.
        point: (D,) in [0, 1].
        n: number of points (>= 1).
        sigma: spread in normalised units.

    Returns:
        (n, D) NumPy array in [0, 1].
    """
    point = np.asarray(point, np.float64).reshape(-1)
    noise = np.asarray(jax.random.normal(_raw_key(key), (max(n - 1, 0), point.size)))
    return np.clip(np.concatenate([point[None], point + sigma * noise]), 0.0, 1.0)[:n]


def _raw_key(key) -> jax.Array:
    """A raw (2,) uint32 key from an int seed, a raw key or a typed key."""
    if isinstance(key, (int, np.integer)):
        return jax.random.PRNGKey(int(key))
    key = jnp.asarray(key) if not isinstance(key, jax.Array) else key
    if jnp.issubdtype(key.dtype, jax.dtypes.prng_key):
        return jax.random.key_data(key)
    return key.astype(jnp.uint32)


# --------------------------------------------------------------------------------------------
# The strategy


def make_ga(*, restarts: int, population_size: int, n_free: int, params: GAParams | None = None,
            elite: int = 2, tournament: int = 2, tol: float = FEASIBILITY_TOLERANCE,
            survival: str = "one_to_one", variation: str = "differential",
            dtype=jnp.float32) -> Strategy:
    """Build the GA as a :class:`jaxarrival.search.base.Strategy`.

    Args:
        restarts: R independent populations evolved side by side (static).
        population_size: P per restart (static, >= 2).
        n_free: D, the number of normalised free control points, 3(n-1) (static).
        params: the numeric settings (:func:`ga_params`; None: its defaults).
        elite: how many of the best parents survive under ``comma`` (0 <= elite < P).
        tournament: tournament size (>= 1; 1 is random selection).
        tol: feasibility tolerance on max_violation (the model's, docs/model.md section 6).
        survival: a key of :data:`SURVIVALS` (``one_to_one`` needs ``differential``).
        variation: a key of :data:`VARIATIONS`.
        dtype: population dtype.

    Returns:
        :class:`Strategy` ``ga``; its state is :class:`GAState`.

    Raises:
        ValueError: a structural setting out of range, naming the ``optimizer.`` setting.
    """
    R, P, D = int(restarts), int(population_size), int(n_free)
    for name, value, low in (("restarts", R, 1), ("population_size", P, 2), ("n_free", D, 1),
                             ("tournament", tournament, 1)):
        if value < low:
            raise ValueError(f"optimizer.{name}: must be at least {low}, got {value!r}")
    if variation not in VARIATIONS:
        raise ValueError(f"optimizer.variation: must be one of {sorted(VARIATIONS)}, got {variation!r}")
    if survival not in SURVIVALS:
        raise ValueError(f"optimizer.survival: must be one of {sorted(SURVIVALS)}, got {survival!r}")
    if survival == "one_to_one" and variation != "differential":
        raise ValueError("optimizer.survival: one_to_one needs optimizer.variation=differential "
                         f"(each child is the trial of one member), got variation {variation!r}")
    if not 0 <= elite < P:
        raise ValueError(f"optimizer.elite: must be in [0, population_size) = [0, {P}), got {elite!r}")
    vary, survive = VARIATIONS[variation], SURVIVALS[survival]
    params = GAParams(*(jnp.asarray(v, dtype) for v in (params or ga_params(D))))
    n_pairs = (P + 1) // 2
    size = int(tournament)
    # the uniforms of one restart and generation, in this order
    layout = (("tournament", 2 * n_pairs * size), ("pair", n_pairs), ("gene", n_pairs * D),
              ("beta", n_pairs * D), ("swap", n_pairs * D), ("mask", P * D), ("mutation", P * D),
              ("de_cr", P * D), ("de_idx", 3 * P))
    n_random = sum(n for _, n in layout)

    def init(key, seeds=None) -> GAState:
        """Uniform population in [0, 1]^D, ``seeds`` (S, D), S <= P, first in every restart."""
        pop = jax.random.uniform(key, (R, P, D), dtype)
        if seeds is not None:
            seeds = jnp.asarray(seeds, dtype)
            seeds = seeds[None] if seeds.ndim == 1 else seeds
            if seeds.ndim != 2 or seeds.shape[1] != D or seeds.shape[0] > P:
                raise ValueError(f"seeds: expected shape (S, {D}) with S <= {P}, got {tuple(seeds.shape)}")
            pop = pop.at[:, : seeds.shape[0]].set(jnp.clip(seeds, 0.0, 1.0)[None])
        inf = jnp.full((R, P), jnp.inf, dtype)
        return GAState(population=pop, objective=inf, violation=inf, flight_time=inf,
                       generation=jnp.zeros((), jnp.int32))

    def offspring(u, pop, obj, viol):
        parts, at = {}, 0
        for name, n in layout:
            parts[name] = u[at: at + n]
            at += n
        parents = tournament_winners(parts["tournament"].reshape(2 * n_pairs, size), obj, viol, tol)
        return vary(parts, pop, parents, params)

    def ask(key, state: GAState):
        """Children (R, P, D) of every restart; the initial population itself on the first ask."""
        u = jax.random.uniform(key, (R, n_random), dtype)
        child = jax.vmap(offspring)(u, state.population, state.objective, state.violation)
        return jnp.where(state.generation == 0, state.population, child), state

    def tell(state: GAState, candidates, fitness: Fitness) -> GAState:
        """Survival (or, on the first tell, the initial population's fitness)."""
        new_fit = tuple(clean(jnp.asarray(a, dtype)) for a in fitness)
        fit = (state.objective, state.violation, state.flight_time)
        pop, fit = jax.vmap(lambda p, f, c, cf: survive(p, f, c, cf, tol, elite))(
            state.population, fit, candidates, new_fit)
        first = state.generation == 0
        pop = jnp.where(first, candidates, pop)
        fit = tuple(jnp.where(first, n, f) for n, f in zip(new_fit, fit))
        return GAState(pop, *fit, generation=state.generation + 1)

    def best(state: GAState) -> Elite:
        idx = best_of(state, tol)[:, None]
        pick = lambda a: jnp.take_along_axis(a, idx, axis=1)[:, 0]  # noqa: E731
        return Elite(x=jnp.take_along_axis(state.population, idx[..., None], axis=1)[:, 0],
                     objective=pick(state.objective), violation=pick(state.violation),
                     flight_time=pick(state.flight_time))

    def metrics(state: GAState) -> Metrics:
        return population_metrics(state.objective, state.violation, tol)

    return Strategy(name="ga", init=init, ask=ask, tell=tell, best=best, metrics=metrics,
                    restarts=R, population_size=P, n_free=D, state_type=GAState)


def from_config(opt, n_free: int, tol: float) -> Strategy:
    """The GA of an ``optimizer=ga`` config (:class:`jaxarrival.config.GAOptimizerCfg`)."""
    params = ga_params(n_free, opt.crossover_prob, opt.crossover_eta, opt.mutation_prob,
                       opt.mutation_eta, opt.differential_weight)
    return make_ga(restarts=opt.restarts, population_size=opt.population_size, n_free=n_free,
                   params=params, elite=opt.elite, tournament=opt.tournament, tol=tol,
                   survival=opt.survival, variation=opt.variation)


STATE_TYPE = GAState


# --------------------------------------------------------------------------------------------
# Settings: conf/optimizer/ga.yaml


@dataclass
class GAOptimizerCfg(OptimizerCfg):
    """conf/optimizer/ga.yaml: the paper's real-coded GA (:mod:`jaxarrival.search.ga`)."""

    strategy: str = "ga"
    elite: int = 2
    tournament: int = 2
    crossover_prob: float = 0.9
    crossover_eta: float = 15.0
    mutation_prob: Optional[float] = None
    mutation_eta: float = 20.0
    variation: str = "differential"
    differential_weight: float = 0.5
    survival: str = "one_to_one"


def check_ga(opt: GAOptimizerCfg, cfg=None) -> None:
    """Value checks of ``optimizer=ga`` (one-line InputError naming the setting)."""
    require(0 <= opt.elite < opt.population_size, "optimizer.elite", opt.elite,
            f"must be in [0, population_size = {opt.population_size})")
    require(2 <= opt.tournament <= opt.population_size, "optimizer.tournament", opt.tournament,
            "must be between 2 and population_size")
    for key in ("crossover_prob", "mutation_prob"):
        v = getattr(opt, key)
        if v is None and key == "mutation_prob":
            continue
        require(is_finite_number(v) and 0.0 <= v <= 1.0, f"optimizer.{key}", v, "must be in [0, 1]")
    for key in ("crossover_eta", "mutation_eta"):
        v = getattr(opt, key)
        require(is_finite_number(v) and v >= 0.0, f"optimizer.{key}", v,
                "must be a non-negative distribution index")
    require(opt.variation in ("sbx", "differential"), "optimizer.variation", opt.variation,
            "must be sbx or differential")
    require(opt.survival in ("plus", "comma", "one_to_one"), "optimizer.survival", opt.survival,
            "must be plus, comma or one_to_one")
    require(opt.survival != "one_to_one" or opt.variation == "differential", "optimizer.survival",
            opt.survival, "one_to_one needs optimizer.variation=differential (with sbx, set "
            "optimizer.survival=plus or comma)")
    require(is_finite_number(opt.differential_weight) and 0.0 < opt.differential_weight <= 2.0,
            "optimizer.differential_weight", opt.differential_weight, "must be in (0, 2]")


register_kind("optimizer", "ga", GAOptimizerCfg, check=check_ga, build=from_config)
