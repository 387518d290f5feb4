"""A front run around the search loop: its evaluator, its progress, its finalisation, its figures.

A run with two or three ``objectives`` searches with the front strategy
(:func:`jaxarrival.search.pareto.make_epsilon_front`). This module holds what such a run adds
around :func:`jaxarrival.search.driver.run_search`: the evaluator that gives every objective
from one pass (:func:`front_evaluator`), the progress line and the hypervolume column of the
convergence rows (:func:`front_monitor`), and the finalisation (:func:`finalise_front`): the
archive re-evaluated in float64, the feasible non-dominated points kept, the knee and the chosen
points. The front's host-side figures (hypervolume, knee, chosen points) are exact NumPy.
"""

from __future__ import annotations

import logging
import math
from typing import Callable

import jax.numpy as jnp
import numpy as np

from jaxarrival.errors import InputError
from jaxarrival.search.driver import Monitor, SearchRun, generations_done
from jaxarrival.search.finalise import SearchResult, rank_finalists
from jaxarrival.registry import lookup_objective
from jaxarrival.search.objectives import report_value

log = logging.getLogger("jaxarrival.optimize")


def front_evaluator(ev, objectives) -> Callable:
    """(M, D) -> (awakenings, max_violation, flight_time_s, fuel_kg), each (M,), jit-safe.

    Fuel comes from the same pass as the awakenings (``BatchEvaluator.with_fuel``) where an
    objective needs it; otherwise the fuel column is zeros and the pass computes no fuel.

    Raises:
        InputError: an objective that needs fuel, with an aircraft that has no fuel model.
    """
    needs_fuel = [n for n in objectives if lookup_objective(n).needs_fuel]
    if needs_fuel and ev.with_fuel is None:
        raise InputError(f"objectives: {needs_fuel[0]} needs an aircraft with a fuel model (this "
                         "aircraft has none, see its fuel_note)")
    if needs_fuel:
        return ev.with_fuel

    def evaluate(p):
        j, mv, tf = ev.evaluate(p)
        return j, mv, tf, jnp.zeros_like(j)

    return evaluate


def objective_row(rep, names) -> list[float]:
    """A float64 report's objectives in ``names``' order (not computable -> inf)."""
    return [report_value(lookup_objective(n), rep) for n in names]


def pareto_filter(f: np.ndarray) -> np.ndarray:
    """(F,) bool: the rows of f (F, m) no other row dominates (first of equal rows kept)."""
    f = np.asarray(f, np.float64)
    keep = np.ones(len(f), bool)
    for i in range(len(f)):
        le = np.all(f <= f[i], axis=1)
        lt = np.any(f < f[i], axis=1)
        same = np.all(f == f[i], axis=1) & (np.arange(len(f)) < i)
        keep[i] = not np.any((le & lt) | same)
    return keep


def front_monitor() -> Monitor:
    """A front run's progress: the archive's size and hypervolume, the latter also as one more
    convergence column (on each chunk's last generation, NaN on the others)."""

    def chunk(carry, metrics, rows, restarts):
        _, f_now = front(carry.state)
        hv = hypervolume(f_now, np.asarray(carry.state.hypervolume_reference))
        g = rows[-1, 0]
        hv_col = np.where(rows[:, 0] == g, hv, np.nan)[:, None]  # the chunk's last generation
        return (np.concatenate([rows, hv_col], axis=1),
                f"front of {len(f_now)} points | hypervolume {hv:.6g}")

    return Monitor(1, chunk)


