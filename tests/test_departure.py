"""Departures (operation=departure): the ANP departure tables, Doc 29's procedural steps against
hand computation, the departure model's limits, the ground roll's noise, the CLIs end to end."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import jax.numpy as jnp
import numpy as np
import pytest

from helpers import run_main, write_small_grid
from jaxarrival.config import load_config
from jaxarrival.errors import InputError
from jaxarrival.evaluate import as_observers, evaluate_trajectory, make_batch_evaluator
from jaxarrival.model import build_model
from jaxarrival.model.anp_departure import departure_profile, load_departure_type, stage_weight_lb
from jaxarrival.model.dynamics import NodeStates, thrust_limits_per_engine_n, violations
from jaxarrival.operations.procedures import Air, cut_at_altitude, fly_departure, sample, takeoff_roll
from jaxarrival.operations.takeoff import sor_directivity_db

AIR = Air(6.8756e-6, 5.2559, 15.0, 0.0019812)
DEP = ["operation=departure", "aircraft=anp", "aircraft.anp_id=737800"]


@pytest.fixture(scope="module")
def b738():
    return load_departure_type("737800")


@pytest.fixture(scope="module")
def dep_model():
    cfg, _ = load_config("config", DEP + ["population=case1", "parameterization.order=4",
                                          "parameterization.nodes=41"])
    return cfg, build_model(cfg)


# ------------------------------------------------------------------------------------------
# ANP tables


def test_departure_tables_of_the_737800(b738):
    assert b738.profile_ids() == ["DEFAULT", "ICAO_A", "ICAO_B"]
    assert b738.stages("ICAO_A") == ["1", "2", "3", "4", "5", "6"]
    assert stage_weight_lb(b738, "1") == 133300.0
    take = b738.flaps["T_05"]
    assert (take.b_ft_per_lbf, take.c_kt_per_sqrt_lbf, take.r) == (0.009633, 0.435043, 0.0737)
    steps = departure_profile(b738, "ICAO_A", "1")
    assert [s.step_type for s in steps[:4]] == ["Takeoff", "Climb", "Climb", "Accelerate"]
    assert steps[1].end_altitude_ft == 1500.0 and steps[2].rating == "MaxClimb"
    assert steps[3].rate_of_climb_fpm == 1449.4 and steps[3].end_cas_kt == 177.2


@pytest.mark.parametrize("call, match", [
    (lambda t: departure_profile(t, "ICAO_C", "1", setting="procedure"),
     r"^procedure: '737800' has no departure profile 'ICAO_C' .* \(it has: DEFAULT, ICAO_A, ICAO_B\)$"),
    (lambda t: departure_profile(t, "ICAO_A", "9"), r"^operation.stage_length: .*1, 2, 3, 4, 5, 6.*got '9'$"),
    (lambda t: stage_weight_lb(t, "M"), r"^operation.stage_length: .*got 'M'$"),
])
def test_bad_profile_or_stage_is_one_line(b738, call, match):
    with pytest.raises(InputError, match=match):
        call(b738)


@pytest.mark.parametrize("acft, match", [("707", "has no default departure profiles"),
                                         ("CNA172", "piston type"), ("B738", "is not in the")])
def test_types_without_departure_data(acft, match):
    with pytest.raises(InputError, match=match):
        load_departure_type(acft)


# ------------------------------------------------------------------------------------------
# Doc 29 appendix B by hand (737-800, stage 1: W = 133 300 lb, flaps T_05, MaxTakeoff)


def test_takeoff_roll_by_hand(b738):
    w, n = 133300.0, 2
    v_c = 0.435043 * math.sqrt(w)                      # V_C = C sqrt(W)
    fn = 26089.1 - 29.10981 * v_c / math.sqrt(2.0)     # eq. B-1 at V_C/sqrt(2), sea level, ISA
    s8 = 0.009633 * 1.0 * w**2 / (n * fn)              # theta = delta = 1 at sea level
    s0 = s8 * v_c**2 / (v_c - 8.0) ** 2                # from the 8 kt headwind to still air
    length, v, thrust = takeoff_roll(w, n, 0.009633, 0.435043, b738.ratings["MaxTakeoff"], AIR)
    assert v == pytest.approx(158.8354, abs=1e-4)
    assert thrust == pytest.approx(fn, rel=1e-12)
    assert length == pytest.approx(s0, rel=1e-12)
    assert length == pytest.approx(4158.8, abs=0.1)
    # into the reference 8 kt headwind the roll is B's own
    assert takeoff_roll(w, n, 0.009633, 0.435043, b738.ratings["MaxTakeoff"], AIR, 8.0)[0] == \
        pytest.approx(s8, rel=1e-12)


def test_constant_speed_climb_by_hand(b738):
    steps = departure_profile(b738, "ICAO_A", "1")
    segs = fly_departure(steps, b738.flaps, b738.ratings, 133300.0, 2, AIR)
    climb = segs[1]  # 0 -> 1500 ft at V_C, MaxTakeoff, flaps T_05 (R = 0.0737)
    v = climb.v1_kt
    e, f, ga = 26089.1, -29.10981, 0.143559

    def b1(h):  # eq. B-1 with T = 15 - 0.0019812 h (H = 0 for this rating)
        return e + f * v + ga * h

    def delta(h):
        return (1 - 6.8756e-6 * h) ** 5.2559

    def tas(h):
        theta = (15 - 0.0019812 * h + 273.15) / 288.15
        return v / math.sqrt(delta(h) / theta)

    fn = 0.5 * (b1(0.0) + b1(1500.0))
    w_delta = 0.5 * (133300 / delta(0.0) + 133300 / delta(1500.0))
    sin_g = 1.01 * (2 * fn / w_delta - 0.0737)         # K = 1.01 below 200 kt
    vt = 0.5 * (tas(0.0) + tas(1500.0))
    ds = 1500.0 / math.tan(math.asin(sin_g)) * vt / (vt - 8.0)
    assert climb.s2_ft - climb.s1_ft == pytest.approx(ds, rel=1e-12)
    assert (climb.h1_ft, climb.h2_ft, climb.v2_kt) == (0.0, 1500.0, v)
    assert climb.thrust2_lbf == pytest.approx(b1(1500.0), rel=1e-12)


def test_acceleration_is_the_fixed_point_of_b17_b18(b738):
    steps = departure_profile(b738, "ICAO_A", "1")
    segs = fly_departure(steps, b738.flaps, b738.ratings, 133300.0, 2, AIR)
    acc = segs[3]  # accelerate to 177.2 kt at 1449.4 ft/min, MaxClimb, flaps T_05
    assert acc.step_type == "Accelerate" and acc.v2_kt == 177.2
    e, f, ga = b738.ratings["MaxClimb"][:3]

    def delta(h):
        return (1 - 6.8756e-6 * h) ** 5.2559

    def tas(vc, h):
        theta = (15 - 0.0019812 * h + 273.15) / 288.15
        return vc / math.sqrt(delta(h) / theta)

    h1, h2, v1, v2 = acc.h1_ft, acc.h2_ft, acc.v1_kt, acc.v2_kt
    fn = 0.5 * ((e + f * v1 + ga * h1) + (e + f * v2 + ga * h2))
    w_delta = 0.5 * (133300 / delta(h1) + 133300 / delta(h2))
    a_max = 32.17 * (2 * fn / w_delta - 0.0737)
    vt1, vt2 = tas(v1, h1), tas(v2, h2)
    grad = 1449.4 / (60 * 1.688 * 0.5 * (vt1 + vt2))
    dist = 1.688**2 * (vt2**2 - vt1**2) / (2 * (a_max - grad * 32.17))
    assert h2 == pytest.approx(h1 + dist * grad, abs=1.0)          # B-18, within the 1 ft tolerance
    assert acc.s2_ft - acc.s1_ft == pytest.approx(dist, rel=1e-3)  # still air: no headwind factor


def test_profiles_climb_and_cut_at_the_exit(b738):
    for prof in b738.profile_ids():
        segs = fly_departure(departure_profile(b738, prof, "1"), b738.flaps, b738.ratings,
                             133300.0, 2, AIR)
        s = [g.s2_ft for g in segs]
        assert s == sorted(s) and segs[-1].h2_ft == 10000.0
        cut = cut_at_altitude(segs, 6000.0, b738.ratings, AIR)
        assert cut[-1].h2_ft == 6000.0 and all(g.h2_ft <= 6000.0 for g in cut)
    with pytest.raises(InputError, match="below the exit at 12000 ft"):
        cut_at_altitude(segs, 12000.0, b738.ratings, AIR)


def test_sample_roll_in_equal_times_and_joints_twice(b738):
    segs = fly_departure(departure_profile(b738, "ICAO_B", "1"), b738.flaps, b738.ratings,
                         133300.0, 2, AIR)
    pts = sample(segs[:2], per_segment=4)
    roll = pts["segment"] == 0
    v, s = pts["v_cas_kt"][roll], pts["s_ft"][roll]
    np.testing.assert_allclose(np.diff(v), v[-1] / 4)                    # equal speed steps
    np.testing.assert_allclose(s, segs[0].s2_ft * (v / v[-1]) ** 2)      # constant acceleration
    joint = np.flatnonzero(np.diff(pts["s_ft"]) == 0)
    assert joint.tolist() == [4]                                         # lift-off, twice


# ------------------------------------------------------------------------------------------
# The departure model


def test_departure_model_geometry_and_schedule(dep_model):
    cfg, m = dep_model
    info = dict(m.operation_info)
    assert m.operation == "departure" and info["brake_release_x_m"] == 3000.0
    assert m.scenario.x_initial_m == pytest.approx(3000.0 - info["ground_roll_m"])
    assert (m.scenario.h_initial_m, m.scenario.y_initial_m) == (0.0, 0.0)
    assert (m.scenario.x_final_m, m.scenario.y_final_m) == (-57869.0, 12000.0)
    assert m.v_initial_kt == pytest.approx(158.8354, abs=1e-4) and m.v_final_kt == 250.0
    # fastest first: clean from 204.8 kt, T_01 from 181.7 kt, T_05 from lift-off
    assert m.configuration_names == ("flaps T_00", "flaps T_01", "flaps T_05")
    assert m.v_min_kt == pytest.approx((204.8, 181.7, m.v_initial_kt))
    # T_05 has C: V_C = C sqrt(W) is 1.2 V_stall, i.e. C_L at 1 g and V_C is C_L,max / 1.44
    mass, area = m.aircraft.mass_kg, m.aircraft.wing_area_m2
    v = m.v_initial_kt * 0.514444
    cl_1g = mass * 9.81 / (0.5 * 1.225 * area * v * v)
    assert float(m.aircraft.alpha_max_deg[-1]) == pytest.approx(1.44 * cl_1g, rel=1e-3)
    assert np.allclose(np.asarray(m.aircraft.cd)[:, 1], [0.05625, 0.06253, 0.0737])


def _states(h_m, chi=math.pi, mu=0.0, thrust=0.0, v_kt=200.0):
    k = np.asarray(h_m, float).shape[0]
    full = lambda v: np.full(k, float(v))  # noqa: E731
    return NodeStates(t_s=full(0), x_m=full(0), y_m=full(0), h_m=np.asarray(h_m, float),
                      v_i_ms=full(v_kt * 0.514444), v_t_ms=full(v_kt * 0.514444), gamma_rad=full(0.05),
                      chi_rad=full(chi), alpha_deg=full(0.5), mu_rad=full(mu), thrust_n=full(thrust),
                      lift_n=full(0), drag_n=full(0), cl=full(0), cd=full(0),
                      configuration=np.zeros(k, np.int32), flight_time_s=np.float64(0))


def test_thrust_limits_follow_the_cutback(dep_model):
    _, m = dep_model
    h = np.array([100.0, 457.0, 458.0, 2000.0])  # the cutback at 1500 ft = 457.2 m
    lo, hi = thrust_limits_per_engine_n(_states(h), m.aircraft, m.atmosphere)
    lo, hi = np.asarray(lo), np.asarray(hi)
    to = np.asarray(m.aircraft.thrust_max_coeffs)
    clb = np.asarray(m.aircraft.thrust_climb_coeffs)
    assert np.allclose(np.asarray(m.aircraft.thrust_takeoff_floor_coeffs), 0.75 * to)
    assert hi[1] > hi[2] and lo[1] > lo[2] * 2    # at the cutback: MaxClimb ceiling, idle floor
    assert np.allclose(lo[:2] / hi[:2], 0.75)
    # above it, the ceiling is MaxClimb's eq. B-1 (E + F V + Ga h) times delta
    h_ft, v_kt = 2000.0 / 0.3048, 200.0
    delta = (1 - 6.8756e-6 * h_ft) ** 5.2559
    assert hi[3] == pytest.approx(delta * (clb[0] + clb[1] * v_kt + clb[2] * h_ft) * 4.448222, rel=1e-9)


def test_bank_bands_and_runway_course(dep_model):
    _, m = dep_model
    grid = type("G", (), {"alpha_min_deg": 0.0, "alpha_max_deg": 1.0})()
    h = np.array([50.0, 200.0, 600.0, 1500.0])          # below 394 ft, 1 000 ft, 3 000 ft, above
    bank = np.radians(18.0)
    v = violations(_states(h, mu=bank), grid, m.aircraft, m.constraints, m.atmosphere)
    np.testing.assert_allclose(np.asarray(v.bank), [(18 - 15) / 15, (18 - 15) / 15,
                                                    (18 - 20) / 20, (18 - 25) / 25])
    # 20 deg off the runway course: a turn below 394 ft (120 m) violates, above it does not
    off = math.pi - np.radians(20.0)
    v = violations(_states(np.array([100.0, 200.0]), chi=off), grid, m.aircraft, m.constraints, m.atmosphere)
    assert float(v.established) == pytest.approx((20 - 15) / 15)
    v = violations(_states(np.array([130.0, 200.0]), chi=off), grid, m.aircraft, m.constraints, m.atmosphere)
    assert float(v.established) == -np.inf


def test_start_of_roll_directivity_by_hand():
    from jaxarrival.operations.takeoff import GroundRoll

    roll = GroundRoll(np.array([0.0, -100.0]), np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(1),
                      np.zeros(2), math.pi, 100.0, 150.0, None)
    # take-off toward -x from x = 0: psi = 180 deg straight behind (+x), 90 deg abeam
    ox = np.array([500.0, 0.0, -500.0, 1524.0, 500.0 * math.cos(math.radians(50))])
    oy = np.array([0.0, 500.0, 0.0, 0.0, 500.0 * math.sin(math.radians(50))])
    d = sor_directivity_db(roll, ox, oy)

    def poly(psi):
        return 51.44 - 1.553 * psi + 0.015147 * psi**2 - 0.000047173 * psi**3

    assert d[0] == pytest.approx(poly(180.0)) and d[0] == pytest.approx(-12.45, abs=0.01)
    assert d[1] == pytest.approx(poly(90.0), abs=1e-9) and abs(d[1]) < 0.05
    assert d[2] == 0.0                                    # ahead of the start of roll
    assert d[3] == pytest.approx(poly(180.0) * 762.0 / 1524.0)  # beyond 762 m: 1/d
    assert d[4] == pytest.approx(poly(130.0)) and d[4] > 1.5


@pytest.mark.slow
def test_ground_roll_noise_joins_every_route(dep_model):
    cfg, m = dep_model
    obs = np.array([[2500.0, 300.0, 100.0], [-5000.0, 800.0, 50.0], [5000.0, 0.0, 10.0]])
    cp = np.array([[m.scenario.x_initial_m, -8000.0, -30000.0, -50000.0, -57869.0],
                   [0.0, 0.0, 4000.0, 11000.0, 12000.0],
                   [0.0, 900.0, 1800.0, 2700.0, 3048.0]])
    rep = evaluate_trajectory(cp, obs, m, nodes=41)
    import dataclasses

    bare = evaluate_trajectory(cp, obs, dataclasses.replace(m, roll=None), nodes=41)
    roll_sel, roll_lmax = m.roll.levels(obs[:, 0], obs[:, 1], m.noise, m.noise_options)
    np.testing.assert_allclose(rep.sel_db, 10 * np.log10(10 ** (bare.sel_db / 10) + 10 ** (roll_sel / 10)),
                               rtol=1e-12)
    np.testing.assert_allclose(rep.lamax_db, np.maximum(bare.lamax_db, roll_lmax), rtol=1e-12)
    assert rep.sel_db[0] > bare.sel_db[0] + 3         # beside the runway the roll dominates
    assert rep.fuel_kg == pytest.approx(bare.fuel_kg + m.roll.fuel_kg)
    # the float32 search evaluator adds the same exposure (within float32)
    ev = make_batch_evaluator(4, 41, as_observers(obs, jnp.float32), m)
    from jaxarrival.evaluate.kernel import normalised_from_control_points

    p = normalised_from_control_points(cp, m)[None]
    j32 = float(ev.evaluate(jnp.asarray(p, jnp.float32))[0][0])
    assert j32 == pytest.approx(rep.awakenings, rel=2e-4)
    # and so does the polish's differentiable objective, over one tile or several
    from jaxarrival.search.polish import make_objective

    for tile in (2048, 2):
        objective = make_objective(4, 41, as_observers(obs, jnp.float32), m, observer_tile=tile)
        j_polish = float(objective(jnp.asarray(p[0], jnp.float32)).awakenings)
        assert j_polish == pytest.approx(rep.awakenings, rel=2e-4)


# ------------------------------------------------------------------------------------------
# Command lines


def _evaluate(args, cwd):
    return subprocess.run([sys.executable, "-m", "jaxarrival.evaluate", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def test_evaluate_icao_a_straight_out(tmp_path, capsys):
    from jaxarrival.cli.evaluate import main

    out = tmp_path / "a.json"
    assert main(DEP + ["procedure=ICAO_A", "population=case1", f"output={out}"]) == 0
    rep = json.loads(out.read_text())
    assert rep["feasible"] is True and rep["awakenings"] > 0 and rep["fuel_kg"] > 0
    seg = rep["procedure"]["segments"]
    assert [s["step_type"] for s in seg][:3] == ["Takeoff", "Climb", "Climb"]
    assert seg[-1]["end_altitude_ft"] == 10000.0
    assert rep["operation"]["operation"] == "departure"
    hist = rep["node_histories"]
    h, y = np.array(hist["h_m"]), np.array(hist["y_m"])
    assert h.max() == pytest.approx(3048.0)
    climb = h < 3048.0 - 1.0
    assert np.all(y[climb] == 0.0)                              # straight out to 10 000 ft ...
    assert (hist["x_m"][-1], y[-1]) == pytest.approx((-57869.0, 12000.0))  # ... then to the exit fix
    assert np.all(np.array(hist["gamma_deg"])[~climb][1:] == 0.0)  # level there
    assert "case1" in capsys.readouterr().out


# ------------------------------------------------------------------------------------------
# A procedure along a given ground track


@pytest.fixture(scope="module")
def dep_case1():
    cfg, _ = load_config("config", DEP + ["population=case1"])
    return cfg, build_model(cfg)


def test_a_track_on_the_runway_course_is_straight_out(dep_case1):
    """One waypoint far ahead on the runway course flies the same profile as straight out."""
    from jaxarrival.operations.profile import procedure_states
    from jaxarrival.operations.track import track_points

    cfg, m = dep_case1
    straight = procedure_states(cfg, m, "ICAO_A")[0]
    track = track_points([{"x_m": -200000.0, "y_m": 0.0}], "t", None)
    along = procedure_states(cfg, m, "ICAO_A", track=track)[0]
    for name in ("t_s", "x_m", "h_m", "v_t_ms", "thrust_n", "lift_n", "gamma_rad"):
        np.testing.assert_allclose(getattr(along, name), getattr(straight, name), rtol=1e-12, atol=1e-6,
                                   err_msg=name)
    np.testing.assert_allclose(along.y_m, straight.y_m, atol=1e-6)  # 0 up to the exit altitude
    np.testing.assert_allclose(along.mu_rad, 0.0, atol=1e-12)


def test_a_turn_banks_as_a_coordinated_turn_of_its_radius(dep_case1):
    """A given radius: tan(mu) = V_T^2 cos(gamma) / (g r) on the arc, lift m g cos(gamma) /
    cos(mu), the arc's nodes on the circle; a default radius: the bank limit's, met all along
    the arc and reached on it (the smallest flyable)."""
    from jaxarrival.operations.profile import procedure_states
    from jaxarrival.operations.track import bank_limit_rad, track_points
    from jaxarrival.procedure.legs import make_path

    cfg, m = dep_case1
    g, w = float(m.atmosphere.g_m_s2), m.aircraft.mass_kg * float(m.atmosphere.g_m_s2)
    pts = [{"x_m": -12000.0, "y_m": 0.0, "radius_m": 6000.0}, {"x_m": -30000.0, "y_m": 15000.0}]
    st, _, roll, flown = procedure_states(cfg, m, "ICAO_A", track=track_points(pts, "t", None))
    assert flown.radii_m.tolist() == [6000.0]
    path = make_path(np.array([float(roll.x_m[-1]), 0.0]), [[-12000.0, 0.0]], [-30000.0, 15000.0], [6000.0])
    mu, v, gam = np.asarray(st.mu_rad), np.asarray(st.v_t_ms), np.asarray(st.gamma_rad)
    on = mu != 0.0
    assert on.sum() >= 17 and np.all(mu[on] < 0)  # a right turn: the course falls from 180 to 140 deg
    centre = path.centres[0]
    np.testing.assert_allclose(np.hypot(st.x_m[on] - centre[0], st.y_m[on] - centre[1]), 6000.0, atol=0.5)
    np.testing.assert_allclose(np.tan(np.abs(mu[on])), v[on]**2 * np.cos(gam[on]) / (g * 6000.0), rtol=1e-9)
    np.testing.assert_allclose(st.lift_n[on], w * np.cos(gam[on]) / np.cos(mu[on]), rtol=1e-12)
    # without a radius: the tightest turn within PANS-OPS's bank limit at each node's height
    st2, _, _, flown2 = procedure_states(cfg, m, "ICAO_A", track=track_points(
        [{"x_m": -12000.0, "y_m": 0.0}, {"x_m": -30000.0, "y_m": 15000.0}], "t", None))
    mu2 = np.abs(np.asarray(st2.mu_rad))
    ratio = np.tan(mu2) / np.tan(bank_limit_rad(np.asarray(st2.h_m), m.constraints))
    assert ratio.max() <= 1.0 + 1e-9 and ratio.max() > 0.97


@pytest.mark.slow
def test_evaluate_flies_a_procedure_along_a_designed_procedure(tmp_path):
    """track= takes a procedure's waypoints.csv: the profile flies its TF and RF legs (each
    RF's fixes on the flown track), reported with the radii; a bad track is one line."""
    from jaxarrival.cli.evaluate import main

    wp = tmp_path / "waypoints.csv"
    wp.write_text(
        "name,leg,x_m,y_m,rf_centre_x_m,rf_centre_y_m,rf_radius_nm\n"
        "JA00,IF,1732.0,0.0,,,\n"
        "JA01,TF,-8000.0,0.0,,,\n"
        "JA02,RF,-12000.0,-4000.0,-8000.0,-4000.0,2.1598\n"
        "JA03,TF,-12000.0,-40000.0,,,\n")
    out = tmp_path / "p.json"
    assert main(DEP + ["procedure=ICAO_A", "population=case1", f"track={wp}", f"output={out}"]) == 0
    rep = json.loads(out.read_text())
    gt = rep["procedure"]["ground_track"]
    assert gt["waypoints_m"] == [[-12000.0, 0.0], [-12000.0, -40000.0]]
    assert gt["turn_radii_m"] == [pytest.approx(4000.0)] and gt["turn_radius_given"] == [True]
    hist = rep["node_histories"]
    xy = np.stack([hist["x_m"], hist["y_m"]], axis=1)
    for fix in ([-8000.0, 0.0], [-12000.0, -4000.0]):
        assert np.min(np.hypot(*(xy - fix).T)) < 1.0, fix
    bad = tmp_path / "bad.csv"
    bad.write_text("x_m,y_m,radius_m\n-3000,0,90000\n-3000,-5000,\n")
    with pytest.raises(InputError, match=r"^track file .*bad.csv: the leg to waypoint 1 is \d+ m too short"):
        main(DEP + ["procedure=ICAO_A", "population=case1", f"track={bad}"])
    with pytest.raises(InputError, match=r"^track: .* it needs procedure="):
        main(DEP + ["population=case1", f"track={bad}"])
    bad.write_text("x_m,y_m,height\n-3000,0,1\n")
    with pytest.raises(InputError, match=r"^track file .*: unknown column 'height'"):
        main(DEP + ["procedure=ICAO_A", "population=case1", f"track={bad}"])


