"""Glue for the notebooks in ``notebooks/``: settings from the environment, shown figures, results.

Nothing here draws: every figure of the notebooks comes from :mod:`jaxarrival.viz` (and the
sweep figure from ``scripts/summarize_sweep.py``). This module only

* reads the notebooks' settings from environment variables (:func:`env_flag`, :func:`env_int`,
  :func:`env_list`);
* shows a :class:`matplotlib.figure.Figure` as a PNG in a notebook and records what it showed
  (:class:`FigureLog`), so that a test can check that every figure was drawn;
* turns a :class:`jaxarrival.evaluate.TrajectoryReport` into the column dicts that the plots take
  (the same columns as a run's trajectory.csv / observers.csv), and a report's violations into a
  table of the binding constraints;
* finds and reads run directories and Hydra multirun directories, and builds the summary rows of
  ``scripts/summarize_sweep.py`` for them.
"""

from __future__ import annotations

import base64
import html
import importlib.util
import io
import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from jaxarrival import viz as plots
from jaxarrival.errors import InputError
from jaxarrival.io.report import observer_columns, trajectory_columns
from jaxarrival.units import FT_TO_M

__all__ = [
    "FEASIBLE_EXAMPLE_CP",
    "FigureLog",
    "best_per_case",
    "constraint_table",
    "env_flag",
    "env_int",
    "env_list",
    "find_runs",
    "front_rows",
    "route_rows",
    "load_run",
    "load_summarize_sweep",
    "markdown_table",
    "report_observers",
    "report_result",
    "report_trajectory",
    "summary_rows",
    "summary_line",
]

SUMMARY_MARKER = "NOTEBOOK_SUMMARY "
"""Prefix of the one line of JSON each notebook prints last (read by tests/test_notebooks.py)."""

# A smooth, curved, banked order-6 trajectory of the paper's scenario that is feasible in float64
# (the same control points as tests/conftest.py's FEASIBLE_CP; a test keeps the two equal).
# Rows x, y, h in metres, end points included.
FEASIBLE_EXAMPLE_CP = np.array([
    [-57869.0, -54822.0, -45338.0, -22120.0, -49724.0, -31013.0, -11341.0],
    [12000.0, 24174.0, 23910.0, 1521.0, -6513.0, -23602.0, 0.0],
    [10000.0 * 0.3048, 2870.0, 3126.0, 2579.0, 1595.0, 2679.0, 2000.0 * 0.3048],
])


# --------------------------------------------------------------------------------------------
# Settings


def env_flag(name: str, default: bool = False) -> bool:
    """A boolean environment variable: 1/true/yes/on or 0/false/no/off (case-insensitive)."""
    raw = os.environ.get(name, "").strip().lower()
    if not raw:
        return default
    if raw in ("1", "true", "yes", "on"):
        return True
    if raw in ("0", "false", "no", "off"):
        return False
    raise InputError(f"{name}: expected 1 or 0, got {raw!r}")


def env_int(name: str, default: int) -> int:
    """An integer environment variable (``default`` when unset or empty)."""
    raw = os.environ.get(name, "").strip()
    if not raw:
        return int(default)
    try:
        return int(raw)
    except ValueError:
        raise InputError(f"{name}: expected an integer, got {raw!r}") from None


def env_list(name: str, default: Sequence[str]) -> list[str]:
    """A comma-separated environment variable as a list of non-empty strings."""
    raw = os.environ.get(name, "").strip()
    if not raw:
        return [str(v) for v in default]
    return [part.strip() for part in raw.split(",") if part.strip()]


# --------------------------------------------------------------------------------------------
# Showing figures


def _figure_title(fig) -> str:
    sup = fig.get_suptitle() if hasattr(fig, "get_suptitle") else ""
    if sup:
        return sup
    for ax in fig.axes:
        if ax.get_title():
            return ax.get_title()
    return ""


