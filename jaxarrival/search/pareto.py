"""Multi-objective search: a front from R side-by-side restarts, each with its own scalar problem.

``objectives=[awakenings, fuel_kg]`` (any two or three of awakenings, fuel_kg, flight_time_s)
wraps the configured single-objective strategy (CMA-ES by default) so that its R restarts
("slots") each solve one scalar problem, all in the same fused ask -> evaluate -> tell call:

- anchor slots, ``anchors[j]`` of them for objective j (``pareto.anchor_slots``), minimise one
  objective alone (the ends of the front); several on a multimodal objective (awakenings over a
  population map) give that end the restarts a single-objective run would have;
- ``pareto.scalarisation=chebyshev`` (default): the other slots minimise the augmented
  Chebyshev function of the objectives scaled by the archive's ideal and nadir points, one fixed
  weight vector per slot (Steuer & Choo 1983; the decomposition of MOEA/D, Zhang & Li 2007);
- ``pareto.scalarisation=epsilon``: they minimise the first objective subject to a cap on each of the others
  (Haimes, Lasdon & Wismer 1971, the epsilon-constraint method). Slot s's cap on objective j is
  ``lo_j + w_sj (hi_j - lo_j)`` with fixed fractions ``w_sj`` in (0, 1) (evenly spaced for two
  objectives, a Hammersley set for three) between the archive's lowest value of j (lo) and
  j's value at the archive's lowest first objective (hi); the caps follow the archive as it
  improves. A cap is one more constraint: its relative excess ``(f_j - cap_j) / |cap_j|`` joins
  the slot's max_violation, so the strategy's feasibility rules handle it like the others.

Every evaluated candidate also enters a non-dominated archive of fixed size A (feasible
points only: the model's own constraints stay hard, the caps only steer the slots); when more
than A points are non-dominated the ones with the largest crowding distance (Deb et al. 2002,
NSGA-II) are kept, the extremes always. The archive is the front the run reports.

All operators are module-level pure functions; the state is one flat NamedTuple (the inner
strategy's fields, then the archive's), so checkpoints work as for any strategy.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from jaxarrival.model.feasibility import clean
from jaxarrival.registry import lookup_objective
from jaxarrival.search.base import Elite, Fitness, Metrics, Strategy

class MOFitness(NamedTuple):
    """What the evaluator returns in a multi-objective run, reshaped to (R, P)."""

    objective: jax.Array    # (R, P) awakenings; +inf: not computable
    violation: jax.Array    # (R, P) max_violation of the model's constraints
    flight_time: jax.Array  # (R, P) s
    fuel_kg: jax.Array      # (R, P) kg


def objective_values(fitness: MOFitness, objectives) -> jax.Array:
    """(..., m) the objectives (:class:`jaxarrival.search.objectives.Objective`) of a fitness,
    in order (NaN -> +inf)."""
    return jnp.stack([clean(jnp.asarray(o.of_fitness(fitness))) for o in objectives], axis=-1)


def dominates(a: jax.Array, b: jax.Array) -> jax.Array:
    """Whether a Pareto-dominates b (no worse in every objective, better in one); over axis -1."""
    return jnp.all(a <= b, axis=-1) & jnp.any(a < b, axis=-1)


def non_dominated(f: jax.Array, ok: jax.Array) -> jax.Array:
    """(N,) bool: ok points that no other ok point dominates, duplicates counted once.

    Args:
        f: (N, m) objectives. ok: (N,) bool, the points that take part.
    """
    n = f.shape[0]
    dom = dominates(f[:, None, :], f[None, :, :]) & ok[:, None]          # dom[i, j]: i dominates j
    same = jnp.all(f[:, None, :] == f[None, :, :], axis=-1) & ok[:, None]
    earlier = jnp.arange(n)[:, None] < jnp.arange(n)[None, :]
    beaten = jnp.any(dom | (same & earlier), axis=0)
    return ok & ~beaten


def crowding_distance(f: jax.Array, mask: jax.Array) -> jax.Array:
    """(N,) NSGA-II crowding distance among the masked points (inf at each objective's ends;
    -inf outside the mask). Deb et al. 2002, section III-B, objectives scaled to their range."""
    n, m = f.shape
    big = jnp.where(mask[:, None], f, jnp.inf)
    dist = jnp.zeros(n, f.dtype)
    count = jnp.sum(mask)
    for j in range(m):  # m <= 3 objectives: a static loop over objectives, not individuals
        order = jnp.argsort(big[:, j])
        v = big[order, j]
        rank = jnp.arange(n)
        lo, hi = v[0], v[jnp.maximum(count - 1, 0)]
        span = jnp.where(hi > lo, hi - lo, 1.0)
        prev = jnp.concatenate([v[:1], v[:-1]])
        nxt = jnp.concatenate([v[1:], v[-1:]])
        gap = jnp.where((rank == 0) | (rank == count - 1), jnp.inf, (nxt - prev) / span)
        gap = jnp.where(rank < count, gap, 0.0)
        dist = dist.at[order].add(gap)
    return jnp.where(mask, dist, -jnp.inf)


class Archive(NamedTuple):
    x: jax.Array   # (A, D) normalised control points
    f: jax.Array   # (A, m) objectives
    ok: jax.Array  # (A,) bool: the entry holds a feasible non-dominated point


def update_archive(arch: Archive, x: jax.Array, f: jax.Array, feasible: jax.Array) -> Archive:
    """The non-dominated feasible points of the archive and the new points, at most A of them.

    Args:
        arch: the current archive (A entries). x: (N, D). f: (N, m). feasible: (N,) bool.

    Returns:
        The new archive: kept points first (largest crowding distance first when truncated).
    """
    size = arch.x.shape[0]
    px = jnp.concatenate([arch.x, x.astype(arch.x.dtype)])
    pf = jnp.concatenate([arch.f, f.astype(arch.f.dtype)])
    pok = jnp.concatenate([arch.ok, feasible & jnp.all(jnp.isfinite(f), axis=-1)])
    nd = non_dominated(pf, pok)
    keep = jnp.argsort(-crowding_distance(pf, nd), stable=True)[:size]
    return Archive(px[keep], pf[keep], nd[keep])


def cap_fractions(n_slots: int, n_caps: int) -> np.ndarray:
    """(n_slots, n_caps) fixed fractions in (0, 1): even spacing (one cap) or Hammersley (two)."""
    i = np.arange(n_slots)
    first = (i + 0.5) / n_slots
    if n_caps == 1:
        return first[:, None]
    rev = np.zeros(n_slots)  # van der Corput in base 2
    for k in range(1, 32):
        rev += ((i >> (k - 1)) & 1) / 2.0 ** k
    return np.stack([first, rev + 0.5 / 2 ** max(1, math.ceil(math.log2(max(n_slots, 2))))],
                    axis=1)[:, :n_caps]


def caps(arch: Archive, fractions: jax.Array) -> jax.Array:
    """(S, m - 1) caps on objectives 2..m from the archive (inf while it is empty)."""
    f = jnp.where(arch.ok[:, None], arch.f, jnp.inf)
    lo = jnp.min(f[:, 1:], axis=0)
    hi = f[jnp.argmin(f[:, 0]), 1:]
    any_ok = jnp.any(arch.ok)
    c = lo + fractions * (hi - lo)
    return jnp.where(any_ok & jnp.isfinite(c), c, jnp.inf)


def anchor_objectives(n_objectives: int, anchors=None) -> np.ndarray:
    """(N_a,) the objective index each anchor slot minimises: ``anchors[j]`` slots for objective
    j, in objective order (None: one each)."""
    counts = [1] * n_objectives if anchors is None else [int(a) for a in anchors]
    return np.repeat(np.arange(n_objectives), counts)


def _anchor_values(f: jax.Array, owner) -> jax.Array:
    """(N_a, P) each anchor slot's own objective from f (R, P, m); ``owner`` (N_a,) static."""
    owner = np.asarray(owner)
    return jnp.take_along_axis(f[:len(owner)], jnp.asarray(owner)[:, None, None], axis=-1)[..., 0]


