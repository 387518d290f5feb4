"""Every figure of jaxarrival: run directories and notebook data -> matplotlib Figures and PNGs.

The figures are built on :class:`matplotlib.figure.Figure` directly, never through pyplot, so
importing or calling this module changes no global matplotlib state (backend, current figure,
rcParams) and needs no display: ``Figure.savefig`` renders PNGs with Agg.

Inputs are plain data: dicts of numpy arrays (as the readers below return them), the decoded
``result.json``, or paths. Nothing here imports JAX; this module is the last link of the chain
config -> model -> evaluator -> optimiser -> results -> plots (STYLE.md) and reaches back up none of it.

A run directory (written by the optimiser driver) holds:

* ``result.json``: awakenings, flight time, feasibility, the population's name and geometry
  (``grid_shape`` [rows, cols] or null, ``cell_dx_m``, ``cell_dy_m``, ``extent_m``), the scenario's
  end points, ``configuration_names`` (clean to landing) and per-restart results.
* ``trajectory.csv``: one row per node (t_s, distance_m, x_m, y_m, h_m, speeds, angles, thrust,
  coefficients, configuration name and index, violations).
* ``observers.csv``: one row per observer (x_m, y_m, residents, sel_db, lamax_db,
  percent_awakened, awakenings), row-major map order with the first row northernmost.
* ``convergence.csv``: generation, restart, best_feasible, median_feasible, feasible_share,
  best_violation.

Conventions of every figure: maps in km on both axes with an equal aspect ratio (MODEL.md §1 frame:
runway threshold at the origin, x along the landing direction, y to the left); altitude in ft;
speeds in kt; thrust per engine in lbf; angles in deg; time in s. The flap configurations keep the
paper's colours (figures 6-8): flaps up red, flaps 1 gold, flaps 5 blue, flaps 10 green, flaps 20
black; start is a blue star, end a red star, the runway a black square with its extended centreline
dashed (paper figures 3-5).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib import colormaps, patheffects
from matplotlib.colors import BoundaryNorm, ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator

# Registers the "3d" projection on older matplotlib releases (a no-op on newer ones).
from mpl_toolkits.mplot3d import Axes3D  # noqa: F401

from jaxarrival.cli_common import atomic_write_bytes
from jaxarrival.errors import InputError

__all__ = [
    "CONFIGURATION_COLOURS",
    "FT_PER_M",
    "RUN_FIGURES",
    "configuration_colour",
    "convergence",
    "dose_response_curves",
    "ground_track_map",
    "limits_from_config",
    "noise_maps",
    "npd_curves",
    "population_map",
    "profiles",
    "read_convergence_csv",
    "read_observers_csv",
    "read_result",
    "read_trajectory_csv",
    "restarts_summary",
    "save_run_figures",
    "trajectory_3d",
]

FT_PER_M = 1.0 / 0.3048
"""Feet per metre (1 ft = 0.3048 m exactly)."""

CONFIGURATION_COLOURS: tuple[str, ...] = ("red", "gold", "blue", "green", "black")
"""Colour of configuration index 0..4, clean to landing (paper figures 6-8)."""

_GREYS = colormaps["Greys"]
_EXTRA_COLOURS: tuple[str, ...] = ("tab:purple", "tab:brown", "tab:pink", "tab:cyan", "tab:olive")

RUN_FIGURES: tuple[str, ...] = (
    "trajectory_3d.png", "ground_track.png", "profiles.png", "noise_maps.png", "convergence.png",
    "restarts.png",
)
"""File names :func:`save_run_figures` can write, in order."""

_INT_COLUMNS = frozenset({"configuration_index", "generation", "restart"})
_TRAJECTORY_REQUIRED = ("x_m", "y_m", "h_m")
_OBSERVERS_REQUIRED = ("x_m", "y_m", "residents")
_CONVERGENCE_REQUIRED = ("generation", "restart", "best_feasible")

_START_STYLE = dict(marker="*", color="blue", markersize=15, markeredgecolor="k", linestyle="none")
_END_STYLE = dict(marker="*", color="red", markersize=15, markeredgecolor="k", linestyle="none")
_RUNWAY_STYLE = dict(marker="s", color="black", markersize=8, linestyle="none")
_CENTRELINE_STYLE = dict(color="black", linestyle="--", linewidth=1.0)


# --------------------------------------------------------------------------------------------
# Readers


def _read_csv_columns(path: str | os.PathLike, required: Sequence[str], what: str) -> dict[str, np.ndarray]:
    """A CSV with a header row -> {column: array}.

    A column whose every value parses as a float becomes a float64 array ('inf', '-inf' and 'nan'
    included); the integer columns (configuration_index, generation, restart) become int64; any
    other column stays a str array.
    """
    path = Path(path)
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except OSError as err:
        raise InputError(f"{what} {path}: cannot read ({err.strerror or err})") from None
    if not rows or not rows[0]:
        raise InputError(f"{what} {path}: empty file, expected a header row")
    header = [h.strip() for h in rows[0]]
    if len(set(header)) != len(header):
        raise InputError(f"{what} {path}: repeated column in header {header}")
    missing = [c for c in required if c not in header]
    if missing:
        raise InputError(f"{what} {path}: missing column(s) {missing} (header: {header})")
    body = [r for r in rows[1:] if r and any(cell.strip() for cell in r)]
    for i, r in enumerate(body):
        if len(r) != len(header):
            raise InputError(f"{what} {path}: data row {i + 1} has {len(r)} values, header has {len(header)}")
    out: dict[str, np.ndarray] = {}
    for j, name in enumerate(header):
        cells = [r[j].strip() for r in body]
        try:
            values = np.array([float(c) for c in cells], dtype=np.float64)
        except ValueError:
            if name in _INT_COLUMNS or name in required:
                bad = next(c for c in cells if not _is_float(c))
                raise InputError(f"{what} {path}: column {name} holds a non-number {bad!r}") from None
            out[name] = np.array(cells, dtype=str)
            continue
        if name in _INT_COLUMNS:
            if not np.all(np.isfinite(values)) or np.any(values != np.round(values)):
                raise InputError(f"{what} {path}: column {name} must hold integers")
            values = values.astype(np.int64)
        out[name] = values
    return out


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def read_trajectory_csv(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read a run's ``trajectory.csv``.

    Args:
        path: the file, or a run directory holding it.

    Returns:
        {column: (K,) array}: float64 for the numeric columns, int64 ``configuration_index``,
        str ``configuration``.

    Raises:
        InputError: unreadable file, missing x_m / y_m / h_m, ragged rows.
    """
    path = Path(path)
    if path.is_dir():
        path = path / "trajectory.csv"
    traj = _read_csv_columns(path, _TRAJECTORY_REQUIRED, "trajectory")
    if "configuration" in traj:
        traj["configuration"] = traj["configuration"].astype(str)
    return traj


