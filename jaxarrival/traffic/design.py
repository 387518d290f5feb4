"""Designing a night's routes together, in rounds (``night.design=rounds``, the default).

A night's routes interact only where their noise meets the same people, so the night is nearly
separable by route: a search over the whole vector at once (``night.design=joint``) spends its
budget on a space three times the size of one route's and converges slowly. Rounds keep each
search at one route's size and still let every route see the others:

1. **Alone**: each route is designed for its own movements as if nothing else flew (its own
   night's objective), ``optimizer.max_evaluations`` evaluations of its flights. This is
   exactly the search of a traffic file holding that route alone, with the same seed.
2. **Against the others** (``night.rounds`` - 1 more rounds): route by route, the route is
   searched again with the rest of the night held fixed (its exposure joins the route's in
   L_night; its awakenings, a constant, are left out of the search's values:
   :class:`jaxarrival.traffic.night.Background`), drawing from the route's name
   (:func:`route_key`: the same draws alone or in a night), starting
   at its current design with the step ``night.refine_sigma`` and no restarts in place (a local
   search; the current design is one of the first candidates), ``night.refine_share`` x
   ``optimizer.max_evaluations`` evaluations; each route's new design is in force for the routes
   after it (Gauss-Seidel).

After every round the whole night is evaluated in float64; the best night of any round, by the
feasibility rules, is the answer, so a night designed together is never worse than the routes
designed alone (round 1) on the night's objective. Every evaluation is of the route's flights
only (the fixed rest costs nothing), so a round costs one whole-night search's evaluations of
flights per ``max_evaluations``. Each finished route search is kept in ``rounds.npz``: an
interrupted run resumes at the route it was searching, bit-identically.
"""

from __future__ import annotations

import dataclasses
import logging
import zlib
from pathlib import Path
from typing import Callable, NamedTuple

import jax
import numpy as np

from jaxarrival.errors import InputError
from jaxarrival.io.atomic import atomic_write_bytes
from jaxarrival.search.cmaes import started_at
from jaxarrival.traffic.night import Background, make_layout, make_night_evaluator, rank_nights

log = logging.getLogger("jaxarrival.traffic")

ROUNDS_NPZ = "rounds.npz"


class Block(NamedTuple):
    """One route's share of a night: its flights and its slice of the night's vector."""

    route: str
    flights: tuple   # indices into the night's flights
    start: int       # its slice of the night's vector: [start, start + size)
    size: int


def route_blocks(flights, layout) -> list[Block]:
    """Each route's flights and vector slice (a route's parameters are contiguous, as
    :func:`jaxarrival.traffic.night.make_layout` lays them out)."""
    out, names = [], list(dict.fromkeys(f.route.name for f in flights))
    for name in names:
        idx = tuple(i for i, f in enumerate(flights) if f.route.name == name)
        used = np.unique(np.concatenate([np.asarray(layout.index[i]).ravel() for i in idx]))
        start, size = int(used.min()), int(used.size)
        assert np.array_equal(used, np.arange(start, start + size)), "a route's parameters are contiguous"
        out.append(Block(name, idx, start, size))
    return out


def route_key(key, rnd: int, route: str):
    """The random key of ``route``'s search in round ``rnd`` (> 0): from the route's name, not
    its place in the file, so that a route searches with the same draws whether the night holds
    it alone or with others (common random numbers: designed together and alone then differ
    only by what the route sees of the rest)."""
    stream = zlib.crc32(route.encode("utf-8")) & 0x7FFFFFFF
    return jax.random.fold_in(jax.random.fold_in(key, rnd), stream)


def background_of(reports, counts, skip, residents) -> Background:
    """The fixed rest of a night from its flights' float64 reports (``skip``: the flights being
    searched)."""
    n = residents.shape[0]
    energy, awake = np.zeros(n), 0.0
    for i, (rep, c) in enumerate(zip(reports, counts)):
        if i in skip:
            continue
        energy += c * np.power(10.0, np.asarray(rep.sel_db, np.float64) / 10.0)
        awake += c * rep.awakenings
    return Background(energy=energy, awakenings=float(awake))


def save_rounds(path: Path, p: np.ndarray, done: int, candidates: list, conv: np.ndarray,
                digest: str) -> None:
    """``rounds.npz``: the night's vector after ``done`` route searches, each finished round's
    night, the finished searches' convergence rows, the run config's digest; atomically."""
    import io
    buf = io.BytesIO()
    np.savez(buf, p=np.asarray(p, np.float64), done=np.asarray(done),
             candidates=np.asarray(candidates, np.float64).reshape(len(candidates), len(p)),
             convergence=np.asarray(conv, np.float64), config_sha256=np.asarray(digest))
    atomic_write_bytes(path, buf.getvalue())


