"""A procedure's figure: the optimum and the procedure's legs over the ground, and both height
profiles with the altitude windows at the fixes (a run's ``procedure/procedure.png``)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from jaxarrival.io.atomic import atomic_write_bytes
from jaxarrival.viz.style import FT_PER_M


def procedure_figure(optimum: Mapping[str, np.ndarray], flown: Mapping[str, np.ndarray],
                     legs: Sequence[np.ndarray], fixes: Sequence[Mapping], title: str = "",
                     elevation_ft: float | None = None) -> Figure:
    """The figure of one procedure.

    Args:
        optimum, flown: node columns x_m, y_m, h_m (K,) of the optimum and of the procedure re-flown.
        legs: each leg as an (P, 2) polyline, m (TF and RF alternately, the first a TF).
        fixes: the waypoint rows (name, x_m, y_m, altitude_min_ft, altitude_max_ft).
        title: the figure's title.
        elevation_ft: the threshold's elevation where the fixes' altitudes are above mean sea
            level (a runway scenario): the profiles are drawn as altitudes; None: heights above
            the threshold.
    """
    up = 0.0 if elevation_ft is None else float(elevation_ft)
    fig = Figure(figsize=(13.0, 5.0))
    ax, prof = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    ax.plot(np.asarray(optimum["x_m"]) / 1e3, np.asarray(optimum["y_m"]) / 1e3, color="0.5", lw=4,
            alpha=0.5, label="optimum")
    for i, line in enumerate(legs):
        ax.plot(line[:, 0] / 1e3, line[:, 1] / 1e3, color="#1f77b4" if i % 2 == 0 else "#d62728", lw=1.6,
                label=("TF legs" if i == 0 else "RF legs" if i == 1 else None))
    for f in fixes:
        ax.plot(float(f["x_m"]) / 1e3, float(f["y_m"]) / 1e3, "k^", ms=5)
        ax.annotate(str(f["name"]), (float(f["x_m"]) / 1e3, float(f["y_m"]) / 1e3), fontsize=7,
                    xytext=(3, 3), textcoords="offset points")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (km)")
    ax.set_ylabel("y (km)")
    ax.legend(loc="best", fontsize=8)
    ax.set_title("ground track")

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


def save_procedure_figure(path, optimum, flown, legs, fixes, title: str = "", elevation_ft=None) -> None:
    """Write :func:`procedure_figure` as a PNG, atomically."""
    import io
    buf = io.BytesIO()
    procedure_figure(optimum, flown, legs, fixes, title, elevation_ft).savefig(buf, format="png", dpi=110)
    atomic_write_bytes(Path(path), buf.getvalue())
