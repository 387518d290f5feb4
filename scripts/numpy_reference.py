"""Independent NumPy (float64) reference implementation of the jaxarrival model.

One trajectory at a time, written the way a researcher would write it: plain NumPy, vectorised
over nodes, segments and observers (one (observers x segments) array per trajectory), exact
``np.arctan``/``np.arctan2``/``np.sin``... everywhere. It imports nothing from ``jaxarrival``: it
is the speed baseline of the benchmark and the independent cross-check of the JAX package in the
tests. The specification is ``docs/model.md`` sections 1-9; the numbers come from ``conf/``.

API::

    cfg = load_config("jaxarrival/conf", noise="doc29", dose_response="fican1997")
    P = straight_line_control_points(cfg, order=6)          # (3, 7) metres
    out = evaluate(P, observers, cfg, nodes=201)            # observers: (N, 3) [x_m, y_m, residents]
    out["awakenings"], out["flight_time_s"], out["max_violation"], out["feasible"]

Run as a script it times one evaluation (K = 201, 1 728 observers on the uniform 36 x 48 grid of
3 000 residents) and prints the straight-line order-6 trajectory's summary.

Choices where docs/model.md leaves room (and why)
---------------------------------------------
1. Flap configuration. It is chosen from the indicated airspeed in knots computed directly as
   ``V_kt = V_i_kt - (V_i_kt - V_f_kt) tau`` (identical to ``V_I / 0.514444`` mathematically), so
   that the rule "first configuration whose v_min_kt is strictly below V, else the last" is not
   disturbed by the round-off of a kt -> m/s -> kt round trip at a switch speed.
2. Flight-time violation. It is a single number, (t_f - t_max)/t_max, or -inf when
   ``flight_time_max_s`` is null; ``violation_time`` repeats it at every node so that all five
   violation histories have shape (K,).
3. Violations use node values (thrust T_j at the node, per engine, in lbf), not the segment
   averages of section 7, which serve the noise only.
4. Ground track and side. For each segment, u_h is the horizontal part of u normalised; the
   ground track is the horizontal line through P1 along u_h; ell = |cross(u_h, O - P1)| and the
   side s = sign(cross(u_h, O - P1)) (z-component, with O and P1 taken horizontally; +1 left,
   -1 right, 0 exactly on the track line). A vertical segment has no ground track: u_h is 0/0,
   the levels become NaN and the trajectory is reported infeasible with max_violation = +inf
   (docs/model.md's "not finite" rule); the same holds for a node with x' = y' = 0 (heading undefined).
5. Depression angle. phi = max(phi_C - s mu_seg, 0) is not clipped above: for an observer on the
   outside of a bank it may exceed 90 deg, and Delta_I is evaluated at that angle as written.
   phi_C uses the elevation z_C of the foot point C on the extended line (may be negative);
   beta uses max(z_S, 0) of the nearest point S of the segment, as docs/model.md says.
6. Boundaries: Gamma(ell) uses the exponential form for ell <= 914 m (inclusive) and 1 beyond;
   Lambda(beta) uses the formula for beta <= 50 deg (inclusive) and 0 beyond; atan2(0, 0) = 0.
7. NPD interpolation. Bilinear: linear in thrust (lbf) and linear in log10(distance in ft)
   between the bracketing rows/columns, and outside the table linear extrapolation from the
   nearest two rows/columns (e.g. 2 000 lbf idle is extrapolated from the 7 000 and 10 000 lbf
   rows; the 30 m floor (98 ft) from the 200 and 400 ft columns). A tabulated value returns the
   table entry (up to one rounding). Thrust is used as it is, even when negative (such a
   trajectory is infeasible anyway). The same routine reads the L_max table.
8. Delta_V uses the segment's true airspeed 0.5 (V_T,j + V_T,j+1) against V_ref = 160 kt
   (converted with 1 kt = 0.514444 m/s). The doc29 scaled distance uses
   d0 = (2/pi) V_ref (m/s) * 1 s = 52.4 m.
9. Finiteness. If any node history (tau ... configuration), the flight time, any SEL or L_max,
   or the awakenings is not finite, then max_violation = +inf, feasible = False and
   awakenings = +inf. The returned histories and levels are left as computed (for diagnosis).
10. Observers stand on the ground, z = 0. ``sel_db`` and ``lamax_db`` are outdoor levels; the
   indoor reduction is applied in the dose-response only. The FICAN cap is applied after the
   power law; the ANSI curve needs no cap.
"""