def test_level_leg_flies_at_drag(dep_model):
    from jaxarrival.operations.profile import level_leg_states

    _, m = dep_model
    st = level_leg_states(m, -20000.0, 0.0, -57869.0, 12000.0, 3048.0, 250.0, 0.05625, t0_s=100.0)
    w = m.aircraft.mass_kg * float(m.atmosphere.g_m_s2)
    np.testing.assert_allclose(st.thrust_n, 0.05625 * w)
    np.testing.assert_allclose(st.lift_n, w)
    dist = math.hypot(37869.0, 12000.0)
    assert st.flight_time_s - 100.0 == pytest.approx(dist / st.v_t_ms[0])
    assert st.chi_rad[0] == pytest.approx(math.atan2(12000.0, -37869.0))


BAD = [
    (["procedure=ICAO_A"], "^procedure: 'ICAO_A' is an ANP procedural profile; it needs aircraft=anp"),
    (["aircraft=anp", "aircraft.anp_id=737800", "procedure=ICAO_A"],
     r"^procedure: '737800' has no approach profile 'ICAO_A' \(it has DEFAULT\)$"),
    (DEP + ["procedure=NADP9"], "^procedure: '737800' has no departure profile 'NADP9'"),
    (DEP + ["operation.stage_length=7"], "^operation.stage_length: .*got '7'$"),
    (["operation=departure"], "^aircraft: a departure flies an ANP jet's departure data"),
    (DEP + ["scenario.initial.h_ft=0"], "^scenario.initial.h_ft: puts the exit 0 ft above the runway"),
    (["operation=departure", "aircraft=anp", "aircraft.anp_id=727200"],
     "^aircraft.anp_id: '727200' has no default departure profiles"),
    (DEP + ["operation.cutback_height_ft=500"], "^operation.cutback_height_ft: must be >= 800 .*got 500"),
    (DEP + ["constraints=default"], "^constraints.departure: missing"),
    (DEP + ["scenario.initial.v_kt=150"], "^scenario.initial.v_kt: the exit speed 150 kt must be above the lift-off"),
    (["aircraft=anp", "aircraft.anp_id=737800", "constraints=departure"],
     "^constraints.departure: set, but it is a departure's"),
    # the roll (1 268 m at stage 1) must end on the runway; ANP's 174 200 lb take-off limit
    (DEP + ["operation.runway_length_m=1000"],
     r"^operation.runway_length_m: the 737800's take-off ground roll is 1268 m .*got 1000$"),
    (DEP + ["aircraft.mass_kg=80000"],
     r"^aircraft.mass_kg: is above the 737800's maximum take-off weight .*\(174200 lb, 79016 kg\), got 80000"),
    (DEP + ["aircraft.mass_kg=1"], r"^aircraft.mass_kg: at 1 kg \(2 lb\), 737800 DEFAULT stage 1 .*cannot climb"),
]


