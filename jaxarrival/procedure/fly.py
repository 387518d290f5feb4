"""The optimum as a track, the procedure's fixes and constraints, and the procedure re-flown
(docs/procedures.md sections 3-4).

The optimum is sampled on a fine tau grid that holds the model's K nodes. The procedure is flown
with the model's own speed law (V_I linear in tau) and the same along-track progress as the
optimum, stretched to the procedure's length: at tau the re-flown aircraft is at ground distance
s_p(tau) = (L_p / L_opt) s_opt(tau) along the legs. Its height is, by ``vertical``:

- ``constraints`` (the default): the profile through the altitudes the procedure publishes at
  its fixes (the optimum's, inside every window), shape-preserving cubic in ground distance
  (PCHIP: no climb between two descending fixes), what a vertical path flown from the published
  constraints alone gives;
- ``optimum``: the optimum's height at the same tau (what a continuous descent managed to fly
  exactly the optimum's profile would give; the lateral loss alone).

Everything is NumPy float64; the derivatives come in closed form from the legs (TF: no
curvature, RF: 1/r) and the optimum's Bernstein derivatives.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.interpolate import PchipInterpolator

from jaxarrival.model.bernstein import basis_matrices
from jaxarrival.procedure.fit import Track
from jaxarrival.procedure.legs import Path, leg_table, sample
from jaxarrival.units import FT_TO_M, KT_TO_MS

FINE = 20
"""Fine tau samples per node interval of the optimum's track."""


class Optimum(NamedTuple):
    """The optimum on the fine tau grid (F = (K - 1) FINE + 1 samples)."""

    tau: np.ndarray        # (F,)
    r: np.ndarray          # (3, F) x, y, h, m
    r1: np.ndarray         # (3, F) dr/dtau, m
    r2: np.ndarray         # (3, F) d2r/dtau2, m
    s: np.ndarray          # (F,) ground distance from the start, m
    v_i_ms: np.ndarray     # (F,) indicated airspeed, m/s
    track: Track           # the ground track the legs follow


