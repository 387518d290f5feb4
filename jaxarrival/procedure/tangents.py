"""The first guess of the fit: straight legs on the optimum's own tangent lines, chosen by dynamic
programming (docs/procedures.md section 2).

C candidate lines are the optimum's tangents at C points of its track, evenly spaced in ground
distance (the first the start's course, the last the end's, or the fixed courses where the model
fixes them). A turn between two candidates i < j flies from line i to line j round their
intersection W_ij on an arc whose radius is the best of a grid from the criteria's smallest
radius up to the largest that fits between the two tangent points; its *local deviation* is the
largest distance between the optimum's track points from i to j and the local path (line i, the
arc, line j) and from the arc's middle back to the track. A path is a chain of turns
(0, j1), (j1, j2), ..., (jk, C - 1); its deviation is at most the largest local one (every track
point is as near the whole path as its own piece). The straight leg on line j between turns
(i, j) and (j, l) must run forward and keep the roll time. For every number of turns the
programme finds the chain of least largest local deviation: O(C^3) per turn, NumPy.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from jaxarrival.procedure.legs import make_path, range_reduce


SECTION = 40
"""Track points per pair's section in the local deviation."""


class Chains(NamedTuple):
    """The best chain of each number of turns (None where there is none)."""

    paths: list          # paths[k]: the Path of k turns (k >= 1) or None
    deviations: list     # its largest local deviation, m (inf where none)


def _unit(a):
    return np.stack([np.cos(a), np.sin(a)], axis=-1)


def _seg_dist(p, a, b):
    """Distance of points p (..., P, 2) to segments a-b (..., 1, 2)."""
    ab = b - a
    L2 = np.maximum(np.sum(ab * ab, -1, keepdims=True), 1e-12)
    t = np.clip(np.sum((p - a) * ab, -1, keepdims=True) / L2, 0.0, 1.0)
    q = a + t * ab
    return np.hypot(*(p - q).transpose(-1, *range(p.ndim - 1)))