def test_a_roll_longer_than_the_runway_read_is_one_line(tmp_path):
    """A runway from an OurAirports file with its length: the roll must fit ahead of the threshold
    (the 737-800 rolls about 1 270 m at stage 1: EGLL 27L's 3 658 m take it, 4 000 ft less 1 000 do not)."""
    from jaxarrival.cli.evaluate import main

    from helpers import RUNWAYS_EGLL_ROW, RUNWAYS_HEADER

    csv = tmp_path / "runways.csv"
    csv.write_text(RUNWAYS_HEADER + '1,1,"XSHO",4000,150,"ASP",1,0,"09",51.0,-1.0,100,90,1000,"27",51.0,-0.98,'
                   '100,270,\n' + RUNWAYS_EGLL_ROW)
    args = DEP + ["scenario=ourairports", f"scenario.runway.runways_csv={csv}", "procedure=ICAO_A"]
    with pytest.raises(InputError, match=r"^scenario.runway.ident: the 737800's take-off ground roll is 1275 m "
                                         r".*longer than the 914 m of XSHO 09 ahead of its threshold") as err:
        main([*args, "scenario.runway.airport=XSHO", "scenario.runway.ident=09", f"output={tmp_path / 'no.json'}"])
    assert "\n" not in str(err.value) and not (tmp_path / "no.json").exists()
    # a runway that takes the roll (the slow tier's real-runway departures fly many more)
    from jaxarrival.geo.runway import read_runway
    from jaxarrival.model.build import build_model
    typed, _ = load_config("evaluate", [*args, "scenario.runway.airport=EGLL", "scenario.runway.ident=27L"])
    assert read_runway(csv, "EGLL", "27L").run_ahead_m > 3600.0
    build_model(typed)