def read_observers_csv(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read a run's ``observers.csv``.

    Args:
        path: the file, or a run directory holding it.

    Returns:
        {column: (N,) float64 array}: x_m, y_m, residents, and sel_db, lamax_db,
        percent_awakened, awakenings where present; rows in the file's (row-major map) order.
    """
    path = Path(path)
    if path.is_dir():
        path = path / "observers.csv"
    return _read_csv_columns(path, _OBSERVERS_REQUIRED, "observers")


def read_convergence_csv(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read a run's ``convergence.csv``.

    Args:
        path: the file, or a run directory holding it.

    Returns:
        {column: (G*R,) array}: int64 generation and restart, float64 best_feasible ('inf' while a
        restart has no feasible individual), median_feasible, feasible_share, best_violation.
    """
    path = Path(path)
    if path.is_dir():
        path = path / "convergence.csv"
    return _read_csv_columns(path, _CONVERGENCE_REQUIRED, "convergence")


def read_result(path: str | os.PathLike) -> dict[str, Any]:
    """Read a run's ``result.json`` (the file, or a run directory holding it) as a dict."""
    path = Path(path)
    if path.is_dir():
        path = path / "result.json"
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise InputError(f"result {path}: cannot read ({err.strerror or err})") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise InputError(f"result {path}: not valid JSON ({err.msg}, line {err.lineno})") from None
    if not isinstance(data, dict):
        raise InputError(f"result {path}: expected a JSON object, got {type(data).__name__}")
    return data


def _as_traj(traj) -> dict[str, np.ndarray]:
    if isinstance(traj, (str, os.PathLike)):
        return read_trajectory_csv(traj)
    if not isinstance(traj, Mapping):
        raise ValueError(f"traj: expected a dict of arrays or a path, got {type(traj).__name__}")
    missing = [k for k in _TRAJECTORY_REQUIRED if k not in traj]
    if missing:
        raise ValueError(f"traj: missing {missing} (has {sorted(traj)})")
    return {k: np.asarray(v) for k, v in traj.items()}


def _as_observers(observers) -> dict[str, Any]:
    """Observers as a dict: a dict of arrays, a run's observers.csv path, or a Population."""
    if isinstance(observers, (str, os.PathLike)):
        return read_observers_csv(observers)
    if isinstance(observers, Mapping):
        obs = {k: (np.asarray(v) if k not in ("grid_shape", "extent_m", "name") else v)
               for k, v in observers.items()}
    elif hasattr(observers, "x_m") and hasattr(observers, "y_m"):  # population.Population
        obs = {k: getattr(observers, k) for k in ("x_m", "y_m", "residents", "grid_shape",
                                                   "extent_m", "name") if hasattr(observers, k)}
        obs.update({k: np.asarray(obs[k], float) for k in ("x_m", "y_m", "residents") if k in obs})
    else:
        raise ValueError(f"observers: expected a dict of arrays, a path or a Population, "
                         f"got {type(observers).__name__}")
    missing = [k for k in ("x_m", "y_m") if k not in obs]
    if missing:
        raise ValueError(f"observers: missing {missing}")
    return obs


def _as_conv(conv) -> dict[str, np.ndarray]:
    if isinstance(conv, (str, os.PathLike)):
        return read_convergence_csv(conv)
    if not isinstance(conv, Mapping):
        raise ValueError(f"conv: expected a dict of arrays or a path, got {type(conv).__name__}")
    missing = [k for k in _CONVERGENCE_REQUIRED if k not in conv]
    if missing:
        raise ValueError(f"conv: missing {missing} (has {sorted(conv)})")
    return {k: np.asarray(v) for k, v in conv.items()}


def _as_result(result) -> dict[str, Any]:
    if result is None:
        return {}
    if isinstance(result, (str, os.PathLike)):
        return read_result(result)
    if not isinstance(result, Mapping):
        raise ValueError(f"result: expected a dict or a path, got {type(result).__name__}")
    return dict(result)


# --------------------------------------------------------------------------------------------
# Configuration colours and names


def configuration_colour(index: int) -> str:
    """Colour of configuration ``index`` (0 = clean): the paper's five, then extra ones."""
    index = int(index)
    if index < len(CONFIGURATION_COLOURS):
        return CONFIGURATION_COLOURS[index]
    return _EXTRA_COLOURS[(index - len(CONFIGURATION_COLOURS)) % len(_EXTRA_COLOURS)]


def _configuration_indices(traj: Mapping[str, np.ndarray], names: Sequence[str] | None) -> np.ndarray:
    """(K,) configuration index per node: the CSV's index, else the name's position in ``names``."""
    n = len(traj["x_m"])
    if "configuration_index" in traj:
        return np.asarray(traj["configuration_index"]).astype(np.int64)
    if "configuration" in traj:
        labels = [str(s) for s in np.asarray(traj["configuration"])]
        order = list(names) if names else list(dict.fromkeys(labels))
        unknown = sorted(set(labels) - set(order))
        if unknown:
            order = order + unknown
        return np.array([order.index(s) for s in labels], dtype=np.int64)
    return np.zeros(n, dtype=np.int64)


def _configuration_names(traj: Mapping[str, np.ndarray], result: Mapping, idx: np.ndarray) -> dict[int, str]:
    """{index: name} for the configurations the trajectory flies."""
    names = result.get("configuration_names") if result else None
    out: dict[int, str] = {}
    labels = np.asarray(traj["configuration"]).astype(str) if "configuration" in traj else None
    for i in sorted(set(int(v) for v in idx)):
        if names and 0 <= i < len(names):
            out[i] = str(names[i])
        elif labels is not None:
            out[i] = str(labels[np.flatnonzero(idx == i)[0]])
        else:
            out[i] = f"configuration {i}"
    return out


def _runs(idx: np.ndarray) -> list[tuple[int, int, int]]:
    """Maximal runs of equal configuration as (configuration, first node, last node + 1 inclusive).

    Each run reaches one node into the next so the coloured pieces join into one line: the
    segment from node j to j+1 takes node j's configuration.
    """
    k = len(idx)
    if k == 0:
        return []
    cuts = np.flatnonzero(np.diff(idx) != 0) + 1
    starts = np.concatenate([[0], cuts])
    stops = np.concatenate([cuts, [k]])
    return [(int(idx[a]), int(a), int(min(b + 1, k))) for a, b in zip(starts, stops)]


def _plot_by_configuration(ax, x, y, idx, z=None, **kw) -> None:
    for cfg, a, b in _runs(idx):
        if z is None:
            ax.plot(x[a:b], y[a:b], color=configuration_colour(cfg), **kw)
        else:
            ax.plot(x[a:b], y[a:b], z[a:b], color=configuration_colour(cfg), **kw)


def _configuration_handles(names: Mapping[int, str], linewidth: float = 2.5) -> list[Line2D]:
    return [Line2D([], [], color=configuration_colour(i), linewidth=linewidth, label=name)
            for i, name in names.items()]


def _traj_setup(traj, result) -> tuple[dict, dict, np.ndarray, dict[int, str]]:
    traj = _as_traj(traj)
    result = _as_result(result)
    idx = _configuration_indices(traj, result.get("configuration_names"))
    return traj, result, idx, _configuration_names(traj, result, idx)


# --------------------------------------------------------------------------------------------
# Map helpers: grids, end points, runway


def _population_meta(observers: Mapping | None, result: Mapping) -> dict[str, Any]:
    """The population's name and geometry: the observers' own (a Population), else result.json's."""
    meta: dict[str, Any] = {}
    pop = result.get("population") if result else None
    if isinstance(pop, Mapping):
        meta.update({k: v for k, v in pop.items() if v is not None})
    if observers is not None:  # a Population carries its own geometry, more specific than a result
        for k in ("name", "grid_shape", "extent_m"):
            if observers.get(k) is not None:
                meta[k] = observers[k]
    return meta


def _grid(obs: Mapping, meta: Mapping) -> tuple[int, int, tuple[float, float, float, float]] | None:
    """(rows, cols, extent_km) when the observers are a full row-major map, first row northernmost."""
    shape = meta.get("grid_shape")
    if shape is None or len(shape) != 2:
        return None
    rows, cols = int(shape[0]), int(shape[1])
    x = np.asarray(obs["x_m"], float)
    y = np.asarray(obs["y_m"], float)
    if rows < 1 or cols < 1 or rows * cols != x.size:
        return None
    gx, gy = x.reshape(rows, cols), y.reshape(rows, cols)
    # The observers must really be in the promised order, or imshow would draw a scrambled map.
    tol = 1e-6 * max(1.0, float(np.max(np.abs(x))), float(np.max(np.abs(y))))
    if not (np.allclose(gx, gx[:1, :], atol=tol) and np.allclose(gy, gy[:, :1], atol=tol)):
        return None
    if (rows > 1 and not np.all(np.diff(gy[:, 0]) < 0)) or (cols > 1 and not np.all(np.diff(gx[0]) > 0)):
        return None
    ext = meta.get("extent_m")
    if ext is not None and len(ext) == 4 and all(math.isfinite(float(v)) for v in ext):
        xmin, xmax, ymin, ymax = (float(v) for v in ext)
    else:
        dx = float(meta.get("cell_dx_m") or (gx[0, 1] - gx[0, 0] if cols > 1 else 1000.0))
        dy = float(meta.get("cell_dy_m") or (gy[0, 0] - gy[1, 0] if rows > 1 else 1000.0))
        xmin, xmax = gx[0, 0] - dx / 2, gx[0, -1] + dx / 2
        ymin, ymax = gy[-1, 0] - dy / 2, gy[0, 0] + dy / 2
    return rows, cols, (xmin / 1e3, xmax / 1e3, ymin / 1e3, ymax / 1e3)


def _end_points_km(traj: Mapping | None, result: Mapping) -> tuple[tuple[float, float, float] | None, ...]:
    """(start, end) as (x km, y km, h ft): the trajectory's end nodes, else result's scenario."""
    if traj is not None:
        x, y, h = (np.asarray(traj[k], float) for k in ("x_m", "y_m", "h_m"))
        return ((x[0] / 1e3, y[0] / 1e3, h[0] * FT_PER_M), (x[-1] / 1e3, y[-1] / 1e3, h[-1] * FT_PER_M))
    scen = result.get("scenario") if result else None
    out = []
    for key in ("initial", "final"):
        p = scen.get(key) if isinstance(scen, Mapping) else None
        if not isinstance(p, Mapping) or "x_m" not in p or "y_m" not in p:
            out.append(None)
            continue
        if "h_m" in p:
            h_ft = float(p["h_m"]) * FT_PER_M
        else:
            h_ft = float(p.get("h_ft", 0.0))
        out.append((float(p["x_m"]) / 1e3, float(p["y_m"]) / 1e3, h_ft))
    return tuple(out)


def _draw_runway(ax, x_west_km: float) -> list[Line2D]:
    """Runway (black square at the threshold) and its extended centreline back to ``x_west_km``."""
    ax.plot([min(x_west_km, 0.0), 0.0], [0.0, 0.0], **_CENTRELINE_STYLE, zorder=3)
    ax.plot([0.0], [0.0], **_RUNWAY_STYLE, zorder=6)
    return [Line2D([], [], **_RUNWAY_STYLE, label="runway"),
            Line2D([], [], **_CENTRELINE_STYLE, label="extended centreline")]


def _draw_end_points(ax, start, end) -> list[Line2D]:
    handles = []
    if start is not None:
        ax.plot([start[0]], [start[1]], **_START_STYLE, zorder=7)
        handles.append(Line2D([], [], **_START_STYLE, label="start"))
    if end is not None:
        ax.plot([end[0]], [end[1]], **_END_STYLE, zorder=7)
        handles.append(Line2D([], [], **_END_STYLE, label="end"))
    return handles


def _map_axes(ax, title: str) -> None:
    ax.set_xlabel("x, along the runway (km)")
    ax.set_ylabel("y, to the left (km)")
    ax.set_title(title)
    ax.set_aspect("equal")


def _draw_track(ax, traj, idx, **kw) -> None:
    x = np.asarray(traj["x_m"], float) / 1e3
    y = np.asarray(traj["y_m"], float) / 1e3
    lw = kw.pop("linewidth", 2.2)
    # a white halo keeps every configuration colour readable over any colour map
    halo = [patheffects.Stroke(linewidth=lw + 2.0, foreground="white"), patheffects.Normal()]
    _plot_by_configuration(ax, x, y, idx, linewidth=lw, zorder=5, path_effects=halo, **kw)


def _discrete_levels(values: np.ndarray, most: int = 6) -> np.ndarray | None:
    levels = np.unique(values[np.isfinite(values)])
    return levels if 0 < levels.size <= most else None


def _residents_layer(fig, ax, obs, grid):
    """Cells coloured by residents (imshow on a map grid, scatter sized by residents otherwise).

    A map of a few distinct values (the paper's 0 / 3 000 / 6 000) gets one grey per value, light
    enough for every configuration colour to show on top, and a colorbar with one band per value;
    any other gets a continuous grey scale.
    """
    res = np.asarray(obs["residents"], float)
    levels = _discrete_levels(res)
    if levels is not None:
        values = np.searchsorted(levels, res).astype(float)  # category 0..n-1 per cell
        cmap = ListedColormap(_GREYS(np.linspace(0.0, 0.45, levels.size)) if levels.size > 1
                              else _GREYS([0.2]))
        norm = BoundaryNorm(np.arange(levels.size + 1) - 0.5, cmap.N)
    else:
        values, cmap, norm = res, _truncated_greys(), None
    if grid is not None:
        rows, cols, extent = grid
        art = ax.imshow(values.reshape(rows, cols), origin="upper", extent=extent, cmap=cmap, norm=norm,
                        interpolation="nearest", zorder=1)
    else:
        top = max(float(np.nanmax(res)), 1.0) if res.size else 1.0
        sizes = 6.0 + 60.0 * np.clip(res, 0, None) / top
        art = ax.scatter(np.asarray(obs["x_m"]) / 1e3, np.asarray(obs["y_m"]) / 1e3, c=values, s=sizes,
                         cmap=cmap, norm=norm, edgecolors="0.5", linewidths=0.3, zorder=1)
    cb = fig.colorbar(art, ax=ax, shrink=0.8, pad=0.02)
    cb.set_label("residents per cell")
    if levels is not None:
        cb.set_ticks(np.arange(levels.size))
        cb.set_ticklabels([f"{v:,.0f}" for v in levels])
    return art


def _truncated_greys() -> ListedColormap:
    return ListedColormap(_GREYS(np.linspace(0.0, 0.5, 128)))


def _finite_extent_km(*arrays_km: tuple[np.ndarray, np.ndarray]) -> tuple[float, float, float, float]:
    xs = np.concatenate([np.ravel(a) for a, _ in arrays_km] + [np.zeros(1)])
    ys = np.concatenate([np.ravel(b) for _, b in arrays_km] + [np.zeros(1)])
    return float(np.nanmin(xs)), float(np.nanmax(xs)), float(np.nanmin(ys)), float(np.nanmax(ys))


def _search_box_km(result: Mapping) -> tuple[float, float, float, float] | None:
    box = (result.get("config") or {}).get("parameterization", {}).get("box") if result else None
    if not isinstance(box, Mapping):
        return None
    try:
        return tuple(float(box[k]) / 1e3 for k in ("x_min_m", "x_max_m", "y_min_m", "y_max_m"))
    except (KeyError, TypeError, ValueError):
        return None


# --------------------------------------------------------------------------------------------
# Run figures


def trajectory_3d(traj, observers=None, result=None) -> Figure:
    """The optimal path in 3-D as in the paper's figures 6-8.

    The path (x km, y km, h ft) is coloured by flap configuration, its ground track drawn on the
    ground plane in the same colours, start a blue star, end a red star, the runway a black square
    at the origin with the extended centreline dashed. x and y share one scale (the box aspect
    follows their ranges), so the ground track is true to shape.

    Args:
        traj: dict of (K,) arrays with x_m, y_m, h_m and configuration_index or configuration,
            or the path of a trajectory.csv.
        observers: optional observers (dict, path or Population); their extent widens the ground
            plane and the residents appear as grey dots.
        result: optional result.json dict or path: configuration names, title numbers.

    Returns:
        The Figure (one 3-D Axes).
    """
    traj, result, idx, names = _traj_setup(traj, result)
    x = np.asarray(traj["x_m"], float) / 1e3
    y = np.asarray(traj["y_m"], float) / 1e3
    h = np.asarray(traj["h_m"], float) * FT_PER_M
    fig = Figure(figsize=(11, 7.5), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    if observers is not None:
        obs = _as_observers(observers)
        ox, oy = np.asarray(obs["x_m"], float) / 1e3, np.asarray(obs["y_m"], float) / 1e3
        res = np.asarray(obs.get("residents", np.ones_like(ox)), float)
        keep = res > 0
        ax.scatter(ox[keep], oy[keep], np.zeros(int(keep.sum())), s=2, color="0.75", depthshade=False)
        xmin, xmax, ymin, ymax = _finite_extent_km((x, y), (ox, oy))
    else:
        xmin, xmax, ymin, ymax = _finite_extent_km((x, y))
    pad_x = 0.05 * max(xmax - xmin, 1.0)
    pad_y = 0.05 * max(ymax - ymin, 1.0)
    xmin, xmax, ymin, ymax = xmin - pad_x, xmax + pad_x, ymin - pad_y, ymax + pad_y
    _plot_by_configuration(ax, x, y, idx, z=h, linewidth=2.5)
    _plot_by_configuration(ax, x, y, idx, z=np.zeros_like(h), linewidth=1.2, alpha=0.55)
    for xi, yi, hi in ((x[0], y[0], h[0]), (x[-1], y[-1], h[-1])):  # drop lines to the ground track
        ax.plot([xi, xi], [yi, yi], [0.0, hi], color="0.5", linestyle=":", linewidth=0.8)
    ax.plot([xmin, 0.0], [0.0, 0.0], [0.0, 0.0], **_CENTRELINE_STYLE)
    ax.plot([0.0], [0.0], [0.0], **_RUNWAY_STYLE)
    ax.plot([x[0]], [y[0]], [h[0]], **_START_STYLE)
    ax.plot([x[-1]], [y[-1]], [h[-1]], **_END_STYLE)
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    h_top = max(float(np.nanmax(h)) if h.size else 0.0, 1.0) * 1.05
    ax.set_zlim(0.0, h_top)
    span = max(xmax - xmin, ymax - ymin)
    ax.set_box_aspect((xmax - xmin, ymax - ymin, 0.35 * span))  # x:y true, height exaggerated
    ax.set_xlabel("x, along the runway (km)")
    ax.set_ylabel("y, to the left (km)")
    ax.set_zlabel("altitude (ft)")
    ax.view_init(elev=22, azim=-60)
    ax.set_title(_run_title("Trajectory and ground track", result))
    handles = _configuration_handles(names) + [
        Line2D([], [], **_START_STYLE, label="start"), Line2D([], [], **_END_STYLE, label="end"),
        Line2D([], [], **_RUNWAY_STYLE, label="runway"),
    ]
    ax.legend(handles=handles, loc="upper left", fontsize=8, title="flap configuration")
    return fig


def _run_title(what: str, result: Mapping) -> str:
    parts = []
    pop = result.get("population") if result else None
    if isinstance(pop, Mapping) and pop.get("name"):
        parts.append(f"population {pop['name']}")
    if result and result.get("awakenings") is not None:
        try:
            parts.append(f"{float(result['awakenings']):,.0f} awakenings")
        except (TypeError, ValueError):
            pass
    if result and result.get("flight_time_s") is not None:
        try:
            parts.append(f"{float(result['flight_time_s']):.1f} s")
        except (TypeError, ValueError):
            pass
    if result and result.get("feasible") is False:
        parts.append("INFEASIBLE")
    return what + (" (" + ", ".join(parts) + ")" if parts else "")


def ground_track_map(traj, observers=None, result=None) -> Figure:
    """The ground track coloured by configuration over the population map.

    Cells are coloured by residents per cell (imshow of the grid when result.json's
    ``population.grid_shape`` — or a Population's — describes the observers; otherwise a scatter
    sized by residents). The runway is a black square at the origin with its extended centreline
    dashed; start and end are stars; the optimiser's search box is dotted when result.json's
    config holds it.

    Args:
        traj: trajectory dict or trajectory.csv path.
        observers: observers dict / observers.csv path / Population, or None for the track alone.
        result: result.json dict or path (population geometry, names, title numbers), optional.

    Returns:
        The Figure (one map Axes, equal aspect, km).
    """
    traj, result, idx, names = _traj_setup(traj, result)
    x = np.asarray(traj["x_m"], float) / 1e3
    y = np.asarray(traj["y_m"], float) / 1e3
    obs = _as_observers(observers) if observers is not None else None
    grid = None
    parts = [(x, y)]
    if obs is not None:
        grid = _grid(obs, _population_meta(obs, result)) if "residents" in obs else None
        parts.append((np.asarray(obs["x_m"], float) / 1e3, np.asarray(obs["y_m"], float) / 1e3))
        if grid is not None:
            parts.append((np.array(grid[2][:2]), np.array(grid[2][2:])))
    extent = _finite_extent_km(*parts)
    fig = Figure(figsize=_map_figsize(extent, 9.0, extra_w=4.0), layout="constrained")
    ax = fig.add_subplot()
    extra: list = []
    if obs is not None and "residents" in obs:
        _residents_layer(fig, ax, obs, grid)
    box = _search_box_km(result)
    if box is not None:
        bx0, bx1, by0, by1 = box
        ax.plot([bx0, bx1, bx1, bx0, bx0], [by0, by0, by1, by1, by0], color="0.35", linestyle=":",
                linewidth=1.0, zorder=2)
        extra.append(Line2D([], [], color="0.35", linestyle=":", label="search box"))
    extra = _draw_runway(ax, extent[0]) + extra
    _draw_track(ax, traj, idx)
    start, end = _end_points_km(traj, result)
    extra += _draw_end_points(ax, start, end)
    _map_axes(ax, _run_title("Ground track", result))
    if grid is not None:
        ax.set_xlim(grid[2][0], grid[2][1])
        ax.set_ylim(grid[2][2], grid[2][3])
    fig.legend(handles=_configuration_handles(names) + extra, loc="outside right upper", fontsize=8,
               title="flap configuration")
    return fig


def _map_figsize(extent_km, panel_w: float, panels: int = 1, extra_w: float = 1.5,
                 extra_h: float = 1.6) -> tuple[float, float]:
    """A figure size whose panels have the map's own aspect, so colorbars match the map height."""
    xmin, xmax, ymin, ymax = extent_km
    aspect = (ymax - ymin) / max(xmax - xmin, 1e-9)
    aspect = float(np.clip(aspect, 0.25, 1.6))
    return panel_w * panels + extra_w, panel_w * aspect + extra_h


def limits_from_config(config: Mapping | None) -> dict[str, Any]:
    """Constraint limits for :func:`profiles` from a resolved config dict (result.json's "config").

    Reads aircraft.thrust_per_engine_min_lbf / _max_lbf, aircraft.configurations[*].alpha_min_deg /
    alpha_max_deg and constraints.bank_max_deg, gamma_min_deg, gamma_max_deg; absent keys are
    left out.

    Returns:
        dict with any of: thrust_per_engine_min_lbf, thrust_per_engine_max_lbf, bank_max_deg,
        gamma_min_deg, gamma_max_deg, alpha_ranges_deg (list of (lo, hi) per configuration index).
    """
    out: dict[str, Any] = {}
    if not isinstance(config, Mapping):
        return out
    air = config.get("aircraft")
    if isinstance(air, Mapping):
        for k in ("thrust_per_engine_min_lbf", "thrust_per_engine_max_lbf"):
            if _is_number(air.get(k)):
                out[k] = float(air[k])
        confs = air.get("configurations")
        if isinstance(confs, Sequence) and confs and all(
                isinstance(c, Mapping) and _is_number(c.get("alpha_min_deg")) and _is_number(c.get("alpha_max_deg"))
                for c in confs):
            out["alpha_ranges_deg"] = [(float(c["alpha_min_deg"]), float(c["alpha_max_deg"])) for c in confs]
    con = config.get("constraints")
    if isinstance(con, Mapping):
        for k in ("bank_max_deg", "gamma_min_deg", "gamma_max_deg"):
            if _is_number(con.get(k)):
                out[k] = float(con[k])
    return out


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


_PROFILE_ROWS = (
    # (key, y label, scale)
    ("h_m", "altitude (ft)", FT_PER_M),
    ("v_i_kt", "speed (kt)", 1.0),
    ("thrust_per_engine_lbf", "thrust per engine (lbf)", 1.0),
    ("alpha_deg", "angle of attack α (deg)", 1.0),
    ("mu_deg", "bank angle μ (deg)", 1.0),
    ("gamma_deg", "flight-path angle γ (deg)", 1.0),
)


def _hline(ax, value, label=None, **kw) -> None:
    style = dict(color="0.3", linestyle="--", linewidth=1.0)
    style.update(kw)
    ax.axhline(value, label=label, **style)


def profiles(traj, result=None, limits: Mapping[str, Any] | None = None) -> Figure:
    """Node histories against distance flown (left column, km) and time (right column, s).

    Rows: altitude (ft); indicated V_I (solid) and true V_T (dashed) airspeed (kt); thrust per
    engine (lbf); angle of attack (deg); bank (deg); flight-path angle (deg). Every curve is
    coloured by flap configuration. Limits, when given, are dashed lines: thrust idle/rated, each
    configuration's α range over its own stretch (in its colour), ±bank limit, γ range.

    Args:
        traj: trajectory dict or trajectory.csv path; needs x_m, y_m, h_m; uses t_s and
            distance_m (distance is rebuilt from x, y, h when absent), and whichever of v_i_kt,
            v_t_kt, thrust_per_engine_lbf, alpha_deg, mu_deg, gamma_deg are present.
        result: result.json dict or path (configuration names, title), optional.
        limits: see :func:`limits_from_config` for the keys; all optional.

    Returns:
        The Figure: 6 rows x 2 columns of Axes.
    """
    traj, result, idx, names = _traj_setup(traj, result)
    limits = dict(limits or {})
    if "distance_m" in traj:
        dist_km = np.asarray(traj["distance_m"], float) / 1e3
    else:
        pts = np.stack([np.asarray(traj[k], float) for k in ("x_m", "y_m", "h_m")], 1)
        dist_km = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))]) / 1e3
    columns = [(dist_km, "distance flown (km)", "against distance flown")]
    if "t_s" in traj:
        columns.append((np.asarray(traj["t_s"], float), "time (s)", "against time"))
    fig = Figure(figsize=(7 * len(columns), 17), layout="constrained")
    axes = fig.subplots(len(_PROFILE_ROWS), len(columns), sharex="col", squeeze=False)
    for c, (xv, xlabel, ctitle) in enumerate(columns):
        for r, (key, ylabel, scale) in enumerate(_PROFILE_ROWS):
            ax = axes[r, c]
            ax.grid(True, alpha=0.3)
            ax.set_ylabel(ylabel)
            if r == 0:
                ax.set_title(ctitle)
            if r == len(_PROFILE_ROWS) - 1:
                ax.set_xlabel(xlabel)
            if key not in traj:
                ax.text(0.5, 0.5, f"no {key} in the trajectory", transform=ax.transAxes,
                        ha="center", va="center", color="0.4")
                continue
            yv = np.asarray(traj[key], float) * scale
            _plot_by_configuration(ax, xv, yv, idx, linewidth=2.0)
            if key == "v_i_kt" and "v_t_kt" in traj:
                _plot_by_configuration(ax, xv, np.asarray(traj["v_t_kt"], float), idx, linewidth=1.5,
                                       linestyle="--")
                ax.legend(handles=[Line2D([], [], color="0.3", label="V_I, indicated"),
                                   Line2D([], [], color="0.3", linestyle="--", label="V_T, true")],
                          loc="best", fontsize=8)
            elif key == "thrust_per_engine_lbf":
                # A limit far from the curve (rated thrust, typically) would flatten it: such a
                # limit is named in the legend, not drawn.
                fin = yv[np.isfinite(yv)]
                lo, hi = (float(fin.min()), float(fin.max())) if fin.size else (0.0, 1.0)
                reach = 1.5 * max(hi - lo, 0.1 * max(abs(hi), 1.0))
                handles = []
                for k, lab in (("thrust_per_engine_min_lbf", "idle"), ("thrust_per_engine_max_lbf", "rated")):
                    if k not in limits:
                        continue
                    v = float(limits[k])
                    if lo - reach <= v <= hi + reach:
                        _hline(ax, v)
                        handles.append(Line2D([], [], color="0.3", linestyle="--", label=f"{lab} {v:,.0f} lbf"))
                    else:
                        handles.append(Line2D([], [], color="none", label=f"{lab} {v:,.0f} lbf (off scale)"))
                if handles:
                    ax.legend(handles=handles, loc="best", fontsize=8)
            elif key == "alpha_deg" and limits.get("alpha_ranges_deg"):
                ranges = limits["alpha_ranges_deg"]
                for cfg, a, b in _runs(idx):
                    if 0 <= cfg < len(ranges):
                        for v in ranges[cfg]:
                            ax.plot([xv[a], xv[b - 1]], [v, v], color=configuration_colour(cfg),
                                    linestyle="--", linewidth=1.0, alpha=0.8)
            elif key == "mu_deg" and "bank_max_deg" in limits:
                _hline(ax, limits["bank_max_deg"], label=f"±{limits['bank_max_deg']:g} deg")
                _hline(ax, -limits["bank_max_deg"])
                ax.legend(loc="best", fontsize=8)
            elif key == "gamma_deg":
                for k in ("gamma_min_deg", "gamma_max_deg"):
                    if k in limits:
                        _hline(ax, limits[k])
    fig.suptitle(_run_title("Node histories", result))
    fig.legend(handles=_configuration_handles(names), loc="outside lower center",
               ncol=max(1, len(names)), title="flap configuration")
    return fig


