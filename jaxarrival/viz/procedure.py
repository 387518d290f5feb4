"""A procedure's figure: the optimum and the procedure's legs over the ground, and both height
profiles with the altitude windows at the fixes (a run's ``procedure/procedure.png``)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from jaxarrival.io.atomic import atomic_write_bytes
from jaxarrival.viz.style import FT_PER_M, draw_footprint, frame_view, map_axes


def procedure_figure(optimum: Mapping[str, np.ndarray], flown: Mapping[str, np.ndarray],
                     legs: Sequence[np.ndarray], fixes: Sequence[Mapping], title: str = "",
                     elevation_ft: float | None = None, *, frame=None, view: str = "auto",
                     footprint_m=None) -> Figure:
    """The figure of one procedure.

    The ground track is drawn north up on longitude and latitude when ``frame`` is given (a
    runway scenario) unless ``view`` is "runway", else in the runway frame (km).

    Args:
        optimum, flown: node columns x_m, y_m, h_m (K,) of the optimum and of the procedure re-flown.
        legs: each leg as an (P, 2) polyline, m (TF and RF alternately, the first a TF).
        fixes: the waypoint rows (name, x_m, y_m, altitude_min_ft, altitude_max_ft).
        title: the figure's title.
        elevation_ft: the threshold's elevation where the fixes' altitudes are above mean sea
            level (a runway scenario): the profiles are drawn as altitudes; None: heights above
            the threshold.
        frame: the runway frame (:class:`jaxarrival.geo.frame.RunwayFrame`) of a runway
            scenario, or None.
        view: "auto" (geographic when ``frame`` is given), "geographic" or "runway".
        footprint_m: the population data's extent, a closed ring [[x_m, y_m], ...] in the
            runway frame, dashed grey; None: not drawn.
    """
    mv = frame_view(frame, view)
    up = 0.0 if elevation_ft is None else float(elevation_ft)
    fig = Figure(figsize=(13.0, 5.0))
    ax, prof = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    ax.plot(*mv.xy(optimum["x_m"], optimum["y_m"]), color="0.5", lw=4, alpha=0.5, label="optimum")
    for i, line in enumerate(legs):
        ax.plot(*mv.xy(line[:, 0], line[:, 1]), color="#1f77b4" if i % 2 == 0 else "#d62728", lw=1.6,
                label=("TF legs" if i == 0 else "RF legs" if i == 1 else None))
    for f in fixes:
        fx, fy = (float(v) for v in mv.xy(float(f["x_m"]), float(f["y_m"])))
        ax.plot(fx, fy, "k^", ms=5)
        ax.annotate(str(f["name"]), (fx, fy), fontsize=7, xytext=(3, 3), textcoords="offset points")
    if footprint_m is not None:
        draw_footprint(ax, {"population": {"footprint_m": footprint_m}}, mv)
    if mv.geographic:
        tx, ty = (float(v) for v in mv.xy(0.0, 0.0))
        ax.plot(tx, ty, "ks", ms=6, label=f"runway {mv.frame.name}, threshold")
        map_axes(ax, "ground track", mv, adjustable="datalim")
    else:
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x (km)")
        ax.set_ylabel("y (km)")
        ax.set_title("ground track")
    ax.legend(loc="best", fontsize=8)

    def dist(c):
        x, y = np.asarray(c["x_m"], float), np.asarray(c["y_m"], float)
        return np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))]) / 1852.0

    prof.plot(dist(optimum), np.asarray(optimum["h_m"]) * FT_PER_M + up, color="0.5", lw=4, alpha=0.5,
              label="optimum")
    prof.plot(dist(flown), np.asarray(flown["h_m"]) * FT_PER_M + up, color="#1f77b4", lw=1.6,
              label="procedure re-flown")
    d = dist(flown)
    xs = np.asarray(flown["x_m"], float)
    ys = np.asarray(flown["y_m"], float)
    for f in fixes:
        k = int(np.argmin(np.hypot(xs - float(f["x_m"]), ys - float(f["y_m"]))))
        lo, hi = f.get("altitude_min_ft"), f.get("altitude_max_ft")
        if lo not in (None, "") and hi not in (None, ""):
            prof.plot([d[k], d[k]], [float(lo), float(hi)], color="k", lw=2.5, solid_capstyle="butt")
    prof.set_xlabel("ground distance (NM)")
    prof.set_ylabel("height above the threshold (ft)" if elevation_ft is None else "altitude (ft MSL)")
    prof.legend(loc="best", fontsize=8)
    prof.set_title("profile and altitude windows")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def save_procedure_figure(path, optimum, flown, legs, fixes, title: str = "", elevation_ft=None, *,
                          frame=None, view: str = "auto", footprint_m=None) -> None:
    """Write :func:`procedure_figure` as a PNG, atomically."""
    import io
    buf = io.BytesIO()
    procedure_figure(optimum, flown, legs, fixes, title, elevation_ft, frame=frame, view=view,
                     footprint_m=footprint_m).savefig(buf, format="png", dpi=110)
    atomic_write_bytes(Path(path), buf.getvalue())
