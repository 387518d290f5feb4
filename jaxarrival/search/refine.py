"""Multilevel CMA-ES: the search refines the route's polynomial order as it goes (issue 22).

A Bernstein curve of order n is exactly a curve of order n + 1 (degree elevation,
:func:`jaxarrival.model.bernstein.elevation_matrix`), so the routes of order n are a linear
subspace of those of every higher order. The search starts at a coarse order, where CMA-ES finds
the map's corridors in few dimensions, and refines: at each level the slots' best routes are
elevated, exactly, into the next order and CMA-ES goes on there from them with a smaller step.
The answer is the best route of any order up to ``parameterization.order`` (the finest level);
the result states the value reached at every level and the order at which the best was found.

Shapes. Every level lives in the arrays of the finest one: the distribution of level l is over
its own D_l = 3 (n_l - 1) normalised control points (the first D_l coordinates; the others are
held at zero: mean, paths and samples; the covariance is the identity there), and the
candidates the strategy returns are always in the finest order's normalised space, x = A_l z +
b_l (:class:`LevelSpace`), so that one compiled evaluator of the finest order serves every
level, and state, checkpoints and the driver's fused loop have one shape throughout. Each
level's CMA-ES has its own dimension's parameters (Hansen 2016 Table 1 for D_l, chosen by index
in the jitted update); the update is :func:`jaxarrival.search.cmaes.update` with the level's
dimension. Bounds are handled as in :mod:`jaxarrival.search.cmaes` (pycma's BoundTransform on
each level's normalised box).

Schedule. The driver gives the budget in generations (:func:`set_budget`, from the stop rule's
evaluations or generations, and for a time budget re-estimated after every chunk from the speed
measured); level l ends when the search reaches ``shares[0] + ... + shares[l]`` of it, or sooner
when every slot has converged (stopped by one of Hansen's criteria) at least once in the level;
what a level leaves unspent goes to the next. The last level runs to the end of the budget.

Restarts. At the first level a converged slot restarts from a random mean (``sigma0``), as in
:mod:`jaxarrival.search.cmaes`, so that the slots cover the map's corridors. At a later level a
converged slot restarts around the best route found so far (``sigma_refine``). When a level
ends, a slot whose best is within ``keep_within`` (relative) of the overall best goes on from its
own route, the others from the overall best: distinct corridors survive as long as they are
competitive, and no budget is spent refining a clearly worse one.

A last level of its own slots (``last_restarts`` R' and ``last_population_size`` P', an
arrival's default one slot of 32): the last level refines the R' best routes, each in one slot
of lambda P', and a generation (still R P evaluations, so the budget and its shares count as
at every level) is R P / (R' P') CMA-ES iterations of those slots one after the other
(:attr:`jaxarrival.search.base.Strategy.shapes`; the driver runs them in one inner scan). The
other slots keep what they found. At order 12 CMA-ES needs many steps to learn the shape of the
optimum's valley; eight slots refining the same route side by side each take an eighth of them.
On the last level's evaluator the driver uses ask and tell of those slots alone
(:attr:`jaxarrival.search.base.Strategy.on_evaluator`), so that the others cost nothing.

Inherited shape (``inherit_shape``, a departure's default 0.8). Without it a later level's runs,
and their restarts, begin with the identity covariance and learn the valley's shape afresh, a
thousand iterations or more at order 12; a run on its limits stalls for 41 iterations now and
then (the restart window) and restarts, and so learns it again and again. With it they begin
with the learned shape, elevated exactly into the new order (the covariance of x' = A x is
A C A^T), mixed with the identity so that the directions the new order adds have variance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial
from typing import Callable, NamedTuple, Optional

import jax
import jax.numpy as jnp
import numpy as np

from jaxarrival.config.schemas import OptimizerCfg
from jaxarrival.errors import InputError, require
from jaxarrival.model.bernstein import elevation_matrix
from jaxarrival.model.feasibility import FEASIBILITY_TOLERANCE, clean, compare, ranking
from jaxarrival.parsing import is_finite_number
from jaxarrival.registry import register_kind
from jaxarrival.search.base import Fitness, Strategy
from jaxarrival.search.cmaes import (
    MAX_CONDITION,
    MAX_STD,
    CMAParams,
    _fresh,
    _median_feasible,
    _where,
    _wrap,
    best,
    eigen_all,
    improved,
    inject,
    inverse_transform,
    metrics,
    no_effect,
    sample,
    stacked_params,
    transform,
    update,
)

NEVER = 2 ** 30  # a budget no run reaches (before the driver sets one)


class LevelSpace(NamedTuple):
    """The levels' orders and the exact linear maps between their normalised spaces (NumPy).

    Normalised coordinates are coordinate-major, [x_1..x_{n-1}, y_1..y_{n-1}, h_1..h_{n-1}],
    P = lo + (hi - lo) z per coordinate (``parameterization.box``), the end points fixed.
    """

    orders: tuple          # (L,) ascending; the last is the finest order N
    dims: tuple            # (L,) D_l = 3 (n_l - 1)
    to_top: np.ndarray     # (L, D, D): x = to_top[l] @ z + top_offset[l], zero beyond column D_l
    top_offset: np.ndarray  # (L, D)
    up: np.ndarray         # (max(L-1, 1), D, D): z_{l+1} = up[l] @ z_l + up_offset[l]
    up_offset: np.ndarray  # (max(L-1, 1), D)


def normalised_elevation(n: int, m: int, ends_m: np.ndarray, lo: np.ndarray,
                         hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The exact affine map of degree elevation n -> m between normalised free control points.

    Args:
        n, m: orders, 2 <= n <= m.
        ends_m: (3, 2) the fixed first and last control points, metres.
        lo, hi: (3,) the search box per coordinate, metres.

    Returns:
        (A (3(m-1), 3(n-1)), b (3(m-1),)) float64: z_m = A z_n + b, block-diagonal over x, y, h.
        Rows of the elevation matrix sum to one, so b is the end points' share, normalised.
    """
    E = elevation_matrix(n, m)[1:-1]  # (m-1, n+1): interior points of order m
    dn, dm = n - 1, m - 1
    A = np.zeros((3 * dm, 3 * dn))
    b = np.zeros(3 * dm)
    for c in range(3):
        w = hi[c] - lo[c]
        A[c * dm:(c + 1) * dm, c * dn:(c + 1) * dn] = E[:, 1:-1]
        b[c * dm:(c + 1) * dm] = (E[:, 0] * (ends_m[c, 0] - lo[c]) + E[:, -1] * (ends_m[c, 1] - lo[c])) / w
    return A, b


