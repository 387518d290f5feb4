"""The fewest TF/RF legs that follow an optimum's ground track (docs/procedures.md section 2).

The fit looks for the fewest turns k whose path of :mod:`jaxarrival.procedure.legs` keeps the
cross-track deviation from the optimum within the tolerance and meets every design criterion
(the first and last legs on fixed courses where the model fixes them):

- RF radius r >= (V_g + V_w)^2 / (g tan phi), V_g the optimum's largest ground speed over the
  turn, V_w a tailwind allowance, phi the bank limit (PANS-OPS vol. II part III section 3
  chapter 1, the RF leg's radius r = (V + V_w)^2 / (127 094 tan phi), km and km/h);
- every TF leg at least as long as the ground covered in ``roll_time_s`` at its ground speed
  (PANS-OPS vol. II part III section 2 chapter 1: the minimum stabilisation distance between
  turns beyond the turn anticipation distances r tan(A/2), here flown as the RF arcs);
- every turn's deflection at most ``max_turn_deg`` (PANS-OPS: fly-by turns up to 120 deg).

:func:`fit_legs` starts from the chains of tangent lines of :mod:`jaxarrival.procedure.tangents`
(the best path of every k), keeps the fewest-turn chain that meets everything, then tries fewer
turns from their chains with every waypoint free (stage two). Only where no chain meets
everything does it search each k itself: stage one (each straight leg the optimum's tangent line
at a point of the track, each radius free), then stage two. Both stages minimise a smooth norm of
the deviation plus penalties for the criteria with Nelder-Mead (SciPy).
"""

from __future__ import annotations

from contextlib import closing
from typing import NamedTuple

import numpy as np
from scipy.optimize import minimize

from jaxarrival.procedure.ahead import in_order
from jaxarrival.procedure.legs import Path, distance_to_path, make_path, range_reduce, sample


TRIALS = 2
"""Stage-one starts per number of turns (the equal-turning one and perturbed ones)."""


class Track(NamedTuple):
    """The optimum's ground track, sampled densely by tau."""

    xy: np.ndarray         # (M, 2) m
    s: np.ndarray          # (M,) ground distance from the start, m
    course: np.ndarray     # (M,) unwrapped course, rad
    ground_speed: np.ndarray  # (M,) V_T cos(gamma), m/s
    bank_max_rad: np.ndarray  # (M,) the bank limit at each point's height, rad


class Criteria(NamedTuple):
    """What every leg must meet (conf/procedure)."""

    tolerance_m: float       # largest cross-track deviation from the optimum
    tailwind_ms: float       # wind allowance of the RF radius, m/s
    roll_time_s: float       # shortest TF leg, as time at its ground speed
    max_turn_rad: float      # largest deflection at one waypoint
    max_turns: int           # the largest k tried
    g_m_s2: float = 9.80665


class Fit(NamedTuple):
    path: Path
    deviation_m: float       # largest cross-track deviation (both ways), m
    checks: dict             # criterion -> (worst value, limit, met)
    tried: list              # per k tried: {"turns", "deviation_m", "criteria_met"}
    stop_reason: str


def min_radius(v_ms, bank_rad, c: Criteria):
    """Smallest RF radius, m, at ground speed ``v_ms`` and bank limit ``bank_rad`` (PANS-OPS:
    (V + V_w)^2 / (g tan phi))."""
    return (np.asarray(v_ms) + c.tailwind_ms) ** 2 / (c.g_m_s2 * np.tan(np.asarray(bank_rad)))


def _nearest(track: Track, pts):
    d = np.hypot(track.xy[None, :, 0] - pts[:, None, 0], track.xy[None, :, 1] - pts[:, None, 1])
    return np.argmin(d, axis=1)


def leg_speeds(path: Path, track: Track):
    """(arc ground speeds (k,), TF ground speeds (k+1,), arc bank limits (k,)): the optimum's
    largest ground speed and smallest bank limit over each leg."""
    k = path.turns
    if k == 0:
        return np.zeros(0), np.array([track.ground_speed.max()]), np.zeros(0)
    near = _nearest(track, np.concatenate([path.arc_start, path.arc_end]))
    ia, ib = near[:k], near[k:]
    lo, hi = np.minimum(ia, ib), np.maximum(ia, ib)
    arc = range_reduce(np.maximum, track.ground_speed, lo, hi)
    bank = range_reduce(np.minimum, track.bank_max_rad, lo, hi)
    starts = np.concatenate([[0], hi])
    ends = np.concatenate([lo, [track.xy.shape[0] - 1]])
    tf = range_reduce(np.maximum, track.ground_speed, np.minimum(starts, ends), np.maximum(starts, ends))
    return arc, tf, bank


