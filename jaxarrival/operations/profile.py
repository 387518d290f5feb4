"""An ANP default departure profile (``DEFAULT``, ``ICAO_A``, ``ICAO_B``) flown along a ground
track and evaluated by the same model as an optimised departure (docs/departures.md).

Doc 29's procedural steps (:mod:`jaxarrival.operations.procedures`) give the profile: distance,
altitude, calibrated airspeed and corrected net thrust at its points. Flown straight out along
the runway course from the departure's brake release up to the exit's altitude, and from there
direct to the exit fix, level at that altitude and at the profile's last speed (thrust = drag),
its points become node states (sampled along each segment, linear between the segment's ends as Doc 29
interpolates) and go through the same noise segments, dose-response, fuel flow and constraint
checks as an optimised route; the ground roll is the profile's own Takeoff step, as the
optimised departure's.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np

from jaxarrival.evaluate.kernel import NPD_THRUST, Observers, as_observers, roll_arrays, tile_observers
from jaxarrival.evaluate.single import TrajectoryReport
from jaxarrival.model.build import Model
from jaxarrival.model.cost import awakenings as awakenings_of
from jaxarrival.model.dynamics import NodeStates, Violations
from jaxarrival.model.fuel import fuel_burnt_kg, fuel_flow_kg_s
from jaxarrival.model.noise import add_exposure, lamax_db, make_segments, sel_db
from jaxarrival.model.anp_departure import departure_profile
from jaxarrival.operations.departure import departure_setup, ground_roll
from jaxarrival.operations.procedures import Air, cut_at_altitude, fly_departure, sample
from jaxarrival.operations.track import bank_limit_rad
from jaxarrival.units import FT_TO_M, KT_TO_MS, LBF_TO_N


def procedure_states(cfg, model: Model, procedure: str, per_segment: int = 16, track=None):
    """The profile ``procedure`` flown straight out, or along ``track``, as node states of the
    model's frame.

    Args:
        track: a :class:`jaxarrival.operations.track.GroundTrack` (None: straight out along the
            runway course). The profile's distance is flown along it from lift-off (beyond its
            last waypoint: straight on); in its turns the bank is a coordinated turn's,
            tan(mu) = V_T^2 cos(gamma) kappa / g (kappa the track's curvature), and the lift
            m g cos(gamma) / cos(mu) (Doc 29 vol. 2's coordinated turn; the procedural steps
            themselves are computed in still air without the turns' effect on climb, as Doc 29's
            are).

    Returns:
        (NodeStates (M,), the profile's segments (ground roll first, cut at the exit altitude),
        its GroundRoll, the track flown with every turn's radius (None: straight out)). The
        nodes run from lift-off to where the profile reaches the exit's altitude, then to the
        exit fix.

    Raises:
        InputError: a profile id or stage length the type does not have, a step it cannot fly,
            a profile that never reaches the exit's altitude.
    """
    op = cfg.operation
    setup = departure_setup(cfg)
    t, air = setup.type, setup.air
    steps = departure_profile(t, procedure, str(op.stage_length), setting="procedure")
    segs = fly_departure(steps, t.flaps, t.ratings, setup.weight_lb, t.engines, air,
                         where=f"{t.acft_id} {procedure} stage {op.stage_length}")
    segs = cut_at_altitude(segs, float(setup.exit.h_ft), t.ratings, air)
    roll = ground_roll(dataclasses.replace(setup, schedule=segs), op, model.fuel,
                       int(op.roll_pieces), rating=steps[0].rating)
    m, g = float(model.aircraft.mass_kg), float(model.atmosphere.g_m_s2)
    x_lift = float(roll.x_m[-1])

    def points(extra_ft=None):
        pts = sample(segs[1:], per_segment, extra_ft=extra_ft)
        return (pts, pts["s_ft"] - segs[0].s2_ft, pts["h_ft"] * FT_TO_M, *airspeeds(pts, air))

    pts, s_air, h, v_i, v_t = points()
    if track is None:  # straight out on the course, toward -x
        x, y = x_lift - s_air * FT_TO_M, np.zeros_like(s_air)
        chi, kappa = np.full(x.shape, math.pi), np.zeros_like(s_air)
    else:  # the radii from the profile, then nodes added on every arc (its ends and 16 pieces)
        lift_off = np.array([x_lift, 0.0])
        track = track_radii(track, lift_off, s_air * FT_TO_M, h, v_t, model.constraints, g)
        extra = arc_distances_m(track, lift_off, 16) / FT_TO_M + segs[0].s2_ft
        pts, s_air, h, v_i, v_t = points(extra)
        x, y, chi, kappa = along_track(track, lift_off, s_air * FT_TO_M)
    delta = np.array([air.delta(v) for v in pts["h_ft"]])
    thrust = pts["thrust_lbf"] * delta * t.engines * LBF_TO_N
    t_s, gamma, mu, lift = kinematics(np.diff(s_air) * FT_TO_M, h, v_t, kappa, m, g)
    qs = 0.5 * float(model.atmosphere.rho0_kg_m3) * v_i**2 * float(model.aircraft.wing_area_m2)
    names = [n.removeprefix("flaps ") for n in model.configuration_names]
    conf = np.array([names.index(segs[1 + i].flap_id) if segs[1 + i].flap_id in names else -1
                     for i in pts["segment"]], np.int32)
    nan = np.full(x.shape, np.nan)
    st = NodeStates(t_s=t_s, x_m=x, y_m=y, h_m=h, v_i_ms=v_i, v_t_ms=v_t,
                    gamma_rad=gamma, chi_rad=chi, alpha_deg=nan,
                    mu_rad=mu, thrust_n=thrust, lift_n=lift, drag_n=nan, cl=lift / qs,
                    cd=nan, configuration=conf, flight_time_s=np.float64(t_s[-1]))
    ex, ey = float(model.scenario.x_final_m), float(model.scenario.y_final_m)
    if math.hypot(ex - x[-1], ey - y[-1]) > 1.0:  # then direct to the exit fix, level at its altitude
        leg = level_leg_states(model, x[-1], y[-1], ex, ey, float(h[-1]), float(pts["v_cas_kt"][-1]),
                               t.flaps[segs[-1].flap_id].r, int(conf[-1]), t0_s=float(t_s[-1]))
        st = NodeStates(*(np.concatenate([a, b]) if np.ndim(a) else b for a, b in zip(st, leg)))
    return st, segs, roll, track


def airspeeds(pts: dict, air: Air):
    """(V_I, V_T) (K,) m/s at a sampled profile's points (:func:`jaxarrival.operations.procedures.sample`):
    V_I its CAS, V_T = V_I / sqrt(sigma) of the ISA at each point's altitude (Doc 29)."""
    sigma = np.array([air.sigma(v) for v in pts["h_ft"]])
    v_i = pts["v_cas_kt"] * KT_TO_MS
    return v_i, v_i / np.sqrt(sigma)


def outside(v, lo, hi):
    """max(lo - v, v - hi) / (hi - lo) in NumPy: a profile's signed, normalised distance beyond
    the nearer bound, as :func:`jaxarrival.model.dynamics.violations` normalises a route's."""
    return np.maximum(lo - v, v - hi) / (hi - lo)


def kinematics(ds_m: np.ndarray, h_m: np.ndarray, v_t_ms: np.ndarray, kappa: np.ndarray,
               m: float, g: float):
    """A profile's time, flight-path angle, bank and lift at its nodes (K,), from the ground
    distance between nodes ``ds_m`` (K-1,), heights, true airspeeds and the track's curvature:
    time by the mean true airspeed over each piece; each node's flight-path angle its piece's (a
    joint's zero-length piece takes the next one's); the bank of a coordinated turn,
    tan(mu) = V_T^2 cos(gamma) kappa / g (0 on straight legs); lift m g cos(gamma) / cos(mu)."""
    dh = np.diff(h_m)
    length = np.hypot(ds_m, dh)
    dt = np.where(length > 0, length / np.maximum(0.5 * (v_t_ms[1:] + v_t_ms[:-1]), 1e-9), 0.0)
    t_s = np.concatenate([[0.0], np.cumsum(dt)])
    gamma_seg = np.arctan2(dh, np.abs(ds_m))
    for i in range(len(gamma_seg) - 2, -1, -1):
        if length[i] == 0.0:
            gamma_seg[i] = gamma_seg[i + 1]
    gamma = np.concatenate([gamma_seg, gamma_seg[-1:]])
    mu = np.arctan(v_t_ms**2 * np.cos(gamma) * kappa / g)
    return t_s, gamma, mu, m * g * np.cos(gamma) / np.cos(mu)


def track_radii(track, start_m, s_m: np.ndarray, h_m: np.ndarray, v_t_ms: np.ndarray,
                constraints, g: float):
    """``track`` with a radius at every turn. A turn without one gets the smallest radius whose
    coordinated turn stays within the departure's bank limit (by height) all along its arc at
    the profile's height and true airspeed (K,) at ground distance ``s_m`` (K,) from the track's
    start ``start_m`` (2,) (a departure's lift-off point, an arrival's initial point):
    r = max over the arc of V_T^2 / (g tan(phi_max(h))) (cos(gamma) taken as 1: a little larger),
    found by fixed-point iteration from the value at the waypoint's distance along the polyline
    (the arc moves as its radius grows)."""
    from jaxarrival.procedure.legs import leg_table, make_path
    start = np.asarray(start_m, float)
    pts = np.asarray(track.points_m, float)
    poly = np.vstack([start, pts])
    at = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(poly, axis=0).T))])[1:-1]

    def need(s):  # the radius a turn needs at ground distances s (M,)
        v, h = np.interp(s, s_m, v_t_ms), np.interp(s, s_m, h_m)
        return v**2 / (g * np.tan(bank_limit_rad(h, constraints)))

    free = ~np.isfinite(np.asarray(track.radii_m, float))
    radii = np.where(free, need(at) if at.size else at, np.asarray(track.radii_m, float))
    for _ in range(20):
        path = make_path(start, pts[:-1], pts[-1], radii)
        if not path.valid:
            break
        bounds = leg_table(path)[3]
        arcs = [need(np.linspace(bounds[2 * i + 1], bounds[2 * i + 2], 33)).max() for i in range(radii.size)]
        grown = np.where(free, np.maximum(radii, arcs), radii)
        if np.all(grown - radii <= 0.01):
            break
        radii = grown
    return track._replace(radii_m=radii)


