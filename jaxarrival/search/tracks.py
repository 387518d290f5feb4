"""Corridor seeds: a cheap search over ground tracks that gives the first level its starting routes.

Before any trajectory is evaluated, the residents are binned on a grid over the search box and
smoothed with a Gaussian of ``width_m`` (a stand-in for the footprint of one overflight). The
least-cost path from the start's ground position to the final point's is then found on that
grid (Dijkstra, 8 neighbours). A path's cost is its length times (``floor`` + the smoothed
residents density, scaled to 1 at its maximum), so it runs through the emptiest corridor
that is not much longer than the direct route. Each later track pays ``repeat_penalty`` times more
within ``separation_m`` of the tracks before it, so that it finds the next corridor. Each track
is fitted, by least squares in arc length, with a Bernstein curve of the first level's order.
The heights of the curve fall linearly from the start's to the end's.

These are only starting points. The multilevel search (:mod:`jaxarrival.search.refine`) starts
some of its first level's slots there and the others at random, and CMA-ES does the rest. A
map with a corridor gets slots that begin in it; a map without one loses nothing. Pure NumPy:
the cost is a few milliseconds.
"""

from __future__ import annotations

import heapq
import math

import numpy as np

from jaxarrival.model.bernstein import _basis

NEIGHBOURS = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]


def density_grid(x_m, y_m, residents, box_lo, box_hi, cell_m: float, width_m: float):
    """Residents binned on a grid over the box and smoothed by a Gaussian (separable), scaled
    to a maximum of 1 (zeros where nobody lives).

    Returns:
        (gx (nx,), gy (ny,), density (ny, nx)): cell centres, metres.
    """
    nx = max(2, int(math.ceil((box_hi[0] - box_lo[0]) / cell_m)) + 1)
    ny = max(2, int(math.ceil((box_hi[1] - box_lo[1]) / cell_m)) + 1)
    gx = np.linspace(box_lo[0], box_hi[0], nx)
    gy = np.linspace(box_lo[1], box_hi[1], ny)
    ex = np.concatenate([[gx[0] - cell_m / 2], 0.5 * (gx[1:] + gx[:-1]), [gx[-1] + cell_m / 2]])
    ey = np.concatenate([[gy[0] - cell_m / 2], 0.5 * (gy[1:] + gy[:-1]), [gy[-1] + cell_m / 2]])
    hist, _, _ = np.histogram2d(np.asarray(y_m, float), np.asarray(x_m, float), bins=(ey, ex),
                                weights=np.asarray(residents, float))
    half = int(math.ceil(3 * width_m / cell_m))
    k = np.exp(-0.5 * (np.arange(-half, half + 1) * cell_m / width_m) ** 2)
    blur = np.apply_along_axis(lambda r: np.convolve(r, k, mode="same"), 1, hist)
    blur = np.apply_along_axis(lambda c: np.convolve(c, k, mode="same"), 0, blur)
    top = blur.max()
    return gx, gy, (blur / top if top > 0 else blur)


def least_cost_path(cost: np.ndarray, start: tuple, goal: tuple, cell_m: float) -> list:
    """Dijkstra on the grid (8 neighbours): the (row, column) cells from start to goal.

    An edge costs its length times the mean cost of its two cells.
    """
    ny, nx = cost.shape
    dist = np.full(cost.shape, np.inf)
    prev = -np.ones(cost.shape + (2,), int)
    dist[start] = 0.0
    heap = [(0.0, start)]
    while heap:
        d, (i, j) = heapq.heappop(heap)
        if (i, j) == goal:
            break
        if d > dist[i, j]:
            continue
        for di, dj in NEIGHBOURS:
            a, b = i + di, j + dj
            if 0 <= a < ny and 0 <= b < nx:
                nd = d + cell_m * math.hypot(di, dj) * 0.5 * (cost[i, j] + cost[a, b])
                if nd < dist[a, b]:
                    dist[a, b] = nd
                    prev[a, b] = (i, j)
                    heapq.heappush(heap, (nd, (a, b)))
    path, node = [goal], goal
    while node != start:
        node = tuple(prev[node])
        if node[0] < 0:
            return [start, goal]
        path.append(node)
    return path[::-1]