def best_chains(track, c, min_radius, course0=None, course1=None, candidates: int = 48,
                radii: int = 20, max_turns: int = 8) -> Chains:
    """The best chain of every number of turns up to ``max_turns`` (module docstring).

    Args:
        track: :class:`jaxarrival.procedure.fit.Track`; c: its Criteria; min_radius: the
            criteria's smallest radius, (V, bank) -> m.
    """
    M = track.xy.shape[0]
    inner = np.unique(np.searchsorted(track.s, np.linspace(0.0, track.s[-1], candidates)).clip(1, M - 2))
    # the first and last lines pass through the start and the end: on the fixed course where
    # the model fixes it, else on the optimum's course there turned by up to +-30 deg
    offsets = np.radians(np.arange(-30.0, 30.1, 5.0))
    starts = np.array([course0]) if course0 is not None else track.course[0] + offsets
    ends = np.array([course1]) if course1 is not None else track.course[-1] + offsets
    idx = np.concatenate([np.zeros(starts.size, int), inner, np.full(ends.size, M - 1)])
    kind = np.concatenate([np.zeros(starts.size, int), np.ones(inner.size, int), np.full(ends.size, 2)])
    C = idx.size
    P = track.xy[idx]
    ang = np.concatenate([starts, track.course[inner], ends])
    U = _unit(ang)
    # every pair i < j: the vertex, the deflection, the tangent distance allowed
    I, J = np.triu_indices(C, 1)
    u, v = U[I], U[J]
    den = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
    w = P[J] - P[I]
    a = np.where(np.abs(den) > 1e-9, (w[:, 0] * v[:, 1] - w[:, 1] * v[:, 0]) / np.where(np.abs(den) > 1e-9, den, 1.0), np.nan)
    b = np.where(np.abs(den) > 1e-9, (w[:, 0] * u[:, 1] - w[:, 1] * u[:, 0]) / np.where(np.abs(den) > 1e-9, den, 1.0), np.nan)
    W = P[I] + a[:, None] * u
    theta = (ang[J] - ang[I] + np.pi) % (2 * np.pi) - np.pi
    tan_half = np.tan(np.abs(theta) / 2.0)
    ok = (a > 0) & (b < 0) & (np.abs(theta) > 1e-4) & (np.abs(theta) <= c.max_turn_rad)
    ok &= (kind[I] < 2) & (kind[J] > 0)  # from a start or inner line to an inner or end line
    # the section's speeds and bank limits: the smallest radius
    # the turn's speed and bank limit: the track's largest speed and smallest limit near W
    # (within a twentieth of the track either side of its nearest point), not the section's
    near = np.argmin(np.hypot(W[:, None, 0] - track.xy[None, :, 0], W[:, None, 1] - track.xy[None, :, 1]), axis=1) \
        if W.size else np.zeros(0, int)
    half = max(1, M // 20)
    lo_i, hi_i = np.clip(near - half, 0, M - 1), np.clip(near + half, 0, M - 1)
    vmax = range_reduce(np.maximum, track.ground_speed, lo_i, hi_i)
    bmin = range_reduce(np.minimum, track.bank_max_rad, lo_i, hi_i)
    rmin = min_radius(vmax, bmin, c)
    # radii from the smallest allowed to the one whose arc just fits between the two tangent
    # points (at least 1.5 times the smallest: an arc may reach past them, the legs' lengths
    # are checked in the chain)
    dmax = np.minimum(a, -b)
    rmax = np.where(ok, np.maximum(dmax / np.maximum(tan_half, 1e-12), 1.5 * rmin), 1.5 * rmin)
    # the local deviation of each pair over a geometric grid of radii, on SECTION points of the
    # track between its two tangent points (all pairs at once)
    dev = np.full(I.size, np.inf)
    rbest = np.zeros(I.size)
    q = np.nonzero(ok)[0]
    if q.size:
        left = np.sign(theta[q])[:, None]
        frac = np.linspace(0.0, 1.0, SECTION)
        sec = np.rint(idx[I[q]][:, None] + frac[None] * (idx[J[q]] - idx[I[q]])[:, None]).astype(int)
        pts = track.xy[sec][:, None]                                   # (Q, 1, S, 2)
        g = np.linspace(0.0, 1.0, radii)
        r = rmin[q][:, None] * (rmax[q] / rmin[q])[:, None] ** g[None]  # (Q, R) geometric
        d = r * tan_half[q][:, None]
        uq, vq, Wq = u[q][:, None], v[q][:, None], W[q][:, None]       # (Q, 1, 2)
        A = Wq - d[..., None] * uq
        B = Wq + d[..., None] * vq
        n_in = np.stack([-u[q, 1], u[q, 0]], axis=1)[:, None]
        cen = A + (left * r)[..., None] * n_in                         # (Q, R, 2)
        d1 = _seg_dist(pts, P[I[q]][:, None, None], A[:, :, None])
        d3 = _seg_dist(pts, B[:, :, None], P[J[q]][:, None, None])
        rel = pts - cen[:, :, None]
        rho = np.hypot(rel[..., 0], rel[..., 1])
        a0 = np.arctan2(A[..., 1] - cen[..., 1], A[..., 0] - cen[..., 0])
        swept = np.mod(left[..., None] * (np.arctan2(rel[..., 1], rel[..., 0]) - a0[..., None]), 2 * np.pi)
        d2 = np.where(swept <= np.abs(theta[q])[:, None, None], np.abs(rho - r[..., None]), np.inf)
        local = np.minimum(np.minimum(d1, d3), d2).max(axis=2)        # (Q, R)
        # the arc's middle (on the line from the centre to the vertex) back to the track
        out = Wq - cen
        mid = cen + r[..., None] * out / np.maximum(np.hypot(out[..., 0], out[..., 1]), 1e-12)[..., None]
        seg_a, seg_b = pts[:, :, :-1], pts[:, :, 1:]                     # the section as a polyline
        ab = seg_b - seg_a
        t = np.clip(np.sum((mid[:, :, None] - seg_a) * ab, -1) / np.maximum(np.sum(ab * ab, -1), 1e-12), 0.0, 1.0)
        near_pt = seg_a + t[..., None] * ab
        back = np.hypot(mid[:, :, None, 0] - near_pt[..., 0], mid[:, :, None, 1] - near_pt[..., 1]).min(axis=2)
        tot = np.maximum(local, back)
        best = np.argmin(tot, axis=1)
        dev[q] = tot[np.arange(q.size), best]
        rbest[q] = r[np.arange(q.size), best]
    dtan = rbest * tan_half
    pair = -np.ones((C, C), dtype=int)
    pair[I, J] = np.arange(I.size)
    # roll distance of the straight leg on line j: at the larger speed of its two sections
    roll = c.roll_time_s * vmax
    # first and last legs
    first_ok = ok & (kind[I] == 0) & (np.hypot(*(W - P[I]).T) - dtan >= roll)
    last_ok = ok & (kind[J] == 2) & (np.hypot(*(P[J] - W).T) - dtan >= roll)
    # dp[q]: the least largest deviation of a chain from the start ending with turn q
    paths, devs = [None], [np.inf]
    dp = np.where(first_ok, dev, np.inf)
    back_ptr = []
    # transitions q=(i,j) -> r=(j,l): legal where the leg on line j runs forward and is long enough
    Q1, Q2 = [], []
    for j in np.nonzero(kind == 1)[0]:
        ins = np.nonzero(ok & (J == j))[0]
        outs = np.nonzero(ok & (I == j))[0]
        if ins.size == 0 or outs.size == 0:
            continue
        qi, qo = np.meshgrid(ins, outs, indexing="ij")
        qi, qo = qi.ravel(), qo.ravel()
        along = np.sum((W[qo] - W[qi]) * U[j], axis=1)
        tf = along - dtan[qi] - dtan[qo]
        good = tf >= c.roll_time_s * np.maximum(vmax[qi], vmax[qo])
        Q1.append(qi[good])
        Q2.append(qo[good])
    Q1 = np.concatenate(Q1) if Q1 else np.zeros(0, int)
    Q2 = np.concatenate(Q2) if Q2 else np.zeros(0, int)
    for k in range(1, max_turns + 1):
        if k > 1:
            cand = np.maximum(dp[Q1], dev[Q2])
            new = np.full(I.size, np.inf)
            ptr = -np.ones(I.size, dtype=int)
            order = np.argsort(cand)[::-1]  # the smallest last: it wins the assignment
            new[Q2[order]] = cand[order]
            ptr[Q2[order]] = Q1[order]
            dp = new
            back_ptr.append(ptr)
        ends = np.where(last_ok, dp, np.inf)
        q = int(np.argmin(ends))
        if not np.isfinite(ends[q]):
            paths.append(None)
            devs.append(np.inf)
            continue
        chain = [q]
        for ptr in reversed(back_ptr):
            chain.append(int(ptr[chain[-1]]))
        chain = chain[::-1]
        paths.append(make_path(track.xy[0], W[chain], track.xy[-1], rbest[chain]))
        devs.append(float(ends[q]))
    return Chains(paths, devs)