def slot_fitness(f: jax.Array, violation: jax.Array, cap: jax.Array, n_objectives: int,
                 anchors=None):
    """Each slot's scalar problem: (objective (R, P), violation (R, P)).

    Args:
        f: (R, P, m) objectives. violation: (R, P) model max_violation.
        cap: (R - N_a, m - 1) caps of the epsilon slots (slots N_a .. R - 1).
        anchors: (m,) anchor slots per objective (None: one each; N_a their sum).
    """
    owner = anchor_objectives(n_objectives, anchors)
    m = len(owner)
    anchor_obj = _anchor_values(f, owner)                                 # (N_a, P)
    eps_f = f[m:]
    excess = (eps_f[..., 1:] - cap[:, None, :]) / jnp.maximum(jnp.abs(cap[:, None, :]), 1e-30)
    excess = jnp.where(jnp.isfinite(cap[:, None, :]), excess, -jnp.inf)
    eps_viol = jnp.maximum(violation[m:], jnp.max(excess, axis=-1))
    return (jnp.concatenate([anchor_obj, eps_f[..., 0]]),
            jnp.concatenate([violation[:m], eps_viol]))


def chebyshev_weights(fractions: np.ndarray) -> np.ndarray:
    """(S, m) weights on the simplex from (S, m - 1) fractions: (1 - t, t) for two objectives,
    the spacings of the sorted pair for three (uniform on the simplex for uniform fractions)."""
    fr = np.asarray(fractions, np.float64)
    if fr.shape[1] == 1:
        return np.concatenate([1.0 - fr, fr], axis=1)
    a, b = np.sort(fr[:, :2], axis=1).T
    return np.stack([a, b - a, 1.0 - b], axis=1)