def check(path: Path, track: Track, c: Criteria, course0=None, course1=None) -> tuple[float, dict]:
    """(largest deviation, criteria): the symmetric deviation between path and optimum (the
    optimum's points from the path and the path's from the optimum's polyline) and, per
    criterion, (worst value, limit, met); ``course0``/``course1``: fixed end courses, rad."""
    d1 = distance_to_path(path, track.xy).max()
    s = np.linspace(0.0, path.total_length_m, 1200)
    pts, _, _ = sample(path, s)
    d2 = _polyline_distance(track.xy, pts).max()
    dev = float(max(d1, d2))
    arc_v, tf_v, bank = leg_speeds(path, track)
    checks = {}
    if path.turns:
        rmin = min_radius(arc_v, bank, c)
        i = int(np.argmin(path.radii / rmin))
        checks["rf_radius_m"] = (float(path.radii[i]), float(rmin[i]), bool(np.all(path.radii >= rmin * (1 - 1e-9))))
        t = np.abs(path.turn)
        checks["turn_deg"] = (float(np.degrees(t.max())), float(np.degrees(c.max_turn_rad)),
                              bool(np.all(t <= c.max_turn_rad)))
    need = c.roll_time_s * tf_v
    j = int(np.argmin(path.tf_lengths - need))
    checks["tf_length_m"] = (float(path.tf_lengths[j]), float(need[j]), bool(np.all(path.tf_lengths >= need - 1e-6)))
    checks["deviation_m"] = (dev, c.tolerance_m, dev <= c.tolerance_m)
    for name, fixed, got in (("first_course_deg", course0, path.courses[0]),
                             ("last_course_deg", course1, path.courses[-1])):
        if fixed is not None:
            err = float(np.degrees(abs((got - fixed + np.pi) % (2 * np.pi) - np.pi)))
            checks[name] = (err, 0.01, err <= 0.01)
    return dev, checks


