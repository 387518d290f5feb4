"""A run directory -> its PNG figures (atomic writes)."""

from __future__ import annotations

import io
import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from matplotlib.figure import Figure
from mpl_toolkits.mplot3d import Axes3D  # noqa: F401

from jaxarrival.io.atomic import atomic_write_bytes
from jaxarrival.io.readers import (
    chosen_trajectory_path,
    read_convergence_csv,
    read_observers_csv,
    read_result,
    read_trajectory_csv,
)
from jaxarrival.viz.convergence import convergence, restarts_summary
from jaxarrival.viz.fronts import chosen_profiles, chosen_tracks, pareto_front
from jaxarrival.viz.maps import ground_track_map, noise_maps
from jaxarrival.viz.profiles import limits_from_config, profiles, trajectory_3d
from jaxarrival.viz.style import as_observers, as_result, as_traj, check_view

RUN_FIGURES: tuple[str, ...] = (
    "trajectory_3d.png", "ground_track.png", "profiles.png", "noise_maps.png", "convergence.png",
    "restarts.png",
)
"""File names :func:`save_run_figures` can write, in order."""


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
                     out_dir: str | os.PathLike | None = None, view: str = "auto") -> list[Path]:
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
        view: the maps' view (trajectory_3d.png, ground_track.png, noise_maps.png): "auto"
            (north up on longitude and latitude when result.json has a runway, else the runway
            frame), "geographic" or "runway" (the runway frame in km; config
            ``geo_outputs.figure_view``).

    Returns:
        The paths written, in the order above.
    """
    check_view(view)  # a wrong view fails before any figure is drawn
    run_dir = Path(run_dir)
    out = Path(out_dir) if out_dir is not None else run_dir
    out.mkdir(parents=True, exist_ok=True)
    result = read_result(run_dir) if result is None else as_result(result)
    traj = read_trajectory_csv(run_dir) if traj is None else as_traj(traj)
    if observers is None and (run_dir / "observers.csv").exists():
        observers = read_observers_csv(run_dir)
    if observers is not None:
        observers = as_observers(observers)
    if conv is None and (run_dir / "convergence.csv").exists():
        conv = read_convergence_csv(run_dir)
    if limits is None:
        limits = limits_from_config(result.get("config"))
    jobs: list[tuple[str, Callable[[], Figure]]] = [
        ("trajectory_3d.png", lambda: trajectory_3d(traj, observers, result, view)),
        ("ground_track.png", lambda: ground_track_map(traj, observers, result, view)),
        ("profiles.png", lambda: profiles(traj, result, limits)),
    ]
    if observers is not None and "sel_db" in observers:
        jobs.append(("noise_maps.png", lambda: noise_maps(observers, result, traj, view)))
    if conv is not None and "pareto" not in result:
        # (a front run's per-slot columns hold each slot's own scalar objective, not awakenings)
        jobs.append(("convergence.png", lambda: convergence(conv, result)))
    if isinstance(result.get("restarts"), Mapping) and result["restarts"].get("awakenings"):
        jobs.append(("restarts.png", lambda: restarts_summary(result)))
    return [_save_png(make(), out / name, dpi) for name, make in jobs]


FRONT_FIGURES: tuple[str, ...] = ("pareto.png", "pareto_tracks.png", "pareto_profiles.png")
"""File names :func:`save_front_figures` writes."""


def save_front_figures(run_dir: str | os.PathLike, dpi: float = 110,
                       out_dir: str | os.PathLike | None = None, view: str = "auto") -> list[Path]:
    """A front run's figures: pareto.png (the front, knee, ends, straight line),
    pareto_tracks.png and pareto_profiles.png (the chosen points of ``pareto/``).

    Args:
        run_dir: a front run's directory (result.json with a ``pareto`` entry, pareto/).
        dpi: PNG resolution. out_dir: where to write (default: run_dir).
        view: pareto_tracks.png's view, as in :func:`save_run_figures`.
    """
    check_view(view)
    run_dir = Path(run_dir)
    out = Path(out_dir) if out_dir is not None else run_dir
    routes = front_routes(run_dir)
    result, trajs, labels, observers = (routes[k] for k in ("result", "trajs", "labels", "observers"))
    jobs = [("pareto.png", lambda: pareto_front(result))]
    if trajs:
        jobs += [("pareto_tracks.png", lambda: chosen_tracks(trajs, labels, observers, result, view)),
                 ("pareto_profiles.png", lambda: chosen_profiles(trajs, labels, result))]
    return [_save_png(make(), out / name, dpi) for name, make in jobs]


def front_routes(run_dir: str | os.PathLike) -> dict:
    """A front run's chosen points, read back: {"result", "chosen" (front indices), "trajs"
    (their trajectory dicts from ``pareto/``), "labels" (legend labels with their objectives),
    "observers" (observers.csv's columns, or None)}.

    Args:
        run_dir: a front run's directory (result.json with a ``pareto`` entry, pareto/).
    """
    run_dir = Path(run_dir)
    result = read_result(run_dir)
    pr = result.get("pareto") or {}
    chosen = [int(i) for i in pr.get("chosen", [])]
    trajs = [read_trajectory_csv(chosen_trajectory_path(run_dir, i)) for i in chosen]
    names = pr.get("objectives", [])
    labels = []
    for i in chosen:
        p = pr["points"][i]
        tag = " (knee)" if i == pr.get("knee") else ""
        labels.append(f"point {i}{tag}: " + ", ".join(f"{p[n]:,.0f} {_UNIT[n]}" for n in names))
    observers = read_observers_csv(run_dir) if (run_dir / "observers.csv").exists() else None
    return {"result": result, "chosen": chosen, "trajs": trajs, "labels": labels,
            "observers": observers}


_UNIT = {"awakenings": "awakenings", "fuel_kg": "kg", "flight_time_s": "s"}
