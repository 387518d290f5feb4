"""Gather benchmark runs into the search evidence that result.json quotes (``evidence``).

    .venv/bin/python scripts/search_evidence.py RUNS.jsonl ... --measured "2026-12-23, ..." \\
        [--reference "baseline=8726.2=the order-8 job of the order sweep"] \\
        [--out jaxarrival/data/search_evidence.json]

Reads the run lines of ``scripts/bench_search.py`` (a rerun of the same case, strategy, seed,
settings and budget replaces the earlier one), groups them by problem and by search settings
(:mod:`jaxarrival.search.evidence`: the keys a run line carries, or, for a line of an older
bench_search without them, the keys of its case, strategy, ``--set`` settings and the
``--overrides`` given here, computed as bench_search computes them; a line without its ``budget`` has its evaluations
taken for it), and writes one entry per
problem: its best known value (the lowest float64 final of any of its runs, or a lower
``--reference`` of the case with where it comes from), and per search its seeds' final values.
Prints one JSON line per problem. Checks the evidence, then writes the file atomically (a run
line that cannot make a valid file leaves the old one as it was).
"""

from __future__ import annotations

import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _setup import load_setup  # noqa: E402  (imports jaxarrival before jax)
from bench_search import bench_config, budget_of, read_runs, settings_of  # noqa: E402

from jaxarrival.io.rundir import atomic_write_text, input_digests  # noqa: E402
from jaxarrival.search.evidence import EVIDENCE_PATH, check_evidence, problem_key, search_key  # noqa: E402


def run_keys(run: dict, overrides: list[str]) -> tuple[str, str]:
    """(problem, search) keys of a run line: its own, or computed from its settings."""
    if "problem_sha256" in run:
        return run["problem_sha256"], run["search_sha256"]
    typed, _, _ = load_setup("config", [f"population={run['case']}", f"optimizer={run['strategy']}",
                                        *run.get("overrides", overrides)])
    typed = bench_config(typed, run["sets"], run["seed"], budget_of(run))
    return problem_key(typed, input_digests(typed)), search_key(typed)


def settings_text(run: dict, overrides: list[str]) -> str:
    words = " ".join(filter(None, [f"optimizer={run['strategy']}", settings_of(run, overrides)]))
    return words + f", {budget_of(run)} evaluations"


def gather(runs: list[dict], overrides: list[str], references: dict, measured: str) -> list[dict]:
    problems: dict[str, dict] = {}
    for run in runs:
        if run.get("final_best_float64") is None:
            continue  # no feasible route: nothing to compare
        pkey, skey = run_keys(run, overrides)
        entry = problems.setdefault(pkey, {"case": run["case"], "problem_sha256": pkey, "searches": {}})
        search = entry["searches"].setdefault(skey, {
            "search_sha256": skey, "settings": settings_text(run, overrides), "measured": measured,
            "seed_list": [], "finals": []})
        search["seed_list"].append(run["seed"])
        search["finals"].append(run["final_best_float64"])
    out = []
    for entry in problems.values():
        best, source = min((v, f"seed {s} of {search['settings']}")
                           for search in entry["searches"].values()
                           for s, v in zip(search["seed_list"], search["finals"]))
        if entry["case"] in references and references[entry["case"]][0] < best:
            best, source = references[entry["case"]]
        searches = []
        for search in entry["searches"].values():
            order = sorted(range(len(search["finals"])), key=lambda i: search["seed_list"][i])
            searches.append({**search, "seed_list": [search["seed_list"][i] for i in order],
                             "finals": [search["finals"][i] for i in order]})
        out.append({"case": entry["case"], "problem_sha256": entry["problem_sha256"],
                    "best_known": best, "best_known_from": source, "searches": searches})
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", help="bench_search JSON-lines files")
    ap.add_argument("--measured", required=True, help="when and on what machine the runs were made")
    ap.add_argument("--reference", action="append", default=[], metavar="CASE=VALUE=SOURCE")
    ap.add_argument("--overrides", nargs="*", default=[],
                    help="the Hydra overrides of run lines that do not record theirs")
    ap.add_argument("--about", default="scripts/bench_search.py runs gathered by scripts/search_evidence.py")
    ap.add_argument("--out", default=str(EVIDENCE_PATH))
    args = ap.parse_args(argv)
    references = {}
    for item in args.reference:
        case, value, source = (item.split("=", 2) + ["", ""])[:3]
        references[case] = (float(value), source or "given")
    problems = gather(read_runs(args.runs), args.overrides, references, args.measured)
    data = {"about": args.about, "problems": problems}
    check_evidence(data, args.out)  # what result.json will read back
    atomic_write_text(args.out, json.dumps(data, indent=1) + "\n")
    for p in problems:
        print(json.dumps({"case": p["case"], "best_known": p["best_known"],
                          "searches": [(s["settings"], len(s["finals"])) for s in p["searches"]]}))
    return 0


if __name__ == "__main__":
    from jaxarrival.cli.common import run_cli

    run_cli(main, sys.argv[1:])
