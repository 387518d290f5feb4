"""The departure (``operation=departure``, conf/operation/departure.yaml): brake release, the
take-off ground roll and the climb-out to an exit fix, for any ANP jet (docs/departures.md).

The model is the arrival's, flown the other way: a Bernstein path from lift-off to the exit,
indicated airspeed rising linearly in tau from the lift-off speed to the exit speed, inverse
dynamics for thrust, lift and bank. What is the departure's:

- **the aeroplane** (ANP, ``aircraft=anp``): the take-off weight of a stage length
  (Default_weights), the departure NPD (op mode D), the departure flaps' drag/lift R, and the
  flap schedule by speed of the type's default departure profile flown by Doc 29's procedural
  steps (:mod:`jaxarrival.operations.procedures`): each accelerating step's flap holds from the
  speed it starts at to the speed it ends at; gear up after lift-off is the ANP's steps' own
  flap ids;
- **the lift limits**: C_L,max of a flap with a take-off speed coefficient C is the one that puts
  V_C = C sqrt(W) at ``takeoff_stall_margin`` (1.2, V2 >= 1.2 V_S) times the stall speed; of the
  others, the one that puts the lowest speed the schedule flies it at ``stall_margin`` (1.3);
- **the thrust**: per engine, below ``cutback_height_ft`` (1 500 ft above the field; PANS-OPS
  allows no thrust reduction below 800 ft) between the reduced take-off thrust's floor
  (``takeoff_thrust_floor_fraction``, 75 % of the take-off rating, the least reduced take-off
  thrust AMC 25-13 allows) and ``takeoff_rating`` (MaxTakeoff); above it between the idle floor
  (an arrival's: the type's IdleApproach or the fleet's) and ``climb_rating`` (MaxClimb); Doc 29
  eq. B-1 at each node (B-1 is linear in its coefficients, so a fraction of a rating is a
  rating);
- **the PANS-OPS limits** (conf/constraints/departure.yaml): the climb gradient at least the
  procedure design gradient (3.3 %), the bank limits by height, the runway course below the
  earliest turn height;
- **the ground roll** (:mod:`jaxarrival.operations.takeoff`): from brake release on the runway to
  lift-off, shared by every candidate route, its noise added to each route's.

Geometry: in the paper's frame (no ``scenario.runway``) the aeroplane takes off on the
reciprocal runway over the populated side: brake release ``runway_length_m`` beyond the
threshold, course 180 deg (toward -x), ending at the arrival's start (``scenario.initial``,
10 000 ft, 250 kt). In a runway scenario it takes off from the threshold of the runway end given,
along its heading; the frame is turned round (x along the reverse heading) so that the climb-out
is toward -x as in the paper's frame, and the exit is ``scenario.initial`` (a bearing and
distance or a fix, an altitude, a speed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import jax
import numpy as np

from jaxarrival.config.schemas import OperationBaseCfg
from jaxarrival.errors import InputError, require
from jaxarrival.geo.scenario import check_end_in_box, scenario_end_points
from jaxarrival.model.aircraft import Aircraft, rating_corrected_lbf
from jaxarrival.model.anp import ANP_SOURCE, LB_TO_KG, idle_thrust, npd_tables, openap_names, wing_area
from jaxarrival.model.anp_departure import departure_profile, load_departure_type, stage_weight_lb
from jaxarrival.model.build import (
    Model,
    SearchBox,
    atmosphere_of,
    dose_response_of,
    fuel_model,
    noise_params,
)
from jaxarrival.model.cost import CostOptions
from jaxarrival.model.dynamics import Constraints, Scenario
from jaxarrival.model.fuel import fuel_flow_kg_s
from jaxarrival.model.noise import NoiseOptions
from jaxarrival.operations.procedures import Air, fly_departure, takeoff_roll
from jaxarrival.operations.takeoff import GroundRoll
from jaxarrival.parsing import is_finite_number
from jaxarrival.registry import register_kind
from jaxarrival.units import FT_TO_M, KT_TO_MS, LBF_TO_N


@dataclass
class DepartureCfg(OperationBaseCfg):
    """conf/operation/departure.yaml: a departure of an ANP jet (docs/departures.md)."""

    kind: str = "departure"
    descends: ClassVar[bool] = False
    stage_length: str = "1"               # ANP stage length (1, 2, ..., or M): the take-off weight
    schedule_profile: str = "DEFAULT"     # the ANP departure profile whose steps give the flap schedule
    takeoff_rating: str = "MaxTakeoff"    # the rating in force up to the cutback ...
    climb_rating: str = "MaxClimb"        # ... and above it
    cutback_height_ft: float = 1500.0     # above the field (PANS-OPS: not below 800 ft)
    takeoff_thrust_floor_fraction: float = 0.75  # below the cutback: at least this x the take-off rating
    runway_length_m: float = 3000.0       # paper frame only: brake release this far beyond the threshold
                                          # (the runway; the ground roll must end on it)
    takeoff_stall_margin: float = 1.2     # V_C = C sqrt(W) = this x V_stall (CS-25.107: V2 >= 1.2 V_S)
    stall_margin: float = 1.3             # the lowest scheduled speed of a flap without C = this x V_stall
    roll_pieces: int = 16                 # noise segments of the ground roll (equal times)
    start_of_roll_directivity: bool = True  # Doc 29's directivity behind the start of roll


def check_departure(op, cfg) -> None:
    """Value checks of a departure's settings against the aircraft, constraints and scenario."""
    ac, co = cfg.aircraft, cfg.constraints
    require(ac.kind == "anp", "aircraft", ac.kind, "a departure flies an ANP jet's departure data: "
            "set aircraft=anp aircraft.anp_id=... (e.g. 737800)")
    require(co.departure is not None, "constraints.departure", None,
            "missing: a departure takes constraints=departure (PANS-OPS limits)")
    for key, lo in (("cutback_height_ft", 800.0), ("runway_length_m", 0.0)):
        v = getattr(op, key)
        require(is_finite_number(v) and v >= lo, f"operation.{key}", v, f"must be >= {lo:g}"
                + (" (PANS-OPS: no thrust reduction below 800 ft)" if key == "cutback_height_ft" else ""))
    v = op.takeoff_thrust_floor_fraction
    require(is_finite_number(v) and 0 <= v <= 1, "operation.takeoff_thrust_floor_fraction", v,
            "must be in [0, 1]")
    for key in ("takeoff_stall_margin", "stall_margin"):
        v = getattr(op, key)
        require(is_finite_number(v) and v >= 1.0, f"operation.{key}", v, "must be at least 1")
    require(isinstance(op.roll_pieces, int) and 2 <= op.roll_pieces <= 200, "operation.roll_pieces",
            op.roll_pieces, "must be an integer in [2, 200]")
    dep = co.departure
    tops = [b.below_ft for b in dep.bank_limits]
    require(all(is_finite_number(t) and t > 0 for t in tops) and tops == sorted(set(tops)),
            "constraints.departure.bank_limits", tops, "must be increasing positive heights (below_ft)")
    for i, b in enumerate(dep.bank_limits):
        require(is_finite_number(b.max_deg) and 0 < b.max_deg < 90,
                f"constraints.departure.bank_limits[{i}].max_deg", b.max_deg, "must be in (0, 90)")
    require(is_finite_number(dep.straight_below_ft) and dep.straight_below_ft >= 0,
            "constraints.departure.straight_below_ft", dep.straight_below_ft, "must be >= 0")
    require(is_finite_number(dep.straight_tolerance_deg) and 0 < dep.straight_tolerance_deg < 90,
            "constraints.departure.straight_tolerance_deg", dep.straight_tolerance_deg, "must be in (0, 90)")
    sc = cfg.scenario
    ends = scenario_end_points(sc, reverse_course=True)
    exit_, named = ends.initial, ends.initial.setting
    require(exit_.h_ft > 0, named["h"], getattr(sc.initial, named["h"].rsplit(".", 1)[1]),
            f"puts the exit {exit_.h_ft:.0f} ft above the runway: a departure's exit must be above it")
    box = cfg.parameterization.box
    if ends.frame is not None:
        check_end_in_box("initial", exit_, box, ends.frame, sc.initial, what="exit")
        return
    for ax, val in (("x", exit_.x_m), ("y", exit_.y_m), ("h", exit_.h_ft * FT_TO_M)):
        lo, hi = getattr(box, f"{ax}_min_m"), getattr(box, f"{ax}_max_m")
        require(lo <= val <= hi, named[ax], getattr(sc.initial, named[ax].rsplit(".", 1)[1]),
                f"puts the exit at {ax} = {val:.1f} m in the runway frame, outside the search box "
                f"[{lo}, {hi}] m (widen parameterization.box.{ax}_min_m / {ax}_max_m)")


