"""Benchmark a whole search generation against the batched evaluator alone.

Prints one JSON line: generations per second and evaluations per second of a full generation of
the configured strategy (``optimizer=ga`` by default; ``optimizer=cmaes``, ``optimizer=de``):
ask, evaluation, tell, fused by the driver, for ``--population-size`` candidates x ``--restarts``
restarts (default 256 x 4, K = 201, the 1 728-cell baseline map), the evaluator's own evaluations
per second on the same number of trajectories, and the strategy's own share of a generation
(``strategy_overhead_pct``).

    .venv/bin/python scripts/bench_optimize.py [--population-size 256] [--restarts 4] [--generations 5] [optimizer=cmaes]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _setup import load_setup  # noqa: E402  (imports jaxarrival before jax)
import jax  # noqa: E402

from jaxarrival.evaluate import make_batch_evaluator  # noqa: E402
from jaxarrival.search.assemble import make_strategy  # noqa: E402
from jaxarrival.search.driver import make_runner  # noqa: E402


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

    # the evaluator's throughput, through the fixed-order CMA-ES loop (overrides may change it)
    typed, model, pop = load_setup("config", ["optimizer=cmaes", *args.overrides])
    opt = typed.optimizer
    order, nodes = typed.parameterization.order, typed.parameterization.nodes
    ev = make_batch_evaluator(order, nodes, pop, model, chunk=opt.eval_chunk,
                              observer_tile=opt.observer_tile)
    # the configured strategy (conf/optimizer: optimizer=ga, cmaes, de) at the benchmark's size
    opt = dataclasses.replace(opt, restarts=args.restarts, population_size=args.population_size)
    strategy = make_strategy(opt, ev.n_free, model.feasibility_tolerance)
    runner = make_runner(strategy, ev.evaluate)
    m = args.restarts * args.population_size

    carry, _ = runner.run_chunk(runner.init(jax.random.PRNGKey(0)), 1)  # the initial population
    t0 = time.perf_counter()
    carry, _ = runner.run_chunk(carry, args.generations)
    jax.block_until_ready(carry)
    compile_s = time.perf_counter() - t0

    holder = {"carry": carry}

    def chunk():
        holder["carry"], metrics = runner.run_chunk(holder["carry"], args.generations)
        return holder["carry"]

    t_chunk = _best_time(chunk, args.repeats)
    t_gen = t_chunk / args.generations
    p = jax.random.uniform(jax.random.key(1), (m, ev.n_free))
    jax.block_until_ready(ev.evaluate(p))
    t_eval = _best_time(lambda: ev.evaluate(p), args.repeats)
    print(json.dumps({
        "population_size": args.population_size, "restarts": args.restarts,
        "evaluations_per_generation": m,
        "generations_per_s": round(1.0 / t_gen, 3),
        "strategy": strategy.name,
        "search_evals_per_s": round(m / t_gen, 1),
        "evaluator_evals_per_s": round(m / t_eval, 1),
        "strategy_overhead_pct": round(100.0 * (t_gen - t_eval) / t_gen, 2),
        "first_chunk_s_with_compile": round(compile_s, 2),
        "nodes": nodes, "observers": int(len(pop.x_m)), "devices": len(jax.devices()),
    }), flush=True)


if __name__ == "__main__":
    main()
