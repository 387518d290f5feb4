"""What every figure shares: the paper's colours and markers, the run data's plain-dict forms,
map axes and views, tracks coloured by flap configuration, population layers.

Conventions of every figure: a map is drawn in one of two views (:class:`MapView`). The runway
view: km on both axes with an equal aspect ratio (docs/model.md §1 frame: runway threshold at the
origin, x along the landing direction, y to the left), the only view of a paper (runway-frame)
run. The geographic view, the default of a runway scenario (result.json has a ``runway``): north
up, longitude on x and latitude on y in degrees, the aspect 1 / cos(threshold latitude) so that a
km is as long east-west as north-south, the points taken from the runway frame by
:meth:`jaxarrival.geo.frame.RunwayFrame.to_lonlat`. Altitude in
ft; speeds in kt; thrust per engine in lbf; angles in deg; time in s. The flap configurations
keep the paper's colours (figures 6-8): flaps up red, flaps 1 gold, flaps 5 blue, flaps 10 green,
flaps 20 black; start is a blue star, end a red star, the runway a black square with its
extended centreline dashed (paper figures 3-5)."""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib import colormaps, patheffects
from matplotlib.collections import LineCollection
from matplotlib.colors import BoundaryNorm, ListedColormap
from matplotlib.lines import Line2D
from mpl_toolkits.mplot3d import Axes3D  # noqa: F401

from jaxarrival.geo.frame import RunwayFrame
from jaxarrival.populations.base import population_label  # noqa: F401  (the figures' titles; re-exported)
from jaxarrival.io.readers import (
    CONVERGENCE_REQUIRED,
    TRAJECTORY_REQUIRED,
    read_convergence_csv,
    read_observers_csv,
    read_result,
    read_trajectory_csv,
)

FT_PER_M = 1.0 / 0.3048
"""Feet per metre (1 ft = 0.3048 m exactly)."""

CONFIGURATION_COLOURS: tuple[str, ...] = ("red", "gold", "blue", "green", "black")
"""Colour of configuration index 0..4, clean to landing (paper figures 6-8)."""

_GREYS = colormaps["Greys"]
_EXTRA_COLOURS: tuple[str, ...] = ("tab:purple", "tab:brown", "tab:pink", "tab:cyan", "tab:olive")

START_STYLE = dict(marker="*", color="blue", markersize=15, markeredgecolor="k", linestyle="none")
END_STYLE = dict(marker="*", color="red", markersize=15, markeredgecolor="k", linestyle="none")
RUNWAY_STYLE = dict(marker="s", color="black", markersize=8, linestyle="none")
CENTRELINE_STYLE = dict(color="black", linestyle="--", linewidth=1.0)
FOOTPRINT_STYLE = dict(color="0.45", linestyle="--", linewidth=1.3)
FOOTPRINT_LABEL = "population data ends here"

log = logging.getLogger(__name__)


def _as_table(value, reader, required, what: str) -> dict[str, np.ndarray]:
    """A dict of arrays from a dict of arrays or a path (read with ``reader``), checked for columns."""
    if isinstance(value, (str, os.PathLike)):
        return reader(value)
    if not isinstance(value, Mapping):
        raise ValueError(f"{what}: expected a dict of arrays or a path, got {type(value).__name__}")
    missing = [k for k in required if k not in value]
    if missing:
        raise ValueError(f"{what}: missing {missing} (has {sorted(value)})")
    return {k: np.asarray(v) for k, v in value.items()}


def as_traj(traj) -> dict[str, np.ndarray]:
    return _as_table(traj, read_trajectory_csv, TRAJECTORY_REQUIRED, "traj")


def as_observers(observers) -> dict[str, Any]:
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


def as_conv(conv) -> dict[str, np.ndarray]:
    return _as_table(conv, read_convergence_csv, CONVERGENCE_REQUIRED, "conv")


