"""A study's summary: ``summary.csv``, ``summary.md`` and ``summary.png`` in the study directory.

One row per job: its axis values, then awakenings, fuel, flight time, feasibility, evaluations
and wall time from its ``result.json``; a failed job with its reason. The figure shows
awakenings and fuel per value of the first axis (e.g. per aircraft type), one series per
combination of the other axes, with the spread over the seed axis (the axis whose key ends in
``seed``) as the median and a min-max bar. Every file is written atomically.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from typing import Sequence

from jaxarrival.io.atomic import atomic_write_bytes, atomic_write_text
from jaxarrival.study.job import RESULT_JSON

METRICS = ("awakenings", "fuel_kg", "flight_time_s", "feasible", "evaluations", "wall_time_s")
SUMMARY_CSV, SUMMARY_MD, SUMMARY_PNG = "summary.csv", "summary.md", "summary.png"


def summary_rows(jobs: Sequence[dict], axis_keys: Sequence[str], jobs_dir: Path) -> list[dict]:
    """One row per job of ``jobs`` (jobs.csv's rows: id, axis values, status, reason): the axis
    values, status and the metrics of its result.json (None where it has none)."""
    rows = []
    for job in jobs:
        row = {"id": job["id"], **{k: job.get(k) for k in axis_keys}, "status": job["status"]}
        result = {}
        path = Path(jobs_dir) / job["id"] / RESULT_JSON
        if path.is_file():
            try:
                result = json.loads(path.read_text())
                row["status"] = "done"
            except (OSError, ValueError):
                row["status"], job = "failed", {**job, "reason": f"{RESULT_JSON} unreadable"}
        for key in METRICS:
            row[key] = result.get(key)
        row["reason"] = job.get("reason") or None if row["status"] != "done" else None
        rows.append(row)
    return rows


def _cell(value) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return f"{value:.6g}" if math.isfinite(value) else str(value)
    return str(value)


def write_summary(study_dir: Path, name: str, rows: list[dict], axis_keys: Sequence[str]) -> list[Path]:
    """Write summary.csv, summary.md and summary.png (the last where a job is done)."""
    study_dir = Path(study_dir)
    header = ["id", *axis_keys, "status", *METRICS, "reason"]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows([[_cell(r.get(k)) for k in header] for r in rows])
    atomic_write_text(study_dir / SUMMARY_CSV, buf.getvalue())
    done = [r for r in rows if r["status"] == "done"]
    failed = [r for r in rows if r["status"] == "failed"]
    other = len(rows) - len(done) - len(failed)
    md = [f"# Study {name}", "",
          f"{len(rows)} jobs: {len(done)} done, {len(failed)} failed"
          + (f", {other} not run yet" if other else "") + ".", ""]
    cols = [*axis_keys, *METRICS]
    if done:
        md += ["| " + " | ".join(["job", *cols]) + " |", "|" + "---|" * (len(cols) + 1)]
        md += ["| " + " | ".join([r["id"], *(_cell(r.get(k)) for k in cols)]) + " |" for r in done]
    if failed:
        md += ["", "## Failed jobs", "", "| job | reason |", "|---|---|"]
        md += [f"| {r['id']} | {(r.get('reason') or '').replace('|', '/')} |" for r in failed]
    if done:
        md += ["", f"![awakenings and fuel per {axis_keys[0]}]({SUMMARY_PNG})"]
    atomic_write_text(study_dir / SUMMARY_MD, "\n".join(md) + "\n")
    written = [study_dir / SUMMARY_CSV, study_dir / SUMMARY_MD]
    if done:
        fig = summary_figure(name, done, axis_keys)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=110)
        atomic_write_bytes(study_dir / SUMMARY_PNG, buf.getvalue())
        written.append(study_dir / SUMMARY_PNG)
    else:
        (study_dir / SUMMARY_PNG).unlink(missing_ok=True)
    return written


def seed_axis(axis_keys: Sequence[str]) -> str | None:
    """The axis of seeds (its key ends in ``seed``), if there is one and it is not the first."""
    for k in axis_keys[1:]:
        if k.lstrip("+~").rsplit(".", 1)[-1] == "seed":
            return k
    return None


def summary_figure(name: str, rows: list[dict], axis_keys: Sequence[str]):
    """Awakenings and fuel per value of the first axis; one series per combination of the other
    axes but the seed axis; each point the median over the seeds with a min-max bar. Infeasible
    jobs are hollow markers."""
    from matplotlib.figure import Figure

    first, seed = axis_keys[0], seed_axis(axis_keys)
    others = [k for k in axis_keys[1:] if k != seed]
    xs = list(dict.fromkeys(str(r[first]) for r in rows))
    series = list(dict.fromkeys(tuple(str(r[k]) for k in others) for r in rows))
    fig = Figure(figsize=(max(6.0, 1.1 * len(xs) + 4.0), 4.2), layout="constrained")
    axes = fig.subplots(1, 2)
    width = 0.7 / max(1, len(series))
    for ax, metric, label in ((axes[0], "awakenings", "awakenings"), (axes[1], "fuel_kg", "fuel (kg)")):
        labelled: set = set()
        for s, combo in enumerate(series):
            colour = f"C{s % 10}"
            for i, x in enumerate(xs):
                group = [r for r in rows if str(r[first]) == x and
                         tuple(str(r[k]) for k in others) == combo and _finite(r.get(metric))]
                if not group:
                    continue
                vals = sorted(float(r[metric]) for r in group)
                pos = i + (s - (len(series) - 1) / 2) * width
                mid = vals[len(vals) // 2] if len(vals) % 2 else 0.5 * (vals[len(vals) // 2 - 1] + vals[len(vals) // 2])
                if len(vals) > 1:
                    ax.vlines(pos, vals[0], vals[-1], color=colour, linewidth=2.0, alpha=0.6)
                feasible = all(bool(r.get("feasible")) for r in group)
                ax.plot([pos], [mid], marker="o", linestyle="none", color=colour, markeredgecolor="k",
                        markerfacecolor=colour if feasible else "none",
                        label=None if combo in labelled else
                        ", ".join(f"{k}={v}" for k, v in zip(others, combo)) or None)
                labelled.add(combo)
        ax.set_xticks(range(len(xs)), xs, rotation=30 if max(map(len, xs)) > 8 else 0)
        ax.set_xlim(-0.5, len(xs) - 0.5)
        ax.set_xlabel(first)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    spread = f"median and min-max over {seed}" if seed else "one job per point"
    fig.suptitle(f"Study {name}: {spread}; hollow: infeasible")
    if others and len(series) <= 12:
        axes[1].legend(fontsize=8, loc="best")
    return fig


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def read_jobs_csv(path: Path) -> dict[str, dict]:
    """jobs.csv of an earlier start: {id: row} (empty when there is none)."""
    try:
        with open(path, newline="") as f:
            return {row["id"]: row for row in csv.DictReader(f)}
    except (OSError, KeyError, csv.Error):
        return {}