@dataclass(frozen=True)
class DepartureSetup:
    """What a departure is built from (tables' units): the type, its weight, the schedule."""

    type: object            # jaxarrival.model.anp_departure.DepartureType
    weight_lb: float
    air: Air
    schedule: tuple         # the schedule profile's ProfileSegments (the ground roll first)
    brake_release_x_m: float
    frame: object
    exit: object            # geo.scenario.EndPoint


def departure_setup(cfg) -> DepartureSetup:
    """Read the type, weigh it, fly its schedule profile, place the runway (build time).

    Raises:
        InputError: no departure data, a stage length or rating the type lacks, an exit speed the
            schedule cannot reach, in one line.
    """
    ac, op, at = cfg.aircraft, cfg.operation, cfg.atmosphere
    t = load_departure_type(ac.anp_id)
    for key in ("takeoff_rating", "climb_rating"):
        rating = getattr(op, key)
        if rating not in t.ratings:
            raise InputError(f"operation.{key}: {t.acft_id!r} has no {rating!r} rating in the "
                             f"{ANP_SOURCE} (it has: {', '.join(sorted(t.ratings))})")
    stage = str(op.stage_length)
    steps = departure_profile(t, op.schedule_profile, stage)
    weight = float(ac.mass_kg) / LB_TO_KG if ac.mass_kg is not None else stage_weight_lb(t, stage)
    mtow = t.max_takeoff_weight_lb
    if ac.mass_kg is not None and mtow is not None:
        require(weight <= mtow, "aircraft.mass_kg", ac.mass_kg,
                f"is above the {t.acft_id}'s maximum take-off weight in the {ANP_SOURCE} "
                f"({mtow:.0f} lb, {mtow * LB_TO_KG:.0f} kg)")
    ends = scenario_end_points(cfg.scenario, reverse_course=True)
    frame = ends.frame
    air = Air(float(at.pressure_lapse_per_ft), float(at.pressure_exponent), float(at.temperature_sl_c),
              float(at.temperature_lapse_c_per_ft),
              0.0 if frame is None else float(frame.elevation_m) / FT_TO_M)
    where = f"{t.acft_id} {op.schedule_profile} stage {stage}"
    try:
        schedule = fly_departure(steps, t.flaps, t.ratings, weight, t.engines, air, where=where)
    except InputError as err:
        if ac.mass_kg is None:
            raise
        # the ANP's steps fly at its stage weights: at a mass of the user's they may not fly
        raise InputError(f"aircraft.mass_kg: at {float(ac.mass_kg):g} kg ({weight:.0f} lb), {err}") from None
    brake = float(op.runway_length_m) if frame is None else 0.0
    return DepartureSetup(t, weight, air, schedule, brake, frame, ends.initial)