def as_result(result) -> dict[str, Any]:
    if result is None:
        return {}
    if isinstance(result, (str, os.PathLike)):
        return read_result(result)
    if not isinstance(result, Mapping):
        raise ValueError(f"result: expected a dict or a path, got {type(result).__name__}")
    return dict(result)


# --------------------------------------------------------------------------------------------
# Views: the runway frame in km, or north-up longitude and latitude

VIEWS: tuple[str, ...] = ("auto", "geographic", "runway")
"""The ``view`` of a map figure: auto (geographic when result.json has a runway, else runway),
geographic (north up, longitude and latitude), runway (the runway frame in km)."""


def frame_of(result: Mapping | None) -> RunwayFrame | None:
    """The runway frame of a runway scenario's result.json, from its ``runway`` entry; None for a
    paper (runway-frame) run, which has none.

    Args:
        result: the decoded result.json; its ``runway`` holds latitude_deg, longitude_deg,
            course_true_deg, elevation_m (or elevation_ft; 0 when neither) and name (else
            airport and ident).

    Raises:
        ValueError: the entry lacks the threshold or the course.
    """
    runway = result.get("runway") if isinstance(result, Mapping) else None
    if not isinstance(runway, Mapping):
        return None
    missing = [k for k in ("latitude_deg", "longitude_deg", "course_true_deg") if runway.get(k) is None]
    if missing:
        raise ValueError(f"result: runway entry lacks {missing} (has {sorted(runway)})")
    if runway.get("elevation_m") is not None:
        elevation_m = float(runway["elevation_m"])
    else:
        elevation_m = float(runway.get("elevation_ft") or 0.0) / FT_PER_M
    name = runway.get("name") or " ".join(str(runway[k]) for k in ("airport", "ident") if runway.get(k))
    # x along the frame's axis: a departure's frame is the runway end's course turned round
    course = runway.get("frame_x_true_deg", runway["course_true_deg"])
    return RunwayFrame(float(runway["latitude_deg"]), float(runway["longitude_deg"]), elevation_m,
                       float(course), str(name or "runway"))


@dataclass(frozen=True)
class MapView:
    """How a map draws runway-frame points: in km (``frame`` None) or as longitude, latitude.

    Attributes:
        frame: the runway frame of a runway scenario for the geographic view; None: the runway view.
    """

    frame: RunwayFrame | None = None

    @property
    def geographic(self) -> bool:
        return self.frame is not None

    @property
    def aspect(self) -> float:
        """Data units of y per unit of x on screen: 1 km = 1 km; 1 / cos(latitude) for degrees."""
        return 1.0 if self.frame is None else 1.0 / math.cos(math.radians(self.frame.latitude_deg))

    def xy(self, x_m, y_m) -> tuple[np.ndarray, np.ndarray]:
        """Runway-frame points (m, any shape) -> plotted coordinates (km, or lon/lat degrees)."""
        x_m, y_m = np.asarray(x_m, float), np.asarray(y_m, float)
        if self.frame is None:
            return x_m / 1e3, y_m / 1e3
        return self.frame.to_lonlat(x_m, y_m)

    def xy_km(self, x_km, y_km) -> tuple[np.ndarray, np.ndarray]:
        """As :meth:`xy`, from runway-frame km."""
        return self.xy(np.asarray(x_km, float) * 1e3, np.asarray(y_km, float) * 1e3)

    def polyline(self, x_m, y_m, per_segment: int = 16) -> tuple[np.ndarray, np.ndarray]:
        """A runway-frame polyline of straight segments, plotted: in the geographic view each
        segment is cut into ``per_segment`` pieces so that it stays the frame's straight line."""
        x_m, y_m = np.asarray(x_m, float), np.asarray(y_m, float)
        if self.frame is not None and x_m.size > 1:
            t = np.linspace(0.0, 1.0, per_segment + 1)[:-1]
            x_m = np.concatenate([x_m[:-1, None] + np.diff(x_m)[:, None] * t, x_m[-1:, None]], None)
            y_m = np.concatenate([y_m[:-1, None] + np.diff(y_m)[:, None] * t, y_m[-1:, None]], None)
        return self.xy(x_m, y_m)

    def size_extent(self, *parts_km: tuple[np.ndarray, np.ndarray]) -> tuple[float, float, float, float]:
        """The extent of runway-frame parts (km) in plotted units scaled to equal distances (for
        :func:`map_figsize`): the parts' own km extent, or longitude * cos(latitude), latitude."""
        if self.frame is None:
            return finite_extent_km(*parts_km)
        plotted = [self.xy_km(a, b) for a, b in parts_km] + [self.xy(0.0, 0.0)]
        lon0, lon1, lat0, lat1 = finite_extent_km(*plotted, with_origin=False)
        return lon0 / self.aspect, lon1 / self.aspect, lat0, lat1

    @property
    def labels(self) -> tuple[str, str]:
        if self.frame is None:
            return "x, along the runway (km)", "y, to the left (km)"
        return "longitude [deg E]", "latitude [deg N]"