def _value_layer(fig, ax, obs, grid, values: np.ndarray, cmap: str, label: str, vmin=None):
    if grid is not None:
        rows, cols, extent = grid
        art = ax.imshow(values.reshape(rows, cols), origin="upper", extent=extent, cmap=cmap,
                        interpolation="nearest", vmin=vmin, zorder=1)
    else:
        art = ax.scatter(np.asarray(obs["x_m"]) / 1e3, np.asarray(obs["y_m"]) / 1e3, c=values, s=18,
                         cmap=cmap, vmin=vmin, marker="s", edgecolors="none", zorder=1)
    cb = fig.colorbar(art, ax=ax, shrink=0.85, pad=0.02)
    cb.set_label(label)
    return art


def noise_maps(observers, result=None, traj=None) -> Figure:
    """SEL and awakenings per cell, two map panels with colorbars; ground track overlaid if given.

    Args:
        observers: observers dict / observers.csv path with x_m, y_m, sel_db and awakenings
            (awakenings is rebuilt as residents * percent_awakened / 100 when only those exist).
        result: result.json dict or path (population geometry, title), optional.
        traj: trajectory dict or path, optional; overlaid coloured by configuration.

    Returns:
        The Figure with the SEL map (left) and the awakenings map (right).
    """
    obs = _as_observers(observers)
    result = _as_result(result)
    meta = _population_meta(obs, result)
    grid = _grid(obs, meta)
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
        traj, _, idx, names = _traj_setup(traj, result)
    ox, oy = np.asarray(obs["x_m"], float) / 1e3, np.asarray(obs["y_m"], float) / 1e3
    extent = grid[2] if grid is not None else _finite_extent_km((ox, oy))
    fig = Figure(figsize=_map_figsize(extent, 7.0, panels=2, extra_w=2.5, extra_h=2.4),
                 layout="constrained")
    ax_sel, ax_awak = fig.subplots(1, 2, sharex=True, sharey=True)
    _value_layer(fig, ax_sel, obs, grid, sel, "magma", "SEL, outdoor (dB(A))")
    _value_layer(fig, ax_awak, obs, grid, awak, "Reds", "awakenings per cell (people)", vmin=0.0)
    total = float(np.nansum(awak))
    start, end = _end_points_km(traj, result)
    for ax, title in ((ax_sel, "Sound exposure level by cell"),
                      (ax_awak, f"Awakenings by cell (total {total:,.0f})")):
        handles = _draw_runway(ax, extent[0])
        if traj is not None:
            _draw_track(ax, traj, idx, linewidth=1.8)
            handles = _configuration_handles(names, 2.0) + handles
        handles += _draw_end_points(ax, start, end)
        _map_axes(ax, title)
    if grid is not None:
        ax_sel.set_xlim(extent[0], extent[1])
        ax_sel.set_ylim(extent[2], extent[3])
    fig.legend(handles=handles, loc="outside lower center", ncol=min(len(handles), 6), fontsize=8,
               title="flap configuration" if traj is not None else None)
    fig.suptitle(_run_title("Noise and sleep disturbance", result))
    return fig