def fit_track(xy: np.ndarray, order: int, smoothing: float = 0.01) -> np.ndarray:
    """Least-squares Bernstein fit, in arc length, of a polyline with its ends held.

    A plain fit makes the control points alternate about the path (a curve of order 6 through a
    bend: control points 15 km off a route that never leaves 12 km, where the box clips them). A
    penalty ``smoothing`` F on the control points' second differences (F fitted points) keeps
    them on a smooth polygon near the route (a deviation of about 1 km on the paper's maps).

    Args:
        xy: (M, 2) points, metres, from the first control point to the last.

    Returns:
        (2, order + 1) control points; the first and last are the polyline's ends.
    """
    seg = np.hypot(*np.diff(xy, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    tau = s / s[-1] if s[-1] > 0 else np.linspace(0.0, 1.0, len(xy))
    tau_f = np.linspace(0.0, 1.0, 4 * (order + 1) + 1)
    pts = np.stack([np.interp(tau_f, tau, xy[:, c]) for c in range(2)], axis=1)  # (F, 2)
    rough = np.diff(np.eye(order + 1), 2, axis=0)                                 # (n-1, n+1)
    A = np.vstack([_basis(order, tau_f), math.sqrt(smoothing * len(tau_f)) * rough])
    target = np.vstack([pts, np.zeros((order - 1, 2))])
    ends = np.stack([xy[0], xy[-1]])                                              # (2, 2)
    rhs = target - A[:, :1] * ends[0] - A[:, -1:] * ends[1]
    inner, *_ = np.linalg.lstsq(A[:, 1:-1], rhs, rcond=None)
    return np.concatenate([ends[:1], inner, ends[1:]]).T


def corridor_seeds(pop, ends_m, box_lo, box_hi, order: int, count: int, *,
                   cell_m: float = 1000.0, width_m: float = 2500.0, floor: float = 0.05,
                   separation_m: float = 5000.0, repeat_penalty: float = 4.0) -> np.ndarray:
    """``count`` starting routes of order ``order`` along the emptiest corridors, normalised.

    Args:
        pop: anything with x_m, y_m, residents (runway frame, metres).
        ends_m: (3, 2) the first and last control points (x, y, h), metres.
        box_lo, box_hi: (3,) the search box, metres.
        order: the Bernstein order of the routes.
        count: how many tracks.

    Returns:
        (count, 3 (order - 1)) normalised free control points in [0, 1] (coordinate-major), the
        heights falling linearly from the start's to the end's.
    """
    ends_m, lo, hi = (np.asarray(a, float) for a in (ends_m, box_lo, box_hi))
    gx, gy, dens = density_grid(pop.x_m, pop.y_m, pop.residents, lo, hi, cell_m, width_m)

    def cell(x, y):
        return (int(np.argmin(np.abs(gy - y))), int(np.argmin(np.abs(gx - x))))

    start, goal = cell(*ends_m[:2, 0]), cell(*ends_m[:2, 1])
    YY, XX = np.meshgrid(gy, gx, indexing="ij")
    penalty = np.ones_like(dens)
    out = []
    n_inner = order - 1
    for _ in range(int(count)):
        path = least_cost_path((floor + dens) * penalty, start, goal, cell_m)
        xy = np.array([[gx[j], gy[i]] for i, j in path], float)
        xy[0], xy[-1] = ends_m[:2, 0], ends_m[:2, 1]
        cp = fit_track(xy, order)
        h = ends_m[2, 0] + (ends_m[2, 1] - ends_m[2, 0]) * np.arange(1, order) / order
        inner = np.concatenate([cp[:, 1:-1], h[None]])                       # (3, n-1)
        z = (inner - lo[:, None]) / (hi - lo)[:, None]
        out.append(np.clip(z, 0.0, 1.0).reshape(3 * n_inner))
        near = np.full(dens.shape, np.inf)
        for px, py in xy:
            near = np.minimum(near, np.hypot(XX - px, YY - py))
        penalty = penalty * np.where(near < separation_m, repeat_penalty, 1.0)
    return np.asarray(out)