def check_view(view: str) -> str:
    """``view`` itself when it is one of :data:`VIEWS`, else ValueError naming it."""
    if view not in VIEWS:
        raise ValueError(f"view: expected one of {list(VIEWS)}, got {view!r}")
    return view


def frame_view(frame: RunwayFrame | None, view: str = "auto") -> MapView:
    """The :class:`MapView` of ``view`` (one of :data:`VIEWS`) for a run in ``frame`` (None: a
    paper run, drawn in the runway view whatever ``view`` asks, with a warning for geographic).

    Raises:
        ValueError: ``view`` is not one of :data:`VIEWS`.
    """
    check_view(view)
    if view == "geographic" and frame is None:
        log.warning("view='geographic': a runway-frame run has no runway on the Earth; "
                    "drawing the runway frame instead")
    return MapView(frame if view != "runway" else None)


def map_view(result: Mapping | None, view: str = "auto") -> MapView:
    """The :class:`MapView` of a figure of ``result`` (result.json): :func:`frame_of` and
    :func:`frame_view`."""
    return frame_view(frame_of(result), view)


RUNWAY_VIEW = MapView()
"""The runway frame in km, the view of a paper run."""


# --------------------------------------------------------------------------------------------
# Configuration colours and names


def configuration_colour(index: int) -> str:
    """Colour of configuration ``index`` (0 = clean): the paper's five, then extra ones."""
    index = int(index)
    if index < len(CONFIGURATION_COLOURS):
        return CONFIGURATION_COLOURS[index]
    return _EXTRA_COLOURS[(index - len(CONFIGURATION_COLOURS)) % len(_EXTRA_COLOURS)]


def configuration_indices(traj: Mapping[str, np.ndarray], names: Sequence[str] | None) -> np.ndarray:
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


def runs(idx: np.ndarray) -> list[tuple[int, int, int]]:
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


def plot_by_configuration(ax, x, y, idx, z=None, **kw) -> None:
    for cfg, a, b in runs(idx):
        if z is None:
            ax.plot(x[a:b], y[a:b], color=configuration_colour(cfg), **kw)
        else:
            ax.plot(x[a:b], y[a:b], z[a:b], color=configuration_colour(cfg), **kw)


def configuration_handles(names: Mapping[int, str], linewidth: float = 2.5) -> list[Line2D]:
    return [Line2D([], [], color=configuration_colour(i), linewidth=linewidth, label=name)
            for i, name in names.items()]


def traj_setup(traj, result) -> tuple[dict, dict, np.ndarray, dict[int, str]]:
    traj = as_traj(traj)
    result = as_result(result)
    idx = configuration_indices(traj, result.get("configuration_names"))
    return traj, result, idx, _configuration_names(traj, result, idx)


