"""Maps: the ground track over the residents, SEL / LAmax maps, the population.

Each is drawn in the runway frame (km) or, for a runway scenario, north up on longitude and
latitude (``view``, :class:`jaxarrival.viz.style.MapView`)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from mpl_toolkits.mplot3d import Axes3D  # noqa: F401

from jaxarrival.viz.style import (
    RUNWAY_VIEW,
    MapView,
    as_observers,
    as_result,
    configuration_handles,
    discrete_levels,
    draw_end_points,
    draw_footprint,
    draw_grid_image,
    draw_grid_lines,
    draw_runway,
    draw_track,
    end_points_km,
    finite_extent_km,
    grid_corners_km,
    map_grid,
    map_axes,
    map_figsize,
    map_view,
    population_label,
    population_meta,
    residents_layer,
    run_title,
    search_box_km,
    traj_setup,
)


def ground_track_map(traj, observers=None, result=None, view: str = "auto") -> Figure:
    """The ground track coloured by configuration over the population map.

    Cells are coloured by residents per cell (imshow of the grid when result.json's
    ``population.grid_shape`` — or a Population's — describes the observers; otherwise a scatter
    sized by residents). The runway is a black square at the origin with its extended centreline
    dashed; start and end are stars; the optimiser's search box is dotted when result.json's
    config holds it; the population data's extent is dashed grey when result.json's population
    has a ``footprint_m``.

    Args:
        traj: trajectory dict or trajectory.csv path.
        observers: observers dict / observers.csv path / Population, or None for the track alone.
        result: result.json dict or path (population geometry, names, title numbers, the
            runway of a runway scenario), optional.
        view: "auto" (geographic when result.json has a runway, else runway), "geographic"
            (north up, longitude and latitude) or "runway" (the runway frame in km).

    Returns:
        The Figure (one map Axes, equal-distance aspect, km or degrees).
    """
    traj, result, idx, names = traj_setup(traj, result)
    mv = map_view(result, view)
    x = np.asarray(traj["x_m"], float) / 1e3
    y = np.asarray(traj["y_m"], float) / 1e3
    obs = as_observers(observers) if observers is not None else None
    grid = None
    parts = [(x, y)]
    if obs is not None:
        grid = map_grid(obs, population_meta(obs, result)) if "residents" in obs else None
        parts.append((np.asarray(obs["x_m"], float) / 1e3, np.asarray(obs["y_m"], float) / 1e3))
        if grid is not None:
            parts.append(grid_corners_km(grid))
    extent = finite_extent_km(*parts)
    fig = Figure(figsize=map_figsize(mv.size_extent(*parts), 9.0, extra_w=4.0), layout="constrained")
    ax = fig.add_subplot()
    extra: list = []
    if obs is not None and "residents" in obs:
        residents_layer(fig, ax, obs, grid, mv)
    box = search_box_km(result)
    if box is not None:
        bx0, bx1, by0, by1 = (v * 1e3 for v in box)
        ax.plot(*mv.polyline([bx0, bx1, bx1, bx0, bx0], [by0, by0, by1, by1, by0]), color="0.35",
                linestyle=":", linewidth=1.0, zorder=2)
        extra.append(Line2D([], [], color="0.35", linestyle=":", label="search box"))
    extra = draw_runway(ax, extent[0], mv) + extra + draw_footprint(ax, result, mv)
    draw_track(ax, traj, idx, mv)
    start, end = end_points_km(traj, result)
    extra += draw_end_points(ax, start, end, mv)
    map_axes(ax, run_title("Ground track", result), mv)
    if grid is not None and not mv.geographic:
        ax.set_xlim(grid[2][0], grid[2][1])
        ax.set_ylim(grid[2][2], grid[2][3])
    fig.legend(handles=configuration_handles(names) + extra, loc="outside right upper", fontsize=8,
               title="flap configuration")
    return fig


def _value_layer(fig, ax, obs, grid, values: np.ndarray, cmap: str, label: str, vmin=None,
                 view: MapView = RUNWAY_VIEW):
    if grid is not None:
        art = draw_grid_image(ax, values, grid, view, cmap=cmap, vmin=vmin, zorder=1)
    else:
        art = ax.scatter(*view.xy(obs["x_m"], obs["y_m"]), c=values, s=18, cmap=cmap, vmin=vmin,
                         marker="s", edgecolors="none", zorder=1)
    cb = fig.colorbar(art, ax=ax, shrink=0.85, pad=0.02)
    cb.set_label(label)
    return art


def noise_maps(observers, result=None, traj=None, view: str = "auto") -> Figure:
    """SEL and awakenings per cell, two map panels with colorbars; ground track overlaid if given.

    Args:
        observers: observers dict / observers.csv path with x_m, y_m, sel_db and awakenings
            (awakenings is rebuilt as residents * percent_awakened / 100 when only those exist).
        result: result.json dict or path (population geometry, title), optional.
        traj: trajectory dict or path, optional; overlaid coloured by configuration.
        view: "auto", "geographic" or "runway", as in :func:`ground_track_map`.

    Returns:
        The Figure with the SEL map (left) and the awakenings map (right).
    """
    obs = as_observers(observers)
    result = as_result(result)
    mv = map_view(result, view)
    meta = population_meta(obs, result)
    grid = map_grid(obs, meta)
    if "sel_db" not in obs:
        raise ValueError(f"observers: no sel_db column (has {sorted(obs)})")
    sel = np.asarray(obs["sel_db"], float)
    if "awakenings" in obs:
        awak = np.asarray(obs["awakenings"], float)
    elif "percent_awakened" in obs and "residents" in obs:
        awak = np.asarray(obs["residents"], float) * np.asarray(obs["percent_awakened"], float) / 100.0
    else:
        raise ValueError("observers: need awakenings, or residents and percent_awakened")
    if traj is not None:
        traj, _, idx, names = traj_setup(traj, result)
    ox, oy = np.asarray(obs["x_m"], float) / 1e3, np.asarray(obs["y_m"], float) / 1e3
    extent = grid[2] if grid is not None else finite_extent_km((ox, oy))
    size = mv.size_extent(grid_corners_km(grid) if grid is not None else (ox, oy))
    fig = Figure(figsize=map_figsize(extent if not mv.geographic else size, 7.0, panels=2,
                                     extra_w=2.5, extra_h=2.4), layout="constrained")
    ax_sel, ax_awak = fig.subplots(1, 2, sharex=True, sharey=True)
    _value_layer(fig, ax_sel, obs, grid, sel, "magma", "SEL, outdoor (dB(A))", view=mv)
    _value_layer(fig, ax_awak, obs, grid, awak, "Reds", "awakenings per cell (people)", vmin=0.0,
                 view=mv)
    total = float(np.nansum(awak))
    start, end = end_points_km(traj, result)
    for ax, title in ((ax_sel, "Sound exposure level by cell"),
                      (ax_awak, f"Awakenings by cell (total {total:,.0f})")):
        handles = draw_runway(ax, extent[0], mv)
        if traj is not None:
            draw_track(ax, traj, idx, mv, linewidth=1.8)
            handles = configuration_handles(names, 2.0) + handles
        handles += draw_end_points(ax, start, end, mv) + draw_footprint(ax, result, mv)
        map_axes(ax, title, mv)
    if grid is not None and not mv.geographic:
        ax_sel.set_xlim(extent[0], extent[1])
        ax_sel.set_ylim(extent[2], extent[3])
    fig.legend(handles=handles, loc="outside lower center", ncol=min(len(handles), 6), fontsize=8,
               title="flap configuration" if traj is not None else None)
    fig.suptitle(run_title("Noise and sleep disturbance", result))
    return fig


_LEVEL_MARKERS = ("o", "D", "s", "^", "v", "P")


def population_map(observers, result=None, start=None, end=None, view: str = "auto") -> Figure:
    """A population map in the style of the paper's figures 3-5.

    Cell outlines in grey (when the map geometry is known), one marker per observer by residents
    (circle 0, diamond the next level, square the next, ... for up to six distinct values; a
    scatter sized and coloured by residents otherwise), the runway as a black square with its
    extended centreline dashed, start and end as stars.

    Args:
        observers: observers dict / observers.csv path / Population.
        result: result.json dict or path (population geometry, scenario end points), optional.
        start, end: (x_m, y_m) overriding the scenario's end points, optional.
        view: "auto", "geographic" or "runway", as in :func:`ground_track_map`.

    Returns:
        The Figure (one map Axes, equal-distance aspect, km or degrees).
    """
    obs = as_observers(observers)
    result = as_result(result)
    mv = map_view(result, view)
    if "residents" not in obs:
        raise ValueError("observers: no residents column")
    meta = population_meta(obs, result)
    grid = map_grid(obs, meta)
    x = np.asarray(obs["x_m"], float) / 1e3
    y = np.asarray(obs["y_m"], float) / 1e3
    res = np.asarray(obs["residents"], float)
    extent = grid[2] if grid is not None else finite_extent_km((x, y))
    if mv.geographic:
        extent = mv.size_extent(grid_corners_km(grid) if grid is not None else (x, y))
    fig = Figure(figsize=map_figsize(extent, 10.0, extra_w=1.5 if discrete_levels(res) is not None else 3.0),
                 layout="constrained")
    ax = fig.add_subplot()
    if grid is not None:
        draw_grid_lines(ax, grid, mv, color="0.8", linewidth=0.5, zorder=1)
        if not mv.geographic:
            ax.set_xlim(grid[2][0], grid[2][1])
            ax.set_ylim(grid[2][2], grid[2][3])
    x, y = mv.xy_km(x, y)  # plotted from here on
    levels = discrete_levels(res)
    handles: list = []
    if levels is not None:
        size = 14 if res.size > 400 else 30
        for i, lev in enumerate(levels):
            m = res == lev
            style = dict(marker=_LEVEL_MARKERS[i], facecolors="none" if lev == 0 else "0.35",
                         edgecolors="0.35", linewidths=0.6)
            ax.scatter(x[m], y[m], s=size, zorder=2, **style)
            handles.append(Line2D([], [], linestyle="none", marker=_LEVEL_MARKERS[i], markersize=6,
                                  markerfacecolor="none" if lev == 0 else "0.35", markeredgecolor="0.35",
                                  label=f"{lev:,.0f} residents"))
    else:
        top = max(float(np.nanmax(res)), 1.0)
        art = ax.scatter(x, y, s=4 + 60 * np.clip(res, 0, None) / top, c=res, cmap="Blues",
                         edgecolors="0.5", linewidths=0.3, zorder=2)
        fig.colorbar(art, ax=ax, shrink=0.7).set_label("residents per cell")
    west = float(np.nanmin(obs["x_m"])) / 1e3 if grid is None else grid[2][0]
    handles += draw_runway(ax, west, mv)
    s_pt, e_pt = end_points_km(None, result)
    if start is not None:
        s_pt = (float(start[0]) / 1e3, float(start[1]) / 1e3, 0.0)
    if end is not None:
        e_pt = (float(end[0]) / 1e3, float(end[1]) / 1e3, 0.0)
    handles += draw_end_points(ax, s_pt, e_pt, mv) + draw_footprint(ax, result, mv)
    name = population_label(meta.get("name"))
    total = float(np.nansum(res))
    map_axes(ax, f"Population {name}: {total:,.0f} residents" if name else
              f"Population: {total:,.0f} residents", mv)
    ax.legend(handles=handles, loc="upper right", fontsize=8, framealpha=0.9)
    return fig