from __future__ import annotations

import math
import os
import time

import numpy as np
import yaml

KT_TO_MS = 0.514444
FT_TO_M = 0.3048
LBF_TO_N = 4.448222

_HERE = os.path.dirname(os.path.abspath(__file__))


# ----------------------------------------------------------------------------- configuration
def _deep_merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _deep_merge(out[key], value)
        else:
            out[key] = value
    return out


def _load_group(conf_dir: str, group: str, name: str) -> dict:
    """Read conf/<group>/<name>.yaml, resolving a Hydra-style ``defaults`` list in the same group."""
    with open(os.path.join(conf_dir, group, f"{name}.yaml")) as f:
        own = yaml.safe_load(f) or {}
    defaults = own.pop("defaults", None)
    if not defaults:
        return own
    merged: dict = {}
    self_done = False
    for entry in defaults:
        if entry == "_self_":
            merged = _deep_merge(merged, own)
            self_done = True
        else:
            merged = _deep_merge(merged, _load_group(conf_dir, group, str(entry)))
    if not self_done:
        merged = _deep_merge(merged, own)
    return merged


def load_config(conf_dir: str = "jaxarrival/conf", noise: str = "doc29", dose_response: str = "fican1997") -> dict:
    """Read the YAML configuration into one nested dict.

    Args:
        conf_dir: the configuration folder; a relative path that does not exist is also tried
            relative to the repository root (the folder above ``scripts/``).
        noise: the noise group file, ``doc29`` or ``simple`` (= doc29 with ``model: simple``).
        dose_response: ``fican1997`` or ``ansi2008``.

    Returns:
        dict with keys aircraft, scenario, atmosphere, constraints, parameterization, noise,
        dose_response.
    """
    if not os.path.isdir(conf_dir) and not os.path.isabs(conf_dir):
        conf_dir = os.path.join(_HERE, os.pardir, conf_dir)
    choice = {
        "aircraft": "b747_400",
        "scenario": "paper",
        "atmosphere": "isa",
        "constraints": "default",
        "parameterization": "default",
        "noise": noise,
        "dose_response": dose_response,
    }
    return {group: _load_group(conf_dir, group, name) for group, name in choice.items()}


def straight_line_control_points(cfg: dict, order: int) -> np.ndarray:
    """Control points evenly spaced on the straight line from the initial to the final point.

    Returns:
        (3, order+1) array, rows x, y, h in metres (end points included).
    """
    ini, fin = cfg["scenario"]["initial"], cfg["scenario"]["final"]
    p0 = np.array([ini["x_m"], ini["y_m"], ini["h_ft"] * FT_TO_M], dtype=np.float64)
    p1 = np.array([fin["x_m"], fin["y_m"], fin["h_ft"] * FT_TO_M], dtype=np.float64)
    s = np.linspace(0.0, 1.0, order + 1)
    return p0[:, None] + (p1 - p0)[:, None] * s[None, :]


# ----------------------------------------------------------------------------- Bernstein basis
def _bernstein(n: int, tau: np.ndarray) -> np.ndarray:
    """(K, n+1) matrix of b_{i,n}(tau) = C(n,i) tau^i (1-tau)^(n-i); (K, 0) for n < 0."""
    if n < 0:
        return np.zeros((tau.size, 0))
    i = np.arange(n + 1)
    comb = np.array([math.comb(n, k) for k in i], dtype=np.float64)
    return comb[None, :] * tau[:, None] ** i[None, :] * (1.0 - tau[:, None]) ** (n - i)[None, :]


def bernstein_curve(control_points: np.ndarray, tau: np.ndarray):
    """Value, first and second tau-derivative of the Bernstein curve (docs/model.md section 2).

    Args:
        control_points: (3, n+1) metres.
        tau: (K,) in [0, 1].

    Returns:
        r, r1, r2: each (3, K).
    """
    P = np.asarray(control_points, dtype=np.float64)
    n = P.shape[1] - 1
    r = P @ _bernstein(n, tau).T
    r1 = n * (np.diff(P, n=1, axis=1) @ _bernstein(n - 1, tau).T) if n >= 1 else np.zeros_like(r)
    r2 = n * (n - 1) * (np.diff(P, n=2, axis=1) @ _bernstein(n - 2, tau).T) if n >= 2 else np.zeros_like(r)
    return r, r1, r2


