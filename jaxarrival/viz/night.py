"""A night's figure: every route's ground track over the residents with the L_night contours,
and every flight's height profile (a traffic run's ``night.png``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from jaxarrival.io.atomic import atomic_write_bytes
from jaxarrival.viz.style import draw_footprint, frame_view, map_axes

ROUTE_COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b",
                 "#e377c2")
TYPE_STYLES = ("-", "--", ":", "-.")


def night_figure(rep, flights, pop, grid=None, title: str = "",
                 levels_db=(40.0, 45.0, 50.0, 55.0), *, view: str = "auto",
                 footprint_m=None) -> Figure:
    """The figure of a :class:`jaxarrival.traffic.night.NightReport`.

    The ground tracks are drawn north up on longitude and latitude when the night has a runway
    frame (a runway scenario) unless ``view`` is "runway", else in the first route's runway frame
    (km).

    Args:
        rep: the night's report (its flights' node histories are drawn).
        flights: the flights (route, type) in the report's order.
        pop: the population (x_m, y_m, residents).
        grid: (x (nx,), y (ny,), {"l_night_db": (ny, nx), ...}) from
            :func:`jaxarrival.traffic.run.night_grid`, or None: the contours of the report's own
            L_night at the observers.
        levels_db: the L_night contour levels (``night.l_night_levels_db``).
        title: the figure's title.
        view: "auto" (geographic when the night has a runway frame), "geographic" or "runway".
        footprint_m: the population data's extent, a closed ring [[x_m, y_m], ...] in the
            night's frame, dashed grey; None: not drawn.
    """
    from jaxarrival.traffic.night import convert, night_frame
    night = night_frame(flights)
    mv = frame_view(night, view)
    fig = Figure(figsize=(13.0, 5.2))
    ax, prof = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    res = np.asarray(pop.residents, float)
    top = res.max() if res.size and res.max() > 0 else 1.0
    px, py = mv.xy(pop.x_m, pop.y_m)
    ax.scatter(px, py, s=16, c=res / top, cmap="Greys", vmin=-0.2, vmax=1.2, marker="s", linewidths=0,
               zorder=0)
    style = dict(levels=list(levels_db), cmap="autumn_r", linewidths=1.0, zorder=1)
    if grid is not None:  # the contour grid of a runway scenario's run
        gx, gy, metrics = grid
        ln = np.where(np.isfinite(metrics["l_night_db"]), metrics["l_night_db"], -99.0)
        if mv.geographic:  # the grid is square in the runway frame, turned against north
            cs = ax.contour(*mv.xy(*np.meshgrid(np.asarray(gx, float), np.asarray(gy, float))), ln, **style)
        else:
            cs = ax.contour(gx / 1e3, gy / 1e3, ln, **style)
    else:  # the night's own L_night at the observers
        ln = np.where(np.isfinite(rep.l_night_db), rep.l_night_db, -99.0)
        cs = ax.tricontour(px, py, ln, **style)
    ax.clabel(cs, fmt=lambda v: f"{v:.0f} dB", fontsize=7)
    routes = list(dict.fromkeys(fr.route for fr in rep.flights))
    types = list(dict.fromkeys(fr.aircraft for fr in rep.flights))
    for fr, f in zip(rep.flights, flights):
        st = fr.report.states
        colour = ROUTE_COLOURS[routes.index(fr.route) % len(ROUTE_COLOURS)]
        style = TYPE_STYLES[types.index(fr.aircraft) % len(TYPE_STYLES)]
        x, y, h = (np.asarray(getattr(st, k), float) for k in ("x_m", "y_m", "h_m"))
        x, y = convert(x, y, f.model.frame, night)  # every route in the night's frame
        ax.plot(*mv.xy(x, y), style, color=colour, lw=1.6, zorder=2,
                label=f"{fr.route}" if fr.aircraft == types[0] or len(types) == 1 else None)
        seg = np.hypot(np.diff(x), np.diff(y))
        to_go = np.concatenate([np.cumsum(seg[::-1])[::-1], [0.0]])
        prof.plot(to_go / 1e3, h, style, color=colour, lw=1.4,
                  label=f"{fr.route} {fr.aircraft} x{fr.count}")
    if footprint_m is not None:
        draw_footprint(ax, {"population": {"footprint_m": footprint_m}}, mv)
    tx, ty = (float(v) for v in mv.xy(0.0, 0.0))
    ax.plot([tx], [ty], "ks", ms=5)
    if mv.geographic:
        map_axes(ax, "ground tracks over the residents; L_night contours", mv, adjustable="datalim")
    else:
        ax.set_xlabel("x (km, runway frame of the first route)")
        ax.set_ylabel("y (km)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title("ground tracks over the residents; L_night contours")
    ax.legend(fontsize=7, loc="best")
    prof.set_xlabel("distance along the track to its end (km)")
    prof.set_ylabel("height above the threshold (m)")
    prof.set_title("profiles (line style: type)")
    prof.legend(fontsize=6, ncol=2, loc="best")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def save_night_figure(path: Path, rep, flights, pop, grid=None, result=None,
                      levels_db=(40.0, 45.0, 50.0, 55.0), *, view: str = "auto") -> Path:
    """Write ``night.png`` atomically (result.json's ``population.footprint_m`` dashed, if any)."""
    import io

    t = (result or {}).get("night", {})
    title = ""
    if t:
        title = (f"{len(rep.flights)} flights, {sum(fr.count for fr in rep.flights)} movements: "
                 f"{t['hsd']:.0f} highly sleep disturbed, {t['awakenings']:.0f} expected awakenings")
    population = (result or {}).get("population")
    footprint = population.get("footprint_m") if isinstance(population, dict) else None
    fig = night_figure(rep, flights, pop, grid, title, levels_db, view=view, footprint_m=footprint)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    atomic_write_bytes(path, buf.getvalue())
    return Path(path)
