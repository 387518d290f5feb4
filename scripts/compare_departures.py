"""The departure comparison of the docs: ICAO_A and ICAO_B straight out, the best vertical
profile on the straight-out track, and the optimised 3-D departure, per type and map.

    .venv/bin/python scripts/compare_departures.py run   OUT_DIR [--types 737800 ...] [--maps case1 ...]
                                                             [--budget N] [--vertical-budget N] [--seed S] [--override K=V ...]
    .venv/bin/python scripts/compare_departures.py table OUT_DIR [--docs docs/results/departures]

``run`` does, for each type (default 737800, A320-211, 747400) and paper map:

- ``ICAO_A`` and ``ICAO_B`` (ANP default profiles, stage length 1) flown straight out from the
  departure's brake release to 10 000 ft, then direct to the exit fix level at 10 000 ft,
  evaluated in float64 by the same model
  (:func:`jaxarrival.operations.profile.evaluate_procedure`): ``procedures.json``;
- ``vertical/``: ``python -m jaxarrival.optimize operation=departure`` with the route held on the
  straight-out track (the search box 1 m either side of the centreline), ending at 10 000 ft
  1.2 times farther from brake release than the farther of ICAO_A's and ICAO_B's 10 000 ft
  points (:data:`VERTICAL_STRETCH`), then, as the procedures, direct to the exit fix level at
  10 000 ft (the leg's noise and fuel added in ``table``): the vertical gain alone;
- ``optimised/``: the default departure optimisation (exit: the arrival's start, 10 000 ft,
  250 kt): the vertical and lateral gains together.

Every variant starts at brake release and ends at the exit fix at 10 000 ft. Each finished step
is kept (a cut run starts again where it stopped); each case prints one JSON line. ``table``
re-evaluates the procedures and writes ``comparison.md`` and ``comparison.json`` (awakenings and fuel of each, the
ratios) and ``profiles_<type>_<map>.png`` (altitude, speed, thrust and flaps against distance of
the optimum, the vertical optimum, ICAO_A and ICAO_B) into ``--docs``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))
MAPS = ("baseline", "case1", "case2")
TYPES = ("737800", "A320-211", "747400")
PROCEDURES = ("ICAO_A", "ICAO_B")


def base(acft: str, pop: str) -> list[str]:
    return ["operation=departure", "aircraft=anp", f"aircraft.anp_id={acft}", f"population={pop}"]


def procedures(acft: str, pop: str) -> dict:
    """ICAO_A and ICAO_B straight out: awakenings, fuel, time, and where each reaches the exit."""
    import jax

    jax.config.update("jax_enable_x64", True)
    from _setup import load_setup
    from jaxarrival.io.report import trajectory_columns
    from jaxarrival.operations.profile import evaluate_procedure

    typed, model, pop_ = load_setup("evaluate", base(acft, pop))
    brake = dict(model.operation_info)["brake_release_x_m"]
    out = {"brake_release_x_m": brake}
    for proc in PROCEDURES:
        rep, segs, _ = evaluate_procedure(typed, model, proc, pop_)
        cols = trajectory_columns(rep, model)
        out[proc] = {"awakenings": rep.awakenings, "fuel_kg": rep.fuel_kg,
                     "flight_time_s": rep.flight_time_s, "feasible": rep.feasible,
                     # where it reaches the exit altitude, straight out
                     "exit_x_m": brake - segs[-1].s2_ft * 0.3048,
                     "profile": {k: [float(v) for v in cols[k]] for k in
                                 ("distance_m", "h_m", "v_i_kt", "thrust_per_engine_lbf")}
                     | {"configuration": [str(c) for c in cols["configuration"]]}}
    return out


VERTICAL_STRETCH = 1.2
"""The straight-out route's exit lies this many times farther from brake release than the
farther of ICAO_A's and ICAO_B's 10 000 ft points: both profiles fly full rated thrust, so an end
exactly there leaves no feasible route but theirs; the longer track counts more noise against
the vertical optimum, never less."""


def vertical_exit_x(procs: dict) -> float:
    brake = procs["brake_release_x_m"]
    far = min(procs[p]["exit_x_m"] for p in PROCEDURES)
    return brake - VERTICAL_STRETCH * (brake - far)


def optimise(job: Path, acft: str, pop: str, extra: list[str], budget, seed, overrides=()) -> None:
    if (job / "result.json").is_file():
        return
    cmd = [sys.executable, "-m", "jaxarrival.optimize", *base(acft, pop), f"hydra.run.dir={job}",
           "figures=false", f"optimizer.seed={seed}", *overrides, *extra]
    if budget:
        cmd.append(f"optimizer.max_evaluations={budget}")
    print(" ".join(cmd[2:]), file=sys.stderr, flush=True)
    done = subprocess.run(cmd, cwd=REPO, stdout=subprocess.DEVNULL)
    if done.returncode != 0:
        raise SystemExit(f"{job}: exit {done.returncode}")


def run(out_dir: Path, types, maps, budget, seed, overrides=(), vertical_budget=None) -> None:
    from jaxarrival.io.atomic import atomic_write_json

    for acft in types:
        for pop in maps:
            case = out_dir / f"{acft}_{pop}"
            case.mkdir(parents=True, exist_ok=True)
            pj = case / "procedures.json"
            if not pj.is_file():
                atomic_write_json(pj, procedures(acft, pop))
            procs = json.loads(pj.read_text())
            optimise(case / "optimised", acft, pop, [], budget, seed, overrides)
            optimise(case / "vertical", acft, pop,
                     [f"scenario.initial.x_m={vertical_exit_x(procs)}", "scenario.initial.y_m=0.0",
                      "parameterization.box.y_min_m=-1.0", "parameterization.box.y_max_m=1.0"],
                     vertical_budget or budget, seed, overrides)
            print(json.dumps(row(case)), flush=True)


def vertical_to_the_exit(case: Path) -> dict:
    """The vertical optimum ends straight out at the exit's altitude; from there it flies, as
    ICAO_A and ICAO_B do, direct to the exit fix level at that altitude: its numbers with that
    leg (the leg's exposure added to each observer's SEL of observers.csv, its fuel to fuel_kg)."""
    import csv
    import dataclasses

    import jax
    import numpy as np

    jax.config.update("jax_enable_x64", True)
    from _setup import load_setup
    from jaxarrival.model.cost import percent_awakened
    from jaxarrival.operations.profile import level_leg_states, route_levels

    acft, pop = case.name.rsplit("_", 1)
    typed, model, pop_ = load_setup("evaluate", base(acft, pop))
    res = json.loads((case / "vertical" / "result.json").read_text())
    x0 = res["control_points_m"]["x_m"][-1]
    leg = level_leg_states(model, x0, 0.0, float(model.scenario.x_final_m), float(model.scenario.y_final_m),
                           float(model.scenario.h_final_m), float(model.v_final_kt),
                           float(np.asarray(model.aircraft.cd)[0, 1]))
    sel_leg, _, fuel_leg, _, _ = route_levels(leg, dataclasses.replace(model, roll=None), pop_)
    with (case / "vertical" / "observers.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    sel = np.array([float(r["sel_db"]) for r in rows])
    residents = np.array([float(r["residents"]) for r in rows])
    total = 10 * np.log10(10 ** (sel / 10) + 10 ** (sel_leg / 10))
    pct = np.asarray(percent_awakened(total - model.cost_options.indoor_reduction_db, model.dose,
                                      model.cost_options.dose_response))
    return {"awakenings": float(np.sum(pct * residents) / 100.0),
            "fuel_kg": None if res["fuel_kg"] is None else res["fuel_kg"] + (fuel_leg or 0.0),
            "feasible": res["feasible"], "to_exit_altitude_only": _result(case / "vertical")}


def _result(path: Path) -> dict:
    r = json.loads((path / "result.json").read_text())
    return {"awakenings": r["awakenings"], "fuel_kg": r["fuel_kg"], "flight_time_s": r["flight_time_s"],
            "feasible": r["feasible"], "evaluations": r["evaluations"], "wall_time_s": r["wall_time_s"]}


def row(case: Path, fresh: bool = False, procs: dict | None = None) -> dict:
    acft, pop = case.name.rsplit("_", 1)
    if procs is None:
        procs = procedures(acft, pop) if fresh else json.loads((case / "procedures.json").read_text())
    out = {"aircraft": acft, "map": pop}
    for p in PROCEDURES:
        out[p] = {k: procs[p][k] for k in ("awakenings", "fuel_kg", "flight_time_s", "feasible")}
    out["best_procedure"] = min(PROCEDURES, key=lambda p: procs[p]["awakenings"])
    if (case / "optimised" / "result.json").is_file():
        out["optimised"] = _result(case / "optimised")
    if fresh and (case / "vertical" / "result.json").is_file():
        out["vertical"] = vertical_to_the_exit(case)
    ref = procs[out["best_procedure"]]["awakenings"]
    for k in ("vertical", "optimised"):
        if k in out:
            out[f"{k}_ratio"] = out[k]["awakenings"] / ref
    return out


def _fmt(v, f=".0f"):
    return "-" if v is None else format(v, f)


def table(out_dir: Path, docs: Path) -> None:
    from jaxarrival.io.atomic import atomic_write_json, atomic_write_text

    cases = [c for c in sorted(out_dir.glob("*_*")) if (c / "procedures.json").is_file()]
    fresh = {c: procedures(*c.name.rsplit("_", 1)) for c in cases}  # with the leg to the exit fix
    rows = [row(c, fresh=True, procs=fresh[c]) for c in cases]
    lines = ["| aircraft | map | ICAO_A | ICAO_B | vertical, straight out | optimised 3-D | "
             "vertical / better ICAO | 3-D / better ICAO |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        cells = [f"{_fmt(r[p]['awakenings'])} / {_fmt(r[p]['fuel_kg'])} kg" for p in PROCEDURES]
        for k in ("vertical", "optimised"):
            v = r.get(k)
            cells.append("-" if v is None else
                         f"{_fmt(v['awakenings'])} / {_fmt(v['fuel_kg'])} kg"
                         + ("" if v["feasible"] else " (infeasible)"))
        lines.append(f"| {r['aircraft']} | {r['map']} | " + " | ".join(cells)
                     + f" | {_fmt(r.get('vertical_ratio'), '.3f')} | {_fmt(r.get('optimised_ratio'), '.3f')} |")
    docs.mkdir(parents=True, exist_ok=True)
    atomic_write_text(docs / "comparison.md", "\n".join(lines) + "\n")
    atomic_write_json(docs / "comparison.json", rows)
    print("\n".join(lines))
    for case in cases:
        if (case / "optimised" / "trajectory.csv").is_file():
            figure(case, docs / f"profiles_{case.name}.png", fresh[case])


def _csv(path: Path) -> dict:
    import csv

    with path.open() as fh:
        rows = list(csv.DictReader(fh))
    return {k: [r[k] for r in rows] for k in rows[0]}


def figure(case: Path, path: Path, procs: dict) -> None:
    """Altitude, speed, thrust and flaps against distance flown: the optimum, the vertical
    optimum (to its 10 000 ft point), ICAO_A and ICAO_B (with their level legs to the exit)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from jaxarrival.io.atomic import atomic_write_bytes

    curves = {}
    for k, label in (("optimised", "optimised 3-D"), ("vertical", "vertical, straight out")):
        if (case / k / "trajectory.csv").is_file():
            c = _csv(case / k / "trajectory.csv")
            curves[label] = {"distance_m": [float(v) for v in c["distance_m"]],
                             "h_m": [float(v) for v in c["h_m"]],
                             "v_i_kt": [float(v) for v in c["v_i_kt"]],
                             "thrust_per_engine_lbf": [float(v) for v in c["thrust_per_engine_lbf"]],
                             "configuration": c["configuration"]}
    for p in PROCEDURES:
        curves[f"{p} straight out"] = procs[p]["profile"]
    fig, axes = plt.subplots(4, 1, figsize=(8, 10), sharex=True)
    flaps = sorted({f for c in curves.values() for f in c["configuration"]})
    for label, c in curves.items():
        km = [d / 1000 for d in c["distance_m"]]
        axes[0].plot(km, [h / 0.3048 for h in c["h_m"]], label=label)
        axes[1].plot(km, c["v_i_kt"], label=label)
        axes[2].plot(km, c["thrust_per_engine_lbf"], label=label)
        axes[3].step(km, [flaps.index(f) for f in c["configuration"]], where="post", label=label)
    for ax, name in zip(axes, ("altitude (ft)", "CAS (kt)", "thrust per engine (lbf)", "flaps")):
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    axes[3].set_yticks(range(len(flaps)), flaps)
    axes[3].set_xlabel("distance flown from lift-off (km)")
    axes[0].legend(fontsize=8)
    acft, pop = case.name.rsplit("_", 1)
    axes[0].set_title(f"{acft} departure, {pop}: the optimum beside ICAO_A and ICAO_B")
    import io

    buf = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("out_dir", type=Path)
    r.add_argument("--types", nargs="+", default=list(TYPES))
    r.add_argument("--maps", nargs="+", default=list(MAPS))
    r.add_argument("--budget", type=int, default=None)
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--vertical-budget", type=int, default=None,
                   help="the vertical optimisation's evaluations (default: --budget)")
    r.add_argument("--override", action="append", default=[],
                   help="a Hydra override for both optimisations (repeatable; e.g. optimizer=cmaes)")
    t = sub.add_parser("table")
    t.add_argument("out_dir", type=Path)
    t.add_argument("--docs", type=Path, default=REPO / "docs" / "results" / "departures")
    a = ap.parse_args()
    if a.cmd == "run":
        run(a.out_dir, a.types, a.maps, a.budget, a.seed, a.override, a.vertical_budget)
    else:
        table(a.out_dir, a.docs)


if __name__ == "__main__":
    main()
