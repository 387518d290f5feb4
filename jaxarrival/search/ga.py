"""Real-coded genetic algorithm over the normalised free control points (MODEL.md section 11).

The GA follows optax's pattern of pure functions over an explicit state (STYLE.md, Kernels):
``GA.init(key, params, seeds) -> GAState`` and ``GA.run_chunk(state, params, n) -> (GAState,
GAMetrics)``. One generation is

1. tournament selection of P parents per restart (feasibility rules, Deb 2000);
2. simulated-binary crossover of consecutive parent pairs, bounded to [0, 1] (Deb & Agrawal 1995;
   the bounded form of Deb's NSGA-II code);
3. polynomial mutation, bounded (Deb & Goyal 1996, same code);
4. evaluation of every restart's offspring in ONE call of the batched evaluator: the (R, P, D)
   offspring are reshaped to (R*P, D), so the evaluator's sharding and chunking serve all
   restarts at once;
5. survival with elitism: the ``elite`` best parents and the best P - elite offspring.

Constraint handling by feasibility rules (Deb 2000): a feasible individual (max_violation <= tol)
beats an infeasible one; two infeasible ones compare by max_violation; two feasible ones by
awakenings. NaN counts as +inf (the evaluator never returns NaN, but the GA does not rely on it).

R restarts evolve side by side in the same call; they never exchange individuals, so they are
independent runs (the paper found repeated runs end in different optima).

Structural choices (R, P, D, elite, tournament size, the evaluator) are static and captured when
:func:`make_ga` builds the closures; the numeric settings (:class:`GAParams`) are arrays, so
changing them does not recompile. The PRNG key lives in the state and is split inside each
generation, so 2 chunks of 5 generations give bit-identical results to 1 chunk of 10, and a
checkpointed state resumes exactly.
"""

from __future__ import annotations

from functools import partial
from typing import Callable, NamedTuple, Optional

import jax
import jax.numpy as jnp
import numpy as np

from jaxarrival.evaluate.sharding import replicated
from jaxarrival.model.feasibility import FEASIBILITY_TOLERANCE, clean, compare, ranking


class GAParams(NamedTuple):
    """Numeric GA settings (scalars; arrays so that changing them does not recompile)."""

    crossover_prob: jax.Array  # () probability that a parent pair is crossed over
    crossover_eta: jax.Array   # () SBX distribution index (larger: children nearer the parents)
    mutation_prob: jax.Array   # () probability that a gene is mutated (default 1/D)
    mutation_eta: jax.Array    # () polynomial-mutation distribution index
    differential_weight: jax.Array = 0.5  # () F of the differential variation (variation="differential")


class GAState(NamedTuple):
    """Everything a GA run needs to continue (save it with ``np.save`` per field to resume)."""

    population: jax.Array   # (R, P, D) normalised free control points in [0, 1]
    awakenings: jax.Array   # (R, P) expected awakenings (+inf when not computable)
    violation: jax.Array    # (R, P) max_violation (<= tol: feasible; +inf: not computable)
    flight_time: jax.Array  # (R, P) seconds
    key: jax.Array          # (2,) uint32 raw PRNG key (jax.random.PRNGKey layout)
    generation: jax.Array   # () int32 generations done since init


class GAMetrics(NamedTuple):
    """Per generation (leading axis G in ``run_chunk``) and restart, after survival."""

    best_feasible: jax.Array    # (R,) lowest awakenings among feasible individuals; inf if none
    median_feasible: jax.Array  # (R,) median awakenings of the feasible individuals; inf if none
    feasible_share: jax.Array   # (R,) fraction of the population that is feasible
    best_violation: jax.Array   # (R,) lowest max_violation in the population


class GA(NamedTuple):
    """The GA's two pure functions (see :func:`make_ga`)."""

    init: Callable      # (key, params, seeds=None) -> GAState
    run_chunk: Callable  # (state, params, n_generations) -> (GAState, GAMetrics)
    step: Callable      # (state, params) -> (GAState, GAMetrics), one generation (jitted)
    restarts: int
    population_size: int
    n_free: int


def ga_params(n_free: int, crossover_prob: float = 0.9, crossover_eta: float = 15.0,
              mutation_prob: Optional[float] = None, mutation_eta: float = 20.0,
              dtype=jnp.float32) -> GAParams:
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
    return GAParams(*(jnp.asarray(v, dtype) for v in
                      (crossover_prob, crossover_eta, mutation_prob, mutation_eta)))


def best_of(state: GAState, tol: float = FEASIBILITY_TOLERANCE) -> jax.Array:
    """(R,) index of each restart's best individual by the feasibility rules (first of ties)."""
    return ranking(state.awakenings, state.violation, tol)[..., 0]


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
    return unit_uniform(jax.random.bits(key, shape, jnp.uint32), dtype)