# ----------------------------------------------------------------------------- inverse dynamics
def inverse_dynamics(control_points_m: np.ndarray, cfg: dict, nodes: int = 201) -> dict:
    """Node histories from the control points (docs/model.md sections 3-6)."""
    ac, atm, sc, con = cfg["aircraft"], cfg["atmosphere"], cfg["scenario"], cfg["constraints"]
    m, S, g, rho0 = ac["mass_kg"], ac["wing_area_m2"], atm["g_m_s2"], atm["rho0_kg_m3"]

    tau = np.linspace(0.0, 1.0, nodes)
    (x, y, h), (x1, y1, h1), (x2, y2, h2) = bernstein_curve(control_points_m, tau)

    v_i_kt, v_f_kt = sc["initial"]["v_kt"], sc["final"]["v_kt"]
    v_i_ms, v_f_ms = v_i_kt * KT_TO_MS, v_f_kt * KT_TO_MS
    v_kt = v_i_kt - (v_i_kt - v_f_kt) * tau
    V_I = v_i_ms - (v_i_ms - v_f_ms) * tau

    # ISA (paper eqs. 3-4)
    base = atm["t0"] - atm["lapse_per_m"] * h
    k = atm["k_coeff"] * base ** (-atm["exponent"])
    dk_dh = atm["lapse_per_m"] * atm["exponent"] * atm["k_coeff"] * base ** (-atm["exponent"] - 1.0)
    V_T = k * V_I

    speed_tau = np.sqrt(x1**2 + y1**2 + h1**2)  # |r'|
    tau_dot = V_T / speed_tau
    dt_dtau = speed_tau / V_T
    dtau = np.diff(tau)
    t_s = np.concatenate([[0.0], np.cumsum(0.5 * (dt_dtau[:-1] + dt_dtau[1:]) * dtau)])
    flight_time_s = t_s[-1]

    rho_h = np.sqrt(x1**2 + y1**2)
    rho_h1 = (x1 * x2 + y1 * y2) / rho_h
    gamma = np.arctan2(h1, rho_h)
    chi = np.arctan2(y1, x1)
    gamma_dot = tau_dot * (h2 * rho_h - h1 * rho_h1) / (rho_h**2 + h1**2)
    chi_dot = tau_dot * (x1 * y2 - y1 * x2) / rho_h**2

    V_I_dot = -(v_i_ms - v_f_ms) * tau_dot
    h_dot = V_T * np.sin(gamma)
    V_T_dot = k * V_I_dot + dk_dh * V_I * h_dot

    L_cos_mu = m * V_T * gamma_dot + m * g * np.cos(gamma)
    L_sin_mu = m * V_T * np.cos(gamma) * chi_dot
    L = np.sqrt(L_cos_mu**2 + L_sin_mu**2)
    mu = np.arctan2(L_sin_mu, L_cos_mu)

    q = 0.5 * rho0 * V_I**2
    cl = L / (q * S)

    confs = ac["configurations"]
    v_min = np.array([c["v_min_kt"] for c in confs])
    above = v_kt[:, None] > v_min[None, :]  # (K, C)
    configuration = np.where(above.any(axis=1), np.argmax(above, axis=1), len(confs) - 1)
    slope = np.array([c["cl_slope_per_deg"] for c in confs])[configuration]
    offset = np.array([c["cl_offset"] for c in confs])[configuration]
    a_min = np.array([c["alpha_min_deg"] for c in confs])[configuration]
    a_max = np.array([c["alpha_max_deg"] for c in confs])[configuration]
    cd_coef = np.array([c["cd"] for c in confs], dtype=np.float64)[configuration]  # (K, 3)

    alpha_deg = (cl - offset) / slope - 2.0
    cd = cd_coef[:, 0] * cl**2 + cd_coef[:, 1] * cl + cd_coef[:, 2]
    D = q * S * cd
    thrust_n = m * V_T_dot + D + m * g * np.sin(gamma)

    # signed, normalised violations (negative = margin)
    t_e_lbf = thrust_n / ac["engines"] / LBF_TO_N
    t_min, t_max = ac["thrust_per_engine_min_lbf"], ac["thrust_per_engine_max_lbf"]
    mu_max = np.deg2rad(con["bank_max_deg"])
    g_min, g_max = np.deg2rad(con["gamma_min_deg"]), np.deg2rad(con["gamma_max_deg"])
    violation_alpha = np.maximum(a_min - alpha_deg, alpha_deg - a_max) / (a_max - a_min)
    violation_thrust = np.maximum(t_min - t_e_lbf, t_e_lbf - t_max) / (t_max - t_min)
    violation_bank = (np.abs(mu) - mu_max) / mu_max
    violation_gamma = np.maximum(g_min - gamma, gamma - g_max) / (g_max - g_min)
    t_lim = con.get("flight_time_max_s")
    v_time = -np.inf if t_lim is None else (flight_time_s - t_lim) / t_lim
    violation_time = np.full(nodes, v_time)

    return dict(
        tau=tau, t_s=t_s, x_m=x, y_m=y, h_m=h, v_i_ms=V_I, v_t_ms=V_T,
        gamma_rad=gamma, chi_rad=chi, alpha_deg=alpha_deg, mu_rad=mu, thrust_n=thrust_n,
        cl=cl, cd=cd, configuration=configuration.astype(int),
        violation_alpha=violation_alpha, violation_thrust=violation_thrust,
        violation_bank=violation_bank, violation_gamma=violation_gamma,
        violation_time=violation_time, flight_time_s=flight_time_s,
    )