def arc_distances_m(track, start_m, pieces: int) -> np.ndarray:
    """Ground distances (M,) m from the track's start ``start_m`` (2,) that cut each turn's arc
    of ``track`` (radii all given) into ``pieces``, its ends included, so that nodes fly every
    turn however short."""
    from jaxarrival.procedure.legs import leg_table, make_path
    pts = np.asarray(track.points_m, float)
    path = make_path(np.asarray(start_m, float), pts[:-1], pts[-1], np.asarray(track.radii_m, float))
    bounds = leg_table(path)[3]
    u = np.linspace(0.0, 1.0, pieces + 1)
    return np.concatenate([bounds[2 * i + 1] + u * (bounds[2 * i + 2] - bounds[2 * i + 1])
                           for i in range(path.turns)] or [np.zeros(0)])


def along_track(track, start_m, s_m: np.ndarray):
    """Positions, course and curvature (K,) at ground distances ``s_m`` (K,) from ``start_m``
    (2,) along ``track`` (fly-by turns of its radii, every one given: :func:`track_radii`;
    :func:`jaxarrival.procedure.legs.make_path`), straight on beyond its last waypoint.

    Raises:
        InputError: a track whose turns overlap (too little room for their radii) or reverse.
    """
    from jaxarrival.errors import InputError
    from jaxarrival.procedure.legs import make_path, sample
    start = np.asarray(start_m, float)
    pts, radii = np.asarray(track.points_m, float), np.asarray(track.radii_m, float)
    path = make_path(start, pts[:-1], pts[-1], radii)
    if not path.valid:
        bad = int(np.argmin(path.tf_lengths))
        raise InputError(f"{track.source}: the leg to waypoint {bad + 1} is "
                         f"{-path.tf_lengths[bad]:.0f} m too short for the turns at its ends (radii "
                         f"{np.round(radii).tolist()} m), or a turn reverses: move the waypoints "
                         "apart or give smaller radius_m")
    total = path.total_length_m
    xy, chi, kappa = sample(path, np.minimum(s_m, total))
    beyond = np.maximum(s_m - total, 0.0)
    last = float(path.courses[-1])
    xy = xy + beyond[:, None] * np.array([math.cos(last), math.sin(last)])
    chi = np.where(beyond > 0, last, chi)
    kappa = np.where(beyond > 0, 0.0, kappa)
    return xy[:, 0], xy[:, 1], (chi + np.pi) % (2 * np.pi) - np.pi, kappa


