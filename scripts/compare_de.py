"""Compare the GA with a plain differential evolution on one population map.

DE/rand/1/bin (Storn & Price 1997) with F = 0.5, CR = 0.9, the same feasibility rules
(Deb 2000), population size, restarts, initial population and number of evaluations as the GA,
and the same batched evaluator: one evaluator call per generation for all restarts.

    python scripts/compare_de.py --population case2 --generations 200 --population-size 64 \\
        --restarts 4 [--seed 0] [--no-line] [--cloud 1 --cloud-sigma 0.05] [--methods ga,de] \\
        [--polish-steps 0] [--elite 2 --tournament 2 ...] [overrides ...]

Trailing arguments are Hydra overrides of conf/evaluate.yaml (e.g. parameterization.nodes=101).
Prints the best feasible awakenings of each restart for both methods, and wall times (the first
chunk includes compilation; the machine's other load makes wall times noisy).
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time
from functools import partial

import jaxarrival  # noqa: F401  (before jax: one CPU device per core)
import jax
import jax.numpy as jnp
import numpy as np
from hydra import compose, initialize_config_dir

from jaxarrival.search import ga as G
from jaxarrival.config import typed_config
from jaxarrival.evaluate import (
    make_batch_evaluator, normalised_from_control_points, straight_line_control_points,
)
from jaxarrival.model import build_model
from jaxarrival.populations import load_population

CONF = pathlib.Path(__file__).resolve().parents[1] / "jaxarrival" / "conf"


def make_de(evaluate, *, restarts: int, population_size: int, n_free: int, f: float = 0.5,
            cr: float = 0.9, tol: float = G.FEASIBILITY_TOLERANCE, dtype=jnp.float32):
    """DE/rand/1/bin over [0, 1]^D with feasibility-rule selection; state is a GAState.

    A trial gene outside [0, 1] is put halfway between the target's gene and the bound it
    crossed (the usual bounce-back repair). A trial replaces its target unless the target is
    strictly better by the feasibility rules.

    Returns:
        run_chunk(state, n_generations) -> (state, GAMetrics), jitted.
    """
    R, P, D = restarts, population_size, n_free
    if P < 4:
        raise ValueError(f"population_size: DE/rand/1 needs at least 4, got {P}")
    n_random = P * P + P * D + P  # partner choice, crossover mask, j_rand

    def trials(u, pop):
        pick = u[: P * P].reshape(P, P)
        pick = jnp.where(jnp.eye(P, dtype=bool), 2.0, pick)  # never the target itself
        r = jnp.argsort(pick, axis=1)[:, :3]  # three distinct partners per target
        mutant = pop[r[:, 0]] + f * (pop[r[:, 1]] - pop[r[:, 2]])
        u_cr = u[P * P: P * P + P * D].reshape(P, D)
        j_rand = jnp.minimum((u[P * P + P * D:] * D).astype(jnp.int32), D - 1)
        take = (u_cr < cr) | (jnp.arange(D)[None, :] == j_rand[:, None])
        trial = jnp.where(take, mutant, pop)
        trial = jnp.where(trial < 0.0, 0.5 * pop, trial)
        trial = jnp.where(trial > 1.0, 0.5 * (pop + 1.0), trial)
        return jnp.clip(trial, 0.0, 1.0)

    def step(state: G.GAState, _):
        bits = jax.random.bits(state.key, (2 + R * n_random,), jnp.uint32)
        u = G.unit_uniform(bits[2:], dtype).reshape(R, n_random)
        trial = jax.vmap(trials)(u, state.population)
        j, mv, tf = (jnp.asarray(a, dtype).reshape(R, P) for a in evaluate(trial.reshape(R * P, D)))
        keep = G.compare(state.awakenings, state.violation, j, mv, tol)
        new = G.GAState(
            population=jnp.where(keep[..., None], state.population, trial),
            awakenings=jnp.where(keep, state.awakenings, j),
            violation=jnp.where(keep, state.violation, mv),
            flight_time=jnp.where(keep, state.flight_time, tf),
            key=bits[:2], generation=state.generation + 1)
        return new, G._metrics(new.awakenings, new.violation, tol)

    @partial(jax.jit, static_argnums=1)
    def run_chunk(state, n_generations):
        return jax.lax.scan(step, state, None, length=n_generations)

    return run_chunk


def build(population: str, overrides):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("evaluate", overrides=[f"population={population}", *overrides])
    tc = typed_config(cfg)
    return tc, build_model(tc), load_population(tc.population)


def run_method(name, chunk_fn, state, generations, chunk, log):
    """Run chunk_fn in chunks; returns final state, wall time and the history of best feasible."""
    t0 = time.perf_counter()
    history = []
    done = 0
    while done < generations:
        n = min(chunk, generations - done)
        state, m = chunk_fn(state, n)
        best = np.asarray(m.best_feasible[-1])
        history.append(np.asarray(m.best_feasible))
        done += n
        if log:
            share = np.asarray(m.feasible_share[-1])
            print(f"  {name} gen {done:5d}  t={time.perf_counter() - t0:7.1f}s  best per restart "
                  + " ".join(f"{b:8.1f}" for b in best)
                  + "  feasible share " + " ".join(f"{s:.2f}" for s in share), flush=True)
    jax.block_until_ready(state)
    return state, time.perf_counter() - t0, np.concatenate(history)


def summary_row(name, state, wall, evals, tol=G.FEASIBILITY_TOLERANCE):
    awak, viol = np.asarray(state.awakenings), np.asarray(state.violation)
    feas = np.where(viol <= tol, awak, np.inf)
    best = feas.min(axis=1)
    idx = feas.argmin(axis=1)
    tf = np.asarray(state.flight_time)[np.arange(len(best)), idx]
    ok = np.isfinite(best)
    fmt = lambda x: f"{x:9.1f}" if np.isfinite(x) else "      inf"  # noqa: E731
    med = np.median(best[ok]) if ok.any() else np.inf
    top = best.argmin()
    return (f"{name:>4} | {fmt(best.min())} | {fmt(med)} | {fmt(best.max())} | {ok.sum():3d}/{len(best):<3d}"
            f" | {tf[top]:7.1f} | {evals:9d} | {wall:7.1f} | " + " ".join(fmt(b).strip() for b in best))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--population", default="baseline", choices=["baseline", "case1", "case2"])
    ap.add_argument("--generations", type=int, default=100)
    ap.add_argument("--population-size", type=int, default=64)
    ap.add_argument("--restarts", type=int, default=4)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--chunk", type=int, default=25, help="generations per jitted call")
    ap.add_argument("--elite", type=int, default=2)
    ap.add_argument("--tournament", type=int, default=2)
    ap.add_argument("--crossover-prob", type=float, default=0.9)
    ap.add_argument("--crossover-eta", type=float, default=15.0)
    ap.add_argument("--mutation-prob", type=float, default=None, help="default 1/D")
    ap.add_argument("--mutation-eta", type=float, default=20.0)
    ap.add_argument("--differential-weight", type=float, default=0.5)
    ap.add_argument("--no-line", action="store_true", help="do not seed the straight line")
    ap.add_argument("--cloud", type=int, default=1,
                    help="seed this many points round the straight line (1: the line only)")
    ap.add_argument("--cloud-sigma", type=float, default=0.05)
    ap.add_argument("--methods", default="ga,de")
    ap.add_argument("--survival", default="plus", choices=["plus", "comma", "one_to_one"])
    ap.add_argument("--variation", default="sbx", choices=["sbx", "differential"])
    ap.add_argument("--polish-steps", type=int, default=0, help="polish the GA's best (0: off)")
    ap.add_argument("--quiet", action="store_true")
    ap.add_argument("--save", default=None,
                    help="write each method's best point per restart to this .npz (p_<method>)")
    ap.add_argument("overrides", nargs="*", help="Hydra overrides of conf/evaluate.yaml")
    args = ap.parse_args(argv)

    tc, model, pop = build(args.population, args.overrides)
    order, nodes = tc.parameterization.order, tc.parameterization.nodes
    ev = make_batch_evaluator(order, nodes, pop, model)
    R, P, D = args.restarts, args.population_size, ev.n_free
    ga = G.make_ga(ev, restarts=R, population_size=P, n_free=D, elite=args.elite,
                   tournament=args.tournament, survival=args.survival, variation=args.variation)
    params = G.ga_params(D, args.crossover_prob, args.crossover_eta, args.mutation_prob,
                         args.mutation_eta)._replace(differential_weight=args.differential_weight)
    line = normalised_from_control_points(straight_line_control_points(model, order), model)
    seeds = None if args.no_line else G.seed_cloud(args.seed + 1, line, args.cloud, args.cloud_sigma)
    t0 = time.perf_counter()
    state0 = jax.block_until_ready(ga.init(jax.random.PRNGKey(args.seed), params, seeds=seeds))
    t_init = time.perf_counter() - t0
    evals = R * P * (args.generations + 1)
    print(f"{args.population}: order {order}, K {nodes}, {pop.x_m.shape[0]} observers, D {D}, "
          f"R {R} x P {P}, {args.generations} generations, {evals} evaluations per method "
          f"(init {t_init:.1f}s incl. compile); {len(jax.devices())} devices", flush=True)

    rows, saved = [], {}
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    for name in methods:
        if name == "ga":
            fn = lambda s, n: ga.run_chunk(s, params, n)  # noqa: E731
        elif name == "de":
            fn = make_de(ev.evaluate, restarts=R, population_size=P, n_free=D)
        else:
            raise SystemExit(f"error: --methods: unknown method {name!r} (known: ga, de)")
        state, wall, _ = run_method(name, fn, state0, args.generations, args.chunk, not args.quiet)
        rows.append(summary_row(name, state, wall + t_init, evals))
        best_idx = G.best_of(state)
        saved[f"p_{name}"] = np.asarray(state.population[jnp.arange(R), best_idx])
        saved[f"awakenings_{name}"] = np.asarray(state.awakenings[jnp.arange(R), best_idx])
        saved[f"violation_{name}"] = np.asarray(state.violation[jnp.arange(R), best_idx])
        if name == "ga" and args.polish_steps > 0:
            from jaxarrival.search.polish import make_polisher

            t1 = time.perf_counter()
            polish = make_polisher(order, nodes, pop, model, steps=args.polish_steps,
                                   learning_rate=2e-3, penalty=1e3, evaluator=ev)
            best = state.population[jnp.arange(R), G.best_of(state)]
            res = jax.block_until_ready(polish(best))
            t_pol = time.perf_counter() - t1
            saved["p_ga_polished"] = np.asarray(res.p_best)
            saved["awakenings_ga_polished"] = np.asarray(res.awakenings)
            print(f"  polish ({args.polish_steps} steps, {t_pol:.1f}s): awakenings "
                  + " ".join(f"{a:.1f}" for a in np.asarray(res.awakenings))
                  + "  max_violation " + " ".join(f"{v:.2e}" for v in np.asarray(res.violation))
                  + "  gain " + " ".join(f"{g:.1f}" for g in np.asarray(res.gain)), flush=True)

    if args.save:
        np.savez(args.save, **saved)
    print()
    print("method |  best     |  median   |  worst    | feas.   | t_f (s) |    evals  | wall (s) | per restart")
    for row in rows:
        print(row)
    return 0


if __name__ == "__main__":
    sys.exit(main())