def optimum_of(control_points_m: np.ndarray, model, nodes: int, bank_of_height) -> Optimum:
    """The optimum of ``control_points_m`` (3, n+1) m on the fine grid of ``nodes`` K.

    Args:
        bank_of_height: h (F,) m -> the bank limit there (F,) rad (the model's).
    """
    cp = np.asarray(control_points_m, np.float64)
    tau, B0, B1, B2 = basis_matrices(cp.shape[1] - 1, (nodes - 1) * FINE + 1)
    r, r1, r2 = cp @ B0.T, cp @ B1.T, cp @ B2.T
    rho = np.hypot(r1[0], r1[1])
    # ground distance: Simpson on each pair of fine intervals, trapezoid for the odd remainder
    s = np.concatenate([[0.0], np.cumsum(0.5 * (rho[1:] + rho[:-1]) * np.diff(tau))])
    v_i = (model.v_initial_kt - (model.v_initial_kt - model.v_final_kt) * tau) * KT_TO_MS
    atm = model.atmosphere
    u = float(atm.t0) - float(atm.lapse_per_m) * (r[2] + float(atm.elevation_m))
    k = float(atm.k_coeff) * u ** (-float(atm.exponent))
    gamma = np.arctan2(r1[2], rho)
    course = np.unwrap(np.arctan2(r1[1], r1[0]))
    step = max(1, FINE // 4)
    track = Track(r[:2, ::step].T.copy(), s[::step], course[::step],
                  (k * v_i * np.cos(gamma))[::step], np.asarray(bank_of_height(r[2, ::step])))
    return Optimum(tau, r, r1, r2, s, v_i, track)


class Fix(NamedTuple):
    """One published fix: where a leg ends (or the procedure begins)."""

    name: str
    leg: str              # IF (the first fix), TF or RF: the leg that ends here
    s_m: float            # ground distance along the procedure, m
    xy: np.ndarray        # (2,) m
    course_rad: float     # course on arrival at the fix, rad from +x toward +y
    h_m: float            # the optimum's height there, m
    alt_kind: str         # AT, AT_OR_ABOVE, AT_OR_BELOW or WINDOW
    alt_lo_ft: float | None
    alt_hi_ft: float | None
    v_i_kt: float         # the optimum's indicated airspeed there, kt
    speed_kind: str       # AT or AT_OR_BELOW
    speed_kt: float
    tau: float            # the optimum's tau there (its speed is V_I(tau))


def fixes_of(path: Path, opt: Optimum, prefix: str, window_ft: float, speed_step_kt: float) -> list[Fix]:
    """The fixes (the start, each arc's start and end, the end) with their constraints.

    Altitude: AT at the first and last fix (the scenario's end points); elsewhere a WINDOW from
    the optimum's height less ``window_ft`` rounded down to 100 ft to it plus ``window_ft``
    rounded up (``window_ft`` 0: AT the optimum's height to the nearest 100 ft). Speed: AT at
    the ends, else AT_OR_BELOW the optimum's speed rounded up to ``speed_step_kt``.
    """
    k = path.turns
    bounds = leg_table(path)[3]
    ends = [(0.0, "IF")] + [(float(bounds[i + 1]), "TF" if i % 2 == 0 else "RF")
                            for i in range(2 * k + 1)]
    scale = opt.s[-1] / max(path.total_length_m, 1e-9)
    out = []
    for j, (s_fix, leg) in enumerate(ends):
        xy, course, _ = sample(path, np.array([s_fix]))
        tau = np.interp(s_fix * scale, opt.s, opt.tau)
        h = float(np.interp(tau, opt.tau, opt.r[2]))
        v_kt = float(np.interp(tau, opt.tau, opt.v_i_ms)) / KT_TO_MS
        h_ft = h / FT_TO_M
        last = j == len(ends) - 1
        if j == 0 or last:
            kind, lo, hi = "AT", round(h_ft, 1), round(h_ft, 1)
            skind, sp = "AT", round(v_kt, 1)
        else:
            if window_ft > 0:
                kind = "WINDOW"
                lo = float(np.floor((h_ft - window_ft) / 100.0) * 100.0)
                hi = float(np.ceil((h_ft + window_ft) / 100.0) * 100.0)
            else:
                kind = "AT"
                lo = hi = float(np.round(h_ft / 100.0) * 100.0)
            skind = "AT_OR_BELOW"
            sp = float(np.ceil(v_kt / speed_step_kt - 1e-9) * speed_step_kt)
        name = f"{prefix}{j:02d}"
        out.append(Fix(name, leg, s_fix, xy[0], float(course[0]), h, kind, lo, hi, v_kt, skind, sp, float(tau)))
    return out


def fix_heights_m(fixes: list[Fix]) -> np.ndarray:
    """The height each fix's constraint puts the vertical path at, m: the scenario's end points
    at the first and last fix, the AT value, or the optimum's height clipped into the window."""
    out = []
    for j, f in enumerate(fixes):
        if j in (0, len(fixes) - 1):
            out.append(f.h_m)
        elif f.alt_kind == "AT":
            out.append(f.alt_lo_ft * FT_TO_M)
        else:
            lo = -np.inf if f.alt_lo_ft is None else f.alt_lo_ft * FT_TO_M
            hi = np.inf if f.alt_hi_ft is None else f.alt_hi_ft * FT_TO_M
            out.append(float(np.clip(f.h_m, lo, hi)))
    return np.asarray(out)


def reflown(path: Path, opt: Optimum, fixes: list[Fix], vertical: str):
    """(r, r1, r2) (3, K) m of the procedure re-flown at the model's K nodes (module docstring).

    ``constraints``: tau (so the speed, V_I linear in tau) and the height are PCHIP functions of
    ground distance through the fixes' values (the optimum's tau there; the heights of
    :func:`fix_heights_m`); the nodes' ground distances invert tau(s).
    """
    node = slice(0, None, FINE)
    c = path.total_length_m / opt.s[-1]
    rho = np.hypot(opt.r1[0], opt.r1[1])
    rho_p = (opt.r1[0] * opt.r2[0] + opt.r1[1] * opt.r2[1]) / rho
    sf = np.array([f.s_m for f in fixes])
    if vertical == "optimum":
        s, s1, s2 = c * opt.s[node], c * rho[node], c * rho_p[node]
        h, h1, h2 = opt.r[2, node], opt.r1[2, node], opt.r2[2, node]
    else:
        grid = np.linspace(0.0, path.total_length_m, 40 * (opt.tau.size // FINE) + 1)
        sf, keep = np.unique(sf, return_index=True)  # a TF of no length: its two fixes coincide
        T = PchipInterpolator(sf, np.concatenate([[0.0], [f.tau for f in fixes[1:-1]], [1.0]])[keep])
        tb, t_1, t_2 = T(grid), T(grid, 1), T(grid, 2)
        H = PchipInterpolator(sf, fix_heights_m(fixes)[keep])
        hb, hb1, hb2 = H(grid), H(grid, 1), H(grid, 2)
        if np.any(t_1 <= 0):
            raise ValueError("procedure: the profile's tau does not increase along the path")
        s = np.interp(opt.tau[node], tb, grid)
        s[0], s[-1] = 0.0, path.total_length_m
        t1, t2 = np.interp(s, grid, t_1), np.interp(s, grid, t_2)
        s1 = 1.0 / t1
        s2 = -t2 * s1 ** 3
        h, dh, ddh = np.interp(s, grid, hb), np.interp(s, grid, hb1), np.interp(s, grid, hb2)
        h1 = dh * s1
        h2 = ddh * s1 ** 2 + dh * s2
    xy, psi, kappa = sample(path, s)
    cs, sn = np.cos(psi), np.sin(psi)
    x1, y1 = cs * s1, sn * s1
    x2 = cs * s2 - sn * kappa * s1 ** 2
    y2 = sn * s2 + cs * kappa * s1 ** 2
    r = np.vstack([xy[:, 0], xy[:, 1], h])
    r[:, 0], r[:, -1] = opt.r[:, 0], opt.r[:, -1]  # the end points exactly (no rounding drift)
    return r, np.vstack([x1, y1, h1]), np.vstack([x2, y2, h2])