def finalise_front(run: SearchRun, strategy, objectives, reevaluate: Callable,
                   straight_line: list, chosen_points: int) -> SearchResult:
    """A front run's :class:`SearchResult`: the archive re-evaluated in float64, the points
    feasible and non-dominated in float64 kept; ``finalists`` are the front points (sorted by
    the first objective), ``best_restart`` the knee.

    Args:
        run: what :func:`jaxarrival.search.driver.run_search` returned.
        strategy: the front strategy that ran.
        objectives: the objectives' names.
        reevaluate: points (F, D) -> float64 finalists
            (:func:`jaxarrival.search.finalise.reevaluate_float64` bound to the run's problem).
        straight_line: the straight line's objectives in float64 (the reference route).
        chosen_points: how many front points to choose for the figures (``pareto.chosen_points``).
    """
    names, carry = list(objectives), run.carry
    x, f32 = front(carry.state)
    reports = reevaluate(x)
    f64 = np.asarray([objective_row(r["report"], names) for r in reports]).reshape(-1, len(names))
    feasible = np.asarray([r["feasible"] for r in reports], bool)
    keep = np.flatnonzero(feasible)
    keep = keep[pareto_filter(f64[keep])] if len(keep) else keep
    keep = keep[np.lexsort(f64[keep].T[::-1])] if len(keep) else keep
    dropped = len(x) - len(keep)
    if dropped:
        log.info("%d of %d archive points are infeasible or dominated in float64: dropped",
                 dropped, len(x))
    finalists = [reports[i] for i in keep]
    fk = f64[keep]
    reference = np.asarray(carry.state.hypervolume_reference, np.float64)
    knee = knee_index(fk) if len(fk) else None
    chosen = chosen_indices(fk, chosen_points, knee) if len(fk) else []
    slots = strategy.best(carry.state)
    info = dict(
        objectives=names, values=fk, values_float32=f32[keep] if len(keep) else f32[:0],
        reference=reference, hypervolume=hypervolume(fk, reference), knee=knee, chosen=chosen,
        straight_line=list(straight_line),
        slot_objective=np.asarray(slots.objective, np.float64),
        slot_violation=np.asarray(slots.violation, np.float64),
        caps=np.asarray(carry.state.caps, np.float64), archive_points=int(len(x)))
    if not finalists:  # nothing feasible found: report the slots' bests so the run still says so
        pts = np.asarray(slots.x)
        finalists = reevaluate(pts)
        best_r = rank_finalists(finalists)[0]
        points = pts
    else:
        best_r, points = knee, x[keep]
    return SearchResult(
        finalists=finalists, best_restart=best_r, points=points,
        search_objective=float(f32[keep][knee, 0]) if len(keep) else math.inf,  # knee's, float32
        polish_gain=np.zeros(len(finalists)),
        evaluations=generations_done(run.convergence) * run.per_generation,
        search_seconds=run.search_seconds, generations_here=run.generations_here,
        per_generation=run.per_generation, carry=carry, convergence=run.convergence,
        stop_reason=run.stop_reason, strategy=run.strategy, search_fuel_kg=None, front=info)


def front(state) -> tuple[np.ndarray, np.ndarray]:
    """The archive's points as NumPy: (x (F, D), f (F, m)), sorted by the first objective."""
    ok = np.asarray(state.archive_ok)
    x, f = np.asarray(state.archive_x)[ok], np.asarray(state.archive_f)[ok]
    order = np.lexsort(f.T[::-1])
    return x[order], f[order]


def hypervolume(f: np.ndarray, reference: np.ndarray) -> float:
    """Exact hypervolume dominated by the points f (F, m), m <= 3, up to ``reference`` (m,).

    Points not strictly better than the reference in every objective add nothing. Two objectives:
    the sum of the staircase's rectangles; three: slices along the third objective, each a 2-D
    staircase (Fonseca, Paquete & Lopez-Ibanez 2006's setting; exact, O(F^2 log F)).
    """
    f = np.asarray(f, np.float64).reshape(-1, len(reference))
    ref = np.asarray(reference, np.float64)
    f = f[np.all(f < ref, axis=1) & np.all(np.isfinite(f), axis=1)]
    if len(f) == 0:
        return 0.0
    if f.shape[1] == 1:
        return float(ref[0] - f[:, 0].min())
    if f.shape[1] == 2:
        f = f[np.argsort(f[:, 0], kind="stable")]
        best_y, area = ref[1], 0.0
        for i in range(len(f)):
            if f[i, 1] < best_y:
                area += (ref[0] - f[i, 0]) * (best_y - f[i, 1])
                best_y = f[i, 1]
        return float(area)
    f = f[np.argsort(f[:, -1], kind="stable")]
    total = 0.0
    for i in range(len(f)):
        top = ref[-1] if i == len(f) - 1 else f[i + 1, -1]
        if top > f[i, -1]:
            total += hypervolume(f[: i + 1, :-1], ref[:-1]) * (top - f[i, -1])
    return float(total)


def knee_index(f: np.ndarray) -> int:
    """The knee of a front (F, m): the point farthest from the hyperplane through the
    extremes in objectives scaled to [0, 1] (Das 1999's normal-boundary knee; for two
    objectives, the farthest point below the chord between the two ends)."""
    f = np.asarray(f, np.float64)
    if len(f) <= 2:
        return 0
    lo, hi = f.min(axis=0), f.max(axis=0)
    g = (f - lo) / np.where(hi > lo, hi - lo, 1.0)
    # distance below the plane sum(g) = 1 through the unit points (each objective's best at 0)
    return int(np.argmax(1.0 - g.sum(axis=1)))


def chosen_indices(f: np.ndarray, count: int, knee: int) -> list[int]:
    """``count`` points of a front f (F, m): both ends of the first objective, the knee, then
    greedily the point farthest (objectives scaled to [0, 1]) from those already chosen."""
    f = np.asarray(f, np.float64)
    n = len(f)
    if n <= count:
        return list(range(n))
    lo, hi = f.min(axis=0), f.max(axis=0)
    g = (f - lo) / np.where(hi > lo, hi - lo, 1.0)
    picks = [int(np.argmin(f[:, 0])), int(np.argmax(f[:, 0])), int(knee)]
    picks = list(dict.fromkeys(picks))[:count]
    while len(picks) < count:
        gap = np.min(np.linalg.norm(g[:, None, :] - g[None, picks, :], axis=-1), axis=1)
        picks.append(int(np.argmax(gap)))
    return sorted(picks)