# --------------------------------------------------------------------------------------------
# Map helpers: grids, end points, runway


def population_meta(observers: Mapping | None, result: Mapping) -> dict[str, Any]:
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


def map_grid(obs: Mapping, meta: Mapping) -> tuple[int, int, tuple[float, float, float, float]] | None:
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


def end_points_km(traj: Mapping | None, result: Mapping) -> tuple[tuple[float, float, float] | None, ...]:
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


def draw_runway(ax, x_west_km: float, view: MapView = RUNWAY_VIEW) -> list[Line2D]:
    """Runway (black square at the threshold) and its extended centreline back to ``x_west_km``
    (runway frame)."""
    cx, cy = view.polyline([min(x_west_km, 0.0) * 1e3, 0.0], [0.0, 0.0])
    ax.plot(cx, cy, **CENTRELINE_STYLE, zorder=3)
    tx, ty = view.xy(0.0, 0.0)
    ax.plot(np.ravel(tx), np.ravel(ty), **RUNWAY_STYLE, zorder=6)
    label = "runway" if view.frame is None else f"runway {view.frame.name}, threshold"
    return [Line2D([], [], **RUNWAY_STYLE, label=label),
            Line2D([], [], **CENTRELINE_STYLE, label="extended centreline")]


def draw_end_points(ax, start, end, view: MapView = RUNWAY_VIEW) -> list[Line2D]:
    """Start and end stars; ``start``, ``end``: (x km, y km, ...) in the runway frame, or None."""
    handles = []
    for point, style, label in ((start, START_STYLE, "start"), (end, END_STYLE, "end")):
        if point is None:
            continue
        px, py = view.xy_km(point[0], point[1])
        ax.plot(np.ravel(px), np.ravel(py), **style, zorder=7)
        handles.append(Line2D([], [], **style, label=label))
    return handles


def draw_north(ax) -> None:
    """A small north arrow in the upper left corner (geographic view: north is up)."""
    ax.annotate("N", xy=(0.04, 0.97), xytext=(0.04, 0.87), xycoords="axes fraction",
                textcoords="axes fraction", ha="center", va="top", fontsize=9, fontweight="bold",
                arrowprops=dict(arrowstyle="-|>", color="black", linewidth=1.2), zorder=8)


def map_axes(ax, title: str, view: MapView = RUNWAY_VIEW, adjustable: str = "box") -> None:
    """Axis labels, title and the equal-distance aspect of a map Axes (a north arrow when
    geographic).

    Args:
        adjustable: what the aspect adjusts, "box" or "datalim" (matplotlib's
            ``set_aspect(adjustable=...)``).
    """
    xlabel, ylabel = view.labels
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    if view.geographic:
        ax.set_aspect(view.aspect, adjustable=adjustable)
        draw_north(ax)
        # a pcolormesh pins the limits to the grid's corners: leave room for the threshold's mark
        (x0, y0), (x1, y1) = ax.dataLim.get_points()
        if adjustable == "box" and np.all(np.isfinite([x0, y0, x1, y1])) and x1 > x0 and y1 > y0:
            pad_x, pad_y = 0.03 * (x1 - x0), 0.03 * (y1 - y0)
            ax.set_xlim(x0 - pad_x, x1 + pad_x)
            ax.set_ylim(y0 - pad_y, y1 + pad_y)
    else:
        ax.set_aspect("equal")


def footprint_ring_m(result: Mapping | None) -> np.ndarray | None:
    """(P, 2) result.json's ``population.footprint_m`` (runway frame, m), or None when absent."""
    pop = result.get("population") if isinstance(result, Mapping) else None
    ring = pop.get("footprint_m") if isinstance(pop, Mapping) else None
    if ring is None:
        return None
    ring = np.asarray(ring, float).reshape(-1, 2)
    return ring if ring.shape[0] >= 2 else None