def _winners(u, awak, viol, tol):
    """Tournament winners for entrants drawn by u (n_select, size) in [0, 1)."""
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
    return _winners(_uniform(key, (n_select, size)), awak, viol, tol)


def _sbx_beta_q(u, beta, eta):
    """Deb's bounded SBX spread factor for one side: beta = 1 + 2 (distance to bound)/(y2 - y1)."""
    e1 = eta + 1.0
    alpha = 2.0 - beta ** (-e1)
    low = (u * alpha) ** (1.0 / e1)
    high_base = 1.0 / jnp.maximum(2.0 - u * alpha, _EPS)
    high = high_base ** (1.0 / e1)
    return jnp.where(u <= 1.0 / alpha, low, high)


def _sbx(u_pair, u_gene, u_beta, u_swap, parent1, parent2, prob, eta):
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
    return _sbx(u_pair, u_gene, u_beta, u_swap, parent1, parent2, prob, eta)


def _mutation(u_mask, u, x, prob, eta):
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
    return _mutation(u[0], u[1], x, prob, eta)


# --------------------------------------------------------------------------------------------
# Metrics


def _metrics(awak, viol, tol) -> GAMetrics:
    """GAMetrics of (R, P) fitness arrays."""
    awak, viol = clean(awak), clean(viol)
    ok = viol <= tol
    feas = jnp.where(ok, awak, jnp.inf)
    n_ok = jnp.sum(ok, axis=-1)
    srt = jnp.sort(feas, axis=-1)
    lo = jnp.take_along_axis(srt, jnp.maximum((n_ok - 1) // 2, 0)[:, None], axis=-1)[:, 0]
    hi = jnp.take_along_axis(srt, jnp.maximum(n_ok // 2, 0)[:, None], axis=-1)[:, 0]
    median = jnp.where(n_ok > 0, 0.5 * (lo + hi), jnp.inf)
    return GAMetrics(
        best_feasible=jnp.min(feas, axis=-1),
        median_feasible=median,
        feasible_share=n_ok.astype(awak.dtype) / awak.shape[-1],
        best_violation=jnp.min(viol, axis=-1),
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


# --------------------------------------------------------------------------------------------
# The GA


def _raw_key(key) -> jax.Array:
    """A raw (2,) uint32 key from an int seed, a raw key or a typed key."""
    if isinstance(key, (int, np.integer)):
        return jax.random.PRNGKey(int(key))
    key = jnp.asarray(key) if not isinstance(key, jax.Array) else key
    if jnp.issubdtype(key.dtype, jax.dtypes.prng_key):
        return jax.random.key_data(key)
    return key.astype(jnp.uint32)


def make_ga(evaluate, *, restarts: int, population_size: int, n_free: int, elite: int = 2,
            tournament: int = 2, tol: float = FEASIBILITY_TOLERANCE, dtype=None,
            devices=None, survival: str = "plus", variation: str = "sbx") -> GA:
    """Build the GA's jitted functions around a batched evaluator.

    Args:
        evaluate: p (M, D) -> (awakenings (M,), max_violation (M,), flight_time (M,)), jit-safe
            (``BatchEvaluator.evaluate``; a BatchEvaluator itself is accepted too). It is called
            once per generation with all restarts' offspring, M = restarts * population_size.
        restarts: R independent populations evolved side by side (static).
        population_size: P per restart (static, >= 2).
        n_free: D, the number of normalised free control points, 3(n-1) (static).
        elite: how many of the best parents survive each generation (0 <= elite < P).
        tournament: tournament size (>= 1; 1 is random selection).
        tol: feasibility tolerance on max_violation (MODEL.md section 6: 1e-9).
        variation: "sbx" (simulated-binary crossover + polynomial mutation) or "differential"
            (DE-style difference vectors from tournament-selected bases, binomial crossover,
            then polynomial mutation; see :func:`make_ga`'s ``_differential``).
        survival: "plus" (mu + lambda: the best P of parents and children; this function's
            default), "comma" (the ``elite`` best parents and the best P - elite children) or
            "one_to_one" (child i against member i, DE's selection; needs "differential"; the
            default of conf/optimizer/ga.yaml, measured with scripts/compare_de.py).
        dtype: population dtype (default: the BatchEvaluator's, else float32).
        devices: the devices the evaluator shards over (default: every device, as the
            evaluator's default); the state is kept replicated over them.

    Returns:
        :class:`GA` with ``init(key, params, seeds=None)`` and
        ``run_chunk(state, params, n_generations)`` (both jitted; n_generations is static).

    Raises:
        ValueError: a structural setting out of range.
    """
    if hasattr(evaluate, "evaluate"):
        dtype = dtype or evaluate.dtype
        evaluate = evaluate.evaluate
    dtype = dtype or jnp.float32
    R, P, D = int(restarts), int(population_size), int(n_free)
    for name, value, low in (("restarts", R, 1), ("population_size", P, 2), ("n_free", D, 1),
                             ("tournament", tournament, 1)):
        if value < low:
            raise ValueError(f"optimizer.{name}: must be at least {low}, got {value!r}")
    if variation not in ("sbx", "differential"):
        raise ValueError(f"optimizer.variation: must be sbx or differential, got {variation!r}")
    if survival not in ("plus", "comma", "one_to_one"):
        raise ValueError(f"optimizer.survival: must be plus, comma or one_to_one, got {survival!r}")
    if survival == "one_to_one" and variation != "differential":
        raise ValueError("optimizer.survival: one_to_one needs optimizer.variation=differential "
                         f"(each child is the trial of one member), got variation {variation!r}")
    if not 0 <= elite < P:
        raise ValueError(f"optimizer.elite: must be in [0, population_size) = [0, {P}), got {elite!r}")
    n_pairs = (P + 1) // 2
    size = int(tournament)

    def evaluate_all(pop):  # (R, P, D) -> three (R, P)
        j, mv, tf = evaluate(pop.reshape(R * P, D))
        return tuple(clean(jnp.asarray(a, dtype).reshape(R, P)) for a in (j, mv, tf))

    # Inputs and outputs keep one fixed placement (replicated over the evaluator's devices, where
    # its shard_map works), so that a state coming back from a checkpoint (NumPy), from init or
    # from an earlier chunk never triggers a recompile.
    home = replicated(devices)

    def place(tree):
        return jax.tree.map(lambda a: jax.device_put(a, home), tree)

    def cast(params: GAParams) -> GAParams:
        return place(GAParams(*(jnp.asarray(v, dtype) for v in params)))

    @partial(jax.jit, out_shardings=home)
    def _init(key, seeds):
        bits = jax.random.bits(key, (2 + R * P * D,), jnp.uint32)
        key = bits[:2]
        pop = unit_uniform(bits[2:], dtype).reshape(R, P, D)
        if seeds is not None:
            pop = pop.at[:, : seeds.shape[0]].set(jnp.clip(seeds, 0.0, 1.0)[None])
        j, mv, tf = evaluate_all(pop)
        return GAState(population=pop, awakenings=j, violation=mv, flight_time=tf, key=key,
                       generation=jnp.zeros((), jnp.int32))

    def init(key, params: Optional[GAParams] = None, seeds=None) -> GAState:
        """Initial state: ``seeds`` (S, D) first in every restart, the rest uniform in [0, 1]^D.

        Args:
            key: int seed, raw (2,) uint32 key, or typed key.
            params: unused (kept for symmetry with run_chunk).
            seeds: optional (S, D) points (e.g. the straight line), S <= P, clipped to [0, 1].
        """
        del params
        if seeds is not None:
            seeds = jnp.asarray(seeds, dtype)
            if seeds.ndim == 1:
                seeds = seeds[None]
            if seeds.ndim != 2 or seeds.shape[1] != D or seeds.shape[0] > P:
                raise ValueError(f"seeds: expected shape (S, {D}) with S <= {P}, got {tuple(seeds.shape)}")
        return _init(place(_raw_key(key)), None if seeds is None else place(seeds))

    # random numbers of one restart and generation, in this order
    n_tour = 2 * n_pairs * size
    layout = (("tournament", n_tour), ("pair", n_pairs), ("gene", n_pairs * D),
              ("beta", n_pairs * D), ("swap", n_pairs * D), ("mask", P * D), ("mutation", P * D),
              ("de_cr", P * D), ("de_idx", 3 * P))
    n_random = sum(n for _, n in layout)

    def _offspring(u, pop, awak, viol, params: GAParams):
        """(P, D) children of one restart's population; u: (n_random,) uniforms."""
        parts, at = {}, 0
        for name, n in layout:
            parts[name] = u[at: at + n]
            at += n
        parents = _winners(parts["tournament"].reshape(2 * n_pairs, size), awak, viol, tol)
        if variation == "differential":
            return _differential(parts, pop, parents[:P], params)
        mates = pop[parents].reshape(n_pairs, 2, D)
        genes = lambda name: parts[name].reshape(n_pairs, D)  # noqa: E731
        c1, c2 = _sbx(parts["pair"].reshape(n_pairs, 1), genes("gene"), genes("beta"),
                      genes("swap"), mates[:, 0], mates[:, 1], params.crossover_prob,
                      params.crossover_eta)
        children = jnp.stack([c1, c2], axis=1).reshape(2 * n_pairs, D)[:P]
        return _mutation(parts["mask"].reshape(P, D), parts["mutation"].reshape(P, D), children,
                         params.mutation_prob, params.mutation_eta)

    def _differential(parts, pop, base_idx, params: GAParams):
        """Differential variation: child c = x_b + F (x_r1 - x_r2), binomially crossed with x_c.

        The base b is a tournament winner (feasibility rules), r1 and r2 are uniform random
        members; each gene comes from the mutant with probability ``crossover_prob`` and one
        random gene always does (DE's binomial crossover). A mutant gene beyond a bound is put
        half-way between the base and that bound. Polynomial mutation follows.
        """
        idx = jnp.minimum((parts["de_idx"].reshape(3, P) * P).astype(jnp.int32), P - 1)
        r1, r2 = idx[0], idx[1]
        j_rand = jnp.minimum((parts["de_idx"].reshape(3, P)[2] * D).astype(jnp.int32), D - 1)
        base = pop[base_idx]
        mutant = base + params.differential_weight * (pop[r1] - pop[r2])
        mutant = jnp.where(mutant < 0.0, 0.5 * base, mutant)
        mutant = jnp.where(mutant > 1.0, 0.5 * (base + 1.0), mutant)
        take = (parts["de_cr"].reshape(P, D) < params.crossover_prob) | (
            jnp.arange(D)[None, :] == j_rand[:, None])
        trial = jnp.clip(jnp.where(take, mutant, pop), 0.0, 1.0)
        return _mutation(parts["mask"].reshape(P, D), parts["mutation"].reshape(P, D), trial,
                         params.mutation_prob, params.mutation_eta)

    def _survivors(pop, fit, child, child_fit):
        """The next population of one restart, sorted best first.

        ``plus`` (mu + lambda, the default): the best P of parents and children together by the
        feasibility rules, so no good individual is lost. ``comma``: the ``elite`` best parents
        and the best P - elite children. ``one_to_one`` (DE's selection): child i replaces member
        i unless member i is strictly better; the population keeps its order (not sorted), keeps
        its diversity longer, and never loses its best.
        """
        if survival == "one_to_one":
            keep = compare(fit[0], fit[1], child_fit[0], child_fit[1], tol)
            new_pop = jnp.where(keep[:, None], pop, child)
            return new_pop, tuple(jnp.where(keep, f, c) for f, c in zip(fit, child_fit))
        if survival == "plus":
            both = jnp.concatenate([pop, child])
            both_fit = tuple(jnp.concatenate([f, c]) for f, c in zip(fit, child_fit))
            order = ranking(both_fit[0], both_fit[1], tol)[:P]
            return both[order], tuple(f[order] for f in both_fit)
        order_p = ranking(fit[0], fit[1], tol)[:elite]
        order_c = ranking(child_fit[0], child_fit[1], tol)[: P - elite]
        new_pop = jnp.concatenate([pop[order_p], child[order_c]])
        new_fit = tuple(jnp.concatenate([f[order_p], c[order_c]]) for f, c in zip(fit, child_fit))
        order = ranking(new_fit[0], new_fit[1], tol)
        return new_pop[order], tuple(f[order] for f in new_fit)

    def _step(state: GAState, params: GAParams):
        # one PRNG call per generation: the next key and every restart's uniforms (the first two
        # words of the threefry block serve as the next key, as jax.random.split would)
        bits = jax.random.bits(state.key, (2 + R * n_random,), jnp.uint32)
        key = bits[:2]
        u = unit_uniform(bits[2:], dtype).reshape(R, n_random)
        child = jax.vmap(_offspring, in_axes=(0, 0, 0, 0, None))(
            u, state.population, state.awakenings, state.violation, params)
        child_fit = evaluate_all(child)
        fit = (state.awakenings, state.violation, state.flight_time)
        pop, (j, mv, tf) = jax.vmap(_survivors)(state.population, fit, child, child_fit)
        new = GAState(population=pop, awakenings=j, violation=mv, flight_time=tf, key=key,
                      generation=state.generation + 1)
        return new, _metrics(j, mv, tol)

    @partial(jax.jit, static_argnums=2, out_shardings=home)
    def _run(state, params, n_generations):
        return jax.lax.scan(lambda s, _: _step(s, params), state, None, length=n_generations)

    def run_chunk(state: GAState, params: GAParams, n_generations: int):
        """Run ``n_generations`` generations in one jitted lax.scan.

        Returns:
            (new state, GAMetrics with a leading axis of length n_generations).
        """
        n_generations = int(n_generations)
        if n_generations < 1:
            raise ValueError(f"n_generations: must be at least 1, got {n_generations}")
        state = GAState(*state)
        return _run(place(state._replace(key=_raw_key(state.key))), cast(params), n_generations)

    step_jit = jax.jit(_step, out_shardings=home)

    def step(state: GAState, params: GAParams):
        """One generation (jitted)."""
        return step_jit(place(GAState(*state)), cast(params))

    return GA(init=init, run_chunk=run_chunk, step=step, restarts=R, population_size=P,
              n_free=D)