# ----------------------------------------------------------------------------- noise
def _bracket(grid: np.ndarray, v: np.ndarray):
    """Lower index of the bracketing (or nearest, for extrapolation) interval and the weight."""
    i = np.clip(np.searchsorted(grid, v) - 1, 0, grid.size - 2)
    w = (v - grid[i]) / (grid[i + 1] - grid[i])
    return i, w


def npd_level(table_db, thrusts_lbf, distances_ft, thrust_lbf, distance_m) -> np.ndarray:
    """NPD level, linear in thrust and in log10(distance), linear extrapolation outside.

    Args:
        table_db: (n_thrust, n_dist) levels in dB.
        thrusts_lbf, distances_ft: table axes (increasing).
        thrust_lbf: thrust per engine, broadcastable with distance_m.
        distance_m: slant distance in metres.

    Returns:
        levels in dB with the broadcast shape. (Doc 29 eqs. 4-3 to 4-5.)
    """
    table = np.asarray(table_db, dtype=np.float64)
    thrust_lbf, distance_m = np.broadcast_arrays(np.asarray(thrust_lbf, float), np.asarray(distance_m, float))
    i, wt = _bracket(np.asarray(thrusts_lbf, float), thrust_lbf)
    j, wd = _bracket(np.log10(np.asarray(distances_ft, float)), np.log10(distance_m / FT_TO_M))
    lo = table[i, j] + wd * (table[i, j + 1] - table[i, j])
    hi = table[i + 1, j] + wd * (table[i + 1, j + 1] - table[i + 1, j])
    return lo + wt * (hi - lo)


