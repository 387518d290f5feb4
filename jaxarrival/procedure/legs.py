"""A lateral path of track-to-fix (TF) and radius-to-fix (RF) legs (docs/procedures.md section 1).

A path is a polyline of fly-by waypoints W_0 .. W_m (W_0 the start, W_m the end) with, at every
interior waypoint W_i, a circular arc of radius r_i tangent to both legs (ICAO Doc 8168 PANS-OPS
vol. II part III section 2: the turn anticipation distance r tan(A/2) before and after a fly-by
waypoint; published as an RF leg its path is fixed, whatever the navigation system). The turn at
W_i deflects by A_i; its arc starts at A_i = W_i - r_i tan(A_i/2) u_in and ends at
B_i = W_i + r_i tan(A_i/2) u_out, and the legs flown are

    TF(W_0 -> A_1), RF(A_1 -> B_1), TF(B_1 -> A_2), ..., RF(A_k -> B_k), TF(B_k -> W_m).

Everything is NumPy float64 in the frame of the run (metres): these are geometric helpers of a
procedure export, not of the search.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Path(NamedTuple):
    """A TF/RF path; k turns (k >= 0)."""

    start: np.ndarray      # (2,) x, y of W_0, m
    end: np.ndarray        # (2,) x, y of W_m, m
    vertices: np.ndarray   # (k, 2) fly-by waypoints W_1 .. W_k, m
    radii: np.ndarray      # (k,) arc radii, m
    arc_start: np.ndarray  # (k, 2) A_i, where each RF leg begins
    arc_end: np.ndarray    # (k, 2) B_i, where it ends
    centres: np.ndarray    # (k, 2) arc centres
    turn: np.ndarray       # (k,) signed deflection, rad (> 0: left, toward +y of the course)
    courses: np.ndarray    # (k+1,) course of each straight leg, rad from +x toward +y
    tf_lengths: np.ndarray  # (k+1,) length of each TF leg, m (negative: arcs overlap, invalid)
    lengths: np.ndarray    # (2k+1,) length of every leg in flying order (TF, RF, TF, ...), m

    @property
    def turns(self) -> int:
        return int(self.radii.shape[0])

    @property
    def total_length_m(self) -> float:
        return float(np.sum(self.lengths))

    @property
    def valid(self) -> bool:
        """Every TF leg of non-negative length and every turn short of a reversal."""
        return bool(np.all(self.tf_lengths >= -1e-6) and np.all(np.abs(self.turn) < np.pi - 1e-9)
                    and np.all(self.radii > 0))


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def make_path(start, vertices, end, radii) -> Path:
    """The path through fly-by ``vertices`` (k, 2) with arcs of ``radii`` (k,), in metres."""
    start, end = np.asarray(start, float), np.asarray(end, float)
    v = np.asarray(vertices, float).reshape(-1, 2)
    r = np.asarray(radii, float).reshape(-1)
    pts = np.concatenate([start.reshape(1, 2), v, end.reshape(1, 2)])
    d = pts[1:] - pts[:-1]                        # (k+1, 2)
    seg = np.hypot(d[:, 0], d[:, 1])
    courses = np.arctan2(d[:, 1], d[:, 0])
    u = d / np.where(seg > 0, seg, 1.0)[:, None]
    turn = _wrap(courses[1:] - courses[:-1])      # (k,)
    tan_half = np.tan(np.abs(turn) / 2.0)
    dist = r * tan_half                           # anticipation distance along each leg
    a = v - dist[:, None] * u[:-1]
    b = v + dist[:, None] * u[1:]
    normal = u[:-1, ::-1] * np.array([-1.0, 1.0])  # left normal of the inbound leg
    centres = a + (np.sign(turn) * r)[:, None] * normal
    tf = seg.copy()                               # less the anticipation distances either end
    tf[1:] -= dist
    tf[:-1] -= dist
    lengths = np.empty(2 * v.shape[0] + 1)
    lengths[0::2] = tf
    lengths[1::2] = r * np.abs(turn)
    return Path(start, end, v, r, a, b, centres, turn, courses, tf, lengths)


def leg_table(path: Path):
    """(starts (L, 2) m, initial courses (L,) rad, curvatures (L,) 1/m, bounds (L+1,) m) of the
    L = 2k+1 legs in flying order: where each begins, its course there, its curvature (0 on a
    TF leg, +-1/r on an RF leg) and the ground distances where the legs begin and end."""
    k = path.turns
    starts = np.empty((2 * k + 1, 2))
    starts[0] = path.start
    starts[2::2] = path.arc_end
    starts[1::2] = path.arc_start
    course0 = np.empty(2 * k + 1)
    course0[0::2] = path.courses
    course0[1::2] = path.courses[:-1]
    kappa = np.zeros(2 * k + 1)
    kappa[1::2] = np.sign(path.turn) / path.radii
    bounds = np.concatenate([[0.0], np.cumsum(np.maximum(path.lengths, 0.0))])
    return starts, course0, kappa, bounds


def sample(path: Path, s: np.ndarray):
    """Position, course and curvature at arc lengths ``s`` (M,) m along the path.

    Returns:
        xy (M, 2) m, course (M,) rad, curvature (M,) 1/m (> 0 turning left); s is clipped to
        [0, total length].
    """
    starts, course0, kappa, bounds = leg_table(path)
    s = np.clip(np.asarray(s, float), 0.0, path.total_length_m)
    leg = np.clip(np.searchsorted(bounds, s, side="right") - 1, 0, path.lengths.shape[0] - 1)
    ds = s - bounds[leg]
    c = course0[leg] + kappa[leg] * ds
    xy = np.empty((s.shape[0], 2))
    straight = kappa[leg] == 0.0
    p0 = starts[leg]
    xy[straight] = p0[straight] + ds[straight, None] * np.stack(
        [np.cos(c[straight]), np.sin(c[straight])], axis=1)
    arc = ~straight
    if np.any(arc):
        kk = kappa[leg][arc]
        c0 = course0[leg][arc]
        # on an arc: p = p0 + (sin(c) - sin(c0), -(cos(c) - cos(c0))) / kappa
        xy[arc, 0] = p0[arc, 0] + (np.sin(c[arc]) - np.sin(c0)) / kk
        xy[arc, 1] = p0[arc, 1] - (np.cos(c[arc]) - np.cos(c0)) / kk
    return xy, c, kappa[leg]


def range_reduce(op, v, lo, hi):
    """``op.reduce(v[lo_i : hi_i + 1])`` for every i (lo <= hi, index arrays (n,)): one reduceat
    (exact for maximum and minimum) instead of a Python loop over the ranges, e.g. the largest
    ground speed over each leg."""
    idx = np.empty(2 * lo.size, np.intp)
    idx[0::2], idx[1::2] = lo, hi + 1
    return op.reduceat(np.append(v, v[-1:]), idx)[0::2]  # the copy's last element: hi + 1 <= M


def distance_to_path(path: Path, pts: np.ndarray) -> np.ndarray:
    """Shortest distance (M,) m from each point (M, 2) to the path (its legs as flown)."""
    pts = np.asarray(pts, float).reshape(-1, 2)
    k = path.turns
    px, py = pts[:, 0], pts[:, 1]
    # legs along axis 0 and points along axis 1, x and y apart: the same arithmetic as on
    # (M, legs, 2) arrays, in fewer and faster NumPy calls (the leg fit calls this ~20 000 times)
    a = np.concatenate([path.start[None], path.arc_end])   # TF starts (k+1, 2)
    b = np.concatenate([path.arc_start, path.end[None]])   # TF ends
    ab = b - a
    ax, ay, abx, aby = a[:, 0:1], a[:, 1:2], ab[:, 0:1], ab[:, 1:2]
    L2 = np.maximum(abx * abx + aby * aby, 1e-12)
    dx, dy = px - ax, py - ay                                # (k+1, M)
    t = np.clip((dx * abx + dy * aby) / L2, 0.0, 1.0)
    best = np.hypot(px - (ax + t * abx), py - (ay + t * aby)).min(axis=0)
    if k == 0:
        return best
    c = path.centres
    rx, ry = px - c[:, 0:1], py - c[:, 1:2]                  # (k, M)
    # the angle of A_i around the centre, and the swept angle from it to the point (in the
    # turn's sense), inside [0, |A_i|] when the point's projection falls on the arc
    a0 = np.arctan2(path.arc_start[:, 1] - c[:, 1], path.arc_start[:, 0] - c[:, 0])[:, None]
    swept = np.mod(np.sign(path.turn)[:, None] * (np.arctan2(ry, rx) - a0), 2.0 * np.pi)
    d_arc = np.where(swept <= np.abs(path.turn)[:, None], np.abs(np.hypot(rx, ry) - path.radii[:, None]), np.inf)
    # the arcs' ends: A_i ends TF leg i (b[i]), B_i begins TF leg i + 1 (a[i + 1])
    ends = np.minimum(np.hypot(px - b[:-1, 0:1], py - b[:-1, 1:2]), np.hypot(dx[1:], dy[1:]))
    return np.minimum(best, np.minimum(d_arc, ends).min(axis=0))
