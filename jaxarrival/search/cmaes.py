"""Full-covariance CMA-ES, R independent restarts side by side (:mod:`jaxarrival.search.base`).

(About 560 lines, over the house's 500: a strategy is one module, its operators, state,
settings and their checks together, so that adding one is one module and one config file.)

The update is Hansen's tutorial (Hansen 2016, "The CMA Evolution Strategy: A Tutorial",
arXiv:1604.00772, Table 1 and eqs. 38-47) with its default parameters, negative (active) weights
included; one restart is a set of module-level pure functions (:func:`sample`, :func:`update`,
:func:`eigen`) that the strategy vmaps over R.

Bounds. The distribution lives in an unbounded genotype space; a candidate is the image of its
genotype under pycma's default boundary handler ``BoundTransform``
(``BoxConstraintsLinQuadTransformation``): the identity inside [a, 1 - a], quadratic in zones
of width a at each bound, periodic (mirrored) beyond, see :func:`transform`. The candidates are in
[0, 1] by construction and a bound is reached exactly, CMA-ES updates with the genotypes, so it
optimises the well-defined f(transform(x)), no penalty needs a scale beside the feasibility rules
(ranking by Deb 2000, ``model.feasibility.ranking``), and no repair biases the steps.

Seeds (``init(key, seeds)``, (S, D)) are stored in the state and are the first S candidates of
every restart in generation 0, exactly as given (clipped to [0, 1]); for the update their step
y = (x - m) / sigma is clipped to Mahalanobis length sqrt(D) + 2D/(D+2) (Hansen 2011, "Injecting
external solutions into CMA-ES", arXiv:1110.4181).

Restarts in place (Auger & Hansen 2005, IPOP-CMA-ES): after a tell, a slot whose run meets a
stop criterion of Hansen 2016 B.3
(TolX; TolHistFun: the run's best not improved by a relative tol_fun over ``stall_generations``
= 10 + ceil(30 D / P) generations; NoEffectCoord / NoEffectAxis; ConditionCov 1e14; a non-finite
or diverged update) restarts from ``fresh_mean``, which every ``ask`` draws with its own key
(``tell`` has no key), with sigma0, C = I and zero paths. It keeps its best-ever point;
``restart_count`` counts its restarts; :func:`stalled` tells the driver which best-evers stall.
Ranking, best-ever and stalls follow the feasibility rules; NaN counts as +inf, and an update
that is not finite is never stored.

IPOP population growth (``population_growth`` f > 1; Auger & Hansen 2005 use f = 2): each
restart multiplies the slot's lambda by f, lambda_k = P f^k up to ``max_population_size``. The
shapes stay fixed so that the R slots still run side by side in one vmapped, scanned call: every
ask draws P candidates per slot from the slot's current distribution, and a slot of lambda_k
accumulates f^k asks (one generation of its run, lambda_k i.i.d. samples of one distribution) in
a buffer before it updates with the parameters of Hansen's Table 1 for lambda_k. So every
generation of the driver costs R P evaluations, whatever the slots' lambdas; a slot's run counts
its updates (h_sigma's g, TolHistFun's window 10 + ceil(30 D / lambda_k)), and the stop criteria
are tested after updates only. With f = 1 the strategy is the plain restart scheme above, bit
for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial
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

BOUND_MARGIN = 0.05  # a: quadratic zone at each bound, pycma's (1 + |lb|) / 20 for lb = 0
PERIOD = 2.0 * (1.0 + 2.0 * BOUND_MARGIN)  # of transform() in genotype space, centred on 0.5
MAX_CONDITION = 1e14  # Hansen 2016 B.3 ConditionCov; also the eigenvalue floor max / 1e14
MAX_STD = 1e4  # sigma sqrt(max eig C) beyond thousands of periods is random search: restart


class CMAParams(NamedTuple):
    """Hansen 2016 Table 1 defaults for dimension n and population lambda (Python numbers)."""

    weights: np.ndarray  # (lambda,) best first: positive ones sum to 1, then <= 0 (active CMA)
    mu: int
    mu_eff: float
    c_sigma: float
    d_sigma: float
    c_c: float
    c_1: float
    c_mu: float
    chi_n: float  # E||N(0, I)||
    weight_sum: float  # sum of all weights (c_mu's share of the old C)
    sigma_path: float  # sqrt(c_sigma (2 - c_sigma) mu_eff)
    cov_path: float    # sqrt(c_c (2 - c_c) mu_eff)


class CMAESState(NamedTuple):
    """R restarts of P candidates in D dimensions; every field an array (np.savez per field)."""

    mean: jax.Array                 # (R, D) genotype mean
    sigma: jax.Array                # (R,) step size
    C: jax.Array                    # (R, D, D) covariance, symmetric positive definite
    B: jax.Array                    # (R, D, D) eigenvectors of C (columns)
    d: jax.Array                    # (R, D) square roots of C's (floored) eigenvalues
    p_sigma: jax.Array              # (R, D) conjugate evolution path
    p_c: jax.Array                  # (R, D) evolution path
    genotypes: jax.Array            # (R, P, D) the last ask's genotypes (tell updates with these)
    fresh_mean: jax.Array           # (R, D) genotype mean of a restart, drawn by the last ask
    seeds: jax.Array                # (P, D) seed points in [0, 1]; rows >= seed_count unused
    seed_count: jax.Array           # () int32 S
    generation: jax.Array           # () int32 tells so far
    run_generation: jax.Array       # (R,) int32 generations of each slot's current run
    restart_count: jax.Array        # (R,) int32 restarts of each slot
    run_ref_objective: jax.Array    # (R,) current run's best at its last relative improvement
    run_ref_violation: jax.Array    # (R,)
    run_age: jax.Array              # (R,) int32 generations since that improvement
    best_x: jax.Array               # (R, D) best-ever candidate (feasibility rules)
    best_objective: jax.Array       # (R,)
    best_violation: jax.Array       # (R,)
    best_flight_time: jax.Array     # (R,)
    stall_ref_objective: jax.Array  # (R,) best-ever at its last relative improvement
    stall_ref_violation: jax.Array  # (R,)
    stall_age: jax.Array            # (R,) int32 generations since that improvement
    stall_generations: jax.Array    # () int32 window of the stall criteria
    last_median_feasible: jax.Array  # (R,) median objective of the last generation's feasible ones
    last_feasible_share: jax.Array  # (R,) feasible share of the last generation
    lowest_violation: jax.Array     # (R,) lowest max_violation seen so far
    level: jax.Array                # (R,) int32 k: the slot's lambda is P f^k (IPOP)
    fill: jax.Array                 # (R,) int32 asks accumulated towards the next update
    buffer_genotypes: jax.Array     # (R, Lmax, D) this run-generation's genotypes so far
    buffer_objective: jax.Array     # (R, Lmax) and their fitness
    buffer_violation: jax.Array     # (R, Lmax)


def default_population_size(n_free: int) -> int:
    """Hansen 2016 Table 1: lambda = 4 + floor(3 ln D)."""
    return 4 + int(math.floor(3.0 * math.log(n_free)))


def cma_params(n: int, lam: int) -> CMAParams:
    """Default strategy parameters (Hansen 2016 Table 1, alpha_cov = 2, c_m = 1).

    Args:
        n: dimension D (>= 1).
        lam: population size lambda (>= 2).
    """
    mu = lam // 2
    w = math.log((lam + 1) / 2) - np.log(np.arange(1, lam + 1))
    pos, neg = w[:mu], w[mu:]
    mu_eff = float(pos.sum() ** 2 / (pos ** 2).sum())
    mu_eff_neg = float(neg.sum() ** 2 / max((neg ** 2).sum(), 1e-300))
    c_sigma = (mu_eff + 2) / (n + mu_eff + 5)
    d_sigma = 1 + 2 * max(0.0, math.sqrt((mu_eff - 1) / (n + 1)) - 1) + c_sigma
    c_c = (4 + mu_eff / n) / (n + 4 + 2 * mu_eff / n)
    c_1 = 2 / ((n + 1.3) ** 2 + mu_eff)
    c_mu = min(1 - c_1, 2 * (mu_eff - 2 + 1 / mu_eff) / ((n + 2) ** 2 + mu_eff))
    alpha = min(1 + c_1 / c_mu if c_mu > 0 else math.inf, 1 + 2 * mu_eff_neg / (mu_eff + 2),
                (1 - c_1 - c_mu) / (n * c_mu) if c_mu > 0 else math.inf)
    weights = np.where(w >= 0, w / pos.sum(), alpha * w / max(abs(neg.sum()), 1e-300))
    chi_n = math.sqrt(n) * (1 - 1 / (4 * n) + 1 / (21 * n ** 2))
    return CMAParams(weights, mu, mu_eff, c_sigma, d_sigma, c_c, c_1, c_mu, chi_n,
                     float(weights.sum()), math.sqrt(c_sigma * (2 - c_sigma) * mu_eff),
                     math.sqrt(c_c * (2 - c_c) * mu_eff))


def stacked_params(sizes, dtype) -> CMAParams:
    """:func:`cma_params` of each (dimension, population size) pair in ``sizes``, stacked: every
    field an (L,) array (``weights`` (L, max lambda), zero beyond each lambda; ``mu`` (L,)
    int32), for picking by index inside jitted code."""
    each = [cma_params(n, lam) for n, lam in sizes]
    width = max(lam for _, lam in sizes)
    weights = np.stack([np.pad(p.weights, (0, width - len(p.weights))) for p in each])
    fields = {f: np.asarray([getattr(p, f) for p in each], dtype)
              for f in CMAParams._fields if f not in ("weights", "mu")}
    return CMAParams(weights=weights.astype(dtype), mu=np.asarray([p.mu for p in each], np.int32),
                     **fields)


def level_params(n: int, lams: list[int], dtype) -> CMAParams:
    """:func:`stacked_params` of each population size in ``lams`` at dimension n (IPOP levels)."""
    return stacked_params([(n, lam) for lam in lams], dtype)


def _wrap(x):
    """Shift into the period [0.5 - PERIOD/2, 0.5 + PERIOD/2) (an exact symmetry of transform)."""
    return x - PERIOD * jnp.floor((x - (0.5 - PERIOD / 2)) / PERIOD)


def transform(x: jax.Array) -> jax.Array:
    """Genotype -> point of [0, 1], elementwise (pycma ``BoxConstraintsLinQuadTransformation``).

    Identity on [a, 1 - a], quadratic on [-a, a] and [1 - a, 1 + a] (value and slope continuous,
    the bound reached at -a and 1 + a), mirrored beyond and periodic with PERIOD = 2 (1 + 2a).
    """
    a = BOUND_MARGIN
    x = _wrap(x)
    x = jnp.where(x > 1 + a, 2 * (1 + a) - x, x)
    x = jnp.where(x < -a, -2 * a - x, x)
    y = jnp.where(x < a, (x + a) ** 2 / (4 * a),
                  jnp.where(x > 1 - a, 1 - (x - 1 - a) ** 2 / (4 * a), x))
    return jnp.clip(y, 0.0, 1.0)


def inverse_transform(y: jax.Array) -> jax.Array:
    """A genotype in [-a, 1 + a] whose :func:`transform` is y (y clipped to [0, 1]), elementwise."""
    a = BOUND_MARGIN
    y = jnp.clip(y, 0.0, 1.0)
    return jnp.where(y < a, -a + 2 * jnp.sqrt(a * y),
                     jnp.where(y > 1 - a, 1 + a - 2 * jnp.sqrt(a * (1 - y)), y))


def sample(key, mean, sigma, B, d, n: int) -> jax.Array:
    """n genotypes m + sigma B diag(d) z, z ~ N(0, I) (Hansen 2016 eqs. 38-40), one restart.

    Args:
        mean: (D,); sigma: (); B: (D, D); d: (D,).

    Returns:
        (n, D) genotypes.
    """
    z = jax.random.normal(key, (n, mean.shape[-1]), mean.dtype)
    return mean + sigma * (z * d) @ B.T


def inject(points, mean, sigma, B, d, active=None, n_dim=None) -> jax.Array:
    """Genotypes for external points (S, D) in [0, 1], steps clipped (Hansen 2011 eq. 4).

    ``active`` (D,) bool and ``n_dim``: a distribution over the active coordinates only (the
    multilevel search of :mod:`jaxarrival.search.refine`); the steps are zero elsewhere.
    """
    n = mean.shape[-1] if n_dim is None else n_dim
    y = (inverse_transform(points) - mean) / sigma
    if active is not None:
        y = jnp.where(active, y, 0.0)
    length = jnp.linalg.norm((y @ B) / d, axis=-1)  # ||C^-1/2 y||
    c_y = math.sqrt(n) + 2 * n / (n + 2)
    return mean + sigma * y * jnp.minimum(1.0, c_y / jnp.maximum(length, 1e-30))[:, None]


def eigen(C, eigh=jnp.linalg.eigh):
    """Symmetrise C, eigendecompose it, floor the eigenvalues at max / MAX_CONDITION.

    Returns:
        (C (D, D), B (D, D), d (D,), condition ()); condition is inf if an eigenvalue is <= 0.
    """
    C = 0.5 * (C + C.T)
    ev, B = eigh(C)
    top, low = jnp.max(ev), jnp.min(ev)
    floor = top / MAX_CONDITION
    floored = jnp.maximum(ev, floor)
    C = jnp.where(low < floor, (B * floored) @ B.T, C)
    return C, B, jnp.sqrt(floored), jnp.where(low > 0, top / low, jnp.inf)


def eigen_all(C):
    """:func:`eigen` of each restart's C (R, D, D), one matrix after another.

    The same numbers as ``jax.vmap(eigen)``, but the eigendecompositions run one at a time: on
    the CPU a batched ``eigh`` splits its batch over XLA's intra-op threads and waits for them,
    and with one JAX device per core every device's copy of the (replicated) update does so at
    once: each holds a thread the other's batch waits for, and the search deadlocks. One matrix
    at a time runs in the calling thread.
    """
    sym = 0.5 * (C + jnp.swapaxes(C, -1, -2))
    ev, B = jax.lax.map(jnp.linalg.eigh, sym)
    return jax.vmap(lambda c, e, b: eigen(c, eigh=lambda _: (e, b)))(C, ev, B)


def update(params: CMAParams, mean, sigma, C, B, d, p_sigma, p_c, run_generation, genotypes,
           order, mu: Optional[int] = None, valid=None, n_dim=None):
    """One CMA-ES update of one restart (Hansen 2016 eqs. 41-47, c_m = 1).

    Args:
        params: :func:`cma_params` (Python numbers), or one row of :func:`level_params`.
        mu: static number of leading ranks that may carry positive weight (default params.mu);
            ranks beyond a row's own mu have weight <= 0 and count only in the covariance.
        valid: (P,) bool, optional: which rows of ``genotypes`` are samples (the rest have
            weight 0 and are ranked last by ``order``).
        n_dim: the dimension the distribution lives in (default D, the arrays' width; the
            multilevel search of :mod:`jaxarrival.search.refine` passes its level's, with the
            coordinates beyond it held at zero).
        mean, p_sigma, p_c: (D,); sigma: (); C, B: (D, D); d: (D,) (B diag(d)^2 B^T = C).
        run_generation: () int, generations of the run before this one (h_sigma's g).
        genotypes: (P, D) the sampled genotypes; order: (P,) their ranking, best first.

    Returns:
        (mean, sigma, C, p_sigma, p_c), C not yet symmetrised nor decomposed (:func:`eigen`).
    """
    n = mean.shape[-1] if n_dim is None else n_dim
    mu = params.mu if mu is None else mu
    cs, cc, c1, cmu = params.c_sigma, params.c_c, params.c_1, params.c_mu
    w = jnp.asarray(params.weights, mean.dtype)
    y = (genotypes[order] - mean) / sigma
    if valid is not None:
        y = jnp.where(valid[order][:, None], y, 0.0)
    y_w = jnp.maximum(w, 0.0)[:mu] @ y[:mu]
    whiten = lambda v: ((v @ B) / d) @ B.T  # C^-1/2 v (rows)
    mean = mean + sigma * y_w
    p_sigma = (1 - cs) * p_sigma + params.sigma_path * whiten(y_w)
    norm = jnp.linalg.norm(p_sigma)
    sigma = sigma * jnp.exp(jnp.minimum(1.0, cs / params.d_sigma * (norm / params.chi_n - 1)))
    g = run_generation.astype(mean.dtype)
    h = norm / jnp.sqrt(1 - (1 - cs) ** (2 * (g + 1))) < (1.4 + 2 / (n + 1)) * params.chi_n
    h = h.astype(mean.dtype)
    p_c = (1 - cc) * p_c + h * params.cov_path * y_w
    w_circ = jnp.where(w >= 0, w, w * n / jnp.maximum(jnp.sum(((y @ B) / d) ** 2, -1), 1e-30))
    delta = (1 - h) * cc * (2 - cc)
    C = ((1 + c1 * delta - c1 - cmu * params.weight_sum) * C
         + c1 * jnp.outer(p_c, p_c) + cmu * (y.T * w_circ) @ y)
    return mean, sigma, C, p_sigma, p_c


def no_effect(mean, sigma, C, B, d) -> jax.Array:
    """Hansen 2016 B.3 NoEffectCoord / NoEffectAxis: 0.2 sigma sqrt(C_ii) on a coordinate or
    0.1 sigma d_i b_i along a principal axis leaves the mean unchanged (float resolution)."""
    coord = jnp.any(mean + 0.2 * sigma * jnp.sqrt(jnp.diagonal(C)) == mean)
    axis = jnp.any(jnp.all(mean[:, None] + 0.1 * sigma * B * d == mean[:, None], axis=0))
    return coord | axis


def improved(obj, viol, ref_obj, ref_viol, rel, tol: float = FEASIBILITY_TOLERANCE):
    """Whether (obj, viol) beats the reference by the feasibility rules by a relative margin rel."""
    obj, viol, ref_obj, ref_viol = clean(obj), clean(viol), clean(ref_obj), clean(ref_viol)
    beats = lambda a, b: jnp.where(jnp.isfinite(b), a < b - rel * jnp.abs(b), a < b)
    ok, ref_ok = viol <= tol, ref_viol <= tol
    return ((ok & ~ref_ok) | (ok & ref_ok & beats(obj, ref_obj))
            | (~ok & ~ref_ok & beats(viol, ref_viol)))


def best(state: CMAESState) -> Elite:
    """Each slot's best-ever candidate (feasibility rules)."""
    return Elite(state.best_x, state.best_objective, state.best_violation, state.best_flight_time)


def metrics(state: CMAESState, tol: float = FEASIBILITY_TOLERANCE) -> Metrics:
    """Per-slot progress figures after the last tell."""
    feasible = jnp.where(state.best_violation <= tol, state.best_objective, jnp.inf)
    return Metrics(best_feasible=feasible, median_feasible=state.last_median_feasible,
                   feasible_share=state.last_feasible_share, best_violation=state.lowest_violation)


def stalled(state: CMAESState) -> jax.Array:
    """(R,) bool: the slot's best-ever has not improved (relative tol_fun) for stall_generations."""
    return state.stall_age >= state.stall_generations


def _median_feasible(obj, ok):
    """(R,) median of obj over ok along the last axis; inf where none is ok."""
    srt = jnp.sort(jnp.where(ok, obj, jnp.inf), axis=-1)
    n_ok = jnp.sum(ok, axis=-1)
    pick = lambda i: jnp.take_along_axis(srt, jnp.maximum(i, 0)[:, None], axis=-1)[:, 0]
    return jnp.where(n_ok > 0, 0.5 * (pick((n_ok - 1) // 2) + pick(n_ok // 2)), jnp.inf)


def _fresh(mean, sigma0) -> dict:
    """A new run's distribution around (R, D) means: sigma0, C = B = I, d = 1, zero paths."""
    (R, D), zero = mean.shape, jnp.zeros_like(mean)
    eye = jnp.broadcast_to(jnp.eye(D, dtype=mean.dtype), (R, D, D))
    return dict(mean=mean, sigma=jnp.full(mean.shape[:1], sigma0, mean.dtype), C=eye, B=eye,
                d=jnp.ones_like(mean), p_sigma=zero, p_c=zero)


def _where(mask, a, b):
    """jnp.where with an (R,) mask over arrays (R, ...)."""
    return jnp.where(mask.reshape(mask.shape + (1,) * (a.ndim - 1)), a, b)


def make_cmaes(*, restarts: int, population_size: int, n_free: int, sigma0: float = 0.25,
               mean_low: float = 0.2, mean_high: float = 0.8, tol: float = FEASIBILITY_TOLERANCE,
               stall_generations: Optional[int] = None, tol_fun: Optional[float] = None,
               tol_x: Optional[float] = None, restart_in_place: bool = True,
               population_growth: int = 1, max_population_size: Optional[int] = None,
               dtype=jnp.float32) -> Strategy:
    """Build the CMA-ES strategy (pure, jit/vmap/scan-safe functions; see the module docstring).

    Args:
        restarts, population_size, n_free: R, P (>= 2), D (static).
        sigma0: initial step size in normalised units.
        mean_low, mean_high: each run's initial mean is uniform in [mean_low, mean_high]^D.
        tol: feasibility tolerance on max_violation.
        stall_generations: window of the stall criteria (default 10 + ceil(30 D / P), TolHistFun).
        tol_fun: relative improvement that resets a stall count (default max(1e-12, 10 eps)).
        tol_x: restart when sigma sqrt(max eig C) < tol_x (default max(1e-12, 10 eps)).
        restart_in_place: restart stopped slots inside tell; if False a non-finite update is
            rejected (the slot keeps its distribution) and the caller decides on restarts.
        population_growth: IPOP factor f (integer >= 1; 1: every run keeps lambda = P).
        max_population_size: largest lambda of a slot (default P f^3); a slot at the cap
            restarts at the cap.
        dtype: floating dtype of the state and candidates.

    Returns:
        :class:`Strategy`; ``ask`` must precede each ``tell`` (tell updates with ask's genotypes).
    """
    R, P, D = int(restarts), int(population_size), int(n_free)
    for name, value, low in (("restarts", R, 1), ("population_size", P, 2), ("n_free", D, 1)):
        if value < low:
            raise ValueError(f"optimizer.{name}: must be at least {low}, got {value!r}")
    if not (0.0 <= mean_low <= mean_high <= 1.0) or not sigma0 > 0:
        raise ValueError(f"optimizer: need 0 <= mean_low <= mean_high <= 1 and sigma0 > 0, got "
                         f"{mean_low!r}, {mean_high!r}, {sigma0!r}")
    eps = 10 * float(jnp.finfo(dtype).eps)
    tol_fun = max(1e-12, eps) if tol_fun is None else float(tol_fun)
    tol_x = max(1e-12, eps) if tol_x is None else float(tol_x)
    stall_n = 10 + math.ceil(30 * D / P) if stall_generations is None else int(stall_generations)
    params = cma_params(D, P)
    f = int(population_growth)
    if f < 1 or f != population_growth:
        raise ValueError(f"optimizer.population_growth: must be an integer >= 1, got "
                         f"{population_growth!r}")
    cap = P * f ** 3 if max_population_size is None else int(max_population_size)
    if f > 1 and cap < P:
        raise ValueError(f"optimizer.max_population_size: must be at least population_size "
                         f"{P}, got {max_population_size!r}")
    lams = [P] if f == 1 else [P * f ** k for k in range(1 + int(math.log(cap / P, f) + 1e-9))]
    L, width = len(lams), lams[-1]
    chunks = np.asarray([lam // P for lam in lams], np.int32)          # (L,) asks per update
    run_stall = np.asarray([10 + math.ceil(30 * D / lam) if stall_generations is None
                            else int(stall_generations) for lam in lams], np.int32)
    stacked = level_params(D, lams, dtype) if L > 1 else None

    def fresh(key):  # (R, D) genotype means uniform in [mean_low, mean_high]^D
        return inverse_transform(jax.random.uniform(key, (R, D), dtype, mean_low, mean_high))

    def init(key, seeds=None) -> CMAESState:
        """Fresh state; ``seeds`` (S, D), S <= P, are generation 0's first candidates."""
        k_mean, k_fresh = jax.random.split(key)
        mean = fresh(k_mean)
        stored = jnp.zeros((P, D), dtype)
        if seeds is not None:
            seeds = jnp.atleast_2d(jnp.asarray(seeds, dtype))
            if seeds.ndim != 2 or seeds.shape[1] != D or seeds.shape[0] > P:
                raise ValueError(f"seeds: expected shape (S, {D}) with S <= {P}, got {seeds.shape}")
            stored = stored.at[: seeds.shape[0]].set(jnp.clip(seeds, 0.0, 1.0))
        zero, inf = jnp.zeros((R,), jnp.int32), jnp.full((R,), jnp.inf, dtype)
        return CMAESState(
            **_fresh(mean, sigma0), genotypes=jnp.broadcast_to(mean[:, None], (R, P, D)),
            fresh_mean=fresh(k_fresh), seeds=stored,
            seed_count=jnp.asarray(0 if seeds is None else seeds.shape[0], jnp.int32),
            generation=jnp.zeros((), jnp.int32), run_generation=zero, restart_count=zero,
            run_ref_objective=inf, run_ref_violation=inf, run_age=zero, best_x=transform(mean),
            best_objective=inf, best_violation=inf, best_flight_time=inf, stall_ref_objective=inf,
            stall_ref_violation=inf, stall_age=zero,
            stall_generations=jnp.asarray(stall_n, jnp.int32), last_median_feasible=inf,
            last_feasible_share=jnp.zeros((R,), dtype), lowest_violation=inf, level=zero,
            fill=zero, buffer_genotypes=jnp.broadcast_to(mean[:, None], (R, width, D)),
            buffer_objective=jnp.full((R, width), jnp.inf, dtype),
            buffer_violation=jnp.full((R, width), jnp.inf, dtype))

    def ask(key, state: CMAESState):
        """(R, P, D) candidates in [0, 1]; stores their genotypes and the restart material."""
        k_sample, k_fresh = jax.random.split(key)
        dist = (state.mean, state.sigma, state.B, state.d)
        geno = jax.vmap(partial(sample, n=P))(jax.random.split(k_sample, R), *dist)
        seeded = jax.vmap(inject, (None, 0, 0, 0, 0))(state.seeds, *dist)
        use = ((state.generation == 0) & (jnp.arange(P) < state.seed_count))[None, :, None]
        cand = jnp.where(use, state.seeds[None], transform(geno))
        geno = jnp.where(use, seeded, geno)
        return cand, state._replace(genotypes=geno, fresh_mean=fresh(k_fresh))

    def tell(state: CMAESState, candidates, fitness: Fitness) -> CMAESState:
        """Rank (feasibility rules), update each slot, track bests and stalls, restart stopped."""
        obj, viol, ft = (clean(jnp.asarray(a, dtype)) for a in fitness)
        order = ranking(obj, viol, tol)
        dist = (state.mean, state.sigma, state.C, state.B, state.d, state.p_sigma, state.p_c,
                state.run_generation)
        if L == 1:  # every tell is an update with lambda = P (the plain restart scheme)
            buffers = {}
            due = jnp.ones((R,), bool)
            run_order, run_obj_all, run_viol_all = order, obj, viol
            mean, sigma, C, p_sigma, p_c = jax.vmap(partial(update, params))(
                *dist, state.genotypes, order)
            stall_window = state.stall_generations
        else:  # IPOP: accumulate f^k asks, then update with lambda_k's parameters
            start = state.fill * P
            put = jax.vmap(lambda buf, rows, i: jax.lax.dynamic_update_slice_in_dim(buf, rows, i, 0))
            g_buf = put(state.buffer_genotypes, state.genotypes, start)
            o_buf = put(state.buffer_objective, obj, start)
            v_buf = put(state.buffer_violation, viol, start)
            size = jnp.asarray(chunks)[state.level] * P                       # (R,) lambda_k
            valid = jnp.arange(width)[None, :] < size[:, None]                # (R, Lmax)
            due = state.fill + 1 >= jnp.asarray(chunks)[state.level]
            run_order = ranking(jnp.where(valid, o_buf, jnp.inf), jnp.where(valid, v_buf, jnp.inf),
                                tol)
            last = jnp.take_along_axis(~valid, run_order, axis=-1)             # padding last
            run_order = jnp.take_along_axis(run_order, jnp.argsort(last, axis=-1, stable=True), -1)
            run_obj_all, run_viol_all = o_buf, v_buf
            slot_params = jax.tree.map(lambda a: jnp.asarray(a)[state.level], stacked)
            mean, sigma, C, p_sigma, p_c = jax.vmap(
                lambda p, *a: update(p, *a[:-1], mu=width // 2, valid=a[-1]))(
                slot_params, *dist, g_buf, run_order, valid)
            buffers = dict(fill=jnp.where(due, 0, state.fill + 1), buffer_genotypes=g_buf,
                           buffer_objective=jnp.where(due[:, None], jnp.inf, o_buf),
                           buffer_violation=jnp.where(due[:, None], jnp.inf, v_buf))
            stall_window = jnp.asarray(run_stall)[state.level]
        C, B, d, cond = eigen_all(C)
        new = dict(mean=_wrap(mean), sigma=sigma, C=C, B=B, d=d, p_sigma=p_sigma, p_c=p_c)
        finite = (sigma > 0) & jnp.all(jnp.stack(
            [jnp.all(jnp.isfinite(a).reshape(R, -1), -1) for a in new.values()]), 0)
        keep = finite & due
        new = {k: _where(keep, a, getattr(state, k)) for k, a in new.items()}  # never NaN

        pick = lambda a: jnp.take_along_axis(a, order[:, :1], axis=-1)[:, 0]
        g_obj, g_viol, g_ft = pick(obj), pick(viol), pick(ft)
        g_x = jnp.take_along_axis(jnp.asarray(candidates, dtype), order[:, :1, None], axis=1)[:, 0]
        better = compare(g_obj, g_viol, state.best_objective, state.best_violation, tol)
        # the run's generation best (over its lambda_k samples) against the run's reference
        r_obj = jnp.take_along_axis(run_obj_all, run_order[:, :1], axis=-1)[:, 0]
        r_viol = jnp.take_along_axis(run_viol_all, run_order[:, :1], axis=-1)[:, 0]
        run_up = improved(r_obj, r_viol, state.run_ref_objective, state.run_ref_violation,
                          tol_fun, tol) & due
        stall_up = improved(g_obj, g_viol, state.stall_ref_objective, state.stall_ref_violation,
                            tol_fun, tol)
        run_age = jnp.where(run_up, 0, state.run_age + due.astype(jnp.int32))
        run_obj = jnp.where(run_up, r_obj, state.run_ref_objective)
        run_viol = jnp.where(run_up, r_viol, state.run_ref_violation)
        max_std = new["sigma"] * jnp.max(new["d"], axis=-1)
        stop = due & ((max_std < tol_x) | (max_std > MAX_STD) | (cond > MAX_CONDITION) | ~finite
                      | (run_age >= stall_window)
                      | jax.vmap(no_effect)(*(new[k] for k in ("mean", "sigma", "C", "B", "d"))))
        restart = stop & restart_in_place
        reset = _fresh(state.fresh_mean, sigma0)
        ok = viol <= tol
        if L > 1:
            buffers["level"] = jnp.where(restart, jnp.minimum(state.level + 1, L - 1), state.level)
            buffers["fill"] = jnp.where(restart, 0, buffers["fill"])
        return state._replace(
            **{k: _where(restart, reset[k], a) for k, a in new.items()}, **buffers,
            generation=state.generation + 1,
            run_generation=jnp.where(restart, 0, state.run_generation + due.astype(jnp.int32)),
            restart_count=state.restart_count + restart.astype(jnp.int32),
            run_ref_objective=jnp.where(restart, jnp.inf, run_obj),
            run_ref_violation=jnp.where(restart, jnp.inf, run_viol),
            run_age=jnp.where(restart, 0, run_age),
            best_x=_where(better, g_x, state.best_x),
            best_objective=jnp.where(better, g_obj, state.best_objective),
            best_violation=jnp.where(better, g_viol, state.best_violation),
            best_flight_time=jnp.where(better, g_ft, state.best_flight_time),
            stall_ref_objective=jnp.where(stall_up, g_obj, state.stall_ref_objective),
            stall_ref_violation=jnp.where(stall_up, g_viol, state.stall_ref_violation),
            stall_age=jnp.where(stall_up, 0, state.stall_age + 1),
            last_median_feasible=_median_feasible(obj, ok),
            last_feasible_share=jnp.mean(ok.astype(dtype), axis=-1),
            lowest_violation=jnp.minimum(state.lowest_violation, jnp.min(viol, axis=-1)))

    return Strategy(name="cmaes", init=init, ask=ask, tell=tell, best=best,
                    metrics=partial(metrics, tol=tol), restarts=R, population_size=P, n_free=D,
                    state_type=CMAESState, feasibility_tol=float(tol))


STATE_TYPE = CMAESState


def from_config(opt, n_free: int, tol: float) -> Strategy:
    """The CMA-ES of an ``optimizer=cmaes`` config (:class:`jaxarrival.config.CMAESOptimizerCfg`)."""
    return make_cmaes(restarts=opt.restarts, population_size=opt.population_size, n_free=n_free,
                      sigma0=opt.sigma0, mean_low=opt.mean_low, mean_high=opt.mean_high, tol=tol,
                      stall_generations=opt.restart_stall_generations, tol_fun=opt.tol_fun,
                      tol_x=opt.tol_x, restart_in_place=opt.restart_in_place,
                      population_growth=opt.population_growth,
                      max_population_size=opt.max_population_size)


# --------------------------------------------------------------------------------------------
# Settings: conf/optimizer/cmaes.yaml


@dataclass
class CMAESOptimizerCfg(OptimizerCfg):
    """conf/optimizer/cmaes.yaml: CMA-ES with restarts (:mod:`jaxarrival.search.cmaes`)."""

    strategy: str = "cmaes"
    sigma0: float = 0.25
    mean_low: float = 0.2
    mean_high: float = 0.8
    restart_in_place: bool = True
    restart_stall_generations: Optional[int] = None  # None: 10 + ceil(30 D / P) (Hansen's TolHistFun)
    tol_fun: Optional[float] = None   # None: 10 float32 eps (relative)
    tol_x: Optional[float] = None     # None: 10 float32 eps
    population_growth: int = 1        # IPOP: lambda times this at each restart (1: off)
    max_population_size: Optional[int] = None  # None: population_size * growth^3


def check_cmaes(opt: CMAESOptimizerCfg, cfg=None) -> None:
    """Value checks of ``optimizer=cmaes`` (one-line InputError naming the setting)."""
    require(is_finite_number(opt.sigma0) and 0.0 < opt.sigma0 <= 1.0, "optimizer.sigma0", opt.sigma0,
            "must be in (0, 1] (the normalised box)")
    require(is_finite_number(opt.mean_low) and is_finite_number(opt.mean_high)
            and 0.0 <= opt.mean_low < opt.mean_high <= 1.0, "optimizer.mean_high", opt.mean_high,
            f"must satisfy 0 <= mean_low ({opt.mean_low}) < mean_high <= 1")
    require(opt.restart_stall_generations is None or opt.restart_stall_generations >= 1,
            "optimizer.restart_stall_generations", opt.restart_stall_generations,
            "must be at least 1 (or null: Hansen's default)")
    for key in ("tol_fun", "tol_x"):
        v = getattr(opt, key)
        require(v is None or (is_finite_number(v) and v >= 0.0), f"optimizer.{key}", v,
               "must be >= 0 (or null: the default)")
    require(opt.population_growth >= 1, "optimizer.population_growth", opt.population_growth,
            "must be an integer >= 1 (1: no IPOP growth)")
    require(opt.max_population_size is None or opt.max_population_size >= opt.population_size,
            "optimizer.max_population_size", opt.max_population_size,
            f"must be at least optimizer.population_size ({opt.population_size}) or null")


register_kind("optimizer", "cmaes", CMAESOptimizerCfg, check=check_cmaes, build=from_config)


def started_at(strategy: Strategy, point) -> Strategy:
    """The CMA-ES ``strategy`` with every slot's first mean at ``point`` (D,) in [0, 1]: a search
    that refines a known design (a night's later rounds, :mod:`jaxarrival.traffic.design`).
    Restarts in place draw fresh means as before."""
    genotype = inverse_transform(jnp.asarray(point, jnp.float32))

    def init(key, seeds=None):
        state = strategy.init(key, seeds)
        mean = jnp.broadcast_to(genotype.astype(state.mean.dtype), state.mean.shape)
        return state._replace(mean=mean, genotypes=jnp.broadcast_to(mean[:, None], state.genotypes.shape))

    return strategy._replace(init=init)