def noise_levels(hist: dict, observers: np.ndarray, cfg: dict):
    """Outdoor SEL and L_max at each observer (docs/model.md sections 7-8, Doc 29 segment method).

    Args:
        hist: node histories from ``inverse_dynamics``.
        observers: (N, 2+) with x_m, y_m in the first two columns (ground, z = 0).

    Returns:
        sel_db (N,), lamax_db (N,).
    """
    nz = cfg["noise"]
    npd = nz["npd"]
    engines = cfg["aircraft"]["engines"]
    d_min = nz["min_distance_m"]
    v_ref = nz["reference_speed_kt"] * KT_TO_MS
    doc29 = nz["model"] == "doc29"
    if nz["model"] not in ("doc29", "simple"):
        raise ValueError(f"noise.model must be doc29 or simple, got {nz['model']!r}")
    if nz["scaled_distance"] not in ("dp", "doc29"):
        raise ValueError(f"noise.scaled_distance must be dp or doc29, got {nz['scaled_distance']!r}")

    nodes_xyz = np.stack([hist["x_m"], hist["y_m"], hist["h_m"]], axis=1)  # (K, 3)
    P1 = nodes_xyz[:-1]  # (M, 3)
    seg = nodes_xyz[1:] - P1
    lam = np.linalg.norm(seg, axis=1)  # (M,)
    u = seg / lam[:, None]
    u_h = u[:, :2] / np.linalg.norm(u[:, :2], axis=1)[:, None]

    thrust_lbf = 0.5 * (hist["thrust_n"][:-1] + hist["thrust_n"][1:]) / engines / LBF_TO_N  # (M,)
    v_seg = 0.5 * (hist["v_t_ms"][:-1] + hist["v_t_ms"][1:])
    mu_seg = 0.5 * (hist["mu_rad"][:-1] + hist["mu_rad"][1:])

    O = np.zeros((observers.shape[0], 3))
    O[:, :2] = observers[:, :2]
    rel = O[:, None, :] - P1[None, :, :]  # (N, M, 3)
    q = np.einsum("nmk,mk->nm", rel, u)
    C = P1[None] + q[..., None] * u[None]
    d_p = np.maximum(np.linalg.norm(O[:, None, :] - C, axis=2), d_min)
    S = P1[None] + np.clip(q, 0.0, lam[None])[..., None] * u[None]
    d_s = np.maximum(np.linalg.norm(O[:, None, :] - S, axis=2), d_min)

    T = thrust_lbf[None, :]
    L_E = npd_level(npd["sel_db"], npd["thrusts_lbf"], npd["distances_ft"], T, d_p)
    L_max_s = npd_level(npd["lamax_db"], npd["thrusts_lbf"], npd["distances_ft"], T, d_s)

    delta_v = 10.0 * np.log10(v_ref / v_seg)[None, :]

    if nz["scaled_distance"] == "dp":
        d_lam = d_p
    else:
        d0 = 2.0 / np.pi * v_ref * 1.0
        L_max_p = npd_level(npd["lamax_db"], npd["thrusts_lbf"], npd["distances_ft"], T, d_p)
        d_lam = d0 * 10.0 ** ((L_E - L_max_p) / 10.0)
    a1 = -q / d_lam
    a2 = -(q - lam[None]) / d_lam
    F = (a2 / (1 + a2**2) + np.arctan(a2) - a1 / (1 + a1**2) - np.arctan(a1)) / np.pi
    delta_f = 10.0 * np.log10(np.maximum(F, nz["noise_fraction_floor"]))

    L_seg = L_E + delta_v + delta_f
    L_max_seg = L_max_s
    if doc29:
        lat, ins = nz["lateral"], nz["installation"]
        cross = u_h[None, :, 0] * rel[..., 1] - u_h[None, :, 1] * rel[..., 0]  # (N, M)
        ell = np.abs(cross)
        side = np.sign(cross)
        beta_deg = np.rad2deg(np.arctan2(np.maximum(S[..., 2], 0.0), ell))
        big_gamma = np.where(ell <= lat["gamma_l_max_m"],
                             lat["gamma_a"] * (1.0 - np.exp(-lat["gamma_k_per_m"] * ell)), 1.0)
        big_lambda = np.where(beta_deg <= lat["lambda_beta_max_deg"],
                              lat["lambda_a"] - lat["lambda_b_per_deg"] * beta_deg
                              + lat["lambda_c"] * np.exp(-lat["lambda_k_per_deg"] * beta_deg), 0.0)
        phi_c = np.arctan2(C[..., 2], ell)
        phi = np.maximum(phi_c - side * mu_seg[None, :], 0.0)
        delta_i = 10.0 * np.log10(
            (ins["a"] * np.cos(phi) ** 2 + np.sin(phi) ** 2) ** ins["exponent"]
            / (ins["b"] * np.sin(2 * phi) ** 2 + np.cos(2 * phi) ** 2))
        extra = delta_i - big_gamma * big_lambda
        L_seg = L_seg + extra
        L_max_seg = L_max_seg + extra

    sel_db = 10.0 * np.log10(np.sum(10.0 ** (L_seg / 10.0), axis=1))
    lamax_db = np.max(L_max_seg, axis=1)
    return sel_db, lamax_db


