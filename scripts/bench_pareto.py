"""The front search against pymoo's NSGA-II: hypervolume against evaluations (JSON lines).

    .venv/bin/pip install -e '.[bench]'          # pymoo, for this script only
    .venv/bin/python scripts/bench_pareto.py [--population case1] [--objectives awakenings fuel_kg] \\
        [--seeds 0 1 2] [--budget 20000] [--nsga2-pop 100] [--set pareto.slots=24 ...] [--out FILE]

Both methods drive the same float32 batch evaluator (``make_batch_evaluator``: awakenings,
max_violation, flight time, and openap fuel). Ours is the configured front search
(``objectives=[...]``: the epsilon-constraint slots of ``jaxarrival.search.pareto`` in the fused
``lax.scan`` chunks of the driver, ``optimizer.checkpoint_every`` generations a chunk). NSGA-II is
pymoo's (Deb et al. 2002; its defaults: SBX, polynomial mutation, binary tournament), on the
normalised box [0, 1]^D with ``max_violation - tol <= 0`` as its inequality constraint (pymoo's
feasibility-first rules), the whole population evaluated in one call. For both, the front after
``e`` evaluations is the non-dominated set of every feasible point evaluated so far (for ours the
archive of ``pareto.archive`` points, for NSGA-II an unbounded archive: the more favourable
reading of NSGA-II).

The hypervolume uses one reference point for every run: ``--reference`` or, by default, 1.1 times
the worst value of each objective over the union of all the runs' final fronts. Prints one line
per (method, seed, checkpoint) ``{"curve": ...}``, then per method ``{"summary": ...}`` with the
median hypervolume at the checkpoints every method reached, and the final number of front points.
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
import numpy as np  # noqa: E402

from jaxarrival.evaluate import make_batch_evaluator  # noqa: E402
from jaxarrival.search.assemble import make_search_strategy, make_strategy  # noqa: E402
from jaxarrival.search.driver import make_runner  # noqa: E402
from jaxarrival.search.finalise import reevaluate_float64  # noqa: E402
from jaxarrival.search.front import front, front_evaluator, hypervolume, pareto_filter  # noqa: E402
from jaxarrival.registry import lookup_objective  # noqa: E402
from jaxarrival.search.pareto import MOFitness, objective_values  # noqa: E402

_COL = {"awakenings": 0, "flight_time_s": 2, "fuel_kg": 3}


def run_chunks(runner, carry, per_gen: int, every: int, budget: int, after=None):
    """Run chunks of ``every`` generations until ``budget`` evaluations; returns (carry,
    [after(evaluations, seconds since the start, carry) per chunk])."""
    gens, out = 0, []
    t0 = time.perf_counter()
    while gens * per_gen < budget:
        n = min(every, -(-(budget - gens * per_gen) // per_gen))
        carry, _ = runner.run_chunk(carry, n)
        jax.block_until_ready(carry)
        gens += n
        out.append((after or (lambda e, s, c: (e, s)))(gens * per_gen, time.perf_counter() - t0, carry))
    return carry, out


def run_ours(typed, model, pop, seed: int, budget: int):
    """[(evaluations, seconds, front (F, m))] after every chunk of the front search."""
    import dataclasses

    opt = dataclasses.replace(typed.optimizer, seed=seed)
    typed = dataclasses.replace(typed, optimizer=opt)
    order, nodes = typed.parameterization.order, typed.parameterization.nodes
    ev = make_batch_evaluator(order, nodes, pop, model, chunk=opt.eval_chunk,
                              observer_tile=opt.observer_tile)
    strategy = make_search_strategy(typed, ev.n_free, model.feasibility_tolerance)
    runner = make_runner(strategy, front_evaluator(ev, typed.objectives), ev.dtype)
    per_gen = strategy.restarts * strategy.population_size
    _, out = run_chunks(runner, runner.init(jax.random.PRNGKey(seed)), per_gen, opt.checkpoint_every, budget,
                        lambda e, s, c: (e, s, front(c.state)[1]))
    return out


def run_optimum(typed, model, pop, seed: int, budget: int, objective: str):
    """One objective alone with the configured single-objective strategy (``optimizer.restarts``
    restarts side by side, the same runner as a single-objective run): each restart's best,
    re-evaluated in float64, as {"restarts": [...], "best": ..., "evaluations", "seconds"}."""
    import dataclasses


    opt = dataclasses.replace(typed.optimizer, seed=seed)
    order, nodes = typed.parameterization.order, typed.parameterization.nodes
    ev = make_batch_evaluator(order, nodes, pop, model, chunk=opt.eval_chunk,
                              observer_tile=opt.observer_tile)
    four = front_evaluator(ev, typed.objectives)

    def evaluate(p):
        fit = MOFitness(*four(p))
        return objective_values(fit, [lookup_objective(objective)])[..., 0], fit.violation, fit.flight_time

    strategy = make_strategy(opt, ev.n_free, model.feasibility_tolerance)
    runner = make_runner(strategy, evaluate, ev.dtype)
    per_gen = strategy.restarts * strategy.population_size
    carry, out = run_chunks(runner, runner.init(jax.random.PRNGKey(seed)), per_gen, opt.checkpoint_every, budget)
    evaluations, seconds = out[-1]
    reports = reevaluate_float64(np.asarray(strategy.best(carry.state).x), order, nodes, pop, model)
    values = [{"awakenings": r["report"].awakenings, "fuel_kg": r["report"].fuel_kg,
               "flight_time_s": r["report"].flight_time_s, "feasible": bool(r["feasible"]),
               "control_points_normalised": r["p"].tolist()}
              for r in reports]
    ok = [v[objective] for v in values if v["feasible"] and v[objective] is not None]
    return {"restarts": values, "best": min(ok) if ok else None, "evaluations": evaluations,
            "seconds": seconds}


def run_nsga2(typed, model, pop, seed: int, budget: int, pop_size: int):
    """[(evaluations, seconds, front (F, m))] after every NSGA-II generation (pymoo)."""
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.problem import Problem
    from pymoo.optimize import minimize
    from pymoo.termination import get_termination

    opt = typed.optimizer
    order, nodes = typed.parameterization.order, typed.parameterization.nodes
    ev = make_batch_evaluator(order, nodes, pop, model, chunk=opt.eval_chunk,
                              observer_tile=opt.observer_tile)
    evaluate = jax.jit(front_evaluator(ev, typed.objectives))
    cols = [_COL[n] for n in typed.objectives]
    tol = model.feasibility_tolerance
    seen = {"f": np.zeros((0, len(cols))), "evals": 0}
    out = []
    t0 = [None]

    class Arrival(Problem):
        def __init__(self):
            super().__init__(n_var=ev.n_free, n_obj=len(cols), n_ieq_constr=1, xl=0.0, xu=1.0)

        def _evaluate(self, x, out_, *args, **kwargs):
            if t0[0] is None:
                t0[0] = time.perf_counter()
            r = [np.asarray(a, np.float64) for a in evaluate(np.asarray(x, np.float32))]
            f = np.stack([r[c] for c in cols], 1)
            viol = np.where(np.isfinite(r[1]), r[1], 1e30)
            f = np.where(np.isfinite(f), f, 1e30)
            out_["F"], out_["G"] = f, (viol - tol)[:, None]
            ok = viol <= tol
            pool = np.concatenate([seen["f"], f[ok]])
            seen["f"] = pool[pareto_filter(pool)] if len(pool) else pool
            seen["evals"] += len(x)
            out.append((seen["evals"], time.perf_counter() - t0[0], seen["f"].copy()))

    minimize(Arrival(), NSGA2(pop_size=pop_size), get_termination("n_eval", budget), seed=seed,
             verbose=False)
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--population", default="case1")
    ap.add_argument("--objectives", nargs="+", default=["awakenings", "fuel_kg"])
    ap.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    ap.add_argument("--budget", type=int, default=20000)
    ap.add_argument("--nsga2-pop", type=int, default=100)
    ap.add_argument("--methods", nargs="+", default=["ours", "nsga2"], choices=["ours", "nsga2"])
    ap.add_argument("--set", nargs="*", default=[], help="config overrides for ours (key=value)")
    ap.add_argument("--reference", nargs="+", type=float, default=None)
    ap.add_argument("--checkpoints", type=int, default=10, help="evaluation counts reported")
    ap.add_argument("--out", default=None, help="also write the JSON lines here")
    ap.add_argument("--optimum", default=None, choices=["awakenings", "fuel_kg", "flight_time_s"],
                    help="instead: that objective alone with the single-objective strategy "
                         "(optimizer.restarts restarts, --budget evaluations) per seed")
    args = ap.parse_args(argv)
    # the fixed-order CMA-ES (optimizer=cmaes) the front's numbers were measured with (docs/results.md)
    typed, model, pop = load_setup("config", ["optimizer=cmaes", f"population={args.population}",
                                              f"objectives=[{','.join(args.objectives)}]",
                                              "optimizer.max_evaluations=null",
                                              "optimizer.generations=1", *args.set])
    lines = []

    def emit(obj):
        text = json.dumps(obj)
        print(text, flush=True)
        lines.append(text)

    if args.optimum:
        for seed in args.seeds:
            res = run_optimum(typed, model, pop, seed, args.budget, args.optimum)
            emit({"optimum": {"objective": args.optimum, "population": args.population,
                              "seed": seed, **res}})
        if args.out:
            with open(args.out, "w") as fh:
                fh.write("\n".join(lines) + "\n")
        return
    runs = {}
    for method in args.methods:
        for seed in args.seeds:
            t = time.perf_counter()
            curve = (run_ours(typed, model, pop, seed, args.budget) if method == "ours"
                     else run_nsga2(typed, model, pop, seed, args.budget, args.nsga2_pop))
            runs[(method, seed)] = curve
            emit({"run": {"method": method, "seed": seed, "evaluations": curve[-1][0],
                          "front_points": len(curve[-1][2]), "seconds": time.perf_counter() - t,
                          "best": np.min(curve[-1][2], axis=0).tolist() if len(curve[-1][2]) else None}})
    finals = [c[-1][2] for c in runs.values() if len(c[-1][2])]
    if args.reference:
        ref = np.asarray(args.reference, float)
    elif finals:
        ref = 1.1 * np.max(np.concatenate(finals), axis=0)
    else:  # nothing feasible anywhere: every hypervolume is 0
        ref = np.ones(len(args.objectives))
    marks = np.linspace(args.budget / args.checkpoints, args.budget, args.checkpoints)
    table = {}
    for (method, seed), curve in runs.items():
        ev_done = np.asarray([c[0] for c in curve])
        for mark in marks:
            i = np.searchsorted(ev_done, mark - 1e-9)  # the first record with >= mark evaluations
            if i >= len(curve):
                continue
            e, s, f = curve[i]
            hv = hypervolume(f, ref)
            table.setdefault((method, int(mark)), []).append(hv)
            emit({"curve": {"method": method, "seed": seed, "evaluations": int(e), "seconds": s,
                            "hypervolume": hv, "front_points": len(f)}})
    for method in args.methods:
        med = {int(m): float(np.median(table[(method, int(m))])) for m in marks
               if (method, int(m)) in table}
        pts = [len(runs[(method, s)][-1][2]) for s in args.seeds]
        emit({"summary": {"method": method, "population": args.population,
                          "objectives": args.objectives, "seeds": args.seeds,
                          "reference": ref.tolist(), "median_hypervolume": med,
                          "front_points": pts}})
    if args.out:
        with open(args.out, "w") as fh:
            fh.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
