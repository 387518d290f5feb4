"""From a typed optimiser config to the pieces the search takes: the one place that reads it.

:func:`plan_search` builds, once, the strategy (the registered kind ``optimizer.strategy``
names, wrapped into the front's slots for two or three ``objectives``), the batched evaluator,
the stop rule, the run's key and seeds, the progress monitor and the finalisation step. The
search loop (:func:`jaxarrival.search.driver.run_search`) and the finalisation
(:mod:`jaxarrival.search.finalise`, :mod:`jaxarrival.search.front`) take these, never the config.
"""

from __future__ import annotations

import dataclasses
import inspect
import logging
from functools import partial
from typing import Callable, NamedTuple, Optional

import jax
import numpy as np

from jaxarrival.config.checks import anchor_counts
from jaxarrival.evaluate import (
    as_observers,
    make_batch_evaluator,
    normalised_from_control_points,
    straight_line_control_points,
)
from jaxarrival.registry import lookup
from jaxarrival.search.base import SearchSpace, Strategy
from jaxarrival.search.driver import Monitor, SearchRun, StopRule, run_search, single_objective_monitor
from jaxarrival.search.finalise import Polish, SearchResult, finalise, reevaluate_float64
from jaxarrival.search.front import finalise_front, front_evaluator, front_monitor, objective_row
from jaxarrival.search.pareto import make_epsilon_front
from jaxarrival.search.polish import make_polisher
from jaxarrival.search.refine import (
    has_coarse_levels,
    has_last_slots,
    last_level_nodes,
    levels_of,
    stage_text,
)
from jaxarrival.search.tracks import corridor_seeds

log = logging.getLogger("jaxarrival.optimize")


class SearchPlan(NamedTuple):
    """Everything a search needs, built once from the config (see :func:`plan_search`)."""

    strategy: Strategy       # the (possibly front-wrapped) strategy
    evaluate: Callable       # (M, D) -> fitness arrays, jit-safe
    rule: StopRule
    key: jax.Array           # (2,) uint32: PRNGKey(optimizer.seed)
    seeds: Optional[np.ndarray]  # (S, D) points the first candidates contain, or None
    checkpoint_every: int    # generations per chunk
    dtype: object            # the search precision
    monitor: Monitor
    finalise: Callable       # SearchRun -> SearchResult
    costs: Optional[tuple] = None  # relative cost of an evaluation on each evaluator (their
    #                                segments), where there are several (refine's coarse levels)


def is_front_run(cfg) -> bool:
    """Whether ``objectives`` asks for a Pareto front (two or three objectives)."""
    return len(getattr(cfg, "objectives", ("awakenings",))) > 1


def make_strategy(opt, n_free: int, tol: float, space: Optional[SearchSpace] = None) -> Strategy:
    """The registered strategy ``optimizer.strategy`` names, built from the optimizer settings.

    A builder that takes a ``space`` keyword (the multilevel :mod:`jaxarrival.search.refine`)
    is given the :class:`jaxarrival.search.base.SearchSpace`; the others are not.
    """
    build = lookup("optimizer", opt.strategy).build
    if "space" in inspect.signature(build).parameters:
        return build(opt, n_free, tol, space=space)
    return build(opt, n_free, tol)


def search_order(cfg) -> int:
    """The order of the routes the search returns and every report uses: ``parameterization.order``,
    or the finest level of a strategy that refines the order (``optimizer.max_order``)."""
    opt, order = cfg.optimizer, cfg.parameterization.order
    return int(opt.search_order(order)) if hasattr(opt, "search_order") else int(order)


def search_space(cfg, model, pop=None) -> SearchSpace:
    """The :class:`jaxarrival.search.base.SearchSpace` of a config and its model; with the
    population, and ``optimizer.corridor_seeds`` > 0 (refine), the corridor starting routes
    (:func:`jaxarrival.search.tracks.corridor_seeds`)."""
    order = int(cfg.parameterization.order)
    ends, lo, hi = (np.asarray(a) for a in (model.end_points_m, model.box.lo, model.box.hi))
    count = int(getattr(cfg.optimizer, "corridor_seeds", 0) or 0)
    starts = None
    if pop is not None and count > 0:
        if is_front_run(cfg):
            count = min(count, int(cfg.pareto.slots))
        starts = corridor_seeds(pop, ends, lo, hi, order, count)
    return SearchSpace(order=order, ends_m=ends, lo=lo, hi=hi, starts=starts,
                       nodes=int(cfg.parameterization.nodes))