def flap_schedule(schedule, v_liftoff_kt: float, v_exit_kt: float) -> list[list]:
    """[flap id, lowest CAS, highest CAS] of each flap the route flies, slowest first.

    Each accelerating step's flap holds from its start speed to its end speed (consecutive steps
    of one flap merge); constant-speed climbs add no range. The first range starts at the
    lift-off speed; the ranges above the exit speed are dropped and the last one reaches it.
    """
    groups: list[list] = []
    for sg in schedule[1:]:
        if sg.v2_kt <= sg.v1_kt:
            continue
        if groups and groups[-1][0] == sg.flap_id:
            groups[-1][2] = sg.v2_kt
        else:
            groups.append([sg.flap_id, sg.v1_kt, sg.v2_kt])
    if not groups:  # no acceleration in the profile: the first airborne flap throughout
        groups = [[schedule[1].flap_id if len(schedule) > 1 else schedule[0].flap_id, v_liftoff_kt,
                   v_exit_kt]]
    groups[0][1] = v_liftoff_kt
    groups = [g for i, g in enumerate(groups) if i == 0 or g[1] < v_exit_kt]
    groups[-1][2] = max(groups[-1][2], v_exit_kt)
    return groups


def _cl_max(v_kt: float, mass_kg: float, area: float, rho0: float, g: float, margin: float) -> float:
    v = v_kt * KT_TO_MS
    return margin**2 * 2.0 * mass_kg * g / (rho0 * area * v * v)