def _by_restart(conv: Mapping[str, np.ndarray], key: str) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    gen = np.asarray(conv["generation"])
    rst = np.asarray(conv["restart"])
    vals = np.asarray(conv[key], float)
    out = {}
    for r in np.unique(rst):
        sel = rst == r
        order = np.argsort(gen[sel], kind="stable")
        out[int(r)] = (gen[sel][order], vals[sel][order])
    return out


def convergence(conv, result=None) -> Figure:
    """GA convergence: best feasible awakenings per generation, one line per restart.

    Panels: best feasible awakenings (median of the feasible individuals thin and dashed where the
    table has it; a restart with no feasible individual yet, 'inf', leaves a gap), the feasible
    share of each restart's population, and the best max_violation (symlog, 0 once feasible).

    Args:
        conv: convergence dict or convergence.csv path.
        result: result.json dict or path (title), optional.

    Returns:
        The Figure (2 or 3 Axes sharing the generation axis).
    """
    conv = _as_conv(conv)
    result = _as_result(result)
    keys = ["best_feasible"] + [k for k in ("feasible_share", "best_violation") if k in conv]
    fig = Figure(figsize=(10, 3.2 * len(keys) + 1.0), layout="constrained")
    axes = fig.subplots(len(keys), 1, sharex=True, squeeze=False)[:, 0]
    restarts = sorted(int(r) for r in np.unique(np.asarray(conv["restart"])))
    palette = [f"C{i % 10}" for i in range(len(restarts))]
    colour = dict(zip(restarts, palette))
    best = _by_restart(conv, "best_feasible")
    median = _by_restart(conv, "median_feasible") if "median_feasible" in conv else {}
    ax = axes[0]
    for r in restarts:
        g, v = best[r]
        ax.plot(g, np.where(np.isfinite(v), v, np.nan), color=colour[r], linewidth=1.8,
                marker="o" if g.size < 30 else None, markersize=3, label=f"restart {r}")
        if r in median:
            gm, vm = median[r]
            ax.plot(gm, np.where(np.isfinite(vm), vm, np.nan), color=colour[r], linewidth=0.8,
                    linestyle="--", alpha=0.6)
    ax.set_ylabel("best feasible awakenings (people)")
    ax.set_title("Best feasible awakenings per generation" + (" (dashed: median of feasible)" if median else ""))
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8, ncol=max(1, math.ceil(len(restarts) / 8)))
    for ax, key in zip(axes[1:], keys[1:]):
        series = _by_restart(conv, key)
        for r in restarts:
            g, v = series[r]
            ax.plot(g, v, color=colour[r], linewidth=1.5, label=f"restart {r}")
        ax.grid(True, alpha=0.3)
        if key == "feasible_share":
            ax.set_ylabel("feasible share (fraction)")
            ax.set_title("Share of feasible individuals")
            ax.set_ylim(-0.03, 1.03)
        else:
            ax.set_ylabel("best max violation (normalised, -)")
            ax.set_title("Smallest constraint violation")
            ax.set_yscale("symlog", linthresh=1e-4)
    axes[-1].set_xlabel("generation")
    axes[-1].xaxis.set_major_locator(MaxNLocator(integer=True))
    fig.suptitle(_run_title("GA convergence", result))
    return fig


