"""Trade-off figures of a front run: the Pareto front, and the chosen points' routes."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

from jaxarrival.viz.style import (
    as_observers,
    as_result,
    draw_end_points,
    draw_footprint,
    draw_runway,
    end_points_km,
    map_grid,
    map_axes,
    map_view,
    population_meta,
    residents_layer,
    run_title,
)

LABELS = {"awakenings": "awakenings (people)", "fuel_kg": "fuel burnt (kg)",
          "flight_time_s": "flight time (s)"}


def _front_table(result: Mapping):
    pr = result.get("pareto")
    if not isinstance(pr, Mapping) or not pr.get("points"):
        raise ValueError("result: no pareto front (not a front run, or nothing feasible found)")
    names = list(pr["objectives"])
    values = np.asarray([[float(p[n]) for n in names] for p in pr["points"]], float)
    return pr, names, values


def pareto_front(result) -> Figure:
    """The front: one panel per pair of objectives (one panel for two objectives).

    Front points as dots joined in order of the first objective, the knee as a star named
    "knee", the chosen points circled and numbered as in ``pareto/``, each objective's best
    point of the front (the single-objective optima of the anchor slots) as a triangle, and the
    straight line (infeasible reference) as a cross.

    Args:
        result: result.json dict or path of a front run.
    """
    result = as_result(result)
    pr, names, values = _front_table(result)
    pairs = [(0, 1)] if len(names) == 2 else [(0, 1), (0, 2), (1, 2)]
    fig = Figure(figsize=(7.5 * len(pairs), 5.6), layout="constrained")
    axes = fig.subplots(1, len(pairs), squeeze=False)[0]
    line = pr.get("straight_line") or {}
    knee = int(pr.get("knee", 0))
    chosen = [int(c) for c in pr.get("chosen", [])]
    ends = pr.get("best_of_each_objective", {})
    hv = pr.get("hypervolume")
    for ax, (a, b) in zip(axes, pairs):
        order = np.lexsort((values[:, b], values[:, a]))
        ax.plot(values[order, a], values[order, b], "-", color="0.6", linewidth=1.0, zorder=1)
        ax.scatter(values[:, a], values[:, b], s=18, color="C0", zorder=2,
                   label=f"front ({len(values)} feasible points)")
        for k, name in enumerate(names):
            if name in ends:
                i = int(ends[name])
                ax.scatter(values[i, a], values[i, b], marker="^", s=90, color=f"C{k + 2}", zorder=4,
                           label=f"best {name}: {values[i, k]:,.0f}")
        ax.scatter(values[knee, a], values[knee, b], marker="*", s=220, color="C3", zorder=5,
                   label="knee")
        ax.annotate("knee", (values[knee, a], values[knee, b]), textcoords="offset points",
                    xytext=(8, 8), color="C3", fontweight="bold")
        for n, i in enumerate(chosen):
            ax.scatter(values[i, a], values[i, b], s=140, facecolors="none", edgecolors="k", zorder=6)
            ax.annotate(str(i), (values[i, a], values[i, b]), textcoords="offset points",
                        xytext=(-12, -14), fontsize=8)
        if names[a] in line and names[b] in line:
            ax.scatter(line[names[a]], line[names[b]], marker="x", s=80, color="k", zorder=3,
                       label="straight line (infeasible)")
        if hv is not None:
            ax.set_title(f"hypervolume {hv:.4g}", fontsize=9)
        ax.set_xlabel(LABELS[names[a]])
        ax.set_ylabel(LABELS[names[b]])
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    fig.suptitle(run_title("Pareto front", result), fontsize=10)
    return fig


def chosen_tracks(trajs: Sequence[Mapping], labels: Sequence[str], observers=None,
                  result=None, view: str = "auto") -> Figure:
    """The chosen front points' ground tracks over the residents, one colour each.

    Args:
        trajs: trajectory dicts (x_m, y_m at least), one per chosen point.
        labels: their legend labels.
        observers: observers dict / path / Population, optional.
        result: result.json dict or path (population geometry, end points, title, the runway
            of a runway scenario), optional.
        view: "auto", "geographic" or "runway", as in
            :func:`jaxarrival.viz.maps.ground_track_map`.
    """
    result = as_result(result)
    mv = map_view(result, view)
    fig = Figure(figsize=(10, 6.5), layout="constrained")
    ax = fig.subplots()
    if observers is not None:
        obs = as_observers(observers)
        grid = map_grid(obs, population_meta(obs, result)) if "residents" in obs else None
        if grid is not None:
            residents_layer(fig, ax, obs, grid, mv)
    for k, (t, lab) in enumerate(zip(trajs, labels)):
        ax.plot(*mv.xy(t["x_m"], t["y_m"]), color=f"C{k}", linewidth=2.2, label=lab)
    start, end = end_points_km(trajs[0] if trajs else None, result)[:2]
    draw_runway(ax, 0.0, mv)
    draw_end_points(ax, start, end, mv)
    draw_footprint(ax, result, mv)
    map_axes(ax, "Ground tracks along the front", mv)
    ax.legend(loc="best", fontsize=8)
    fig.suptitle(run_title("Chosen points of the front", result))
    return fig


def chosen_profiles(trajs: Sequence[Mapping], labels: Sequence[str], result=None) -> Figure:
    """Altitude, indicated airspeed, thrust per engine and fuel flow against distance flown, one
    colour per chosen point."""
    result = as_result(result)
    rows = [("h_m", "altitude (ft)", 1 / 0.3048), ("v_i_kt", "V_I (kt)", 1.0),
            ("thrust_per_engine_lbf", "thrust per engine (lbf)", 1.0),
            ("fuel_flow_kg_s", "fuel flow (kg/s)", 1.0)]
    fig = Figure(figsize=(9, 11), layout="constrained")
    axes = fig.subplots(len(rows), 1, sharex=True)
    for k, (t, lab) in enumerate(zip(trajs, labels)):
        if "distance_m" in t:
            d = np.asarray(t["distance_m"], float) / 1e3
        else:
            pts = np.stack([np.asarray(t[c], float) for c in ("x_m", "y_m", "h_m")], 1)
            d = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))]) / 1e3
        for ax, (key, _, scale) in zip(axes, rows):
            if key in t:
                ax.plot(d, np.asarray(t[key], float) * scale, color=f"C{k}", linewidth=1.8, label=lab)
    for ax, (_, ylabel, _) in zip(axes, rows):
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("distance flown (km)")
    fig.suptitle(run_title("Profiles of the chosen points", result))
    return fig
