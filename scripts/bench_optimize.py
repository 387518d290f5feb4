"""Benchmark the whole GA generation against the batched evaluator alone.

Prints one JSON line: generations per second and evaluations per second of a full GA step
(selection, crossover, mutation, evaluation, survival) for ``--population-size`` individuals x
``--restarts`` restarts (default 256 x 4, K = 201, the 1 728-cell baseline map), the evaluator's
own evaluations per second on the same number of trajectories, and the GA's own share of a
generation (``ga_overhead_pct``; the issue's target is under 10 %).

    .venv/bin/python scripts/bench_optimize.py [--population-size 256] [--restarts 4] [--generations 5]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _setup import load_setup  # noqa: E402  (imports jaxarrival before jax)
import jax  # noqa: E402

from jaxarrival.evaluate import make_batch_evaluator  # noqa: E402
from jaxarrival.search.ga import make_ga  # noqa: E402
from jaxarrival.search.driver import ga_params as _ga_params  # noqa: E402


def _best_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(fn())
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--population-size", type=int, default=256)
    ap.add_argument("--restarts", type=int, default=4)
    ap.add_argument("--generations", type=int, default=5, help="generations per timed chunk")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args()

    typed, model, pop = load_setup("config", args.overrides)
    opt = typed.optimizer
    order, nodes = typed.parameterization.order, typed.parameterization.nodes
    ev = make_batch_evaluator(order, nodes, pop, model, chunk=opt.eval_chunk,
                              observer_tile=opt.observer_tile)
    # the configured GA (conf/optimizer: variation, survival, ...) at the benchmark's size
    ga = make_ga(ev.evaluate, restarts=args.restarts, population_size=args.population_size,
                 n_free=ev.n_free, elite=opt.elite, tournament=opt.tournament,
                 survival=opt.survival, variation=opt.variation)
    params = _ga_params(opt, ev.n_free)
    m = args.restarts * args.population_size

    state = ga.init(jax.random.PRNGKey(0), params)
    t0 = time.perf_counter()
    state, _ = ga.run_chunk(state, params, args.generations)
    jax.block_until_ready(state.population)
    compile_s = time.perf_counter() - t0

    holder = {"state": state}

    def chunk():
        holder["state"], metrics = ga.run_chunk(holder["state"], params, args.generations)
        return holder["state"].population

    t_chunk = _best_time(chunk, args.repeats)
    t_gen = t_chunk / args.generations
    p = jax.random.uniform(jax.random.key(1), (m, ev.n_free))
    jax.block_until_ready(ev.evaluate(p))
    t_eval = _best_time(lambda: ev.evaluate(p), args.repeats)
    print(json.dumps({
        "population_size": args.population_size, "restarts": args.restarts,
        "evaluations_per_generation": m,
        "generations_per_s": round(1.0 / t_gen, 3),
        "ga_evals_per_s": round(m / t_gen, 1),
        "evaluator_evals_per_s": round(m / t_eval, 1),
        "ga_overhead_pct": round(100.0 * (t_gen - t_eval) / t_gen, 2),
        "first_chunk_s_with_compile": round(compile_s, 2),
        "nodes": nodes, "observers": int(len(pop.x_m)), "devices": len(jax.devices()),
        "variation": opt.variation, "survival": opt.survival,
    }), flush=True)


if __name__ == "__main__":
    main()
