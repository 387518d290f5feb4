"""Search strategies against each other: evaluations and seconds until within 5 %, 2 % and 1 % of
the best value any run found, per paper case, over several seeds (JSON lines).

    .venv/bin/python scripts/bench_search.py [--cases baseline case1 case2] \\
        [--strategies cmaes ga de] [--seeds 5] [--budget 40000] [--set cmaes:restarts=4 ...] \\
        [--reference baseline=8853 case2=4897 ...] [--out FILE.jsonl]
    .venv/bin/python scripts/bench_search.py --table FILE.jsonl ... [--reference ...]  # README table

Each (case, strategy, seed) runs the strategy of ``conf/optimizer/<strategy>.yaml`` (its sizes
and settings, overridable with ``--set STRATEGY:KEY=VALUE``) through the driver's fused
ask -> evaluate -> tell loop (:func:`jaxarrival.search.driver.make_runner`) up to ``--budget``
evaluations, on the evaluators the command would use (with ``optimizer.coarse_nodes``, the
coarse levels on their own), without the polish, recording after every chunk the evaluations, the seconds since
the start of the search (after a warm-up chunk that compiles it) and the best feasible awakenings
(float32, as the search sees them). The run's final best is re-evaluated in float64.

Prints one line per run ({"run": ...}, with the keys of its problem and search settings that
``scripts/search_evidence.py`` groups the runs by), then one line per case, strategy, settings and
budget ({"summary": ...}):
median evaluations and seconds until within 5 / 2 / 1 % of the target (the lowest of every
run's float32 best and the ``--reference`` value of the case), how many seeds got there, and the
best and median final value. Wall seconds are noisy on a shared machine; evaluations are not.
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
import numpy as np  # noqa: E402

import jax.numpy as jnp  # noqa: E402
from jaxarrival.io.rundir import input_digests  # noqa: E402
from jaxarrival.search.assemble import plan_search, search_order  # noqa: E402
from jaxarrival.search.evidence import problem_key, search_key  # noqa: E402
from jaxarrival.search.driver import Carry, StopRule, budget_generations, make_runner  # noqa: E402
from jaxarrival.search.finalise import reevaluate_float64  # noqa: E402

LEVELS = (0.05, 0.02, 0.01)


def _value(text: str):
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return {"true": True, "false": False, "null": None}.get(text.lower(), text)


def bench_config(typed, sets: dict, seed: int, budget: int):
    """The typed config of a run: the strategy's settings with ``--set``'s, the seed, and the stop
    rule it runs under here (``budget`` evaluations, nothing else), so that its search key
    (:func:`jaxarrival.search.evidence.search_key`) is the one of the command that runs it."""
    stop = dict(generations=None, max_evaluations=budget, max_seconds=None, stall_generations=None)
    return dataclasses.replace(typed, optimizer=dataclasses.replace(
        typed.optimizer, **{**sets, **stop, "seed": seed}))


def run_one(case: str, strategy: str, seed: int, budget: int, sets: dict, overrides: list[str]):
    typed, model, pop = load_setup("config", [f"population={case}", f"optimizer={strategy}",
                                              *overrides])
    typed = bench_config(typed, sets.get(strategy, {}), seed, budget)
    opt = typed.optimizer
    order, nodes = search_order(typed), typed.parameterization.nodes  # refine: the finest order
    plan = plan_search(typed, pop, model)  # the command's strategy and evaluators (coarse levels)
    strat = plan.strategy
    runner = make_runner(strat, plan.evaluate, plan.dtype)
    per_gen = strat.restarts * strat.population_size
    plan_budget = budget_generations(StopRule(None, budget, None, None, 0.0), per_gen)

    def start(key):  # a strategy that plans its budget (refine) is told it, as the driver does
        c = runner.init(key, plan.seeds)
        if strat.set_budget is not None:
            c = runner.place(Carry(strat.set_budget(c.state, plan_budget), c.key))
        return c
    chunk = opt.checkpoint_every
    t0 = time.perf_counter()
    warm = start(jax.random.PRNGKey(seed + 10**6))
    jax.block_until_ready(runner.run_chunk(warm, chunk))  # compile
    if strat.fidelity is not None:  # coarse levels: compile the last level's evaluator too
        last = warm.state._replace(level=jnp.asarray(len(opt.levels(typed.parameterization.order)) - 1,
                                                     warm.state.level.dtype))
        jax.block_until_ready(runner.run_chunk(Carry(last, warm.key), chunk))
    compile_s = time.perf_counter() - t0
    carry = start(jax.random.PRNGKey(seed))
    trace, evals, best = [], 0, np.inf
    t0 = time.perf_counter()
    while evals < budget:
        carry, metrics = runner.run_chunk(carry, chunk)
        rows = np.asarray(metrics.best_feasible)
        if len(rows):  # none where a chunk met a change of evaluator at its start
            best = min(best, float(np.min(rows[-1])))
        evals += len(rows) * per_gen
        trace.append([evals, round(time.perf_counter() - t0, 3), best])
    elite = strat.best(carry.state)
    finals = reevaluate_float64(np.asarray(elite.x), order, nodes, pop, model)
    feas = [f["awakenings"] for f in finals if f["feasible"]]
    levels = None
    if hasattr(opt, "levels"):  # refine: the best after each level, float32 as the search saw it
        orders = opt.levels(typed.parameterization.order)
        state = jax.device_get(carry.state)
        levels = {"orders": list(orders), "level_end": np.asarray(state.level_end).tolist(),
                  "best_by_level": np.asarray(state.level_best_objective, float).tolist()}
    return {"case": case, "strategy": strategy, "seed": seed, "restarts": strat.restarts,
            "overrides": list(overrides), "budget": budget, "problem_sha256": problem_key(typed, input_digests(typed)),
            "search_sha256": search_key(typed),
            "order": order, "levels": levels,
            "population_size": strat.population_size, "evaluations": evals,
            "seconds": trace[-1][1], "compile_s": round(compile_s, 2),
            "final_best": best, "final_best_float64": min(feas) if feas else None,
            "restart_bests_float64": [f["awakenings"] if f["feasible"] else None for f in finals],
            "sets": sets.get(strategy, {}), "trace": trace}


def until(trace, target: float, level: float):
    """(evaluations, seconds) of the first chunk within ``level`` of ``target``, or None."""
    for evals, secs, best in trace:
        if best <= target * (1.0 + level):
            return evals, secs
    return None


def settings_of(run: dict, overrides=()) -> str:
    """A run's settings beyond its strategy's, as the command's overrides: its ``--set`` values
    and Hydra overrides (``overrides`` for a line that does not record its own)."""
    return " ".join([f"optimizer.{k}={v}" for k, v in sorted(run["sets"].items())]
                    + list(run.get("overrides", overrides)))


def summaries(runs: list[dict], references: dict[str, float]) -> list[dict]:
    out = []
    for case in dict.fromkeys(r["case"] for r in runs):
        found = [r["final_best"] for r in runs if r["case"] == case]
        target = min(found + ([references[case]] if case in references else []))
        groups: dict[tuple, list[dict]] = {}  # (strategy, settings, budget) -> its runs, in order
        for r in runs:
            if r["case"] == case:
                groups.setdefault((r["strategy"], settings_of(r), budget_of(r)), []).append(r)
        for (strategy, settings, budget), mine in groups.items():
            row = {"case": case, "strategy": strategy, "settings": settings, "budget": budget,
                   "seeds": len(mine), "target": target}
            for level in LEVELS:
                hits = [until(r["trace"], target, level) for r in mine]
                got = [h for h in hits if h is not None]
                tag = f"{round(100 * level)}pct"
                row[f"reached_{tag}"] = len(got)
                row[f"median_evals_{tag}"] = float(np.median([g[0] for g in got])) if got else None
                row[f"median_seconds_{tag}"] = float(np.median([g[1] for g in got])) if got else None
            finals = [r["final_best_float64"] for r in mine if r["final_best_float64"] is not None]
            row.update(final_best=min(finals) if finals else None,
                       final_median=float(np.median(finals)) if finals else None,
                       evaluations=mine[0]["evaluations"],
                       median_seconds=float(np.median([r["seconds"] for r in mine])))
            out.append(row)
    return out


def budget_of(run: dict) -> int:
    """A run's evaluation budget (a line of an older bench_search: the evaluations it ran)."""
    return int(run.get("budget", run["evaluations"]))