def level_space(orders, ends_m: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> LevelSpace:
    """The :class:`LevelSpace` of ascending ``orders`` for the scenario's end points and box."""
    orders = tuple(int(o) for o in orders)
    if not orders or any(b <= a for a, b in zip(orders, orders[1:])) or orders[0] < 2:
        raise InputError(f"optimizer: refinement orders must ascend from at least 2, got {list(orders)}")
    ends_m, lo, hi = (np.asarray(a, np.float64) for a in (ends_m, lo, hi))
    dims = tuple(3 * (o - 1) for o in orders)
    D, L = dims[-1], len(orders)
    to_top, top_off = np.zeros((L, D, D)), np.zeros((L, D))
    up, up_off = np.zeros((max(L - 1, 1), D, D)), np.zeros((max(L - 1, 1), D))
    for l, o in enumerate(orders):
        A, b = normalised_elevation(o, orders[-1], ends_m, lo, hi)
        to_top[l, :, :dims[l]], top_off[l] = A, b
        if l + 1 < L:
            A, b = normalised_elevation(o, orders[l + 1], ends_m, lo, hi)
            up[l, :dims[l + 1], :dims[l]], up_off[l, :dims[l + 1]] = A, b
    return LevelSpace(orders, dims, to_top, top_off, up, up_off)


class RefineState(NamedTuple):
    """R slots of P candidates; level arrays in the finest order's dimension D."""

    mean: jax.Array                 # (R, D) genotype mean of the level's coordinates (0 beyond)
    sigma: jax.Array                # (R,)
    C: jax.Array                    # (R, D, D) identity beyond the level's coordinates
    B: jax.Array                    # (R, D, D)
    d: jax.Array                    # (R, D)
    p_sigma: jax.Array              # (R, D)
    p_c: jax.Array                  # (R, D)
    genotypes: jax.Array            # (R, P, D) the last ask's genotypes
    fresh_mean: jax.Array           # (R, D) a first-level restart's genotype mean (last ask's draw)
    seeds: jax.Array                # (P, D) seed points of the finest order, in [0, 1]
    seed_points: jax.Array          # (P, D) the same reduced to the first level (least squares)
    seed_count: jax.Array           # () int32
    generation: jax.Array           # () int32 tells so far
    budget: jax.Array               # () int32 generations the schedule spans (set_budget)
    level: jax.Array                # () int32 index of the level being searched
    level_end: jax.Array            # (L,) int32 generation at which each level ended (-1: not yet)
    level_converged: jax.Array      # (L,) bool: the level ended because every slot converged
    level_best_x: jax.Array         # (L, D) the best route after each level (finest order)
    level_best_objective: jax.Array  # (L,)
    level_best_violation: jax.Array  # (L,)
    slot_converged: jax.Array       # (R,) bool: the slot converged at least once in this level
    run_generation: jax.Array       # (R,) int32
    restart_count: jax.Array        # (R,) int32
    run_ref_objective: jax.Array    # (R,)
    run_ref_violation: jax.Array    # (R,)
    run_age: jax.Array              # (R,) int32
    best_z: jax.Array               # (R, D) each slot's best in the current level's coordinates
    best_x: jax.Array               # (R, D) and in the finest order's
    best_level: jax.Array           # (R,) int32 the level at which it was found
    best_objective: jax.Array       # (R,)
    best_violation: jax.Array       # (R,)
    best_flight_time: jax.Array     # (R,)
    last_median_feasible: jax.Array  # (R,)
    last_feasible_share: jax.Array  # (R,)
    lowest_violation: jax.Array     # (R,)
    sub_round: jax.Array            # () int32 CMA-ES iterations of this generation told so far
    #                                 (a last level of fewer slots runs several per generation)


SLOT_FIELDS = ("mean", "sigma", "C", "B", "d", "p_sigma", "p_c", "slot_converged", "run_generation",
               "restart_count", "run_ref_objective", "run_ref_violation", "run_age", "best_z",
               "best_x", "best_level", "best_objective", "best_violation", "best_flight_time",
               "last_median_feasible", "last_feasible_share", "lowest_violation")
"""The fields of :class:`RefineState` with one row per slot (R, ...)."""


def set_budget(state: RefineState, generations) -> RefineState:
    """The state with the schedule spanning ``generations`` tells in all (from the stop rule)."""
    return state._replace(budget=jnp.asarray(generations, jnp.int32))


def stage_text(state, orders) -> str:
    """The progress line's stage: ``order 8 (level 2/4)``."""
    lvl = int(np.asarray(state.level))
    return f"order {orders[lvl]} (level {lvl + 1}/{len(orders)})"


class Levels(NamedTuple):
    """What a finished multilevel search reports per level (see :func:`levels_of`)."""

    points: np.ndarray  # (L', D) the best route after each level reached (finest order's box)
    summary: Callable   # (float64 finalists of those points, the best finalist's slot,
    #                     the level whose route is reported instead, or None) -> dict
    objectives: np.ndarray = None  # (L',) float32 search value of each level's best (its fidelity's)
    mixed: bool = False  # the levels were scored at more than one fidelity (coarse levels)


def levels_of(state, orders, per_generation: int, mixed: bool = False,
              nodes: Optional[tuple] = None, shapes: Optional[tuple] = None) -> Levels:
    """The levels a search reached, their best routes, and the summary result.json records.

    Args:
        state: the final :class:`RefineState` (NumPy or device arrays).
        orders: the levels' orders.
        per_generation: evaluations per generation (R P).
        mixed: the levels were scored at more than one fidelity (``optimizer.coarse_nodes``):
            the finaliser then reports a level's best route where, in float64, it beats every
            slot's (a slot can lose its start where the fidelity changes).
        nodes: (L,) the nodes each level's search scored the noise on (None: not recorded).
        shapes: (L,) (slots, lambda, CMA-ES iterations a generation) of each level (None: not
            recorded).
    """
    lvl = int(np.asarray(state.level))
    ends = np.asarray(state.level_end)
    gen = int(np.asarray(state.generation))
    budget = int(np.asarray(state.budget))
    points = np.asarray(state.level_best_x, np.float64)[:lvl + 1]
    obj32 = np.asarray(state.level_best_objective, np.float64)
    best_level = np.asarray(state.best_level)

    def summary(finalists: list, best_slot: int, from_level: Optional[int] = None) -> dict:
        rows, start = [], 0
        for l in range(lvl + 1):
            end = int(ends[l]) if l < lvl else gen
            f = finalists[l]
            rows.append({
                "order": int(orders[l]),
                "generations": end - start, "evaluations": (end - start) * per_generation,
                "ended": ("the end of the search" if l == lvl else
                          "converged" if bool(np.asarray(state.level_converged)[l]) else "its budget share"),
                "awakenings": f["awakenings"], "feasible": f["feasible"],
                "max_violation": f["max_violation"], "flight_time_s": f["flight_time_s"],
                "search_awakenings_float32": float(obj32[l]),
            })
            if nodes is not None:
                rows[-1]["search_nodes"] = int(nodes[l])
            if shapes is not None:
                slots, lam, rounds = (int(v) for v in shapes[l])
                rows[-1].update(slots=slots, population_size=lam,
                                iterations=(end - start) * rounds)
            start = end
        if lvl == len(orders) - 1:
            why = f"reached the finest order, {orders[-1]} (optimizer.max_order)"
        elif budget < 2 ** 30 and gen >= budget:
            why = (f"the budget ended at order {orders[lvl]} (level {lvl + 1} of {len(orders)}): "
                   f"give more evaluations or time to reach order {orders[-1]}")
        else:
            why = f"the search stopped at order {orders[lvl]} (level {lvl + 1} of {len(orders)})"
        feasible = [r for r in rows if r["feasible"]]
        out = {
            "orders": [int(o) for o in orders],
            "winning_order": int(orders[from_level if from_level is not None
                                        else int(best_level[best_slot])]),
            "levels": rows,
            "stopped_refining": why,
            "best_by_level": [r["awakenings"] if r["feasible"] else None for r in rows],
            "gain_over_first_level": (
                (feasible[0]["awakenings"] - feasible[-1]["awakenings"]) / feasible[0]["awakenings"]
                if len(feasible) >= 2 and feasible[0]["awakenings"] > 0 else 0.0),
        }
        if from_level is not None:  # a level's best beat every slot's (levels of two fidelities)
            out["reported_from_level"] = int(orders[from_level])
        return out

    return Levels(points=points, summary=summary, objectives=obj32[:lvl + 1], mixed=bool(mixed))


def make_refine(*, space: LevelSpace, restarts: int, population_size: int,
                shares, sigma0: float = 0.25, sigma_refine: float = 0.05,
                sigma_ratio: float = 1.0,
                keep_within: float = 0.02, share: bool = True,
                mean_low: float = 0.2, mean_high: float = 0.8,
                starts=None, start_sigma: float = 0.1,
                tol: float = FEASIBILITY_TOLERANCE, tol_fun: Optional[float] = None,
                tol_x: Optional[float] = None, fidelity=None,
                last_restarts: Optional[int] = None, last_population_size: Optional[int] = None,
                give_up: Optional[float] = None, inherit_shape: float = 0.0,
                dtype=jnp.float32) -> Strategy:
    """Build the multilevel CMA-ES (pure, jit/vmap/scan-safe; see the module docstring).

    Args:
        space: the :class:`LevelSpace` (orders and maps).
        restarts, population_size: R slots of P candidates (static, the same at every level).
        shares: (L,) positive fractions of the budget per level (normalised here).
        sigma0: the first level's initial step (normalised units).
        sigma_refine: the largest initial step of a later level and of its restarts: slot r
            of R starts with sigma_refine / sigma_ratio^(r / (R - 1)), so that the slots search
            the neighbourhood of the route at several scales side by side, from broad to a
            polish (in the spirit of BIPOP-CMA-ES's large and small populations side by side,
            Hansen 2009).
        sigma_ratio: the ratio of the largest to the smallest of those steps (1: all equal).
        keep_within: relative distance to the overall best within which a slot refines its own
            route at the next level (the others take the overall best).
        share: whether slots share routes (a later level's restarts around the overall best, a
            level's end handing the best to the slots far from it). False where the slots
            solve different problems (a front's slots): each then refines its own route.
        mean_low, mean_high: the first level's initial means are uniform in this range.
        starts: (S, D_0), S <= R, first-level routes (normalised, in [0, 1]) where the first S
            slots begin (:func:`jaxarrival.search.tracks.corridor_seeds`), or None.
        start_sigma: those slots' initial step.
        tol: feasibility tolerance on max_violation.
        tol_fun, tol_x: as :func:`jaxarrival.search.cmaes.make_cmaes`.
        fidelity: (L,) ints, the index of the evaluator that scores each level's candidates
            (the driver is given one evaluator per index; e.g. coarse levels on fewer nodes), or
            None: one evaluator for every level. Where it changes from one level to the next,
            the slots' bests are scored afresh at the new level (values of two fidelities are
            not compared); each level's own record keeps the best it found.
        last_restarts, last_population_size: the last level's slots R' <= R and their lambda P'
            (None: R and P), with R' P' dividing R P. The last level then runs R P / (R' P')
            CMA-ES iterations of R' x P' candidates per generation (a generation is R P
            evaluations at every level), so that each of its slots takes that many times more
            steps on the same budget; where it begins, slot i < R' refines the route of the
            i-th best slot (its own if within ``keep_within`` of the best, else the best), and
            the other slots keep what they found, untouched. Needs ``fidelity`` (the last level
            on an evaluator of its own shape).
        give_up: at a later level, a run that has not come within ``keep_within`` of its slot's
            best in ``give_up`` times the level's restart window (10 + 30 D_l / lambda_l
            iterations) restarts around the best route (None: never). A run that begins wide
            around a route on its limits can lose its way and spend the level far from it.
        inherit_shape: w in [0, 1): a later level's runs begin with the shape of the
            covariance their run before learned, w C / (tr C / D_l) + (1 - w) I, where 0 (the
            default) begins them with the identity. At a level's start C is the slot's source
            route's, mapped by the degree elevation A as A C A^T (rank D_l of D_{l+1}: the
            identity's share gives the new directions their variance); at a later level's
            restart, the run's own (with ``share``: the best slot's). The step is not inherited
            (``sigma_refine``, as without it).

    Returns:
        :class:`Strategy` with ``set_budget`` (and ``fidelity`` and ``shapes`` where given);
        candidates (R, W, D) in the finest order's box, W = max(P, P'), of which the driver
        scores (R, P) at the levels but the last and (R', P') at the last.
    """
    R, P = int(restarts), int(population_size)
    dims, L = space.dims, len(space.orders)
    D = dims[-1]
    if R < 1 or P < 2:
        raise ValueError(f"optimizer: need restarts >= 1 and population_size >= 2, got {R}, {P}")
    R1 = R if last_restarts is None else int(last_restarts)
    P1 = P if last_population_size is None else int(last_population_size)
    if not 1 <= R1 <= R or P1 < 2 or (R * P) % (R1 * P1):
        raise ValueError(f"optimizer: the last level's {R1} slots of {P1} must be at most the "
                         f"{R} slots, of at least 2, and divide the {R * P} evaluations of a generation")
    if (R1, P1) != (R, P) and (fidelity is None or L == 1):
        raise ValueError("optimizer: a last level of other slots needs a level before it and the "
                         "fidelity indices")
    W = max(P, P1)                  # the candidates' width in the state and the asks
    rounds = R * P // (R1 * P1)     # the last level's CMA-ES iterations per generation
    lams = [P] * (L - 1) + [P1]     # each level's lambda
    slots = [R] * (L - 1) + [R1]
    shares = np.asarray(shares, np.float64)
    if shares.shape != (L,) or not np.all(shares > 0):
        raise ValueError(f"shares: need {L} positive numbers (one per level), got {shares.tolist()}")
    cum = np.cumsum(shares / shares.sum())
    cum[-1] = 1.0
    eps = 10 * float(jnp.finfo(dtype).eps)
    tol_fun = max(1e-12, eps) if tol_fun is None else float(tol_fun)
    tol_x = max(1e-12, eps) if tol_x is None else float(tol_x)
    params = stacked_params(list(zip(dims, lams)), dtype)  # each level's dimension and lambda
    mu = int(np.max(params.mu))  # the most ranks any level weighs (static)
    active = np.arange(D)[None, :] < np.asarray(dims)[:, None]            # (L, D)
    windows = np.asarray([10 + math.ceil(30 * n / lam) for n, lam in zip(dims, lams)], np.int32)
    if give_up is not None:
        give_up_a = jnp.asarray(np.ceil(float(give_up) * windows).astype(np.int32))
    lam_a = jnp.asarray(lams, jnp.int32)
    slots_a = jnp.asarray(slots, jnp.int32)
    rounds_a = jnp.asarray([1] * (L - 1) + [rounds], jnp.int32)
    fewer = R1 < R                  # the last level leaves some slots as they are
    to_top = jnp.asarray(space.to_top, dtype)
    top_off = jnp.asarray(space.top_offset, dtype)
    up = jnp.asarray(space.up, dtype)
    up_off = jnp.asarray(space.up_offset, dtype)
    dims_a = jnp.asarray(dims, dtype)
    cum_a = jnp.asarray(cum, dtype)
    eye = jnp.eye(D, dtype=dtype)
    refine_sigma = jnp.asarray(sigma_refine / float(sigma_ratio) ** (np.arange(R) / max(R - 1, 1)), dtype)
    fid = np.zeros(L, np.int32) if fidelity is None else np.asarray(fidelity, np.int32)
    if fid.shape != (L,) or np.any(fid < 0):
        raise ValueError(f"fidelity: need {L} indices >= 0 (one per level), got {fid.tolist()}")
    fid_a = jnp.asarray(fid)
    # least-squares reduction of finest-order seeds to the first level
    A0 = space.to_top[0][:, :dims[0]]
    reduce0 = np.zeros((D, D))
    reduce0[:dims[0]] = np.linalg.pinv(A0)

    def act(lvl):
        return jnp.asarray(active)[lvl]                                    # (D,) bool

    def shaped(C, on2, on_to, when, A=None):
        """(C, B, d) of new runs that begin with the shape the runs before learned, where
        ``when`` (a scalar bool; else the identity's, as fresh runs): the learned C (n, D, D),
        its block ``on2``, mapped by A (n, D, D) into the coordinates ``on_to`` (the next level's,
        by degree elevation; None: the same coordinates), A C A^T scaled to a mean eigenvalue
        of one and weighted ``inherit_shape`` against the identity. The step size is not
        inherited."""
        def learned():
            M = jnp.where(on2, C, 0.0)
            if A is not None:
                # A per slot: an unbatched A contracts in another order, rounds otherwise
                M = jnp.einsum("nij,njk,nlk->nil", A, M, A)
            scale = jnp.trace(M, axis1=-2, axis2=-1) / jnp.sum(on_to.astype(dtype))
            Ct = (inherit_shape * M / jnp.maximum(scale, 1e-30)[:, None, None]
                  + (1.0 - inherit_shape) * eye)
            Ct, Bt, dt, _ = eigen_all(jnp.where(on_to[:, None] & on_to[None, :], Ct, eye))
            return Ct, Bt, dt

        def identity():
            I = jnp.broadcast_to(eye, C.shape)
            return I, I, jnp.ones(C.shape[:2], dtype)

        return dict(zip(("C", "B", "d"), jax.lax.cond(when, learned, identity)))

    def to_finest(z, lvl):  # (..., D) level coordinates -> finest normalised point
        return z @ to_top[lvl].T + top_off[lvl]

    def fresh(key):  # (R, D) first-level genotype means
        m = inverse_transform(jax.random.uniform(key, (R, D), dtype, mean_low, mean_high))
        return jnp.where(act(0)[None], m, 0.0)

    def widen(g):  # (R, n, D) -> (R, W, D), zeros beyond n (never scored)
        return g if g.shape[1] == W else jnp.pad(g, ((0, 0), (0, W - g.shape[1]), (0, 0)))

    n_start = 0 if starts is None else int(np.asarray(starts).shape[0])
    if n_start:
        starts = np.asarray(starts, np.float64)
        if starts.ndim != 2 or starts.shape[1] != dims[0] or n_start > R:
            raise ValueError(f"starts: expected shape (S, {dims[0]}) with S <= {R}, got {starts.shape}")
        start_means = np.zeros((n_start, D))
        start_means[:, :dims[0]] = np.clip(starts, 0.0, 1.0)

    def init(key, seeds=None) -> RefineState:
        """Fresh state at the first level; ``seeds`` (S, D), S <= P, in the finest order's box
        are generation 0's first candidates."""
        k_mean, k_fresh = jax.random.split(key)
        mean = fresh(k_mean)
        first_sigma = jnp.full((R,), sigma0, dtype)
        if n_start:
            begun = jnp.where(act(0)[None], inverse_transform(jnp.asarray(start_means, dtype)), 0.0)
            mean = mean.at[:n_start].set(begun)
            first_sigma = first_sigma.at[:n_start].set(start_sigma)
        stored = jnp.zeros((W, D), dtype)
        reduced = jnp.zeros((W, D), dtype)
        count = 0
        if seeds is not None:
            seeds = jnp.atleast_2d(jnp.asarray(seeds, dtype))
            if seeds.ndim != 2 or seeds.shape[1] != D or seeds.shape[0] > P:
                raise ValueError(f"seeds: expected shape (S, {D}) with S <= {P}, got {seeds.shape}")
            count = seeds.shape[0]
            s = jnp.clip(seeds, 0.0, 1.0)
            stored = stored.at[:count].set(s)
            z = (s - top_off[0]) @ jnp.asarray(reduce0, dtype).T
            reduced = reduced.at[:count].set(jnp.where(act(0)[None], jnp.clip(z, 0.0, 1.0), 0.0))
        zero, inf = jnp.zeros((R,), jnp.int32), jnp.full((R,), jnp.inf, dtype)
        z0 = jnp.where(act(0)[None], transform(mean), 0.0)
        dist = _fresh(mean, 1.0)
        dist["sigma"] = first_sigma
        return RefineState(
            **dist, genotypes=jnp.broadcast_to(mean[:, None], (R, W, D)),
            fresh_mean=fresh(k_fresh), seeds=stored, seed_points=reduced,
            seed_count=jnp.asarray(count, jnp.int32), generation=jnp.zeros((), jnp.int32),
            budget=jnp.asarray(NEVER, jnp.int32), level=jnp.zeros((), jnp.int32),
            level_end=jnp.full((L,), -1, jnp.int32), level_converged=jnp.zeros((L,), bool),
            level_best_x=jnp.zeros((L, D), dtype), level_best_objective=jnp.full((L,), jnp.inf, dtype),
            level_best_violation=jnp.full((L,), jnp.inf, dtype),
            slot_converged=jnp.zeros((R,), bool), run_generation=zero, restart_count=zero,
            run_ref_objective=inf, run_ref_violation=inf, run_age=zero, best_z=z0,
            best_x=to_finest(z0, 0), best_level=zero, best_objective=inf, best_violation=inf,
            best_flight_time=inf, last_median_feasible=inf, last_feasible_share=jnp.zeros((R,), dtype),
            lowest_violation=inf, sub_round=jnp.zeros((), jnp.int32))

    def draw(key, state: RefineState, n: int, widths: tuple, seeding: bool):
        """The first ``n`` slots' candidates (n, W, D) in the finest order's box, their level
        genotypes (n, W, D) and the next first-level restart means (R, D). ``widths``: the
        lambdas sampled (a second: the last level's, chosen where the state is at it);
        ``seeding``: the state may be at generation 0 (the seeds injected)."""
        k_sample, k_fresh = jax.random.split(key)
        lvl = state.level
        on = act(lvl)
        dist = tuple(a[:n] for a in (state.mean, state.sigma, state.B, state.d))
        keys = jax.random.split(k_sample, R)[:n]
        geno = widen(jax.vmap(partial(sample, n=widths[0]))(keys, *dist))
        if len(widths) > 1:  # the last level's own lambda
            geno = jnp.where(lvl == L - 1, widen(jax.vmap(partial(sample, n=widths[1]))(keys, *dist)), geno)
        geno = jnp.where(on, geno, 0.0)
        if seeding:  # seeds: generation 0 of the first level only, injected over its coordinates
            seeded = jax.vmap(partial(inject, active=on, n_dim=dims[0]), (None, 0, 0, 0, 0))(
                state.seed_points, *dist)
            use = ((state.generation == 0) & (jnp.arange(W) < state.seed_count))[None, :, None]
            geno = jnp.where(use, seeded, geno)
        # the first generation of a level at another fidelity scores each slot's start (the best
        # of the level before, already in the finest order) as its first candidate, so that no
        # slot loses it: the route itself, not its round trip through the mean's genotype, whose
        # float32 rounding can break a limit the route sits on
        prev = jnp.maximum(lvl - 1, 0)
        rescore = ((lvl > 0) & (state.generation == state.level_end[prev]) & (state.sub_round == 0)
                   & (fid_a[lvl] != fid_a[prev]))
        first = rescore & (jnp.arange(W) == 0)[None, :, None]
        geno = jnp.where(first, state.mean[:n, None], geno)
        z = jnp.where(on, transform(geno), 0.0)
        cand = to_finest(z, lvl)
        if seeding:
            cand = jnp.where(use, state.seeds[None], cand)
        cand = jnp.where(first, state.best_x[:n, None], cand)
        return cand, geno, fresh(k_fresh)

    def ask(key, state: RefineState):
        """(R, W, D) candidates in the finest order's box; stores the level genotypes."""
        cand, geno, fresh_mean = draw(key, state, R, (P, P1) if P1 != P else (P,), True)
        return cand, state._replace(genotypes=geno, fresh_mean=fresh_mean)

    def ask_last(key, state: RefineState):
        """:func:`ask` where the state is at the last level: only its R' slots are drawn (the
        other rows of the candidates are zero, never scored)."""
        cand, geno, fresh_mean = draw(key, state, R1, (P1,), False)
        cand = jnp.zeros((R, W, D), cand.dtype).at[:R1].set(cand)
        return cand, state._replace(genotypes=state.genotypes.at[:R1].set(geno), fresh_mean=fresh_mean)

    def overall(state_obj, state_viol):  # index of the best slot (feasibility rules)
        return ranking(state_obj[None], state_viol[None], tol)[0, 0]

    def tell(state: RefineState, candidates, fitness: Fitness) -> RefineState:
        """Rank, update each slot at its level, track bests, restart, advance the level.

        ``state`` may hold only the first n <= R slots (:data:`SLOT_FIELDS`, ``genotypes`` and
        ``fresh_mean`` of n rows, with ``candidates`` and ``fitness`` of n rows): :func:`tell_last`.
        """
        n = state.mean.shape[0]  # the slots told (R, or the last level's R')
        obj, viol, ft = (clean(jnp.asarray(a, dtype)) for a in fitness)
        lvl = state.level
        on = act(lvl)
        on2 = on[:, None] & on[None, :]
        order = ranking(obj, viol, tol)  # candidates beyond the level's lambda are +inf: last
        valid = (jnp.arange(W) < lam_a[lvl]) if P1 != P else None  # (their weights are 0)
        prm = CMAParams(weights=jnp.asarray(params.weights)[lvl], mu=mu,
                        **{f: jnp.asarray(getattr(params, f))[lvl]
                           for f in CMAParams._fields if f not in ("weights", "mu")})
        dist = (state.mean, state.sigma, state.C, state.B, state.d, state.p_sigma, state.p_c,
                state.run_generation)
        mean, sigma, C, p_sigma, p_c = jax.vmap(
            lambda *a: update(prm, *a, mu=mu, valid=valid, n_dim=dims_a[lvl]))(*dist, state.genotypes, order)
        C = jnp.where(on2, C, eye)
        C, B, d, cond = eigen_all(C)
        new = dict(mean=jnp.where(on, _wrap(mean), 0.0), sigma=sigma, C=C, B=B, d=d,
                   p_sigma=jnp.where(on, p_sigma, 0.0), p_c=jnp.where(on, p_c, 0.0))
        finite = (sigma > 0) & jnp.all(jnp.stack(
            [jnp.all(jnp.isfinite(a).reshape(n, -1), -1) for a in new.values()]), 0)
        new = {k: _where(finite, a, getattr(state, k)) for k, a in new.items()}  # never NaN

        pick = lambda a: jnp.take_along_axis(a, order[:, :1], axis=-1)[:, 0]
        g_obj, g_viol, g_ft = pick(obj), pick(viol), pick(ft)
        g_x = jnp.take_along_axis(jnp.asarray(candidates, dtype), order[:, :1, None], axis=1)[:, 0]
        g_z = jnp.where(on, transform(jnp.take_along_axis(state.genotypes, order[:, :1, None],
                                                           axis=1)[:, 0]), 0.0)
        better = compare(g_obj, g_viol, state.best_objective, state.best_violation, tol)
        b_obj = jnp.where(better, g_obj, state.best_objective)
        b_viol = jnp.where(better, g_viol, state.best_violation)
        b_ft = jnp.where(better, g_ft, state.best_flight_time)
        b_x = _where(better, g_x, state.best_x)
        b_z = _where(better, g_z, state.best_z)
        b_lvl = jnp.where(better, lvl, state.best_level)
        run_up = improved(g_obj, g_viol, state.run_ref_objective, state.run_ref_violation, tol_fun, tol)
        run_age = jnp.where(run_up, 0, state.run_age + 1)
        max_std = new["sigma"] * jnp.max(new["d"], axis=-1)
        stop = ((max_std < tol_x) | (max_std > MAX_STD) | (cond > MAX_CONDITION) | ~finite
                | (run_age >= jnp.asarray(windows)[lvl])
                | jax.vmap(no_effect)(*(new[k] for k in ("mean", "sigma", "C", "B", "d"))))
        if give_up is not None:  # a later level's run that wandered off from the slot's best
            ref_obj = jnp.where(run_up, g_obj, state.run_ref_objective)
            ref_viol = jnp.where(run_up, g_viol, state.run_ref_violation)
            near = (ref_viol <= tol) & (ref_obj <= b_obj * (1.0 + keep_within))
            late = state.run_generation + 1 >= give_up_a[lvl]
            stop = stop | ((lvl > 0) & late & ~near & (b_viol <= tol))

        # the overall best so far, and the level's record of it
        top = overall(b_obj, b_viol)
        lb = dict(level_best_x=state.level_best_x.at[lvl].set(b_x[top]),
                  level_best_objective=state.level_best_objective.at[lvl].set(b_obj[top]),
                  level_best_violation=state.level_best_violation.at[lvl].set(b_viol[top]))

        # restarts: random at the first level, around the overall best at later ones
        local = inverse_transform(jnp.broadcast_to(b_z[top], (n, D)) if share else b_z)
        r_mean = jnp.where(lvl == 0, state.fresh_mean, jnp.where(on, local, 0.0))
        reset = _fresh(r_mean, 1.0)
        reset["sigma"] = jnp.where(lvl == 0, jnp.asarray(sigma0, dtype), refine_sigma[:n])
        if inherit_shape > 0.0:  # a later level's restart keeps the shape its run learned
            src_C = jnp.broadcast_to(new["C"][top], new["C"].shape) if share else new["C"]
            reset.update(shaped(src_C, on2, on, (lvl > 0) & jnp.any(stop)))
        new = {k: _where(stop, reset[k], a) for k, a in new.items()}
        slot_converged = state.slot_converged | stop

        # the end of a level: elevate the slots' routes into the next order
        full = state.sub_round + 1 >= rounds_a[lvl]  # the generation's last CMA-ES iteration
        gen = state.generation + full.astype(jnp.int32)
        last = L - 1
        due = gen >= jnp.floor(cum_a[lvl] * state.budget.astype(dtype)).astype(jnp.int32)
        advance = (lvl < last) & (due | jnp.all(slot_converged))  # (a level of one round)
        nxt = jnp.minimum(lvl + 1, last)
        if fewer:  # into a last level of fewer slots: slot i goes on from the i-th best slot's route
            into = advance & (nxt == last)
            idx = jnp.where(into, ranking(b_obj[None], b_viol[None], tol)[0], jnp.arange(n))
            b_obj, b_viol, b_ft, b_x, b_z, b_lvl = (a[idx] for a in (b_obj, b_viol, b_ft, b_x, b_z, b_lvl))
            top = jnp.where(into, 0, top)
        keep = (b_viol <= tol) & (b_viol[top] <= tol) & (b_obj <= b_obj[top] * (1.0 + keep_within))
        keep = keep | (jnp.arange(n) == top) | (not share)
        src_z = _where(keep, b_z, jnp.broadcast_to(b_z[top], (n, D)))
        step = jnp.minimum(lvl, up.shape[0] - 1)  # the map into the next level (any, at the last)
        z_next = jnp.where(act(nxt), jnp.clip(src_z @ up[step].T + up_off[step], 0.0, 1.0), 0.0)
        moved = _fresh(jnp.where(act(nxt), inverse_transform(z_next), 0.0), 1.0)
        moved["sigma"] = refine_sigma[:n]
        if inherit_shape > 0.0:  # the next level begins with the shape learned at this one
            C_all = new["C"][idx] if fewer else new["C"]  # (slot i: the i-th best's, as above)
            src_C = _where(keep, C_all, jnp.broadcast_to(C_all[top], C_all.shape))
            moved.update(shaped(src_C, on2, act(nxt), advance,
                                A=jnp.broadcast_to(up[step], (n, D, D))))
        adv_r = jnp.broadcast_to(advance, (n,))
        new = {k: _where(adv_r, moved[k], a) for k, a in new.items()}
        adopt = advance & ~keep
        src = lambda a: _where(adopt, jnp.broadcast_to(a[top], a.shape), a)
        b_obj, b_viol, b_ft, b_x = src(b_obj), src(b_viol), src(b_ft), src(b_x)
        b_lvl = src(b_lvl)
        b_z = _where(adv_r, z_next, b_z)
        # a level at another fidelity scores its slots' routes afresh (its first ask puts each
        # slot's start among the candidates, its first tell sets the bests)
        rescore = advance & (fid_a[nxt] != fid_a[lvl])
        b_obj = jnp.where(rescore, jnp.inf, b_obj)
        b_viol = jnp.where(rescore, jnp.inf, b_viol)
        b_ft = jnp.where(rescore, jnp.inf, b_ft)
        restarted = stop | adv_r
        ok = viol <= tol
        share_ok = (jnp.mean(ok.astype(dtype), axis=-1) if P1 == P else
                    jnp.sum(ok.astype(dtype), axis=-1) / lam_a[lvl].astype(dtype))
        out = state._replace(
            **new, generation=gen, level=jnp.where(advance, nxt, lvl),
            level_end=jnp.where(advance, state.level_end.at[lvl].set(gen), state.level_end),
            level_converged=jnp.where(advance & ~due,
                                      state.level_converged.at[lvl].set(True), state.level_converged),
            **lb,
            slot_converged=jnp.where(advance, jnp.zeros((n,), bool), slot_converged),
            run_generation=jnp.where(restarted, 0, state.run_generation + 1),
            restart_count=state.restart_count + stop.astype(jnp.int32),
            run_ref_objective=jnp.where(restarted, jnp.inf, jnp.where(run_up, g_obj, state.run_ref_objective)),
            run_ref_violation=jnp.where(restarted, jnp.inf, jnp.where(run_up, g_viol, state.run_ref_violation)),
            run_age=jnp.where(restarted, 0, run_age),
            best_z=b_z, best_x=b_x, best_level=b_lvl, best_objective=b_obj, best_violation=b_viol,
            best_flight_time=b_ft,
            last_median_feasible=_median_feasible(obj, ok),
            last_feasible_share=share_ok,
            lowest_violation=jnp.minimum(state.lowest_violation, jnp.min(viol, axis=-1)))
        if fewer:  # the slots the last level leaves out keep what they found
            live = jnp.arange(n) < slots_a[lvl]
            out = out._replace(**{f: _where(live, getattr(out, f), getattr(state, f)) for f in SLOT_FIELDS})
        return out._replace(sub_round=jnp.where(full, 0, state.sub_round + 1).astype(jnp.int32))

    def tell_last(state: RefineState, candidates, fitness) -> RefineState:
        """:func:`tell` where the state is at the last level: only its R' slots are told (the
        others keep what they found; at the last level they hold no best, (inf, inf), since it
        scores its slots afresh, so that the overall best is among the R')."""
        sub = state._replace(genotypes=state.genotypes[:R1], fresh_mean=state.fresh_mean[:R1],
                             **{f: getattr(state, f)[:R1] for f in SLOT_FIELDS})
        out = tell(sub, candidates[:R1], type(fitness)(*(a[:R1] for a in fitness)))
        return out._replace(genotypes=state.genotypes.at[:R1].set(out.genotypes),
                            fresh_mean=state.fresh_mean,
                            **{f: getattr(state, f).at[:R1].set(getattr(out, f)) for f in SLOT_FIELDS})

    def on_evaluator(f: int):
        """(ask, tell) for the generations evaluator ``f`` scores: on the last level's evaluator,
        where its slots are other than (R, P), those that draw and tell only its R' slots."""
        if f == int(fid[L - 1]) and (R1, P1) != (R, P):
            return ask_last, tell_last
        return ask, tell

    cum32 = np.asarray(cum, np.dtype(dtype))

    def fidelity_plan(state, generations) -> np.ndarray:
        """(F,) generations still to run on each evaluator, were the budget ``generations``
        (host side): the current level to its end, each later level its share (tell's rule)."""
        lvl, gen = int(np.asarray(state.level)), int(np.asarray(state.generation))
        total = int(generations)
        out = np.zeros(int(fid.max()) + 1, np.int64)
        start = gen
        for k in range(lvl, L):
            end = total if k == L - 1 else int(np.floor(cum32[k] * np.asarray(total, cum32.dtype)))
            end = max(end, start)
            out[fid[k]] += end - start
            start = end
        return out

    shapes = stages = None
    if fidelity is not None:  # what the driver scores on each evaluator, and how often a generation
        stages = tuple((slots[l], lams[l], rounds if l == L - 1 else 1) for l in range(L))
        table: dict = {}
        for l, shape in enumerate(stages):
            if table.setdefault(int(fid[l]), shape) != shape:
                raise ValueError(f"fidelity: evaluator {int(fid[l])} scores levels of two shapes")
        shapes = tuple(table.get(f, (R, P, 1)) for f in range(int(fid.max()) + 1))

    # best and metrics read the same fields as CMA-ES's (best_x in the finest order's space)
    return Strategy(name="refine", init=init, ask=ask, tell=tell, best=best,
                    metrics=partial(metrics, tol=tol), restarts=R, population_size=P, n_free=D,
                    state_type=RefineState, set_budget=set_budget,
                    fidelity=None if fidelity is None else (lambda state: fid_a[state.level]),
                    fidelity_plan=None if fidelity is None else fidelity_plan, shapes=shapes,
                    on_evaluator=None if fidelity is None else on_evaluator, stages=stages,
                    feasibility_tol=float(tol))


def level_orders(start: int, step: int, finest: int) -> tuple:
    """The levels' orders: start, start + step, ..., and always the finest order last."""
    orders = list(range(int(start), int(finest), max(int(step), 1))) + [int(finest)]
    return tuple(sorted(set(orders)))


def from_config(opt, n_free: int, tol: float, space=None) -> Strategy:
    """The multilevel CMA-ES of an ``optimizer=refine`` config (:class:`RefineOptimizerCfg`).

    Args:
        space: the :class:`jaxarrival.search.base.SearchSpace` (orders, end points and box).
    """
    if space is None:
        raise ValueError("optimizer=refine: needs the search space (end points and box)")
    orders = level_orders(space.order, opt.order_step, opt.max_order)
    levels = level_space(orders, space.ends_m, space.lo, space.hi)
    if levels.dims[-1] != n_free:
        raise ValueError(f"optimizer=refine: the evaluator has {n_free} free parameters, the finest "
                         f"level {levels.dims[-1]}")
    shares = level_shares(len(orders), opt.first_share, opt.last_share)
    starts = getattr(space, "starts", None)
    nodes = getattr(space, "nodes", None)
    fidelity = None
    # one level only (parameterization.order = max_order) finds the corridors too: all its slots
    own_last = len(orders) > 1 and has_last_slots(opt)
    if has_coarse_levels(opt, nodes) or own_last:
        fidelity = level_fidelity(len(orders))
    return make_refine(space=levels, restarts=opt.restarts, population_size=opt.population_size,
                       shares=shares, sigma0=opt.sigma0, sigma_refine=opt.sigma_refine,
                       sigma_ratio=opt.sigma_ratio,
                       keep_within=opt.keep_within, share=opt.share_routes is not False,
                       mean_low=opt.mean_low, mean_high=opt.mean_high,
                       starts=starts, start_sigma=opt.corridor_sigma,
                       tol=tol - float(opt.feasibility_margin or 0.0), tol_fun=opt.tol_fun,
                       tol_x=opt.tol_x, fidelity=fidelity,
                       **dict(zip(("last_restarts", "last_population_size"),
                                  last_level_shape(opt) if own_last else (None, None))),
                       give_up=opt.give_up, inherit_shape=float(opt.inherit_shape or 0.0))


def level_shares(n_levels: int, first: float, last: Optional[float] = None) -> list:
    """Each level's share of the budget: ``first`` to the first level, ``last`` to the last (None:
    as a middle one), the middle levels evenly what is left (with one level: all of it)."""
    if n_levels == 1:
        return [1.0]
    if last is None:
        return [first] + [(1.0 - first) / (n_levels - 1)] * (n_levels - 1)
    if n_levels == 2:
        return [first, last]
    return [first] + [(1.0 - first - last) / (n_levels - 2)] * (n_levels - 2) + [last]


def has_coarse_levels(opt, nodes) -> bool:
    """Whether ``optimizer.coarse_nodes`` gives the levels but the last fewer nodes than
    ``nodes`` (``parameterization.nodes``); as many or more: every level on ``nodes``."""
    coarse = getattr(opt, "coarse_nodes", None)
    return coarse is not None and nodes is not None and int(coarse) < int(nodes)


def last_level_shape(opt) -> tuple:
    """(slots R', lambda P') of the last level: ``optimizer.last_restarts`` (None: ``restarts``)
    slots of the largest lambda up to ``optimizer.last_population_size`` (None:
    ``population_size``) with R' P' dividing a generation's R P evaluations; (R, P) where
    neither is set. P' < 2 (no such lambda) is for :func:`check_refine` to refuse."""
    R, P = int(opt.restarts), int(opt.population_size)
    r = getattr(opt, "last_restarts", None)
    p = getattr(opt, "last_population_size", None)
    R1 = R if r is None else int(r)
    if p is None and R1 == R:
        return R, P
    cap = P if p is None else int(p)
    if R1 < 1 or (R * P) % R1:
        return R1, 0
    per_slot = R * P // R1
    return R1, max((d for d in range(1, min(cap, per_slot) + 1) if per_slot % d == 0), default=0)


def has_last_slots(opt) -> bool:
    """Whether ``optimizer.last_restarts`` / ``last_population_size`` give the last level other
    slots than ``restarts`` x ``population_size`` (it then has an evaluator of its own shape)."""
    return last_level_shape(opt) != (int(opt.restarts), int(opt.population_size))


def last_level_nodes(opt, nodes) -> Optional[int]:
    """The nodes the last level's search scores the noise on: ``optimizer.last_nodes`` where the
    search has coarse levels (:func:`has_coarse_levels`) and it is fewer than ``nodes``
    (``parameterization.nodes``), else ``nodes``. The limits and every reported number stay on
    ``nodes``."""
    last = getattr(opt, "last_nodes", None)
    if last is None or not has_coarse_levels(opt, nodes):  # (also where nodes is None)
        return nodes
    return min(int(last), int(nodes))


def level_fidelity(n_levels: int) -> tuple:
    """Which evaluator scores each level where the coarse levels have their own: every level but
    the last on evaluator 1 (``optimizer.coarse_nodes``), the last on 0 (:func:`last_level_nodes`)."""
    return tuple([1] * (n_levels - 1) + [0])


# --------------------------------------------------------------------------------------------
# Settings: conf/optimizer/refine.yaml


@dataclass
class RefineOptimizerCfg(OptimizerCfg):
    """conf/optimizer/refine.yaml: multilevel CMA-ES over orders (:mod:`jaxarrival.search.refine`)."""

    strategy: str = "refine"
    max_order: int = 12        # the finest level; the first is parameterization.order
    order_step: int = 3        # orders parameterization.order, + step, ..., max_order
    first_share: float = 0.4   # share of the budget of the first level; the others split the rest
    last_share: Optional[float] = None  # the last level's share (None: as the middle levels')
    sigma0: float = 0.25
    sigma_refine: float = 0.05
    sigma_ratio: float = 1.0
    keep_within: float = 0.02
    share_routes: Optional[bool] = None  # None: yes for one objective, no for a front's slots
    corridor_seeds: int = 0    # first-level slots that begin on the emptiest corridors (0: none)
    corridor_sigma: float = 0.1
    coarse_nodes: Optional[int] = None  # nodes of every level but the last, where fewer than
    # parameterization.nodes (None, or as many or more: every level on parameterization.nodes)
    last_nodes: Optional[int] = None  # with coarse levels, the nodes of the last level's search,
    # where fewer than parameterization.nodes (None: parameterization.nodes); reports on those
    last_restarts: Optional[int] = None  # the last level's slots (None: restarts)
    last_population_size: Optional[int] = None  # their lambda, at most (None: population_size):
    # the largest with last_restarts x lambda dividing restarts x population_size
    give_up: Optional[float] = None  # a later level's run not within keep_within of its slot's
    # best after this many restart windows restarts around the best (None: never)
    inherit_shape: Optional[float] = None  # the weight of the learned covariance's shape in the
    # runs a later level begins and restarts, against the identity, in [0, 1) (None or 0: none)
    feasibility_margin: Optional[float] = None  # the search counts a route feasible where every
    # limit holds with this to spare (normalised, float32), so that its best stays feasible in
    # the float64 reports (None: 0)
    mean_low: float = 0.2
    mean_high: float = 0.8
    tol_fun: Optional[float] = None
    tol_x: Optional[float] = None

    def search_order(self, order: int) -> int:
        """The order the evaluator and the reports use: the finest level's."""
        return int(self.max_order)

    def levels(self, order: int) -> tuple:
        """The levels' orders, from ``parameterization.order`` (the first) to ``max_order``."""
        return level_orders(order, self.order_step, self.max_order)


def check_refine(opt: RefineOptimizerCfg, cfg=None) -> None:
    """Value checks of ``optimizer=refine`` (one-line InputError naming the setting)."""
    order = cfg.parameterization.order if cfg is not None else 2
    require(isinstance(opt.max_order, int) and order <= opt.max_order <= 20, "optimizer.max_order",
            opt.max_order, f"must be an integer from parameterization.order ({order}) to 20")
    require(isinstance(opt.order_step, int) and opt.order_step >= 1, "optimizer.order_step",
            opt.order_step, "must be an integer of at least 1")
    if cfg is not None:
        require(cfg.parameterization.nodes >= opt.max_order + 2, "parameterization.nodes",
                cfg.parameterization.nodes, f"must be at least optimizer.max_order + 2 = {opt.max_order + 2}")
    require(is_finite_number(opt.first_share) and 0.0 < opt.first_share <= 1.0,
            "optimizer.first_share", opt.first_share, "must be in (0, 1]")
    if opt.last_share is not None:
        require(is_finite_number(opt.last_share) and 0.0 < opt.last_share < 1.0
                and opt.first_share + opt.last_share <= 1.0, "optimizer.last_share", opt.last_share,
                f"must be null or in (0, 1) with first_share ({opt.first_share}) + last_share <= 1")
    for key in ("sigma0", "sigma_refine"):
        v = getattr(opt, key)
        require(is_finite_number(v) and 0.0 < v <= 1.0, f"optimizer.{key}", v,
                "must be in (0, 1] (the normalised box)")
    require(is_finite_number(opt.sigma_ratio) and opt.sigma_ratio >= 1.0, "optimizer.sigma_ratio",
            opt.sigma_ratio, "must be at least 1 (1: every slot starts with sigma_refine)")
    require(is_finite_number(opt.keep_within) and opt.keep_within >= 0.0, "optimizer.keep_within",
            opt.keep_within, "must be >= 0 (relative)")
    require(opt.give_up is None or (is_finite_number(opt.give_up) and opt.give_up > 0.0),
            "optimizer.give_up", opt.give_up, "must be null or a number > 0 (restart windows)")
    require(opt.inherit_shape is None or (is_finite_number(opt.inherit_shape)
                                           and 0.0 <= opt.inherit_shape < 1.0),
            "optimizer.inherit_shape", opt.inherit_shape,
            "must be null or a number from 0 to below 1 (the learned shape's weight; 1 would "
            "leave a level's new directions no variance)")
    require(opt.feasibility_margin is None or (is_finite_number(opt.feasibility_margin)
                                               and 0.0 <= opt.feasibility_margin <= 1e-3),
            "optimizer.feasibility_margin", opt.feasibility_margin,
            "must be null or a number from 0 to 0.001 (normalised violation)")
    front = cfg is not None and len(getattr(cfg, "objectives", ("awakenings",))) > 1
    require(not (front and opt.share_routes is True), "optimizer.share_routes", True,
            "must be null or false in a front run (objectives lists two or three): its slots "
            "solve different problems")
    require(isinstance(opt.corridor_seeds, int) and 0 <= opt.corridor_seeds <= opt.restarts,
            "optimizer.corridor_seeds", opt.corridor_seeds,
            f"must be an integer from 0 to optimizer.restarts ({opt.restarts})")
    for name in ("coarse_nodes", "last_nodes"):  # coarse at or above parameterization.nodes: none
        k = getattr(opt, name)
        require(k is None or (isinstance(k, int) and not isinstance(k, bool) and k >= opt.max_order + 2),
                f"optimizer.{name}", k,
                f"must be null or an integer of at least optimizer.max_order + 2 = {opt.max_order + 2}")
    require(opt.last_restarts is None or (isinstance(opt.last_restarts, int)
                                           and not isinstance(opt.last_restarts, bool)
                                           and 1 <= opt.last_restarts <= opt.restarts),
            "optimizer.last_restarts", opt.last_restarts,
            f"must be null or an integer from 1 to optimizer.restarts ({opt.restarts})")
    require(opt.last_population_size is None or (isinstance(opt.last_population_size, int)
                                                  and not isinstance(opt.last_population_size, bool)
                                                  and opt.last_population_size >= 4),
            "optimizer.last_population_size", opt.last_population_size,
            "must be null or an integer of at least 4")
    per_gen = opt.restarts * opt.population_size
    require(opt.last_restarts is None or per_gen % opt.last_restarts == 0, "optimizer.last_restarts",
            opt.last_restarts, f"must divide a generation's {per_gen} evaluations (optimizer.restarts "
            "x optimizer.population_size)")
    r1, p1 = last_level_shape(opt)
    require(p1 >= 4, "optimizer.last_population_size", opt.last_population_size,
            f"leaves the last level's {r1} slot(s) no lambda of at least 4 that divides a "
            f"generation's {per_gen} evaluations (optimizer.restarts x optimizer.population_size)")
    if opt.last_nodes is not None:
        require(opt.coarse_nodes is None or opt.last_nodes >= opt.coarse_nodes, "optimizer.last_nodes",
                opt.last_nodes, f"must be at least optimizer.coarse_nodes ({opt.coarse_nodes}): the "
                "last level is the finest")
    require(is_finite_number(opt.corridor_sigma) and 0.0 < opt.corridor_sigma <= 1.0,
            "optimizer.corridor_sigma", opt.corridor_sigma, "must be in (0, 1] (the normalised box)")
    require(is_finite_number(opt.mean_low) and is_finite_number(opt.mean_high)
            and 0.0 <= opt.mean_low < opt.mean_high <= 1.0, "optimizer.mean_high", opt.mean_high,
            f"must satisfy 0 <= mean_low ({opt.mean_low}) < mean_high <= 1")
    for key in ("tol_fun", "tol_x"):
        v = getattr(opt, key)
        require(v is None or (is_finite_number(v) and v >= 0.0), f"optimizer.{key}", v,
                "must be >= 0 (or null: the default)")


STATE_TYPE = RefineState

register_kind("optimizer", "refine", RefineOptimizerCfg, check=check_refine, build=from_config)