def restarts_summary(result) -> Figure:
    """Final awakenings of every restart as bars (filled feasible, hatched infeasible).

    Args:
        result: result.json dict or path with restarts.awakenings (R,) and restarts.feasible (R,).

    Returns:
        The Figure (one Axes).
    """
    result = _as_result(result)
    rs = result.get("restarts")
    if not isinstance(rs, Mapping) or "awakenings" not in rs:
        raise ValueError("result: no restarts.awakenings")
    awak = np.array([np.nan if v is None else float(v) for v in rs["awakenings"]], dtype=float)
    feas = np.asarray(rs.get("feasible", [True] * awak.size), dtype=bool)
    fig = Figure(figsize=(max(6, 0.6 * awak.size + 3), 4.5), layout="constrained")
    ax = fig.add_subplot()
    xs = np.arange(awak.size)
    shown = np.where(np.isfinite(awak), awak, 0.0)
    ax.bar(xs[feas], shown[feas], color="tab:blue", label="feasible")
    if np.any(~feas):
        ax.bar(xs[~feas], shown[~feas], color="white", edgecolor="tab:red", hatch="//", label="infeasible")
    ok = feas & np.isfinite(awak)
    if np.any(ok):
        ax.axhline(np.min(awak[ok]), color="k", linestyle="--", linewidth=1.0,
                   label=f"best {np.min(awak[ok]):,.0f}")
    ax.set_xticks(xs)
    ax.set_xlabel("restart")
    ax.set_ylabel("awakenings (people)")
    ax.set_title(_run_title("Final awakenings per restart", result))
    ax.legend(loc="best", fontsize=8)
    ax.grid(True, axis="y", alpha=0.3)
    return fig