def level_leg_states(model: Model, x0: float, y0: float, x1: float, y1: float, h_m: float,
                     v_cas_kt: float, r: float, configuration: int = -1, t0_s: float = 0.0,
                     pieces: int = 32) -> NodeStates:
    """A straight level leg at constant speed, as node states: thrust = drag = R W (C_D = R C_L,
    lift = weight), the ISA of the model's atmosphere at h_m (Doc 29's sigma for V_T).

    Args:
        x0, y0, x1, y1: its ends in the runway frame, m; h_m: height above the field, m.
        v_cas_kt: its calibrated airspeed; r: the flap's drag/lift ratio (the clean one's).
    """
    at = model.atmosphere
    air = Air.of(at)
    u = np.linspace(0.0, 1.0, pieces + 1)
    x, y = x0 + u * (x1 - x0), y0 + u * (y1 - y0)
    v_i = v_cas_kt * KT_TO_MS
    v_t = air.tas_kt(v_cas_kt, h_m / FT_TO_M) * KT_TO_MS
    k = x.shape[0]
    full = lambda v: np.full(k, float(v))  # noqa: E731
    m, g = float(model.aircraft.mass_kg), float(at.g_m_s2)
    qs = 0.5 * float(at.rho0_kg_m3) * v_i**2 * float(model.aircraft.wing_area_m2)
    t_s = t0_s + np.hypot(x - x0, y - y0) / v_t
    return NodeStates(t_s=t_s, x_m=x, y_m=y, h_m=full(h_m), v_i_ms=full(v_i), v_t_ms=full(v_t),
                      gamma_rad=full(0.0), chi_rad=full(math.atan2(y1 - y0, x1 - x0)),
                      alpha_deg=full(np.nan), mu_rad=full(0.0), thrust_n=full(r * m * g),
                      lift_n=full(m * g), drag_n=full(r * m * g), cl=full(m * g / qs),
                      cd=full(r * m * g / qs), configuration=np.full(k, configuration, np.int32),
                      flight_time_s=np.float64(t_s[-1]))


