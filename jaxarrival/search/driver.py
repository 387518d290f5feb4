"""The search driver: ``run_search(...) -> SearchResult``; data in, data out, no files.

Strategy (R restarts side by side, one jitted call per chunk of generations) -> each restart's
best -> optax polish -> float64 re-evaluation of the finalists -> ranking by the feasibility
rules. Progress and checkpoints go through the ``on_chunk`` callback the caller gives (the CLI
writes ``checkpoint.npz`` and ``convergence.csv`` there; a notebook may print or do nothing).
"""

from __future__ import annotations

import logging
import math
import time
from typing import Callable, NamedTuple, Optional

import jax
import jax.numpy as jnp
import numpy as np

from jaxarrival.evaluate import (
    as_observers,
    control_points_from_normalised,
    evaluate_trajectory,
    make_batch_evaluator,
    make_trajectory_evaluator,
    normalised_from_control_points,
    straight_line_control_points,
)
from jaxarrival.io.rundir import CONVERGENCE_COLUMNS, convergence_rows
from jaxarrival.search.ga import GAParams, best_of, make_ga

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
    state: object              # the final strategy state
    convergence: np.ndarray    # (rows, len(CONVERGENCE_COLUMNS)) per generation and restart


def ga_params(opt, n_free: int) -> GAParams:
    """:class:`GAParams` of the ``optimizer`` config (mutation_prob None: 1 / n_free)."""
    mut = opt.mutation_prob if opt.mutation_prob is not None else 1.0 / n_free
    f = lambda v: jnp.asarray(v, jnp.float32)  # noqa: E731
    return GAParams(crossover_prob=f(opt.crossover_prob), crossover_eta=f(opt.crossover_eta),
                    mutation_prob=f(mut), mutation_eta=f(opt.mutation_eta),
                    differential_weight=f(opt.differential_weight))


def duration(seconds: float) -> str:
    """'4m05s' / '12s' / '?' for a progress line."""
    if not math.isfinite(seconds):
        return "?"
    m, s = divmod(int(round(seconds)), 60)
    return f"{m}m{s:02d}s" if m else f"{s}s"


def run_search(typed, pop, model, *, state=None, convergence=None,
               on_chunk: Optional[Callable] = None) -> SearchResult:
    """Search, polish, re-evaluate in float64 and rank.

    Args:
        typed: the validated :class:`jaxarrival.config.OptimizeConfig`.
        pop: the :class:`jaxarrival.populations.Population`.
        model: the :class:`jaxarrival.model.Model`.
        state, convergence: a checkpointed strategy state and its convergence rows to continue
            from (None: a fresh start).
        on_chunk: called as ``on_chunk(state, convergence)`` after the initial state and after
            every chunk of ``optimizer.checkpoint_every`` generations.

    Returns:
        :class:`SearchResult`.
    """
    opt, par = typed.optimizer, typed.parameterization
    order, nodes = par.order, par.nodes
    tol = model.feasibility_tolerance
    on_chunk = on_chunk or (lambda s, c: None)

    ev = make_batch_evaluator(order, nodes, pop, model, chunk=opt.eval_chunk,
                              observer_tile=opt.observer_tile)
    ga = make_ga(ev.evaluate, restarts=opt.restarts, population_size=opt.population_size,
                 n_free=ev.n_free, elite=opt.elite, tournament=opt.tournament,
                 survival=opt.survival, variation=opt.variation, tol=tol)
    params = ga_params(opt, ev.n_free)
    per_gen = opt.restarts * opt.population_size

    if state is None:
        seeds = None
        if opt.seed_straight_line:
            line = straight_line_control_points(model, order)
            seeds = np.clip(normalised_from_control_points(line, model), 0.0, 1.0)[None, :]
        state = ga.init(jax.random.PRNGKey(opt.seed), params, seeds=seeds)
        convergence = np.zeros((0, len(CONVERGENCE_COLUMNS)))
        on_chunk(state, convergence)
    else:
        log.info("resuming at generation %d", int(state.generation))

    gen = int(state.generation)
    t_loop = time.perf_counter()
    gens_done_here = 0
    while gen < opt.generations:
        n = min(opt.checkpoint_every, opt.generations - gen)
        t0 = time.perf_counter()
        state, metrics = ga.run_chunk(state, params, n)
        jax.block_until_ready(state.population)
        dt = time.perf_counter() - t0
        convergence = np.concatenate([convergence, convergence_rows(gen, metrics)])
        gen = int(state.generation)
        gens_done_here += n
        on_chunk(state, convergence)
        best = float(np.min(np.asarray(metrics.best_feasible)[-1]))
        share = float(np.mean(np.asarray(metrics.feasible_share)[-1]))
        rate = n * per_gen / dt
        left = (opt.generations - gen) * per_gen / rate
        log.info("generation %d/%d | best feasible awakenings %s | feasible share %.0f%% | "
                 "%.0f evals/s | %s left", gen, opt.generations,
                 f"{best:.1f}" if math.isfinite(best) else "none yet", 100 * share, rate,
                 duration(left))
    search_seconds = time.perf_counter() - t_loop

    idx = np.asarray(best_of(state, tol))
    rows = np.arange(opt.restarts)
    points = np.asarray(state.population)[rows, idx]                     # (R, D)
    objective = np.asarray(state.awakenings)[rows, idx]
    points, objective, polish_gain, polish_evals = polish_points(typed, pop, model, ev, points,
                                                                 objective)
    finalists = reevaluate_float64(points, order, nodes, pop, model)
    best_r = rank_finalists(finalists)[0]
    return SearchResult(
        finalists=finalists, best_restart=best_r, points=points,
        search_objective=float(np.asarray(objective)[best_r]), polish_gain=polish_gain,
        evaluations=(gen + 1) * per_gen + polish_evals, search_seconds=search_seconds,
        generations_here=gens_done_here, per_generation=per_gen, state=state,
        convergence=convergence)


def polish_points(typed, pop, model, ev, points: np.ndarray, objective: np.ndarray):
    """The optax polish of each restart's best (``optimizer.polish``), if enabled.

    Returns:
        (points (R, D), objective (R,), gain (R,), evaluations used).
    """
    opt, par = typed.optimizer, typed.parameterization
    gain = np.zeros(len(points))
    if not (opt.polish.enabled and opt.polish.steps > 0):
        return points, objective, gain, 0
    from jaxarrival.search.polish import make_polisher

    polish = make_polisher(par.order, par.nodes, as_observers(pop), model, steps=opt.polish.steps,
                           learning_rate=opt.polish.learning_rate, penalty=opt.polish.penalty,
                           evaluator=ev, observer_tile=opt.observer_tile,
                           tol=model.feasibility_tolerance)
    p_new, j_new, _, gain = (np.asarray(a) for a in polish(jnp.asarray(points)))
    log.info("polish gained %s awakenings per restart", np.round(gain, 2).tolist())
    return p_new, j_new, gain, len(points) * opt.polish.steps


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
