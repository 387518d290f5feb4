"""Where the population data ends: its footprint, the route flown outside it, the box clipped to it.

A route that leaves the population data wakes nobody there only because nobody was counted. The
footprint (:attr:`jaxarrival.populations.Population.footprint_m`, else the ``extent_m``
rectangle) is the data's outline in the runway frame; :func:`outside_data` says how much of a
route lies outside it and :func:`clip_box` shrinks the search box to lie inside it
(``population.clip_box``). docs/howto/real-airport.md, "Where the data ends".
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping

import numpy as np

from jaxarrival.errors import InputError
from jaxarrival.populations.base import Population, km
from jaxarrival.units import NM_TO_M

_EDGE_SAMPLES = 64    # points along each side of the box tested against the footprint
_CLIP_STEPS = 2000    # at most this many inward moves of a side, each half the worst shortfall
_CLIP_MIN_STEP_M = 50.0    # within these bounds (small steps let a corner's two sides share it)
_CLIP_MAX_STEP_M = 1000.0


class DataExtentWarning(UserWarning):
    """The route flies outside the population data, where nobody is counted."""


def footprint(pop: Population) -> np.ndarray:
    """(M, 2) closed ring of x, y (runway frame, metres) of where the population data ends."""
    ring = getattr(pop, "footprint_m", None)  # (a Population made before footprints: the extent)
    if ring is not None:
        return np.asarray(ring, np.float64)
    x0, x1, y0, y1 = pop.extent_m
    return np.array([[x0, y1], [x1, y1], [x1, y0], [x0, y0], [x0, y1]], np.float64)


def inside(ring: np.ndarray, x, y) -> np.ndarray:
    """Whether each point lies inside the closed ring (even-odd rule; points on an edge may go
    either way). ring: (M, 2); x, y: (P,) metres. Returns (P,) bool."""
    x, y = np.asarray(x, np.float64)[:, None], np.asarray(y, np.float64)[:, None]
    ax, ay, bx, by = ring[:-1, 0], ring[:-1, 1], ring[1:, 0], ring[1:, 1]
    crosses = (ay > y) != (by > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        at = ax + (y - ay) * (bx - ax) / (by - ay)
    return np.count_nonzero(crosses & (x < at), axis=1) % 2 == 1


def nearest_on_edge(ring: np.ndarray, x, y) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(distance (P,), x (P,), y (P,)) of each point's nearest point on the ring's edges, metres."""
    px, py = np.asarray(x, np.float64)[:, None], np.asarray(y, np.float64)[:, None]
    ax, ay = ring[:-1, 0], ring[:-1, 1]
    dx, dy = ring[1:, 0] - ax, ring[1:, 1] - ay
    length2 = np.maximum(dx * dx + dy * dy, 1e-12)
    t = np.clip(((px - ax) * dx + (py - ay) * dy) / length2, 0.0, 1.0)
    qx, qy = ax + t * dx, ay + t * dy
    d2 = (qx - px) ** 2 + (qy - py) ** 2
    j = np.argmin(d2, axis=1)
    rows = np.arange(d2.shape[0])
    return np.sqrt(d2[rows, j]), qx[rows, j], qy[rows, j]


def distance_to_edge(ring: np.ndarray, x, y) -> np.ndarray:
    """(P,) distance of each point to the ring's nearest edge, metres."""
    return nearest_on_edge(ring, x, y)[0]


def outside_data(pop: Population, t_s, x_m, y_m) -> dict:
    """How much of a route lies outside the population data.

    Each of the K-1 segments between nodes counts as outside when its midpoint is.

    Args:
        pop: the population (its footprint).
        t_s, x_m, y_m: (K,) node times (s) and ground positions (runway frame, m).

    Returns:
        {"time_s", "track_m", "track_nm" (outside), "share_of_time", "share_of_track" (of the
        route's), "segments" (how many of K-1)}.
    """
    t, x, y = (np.asarray(a, np.float64) for a in (t_s, x_m, y_m))
    ring = footprint(pop)
    out = ~inside(ring, 0.5 * (x[1:] + x[:-1]), 0.5 * (y[1:] + y[:-1]))
    dt, ds = np.diff(t), np.hypot(np.diff(x), np.diff(y))
    time_s, track_m = float(np.sum(dt[out])), float(np.sum(ds[out]))
    return {"time_s": time_s, "track_m": track_m, "track_nm": track_m / NM_TO_M,
            "share_of_time": time_s / float(np.sum(dt)) if np.sum(dt) > 0 else 0.0,
            "share_of_track": track_m / float(np.sum(ds)) if np.sum(ds) > 0 else 0.0,
            "segments": int(np.count_nonzero(out))}


def outside_words(report: dict) -> str:
    """The report of :func:`outside_data` in a planner's words, or '' when the route stays inside."""
    if report["segments"] == 0:
        return ""
    return (f"the route flies {report['track_nm']:.1f} NM ({report['time_s'] / 60:.1f} min, "
            f"{100 * report['share_of_time']:.0f} % of its time) outside the population data")