# ----------------------------------------------------------------------------- cost
def percent_awakened(sel_db: np.ndarray, cfg: dict) -> np.ndarray:
    """Percent awakened from the outdoor SEL (docs/model.md section 9; paper eqs. 7-8)."""
    dr = cfg["dose_response"]
    sel_in = np.asarray(sel_db) - cfg["noise"]["indoor_reduction_db"]
    if dr["kind"] == "fican1997":
        excess = sel_in - dr["threshold_db"]
        p = np.where(excess > 0, dr["coeff"] * np.maximum(excess, 0.0) ** dr["exponent"], 0.0)
        return np.minimum(p, dr["cap_percent"])
    if dr["kind"] == "ansi2008":
        z = dr["intercept"] + dr["slope_per_db"] * sel_in
        return 100.0 / (1.0 + np.exp(-z))
    raise ValueError(f"dose_response.kind must be fican1997 or ansi2008, got {dr['kind']!r}")


_NODE_KEYS = ("tau", "t_s", "x_m", "y_m", "h_m", "v_i_ms", "v_t_ms", "gamma_rad", "chi_rad",
              "alpha_deg", "mu_rad", "thrust_n", "cl", "cd", "configuration")
_VIOLATION_KEYS = ("violation_alpha", "violation_thrust", "violation_bank", "violation_gamma",
                   "violation_time")


def evaluate(control_points_m, observers, cfg: dict, nodes: int = 201) -> dict:
    """Evaluate one trajectory: inverse dynamics, constraints, noise and awakenings.

    Args:
        control_points_m: (3, n+1) rows x, y, h in metres, end points included.
        observers: (N, 3) [x_m, y_m, residents].
        cfg: from ``load_config``.
        nodes: K nodes uniform in tau.

    Returns:
        dict with awakenings, flight_time_s, max_violation, feasible, sel_db (N,), lamax_db (N,),
        and the (K,) node histories and violations.
    """
    observers = np.asarray(observers, dtype=np.float64)
    with np.errstate(all="ignore"):
        hist = inverse_dynamics(np.asarray(control_points_m, dtype=np.float64), cfg, nodes)
        sel_db, lamax_db = noise_levels(hist, observers, cfg)
        p = percent_awakened(sel_db, cfg)
        awakenings = float(np.sum(observers[:, 2] * p / 100.0))
        max_violation = float(max(np.max(hist[k]) for k in _VIOLATION_KEYS))

    finite = (all(np.all(np.isfinite(hist[k])) for k in _NODE_KEYS)
              and np.isfinite(hist["flight_time_s"])
              and np.all(np.isfinite(sel_db)) and np.all(np.isfinite(lamax_db))
              and np.isfinite(awakenings) and not np.isnan(max_violation))
    if not finite:
        max_violation, awakenings = np.inf, np.inf
    feasible = bool(max_violation <= cfg["constraints"]["feasibility_tolerance"])

    out = dict(hist)
    out.update(awakenings=awakenings, flight_time_s=float(hist["flight_time_s"]),
               max_violation=max_violation, feasible=feasible, sel_db=sel_db, lamax_db=lamax_db)
    return out


# ----------------------------------------------------------------------------- benchmark
def uniform_grid_observers(residents: float = 3000.0) -> np.ndarray:
    """Cell centres of the 36 x 48 map (x -80..10 km by 2.5 km, y -30..30 km by 1.25 km)."""
    xc = -80000.0 + 2500.0 * (np.arange(36) + 0.5)
    yc = -30000.0 + 1250.0 * (np.arange(48) + 0.5)
    X, Y = np.meshgrid(xc, yc, indexing="ij")
    return np.stack([X.ravel(), Y.ravel(), np.full(X.size, residents)], axis=1)


def main() -> None:
    cfg = load_config()
    obs = uniform_grid_observers()
    P = straight_line_control_points(cfg, 6)
    out = evaluate(P, obs, cfg, nodes=201)
    reps = 20
    t0 = time.perf_counter()
    for _ in range(reps):
        evaluate(P, obs, cfg, nodes=201)
    dt = (time.perf_counter() - t0) / reps
    worst = max(_VIOLATION_KEYS, key=lambda k: np.max(out[k]))
    print(f"observers {obs.shape[0]}, K = 201: {dt * 1e3:.1f} ms per evaluation")
    print(f"awakenings {out['awakenings']:.3f}, flight time {out['flight_time_s']:.3f} s, "
          f"max_violation {out['max_violation']:.6f} ({worst}), feasible {out['feasible']}")


if __name__ == "__main__":
    main()