def ground_roll(setup: DepartureSetup, op, fuel, pieces: int, rating: str | None = None) -> GroundRoll:
    """The ground roll from brake release to lift-off, cut into ``pieces`` of equal time.

    Its flap is the schedule's first step's (the Takeoff), its thrust ``rating`` (default:
    ``op.takeoff_rating``).

    Raises:
        InputError: a roll longer than the runway: in the paper's frame than
            ``operation.runway_length_m``, at a runway read from a file than the runway ahead of
            its threshold (:attr:`jaxarrival.geo.RunwayFrame.run_ahead_m`).
    """
    t, air = setup.type, setup.air
    take = t.flaps[setup.schedule[0].flap_id]
    coeffs = t.ratings[rating or op.takeoff_rating]
    length_ft, v_lo, _ = takeoff_roll(setup.weight_lb, t.engines, take.b_ft_per_lbf,
                                      take.c_kt_per_sqrt_lbf, coeffs, air)
    roll_m, frame = length_ft * FT_TO_M, setup.frame
    what = (f"the {t.acft_id}'s take-off ground roll is {roll_m:.0f} m (Doc 29's B coefficient at "
            f"{setup.weight_lb:.0f} lb)")
    if frame is None and roll_m > setup.brake_release_x_m:
        # the paper's frame: the runway runs from brake release to the threshold (x = 0), and
        # the aeroplane must lift off on it
        raise InputError(f"operation.runway_length_m: {what}, longer than the runway, got "
                         f"{setup.brake_release_x_m:g}")
    ahead = None if frame is None else frame.run_ahead_m
    if ahead is not None and roll_m > ahead:
        # a runway read from a file with its length: brake release at the threshold
        raise InputError(f"scenario.runway.ident: {what}, longer than the {ahead:.0f} m of "
                         f"{frame.name} ahead of its threshold (length_ft less the displaced "
                         f"threshold in scenario.runway.runways_csv)")
    v_cas = np.linspace(0.0, v_lo, pieces + 1)
    s_ft = length_ft * (v_cas / v_lo) ** 2
    v_t = v_cas / math.sqrt(air.sigma(0.0)) * KT_TO_MS
    fn_delta = np.asarray(rating_corrected_lbf(coeffs, v_cas, air.elevation_ft, air.temperature_c(0.0)),
                          np.float64)
    thrust = fn_delta * air.delta(0.0) * t.engines * LBF_TO_N
    accel = v_t[-1] ** 2 / (2.0 * length_ft * FT_TO_M)
    t_s = v_t / accel
    fuel_kg = None
    if fuel is not None:
        with jax.enable_x64(True):
            flow = np.asarray(fuel_flow_kg_s(thrust, jax.tree.map(lambda a: np.float64(a), fuel)))
        fuel_kg = float(np.sum(0.5 * (flow[1:] + flow[:-1]) * np.diff(t_s)))
    x = setup.brake_release_x_m - s_ft * FT_TO_M
    return GroundRoll(x_m=x, y_m=np.zeros_like(x), v_t_ms=v_t, thrust_n=thrust,
                      thrust_per_engine_lbf=0.5 * (fn_delta[1:] + fn_delta[:-1]), t_s=t_s,
                      course_rad=math.pi, length_m=float(length_ft * FT_TO_M),
                      liftoff_cas_kt=float(v_lo), fuel_kg=fuel_kg,
                      directivity=bool(op.start_of_roll_directivity))