class FigureLog:
    """Shows matplotlib Figures as PNGs in a notebook and records each one's name and title.

    The plots module builds Figures without pyplot, which Jupyter does not display by itself;
    :meth:`show` renders one to PNG (Agg) and displays it, :meth:`show_row` displays several side
    by side. ``log.shown`` lists ``{"name", "title", "width", "height"}`` of every PNG shown.
    """

    def __init__(self, dpi: float = 72):
        self.dpi = float(dpi)
        self.shown: list[dict[str, Any]] = []

    def _png(self, fig, name: str) -> bytes:
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=self.dpi)
        data = buf.getvalue()
        width, height = (int(round(v * self.dpi)) for v in fig.get_size_inches())
        self.shown.append({"name": str(name), "title": _figure_title(fig), "width": width,
                           "height": height})
        return data

    def show(self, fig, name: str) -> None:
        """Display ``fig`` as one PNG (returns None, so the Figure is not displayed twice)."""
        from IPython.display import Image, display  # optional extra: IPython ('jaxarrival[notebooks]')

        display(Image(data=self._png(fig, name), format="png"))

    def show_row(self, figs: Sequence[tuple[str, Any]]) -> None:
        """Display ``[(name, fig), ...]`` side by side (one HTML row of PNGs, each captioned)."""
        from IPython.display import HTML, display  # optional extra: IPython ('jaxarrival[notebooks]')

        cells = []
        share = 100.0 / max(len(figs), 1)
        for name, fig in figs:
            data = base64.b64encode(self._png(fig, name)).decode("ascii")
            cells.append(
                f'<figure style="flex: 1 1 {share:.1f}%; margin: 0 4px; min-width: 0">'
                f'<img src="data:image/png;base64,{data}" style="width: 100%" '
                f'alt="{html.escape(str(name))}"/>'
                f'<figcaption style="text-align: center">{html.escape(str(name))}</figcaption></figure>')
        display(HTML('<div style="display: flex; flex-direction: row; align-items: flex-start">'
                     + "".join(cells) + "</div>"))

    @property
    def names(self) -> list[str]:
        return [f["name"] for f in self.shown]


def summary_line(data: Mapping[str, Any]) -> str:
    """The notebook's last line: the marker, then ``data`` as JSON (non-finite numbers as null)."""
    return SUMMARY_MARKER + json.dumps(_jsonable(data), sort_keys=True)


def _jsonable(value):
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return [_jsonable(v) for v in value.tolist()]
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return v if math.isfinite(v) else None
    return value