def warn_if_outside(pop: Population, report: dict) -> None:
    """Warn (:class:`DataExtentWarning`) when the route leaves the population data."""
    words = outside_words(report)
    if words:
        warnings.warn(f"{words} ({pop.name!r}), where nobody is counted: its awakenings there are unknown, "
                      "not zero; extend the data, or keep the search inside it with population.clip_box=true",
                      DataExtentWarning, stacklevel=2)


def _edge_points(b: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sample points along the box's sides: x, y and the side each belongs to (0..3 =
    x_min, x_max, y_min, y_max; corners go to the x sides)."""
    s = np.linspace(0.0, 1.0, _EDGE_SAMPLES + 1)
    ys = b["y_min_m"] + (b["y_max_m"] - b["y_min_m"]) * s
    xs = b["x_min_m"] + (b["x_max_m"] - b["x_min_m"]) * s[1:-1]
    x = np.concatenate([np.full_like(ys, b["x_min_m"]), np.full_like(ys, b["x_max_m"]), xs, xs])
    y = np.concatenate([ys, ys, np.full_like(xs, b["y_min_m"]), np.full_like(xs, b["y_max_m"])])
    side = np.concatenate([np.zeros_like(ys), np.ones_like(ys), np.full_like(xs, 2), np.full_like(xs, 3)])
    return x, y, side.astype(int)


def clip_box(pop: Population, box: Mapping[str, float], margin_m: float, keep) -> dict:
    """The search box shrunk, side by side, until it lies inside the population data with
    ``margin_m`` to spare (``population.clip_box``).

    Args:
        pop: the population (its footprint). box: x_min_m, x_max_m, y_min_m, y_max_m (metres;
            other keys are passed through). margin_m: room to the data's edge, metres.
        keep: (2, E) x, y of the points the box must still hold (the route's end points).

    Returns:
        The clipped box (a new dict).

    Raises:
        InputError: the data cannot hold the box's end points with the margin.
    """
    ring = footprint(pop)
    b = {k: float(v) for k, v in box.items()}
    keep = np.asarray(keep, np.float64)
    names = ("x_min_m", "x_max_m", "y_min_m", "y_max_m")
    inward = (1.0, -1.0, 1.0, -1.0)
    x0, x1 = float(ring[:, 0].min()) + margin_m, float(ring[:, 0].max()) - margin_m
    y0, y1 = float(ring[:, 1].min()) + margin_m, float(ring[:, 1].max()) - margin_m
    b["x_min_m"], b["x_max_m"] = max(b["x_min_m"], x0), min(b["x_max_m"], x1)
    b["y_min_m"], b["y_max_m"] = max(b["y_min_m"], y0), min(b["y_max_m"], y1)
    for _ in range(_CLIP_STEPS):
        if b["x_min_m"] >= b["x_max_m"] or b["y_min_m"] >= b["y_max_m"]:
            break
        x, y, side = _edge_points(b)
        dist, qx, qy = nearest_on_edge(ring, x, y)
        short = margin_m - np.where(inside(ring, x, y), dist, -dist)
        worst = int(np.argmax(short))
        if short[worst] <= 1e-6:
            break
        step = min(max(0.5 * float(short[worst]), _CLIP_MIN_STEP_M), _CLIP_MAX_STEP_M)
        # the data's edge nearest the point lies mostly along x or along y of it: move the box's
        # side across that direction at the point's end (a side that would cut off a point to
        # keep gives way to the other)
        along_x = abs(qx[worst] - x[worst]) >= abs(qy[worst] - y[worst])
        if along_x:
            near = 0 if x[worst] - b["x_min_m"] < b["x_max_m"] - x[worst] else 1
            other = 2 if y[worst] - b["y_min_m"] < b["y_max_m"] - y[worst] else 3
        else:
            near = 2 if y[worst] - b["y_min_m"] < b["y_max_m"] - y[worst] else 3
            other = 0 if x[worst] - b["x_min_m"] < b["x_max_m"] - x[worst] else 1

        def holds(k):
            moved = dict(b)
            moved[names[k]] += inward[k] * step
            return bool(np.all((moved["x_min_m"] <= keep[0]) & (keep[0] <= moved["x_max_m"])
                               & (moved["y_min_m"] <= keep[1]) & (keep[1] <= moved["y_max_m"])))

        k = near if holds(near) or not holds(other) else other
        b[names[k]] += inward[k] * step
    ok = (b["x_min_m"] <= keep[0]) & (keep[0] <= b["x_max_m"]) & (b["y_min_m"] <= keep[1]) & (keep[1] <= b["y_max_m"])
    if not np.all(ok) or b["x_min_m"] >= b["x_max_m"] or b["y_min_m"] >= b["y_max_m"]:
        raise InputError(f"population.clip_box: the population data {pop.name!r} with its "
                         f"{km(float(margin_m))} margin (population.margin_m) cannot hold the route's end "
                         "points; extend the data, lower population.margin_m or set population.clip_box=false")
    return b