def load_rounds(path: Path, digest: str, n_free: int):
    """(p, done, candidates, convergence rows) of a ``rounds.npz``, or None where there is none.

    Raises:
        InputError: a damaged file, or one of another run.
    """
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            p, done, cand, saved = z["p"], int(z["done"]), z["candidates"], str(z["config_sha256"])
            conv = z["convergence"]
    except (OSError, ValueError, KeyError) as err:
        raise InputError(f"{path}: damaged or not a rounds file ({err})") from None
    if saved != digest:
        raise InputError(f"{path}: belongs to another run (its config differs); use a new directory")
    if p.shape != (n_free,) or (cand.size and cand.shape[1] != n_free):
        raise InputError(f"{path}: holds a night of {p.shape} parameters, this night has {n_free}")
    return p, done, [c for c in cand], conv


def design_in_rounds(flights, layout, typed, obs, pop, params, objective: str, tie: float,
                     search_block: Callable, reevaluate: Callable, rounds_path: Path,
                     digest: str, key, on_search: Callable = lambda conv: None) -> tuple[list, list]:
    """Run the rounds (see the module docstring).

    Args:
        flights, layout: the night's flights and vector.
        typed: the typed config (``night`` and ``optimizer`` settings).
        obs, pop, params: the observers, the population and the night's numbers.
        objective, tie: what is minimised (``hsd`` with its tie-break, or ``awakenings``).
        search_block: (strategy, evaluate, key, seeds, evaluations) -> (each slot's best point
            (R, D_r), the search's convergence rows) of one route's search.
        reevaluate: (flights, layout, points (F, D)) -> their float64 NightReports.
        rounds_path, digest: where finished route searches are kept, and the run's config digest.
        key: the run's key (each route's first search uses it as a one-route run does).
        on_search: called with the convergence rows so far after each finished route search.

    Returns:
        (candidates: the night's vector after each round, their float64 NightReports).
    """
    from jaxarrival.registry import lookup

    opt, night = typed.optimizer, typed.night
    blocks = route_blocks(flights, layout)
    n_rounds = int(night.rounds)
    counts = [f.count for f in flights]
    residents = np.asarray(pop.residents, np.float64)
    p, done, candidates, conv = np.full(layout.n_free, 0.5), 0, [], np.zeros((0, 6))
    saved = load_rounds(rounds_path, digest, layout.n_free)
    if saved is not None:
        p, done, candidates, conv = saved
        log.info("rounds: resuming after %d of %d route searches", done, n_rounds * len(blocks))
    step = 0
    for rnd in range(n_rounds):
        for b in blocks:
            if step < done:  # finished before an interruption
                step += 1
                continue
            sub = [flights[i] for i in b.flights]
            sub_layout = make_layout(sub, layout.order, night.track)
            if rnd == 0:  # alone: exactly a one-route run's search
                bg, settings, seeds, evals, bkey = None, opt, None, opt.max_evaluations, key
            else:  # against the rest of the night as it stands now
                reports = reevaluate(flights, layout, p[None])[0].flights
                bg = background_of([r.report for r in reports], counts, set(b.flights), residents)
                evals = max(1, int(round(float(night.refine_share) * opt.max_evaluations)))
                # a local search around the design: its step, and no restart away from it
                local = {k: v for k, v in (("sigma0", float(night.refine_sigma)), ("restart_in_place", False))
                         if hasattr(opt, k)}
                settings = dataclasses.replace(opt, **local)
                seeds = p[b.start:b.start + b.size][None]
                bkey = route_key(key, rnd, b.route)
            tol = max(f.model.feasibility_tolerance for f in sub)
            strategy = lookup("optimizer", settings.strategy).build(settings, b.size, tol)
            if rnd > 0:
                strategy = started_at(strategy, seeds[0])
            ev = make_night_evaluator(sub, sub_layout, int(typed.parameterization.nodes), obs, params,
                                      objective, tie, chunk=opt.eval_chunk,
                                      observer_tile=opt.observer_tile, background=bg)
            log.info("round %d of %d, route %r: %d parameters, %s evaluations%s", rnd + 1, n_rounds,
                     b.route, b.size, evals, "" if bg is None else ", the rest of the night fixed")
            elite, rows = search_block(strategy, ev.evaluate, bkey, seeds, evals)
            elite = np.asarray(elite, np.float64)
            if len(rows):  # the searches one after another: generations go on counting
                rows = np.array(rows, np.float64)
                rows[:, 0] += conv[-1, 0] if len(conv) else 0.0
                conv = np.concatenate([conv, rows[:, :6]])
            if rnd == 0:  # the route's own night decides, as a one-route run's finalisation
                nights = reevaluate(sub, sub_layout, elite)
                best = elite[rank_nights(nights, objective, tie)]
            else:  # the whole night decides; the design before this search is a candidate
                trials = np.repeat(p[None], len(elite) + 1, axis=0)
                trials[:len(elite), b.start:b.start + b.size] = elite
                nights = reevaluate(flights, layout, trials)
                best = trials[rank_nights(nights, objective, tie)][b.start:b.start + b.size]
            p = p.copy()
            p[b.start:b.start + b.size] = best
            step += 1
            if b is blocks[-1]:
                candidates.append(p.copy())
            save_rounds(rounds_path, p, step, candidates, conv, digest)
            on_search(conv)
    nights = reevaluate(flights, layout, np.asarray(candidates))
    return candidates, nights