@pytest.mark.parametrize("args, match", BAD)
def test_departure_bad_input_is_one_line(tmp_path, args, match):
    from jaxarrival.cli.evaluate import main

    with pytest.raises(InputError, match=match) as err:
        main(args + [f"output={tmp_path / 'never.json'}"])
    assert "\n" not in str(err.value) and not (tmp_path / "never.json").exists()


@pytest.mark.slow
def test_departure_bad_input_exits_2_with_one_line(tmp_path):
    for args, match in BAD[:2]:
        r = _evaluate(args, tmp_path)
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith("error: "), r.stderr


def test_each_operation_searches_with_coarse_levels_unless_told_otherwise():
    """The default optimizer=refine takes each operation's conf/search/<operation>_refine.yaml
    (coarse levels, each with its own last level's share); a command-line value wins; other
    strategies are untouched."""
    import dataclasses

    from jaxarrival.config import load_config

    def opt(*args):
        return load_config("config", ["aircraft=anp", "aircraft.anp_id=737800", *args])[0].optimizer

    dep, arr = opt("operation=departure"), opt()
    assert (dep.coarse_nodes, dep.last_nodes, dep.last_share) == (51, 101, 0.5)
    assert (dep.first_share, dep.max_evaluations) == (0.2, 374400)
    assert (arr.coarse_nodes, arr.last_nodes, arr.last_share) == (51, 101, 0.6)
    assert (arr.first_share, arr.max_evaluations) == (0.3, 166400)
    # each operation's last level: one slot of 32, a margin on the limits; an arrival's runs give
    # up when they wander, a departure's do not (they come back more slowly)
    new = dict(last_restarts=1, last_population_size=32, feasibility_margin=1e-5)
    assert {k: getattr(arr, k) for k in new} == new == {k: getattr(dep, k) for k in new}
    assert (arr.give_up, dep.give_up) == (5, None)
    # a departure's later levels begin with the learned shape, an arrival's with the identity
    assert (arr.inherit_shape, dep.inherit_shape) == (None, 0.8)
    assert (arr.sigma_refine, dep.sigma_refine) == (0.05, 0.025)
    assert dataclasses.replace(dep, last_share=0.6, first_share=0.3, max_evaluations=166400, give_up=5,
                               inherit_shape=None, sigma_refine=0.05) == arr
    assert opt("operation=departure", "optimizer.coarse_nodes=null").coarse_nodes is None
    assert opt("optimizer.coarse_nodes=null", "optimizer.last_share=null").last_share is None
    assert opt("optimizer.last_nodes=null").last_nodes is None
    assert opt("operation=departure", "optimizer=cmaes") == opt("optimizer=cmaes")