def _polyline_distance(line: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Shortest distance from each point (P, 2) to a polyline (M, 2): exact on the two segments
    beside the nearest vertex (a smooth track's nearest segment is one of them)."""
    from scipy.spatial import cKDTree
    _, i = cKDTree(line).query(pts)
    out = np.full(pts.shape[0], np.inf)
    for lo, hi in ((i - 1, i), (i, i + 1)):
        lo, hi = np.clip(lo, 0, line.shape[0] - 1), np.clip(hi, 0, line.shape[0] - 1)
        a, b = line[lo], line[hi]
        ab = b - a
        t = np.clip(np.sum((pts - a) * ab, 1) / np.maximum(np.sum(ab * ab, 1), 1e-12), 0.0, 1.0)
        q = a + t[:, None] * ab
        out = np.minimum(out, np.hypot(pts[:, 0] - q[:, 0], pts[:, 1] - q[:, 1]))
    return out


def _intersect(p, u, q, v):
    """Intersection of lines p + a u and q + b v: (point, a, b), or None when parallel."""
    den = u[0] * v[1] - u[1] * v[0]
    if abs(den) < 1e-9:
        return None
    w = q - p
    a = (w[0] * v[1] - w[1] * v[0]) / den
    b = (w[0] * u[1] - w[1] * u[0]) / den
    return p + a * u, a, b


def _unit(c):
    return np.array([np.cos(c), np.sin(c)])


class _Problem:
    """The objective of one k: smooth deviation norm plus criteria penalties.

    ``course0`` / ``course1``: the first / last leg's fixed course (rad), or None where free.
    """

    def __init__(self, track: Track, c: Criteria, k: int, fit_xy: np.ndarray, course0, course1):
        self.track, self.c, self.k, self.pts = track, c, k, fit_xy
        step = max(1, track.xy.shape[0] // 200)  # the legs' speeds from a coarser copy (speed)
        self.coarse = Track(*(a[::step] for a in track))
        self.course0, self.course1 = course0, course1
        self.start, self.end = track.xy[0], track.xy[-1]
        self.scale = c.tolerance_m
        self.unit = c.tolerance_m * 10.0  # waypoint coordinates in units of 10 tolerances

    def score(self, path: Path | None) -> float:
        if path is None or np.any(path.tf_lengths < -1.0) or np.any(np.abs(path.turn) >= np.pi - 1e-6):
            return 1e6 + (0.0 if path is None else float(np.sum(np.maximum(-path.tf_lengths, 0.0))))
        d = distance_to_path(path, self.pts) / self.scale
        val = 0.5 * float((np.add.reduce(d ** 12) / d.size) ** (1.0 / 12)) + 0.5 * float(d.max())
        arc_v, tf_v, bank = leg_speeds(path, self.coarse)
        pen = 0.0
        if self.k:
            rmin = min_radius(arc_v, bank, self.c)
            pen += float(np.sum(np.maximum(rmin * 1.01 / path.radii - 1.0, 0.0))) * 20.0
            pen += float(np.sum(np.maximum(np.abs(path.turn) - self.c.max_turn_rad, 0.0))) * 20.0
        need = self.c.roll_time_s * tf_v * 1.01 + 1.0
        pen += float(np.sum(np.maximum(need - path.tf_lengths, 0.0))) / self.scale
        return val + pen

    def _ends(self, z):
        """(first course, last course, the rest of z): fixed ones from the config, free ones
        the track's end courses plus an offset in z."""
        t, i = self.track, 0
        c0 = self.course0
        if c0 is None:
            c0, i = t.course[0] + z[i], i + 1
        c1 = self.course1
        if c1 is None:
            c1, i = t.course[-1] + z[i], i + 1
        return c0, c1, z[i:]

    def n_free_ends(self) -> int:
        return (self.course0 is None) + (self.course1 is None)

    # stage 1: each interior leg the optimum's tangent line at a point of the track
    def tangent_path(self, z: np.ndarray) -> Path | None:
        k, t = self.k, self.track
        m = t.xy.shape[0]
        frac = np.sort(1.0 / (1.0 + np.exp(-z[:k - 1]))) if k > 1 else np.zeros(0)
        c0, c1, rest = self._ends(z[max(k - 1, 0):])
        idx = np.clip((frac * (m - 1)).round().astype(int), 1, m - 2)
        pts = [t.xy[0], *t.xy[idx], t.xy[-1]]
        dirs = [_unit(c0), *[_unit(c) for c in t.course[idx]], _unit(c1)]
        verts = []
        for i in range(k):
            hit = _intersect(pts[i], dirs[i], pts[i + 1], dirs[i + 1])
            if hit is None:
                return None
            verts.append(hit[0])
        return make_path(self.start, np.array(verts).reshape(-1, 2), self.end, np.exp(rest))

    def tangent_start(self, k: int) -> np.ndarray:
        t, m = self.track, self.track.xy.shape[0]
        turning = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(t.course)))])
        idx = np.searchsorted(turning, turning[-1] * np.arange(1, k) / k).clip(1, m - 2)
        frac = idx / (m - 1)
        seg_turn = max(turning[-1] / k, 1e-3)
        r0 = max(0.5 * t.s[-1] / k / seg_turn, float(min_radius(t.ground_speed.max(), t.bank_max_rad.min(), self.c)))
        return np.concatenate([np.log(frac / (1.0 - frac)), np.zeros(self.n_free_ends()),
                               np.full(k, np.log(r0))])

    # stage 2: every waypoint free (the first and last along a fixed course where there is one)
    def free_path(self, z: np.ndarray) -> Path | None:
        k, i, verts = self.k, 0, []
        if self.course0 is not None:
            first, i = self.start + np.exp(z[0]) * _unit(self.course0), 1
        last = None
        if self.course1 is not None:
            last, i = self.end - np.exp(z[i]) * _unit(self.course1), i + 1
        n_mid = k - (self.course0 is not None) - (self.course1 is not None)
        if n_mid < 0:  # one turn between two fixed courses: their intersection
            hit = _intersect(self.start, _unit(self.course0), self.end, -_unit(self.course1))
            if hit is None or hit[1] <= 0 or hit[2] <= 0:
                return None
            return make_path(self.start, hit[0][None], self.end, np.exp(z[-1:]))
        mid = z[i:i + 2 * n_mid].reshape(-1, 2) * self.unit
        verts = [v for v in ([first] if self.course0 is not None else []) + list(mid)
                 + ([last] if last is not None else [])]
        return make_path(self.start, np.array(verts).reshape(-1, 2), self.end, np.exp(z[i + 2 * n_mid:]))

    def free_start(self, path: Path) -> np.ndarray:
        k, head = self.k, []
        if k - (self.course0 is not None) - (self.course1 is not None) < 0:
            return np.log(path.radii)
        v = path.vertices
        if self.course0 is not None:
            head.append(np.log(max(float(np.dot(v[0] - self.start, _unit(self.course0))), 1.0)))
            v = v[1:]
        if self.course1 is not None:
            head.append(np.log(max(float(np.dot(self.end - v[-1], _unit(self.course1))), 1.0)))
            v = v[:-1]
        return np.concatenate([head, v.reshape(-1) / self.unit, np.log(path.radii)])


def _minimise(f, z0, iters):
    res = minimize(f, z0, method="Nelder-Mead",
                   options=dict(maxiter=iters, maxfev=iters, xatol=1e-4, fatol=1e-5, adaptive=True))
    return res.x, float(res.fun)


def _polish(prob: "_Problem", path: Path, iters: int) -> Path:
    """Stage two from ``path``: every waypoint free (the first and last on fixed courses)."""
    z, _ = _minimise(lambda z: prob.score(prob.free_path(z)), prob.free_start(path), iters)
    p2 = prob.free_path(z)
    return p2 if p2 is not None and prob.score(p2) < prob.score(path) else path