# --------------------------------------------------------------------------------------------
# Notebook figures


def npd_curves(distances_ft, thrusts_lbf, sel_db, lamax_db=None) -> Figure:
    """NPD curves: SEL (and L_Amax) against slant distance, one line per thrust, log distance axis.

    Args:
        distances_ft: (D,) tabulated distances, ft.
        thrusts_lbf: (T,) tabulated thrusts per engine, lbf.
        sel_db: (T, D) SEL, dB(A) (MODEL.md §8 table).
        lamax_db: (T, D) L_Amax, dB(A), optional (a second panel).

    Returns:
        The Figure (1 or 2 Axes).
    """
    d = np.asarray(distances_ft, float)
    t = np.asarray(thrusts_lbf, float)
    tables = [("SEL", np.asarray(sel_db, float))]
    if lamax_db is not None:
        tables.append(("L_Amax", np.asarray(lamax_db, float)))
    for name, tab in tables:
        if tab.shape != (t.size, d.size):
            raise ValueError(f"npd_curves: {name} table has shape {tab.shape}, expected "
                             f"(thrusts, distances) = {(t.size, d.size)}")
    fig = Figure(figsize=(6.5 * len(tables), 5), layout="constrained")
    axes = fig.subplots(1, len(tables), sharey=True, squeeze=False)[0]
    colours = [f"C{i % 10}" for i in range(t.size)]
    for ax, (name, tab) in zip(axes, tables):
        for i in range(t.size):
            ax.plot(d, tab[i], marker="o", markersize=3, color=colours[i], label=f"{t[i]:,.0f} lbf")
        ax.set_xscale("log")
        ax.set_xlabel("slant distance (ft)")
        ax.set_ylabel(f"{name} (dB(A))")
        ax.set_title(f"{name} against distance")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(title="thrust per engine", fontsize=8)
    fig.suptitle("Noise-power-distance curves")
    return fig