def read_runs(paths: list[str]) -> list[dict]:
    """The run lines of JSON-lines files, in order; a (case, strategy, seed, settings, budget)
    seen again replaces the earlier one (a rerun supersedes it)."""
    runs: dict[tuple, dict] = {}
    for path in paths:
        with open(path) as f:
            for line in f:
                d = json.loads(line) if line.strip() else {}
                if "run" in d:
                    r = d["run"]
                    runs[r["case"], r["strategy"], r["seed"], settings_of(r), budget_of(r)] = r
    return list(runs.values())


def markdown(rows: list[dict]) -> str:
    """The README table of the summary lines: one row per case and strategy."""
    def cell(row, tag):
        n, e, t = row[f"reached_{tag}"], row[f"median_evals_{tag}"], row[f"median_seconds_{tag}"]
        return f"{n}/{row['seeds']}: {e:,.0f} / {t:.0f} s".replace(",", " ") if n else f"0/{row['seeds']}"

    lines = ["| case | strategy | within 5 % | within 2 % | within 1 % | final best (median) | "
             "evaluations, median s |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        best = f"{r['final_best']:,.0f} ({r['final_median']:,.0f})".replace(",", " ") if r["final_best"] else "-"
        name = r["strategy"] + (f" ({r['settings']})" if r.get("settings") else "")
        lines.append(f"| {r['case']} | {name} | {cell(r, '5pct')} | {cell(r, '2pct')} | "
                     f"{cell(r, '1pct')} | {best} | {r['evaluations']:,} in {r['median_seconds']:.0f} s |"
                     .replace(",", " "))
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=["baseline", "case1", "case2"])
    ap.add_argument("--strategies", nargs="+", default=["cmaes", "ga", "de"])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--budget", type=int, default=40000, help="evaluations per run")
    ap.add_argument("--set", action="append", default=[], metavar="STRATEGY:KEY=VALUE")
    ap.add_argument("--reference", action="append", default=[], metavar="CASE=VALUE")
    ap.add_argument("--out", help="also append the JSON lines to this file")
    ap.add_argument("--table", nargs="+", metavar="FILE",
                    help="print the markdown table of the run lines of these JSON-lines files "
                         "(summaries recomputed over all of them, with --reference) and stop")
    ap.add_argument("overrides", nargs="*", help="Hydra overrides (e.g. parameterization.nodes=101)")
    args = ap.parse_args()
    references = {c: float(v) for c, _, v in (r.partition("=") for r in args.reference)}
    if args.table:
        print(markdown(summaries(read_runs(args.table), references)))
        return
    sets: dict[str, dict] = {}
    for item in args.set:
        strategy, _, kv = item.partition(":")
        key, _, value = kv.partition("=")
        sets.setdefault(strategy, {})[key] = _value(value)

    def emit(obj):
        line = json.dumps(obj)
        print(line, flush=True)
        if args.out:
            with open(args.out, "a") as f:
                f.write(line + "\n")

    runs = []
    for strategy in args.strategies:  # strategy by strategy: a cut-short run keeps whole strategies
        for case in args.cases:
            for seed in range(args.first_seed, args.first_seed + args.seeds):
                r = run_one(case, strategy, seed, args.budget, sets, args.overrides)
                runs.append(r)
                emit({"run": r})
    for row in summaries(runs, references):
        emit({"summary": row})


if __name__ == "__main__":
    main()