def ideal_nadir(arch: Archive) -> jax.Array:
    """(2, m): the archive's lowest and highest value of each objective (0 and 1 while empty)."""
    lo = jnp.min(jnp.where(arch.ok[:, None], arch.f, jnp.inf), axis=0)
    hi = jnp.max(jnp.where(arch.ok[:, None], arch.f, -jnp.inf), axis=0)
    any_ok = jnp.any(arch.ok)
    return jnp.stack([jnp.where(any_ok, lo, 0.0), jnp.where(any_ok, hi, 1.0)])


CHEBYSHEV_RHO = 0.05
"""Weight of the sum term of the augmented Chebyshev scalarisation (Steuer & Choo 1983): it
breaks ties towards non-dominated points; small enough to keep the max term in charge."""


def chebyshev_slot_fitness(f: jax.Array, violation: jax.Array, weights: jax.Array,
                           bounds: jax.Array, n_objectives: int, anchors=None):
    """Each slot's scalar problem with Chebyshev slots: (objective (R, P), violation (R, P)).

    Anchor slots (``anchors[j]`` for objective j, first) minimise their objective; slot s >= N_a
    minimises
    ``max_j w_sj g_j + rho sum_j w_sj g_j`` with ``g_j = (f_j - lo_j) / (hi_j - lo_j)``, the
    objectives scaled by the archive's ideal and nadir (``bounds``, (2, m)). Only the model's
    constraints make a candidate infeasible.

    Args:
        f: (R, P, m) objectives. violation: (R, P). weights: (R - N_a, m).
        anchors: (m,) anchor slots per objective (None: one each; N_a their sum).
    """
    owner = anchor_objectives(n_objectives, anchors)
    m = len(owner)
    anchor_obj = _anchor_values(f, owner)
    lo, hi = bounds[0], bounds[1]
    span = jnp.where(hi > lo, hi - lo, jnp.maximum(jnp.abs(lo), 1.0))
    g = weights[:, None, :] * (f[m:] - lo) / span
    return (jnp.concatenate([anchor_obj, jnp.max(g, -1) + CHEBYSHEV_RHO * jnp.sum(g, -1)]),
            violation)


SCALARISATIONS = {
    "chebyshev": lambda f, viol, cap, weights, bounds, m, anchors: chebyshev_slot_fitness(
        f, viol, weights, bounds, m, anchors),
    "epsilon": lambda f, viol, cap, weights, bounds, m, anchors: slot_fitness(
        f, viol, cap, m, anchors),
}
"""``pareto.scalarisation``: what the non-anchor slots minimise, chosen when the front is built."""


def make_state_type(inner_type: type) -> type:
    """The flat state: the inner strategy's fields, then the archive and the caps."""
    fields = [(name, jax.Array) for name in inner_type._fields]
    fields += [("archive_x", jax.Array), ("archive_f", jax.Array), ("archive_ok", jax.Array),
               ("caps", jax.Array), ("bounds", jax.Array), ("hypervolume_reference", jax.Array)]
    return NamedTuple(f"Pareto{inner_type.__name__}", fields)