def procedure_violations(st: NodeStates, model: Model) -> Violations:
    """The departure's constraints at a profile's nodes (signed, normalised, as a route's).

    The profile's bank (0 straight out; a coordinated turn's along a given track) is checked
    against the departure's bank limit at each node's height and its course against the runway
    course below the turn height, as a route's; its thrust is each step's own rating (0: on the
    bound; its cutback is the profile's, not ``operation.cutback_height_ft``);
    its climb gradient is checked against the PANS-OPS gradient up to the exit's altitude (not on
    the level leg to the exit fix) and its lift against the limit of its flap where the flap is
    one of the route's schedule (elsewhere: not checked, -inf).
    """
    ac, co = model.aircraft, model.constraints
    conf = np.asarray(st.configuration)
    cl_max = np.where(conf >= 0, np.asarray(ac.alpha_max_deg)[np.maximum(conf, 0)], np.nan)
    alpha = np.where(conf >= 0, outside(np.asarray(st.cl), 0.0, cl_max), -np.inf)
    thrust = np.zeros(conf.shape)  # each step at its own rating: on its bound
    time = (float(st.flight_time_s) - co.flight_time_max_s) / co.flight_time_max_s \
        if math.isfinite(float(co.flight_time_max_s)) else -math.inf
    h = np.asarray(st.h_m)
    climbing = h < h.max() - 1.0  # the level leg to the exit fix is no climb: no gradient there
    gamma = np.where(climbing, outside(np.asarray(st.gamma_rad), float(co.gamma_min_rad),
                                       float(co.gamma_max_rad)), -np.inf)
    bank_max = bank_limit_rad(h, co)  # PANS-OPS's limits by height, as a route's
    bank = (np.abs(np.asarray(st.mu_rad)) - bank_max) / bank_max
    established = -1.0
    if co.course_rad is not None:  # on the runway course below the turn height
        off = np.abs(np.remainder(np.asarray(st.chi_rad) - co.course_rad + np.pi, 2 * np.pi) - np.pi)
        tol = co.straight_heading_max_rad
        below = np.where(h < co.straight_below_m, (off - tol) / tol, -np.inf)
        established = max(established, float(np.max(below)))
    return Violations(alpha=alpha, thrust=thrust, bank=bank, gamma=gamma,
                      time=np.float64(time), established=np.float64(established))


