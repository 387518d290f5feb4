"""After the search loop: polish, float64 re-evaluation and ranking -> :class:`SearchResult`.

The loop (:func:`jaxarrival.search.driver.run_search`) leaves each restart's best point as the
float32 search saw it. Finalising a one-objective run polishes them (optax, optional),
re-evaluates every point in float64 (the numbers every output file reports) and ranks the
finalists by the feasibility rules. A front run finalises its archive instead
(:func:`jaxarrival.search.front.finalise_front`).
"""

from __future__ import annotations

import logging
from typing import Callable, NamedTuple, Optional

import jax
import jax.numpy as jnp
import numpy as np

from jaxarrival.evaluate import (
    as_observers,
    control_points_from_normalised,
    evaluate_trajectory,
    make_trajectory_evaluator,
)
from jaxarrival.search.base import Strategy
from jaxarrival.search.driver import SearchRun, generations_done

log = logging.getLogger("jaxarrival.optimize")


class SearchResult(NamedTuple):
    """What a search found, every reported number re-evaluated in float64."""

    finalists: list            # per restart: dict(report, awakenings, feasible, max_violation, flight_time_s, p)
    best_restart: int          # index of the best finalist by the feasibility rules
    points: np.ndarray         # (R, D) normalised free control points of each restart's best
    search_objective: float    # float32 awakenings of the best restart's point, as the search saw it
    polish_gain: np.ndarray    # (R,) awakenings gained by the polish (float32)
    evaluations: int           # trajectory evaluations, polish steps included
    search_seconds: float      # wall time of the search loop, s
    generations_here: int      # generations run in this process (not counting a resumed part)
    per_generation: int        # evaluations per generation
    carry: object              # the final Carry (strategy state and key)
    convergence: np.ndarray    # (rows, len(CONVERGENCE_COLUMNS)) per generation and restart
    stop_reason: str           # which stop rule ended the search
    strategy: str              # the strategy's name
    search_fuel_kg: Optional[float] = None  # float32 fuel of the best restart's point (None: no model)
    front: Optional[dict] = None  # a front run's front (jaxarrival.search.front); None: one objective
    refinement: Optional[dict] = None  # a multilevel search's levels (search.refine); None: one order
    reference: Optional[dict] = None  # the straight line between the end points, re-evaluated in
                                      # float64 beside the finalists (a finalist dict); None: not asked


class Polish(NamedTuple):
    """The optax polish of each restart's best point (``optimizer.polish``)."""

    run: Callable  # points (R, D) -> (points, awakenings, violation, gain), each as arrays
    steps: int     # Adam steps per point (evaluations each)


def reevaluate_float64(points: np.ndarray, order: int, nodes: int, pop, model) -> list[dict]:
    """Each point's full report in float64 (the numbers every output file reports)."""
    out = []
    with jax.enable_x64(True):
        obs = as_observers(pop, jnp.float64)
        run = make_trajectory_evaluator(order, nodes, obs, model, jnp.float64)
        for p in points:
            cp = np.asarray(control_points_from_normalised(jnp.asarray(p, jnp.float64), model, order))
            rep = evaluate_trajectory(cp, obs, model, nodes=nodes, dtype=jnp.float64, evaluator=run)
            out.append(dict(report=rep, awakenings=rep.awakenings, feasible=rep.feasible,
                            max_violation=rep.max_violation, flight_time_s=rep.flight_time_s,
                            p=np.asarray(p, np.float64)))
    return out


def rank_finalists(finalists: list[dict]) -> list[int]:
    """Finalist indices best first by the feasibility rules (float64 verdicts; stable)."""
    return sorted(range(len(finalists)),
                  key=lambda r: (not finalists[r]["feasible"],
                                 finalists[r]["max_violation"] if not finalists[r]["feasible"] else 0.0,
                                 finalists[r]["awakenings"]))


def finalise(run: SearchRun, strategy: Strategy, reevaluate: Callable, *,
             polish: Optional[Polish] = None, fuel: Optional[Callable] = None,
             levels: Optional[Callable] = None, reference: Optional[np.ndarray] = None) -> SearchResult:
    """A one-objective run's result: each restart's best, polished, in float64, ranked.

    Args:
        run: what :func:`jaxarrival.search.driver.run_search` returned.
        strategy: the strategy that ran (its ``best`` reads the final state).
        reevaluate: points (R, D) -> float64 finalists (:func:`reevaluate_float64` bound to the
            run's order, nodes, population and model).
        polish: the :class:`Polish` (None: off).
        fuel: the float32 batch fuel, points (P, D) -> (P,) kg, for the search's own view of the
            best point's fuel (None: no fuel model).
        levels: final state -> :class:`jaxarrival.search.refine.Levels` of a multilevel search
            (None: one order); their best routes are re-evaluated in float64 with the finalists.
        reference: (D,) the straight line's normalised point, re-evaluated in the same float64
            pass (the reference a detour is measured against); None: none.
    """
    elite = strategy.best(run.carry.state)
    points = np.asarray(elite.x)                                            # (R, D)
    objective = np.asarray(elite.objective)
    gain, polish_evals = np.zeros(len(points)), 0
    if polish is not None:
        points, objective, _, gain = (np.asarray(a) for a in polish.run(jnp.asarray(points)))
        polish_evals = len(points) * polish.steps
        log.info("polish gained %s awakenings per restart", np.round(gain, 2).tolist())
    stages = None if levels is None else levels(run.carry.state)
    extra = [] if reference is None else [np.asarray(reference, np.float64)[None]]
    if stages is not None:
        extra.append(np.asarray(stages.points))
    # one float64 pass for the finalists, the reference and each level's best
    every = reevaluate(np.concatenate([points, *extra])) if extra else reevaluate(points)
    finalists, rest = every[:len(points)], every[len(points):]
    ref = None
    if reference is not None:
        ref, rest = rest[0], rest[1:]
    level_finalists = rest
    best_r = rank_finalists(finalists)[0]
    from_level = None
    if stages is not None and stages.mixed and level_finalists:
        # levels of two fidelities: a slot may lose its start where the fidelity changes, so the
        # answer is the best of the slots' routes and each level's, all in float64
        j = rank_finalists(level_finalists)[0]
        if rank_finalists([finalists[best_r], level_finalists[j]])[0] == 1:
            from_level = j
            log.info("reporting the best route of level %d: in float64 it beats every slot's", j + 1)
            finalists = list(finalists)
            finalists[best_r] = level_finalists[j]
            points = np.array(points, copy=True)
            points[best_r] = np.asarray(stages.points[j])
            objective = np.array(objective, copy=True)
            objective[best_r] = float(stages.objectives[j])
    refinement = None if stages is None else stages.summary(level_finalists, best_r, from_level)
    fuel32 = None if fuel is None else float(np.asarray(fuel(points[best_r:best_r + 1]))[0])
    return SearchResult(
        finalists=finalists, best_restart=best_r, points=points,
        search_objective=float(objective[best_r]), polish_gain=gain,
        evaluations=generations_done(run.convergence) * run.per_generation + polish_evals,
        search_seconds=run.search_seconds, generations_here=run.generations_here,
        per_generation=run.per_generation, carry=run.carry, convergence=run.convergence,
        stop_reason=run.stop_reason, strategy=run.strategy, search_fuel_kg=fuel32,
        refinement=refinement, reference=ref)