def draw_footprint(ax, result: Mapping | None, view: MapView = RUNWAY_VIEW, z=None) -> list[Line2D]:
    """The population data's extent, result.json's ``population.footprint_m`` (a closed ring of
    [x_m, y_m] in the runway frame), as a dashed grey outline; nothing when absent.

    Args:
        z: draw on this height of a 3-D Axes (the ground plane), or None for a 2-D map.

    Returns:
        The legend handle, "population data ends here", or [] when there is no footprint.
    """
    ring = footprint_ring_m(result)
    if ring is None:
        return []
    fx, fy = view.xy(ring[:, 0], ring[:, 1])
    if z is None:
        ax.plot(fx, fy, **FOOTPRINT_STYLE, zorder=4, label=FOOTPRINT_LABEL)
    else:
        ax.plot(fx, fy, np.full(fx.shape, float(z)), **FOOTPRINT_STYLE, label=FOOTPRINT_LABEL)
    return [Line2D([], [], **FOOTPRINT_STYLE, label=FOOTPRINT_LABEL)]


def grid_corners_km(grid) -> tuple[np.ndarray, np.ndarray]:
    """The four corners (x km, y km) of a :func:`map_grid` grid's extent."""
    x0, x1, y0, y1 = grid[2]
    return np.array([x0, x1, x1, x0]), np.array([y0, y0, y1, y1])


def _cell_corners(grid, view: MapView) -> tuple[np.ndarray, np.ndarray]:
    """(rows + 1, cols + 1) plotted corners of a grid's cells, first row northernmost (frame)."""
    rows, cols, (x0, x1, y0, y1) = grid
    cx, cy = np.meshgrid(np.linspace(x0, x1, cols + 1) * 1e3, np.linspace(y1, y0, rows + 1) * 1e3)
    return view.xy(cx, cy)


def draw_grid_image(ax, values: np.ndarray, grid, view: MapView = RUNWAY_VIEW, **kw):
    """One value per cell of a map grid: an image in the runway view; in the geographic view a
    pcolormesh of the cells' corners, which may be turned against north."""
    rows, cols, extent = grid
    values = np.asarray(values).reshape(rows, cols)
    if not view.geographic:
        return ax.imshow(values, origin="upper", extent=extent, interpolation="nearest", **kw)
    gx, gy = _cell_corners(grid, view)
    return ax.pcolormesh(gx, gy, values, shading="flat", **kw)


def draw_grid_lines(ax, grid, view: MapView = RUNWAY_VIEW, **kw) -> None:
    """The cell outlines of a map grid."""
    rows, cols, (x0, x1, y0, y1) = grid
    if not view.geographic:
        ax.vlines(np.linspace(x0, x1, cols + 1), y0, y1, **kw)
        ax.hlines(np.linspace(y0, y1, rows + 1), x0, x1, **kw)
        return
    gx, gy = _cell_corners(grid, view)
    lines = [np.column_stack([gx[:, j], gy[:, j]]) for j in range(cols + 1)]
    lines += [np.column_stack([gx[i], gy[i]]) for i in range(rows + 1)]
    ax.add_collection(LineCollection(lines, **kw))


def draw_track(ax, traj, idx, view: MapView = RUNWAY_VIEW, **kw) -> None:
    x, y = view.xy(traj["x_m"], traj["y_m"])
    lw = kw.pop("linewidth", 2.2)
    # a white halo keeps every configuration colour readable over any colour map
    halo = [patheffects.Stroke(linewidth=lw + 2.0, foreground="white"), patheffects.Normal()]
    plot_by_configuration(ax, x, y, idx, linewidth=lw, zorder=5, path_effects=halo, **kw)


def discrete_levels(values: np.ndarray, most: int = 6) -> np.ndarray | None:
    levels = np.unique(values[np.isfinite(values)])
    return levels if 0 < levels.size <= most else None