def build_departure_model(cfg) -> Model:
    """A departure's SI model (docs/departures.md) from a validated configuration.

    Raises:
        InputError: a type without departure data, a stage length or rating it lacks, an exit
            speed not above the lift-off speed, in one line naming the setting.
    """
    ac, op, at, co = cfg.aircraft, cfg.operation, cfg.atmosphere, cfg.constraints
    nz, dr, box = cfg.noise, cfg.dose_response, cfg.parameterization.box
    setup = departure_setup(cfg)
    t, exit_, frame = setup.type, setup.exit, setup.frame
    op_type, op_engine = openap_names(ac, t.acft_id)
    fuel, fuel_note = fuel_model(ac, op_type, op_engine, t.acft_id)
    roll = ground_roll(setup, op, fuel, int(op.roll_pieces))
    v_lo, v_exit = roll.liftoff_cas_kt, float(exit_.v_kt)
    if not v_exit > v_lo:
        raise InputError(f"scenario.initial.v_kt: the exit speed {v_exit:g} kt must be above the "
                         f"lift-off speed {v_lo:.1f} kt of {t.acft_id} at {setup.weight_lb:.0f} lb")
    mass = setup.weight_lb * LB_TO_KG
    area, area_src = wing_area(ac, t.acft_id, op_type)
    rho0, g = float(at.rho0_kg_m3), float(at.g_m_s2)
    confs = []
    for fid, lo, hi in reversed(flap_schedule(setup.schedule, v_lo, v_exit)):  # fastest first
        fl = t.flaps[fid]
        if fl.c_kt_per_sqrt_lbf is not None:
            cl_max = _cl_max(fl.c_kt_per_sqrt_lbf * math.sqrt(setup.weight_lb), mass, area, rho0, g,
                             float(op.takeoff_stall_margin))
            lift_src = "ANP C (take-off speed)"
        else:
            cl_max = _cl_max(lo, mass, area, rho0, g, float(op.stall_margin))
            lift_src = f"{op.schedule_profile} steps' lowest speed"
        confs.append(dict(name=f"flaps {fid}", flap_id=fid, v_max_kt=hi, v_min_kt=lo, r=fl.r,
                          cl_max=cl_max, drag="ANP R", lift_limit=lift_src))
    n = len(confs)
    idle, idle_src = idle_thrust(ac, t, float(at.temperature_sl_c), float(at.temperature_lapse_c_per_ft))
    takeoff = np.array(t.ratings[op.takeoff_rating], np.float64)
    aircraft = Aircraft(
        mass_kg=mass, wing_area_m2=area, engines=float(t.engines),
        thrust_per_engine_min_n=float(ac.idle_thrust_per_engine_lbf) * LBF_TO_N,
        thrust_per_engine_max_n=float(t.ratings[op.takeoff_rating][0]) * LBF_TO_N,
        v_min_ms=np.array([c["v_min_kt"] for c in confs]) * KT_TO_MS,
        cl_slope_per_deg=np.ones(n), cl_offset=np.full(n, -2.0), alpha_min_deg=np.zeros(n),
        alpha_max_deg=np.array([c["cl_max"] for c in confs]),
        cd=np.array([[0.0, c["r"], 0.0] for c in confs]),
        thrust_max_coeffs=takeoff,
        thrust_idle_coeffs=None if idle is None else np.array(idle, np.float64),
        thrust_takeoff_floor_coeffs=float(op.takeoff_thrust_floor_fraction) * takeoff,
        thrust_climb_coeffs=np.array(t.ratings[op.climb_rating], np.float64),
        cutback_h_m=float(op.cutback_height_ft) * FT_TO_M,
    )
    x_lo = float(roll.x_m[-1])
    scenario = Scenario(x_initial_m=x_lo, y_initial_m=0.0, h_initial_m=0.0, v_initial_ms=v_lo * KT_TO_MS,
                        x_final_m=float(exit_.x_m), y_final_m=float(exit_.y_m),
                        h_final_m=float(exit_.h_ft) * FT_TO_M, v_final_ms=v_exit * KT_TO_MS)
    dep = co.departure
    t_max = co.flight_time_max_s
    constraints = Constraints(
        bank_max_rad=math.radians(co.bank_max_deg), gamma_min_rad=math.radians(co.gamma_min_deg),
        gamma_max_rad=math.radians(co.gamma_max_deg),
        flight_time_max_s=math.inf if t_max is None else float(t_max),
        bank_band_top_m=tuple(float(b.below_ft) * FT_TO_M for b in dep.bank_limits),
        bank_band_max_rad=tuple(math.radians(b.max_deg) for b in dep.bank_limits),
        course_rad=math.pi, straight_below_m=float(dep.straight_below_ft) * FT_TO_M,
        straight_heading_max_rad=math.radians(dep.straight_tolerance_deg))
    npd = npd_tables(t.npd_id, "D")
    sources = {"anp": ANP_SOURCE, "anp_id": t.acft_id, "npd_id": t.npd_id, "npd_op_mode": "D",
               "openap_type": op_type, "openap_engine": op_engine, "wing_area": area_src,
               "mass": ("aircraft.mass_kg" if ac.mass_kg is not None
                        else f"ANP Default_weights stage {op.stage_length}"),
               "takeoff_thrust": f"ANP {op.takeoff_rating}", "climb_thrust": f"ANP {op.climb_rating}",
               "takeoff_thrust_floor": f"{op.takeoff_thrust_floor_fraction:g} x ANP {op.takeoff_rating}",
               **idle_src}
    info = [("name", ac.name or f"{t.description} (ANP {t.acft_id})"), ("kind", "anp"),
            ("npd_thrust", ac.npd_thrust), ("mass_kg", mass), ("wing_area_m2", area),
            ("configurations", [{k: c[k] for k in ("name", "v_max_kt", "v_min_kt", "cl_max", "drag",
                                                   "lift_limit")} | {"cd": [0.0, c["r"], 0.0]}
                                for c in confs])] + sorted(sources.items())
    op_info = [("operation", "departure"), ("stage_length", str(op.stage_length)),
               ("takeoff_weight_kg", mass), ("schedule_profile", op.schedule_profile),
               ("brake_release_x_m", setup.brake_release_x_m), ("ground_roll_m", roll.length_m),
               ("liftoff_cas_kt", v_lo), ("ground_roll_fuel_kg", roll.fuel_kg),
               ("ground_roll_time_s", float(roll.t_s[-1])),
               ("cutback_height_ft", float(op.cutback_height_ft)),
               ("takeoff_thrust_floor_fraction", float(op.takeoff_thrust_floor_fraction)),
               ("start_of_roll_directivity", bool(op.start_of_roll_directivity))]
    return Model(
        aircraft=aircraft, atmosphere=atmosphere_of(at, frame), scenario=scenario,
        constraints=constraints, noise=noise_params(nz, npd), dose=dose_response_of(dr),
        noise_options=NoiseOptions(model=nz.model, scaled_distance=nz.scaled_distance),
        cost_options=CostOptions(dose_response=dr.kind, indoor_reduction_db=float(nz.indoor_reduction_db)),
        box=SearchBox(lo=np.array([box.x_min_m, box.y_min_m, box.h_min_m], dtype=np.float64),
                      hi=np.array([box.x_max_m, box.y_max_m, box.h_max_m], dtype=np.float64)),
        v_min_kt=tuple(c["v_min_kt"] for c in confs), configuration_names=tuple(c["name"] for c in confs),
        v_initial_kt=v_lo, v_final_kt=v_exit, feasibility_tolerance=float(co.feasibility_tolerance),
        npd_thrust=str(ac.npd_thrust), has_alpha=False, fuel=fuel, fuel_note=fuel_note,
        aircraft_info=tuple(info), frame=frame, operation="departure", roll=roll,
        operation_info=tuple(op_info))


register_kind("operation", "departure", DepartureCfg, check=check_departure, build=build_departure_model)