def markdown_table(rows: Iterable[Mapping[str, Any]], columns: Sequence[tuple[str, str]],
                   digits: int = 4) -> str:
    """A markdown table: ``columns`` = [(key, header), ...]; floats with ``digits`` significant."""
    def fmt(v):
        if v is None:
            return "-"
        if isinstance(v, (bool, np.bool_)):
            return "yes" if v else "no"
        if isinstance(v, (float, np.floating)):
            v = float(v)
            if not math.isfinite(v):
                return "inf" if v > 0 else ("-inf" if v < 0 else "nan")
            return f"{v:,.1f}" if abs(v) >= 1e3 else f"{v:.{digits}g}"
        return str(v)

    lines = ["| " + " | ".join(h for _, h in columns) + " |",
             "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(fmt(r.get(k)) for k, _ in columns) + " |" for r in rows]
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# A TrajectoryReport as the plots' data


def report_trajectory(rep, model) -> dict[str, np.ndarray]:
    """The node histories of a report as a trajectory.csv-like dict (the columns plots reads);
    see :func:`jaxarrival.io.report.trajectory_columns`."""
    return trajectory_columns(rep, model)


def report_observers(rep, pop, model) -> dict[str, Any]:
    """The noise at the observers of a report as an observers.csv-like dict, with the map geometry.

    Returns:
        :func:`jaxarrival.io.report.observer_columns` plus the population's name, grid_shape and
        extent_m.
    """
    return {**observer_columns(rep, pop, model), "name": pop.name, "grid_shape": pop.grid_shape,
            "extent_m": pop.extent_m}


def report_result(rep, pop, model) -> dict[str, Any]:
    """The result.json-like dict the plots take for titles and names: awakenings, flight time,
    feasibility, max violation, population name and geometry, configuration names."""
    return {"awakenings": rep.awakenings, "flight_time_s": rep.flight_time_s, "feasible": rep.feasible,
            "max_violation": rep.max_violation,
            "population": {"name": pop.name, "grid_shape": list(pop.grid_shape) if pop.grid_shape else None,
                           "extent_m": list(pop.extent_m)},
            "configuration_names": list(model.configuration_names)}


def constraint_table(rep, active_margin: float = 1e-3, tolerance: float = 1e-9) -> list[dict[str, Any]]:
    """Which constraints bind: one row per kind of the report's signed, normalised violations.

    Args:
        rep: a TrajectoryReport.
        active_margin: a largest violation within this of 0 (on the feasible side) is "active".
        tolerance: feasibility tolerance (the model's, 1e-9 by default).

    Returns:
        [{"kind", "max_violation", "node" (where the largest is), "nodes_violated",
        "status": "violated" | "active" | "slack" | "unconstrained"}]; max_violation is
        -inf for a kind with no bound in reach (e.g. the bank of a path that never banks).
    """
    rows = []
    for kind in rep.violations._fields:
        v = np.asarray(getattr(rep.violations, kind), float)
        worst = float(np.max(v)) if v.size else -math.inf
        node = int(np.argmax(v)) if v.size and math.isfinite(worst) else None
        if worst > tolerance:
            status = "violated"
        elif worst >= -active_margin:
            status = "active"
        elif math.isfinite(worst):
            status = "slack"
        else:
            status = "unconstrained"
        rows.append({"kind": kind, "max_violation": worst, "node": node,
                     "nodes_violated": int(np.sum(v > tolerance)), "status": status})
    return rows


# --------------------------------------------------------------------------------------------
# Run directories


def find_runs(path: str | os.PathLike) -> list[Path]:
    """The job directories under ``path``: a run directory itself, or every directory below it
    that holds a result.json or an error.txt (a Hydra multirun, or a folder of runs)."""
    root = Path(path).expanduser()
    if not root.is_dir():
        raise InputError(f"results: {root} is not a directory")
    if (root / "result.json").is_file():
        return [root]
    jobs = {p.parent for p in root.rglob("result.json")} | {p.parent for p in root.rglob("error.txt")}
    if not jobs:
        raise InputError(f"results: {root} holds no run (no result.json below it)")
    return sorted(jobs)


def load_run(run_dir: str | os.PathLike) -> dict[str, Any]:
    """A run directory's files: {"path", "result", "traj", "observers", "conv", "error"}.

    The missing ones are None (a failed job has only "error"). Observers carry the population's
    grid geometry from result.json, for the maps.
    """
    run_dir = Path(run_dir)
    out: dict[str, Any] = {"path": run_dir, "result": None, "traj": None, "observers": None,
                           "conv": None, "error": None}
    if (run_dir / "error.txt").is_file() and not (run_dir / "result.json").is_file():
        out["error"] = (run_dir / "error.txt").read_text(encoding="utf-8").strip()
        return out
    out["result"] = plots.read_result(run_dir)
    if (run_dir / "trajectory.csv").is_file():
        out["traj"] = plots.read_trajectory_csv(run_dir)
    if (run_dir / "observers.csv").is_file():
        obs: dict[str, Any] = dict(plots.read_observers_csv(run_dir))
        pop = out["result"].get("population") or {}
        for key in ("name", "grid_shape", "extent_m"):
            if pop.get(key) is not None:
                obs[key] = pop[key]
        out["observers"] = obs
    if (run_dir / "convergence.csv").is_file():
        out["conv"] = plots.read_convergence_csv(run_dir)
    return out


# --------------------------------------------------------------------------------------------
# Front runs (objectives=[...]: result.json's "pareto", the chosen points' trajectories)


def front_rows(runs: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """One row per front run: its map, size, hypervolume, and the objectives (float64, from
    result.json) at the front's two ends and its knee, with the trade rate between the ends.

    ``fuel_per_awakening_kg`` is the fuel the quietest end burns more than the lowest-fuel end,
    per awakening it avoids: (fuel at the quiet end - fuel at the low-fuel end) / (awakenings at
    the low-fuel end - awakenings at the quiet end); None unless both objectives are in the run.
    """
    rows = []
    for run in runs:
        res = run.get("result") or {}
        pr = res.get("pareto")
        if not isinstance(pr, Mapping) or not pr.get("points"):
            continue
        pts, names = pr["points"], list(pr["objectives"])
        ends = pr.get("best_of_each_objective", {})
        row: dict[str, Any] = {"job": Path(run["path"]).name, "case": _case(res), "points": len(pts),
                               "hypervolume": pr.get("hypervolume"), "objectives": names}
        marks = [("quiet", ends.get("awakenings")), ("knee", pr.get("knee"))]
        marks += [(f"low_{n.split('_')[0]}", ends.get(n)) for n in names if n != "awakenings"]
        for tag, i in marks:
            for n in ("awakenings", "fuel_kg", "flight_time_s"):
                row[f"{tag}_{n}"] = None if i is None else pts[int(i)].get(n)
        rate = None
        q, f = ends.get("awakenings"), ends.get("fuel_kg")
        if q is not None and f is not None and pts[f]["awakenings"] > pts[q]["awakenings"]:
            rate = (pts[q]["fuel_kg"] - pts[f]["fuel_kg"]) / (pts[f]["awakenings"] - pts[q]["awakenings"])
        row["fuel_per_awakening_kg"] = rate
        rows.append(row)
    return rows


def route_rows(routes: Mapping[str, Any]) -> list[dict[str, Any]]:
    """What changes along a front: one row per chosen point (:func:`jaxarrival.viz.front_routes`).

    Its objectives (result.json, float64) and, from its ``pareto/point_<i>_trajectory.csv``: the
    ground-track length, the total heading change, the time spent below 5 000 ft, the distance
    flown before the first flap extension, the mean thrust per engine (time-weighted) and the
    fuel integrated from the fuel-flow column (trapezoids; it matches the report's fuel_kg to
    the discretisation).
    """
    pr = routes["result"]["pareto"]
    rows = []
    for i, t in zip(routes["chosen"], routes["trajs"]):
        p = pr["points"][i]
        ts, d = np.asarray(t["t_s"], float), np.asarray(t["distance_m"], float)
        x, y, h = (np.asarray(t[k], float) for k in ("x_m", "y_m", "h_m"))
        chi = np.unwrap(np.radians(np.asarray(t["chi_deg"], float)))
        dt = np.diff(ts)
        low = 0.5 * (h[1:] + h[:-1]) < 5000.0 * FT_TO_M
        cfg = np.asarray(t["configuration_index"])
        first_flap = int(np.argmax(cfg > 0)) if np.any(cfg > 0) else len(cfg) - 1
        thrust = np.asarray(t["thrust_per_engine_lbf"], float)
        role = ("quietest end" if i == pr.get("best_of_each_objective", {}).get("awakenings")
                else "knee" if i == pr.get("knee")
                else "lowest-fuel end" if i == pr.get("best_of_each_objective", {}).get("fuel_kg")
                else "between")
        row = {"point": i, "role": role, "awakenings": p["awakenings"], "fuel_kg": p.get("fuel_kg"),
               "flight_time_s": p["flight_time_s"],
               "track_km": float(np.sum(np.hypot(np.diff(x), np.diff(y)))) / 1e3,
               "turn_deg": float(np.degrees(np.sum(np.abs(np.diff(chi))))),
               "below_5000ft_s": float(np.sum(dt[low])),
               "clean_km": float(d[first_flap]) / 1e3,
               "mean_thrust_lbf": float(np.trapezoid(thrust, ts) / (ts[-1] - ts[0]))}
        if "fuel_flow_kg_s" in t:
            row["fuel_from_flow_kg"] = float(np.trapezoid(np.asarray(t["fuel_flow_kg_s"], float), ts))
        rows.append(row)
    return rows


def _case(result: Mapping) -> str:
    pop = result.get("population") or {}
    if pop.get("name"):
        return str(pop["name"])
    cfg_pop = (result.get("config") or {}).get("population") or {}
    return str(cfg_pop.get("name") or cfg_pop.get("path") or "?")


def summary_rows(runs: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Rows in the format of ``scripts/summarize_sweep.py``'s ``collect`` for loaded runs.

    One row per run: job, case, order, awakenings, flight_time_s, feasible, wall_time_s, status,
    error, spread, and the change against the baseline run of the same order (vs_baseline_pct,
    time_vs_baseline_pct), so that summarize_sweep's ``markdown`` and ``figure`` take them.
    """
    rows = []
    for run in runs:
        row = {"job": Path(run["path"]).name, "case": "?", "order": None, "awakenings": None,
               "flight_time_s": None, "feasible": None, "wall_time_s": None,
               "status": "running or killed", "error": "", "max_violation": None}
        r = run.get("result")
        if r:
            row.update(case=_case(r), order=((r.get("config") or {}).get("parameterization") or {}).get("order"),
                       awakenings=r["awakenings"], flight_time_s=r["flight_time_s"], feasible=r["feasible"],
                       max_violation=r.get("max_violation"), wall_time_s=r.get("wall_time_s"),
                       status="done", spread=((r.get("restarts") or {}).get("feasible_stats") or {}))
        elif run.get("error"):
            row.update(status="failed", error=run["error"])
        rows.append(row)
    base = {r["order"]: r for r in rows if r["case"] == "baseline" and r["status"] == "done"}
    for r in rows:
        b = base.get(r["order"])
        ok = b is not None and r["case"] != "baseline"
        r["vs_baseline_pct"] = (100.0 * (r["awakenings"] / b["awakenings"] - 1.0)
                                if ok and r["awakenings"] is not None else None)
        r["time_vs_baseline_pct"] = (100.0 * (r["flight_time_s"] / b["flight_time_s"] - 1.0)
                                     if ok and r["flight_time_s"] is not None else None)
    return rows


def best_per_case(runs: Sequence[Mapping[str, Any]]) -> dict[str, Mapping[str, Any]]:
    """The run to show per case: the feasible one with the fewest awakenings, else the one with
    the smallest max_violation (then fewest awakenings). Cases in the order baseline, case1,
    case2, then the others alphabetically."""
    best: dict[str, tuple] = {}
    for run in runs:
        r = run.get("result")
        if not r or run.get("traj") is None:
            continue
        feasible = bool(r.get("feasible"))
        key = (0 if feasible else 1, 0.0 if feasible else _num(r.get("max_violation")),
               _num(r.get("awakenings")))
        case = _case(r)
        if case not in best or key < best[case][0]:
            best[case] = (key, run)
    order = {"baseline": 0, "case1": 1, "case2": 2}
    return {c: best[c][1] for c in sorted(best, key=lambda c: (order.get(c, 3), c))}


def _num(v) -> float:
    try:
        v = float(v)
    except (TypeError, ValueError):
        return math.inf
    return v if not math.isnan(v) else math.inf


def load_summarize_sweep():
    """``scripts/summarize_sweep.py`` as a module (PAPER, collect, markdown, figure).

    Raises:
        InputError: the script is not there (jaxarrival installed from a wheel, not the repository).
    """
    path = Path(__file__).resolve().parent.parent / "scripts" / "summarize_sweep.py"
    if not path.is_file():
        raise InputError(f"scripts/summarize_sweep.py: not found at {path} (run from a checkout of "
                         "the repository)")
    spec = importlib.util.spec_from_file_location("summarize_sweep", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