def route_levels(st: NodeStates, model: Model, observers, observer_tile: int = 16384):
    """A route given by its node states through the model's noise, dose-response and fuel, in
    float64, with ``model.roll`` (the shared ground roll; None: none) added.

    Returns:
        (SEL (N,), L_max (N,), fuel kg or None, fuel flow (K,) or None, awakenings).
    """
    with jax.enable_x64(True):
        obs = observers if isinstance(observers, Observers) else as_observers(observers, jnp.float64)
        obs = Observers(*(jnp.asarray(a, jnp.float64) for a in obs))
        m64 = model.cast(jnp.float64)
        st64 = NodeStates(*(jnp.asarray(a) for a in st))
        # the NPD's thrust as the route kernel enters it (plain or corrected: aircraft.npd_thrust)
        seg = NPD_THRUST[model.npd_thrust](make_segments(st64, m64.aircraft.engines, LBF_TO_N), st64, m64)
        tiles = tile_observers(obs, observer_tile)
        shared = roll_arrays(model, obs, int(tiles.x_m.size), jnp.float64)

        def one(tl):
            return (sel_db(seg, tl[0], tl[1], m64.noise, model.noise_options),
                    lamax_db(seg, tl[0], tl[1], m64.noise, model.noise_options))

        sel, lmax = jax.lax.map(one, (tiles.x_m, tiles.y_m))
        sel, lmax = sel.reshape(-1), lmax.reshape(-1)
        if shared is not None:
            sel, lmax = add_exposure(sel, shared[0]), jnp.maximum(lmax, shared[1])
        n = int(obs.x_m.shape[0])
        sel, lmax = np.asarray(sel[:n]), np.asarray(lmax[:n])
        j = float(awakenings_of(jnp.asarray(sel), obs.residents, m64.dose, model.cost_options))
        fuel_kg, flow = None, None
        if model.fuel is not None:
            flow = np.asarray(fuel_flow_kg_s(st64.thrust_n, m64.fuel))
            fuel_kg = float(fuel_burnt_kg(jnp.asarray(flow), st64.t_s))
            if model.roll is not None and model.roll.fuel_kg is not None:
                fuel_kg += model.roll.fuel_kg
    return sel, lmax, fuel_kg, flow, j


def evaluate_procedure(cfg, model: Model, procedure: str, observers,
                       observer_tile: int = 16384, track=None) -> tuple[TrajectoryReport, tuple, object]:
    """Evaluate an ANP default departure profile flown straight out (or along ``track``, a
    :class:`jaxarrival.operations.track.GroundTrack`), in float64: up to the exit's altitude,
    then direct to the exit fix level at that altitude (:func:`level_leg_states`), so that it
    starts and ends where an optimised departure does.

    Args:
        cfg: the typed configuration (``operation=departure``); model: its departure model.
        procedure: an ANP profile id of the type (``DEFAULT``, ``ICAO_A``, ``ICAO_B``, ...).
        observers: Observers, a Population or an (N, 3) array.

    Returns:
        (TrajectoryReport with ``control_points_m`` of shape (3, 0): a profile has none; the
        profile's segments; the track flown with every turn's radius, None straight out), as
        :func:`jaxarrival.operations.approach.evaluate_approach` returns an arrival's.
    """
    st, segs, roll, flown = procedure_states(cfg, model, procedure, track=track)
    sel, lmax, fuel_kg, flow, j = route_levels(st, dataclasses.replace(model, roll=roll), observers,
                                               observer_tile)
    viol = procedure_violations(st, model)
    worst = max(float(np.max(np.asarray(v))) for v in viol)
    rep = TrajectoryReport(awakenings=j, flight_time_s=float(st.flight_time_s),
                           feasible=bool(worst <= model.feasibility_tolerance), max_violation=worst,
                           sel_db=sel, lamax_db=lmax, states=st, violations=viol,
                           control_points_m=np.zeros((3, 0)), fuel_kg=fuel_kg, fuel_flow_kg_s=flow)
    return rep, segs, flown



def profile_table(segs) -> list[dict]:
    """A profile's segments as rows for a report (ft, kt, lbf: Doc 29's units)."""
    return [{"step": sg.step, "step_type": sg.step_type, "rating": sg.rating, "flap_id": sg.flap_id,
             "start_distance_ft": sg.s1_ft, "end_distance_ft": sg.s2_ft,
             "start_altitude_ft": sg.h1_ft, "end_altitude_ft": sg.h2_ft,
             "start_cas_kt": sg.v1_kt, "end_cas_kt": sg.v2_kt,
             "start_corrected_thrust_lbf": sg.thrust1_lbf, "end_corrected_thrust_lbf": sg.thrust2_lbf}
            for sg in segs]