def _search_turns(track: Track, c: Criteria, k: int, fit_xy, course0, course1, chain, iters: int):
    """Stage one, then two, for k turns: the best of the TRIALS Nelder-Mead starts and of k's
    chain of tangent lines (``chain``, or None), polished with every waypoint free; None where
    none of them gives a path."""
    prob = _Problem(track, c, k, fit_xy, course0, course1)
    z0 = prob.tangent_start(k)
    cands = []
    for trial in range(TRIALS):
        zs = z0 if trial == 0 else z0 + np.random.default_rng(trial + 7 * k).normal(0, 0.3, z0.shape)
        z, val = _minimise(lambda z: prob.score(prob.tangent_path(z)), zs, iters)
        p1 = prob.tangent_path(z)
        if p1 is not None:
            cands.append((val, p1))
    if chain is not None:
        cands.append((prob.score(chain), chain))
    if not cands:
        return None
    return _polish(prob, min(cands, key=lambda t: t[0])[1], iters * 2)


def fit_legs(track: Track, c: Criteria, course0=None, course1=None, iters: int = 1000,
             helper: bool = True) -> Fit:
    """The fewest-turn path within the tolerance and the criteria (module docstring).

    The chains of :func:`jaxarrival.procedure.tangents.best_chains` give, for every number of
    turns, the best path of legs on the optimum's tangent lines; the fewest turns whose chain
    meets everything is kept, then fewer turns are tried from their chains with every waypoint
    free (stage two), as long as that still meets everything. Where no chain does, stage one
    searches each number of turns itself.

    Args:
        course0, course1: the first and last legs' fixed courses, rad (a departure's runway
            course; an arrival's final approach course where it must be established), or None:
            free, as the model leaves them.
        helper: search the numbers of turns of stage one two at a time, the second in a helper
            process (:mod:`jaxarrival.procedure.ahead`: the same fit bit for bit); False: one
            at a time, here.
    """
    from jaxarrival.procedure.tangents import best_chains
    m = track.xy.shape[0]
    fit_xy = track.xy[:: max(1, m // 200)]
    tried = []

    def judge(k, path, how):
        dev, checks = check(path, track, c, course0, course1)
        ok = path.valid and all(v[2] for v in checks.values())
        tried.append({"turns": k, "how": how, "deviation_m": dev, "criteria_met": ok,
                      "failed": [n for n, v in checks.items() if not v[2]]})
        return ok, dev, checks

    straight = make_path(track.xy[0], np.zeros((0, 2)), track.xy[-1], np.zeros(0))
    ok, dev, checks = judge(0, straight, "straight")
    if ok:
        return Fit(straight, dev, checks, tried, "a straight leg keeps within the tolerance")
    chains = best_chains(track, c, min_radius, course0, course1, max_turns=c.max_turns)
    found = None
    for k in range(1, c.max_turns + 1):
        if chains.paths[k] is None:
            continue
        ok, dev, checks = judge(k, chains.paths[k], "tangent lines")
        if ok:
            found = (k, chains.paths[k], dev, checks)
            break
    if found is not None:
        k = found[0]
        while k > 1:  # fewer turns from their own chains, every waypoint free
            k -= 1
            if chains.paths[k] is None:
                break
            prob = _Problem(track, c, k, fit_xy, course0, course1)
            path = _polish(prob, chains.paths[k], iters)
            ok, dev, checks = judge(k, path, "waypoints free")
            if not ok:
                break
            found = (k, path, dev, checks)
        k, path, dev, checks = found
        return Fit(path, dev, checks, tried, f"{k} turns keep the deviation within "
                   f"{c.tolerance_m:.0f} m and meet every criterion")
    best = None
    ks = range(1, c.max_turns + 1)  # no chain meets everything: stage one, then two, for each k
    jobs = [(track, c, k, fit_xy, course0, course1, chains.paths[k], iters) for k in ks]
    with closing(in_order(_search_turns, jobs, helper=helper)) as paths:  # stops the helper
        for k, path in zip(ks, paths):
            if path is None:
                continue
            ok, dev, checks = judge(k, path, "searched")
            if best is None or (ok, -dev) > (best[2], -best[1]):
                best = (path, dev, ok, checks)
            if ok:
                return Fit(path, dev, checks, tried, f"{k} turns keep the deviation within "
                           f"{c.tolerance_m:.0f} m and meet every criterion")
    if best is None:
        raise ValueError("procedure: no path of TF and RF legs could be built along this track")
    path, dev, ok, checks = best
    return Fit(path, dev, checks, tried, f"no path of up to {c.max_turns} turns meets the "
               f"tolerance and every criterion; the closest one is kept")
