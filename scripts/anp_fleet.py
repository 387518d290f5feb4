"""The fleet table of the README: the paper's aircraft and ANP jets optimised on the three maps.

    .venv/bin/python scripts/anp_fleet.py run   OUT_DIR [--types 737800 A320-211 ... | all]
                                                [--budget N] [--engine local|ray|submitit]
                                                [--study-arg study.KEY=VALUE ...]
    .venv/bin/python scripts/anp_fleet.py table OUT_DIR          # the markdown table and figure
    .venv/bin/python scripts/anp_fleet.py npd   [RESULTS_DIR]     # plain vs corrected NPD reading

``run`` writes the fleet as a study (``OUT_DIR.study.yaml``: ``aircraft=anp`` with the types times
the three maps as its axes, today's defaults; ``--types all``: every ANP jet) and runs it with
``python -m jaxarrival.study`` (docs/howto/studies.md) on the engine given: each job is
``OUT_DIR/jobs/<id>``, a finished one is skipped when it is started again, a type the model cannot
fly is listed with its reason. ``table`` prints the markdown table (awakenings, flight time, fuel per
aircraft and map) and writes ``OUT_DIR/fleet.md``, ``fleet.json`` and ``fleet_routes.png`` (the
ground tracks of every aircraft, one panel per map). ``npd`` re-evaluates the default results
(docs/results/<map>_result.json) of the paper's aircraft with the plain and the corrected
(F_n/delta) NPD reading, in float64, and prints the comparison table.
"""

from __future__ import annotations

import argparse
import io
import json
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
MAPS = ("baseline", "case1", "case2")
TYPES = ("737800", "A320-211", "7773ER")


def jet_ids() -> list[str]:
    """Every jet of the shipped ANP database (the propeller types are not modelled)."""
    from jaxarrival.errors import InputError
    from jaxarrival.model.anp import anp_ids, jet_row

    out = []
    for acft in anp_ids():
        try:
            jet_row(acft)
        except InputError:
            continue
        out.append(acft)
    return out


def study_file(out_dir: Path, types, budget: int | None, engine: str) -> Path:
    """The fleet as a study (docs/howto/studies.md): every type x map, today's defaults."""
    import yaml

    from jaxarrival.io.atomic import atomic_write_text

    overrides = ["aircraft=anp", "figures=false"] + ([f"optimizer.max_evaluations={budget}"] if budget else [])
    study = {"name": "fleet", "overrides": overrides,
             "axes": {"aircraft.anp_id": list(types), "population": list(MAPS)},
             "output": str(out_dir), "study": {"engine": engine}}
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir.parent / f"{out_dir.name}.study.yaml"
    atomic_write_text(path, yaml.safe_dump(study, sort_keys=False))
    return path


def run(out_dir: Path, types, budget: int | None, engine: str = "local", extra=()) -> int:
    """Run the fleet as a study (``python -m jaxarrival.study``): finished jobs are skipped, a
    failed one (a type the model cannot fly) is listed with its reason."""
    types = jet_ids() if list(types) == ["all"] else list(types)
    path = study_file(out_dir, types, budget, engine)
    print(f"{len(types)} types x {len(MAPS)} maps: {path}", flush=True)
    return subprocess.run([sys.executable, "-m", "jaxarrival.study", str(path), *extra], cwd=REPO).returncode


def collect(out_dir: Path) -> list[dict]:
    """One row per finished job of the fleet study in ``out_dir`` (its ``jobs/*/result.json``)."""
    rows = []
    for res in sorted(out_dir.glob("jobs/*/result.json")):
        r = json.loads(res.read_text())
        rows.append({"aircraft": r.get("aircraft", {}).get("anp_id") or r.get("aircraft", {}).get("name"),
                     "name": r.get("aircraft", {}).get("name"), "map": r["population"]["name"],
                     "awakenings": r["awakenings"], "flight_time_s": r["flight_time_s"],
                     "fuel_kg": r.get("fuel_kg"), "feasible": r["feasible"],
                     "evaluations": r["evaluations"], "job": str(res.parent)})
    return rows


def _num(v, fmt):
    return "null" if v is None else format(v, fmt)


