"""Designing a night's routes together against designing each route alone (docs/traffic.md).

    .venv/bin/python scripts/compare_night.py run   OUT_DIR [--traffic FILE] [--population P]
                                                    [--seeds 0 1 2] [--override K=V ...]
    .venv/bin/python scripts/compare_night.py table OUT_DIR [--docs docs/results/traffic]

``run`` does, for each seed:

- ``joint/``: the default optimisation of the whole night (``python -m jaxarrival.optimize
  traffic=FILE``, ``optimizer=night``): every route searched together on the night's objective;
- ``alone_<route>/``: each route group alone, its own movements only, with the same settings and
  budget of night evaluations (each cheaper: one route's flights), as if the others did not fly;
- ``alone_night.json``: the night flown on the routes designed alone, evaluated together
  (``python -m jaxarrival.evaluate traffic=FILE trajectory=alone_routes.json``).

Each finished step is kept (a cut run starts again where it stopped); each seed prints one JSON
line: the objective, people highly sleep disturbed and expected awakenings of both nights, the
gain of designing together and the wall times (the joint run's is the default run's time).
``table`` writes ``comparison.md`` and ``comparison.json`` into ``--docs``.
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import time
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parent.parent
DEFAULT_TRAFFIC = REPO / "jaxarrival" / "data" / "traffic" / "case1_night.yaml"


def optimize(argv: list[str], out: Path) -> float:
    """Run the optimiser into ``out`` unless it finished there; its wall time (s), or None if kept."""
    if (out / "result.json").is_file():
        return json.loads((out / "result.json").read_text())["wall_time_s"]
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "jaxarrival.optimize", *argv, f"hydra.run.dir={out}",
                    "figures=false"], check=True, cwd=REPO)
    return time.perf_counter() - t0


def night_numbers(res: dict) -> dict:
    n = res["night"]
    return {"objective": res["objective_value"], "hsd": n["hsd"], "awakenings": n["awakenings"],
            "feasible": n["feasible"], "fuel_kg": n["fuel_kg"]}


def run(args) -> None:
    out = Path(args.out).resolve()
    traffic = Path(args.traffic).resolve()
    data = yaml.safe_load(traffic.read_text())
    common = [f"population={args.population}", *args.override]
    for seed in args.seeds:
        here = out / f"seed{seed}"
        here.mkdir(parents=True, exist_ok=True)
        argv = [*common, f"optimizer.seed={seed}"]
        joint_s = optimize([*argv, f"traffic={traffic}"], here / "joint")
        joint = json.loads((here / "joint" / "result.json").read_text())
        alone_s, routes = 0.0, {}
        for route in data["routes"]:
            path = here / f"alone_{route['name']}.yaml"
            path.write_text(yaml.safe_dump({"routes": [route]}, sort_keys=False))
            alone_s += optimize([*argv, f"traffic={path}"], here / f"alone_{route['name']}")
            routes.update(json.loads((here / f"alone_{route['name']}" / "routes.json").read_text())["routes"])
        (here / "alone_routes.json").write_text(json.dumps({"routes": routes}))
        if not (here / "alone_night.json").is_file():
            subprocess.run([sys.executable, "-m", "jaxarrival.evaluate", *common, f"traffic={traffic}",
                            f"trajectory={here / 'alone_routes.json'}", f"output={here / 'alone_night.json'}"],
                           check=True, cwd=REPO, stdout=subprocess.DEVNULL)
        alone = json.loads((here / "alone_night.json").read_text())
        j, a = night_numbers(joint), night_numbers(alone)
        line = {"seed": seed, "traffic": str(traffic.relative_to(REPO)) if traffic.is_relative_to(REPO)
                else str(traffic), "population": args.population, "objective": joint["objective"],
                "joint": j, "alone": a,
                "gain_objective": a["objective"] - j["objective"],
                "gain_hsd": a["hsd"] - j["hsd"], "gain_awakenings": a["awakenings"] - j["awakenings"],
                "joint_wall_s": joint_s, "alone_wall_s": alone_s,
                "design": joint["search"].get("design"),
                "evaluations": joint["search"].get("evaluations", joint["search"].get("evaluations_here")),
                # with night.design=rounds the first round is each route alone, as here
                "first_round": joint["search"]["rounds"][0] if "rounds" in joint["search"] else None,
                "cpu": platform.processor() or platform.machine()}
        print(json.dumps(line), flush=True)
        (here / "line.json").write_text(json.dumps(line))


def table(args) -> None:
    out = Path(args.out)
    lines = [json.loads(p.read_text()) for p in sorted(out.glob("seed*/line.json"))]
    docs = Path(args.docs)
    docs.mkdir(parents=True, exist_ok=True)
    rows = ["| seed | together: objective | HSD | awakenings | alone: objective | HSD | awakenings | "
            "gain (objective) | together, wall s |", "|---|---|---|---|---|---|---|---|---|"]
    for ln in lines:
        j, a = ln["joint"], ln["alone"]
        rows.append(f"| {ln['seed']} | {j['objective']:.1f} | {j['hsd']:.1f} | {j['awakenings']:.0f} | "
                    f"{a['objective']:.1f} | {a['hsd']:.1f} | {a['awakenings']:.0f} | "
                    f"{ln['gain_objective']:+.1f} | {ln['joint_wall_s']:.0f} |")
    text = "\n".join(rows) + "\n"
    (docs / "comparison.md").write_text(text)
    (docs / "comparison.json").write_text(json.dumps(lines, indent=1) + "\n")
    print(text)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("out")
    r.add_argument("--traffic", default=str(DEFAULT_TRAFFIC))
    r.add_argument("--population", default="case1")
    r.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    r.add_argument("--override", nargs="*", default=[])
    t = sub.add_parser("table")
    t.add_argument("out")
    t.add_argument("--docs", default=str(REPO / "docs" / "results" / "traffic"))
    args = ap.parse_args()
    run(args) if args.cmd == "run" else table(args)


if __name__ == "__main__":
    main()