def make_epsilon_front(inner: Strategy, objectives, *, archive_size: int, tol: float,
                       reference=None, scalarisation: str = "chebyshev", anchors=None,
                       dtype=jnp.float32) -> Strategy:
    """Wrap a single-objective strategy of R >= N_a + 1 restarts into the front's slots.

    Args:
        inner: the strategy whose restarts become the slots.
        objectives: m (2 or 3) names of registered objectives
            (:mod:`jaxarrival.search.objectives`), the first the one the epsilon slots minimise.
        archive_size: A, most front points kept.
        scalarisation: what the R - N_a non-anchor slots minimise: "chebyshev" (augmented
            Chebyshev of the scaled objectives, one weight vector per slot) or "epsilon" (the
            first objective under per-slot caps on the others).
        tol: feasibility tolerance.
        anchors: (m,) how many slots minimise each objective alone, ``N_a`` in all, >= 1 each
            (None: one each); they come first, the R - N_a mixing slots after them.
        reference: (m,) hypervolume reference point stored in the state (None: set by the
            first tell whose archive is not empty, to 1.1 times its worst value of each objective,
            then fixed).

    Returns:
        A :class:`Strategy` taking :class:`MOFitness`; ``best`` gives each slot's best point.
    """
    names = tuple(objectives)
    m, R, P, D = len(names), inner.restarts, inner.population_size, inner.n_free
    if not 2 <= m <= 3 or len(set(names)) != m:
        raise ValueError(f"objectives: need two or three distinct objectives, got {names}")
    chosen = tuple(lookup_objective(n) for n in names)  # InputError (a ValueError): unknown
    anchors = (1,) * m if anchors is None else tuple(int(a) for a in anchors)
    if len(anchors) != m or min(anchors) < 1:
        raise ValueError(f"pareto.anchor_slots: need one count >= 1 per objective, got {anchors}")
    n_anchor = sum(anchors)
    if R < n_anchor + 1:
        raise ValueError(f"pareto.slots: need at least {n_anchor + 1} for {m} objectives with "
                         f"{n_anchor} anchor slots, got {R}")
    if scalarisation not in SCALARISATIONS:
        raise ValueError(f"pareto.scalarisation: must be one of {', '.join(SCALARISATIONS)}, "
                         f"got {scalarisation!r}")
    scalarise = SCALARISATIONS[scalarisation]
    fractions = jnp.asarray(cap_fractions(R - n_anchor, m - 1), dtype)
    weights = jnp.asarray(chebyshev_weights(cap_fractions(R - n_anchor, m - 1)), dtype)
    state_type = make_state_type(inner.state_type)
    n_inner = len(inner.state_type._fields)
    ref = jnp.full((m,), jnp.inf, dtype) if reference is None else jnp.asarray(reference, dtype)

    def split(state):
        return inner.state_type(*state[:n_inner]), Archive(state.archive_x, state.archive_f,
                                                           state.archive_ok)

    def join(inner_state, arch, cap, bounds, reference):
        return state_type(*inner_state, arch.x, arch.f, arch.ok, cap, bounds, reference)

    def init(key, seeds=None):
        arch = Archive(jnp.zeros((archive_size, D), dtype), jnp.full((archive_size, m), jnp.inf, dtype),
                       jnp.zeros((archive_size,), bool))
        return join(inner.init(key, seeds), arch, jnp.full((R - n_anchor, m - 1), jnp.inf, dtype),
                    ideal_nadir(arch).astype(dtype), ref)

    def ask(key, state):
        inner_state, arch = split(state)
        x, inner_state = inner.ask(key, inner_state)
        return x, join(inner_state, arch, state.caps, state.bounds, state.hypervolume_reference)

    def tell(state, candidates, fitness: MOFitness):
        inner_state, arch = split(state)
        f = objective_values(fitness, chosen)                                 # (R, P, m)
        viol = clean(jnp.asarray(fitness.violation, dtype))
        arch = update_archive(arch, candidates.reshape(R * P, D), f.reshape(R * P, m),
                              (viol <= tol).reshape(-1))
        cap, bounds = caps(arch, fractions), ideal_nadir(arch)
        obj, sviol = scalarise(f, viol, cap, weights, bounds, m, anchors)
        inner_state = inner.tell(inner_state, candidates,
                                 Fitness(obj, sviol, clean(jnp.asarray(fitness.flight_time, dtype))))
        # the reference, once set, never moves: 1.1 x the first non-empty front's worst values
        worst = jnp.max(jnp.where(arch.ok[:, None], arch.f, -jnp.inf), axis=0)
        unset = ~jnp.all(jnp.isfinite(state.hypervolume_reference)) & jnp.any(arch.ok)
        reference = jnp.where(unset, 1.1 * worst, state.hypervolume_reference)
        return join(inner_state, arch, cap, bounds, reference)

    def best(state) -> Elite:
        return inner.best(split(state)[0])

    def metrics(state) -> Metrics:
        return inner.metrics(split(state)[0])

    set_budget = None
    if inner.set_budget is not None:  # a staged inner strategy (search.refine) plans its budget
        def set_budget(state, generations):
            inner_state, arch = split(state)
            return join(inner.set_budget(inner_state, generations), arch, state.caps,
                        state.bounds, state.hypervolume_reference)

    return Strategy(name=f"{inner.name}+pareto", init=init, ask=ask, tell=tell, best=best,
                    metrics=metrics, restarts=R, population_size=P, n_free=D,
                    state_type=state_type, fitness_type=MOFitness, set_budget=set_budget)
