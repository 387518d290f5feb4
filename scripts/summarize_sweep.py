"""Summarise a Hydra multirun sweep of jaxarrival.optimize into one table and one figure.

    .venv/bin/python scripts/summarize_sweep.py multirun/2026-12-13/18-40-00

Writes ``summary.md``, ``summary.csv`` and ``summary.png`` into the sweep directory (atomically)
and prints the markdown table: one row per job (case, order, awakenings, flight time, feasible,
change against the baseline job of the same order, wall time), failed jobs with their error, the
best order per case, and the paper's numbers beside ours.
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import sys
from pathlib import Path

import yaml

from jaxarrival.io.atomic import atomic_write_bytes, atomic_write_text
from jaxarrival.errors import InputError
from jaxarrival.io.rundir import read_result

# The paper's results (its section V; docs/model.md section 12), on its own lost grids.
PAPER = {
    "baseline": {"awakenings": 6347.0, "flight_time_s": 398.4},
    "case1": {"awakenings": 4799.0, "flight_time_s": 487.8},
    "case2": {"awakenings": 3588.0, "flight_time_s": 433.8},
}


def _job_config(job: Path) -> dict:
    path = job / ".hydra" / "config.yaml"
    if path.is_file():
        try:
            cfg = yaml.safe_load(path.read_text(encoding="utf-8-sig"))
        except (yaml.YAMLError, UnicodeDecodeError) as err:
            first = str(err).splitlines()[0] if str(err) else type(err).__name__
            raise InputError(f"{path}: damaged, not YAML ({first})") from None
        return cfg if isinstance(cfg, dict) else {}
    res = job / "result.json"
    if res.is_file():
        cfg = read_result(res).get("config", {})
        return cfg if isinstance(cfg, dict) else {}
    return {}


def _case_name(cfg: dict) -> str:
    pop = cfg.get("population", {}) or {}
    return str(pop.get("name") or pop.get("path") or "?")


def collect(sweep_dir: Path) -> list[dict]:
    """One row per job directory of the sweep (a directory holding .hydra/ or result.json)."""
    jobs = sorted({p.parent.parent if p.parent.name == ".hydra" else p.parent
                   for p in list(sweep_dir.glob("*/.hydra/config.yaml")) + list(sweep_dir.glob("*/result.json"))})
    rows = []
    for job in jobs:
        cfg = _job_config(job)
        row = {"job": job.name, "case": _case_name(cfg),
               "order": (cfg.get("parameterization") or {}).get("order"),
               "awakenings": None, "flight_time_s": None, "feasible": None, "wall_time_s": None,
               "status": "running or killed", "error": ""}
        res, err = job / "result.json", job / "error.txt"
        if res.is_file():
            r = read_result(res)  # a damaged or foreign result.json: one line naming it
            row.update(awakenings=r["awakenings"], flight_time_s=r.get("flight_time_s"),
                       feasible=r["feasible"], wall_time_s=r.get("wall_time_s"), status="done",
                       spread=(r.get("restarts", {}).get("feasible_stats") or {}))
        elif err.is_file():
            row.update(status="failed", error=err.read_text().strip())
        rows.append(row)
    base = {r["order"]: r for r in rows if r["case"] == "baseline" and r["status"] == "done"}
    for r in rows:
        b = base.get(r["order"])
        r["vs_baseline_pct"] = (100.0 * (r["awakenings"] / b["awakenings"] - 1.0)
                                if b and r["awakenings"] is not None and r["case"] != "baseline" else None)
        r["time_vs_baseline_pct"] = (100.0 * (r["flight_time_s"] / b["flight_time_s"] - 1.0)
                                     if b and r["flight_time_s"] is not None and r["case"] != "baseline" else None)
    return rows


def best_orders(rows: list[dict]) -> dict:
    """Best order per case: the lowest awakenings among feasible finished jobs."""
    out = {}
    for r in rows:
        if r["status"] == "done" and r["feasible"]:
            cur = out.get(r["case"])
            if cur is None or r["awakenings"] < cur["awakenings"]:
                out[r["case"]] = r
    return out


def _f(x, nd=1, pct=False) -> str:
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float) and not math.isfinite(x):
        return "inf"
    return f"{x:+.{nd}f} %" if pct else f"{x:.{nd}f}"


def paper_change(case: str, key: str):
    if case == "baseline" or case not in PAPER:
        return None
    return 100.0 * (PAPER[case][key] / PAPER["baseline"][key] - 1.0)


def markdown(rows: list[dict]) -> str:
    lines = ["| case | order | awakenings | flight time (s) | feasible | awakenings vs baseline | "
             "time vs baseline | wall time (s) | paper awakenings | paper time (s) | paper vs baseline |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(rows, key=lambda r: (str(r["case"]), r["order"] or 0)):
        p = PAPER.get(r["case"], {})
        lines.append(
            f"| {r['case']} | {r['order']} | {_f(r['awakenings'])} | {_f(r['flight_time_s'])} | "
            f"{_f(r['feasible']) if r['status'] == 'done' else r['status']} | "
            f"{_f(r['vs_baseline_pct'], pct=True)} | {_f(r['time_vs_baseline_pct'], pct=True)} | "
            f"{_f(r['wall_time_s'], 0)} | {_f(p.get('awakenings'), 0)} | {_f(p.get('flight_time_s'))} | "
            f"{_f(paper_change(r['case'], 'awakenings'), pct=True)} |")
    best = best_orders(rows)
    if best:
        lines += ["", "Best order per case (lowest feasible awakenings): "
                  + ", ".join(f"{c}: n = {r['order']} ({r['awakenings']:.0f})" for c, r in sorted(best.items()))]
    failed = [r for r in rows if r["status"] == "failed"]
    if failed:
        lines += ["", "Failed jobs:"] + [f"- {r['job']}: {r['error']}" for r in failed]
    return "\n".join(lines) + "\n"


def csv_text(rows: list[dict]) -> str:
    cols = ["job", "case", "order", "awakenings", "flight_time_s", "feasible", "vs_baseline_pct",
            "time_vs_baseline_pct", "wall_time_s", "status", "error", "paper_awakenings",
            "paper_flight_time_s"]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        p = PAPER.get(r["case"], {})
        w.writerow({**r, "paper_awakenings": p.get("awakenings"), "paper_flight_time_s": p.get("flight_time_s")})
    return buf.getvalue()


def figure(rows: list[dict]):
    """Awakenings per case, one bar per order, the paper's value as a hatched bar."""
    from matplotlib.figure import Figure

    done = [r for r in rows if r["status"] == "done"]
    cases = sorted({r["case"] for r in done})
    orders = sorted({r["order"] for r in done})
    fig = Figure(figsize=(8, 4.5))
    ax = fig.add_subplot()
    width = 0.8 / (len(orders) + 1)
    for i, order in enumerate(orders):
        vals = [next((r["awakenings"] for r in done if r["case"] == c and r["order"] == order), math.nan)
                for c in cases]
        ax.bar([k + i * width for k in range(len(cases))], vals, width, label=f"order {order}")
    ax.bar([k + len(orders) * width for k in range(len(cases))],
           [PAPER.get(c, {}).get("awakenings", math.nan) for c in cases], width, hatch="//",
           fill=False, label="paper (its own grids)")
    ax.set_xticks([k + 0.4 - width / 2 for k in range(len(cases))], cases)
    ax.set_ylabel("awakenings (people)")
    ax.set_title("Best feasible awakenings per case and polynomial order")
    ax.legend()
    return fig


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sweep_dir", type=Path)
    args = ap.parse_args(argv)
    if not args.sweep_dir.is_dir():
        raise InputError(f"sweep_dir: {args.sweep_dir} is not a directory")
    rows = collect(args.sweep_dir)
    if not rows:
        raise InputError(f"sweep_dir: {args.sweep_dir} holds no jaxarrival jobs")
    md = markdown(rows)
    atomic_write_text(args.sweep_dir / "summary.md", md)
    atomic_write_text(args.sweep_dir / "summary.csv", csv_text(rows))
    if any(r["status"] == "done" for r in rows):
        fig = figure(rows)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
        atomic_write_bytes(args.sweep_dir / "summary.png", buf.getvalue())
    print(md)
    return 0


if __name__ == "__main__":
    from jaxarrival.cli.common import run_cli

    run_cli(main, sys.argv[1:])