def residents_layer(fig, ax, obs, grid, view: MapView = RUNWAY_VIEW):
    """Cells coloured by residents (an image of a map grid, a scatter sized by residents otherwise).

    A map of a few distinct values (the paper's 0 / 3 000 / 6 000) gets one grey per value, light
    enough for every configuration colour to show on top, and a colorbar with one band per value;
    any other gets a continuous grey scale.
    """
    res = np.asarray(obs["residents"], float)
    levels = discrete_levels(res)
    if levels is not None:
        values = np.searchsorted(levels, res).astype(float)  # category 0..n-1 per cell
        cmap = ListedColormap(_GREYS(np.linspace(0.0, 0.45, levels.size)) if levels.size > 1
                              else _GREYS([0.2]))
        norm = BoundaryNorm(np.arange(levels.size + 1) - 0.5, cmap.N)
    else:
        values, cmap, norm = res, _truncated_greys(), None
    if grid is not None:
        art = draw_grid_image(ax, values, grid, view, cmap=cmap, norm=norm, zorder=1)
    else:
        top = max(float(np.nanmax(res)), 1.0) if res.size else 1.0
        sizes = 6.0 + 60.0 * np.clip(res, 0, None) / top
        ox, oy = view.xy(obs["x_m"], obs["y_m"])
        art = ax.scatter(ox, oy, c=values, s=sizes, cmap=cmap, norm=norm, edgecolors="0.5",
                         linewidths=0.3, zorder=1)
    cb = fig.colorbar(art, ax=ax, shrink=0.8, pad=0.02)
    cb.set_label("residents per cell")
    if levels is not None:
        cb.set_ticks(np.arange(levels.size))
        cb.set_ticklabels([f"{v:,.0f}" for v in levels])
    return art


def _truncated_greys() -> ListedColormap:
    return ListedColormap(_GREYS(np.linspace(0.0, 0.5, 128)))


def finite_extent_km(*arrays_km: tuple[np.ndarray, np.ndarray],
                     with_origin: bool = True) -> tuple[float, float, float, float]:
    """(xmin, xmax, ymin, ymax) of (x, y) parts, the origin (the threshold) included by default."""
    origin = [np.zeros(1)] if with_origin else []
    xs = np.concatenate([np.ravel(a) for a, _ in arrays_km] + origin)
    ys = np.concatenate([np.ravel(b) for _, b in arrays_km] + origin)
    return float(np.nanmin(xs)), float(np.nanmax(xs)), float(np.nanmin(ys)), float(np.nanmax(ys))


def search_box_km(result: Mapping) -> tuple[float, float, float, float] | None:
    box = (result.get("config") or {}).get("parameterization", {}).get("box") if result else None
    if not isinstance(box, Mapping):
        return None
    try:
        return tuple(float(box[k]) / 1e3 for k in ("x_min_m", "x_max_m", "y_min_m", "y_max_m"))
    except (KeyError, TypeError, ValueError):
        return None


def run_title(what: str, result: Mapping) -> str:
    """``what`` and the run's numbers: runway (a runway scenario), population (its
    :func:`population_label`), awakenings, flight time, INFEASIBLE."""
    parts = []
    runway = result.get("runway") if result else None
    if isinstance(runway, Mapping) and runway.get("name"):
        parts.append(str(runway["name"]))
    pop = result.get("population") if result else None
    if isinstance(pop, Mapping) and pop.get("name"):
        parts.append(f"population {population_label(pop['name'])}")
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


def map_figsize(extent_km, panel_w: float, panels: int = 1, extra_w: float = 1.5,
                 extra_h: float = 1.6) -> tuple[float, float]:
    """A figure size whose panels have the map's own aspect, so colorbars match the map height."""
    xmin, xmax, ymin, ymax = extent_km
    aspect = (ymax - ymin) / max(xmax - xmin, 1e-9)
    aspect = float(np.clip(aspect, 0.25, 1.6))
    return panel_w * panels + extra_w, panel_w * aspect + extra_h