def _curve_values(curve, sel_in: np.ndarray, name: str) -> np.ndarray:
    v = curve(sel_in) if callable(curve) else curve
    v = np.asarray(v, float)
    if v.shape != sel_in.shape:
        raise ValueError(f"dose_response_curves: {name} has shape {v.shape}, expected {sel_in.shape}")
    return v


def dose_response_curves(sel_in_db, fican=None, ansi=None, curves: Mapping[str, Any] | None = None) -> Figure:
    """Percent awakened against indoor SEL, as in the paper's figure 2.

    Each curve is either an array over ``sel_in_db`` or a function of it (e.g.
    ``lambda s: np.asarray(cost.percent_awakened(s, DoseResponse(), "fican1997"))``).

    Args:
        sel_in_db: (M,) indoor SEL, dB(A).
        fican: FICAN 1997 curve (solid), optional.
        ansi: ANSI 2008 curve (dashed), optional.
        curves: more curves, {label: array or function}.

    Returns:
        The Figure (one Axes).
    """
    sel_in = np.asarray(sel_in_db, float)
    items: list[tuple[str, Any, str]] = []
    if fican is not None:
        items.append(("FICAN 1997", fican, "-"))
    if ansi is not None:
        items.append(("ANSI S12.9-2008", ansi, "--"))
    for label, curve in (curves or {}).items():
        items.append((str(label), curve, "-."))
    if not items:
        raise ValueError("dose_response_curves: pass fican, ansi or curves")
    fig = Figure(figsize=(7.5, 5), layout="constrained")
    ax = fig.add_subplot()
    for i, (label, curve, style) in enumerate(items):
        ax.plot(sel_in, _curve_values(curve, sel_in, label), linestyle=style, color=f"C{i}",
                linewidth=2.0, label=label)
    ax.set_xlabel("indoor sound exposure level, SEL_in (dB(A))")
    ax.set_ylabel("percent awakened (%)")
    ax.set_title("Dose-response: percent of awakenings against indoor SEL")
    ax.set_xlim(float(np.min(sel_in)), float(np.max(sel_in)))
    ax.set_ylim(bottom=0.0)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left")
    return fig


