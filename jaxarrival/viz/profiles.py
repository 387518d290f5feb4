"""The trajectory in 3-D and its profiles against the constraints (altitude, speeds, angles, thrust)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from mpl_toolkits.mplot3d import Axes3D  # noqa: F401

from jaxarrival.parsing import is_finite_number
from jaxarrival.viz.style import (
    CENTRELINE_STYLE,
    END_STYLE,
    RUNWAY_STYLE,
    START_STYLE,
    FT_PER_M,
    as_observers,
    configuration_handles,
    draw_footprint,
    finite_extent_km,
    footprint_ring_m,
    map_view,
    plot_by_configuration,
    run_title,
    runs,
    traj_setup,
    configuration_colour,
)

# --------------------------------------------------------------------------------------------
# Run figures


def trajectory_3d(traj, observers=None, result=None, view: str = "auto") -> Figure:
    """The optimal path in 3-D as in the paper's figures 6-8.

    The path (x km, y km, h ft) is coloured by flap configuration, its ground track drawn on the
    ground plane in the same colours, start a blue star, end a red star, the runway a black square
    at the origin with the extended centreline dashed. x and y share one scale (the box aspect
    follows their ranges), so the ground track is true to shape. For a runway scenario the
    horizontal axes are longitude and latitude (north toward the back right), their box aspect
    scaled by cos(latitude) for the same truth to shape.

    Args:
        traj: dict of (K,) arrays with x_m, y_m, h_m and configuration_index or configuration,
            or the path of a trajectory.csv.
        observers: optional observers (dict, path or Population); their extent widens the ground
            plane and the residents appear as grey dots.
        result: optional result.json dict or path: configuration names, title numbers, the
            runway of a runway scenario.
        view: "auto", "geographic" or "runway", as in
            :func:`jaxarrival.viz.maps.ground_track_map` (the horizontal axes).

    Returns:
        The Figure (one 3-D Axes).
    """
    traj, result, idx, names = traj_setup(traj, result)
    mv = map_view(result, view)
    x, y = mv.xy(traj["x_m"], traj["y_m"])
    h = np.asarray(traj["h_m"], float) * FT_PER_M
    fig = Figure(figsize=(11, 7.5), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    x_west_m = float(np.nanmin(traj["x_m"]))
    tx, ty = (float(v) for v in mv.xy(0.0, 0.0))
    if observers is not None:
        obs = as_observers(observers)
        ox, oy = mv.xy(obs["x_m"], obs["y_m"])
        res = np.asarray(obs.get("residents", np.ones_like(ox)), float)
        keep = res > 0
        ax.scatter(ox[keep], oy[keep], np.zeros(int(keep.sum())), s=2, color="0.75", depthshade=False)
        parts = [(x, y), (ox, oy)]
        x_west_m = min(x_west_m, float(np.nanmin(obs["x_m"])))
    else:
        parts = [(x, y)]
    ring = footprint_ring_m(result)
    if ring is not None:
        parts.append(mv.xy(ring[:, 0], ring[:, 1]))
    xmin, xmax, ymin, ymax = finite_extent_km(*parts, ([tx], [ty]), with_origin=False)
    unit = 1.0 if not mv.geographic else 1.0 / 111.0  # pad at least 50 m (a degree of latitude: 111 km)
    pad_x = 0.05 * max(xmax - xmin, unit * mv.aspect)
    pad_y = 0.05 * max(ymax - ymin, unit)
    xmin, xmax, ymin, ymax = xmin - pad_x, xmax + pad_x, ymin - pad_y, ymax + pad_y
    plot_by_configuration(ax, x, y, idx, z=h, linewidth=2.5)
    plot_by_configuration(ax, x, y, idx, z=np.zeros_like(h), linewidth=1.2, alpha=0.55)
    for xi, yi, hi in ((x[0], y[0], h[0]), (x[-1], y[-1], h[-1])):  # drop lines to the ground track
        ax.plot([xi, xi], [yi, yi], [0.0, hi], color="0.5", linestyle=":", linewidth=0.8)
    if mv.geographic:
        cx, cy = mv.polyline([min(x_west_m, 0.0), 0.0], [0.0, 0.0])
    else:
        cx, cy = np.array([xmin, 0.0]), np.array([0.0, 0.0])
    ax.plot(cx, cy, np.zeros_like(cx), **CENTRELINE_STYLE)
    ax.plot([tx], [ty], [0.0], **RUNWAY_STYLE)
    ax.plot([x[0]], [y[0]], [h[0]], **START_STYLE)
    ax.plot([x[-1]], [y[-1]], [h[-1]], **END_STYLE)
    footprint = draw_footprint(ax, result, mv, z=0.0)
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    h_top = max(float(np.nanmax(h)) if h.size else 0.0, 1.0) * 1.05
    ax.set_zlim(0.0, h_top)
    wx, wy = (xmax - xmin) / mv.aspect, ymax - ymin  # equal distances: a degree of longitude is shorter
    span = max(wx, wy)
    ax.set_box_aspect((wx, wy, 0.35 * span))  # x:y true, height exaggerated
    xlabel, ylabel = mv.labels
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_zlabel("altitude (ft)")
    ax.view_init(elev=22, azim=-60)
    ax.set_title(run_title("Trajectory and ground track", result))
    handles = configuration_handles(names) + [
        Line2D([], [], **START_STYLE, label="start"), Line2D([], [], **END_STYLE, label="end"),
        Line2D([], [], **RUNWAY_STYLE, label="runway" if mv.frame is None else f"runway {mv.frame.name}"),
    ] + footprint
    ax.legend(handles=handles, loc="upper left", fontsize=8, title="flap configuration")
    return fig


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
            if is_finite_number(air.get(k)):
                out[k] = float(air[k])
        confs = air.get("configurations")
        if isinstance(confs, Sequence) and confs and all(
                isinstance(c, Mapping) and is_finite_number(c.get("alpha_min_deg")) and is_finite_number(c.get("alpha_max_deg"))
                for c in confs):
            out["alpha_ranges_deg"] = [(float(c["alpha_min_deg"]), float(c["alpha_max_deg"])) for c in confs]
    con = config.get("constraints")
    if isinstance(con, Mapping):
        for k in ("bank_max_deg", "gamma_min_deg", "gamma_max_deg"):
            if is_finite_number(con.get(k)):
                out[k] = float(con[k])
    return out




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
    traj, result, idx, names = traj_setup(traj, result)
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
            if key == "alpha_deg" and not np.isfinite(yv).any() and "cl" in traj:
                # an ANP type has no lift curve (docs/ANP_MODEL.md section 3): show C_L instead
                yv = np.asarray(traj["cl"], float)
                ax.set_ylabel("lift coefficient C_L (no α)")
            plot_by_configuration(ax, xv, yv, idx, linewidth=2.0)
            if key == "v_i_kt" and "v_t_kt" in traj:
                plot_by_configuration(ax, xv, np.asarray(traj["v_t_kt"], float), idx, linewidth=1.5,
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
                for cfg, a, b in runs(idx):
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
    fig.suptitle(run_title("Node histories", result))
    fig.legend(handles=configuration_handles(names), loc="outside lower center",
               ncol=max(1, len(names)), title="flap configuration")
    return fig