@pytest.mark.slow
def test_optimise_a_departure_end_to_end(tmp_path):
    write_small_grid(tmp_path / "grid.csv")
    argv = DEP + ["optimizer=cmaes", "optimizer.max_evaluations=1536", "optimizer.population_size=16",
                  "optimizer.restarts=2", "optimizer.polish.enabled=false", "parameterization.order=4",
                  "parameterization.nodes=41", "figures=false", "population=file",
                  "population.path=grid.csv", "hydra.run.dir=run"]
    status, err = run_main(argv, tmp_path)
    assert status == 0, err
    res = json.loads((tmp_path / "run" / "result.json").read_text())
    assert res["operation"]["operation"] == "departure" and res["operation"]["ground_roll_m"] > 1000
    assert math.isfinite(res["max_violation"]) and res["fuel_kg"] > 60.0
    assert res["configuration_names"] == ["flaps T_00", "flaps T_01", "flaps T_05"]
    hist = (tmp_path / "run" / "trajectory.csv").read_text().splitlines()
    assert len(hist) == 42


@pytest.mark.slow
def test_departure_front_from_a_real_runway_writes_the_geographic_files(tmp_path):
    (tmp_path / "pts.csv").write_text("lat,lon,pop\n51.47,-0.60,5000\n51.45,-0.70,3000\n51.50,-0.55,2000\n")
    argv = DEP + ["scenario=runway", "scenario.initial.bearing_deg=281.7",
                  "scenario.initial.angle_off_centreline_deg=null", "population=points",
                  "population.path=pts.csv", "objectives=[awakenings,fuel_kg]", "pareto.slots=4",
                  "pareto.anchor_slots.awakenings=1", "pareto.anchor_slots.fuel_kg=1",
                  "pareto.evaluations_per_slot=256", "optimizer=cmaes", "optimizer.population_size=16",
                  "optimizer.polish.enabled=false", "parameterization.order=4",
                  "parameterization.nodes=41", "figures=false", "geo_outputs.map_html=false",
                  "geo_outputs.contour_step_m=4000", "hydra.run.dir=run"]
    status, err = run_main(argv, tmp_path)
    assert status == 0, err
    run = tmp_path / "run"
    res = json.loads((run / "result.json").read_text())
    assert res["operation"]["brake_release_x_m"] == 0.0 and "pareto" in res
    assert (run / "pareto.csv").read_text().splitlines()[0].startswith("point")
    track = json.loads((run / "trajectory.geojson").read_text())
    lon, lat = track["features"][0]["geometry"]["coordinates"][0][:2]
    # brake release on EGLL 27L's threshold; the climb-out heads west, along 270 deg true
    lon_end = track["features"][0]["geometry"]["coordinates"][-1][0]
    assert lon_end < lon - 0.3 and abs(lat - 51.465) < 0.01
    assert (run / "route.kml").is_file() and (run / "contours.geojson").is_file()
