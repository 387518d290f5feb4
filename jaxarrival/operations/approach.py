"""An ANP default approach profile flown to an arrival's final point (docs/ANP_MODEL.md section 8).

ECAC Doc 29 vol. 2 appendix B builds an approach profile from its procedural steps backwards
from the runway: the last descent crosses the threshold at the threshold crossing height
(``operation.threshold_crossing_height_ft``, 50 ft) at the landing speed V = D sqrt(W) of the
landing flap, and each airborne step, taken from the runway outwards, adds the segment that
ends where the step after it begins:

- **Descend**, **Descend-Decel**: from the step's start altitude and calibrated airspeed down
  its descent angle; the corrected net thrust per engine from the balance of forces along the
  path, F_n/delta = (W/delta) / N (R cos(gamma) + sin(gamma) + a/g), gamma < 0 the flight-path
  angle, a = (V_T2^2 - V_T1^2) / (2 L) the mean acceleration over the path length L;
- **Descend-Idle**: the same path at the idle rating's thrust;
- **Level**, **Level-Decel**: level over the step's distance, F_n/delta from the same balance
  (gamma = 0; a = 0 at constant speed: R W / delta / N);
- **Level-Idle**: level over its distance at idle thrust, the speed falling to the next step's;

in Doc 29's units (ft, kt, lbf, lb), still air, the ISA of the model's atmosphere, W the
arrival's weight (``aircraft=anp``'s mass), delta at each segment's mean altitude and the idle
thrust (the model's own idle rating: :func:`jaxarrival.model.anp.idle_thrust`) at its mean
speed and altitude. Altitude, CAS and thrust are linear in distance between a segment's ends.

The arrival flies from its initial point to its final point (the glide-slope intercept), as an
optimised one: the profile is placed by distance before the threshold along the ground track
(the straight line between the end points, or given fly-by waypoints, then the final approach
course to the threshold) and cut at the final point. The ANP profiles begin at 6 000 ft or
below, the paper's arrivals at 10 000 ft: above the profile's first point the arrival descends
at idle from its initial point on the first step's descent angle, speed linear to the first
step's, after flying level at its initial altitude and speed (thrust = drag) for what the track
has to spare; where the track is shorter than that descent needs it descends straight from the
initial point to the profile's first point (steeper, checked against the flight-path-angle
limits). A track shorter than the profile itself is refused.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from jaxarrival.errors import InputError
from jaxarrival.model.aircraft import rating_corrected_lbf
from jaxarrival.model.anp import LB_TO_KG
from jaxarrival.operations.procedures import G_FT_S2, KT_TO_FT_S, Air, ProfileSegment
from jaxarrival.units import FT_TO_M, KT_TO_MS, LBF_TO_N

AIRBORNE = ("Descend", "Descend-Decel", "Descend-Idle", "Level", "Level-Decel", "Level-Idle")


@dataclass(frozen=True)
class ApproachRow:
    """One row of Default_approach_procedural_steps (the table's units)."""

    number: int
    step_type: str
    flap_id: str
    start_altitude_ft: float | None
    start_cas_kt: float | None
    descent_angle_deg: float | None
    distance_ft: float | None


def _num(text) -> float | None:
    text = (text or "").strip()
    return float(text) if text else None


def approach_profiles(acft_id: str) -> dict:
    """{profile id: its rows in step order} of an ANP type's approach procedural steps."""
    from jaxarrival.model.anp import read_table
    out: dict = {}
    for r in read_table("Default_approach_procedural_steps"):
        if r["ACFT_ID"] != acft_id:
            continue
        out.setdefault(r["Profile_ID"].strip(), []).append(ApproachRow(
            number=int(r["Step Number"]), step_type=r["Step Type"].strip(), flap_id=r["Flap_ID"].strip(),
            start_altitude_ft=_num(r["Start Altitude(ft)"]), start_cas_kt=_num(r["Start CAS (kt)"]),
            descent_angle_deg=_num(r["Descent Angle (deg)"]), distance_ft=_num(r["Distance (ft)"])))
    return {k: sorted(v, key=lambda s: s.number) for k, v in out.items()}


def approach_rows(acft_id: str, profile: str) -> list[ApproachRow]:
    """The airborne steps (before Land) of ``profile`` of ``acft_id``, checked.

    Raises:
        InputError: a profile the type does not have (naming those it has), a step without the
            numbers its kind needs.
    """
    profiles = approach_profiles(acft_id)
    if profile not in profiles:
        raise InputError(f"procedure: {acft_id!r} has no approach profile {profile!r} "
                         f"(it has {', '.join(sorted(profiles)) or 'none'})")
    rows = []
    for s in profiles[profile]:
        if s.step_type == "Land":
            break
        where = f"procedure: {acft_id} {profile} step {s.number} ({s.step_type})"
        if s.step_type not in AIRBORNE:
            raise InputError(f"{where}: not an approach step this model flies ({', '.join(AIRBORNE)})")
        if s.start_cas_kt is None or s.start_altitude_ft is None:
            raise InputError(f"{where}: the table gives no start altitude or CAS")
        if s.step_type.startswith("Descend") and not (s.descent_angle_deg and s.descent_angle_deg > 0):
            raise InputError(f"{where}: the table gives no descent angle")
        if s.step_type.startswith("Level") and not (s.distance_ft and s.distance_ft > 0):
            raise InputError(f"{where}: the table gives no distance")
        rows.append(s)
    if not rows or not rows[-1].step_type.startswith("Descend"):
        raise InputError(f"procedure: {acft_id} {profile}: its last airborne step must descend to the runway")
    return rows


def _balance(weight_lb, engines, r, gamma, v1_kt, v2_kt, length_ft, delta) -> float:
    """F_n/delta per engine of the balance of forces along a segment (lbf)."""
    a = ((v2_kt * KT_TO_FT_S) ** 2 - (v1_kt * KT_TO_FT_S) ** 2) / (2.0 * length_ft) if length_ft > 0 else 0.0
    return weight_lb / delta / engines * (r * math.cos(gamma) + math.sin(gamma) + a / G_FT_S2)


def fly_approach(rows, flaps: dict, idle, weight_lb: float, engines: int, air: Air,
                 threshold_ft: float, land_flap: str, where: str) -> list[ProfileSegment]:
    """The approach profile's segments in flying order, from the first step's start to the
    threshold; ``s1_ft``/``s2_ft`` are distances before the threshold (s1 > s2).

    Args:
        rows: :func:`approach_rows`; flaps: flap id -> (D, R) of the approach rows.
        idle: (v_kt, h_ft) -> F_n/delta per engine of the idle rating, lbf.
        threshold_ft: the threshold crossing height; land_flap: the landing flap (its D).
    """
    d_coeff = flaps.get(land_flap, (None, None))[0]
    if d_coeff is None:
        raise InputError(f"{where}: the landing flap {land_flap!r} has no landing speed coefficient D")
    segs = []
    d, h, v = 0.0, float(threshold_ft), d_coeff * math.sqrt(weight_lb)
    for s in reversed(rows):
        if s.step_type.startswith("Descend") and s.start_altitude_ft <= h:
            if not segs:
                continue  # a step from the threshold down to touchdown: beyond the threshold
            raise InputError(f"{where}: step {s.number} starts at {s.start_altitude_ft:g} ft, "
                             f"not above the {h:.0f} ft it descends to")
        r = flaps.get(s.flap_id, (None, None))[1]
        if s.step_type.startswith("Descend"):
            gamma = -math.radians(s.descent_angle_deg)
            d1 = d + (s.start_altitude_ft - h) / math.tan(-gamma)
        else:
            gamma = 0.0
            d1 = d + s.distance_ft
        h1, v1 = float(s.start_altitude_ft), float(s.start_cas_kt)
        h_mid = 0.5 * (h1 + h)
        if s.step_type.endswith("Idle"):
            thrust, rating = float(idle(0.5 * (v1 + v), h_mid)), "Idle"
        else:
            if r is None:
                raise InputError(f"{where}: step {s.number} ({s.step_type}) needs the drag/lift ratio "
                                 f"R of its flap {s.flap_id!r}, which the ANP does not give")
            length = math.hypot(d1 - d, h1 - h)
            thrust = _balance(weight_lb, engines, r, gamma, air.tas_kt(v1, h1), air.tas_kt(v, h),
                              length, air.delta(h_mid))
            rating = "force balance"
        segs.append(ProfileSegment(step=s.number, step_type=s.step_type, rating=rating, flap_id=s.flap_id,
                                   s1_ft=d1, s2_ft=d, h1_ft=h1, h2_ft=h, v1_kt=v1, v2_kt=v,
                                   thrust1_lbf=thrust, thrust2_lbf=thrust))
        d, h, v = d1, h1, v1
    return segs[::-1]


def entry_segments(segs, d_entry_ft, h_entry_ft, v_entry_kt, r_level, idle, weight_lb, engines,
                   air: Air, where: str) -> list[ProfileSegment]:
    """From the initial point to the profile's first point (see the module): level at the
    initial altitude and speed for what the track spares, then an idle descent on the first
    step's angle; or one straight idle descent where the track is too short for that angle."""
    top = segs[0]
    if h_entry_ft < top.h1_ft - 1.0:
        raise InputError(f"{where}: the arrival begins at {h_entry_ft:.0f} ft, below the profile's "
                         f"first point at {top.h1_ft:.0f} ft")
    if d_entry_ft < top.s1_ft - 1.0:
        raise InputError(f"{where}: the ground track from the initial point to the threshold is "
                         f"{d_entry_ft * FT_TO_M / 1000:.1f} km, the profile alone needs "
                         f"{top.s1_ft * FT_TO_M / 1000:.1f} km from its first point at "
                         f"{top.h1_ft:.0f} ft: give a longer track (track=) or an initial point farther out")
    angle = math.atan2(top.h1_ft - top.h2_ft, top.s1_ft - top.s2_ft) if top.h1_ft > top.h2_ft else math.radians(3.0)
    out = []
    d_descent = (h_entry_ft - top.h1_ft) / math.tan(angle)
    d0 = top.s1_ft + d_descent
    if d_entry_ft > d0 + 1.0:  # level first, at the initial altitude and speed (thrust = drag)
        thrust = weight_lb / air.delta(h_entry_ft) / engines * r_level
        out.append(ProfileSegment(step=0, step_type="Level (initial)", rating="drag", flap_id=top.flap_id,
                                  s1_ft=d_entry_ft, s2_ft=d0, h1_ft=h_entry_ft, h2_ft=h_entry_ft,
                                  v1_kt=v_entry_kt, v2_kt=v_entry_kt, thrust1_lbf=thrust, thrust2_lbf=thrust))
    else:
        d0 = d_entry_ft
    if h_entry_ft > top.h1_ft + 1e-6:
        thrust = float(idle(0.5 * (v_entry_kt + top.v1_kt), 0.5 * (h_entry_ft + top.h1_ft)))
        out.append(ProfileSegment(step=0, step_type="Descend-Idle (initial)", rating="Idle", flap_id=top.flap_id,
                                  s1_ft=d0, s2_ft=top.s1_ft, h1_ft=h_entry_ft, h2_ft=top.h1_ft,
                                  v1_kt=v_entry_kt, v2_kt=top.v1_kt, thrust1_lbf=thrust, thrust2_lbf=thrust))
    return out + list(segs)


def cut_at(segs, d_ft: float) -> list[ProfileSegment]:
    """The segments flown down to distance ``d_ft`` before the threshold (the last one cut there,
    linearly in distance)."""
    out = []
    for sg in segs:
        if sg.s2_ft >= d_ft:
            out.append(sg)
            continue
        if sg.s1_ft > d_ft:
            u = (sg.s1_ft - d_ft) / (sg.s1_ft - sg.s2_ft)
            out.append(dataclasses.replace(sg, s2_ft=d_ft, h2_ft=sg.h1_ft + u * (sg.h2_ft - sg.h1_ft),
                                           v2_kt=sg.v1_kt + u * (sg.v2_kt - sg.v1_kt),
                                           thrust2_lbf=sg.thrust1_lbf + u * (sg.thrust2_lbf - sg.thrust1_lbf)))
        break
    return out


def idle_function(model, air: Air):
    """(v_kt, h_ft) -> the idle F_n/delta per engine the model's ANP arrival uses (its idle
    rating's eq. B-1, or its constant floor divided by delta)."""
    coeffs = model.aircraft.thrust_idle_coeffs
    if coeffs is not None:
        c = np.asarray(coeffs, float)
        return lambda v, h: float(rating_corrected_lbf(c, v, h + air.elevation_ft, air.temperature_c(h)))
    floor = float(model.aircraft.thrust_per_engine_min_n) / LBF_TO_N
    return lambda v, h: floor / air.delta(h)


def approach_states(cfg, model, procedure: str, per_segment: int = 16, track=None):
    """An ANP approach profile flown from the arrival's initial point to its final point, as
    node states of the model's frame.

    Args:
        cfg: the typed configuration (an arrival of ``aircraft=anp``); model: its model.
        procedure: an approach profile id of the type (``DEFAULT``, ...).
        track: a :class:`jaxarrival.operations.track.GroundTrack` of fly-by waypoints between the
            end points (None: the straight line); the final point ends it.

    Returns:
        (NodeStates, the profile's segments flown (initial ones first, cut at the final point),
        the track flown with every turn's radius).
    """
    from jaxarrival.model.anp import load_type
    from jaxarrival.model.dynamics import NodeStates
    from jaxarrival.operations.procedures import sample
    from jaxarrival.operations.profile import airspeeds, along_track, arc_distances_m, kinematics, track_radii
    from jaxarrival.operations.track import GroundTrack

    if getattr(cfg.aircraft, "kind", "table") != "anp":
        raise InputError("procedure: an approach profile flies an ANP jet's procedural steps; it "
                         "needs aircraft=anp (aircraft.anp_id=...)")
    t = load_type(str(cfg.aircraft.anp_id))
    where = f"procedure: {t.acft_id} {procedure}"
    rows = approach_rows(t.acft_id, procedure)
    at = model.atmosphere
    air = Air.of(at)
    flaps = {k: (f.d_kt_per_sqrt_lb, f.r) for k, f in t.flaps.items()}
    land = next((s.flap_id for s in approach_profiles(t.acft_id)[procedure] if s.step_type == "Land"),
                rows[-1].flap_id)
    weight_lb = float(model.aircraft.mass_kg) / LB_TO_KG
    idle = idle_function(model, air)
    segs = fly_approach(rows, flaps, idle, weight_lb, t.engines, air,
                        float(cfg.operation.threshold_crossing_height_ft), land or rows[-1].flap_id, where)
    sc = model.scenario
    start = np.array([float(sc.x_initial_m), float(sc.y_initial_m)])
    end = np.array([float(sc.x_final_m), float(sc.y_final_m)])
    pts = np.zeros((0, 2)) if track is None else np.asarray(track.points_m, float)
    radii = np.zeros(0) if track is None else np.concatenate([track.radii_m, [track.last_radius_m]])
    if pts.shape[0] and np.hypot(*(pts[-1] - end)) < 1.0:  # the final point given as the last waypoint
        pts = pts[:-1]
    radii = radii[:pts.shape[0]]
    flown = GroundTrack(np.vstack([pts, end]), radii, "the straight line" if track is None else track.source)
    d_final = float(np.hypot(*end)) / FT_TO_M
    h_entry, v_entry = float(sc.h_initial_m) / FT_TO_M, float(sc.v_initial_ms) / KT_TO_MS
    r_level = flaps.get(rows[0].flap_id, (None, None))[1]
    if r_level is None:  # the first step's flap has no R: the cleanest approach flap's
        r_level = min(r for _, r in flaps.values() if r is not None)
    g = float(at.g_m_s2)

    def place(tr):
        from jaxarrival.procedure.legs import make_path
        path = make_path(start, np.asarray(tr.points_m)[:-1], np.asarray(tr.points_m)[-1],
                         np.asarray(tr.radii_m, float))
        return path.total_length_m / FT_TO_M + d_final

    def profile(tr):  # the segments flown from the initial point along ``tr`` to the final point
        return cut_at(entry_segments(segs, place(tr), h_entry, v_entry, r_level, idle, weight_lb,
                                     t.engines, air, where), d_final)

    def nodes(all_segs, extra=None):
        p = sample(all_segs, per_segment, extra_ft=extra)
        return (p, *airspeeds(p, air))

    # the turns' radii from the profile placed along the polyline (1 m turns where none is
    # given), then the profile placed along the track with those radii and flown
    trial = flown._replace(radii_m=np.where(np.isfinite(flown.radii_m), flown.radii_m, 1.0))
    all_segs = profile(trial)
    p, v_i, v_t = nodes(all_segs)
    d_entry = all_segs[0].s1_ft
    s_m = (d_entry - p["s_ft"]) * FT_TO_M
    flown = track_radii(flown, start, s_m, p["h_ft"] * FT_TO_M, v_t, model.constraints, g)
    all_segs = profile(flown)
    d_entry = all_segs[0].s1_ft
    extra = d_entry - arc_distances_m(flown, start, 16) / FT_TO_M
    p, v_i, v_t = nodes(all_segs, extra)
    s_m = (d_entry - p["s_ft"]) * FT_TO_M
    x, y, chi, kappa = along_track(flown, start, s_m)
    h = p["h_ft"] * FT_TO_M
    delta = np.array([air.delta(v) for v in p["h_ft"]])
    thrust = p["thrust_lbf"] * delta * t.engines * LBF_TO_N
    t_s, gamma, mu, lift = kinematics(np.diff(s_m), h, v_t, kappa, float(model.aircraft.mass_kg), g)
    qs = 0.5 * float(at.rho0_kg_m3) * v_i**2 * float(model.aircraft.wing_area_m2)
    names = [n.removeprefix("flaps ") for n in model.configuration_names]
    conf = np.array([names.index(all_segs[i].flap_id) if all_segs[i].flap_id in names else -1
                     for i in p["segment"]], np.int32)
    nan = np.full(x.shape, np.nan)
    st = NodeStates(t_s=t_s, x_m=x, y_m=y, h_m=h, v_i_ms=v_i, v_t_ms=v_t, gamma_rad=gamma, chi_rad=chi,
                    alpha_deg=nan, mu_rad=mu, thrust_n=thrust, lift_n=lift, drag_n=nan, cl=lift / qs,
                    cd=nan, configuration=conf, flight_time_s=np.float64(t_s[-1]))
    on_rating = np.array([all_segs[i].rating != "force balance" for i in p["segment"]])
    return st, tuple(all_segs), flown, on_rating


def approach_violations(st, model, on_rating):
    """The arrival's constraints at an approach profile's nodes (signed, normalised, as a
    route's): the bank against the bank limit, the flight-path angle within the arrival's
    limits, the lift within its flap's limit (where the flap is one of the route's schedule), the
    thrust within the aircraft's ratings, the flight time, the end established where the
    configuration asks for it. ``on_rating`` (K,): the nodes whose thrust is a rating's (idle,
    or drag on the initial level), on their bound by construction (Doc 29 holds a step's idle
    thrust at its mean speed and altitude); the others' balance-of-forces thrust is checked
    against the model's idle and maximum ratings at each node."""
    from jaxarrival.model.dynamics import Violations
    from jaxarrival.operations.track import bank_limit_rad
    from jaxarrival.operations.profile import outside
    ac, co = model.aircraft, model.constraints
    conf = np.asarray(st.configuration)
    h = np.asarray(st.h_m)
    cl_max = np.where(conf >= 0, np.asarray(ac.alpha_max_deg)[np.maximum(conf, 0)], np.nan)
    alpha = np.where(conf >= 0, outside(np.asarray(st.cl), 0.0, cl_max), -np.inf)
    import jax
    from jaxarrival.model.dynamics import NodeStates, thrust_limits_per_engine_n
    with jax.enable_x64(True):
        lo, hi = thrust_limits_per_engine_n(NodeStates(*(np.asarray(a) for a in st)), ac, model.atmosphere)
    lo, hi = np.broadcast_to(np.asarray(lo, float), h.shape), np.broadcast_to(np.asarray(hi, float), h.shape)
    thrust = np.where(on_rating, 0.0, outside(np.asarray(st.thrust_n) / float(ac.engines), lo, hi))
    bank_max = bank_limit_rad(h, co)
    bank = (np.abs(np.asarray(st.mu_rad)) - bank_max) / bank_max
    gamma = outside(np.asarray(st.gamma_rad), float(co.gamma_min_rad), float(co.gamma_max_rad))
    time = (float(st.flight_time_s) - co.flight_time_max_s) / co.flight_time_max_s \
        if math.isfinite(float(co.flight_time_max_s)) else -math.inf
    established = -math.inf
    if math.isfinite(float(co.established_heading_max_rad)):
        heading = (abs(float(np.asarray(st.chi_rad)[-1])) - co.established_heading_max_rad) / co.established_heading_max_rad
        g_end = float(outside(np.asarray(st.gamma_rad)[-1], co.established_gamma_min_rad, co.established_gamma_max_rad))
        established = max(heading, g_end)
    return Violations(alpha=alpha, thrust=thrust, bank=bank, gamma=gamma, time=np.float64(time),
                      established=np.float64(established))


def evaluate_approach(cfg, model, procedure: str, observers, observer_tile: int = 16384,
                      track=None):
    """Evaluate an ANP approach profile flown from the arrival's initial point to its final one
    (:func:`approach_states`) in float64 by the same noise, dose-response, fuel and constraint
    model as an optimised arrival.

    Returns:
        (TrajectoryReport with ``control_points_m`` of shape (3, 0), the profile's segments, the
        track flown).
    """
    from jaxarrival.evaluate.single import TrajectoryReport
    from jaxarrival.operations.profile import route_levels
    st, segs, flown, on_rating = approach_states(cfg, model, procedure, track=track)
    sel, lmax, fuel_kg, flow, j = route_levels(st, model, observers, observer_tile)
    viol = approach_violations(st, model, on_rating)
    worst = max(float(np.max(np.asarray(v))) for v in viol)
    rep = TrajectoryReport(awakenings=j, flight_time_s=float(st.flight_time_s),
                           feasible=bool(worst <= model.feasibility_tolerance), max_violation=worst,
                           sel_db=sel, lamax_db=lmax, states=st, violations=viol,
                           control_points_m=np.zeros((3, 0)), fuel_kg=fuel_kg, fuel_flow_kg_s=flow)
    return rep, segs, flown