def make_search_strategy(cfg, n_free: int, tol: float, space: Optional[SearchSpace] = None) -> Strategy:
    """The configured strategy; in a front run wrapped by
    :func:`jaxarrival.search.pareto.make_epsilon_front` with ``pareto.slots`` restarts of
    ``pareto.population_size`` each."""
    opt = cfg.optimizer
    if not is_front_run(cfg):
        return make_strategy(opt, n_free, tol, space)
    size = cfg.pareto.population_size or opt.population_size
    sizes = dict(restarts=cfg.pareto.slots, population_size=size)
    if hasattr(opt, "share_routes") and opt.share_routes is None:
        sizes["share_routes"] = False  # a front's slots solve different problems (search.refine)
    if has_coarse_levels(opt, cfg.parameterization.nodes):
        # the archive compares the values of every level: one fidelity for all of them
        log.info("optimizer.coarse_nodes=%s is for one-objective runs: this front scores every "
                 "level on parameterization.nodes (%d)", opt.coarse_nodes, cfg.parameterization.nodes)
        sizes["coarse_nodes"] = None
        sizes["last_nodes"] = None
    if has_last_slots(opt):
        # every slot holds its own front point: the last level keeps them all
        log.info("optimizer.last_restarts / last_population_size are for one-objective runs: this "
                 "front's last level keeps its %d slots of %d", sizes["restarts"],
                 sizes["population_size"])
    if hasattr(opt, "last_restarts"):
        sizes["last_restarts"] = None
        sizes["last_population_size"] = None
    inner = make_strategy(dataclasses.replace(opt, **sizes), n_free, tol, space)
    reference = None if cfg.pareto.reference is None else np.asarray(cfg.pareto.reference, np.float64)
    return make_epsilon_front(inner, cfg.objectives, archive_size=cfg.pareto.archive, tol=tol,
                              reference=reference, scalarisation=cfg.pareto.scalarisation,
                              anchors=anchor_counts(cfg))


def stop_rule(opt, pareto=None) -> StopRule:
    """The optimizer's stop rule; in a front run (``pareto`` given) with
    ``pareto.evaluations_per_slot`` set, the evaluation budget is slots x that instead."""
    evaluations = opt.max_evaluations
    if pareto is not None and pareto.evaluations_per_slot is not None:
        evaluations = pareto.slots * pareto.evaluations_per_slot
    return StopRule(generations=opt.generations, evaluations=evaluations,
                    seconds=opt.max_seconds, stall_generations=opt.stall_generations,
                    stall_tolerance=opt.stall_tolerance)


def make_polish(cfg, pop, model, ev) -> Optional[Polish]:
    """The optax polish of ``optimizer.polish`` (None where it is off)."""
    opt, par = cfg.optimizer, cfg.parameterization
    if not (opt.polish.enabled and opt.polish.steps > 0):
        return None
    run = make_polisher(search_order(cfg), par.nodes, as_observers(pop), model, steps=opt.polish.steps,
                        learning_rate=opt.polish.learning_rate, penalty=opt.polish.penalty,
                        evaluator=ev, observer_tile=opt.observer_tile,
                        tol=model.feasibility_tolerance)
    return Polish(run=run, steps=opt.polish.steps)


def straight_line_objectives(cfg, pop, model) -> list[float]:
    """The straight line's objectives in float64 (the reference route; it is infeasible)."""
    order, nodes = search_order(cfg), cfg.parameterization.nodes
    p = normalised_from_control_points(straight_line_control_points(model, order), model)
    rep = reevaluate_float64(p[None], order, nodes, pop, model)[0]["report"]
    return objective_row(rep, cfg.objectives)


