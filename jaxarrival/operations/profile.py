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
from jaxarrival.units import FT_TO_M, KT_TO_MS, LBF_TO_N


def procedure_states(cfg, model: Model, procedure: str, per_segment: int = 16):
    """The profile ``procedure`` flown straight out, as node states of the model's frame.

    Returns:
        (NodeStates (M,), the profile's segments (ground roll first, cut at the exit altitude),
        its GroundRoll). The nodes run from lift-off to where the profile reaches the exit's
        altitude.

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
    pts = sample(segs[1:], per_segment)
    s_air = pts["s_ft"] - segs[0].s2_ft
    x = float(roll.x_m[-1]) - s_air * FT_TO_M  # straight out on the course, toward -x
    h = pts["h_ft"] * FT_TO_M
    delta = np.array([air.delta(v) for v in pts["h_ft"]])
    sigma = np.array([air.sigma(v) for v in pts["h_ft"]])
    v_i = pts["v_cas_kt"] * KT_TO_MS
    v_t = v_i / np.sqrt(sigma)
    thrust = pts["thrust_lbf"] * delta * t.engines * LBF_TO_N
    dx, dh = np.diff(x), np.diff(h)
    length = np.hypot(dx, dh)
    dt = np.where(length > 0, length / np.maximum(0.5 * (v_t[1:] + v_t[:-1]), 1e-9), 0.0)
    t_s = np.concatenate([[0.0], np.cumsum(dt)])
    # each node's flight-path angle is its segment's (a joint's zero-length piece: the next one's)
    gamma_seg = np.arctan2(dh, np.abs(dx))
    for i in range(len(gamma_seg) - 2, -1, -1):
        if length[i] == 0.0:
            gamma_seg[i] = gamma_seg[i + 1]
    gamma = np.concatenate([gamma_seg, gamma_seg[-1:]])
    m, g = float(model.aircraft.mass_kg), float(model.atmosphere.g_m_s2)
    lift = m * g * np.cos(gamma)
    qs = 0.5 * float(model.atmosphere.rho0_kg_m3) * v_i**2 * float(model.aircraft.wing_area_m2)
    names = [n.removeprefix("flaps ") for n in model.configuration_names]
    conf = np.array([names.index(segs[1 + i].flap_id) if segs[1 + i].flap_id in names else -1
                     for i in pts["segment"]], np.int32)
    nan = np.full(x.shape, np.nan)
    st = NodeStates(t_s=t_s, x_m=x, y_m=np.zeros_like(x), h_m=h, v_i_ms=v_i, v_t_ms=v_t,
                    gamma_rad=gamma, chi_rad=np.full(x.shape, math.pi), alpha_deg=nan,
                    mu_rad=np.zeros_like(x), thrust_n=thrust, lift_n=lift, drag_n=nan, cl=lift / qs,
                    cd=nan, configuration=conf, flight_time_s=np.float64(t_s[-1]))
    ex, ey = float(model.scenario.x_final_m), float(model.scenario.y_final_m)
    if math.hypot(ex - x[-1], ey) > 1.0:  # then direct to the exit fix, level at its altitude
        leg = level_leg_states(model, x[-1], 0.0, ex, ey, float(h[-1]), float(pts["v_cas_kt"][-1]),
                               t.flaps[segs[-1].flap_id].r, int(conf[-1]), t0_s=float(t_s[-1]))
        st = NodeStates(*(np.concatenate([a, b]) if np.ndim(a) else b for a, b in zip(st, leg)))
    return st, segs, roll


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
    air = Air(float(at.pressure_lapse_per_ft), float(at.pressure_exponent), float(at.temperature_sl_c),
              float(at.temperature_lapse_c_per_ft), float(at.elevation_m) / FT_TO_M)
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

    The profile flies no turn (bank 0, on the runway course) at the thrust of each step's own
    rating (0: on the bound; its cutback is the profile's, not ``operation.cutback_height_ft``);
    its climb gradient is checked against the PANS-OPS gradient up to the exit's altitude (not on
    the level leg to the exit fix) and its lift against the limit of its flap where the flap is
    one of the route's schedule (elsewhere: not checked, -inf).
    """
    ac, co = model.aircraft, model.constraints

    def outside(v, lo, hi):
        return np.maximum(lo - v, v - hi) / (hi - lo)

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
    return Violations(alpha=alpha, thrust=thrust, bank=np.full(conf.shape, -1.0), gamma=gamma,
                      time=np.float64(time), established=np.float64(-1.0))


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
                       observer_tile: int = 16384) -> tuple[TrajectoryReport, tuple]:
    """Evaluate an ANP default departure profile flown straight out, in float64: straight out
    along the runway course up to the exit's altitude, then direct to the exit fix level at that
    altitude (:func:`level_leg_states`), so that it starts and ends where an optimised
    departure does.

    Args:
        cfg: the typed configuration (``operation=departure``); model: its departure model.
        procedure: an ANP profile id of the type (``DEFAULT``, ``ICAO_A``, ``ICAO_B``, ...).
        observers: Observers, a Population or an (N, 3) array.

    Returns:
        (TrajectoryReport with ``control_points_m`` of shape (3, 0): a profile has none; the
        profile's segments).
    """
    st, segs, roll = procedure_states(cfg, model, procedure)
    sel, lmax, fuel_kg, flow, j = route_levels(st, dataclasses.replace(model, roll=roll), observers,
                                               observer_tile)
    viol = procedure_violations(st, model)
    worst = max(float(np.max(np.asarray(v))) for v in viol)
    rep = TrajectoryReport(awakenings=j, flight_time_s=float(st.flight_time_s),
                           feasible=bool(worst <= model.feasibility_tolerance), max_violation=worst,
                           sel_db=sel, lamax_db=lmax, states=st, violations=viol,
                           control_points_m=np.zeros((3, 0)), fuel_kg=fuel_kg, fuel_flow_kg_s=flow)
    return rep, segs



def profile_table(segs) -> list[dict]:
    """A profile's segments as rows for a report (ft, kt, lbf: Doc 29's units)."""
    return [{"step": sg.step, "step_type": sg.step_type, "rating": sg.rating, "flap_id": sg.flap_id,
             "start_distance_ft": sg.s1_ft, "end_distance_ft": sg.s2_ft,
             "start_altitude_ft": sg.h1_ft, "end_altitude_ft": sg.h2_ft,
             "start_cas_kt": sg.v1_kt, "end_cas_kt": sg.v2_kt,
             "start_corrected_thrust_lbf": sg.thrust1_lbf, "end_corrected_thrust_lbf": sg.thrust2_lbf}
            for sg in segs]