_LEVEL_MARKERS = ("o", "D", "s", "^", "v", "P")


def population_map(observers, result=None, start=None, end=None) -> Figure:
    """A population map in the style of the paper's figures 3-5.

    Cell outlines in grey (when the map geometry is known), one marker per observer by residents
    (circle 0, diamond the next level, square the next, ... for up to six distinct values; a
    scatter sized and coloured by residents otherwise), the runway as a black square with its
    extended centreline dashed, start and end as stars.

    Args:
        observers: observers dict / observers.csv path / Population.
        result: result.json dict or path (population geometry, scenario end points), optional.
        start, end: (x_m, y_m) overriding the scenario's end points, optional.

    Returns:
        The Figure (one map Axes, equal aspect, km).
    """
    obs = _as_observers(observers)
    result = _as_result(result)
    if "residents" not in obs:
        raise ValueError("observers: no residents column")
    meta = _population_meta(obs, result)
    grid = _grid(obs, meta)
    x = np.asarray(obs["x_m"], float) / 1e3
    y = np.asarray(obs["y_m"], float) / 1e3
    res = np.asarray(obs["residents"], float)
    extent = grid[2] if grid is not None else _finite_extent_km((x, y))
    fig = Figure(figsize=_map_figsize(extent, 10.0, extra_w=1.5 if _discrete_levels(res) is not None else 3.0),
                 layout="constrained")
    ax = fig.add_subplot()
    if grid is not None:
        rows, cols, (x0, x1, y0, y1) = grid
        ax.vlines(np.linspace(x0, x1, cols + 1), y0, y1, color="0.8", linewidth=0.5, zorder=1)
        ax.hlines(np.linspace(y0, y1, rows + 1), x0, x1, color="0.8", linewidth=0.5, zorder=1)
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
    levels = _discrete_levels(res)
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
    west = float(np.nanmin(x)) if grid is None else grid[2][0]
    handles += _draw_runway(ax, west)
    s_pt, e_pt = _end_points_km(None, result)
    if start is not None:
        s_pt = (float(start[0]) / 1e3, float(start[1]) / 1e3, 0.0)
    if end is not None:
        e_pt = (float(end[0]) / 1e3, float(end[1]) / 1e3, 0.0)
    handles += _draw_end_points(ax, s_pt, e_pt)
    name = meta.get("name")
    total = float(np.nansum(res))
    _map_axes(ax, f"Population {name}: {total:,.0f} residents" if name else
              f"Population: {total:,.0f} residents")
    ax.legend(handles=handles, loc="upper right", fontsize=8, framealpha=0.9)
    return fig


# --------------------------------------------------------------------------------------------
# Run directory -> PNGs


def _save_png(fig: Figure, path: Path, dpi: float) -> Path:
    """Write atomically (cli_common.atomic_write_bytes): a reader never sees half a PNG."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    atomic_write_bytes(path, buf.getvalue())
    return path


def save_run_figures(run_dir: str | os.PathLike, traj=None, observers=None, result=None, conv=None,
                     limits: Mapping[str, Any] | None = None, dpi: float = 110,
                     out_dir: str | os.PathLike | None = None) -> list[Path]:
    """Read a run directory and write its figures as PNGs.

    Writes trajectory_3d.png, ground_track.png, profiles.png, noise_maps.png, convergence.png and
    restarts.png. Whatever is passed in is used instead of the file: pass the driver's in-memory
    data to skip re-reading. convergence.png is skipped when there is no convergence table,
    noise_maps.png when there are no observers, restarts.png when result.json has no restarts.

    Args:
        run_dir: the run directory (result.json and trajectory.csv required unless passed).
        traj, observers, result, conv: the data, or None to read the run directory's file.
        limits: constraint lines for the profiles; default: read from result.json's "config"
            (:func:`limits_from_config`).
        dpi: PNG resolution.
        out_dir: where to write the PNGs (default: run_dir).

    Returns:
        The paths written, in the order above.
    """
    run_dir = Path(run_dir)
    out = Path(out_dir) if out_dir is not None else run_dir
    out.mkdir(parents=True, exist_ok=True)
    result = read_result(run_dir) if result is None else _as_result(result)
    traj = read_trajectory_csv(run_dir) if traj is None else _as_traj(traj)
    if observers is None and (run_dir / "observers.csv").exists():
        observers = read_observers_csv(run_dir)
    if observers is not None:
        observers = _as_observers(observers)
    if conv is None and (run_dir / "convergence.csv").exists():
        conv = read_convergence_csv(run_dir)
    if limits is None:
        limits = limits_from_config(result.get("config"))
    jobs: list[tuple[str, Callable[[], Figure]]] = [
        ("trajectory_3d.png", lambda: trajectory_3d(traj, observers, result)),
        ("ground_track.png", lambda: ground_track_map(traj, observers, result)),
        ("profiles.png", lambda: profiles(traj, result, limits)),
    ]
    if observers is not None and "sel_db" in observers:
        jobs.append(("noise_maps.png", lambda: noise_maps(observers, result, traj)))
    if conv is not None:
        jobs.append(("convergence.png", lambda: convergence(conv, result)))
    if isinstance(result.get("restarts"), Mapping) and result["restarts"].get("awakenings"):
        jobs.append(("restarts.png", lambda: restarts_summary(result)))
    return [_save_png(make(), out / name, dpi) for name, make in jobs]