def table(out_dir: Path) -> str:
    from jaxarrival.io.atomic import atomic_write_json, atomic_write_text

    rows = collect(out_dir)
    by = {(r["aircraft"], r["map"]): r for r in rows}
    found = list(dict.fromkeys(r["aircraft"] for r in rows))
    types = [t for t in TYPES if t in found] + [t for t in found if t not in TYPES]
    lines = ["| aircraft | " + " | ".join(f"{m}: awakenings / time (s) / fuel (kg)" for m in MAPS) + " |",
             "|---|" + "---|" * len(MAPS)]
    for ac in types:
        cells = []
        for m in MAPS:
            r = by.get((ac, m))
            cells.append("—" if r is None else
                         f"{r['awakenings']:,.0f} / {r['flight_time_s']:.0f} / {_num(r['fuel_kg'], '.0f')}"
                         + ("" if r["feasible"] else " (infeasible)"))
        name = next((r["name"] for r in rows if r["aircraft"] == ac), ac)
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    text = "\n".join(lines) + "\n"
    atomic_write_text(out_dir / "fleet.md", text)
    atomic_write_json(out_dir / "fleet.json", [{**r, "job": Path(r["job"]).name} for r in rows])
    routes_figure(out_dir, rows, types)
    return text


def routes_figure(out_dir: Path, rows, types) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from jaxarrival.io.atomic import atomic_write_bytes
    from jaxarrival.io.rundir import read_trajectory_csv
    from jaxarrival.populations import builtin_map

    fig, axes = plt.subplots(1, len(MAPS), figsize=(5.2 * len(MAPS), 4.6), sharey=True)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, m in zip(axes, MAPS):
        pop = builtin_map(m)
        ax.scatter(pop.x_m / 1e3, pop.y_m / 1e3, c=pop.residents, s=5, cmap="Greys", vmin=0,
                   vmax=float(pop.residents.max()) * 1.6, marker="s", linewidths=0)
        for i, ac in enumerate(types):
            r = next((r for r in rows if r["aircraft"] == ac and r["map"] == m), None)
            if r is None:
                continue
            tr = read_trajectory_csv(Path(r["job"]))
            ax.plot(tr["x_m"] / 1e3, tr["y_m"] / 1e3, color=colours[i % len(colours)], lw=1.6,
                    label=f"{ac}: {r['awakenings']:,.0f}")
        ax.plot([0, 3.5], [0, 0], color="k", lw=3)
        ax.set_title(m)
        ax.set_xlabel("x (km)")
        ax.set_xlim(-80, 10)
        ax.set_aspect("equal")
        ax.legend(fontsize=7, loc="lower left", title="awakenings", title_fontsize=7)
    axes[0].set_ylabel("y (km)")
    fig.suptitle("Optimised arrivals by aircraft (ground tracks)")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    atomic_write_bytes(out_dir / "fleet_routes.png", buf.getvalue())


def npd_compare(results_dir: Path) -> str:
    """Plain vs corrected NPD reading on the default results of the paper's aircraft (float64)."""
    lines = ["| map | awakenings, plain F_n (default) | awakenings, corrected F_n/delta | change | fuel (kg) |",
             "|---|---|---|---|---|"]
    for m in MAPS:
        res = json.loads((results_dir / f"{m}_result.json").read_text())
        with tempfile.TemporaryDirectory() as tmp:
            traj = Path(tmp) / "trajectory.json"
            traj.write_text(json.dumps(res["control_points_m"]))
            got = {}
            for reading in ("plain", "corrected"):
                out = Path(tmp) / f"{reading}.json"
                subprocess.run([sys.executable, "-m", "jaxarrival.evaluate", f"trajectory={traj}",
                                f"population={m}", f"aircraft.npd_thrust={reading}", f"output={out}"],
                               cwd=REPO, check=True, capture_output=True)
                got[reading] = json.loads(out.read_text())
        p, c = got["plain"]["awakenings"], got["corrected"]["awakenings"]
        lines.append(f"| {m} | {p:,.0f} | {c:,.0f} | {100 * (c - p) / p:+.1f} % | "
                     f"{got['plain']['fuel_kg']:.0f} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("out_dir", type=Path)
    r.add_argument("--types", nargs="+", default=list(TYPES), help="ANP ids, or 'all': every ANP jet")
    r.add_argument("--budget", type=int, default=None, help="optimizer.max_evaluations (default: the config's)")
    r.add_argument("--engine", default="local", help="the study's engine: local, ray or submitit")
    r.add_argument("--study-arg", action="append", default=[], metavar="study.KEY=VALUE",
                   help="a setting for the study command (repeatable), e.g. study.workers=2")
    t = sub.add_parser("table")
    t.add_argument("out_dir", type=Path)
    n = sub.add_parser("npd")
    n.add_argument("results_dir", type=Path, nargs="?", default=REPO / "docs" / "results")
    args = ap.parse_args(argv)
    if args.cmd == "run":
        return run(args.out_dir, args.types, args.budget, args.engine, args.study_arg)
    elif args.cmd == "table":
        print(table(args.out_dir), end="")
    else:
        print(npd_compare(args.results_dir), end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