def plan_search(cfg, pop, model) -> SearchPlan:
    """Build everything the search needs from a validated :class:`jaxarrival.config.OptimizeConfig`.

    Args:
        cfg: the typed, checked optimiser config.
        pop: the :class:`jaxarrival.populations.Population`.
        model: the :class:`jaxarrival.model.Model`.

    Raises:
        InputError: a front objective the aircraft cannot compute (fuel without a fuel model).
    """
    opt, par = cfg.optimizer, cfg.parameterization
    tol = model.feasibility_tolerance
    order = search_order(cfg)
    ev = make_batch_evaluator(order, par.nodes, pop, model, chunk=opt.eval_chunk,
                              observer_tile=opt.observer_tile)
    strategy = make_search_strategy(cfg, ev.n_free, tol, search_space(cfg, model, pop))
    reevaluate = partial(reevaluate_float64, order=order, nodes=par.nodes, pop=pop, model=model)
    seeds = None
    if opt.seed_straight_line:
        line = straight_line_control_points(model, order)
        seeds = np.clip(normalised_from_control_points(line, model), 0.0, 1.0)[None, :]
    common = dict(strategy=strategy, key=jax.random.PRNGKey(int(opt.seed)), seeds=seeds,
                  checkpoint_every=opt.checkpoint_every, dtype=ev.dtype)
    if is_front_run(cfg):
        return SearchPlan(
            evaluate=front_evaluator(ev, cfg.objectives), rule=stop_rule(opt, cfg.pareto),
            monitor=front_monitor(), **common,
            finalise=lambda run: finalise_front(
                run, strategy, cfg.objectives, reevaluate,
                straight_line_objectives(cfg, pop, model), cfg.pareto.chosen_points))
    polish = make_polish(cfg, pop, model, ev)
    # the search's evaluators, each built once and only where used: where the strategy ranks by
    # the feasibility rules alone, the noise of the candidates that break a limit is not
    # computed (they rank by their violation); the limits are always on parameterization.nodes
    built = {}

    def search_evaluate(nodes: int) -> Callable:
        if nodes not in built:
            built[nodes] = (ev if nodes == par.nodes and strategy.feasibility_tol is None else
                            make_batch_evaluator(order, nodes, pop, model, chunk=opt.eval_chunk,
                                                 observer_tile=opt.observer_tile,
                                                 check_nodes=par.nodes,
                                                 feasible_only=strategy.feasibility_tol)).evaluate
        return built[nodes]

    costs = None
    coarse, last = par.nodes, par.nodes  # the nodes of the levels but the last, and of the last
    if strategy.fidelity is not None:  # refine's coarse levels or last level of other slots
        if has_coarse_levels(opt, par.nodes):  # (search.refine.level_fidelity)
            coarse, last = int(opt.coarse_nodes), last_level_nodes(opt, par.nodes)
        evaluate = tuple(search_evaluate(k) for k in (last, coarse))
        costs = (last - 1, coarse - 1)  # the noise costs per segment
    else:
        evaluate = search_evaluate(par.nodes)
        if getattr(opt, "last_nodes", None) is not None and opt.last_nodes < par.nodes:
            log.info("optimizer.last_nodes=%s is used with coarse levels only (optimizer.coarse_nodes "
                     "below parameterization.nodes): every level on parameterization.nodes (%d)",
                     opt.last_nodes, par.nodes)
    stage = levels = live = None
    if hasattr(opt, "levels"):  # a multilevel search (search.refine): the level in the progress
        orders = opt.levels(par.order)
        stage = lambda carry: stage_text(carry.state, orders)  # noqa: E731
        if strategy.stages is not None:  # the slots searching at the level (fewer at the last)
            live = lambda carry: strategy.stages[int(np.asarray(carry.state.level))][0]  # noqa: E731
        levels = partial(levels_of, orders=orders,
                         per_generation=strategy.restarts * strategy.population_size,
                         mixed=has_coarse_levels(opt, par.nodes),
                         nodes=(coarse,) * (len(orders) - 1) + (last,),
                         shapes=strategy.stages)
    straight = np.clip(normalised_from_control_points(straight_line_control_points(model, order), model),
                       0.0, 1.0)
    return SearchPlan(
        evaluate=evaluate, rule=stop_rule(opt), monitor=single_objective_monitor(stage, live=live),
        costs=costs,
        **common, finalise=lambda run: finalise(run, strategy, reevaluate, polish=polish,
                                                fuel=ev.fuel, levels=levels, reference=straight))


def run_plan(plan: SearchPlan, *, carry=None, convergence=None,
             on_chunk: Optional[Callable] = None,
             on_search_end: Optional[Callable] = None,
             progress: Optional[Callable] = None) -> SearchRun:
    """The plan's search loop: :func:`jaxarrival.search.driver.run_search` with every input the
    plan holds; ``carry``, ``convergence`` and the callbacks as there."""
    return run_search(plan.strategy, plan.evaluate, plan.rule, plan.key, seeds=plan.seeds,
                      carry=carry, convergence=convergence, checkpoint_every=plan.checkpoint_every,
                      dtype=plan.dtype, monitor=plan.monitor, on_chunk=on_chunk,
                      on_search_end=on_search_end, progress=progress, costs=plan.costs)


def search(cfg, pop, model, *, carry=None, convergence=None, on_chunk: Optional[Callable] = None,
           on_search_end: Optional[Callable] = None) -> SearchResult:
    """The whole search of a config in one call, writing no file: :func:`plan_search`, then
    :func:`jaxarrival.search.driver.run_search`, then the plan's finalisation.

    Args:
        cfg: the typed, checked :class:`jaxarrival.config.OptimizeConfig`.
        pop, model: the population and the model.
        carry, convergence: a checkpointed state and its rows to continue from (None: fresh).
        on_chunk, on_search_end: as for :func:`jaxarrival.search.driver.run_search`.

    Returns:
        The :class:`jaxarrival.search.finalise.SearchResult` (float64 numbers).
    """
    plan = plan_search(cfg, pop, model)
    run = run_plan(plan, carry=carry, convergence=convergence, on_chunk=on_chunk,
                   on_search_end=on_search_end)
    return plan.finalise(run)
