"""Any ANP jet and its fuel (issue 13, docs/ANP_MODEL.md): each piece against a hand computation.

Small sizes: K = 21 nodes, 47 observers, one compiled evaluator per aircraft.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from jaxarrival.errors import InputError
from jaxarrival.model import anp
from jaxarrival.units import FT_TO_M, KT_TO_MS, LBF_TO_N

G, RHO0, LB = 9.80665, 1.225, 0.45359237


def anp_cfg(acft_id, *more):
    from jaxarrival.config import load_config

    return load_config("evaluate", ["aircraft=anp", f"aircraft.anp_id={acft_id}", *more])[0]


# ---------------------------------------------------------------------------------- tables


def test_paper_npd_is_the_anp_pw4056_approach_table(conf_dir):
    import yaml

    paper = yaml.safe_load((conf_dir / "noise" / "doc29.yaml").read_text())["npd"]
    got = anp.npd_tables("PW4056", "A")
    assert got["thrusts_lbf"] == paper["thrusts_lbf"]
    assert got["distances_ft"] == paper["distances_ft"]
    assert got["sel_db"] == paper["sel_db"] and got["lamax_db"] == paper["lamax_db"]


def test_departure_npd_rows_stay_loadable():
    dep = anp.npd_tables("CF567B", "D")
    app = anp.npd_tables("CF567B", "A")
    assert len(dep["thrusts_lbf"]) >= 2 and dep["sel_db"] != app["sel_db"]


@pytest.mark.parametrize("acft_id, message", [
    ("73780", "closest: 737800"),
    ("1900D", "turboprop"),
    ("777200", "no DEFAULT approach steps"),
])
def test_bad_types_are_one_line(acft_id, message):
    with pytest.raises(InputError) as err:
        anp.load_type(acft_id)
    assert message in str(err.value) and "\n" not in str(err.value)
    assert str(err.value).startswith("aircraft.anp_id:")


def test_bad_type_exits_2_from_the_cli(capsys):
    from jaxarrival.cli.common import run_cli
    from jaxarrival.cli.evaluate import main

    with pytest.raises(SystemExit) as ex:
        run_cli(main, ["aircraft=anp", "aircraft.anp_id=A320-21"])
    assert ex.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: aircraft.anp_id: 'A320-21'")
    assert "A320-211" in err[0]


# ------------------------------------------------------------------- flap schedule, speeds


def test_737800_schedule_follows_its_named_steps():
    t = anp.load_type("737800")
    groups = anp.step_groups(t)
    assert groups == [("A_00", 248.9, 187.2), ("A_01", 187.2, 174.7), ("A_05", 174.7, 151.4),
                      ("A_15", 151.4, 139.1), ("A_30", 139.1, 139.1)]
    assert anp.assign_flaps(t, groups) == ["A_00", "A_01", "A_05", "A_15", "A_30"]


def test_a320_steps_without_flap_ids_take_its_settings_in_r_order():
    t = anp.load_type("A320-211")
    groups = anp.step_groups(t)
    assert [g[1] for g in groups] == [250.0, 201.1, 182.2, 173.7, 141.0, 132.6]
    # R: ZERO_A .0576 < 1_A .0617 < 2_U .0675 < 2_D .0963 < 3_D .1012 < FULL_D .1159 (named)
    assert anp.assign_flaps(t, groups) == ["ZERO_A", "1_A", "2_U", "2_D", "3_D", "FULL_D"]


def test_7773er_fills_the_missing_clean_configurations_from_openap():
    t = anp.load_type("7773ER")
    groups = anp.step_groups(t)
    assert [g[1] for g in groups] == [249.9, 210.6, 185.4, 170.4, 147.8]
    # only F_20 and F_30 are in ANP: F_20 takes the slowest unnamed range, the rest openap
    assert anp.assign_flaps(t, groups) == [None, None, None, "F_20", "F_30"]


def test_approach_speed_at_the_intercept_by_hand():
    # A320-211: steps 5 (2614 ft, 173.7 kt) and 6 (1942 ft, 141.0 kt)
    want = 173.7 + (2000.0 - 2614.0) / (1942.0 - 2614.0) * (141.0 - 173.7)
    assert anp.approach_speed_at(anp.load_type("A320-211"), 2000.0) == pytest.approx(want, abs=1e-9)
    # 737800: from 2817 ft at 139.1 kt to the runway at constant CAS
    assert anp.approach_speed_at(anp.load_type("737800"), 2000.0) == pytest.approx(139.1)
    assert anp.approach_speed_at(anp.load_type("737800"), 8000.0) == pytest.approx(248.9)


def test_final_speed_defaults_to_the_approach_speed_and_paper_keeps_148(model_for):
    from jaxarrival.model import build_model

    m = build_model(anp_cfg("A320-211"))
    assert m.v_final_kt == pytest.approx(anp.approach_speed_at(anp.load_type("A320-211"), 2000.0))
    assert build_model(anp_cfg("A320-211", "scenario.final.v_kt=150")).v_final_kt == 150.0
    assert model_for()[1].v_final_kt == 148.0


# ------------------------------------------------------------------------ lift and thrust


def test_lift_limit_from_d_by_hand():
    # 737800 A_30: V_ref = D sqrt(W) = 1.3 V_stall at the approach weight 0.9 MLW
    from jaxarrival.model import build_model

    m = build_model(anp_cfg("737800", "scenario.final.v_kt=130"))
    w_lb = 0.9 * 146300.0
    v_stall = 0.383611 * math.sqrt(w_lb) * KT_TO_MS / 1.3
    cl_max = 2.0 * w_lb * LB * G / (RHO0 * 124.6 * v_stall**2)
    i = list(m.configuration_names).index("flaps A_30")
    assert float(m.aircraft.alpha_max_deg[i]) == pytest.approx(cl_max, rel=1e-12)
    # A_00 has no D: its lowest step speed 187.2 kt is 1.3 V_stall at 0.9 MLW
    v = 187.2 * KT_TO_MS / 1.3
    assert float(m.aircraft.alpha_max_deg[0]) == pytest.approx(
        2.0 * w_lb * LB * G / (RHO0 * 124.6 * v**2), rel=1e-12)
    # "alpha" is C_L itself: C_L = 1 (alpha + 2) - 2
    assert np.all(np.asarray(m.aircraft.cl_slope_per_deg) == 1.0)
    assert np.all(np.asarray(m.aircraft.cl_offset) == -2.0)
    assert m.aircraft.mass_kg == pytest.approx(w_lb * LB)
    assert np.asarray(m.aircraft.cd)[i].tolist() == [0.0, 0.117166, 0.0]


def test_doc29_thrust_rating_by_hand():
    from jaxarrival.model.aircraft import rated_thrust_per_engine_n
    from jaxarrival.model.atmosphere import Atmosphere

    atm = Atmosphere(171233.0, 288.0, 0.006496, 2.128, 1.225, 9.80665)
    e, f, ga, gb, h = 26089.1, -29.10981, 0.143559, 0.0, 0.0  # 737800 MaxTakeoff
    coeffs = np.array([e, f, ga, gb, h])
    v_kt, h_ft = 150.0, 3000.0
    delta = (1.0 - 6.8756e-6 * h_ft) ** 5.2559
    want = delta * (e + f * v_kt + ga * h_ft) * LBF_TO_N
    got = rated_thrust_per_engine_n(coeffs, np.array([v_kt * KT_TO_MS]), np.array([h_ft * FT_TO_M]),
                                    atm, KT_TO_MS, LBF_TO_N)
    assert float(got[0]) == pytest.approx(want, rel=1e-12)
    # the H term at the ISA temperature (A330-301 MaxClimbHiTemp has H = -346)
    coeffs = np.array([0.0, 0.0, 0.0, 0.0, -346.0])
    t_c = 15.0 - 0.0019812 * h_ft
    got = rated_thrust_per_engine_n(coeffs, np.array([1.0]), np.array([h_ft * FT_TO_M]), atm,
                                    KT_TO_MS, LBF_TO_N)
    assert float(got[0]) == pytest.approx(delta * -346.0 * t_c * LBF_TO_N, rel=1e-12)


def test_idle_without_a_rating_is_the_fleets_median_ratio_times_its_max_climb():
    """747400 has no IdleApproach: by hand, the median over the ANP jets with IdleApproach and
    MaxClimb of their idle / max-climb ratio, times the 747-400's MaxClimb, at three points."""
    import csv

    from jaxarrival.model.anp import ANP_DIR

    coef = {}
    with open(ANP_DIR / "Jet_engine_coefficients.csv", newline="") as fh:
        for r in csv.DictReader(fh, delimiter=";"):
            coef.setdefault(r["ACFT_ID"], {})[r["Thrust Rating"]] = [float(r[k] or 0) for k in
                                                                     ("E", "F", "Ga", "Gb", "H")]

    def b1(c, v, h):  # Doc 29 eq. B-1 in ISA, lbf
        return c[0] + c[1] * v + c[2] * h + c[3] * h * h + c[4] * (15.0 - 0.0019812 * h)

    refs = [d for d in coef.values() if "IdleApproach" in d and "MaxClimb" in d]
    assert len(refs) == 24
    t = anp.load_type("747400")
    assert "IdleApproach" not in t.ratings
    c, fit = anp.fleet_idle_coefficients(t, "IdleApproach", "MaxClimb", [130.0, 260.0], [0.0, 12000.0],
                                         15.0, 0.0019812)
    assert fit["reference_types"] == 24 and c[4] == 0.0
    for v, h in ((250.0, 10000.0), (210.0, 6000.0), (160.0, 2000.0)):
        ratios = sorted(b1(d["IdleApproach"], v, h) / b1(d["MaxClimb"], v, h) for d in refs)
        want = 0.5 * (ratios[11] + ratios[12]) * b1(coef["747400"]["MaxClimb"], v, h)
        assert b1(c, v, h) == pytest.approx(want, abs=3 * fit["rms_lbf"])
    assert fit["rms_lbf"] < 150.0  # the eq. B-1 form fits the median to ~0.4 % of max climb
    # the model uses them, result.json says so; constant falls back to the floor
    from jaxarrival.model import build_model

    m = build_model(anp_cfg("747400"))
    np.testing.assert_allclose(np.asarray(m.aircraft.thrust_idle_coeffs), c, rtol=1e-12)
    m0 = build_model(anp_cfg("747400", "aircraft.idle_without_rating=constant",
                             "aircraft.idle_thrust_per_engine_lbf=500"))
    assert m0.aircraft.thrust_idle_coeffs is None
    assert float(m0.aircraft.thrust_per_engine_min_n) == pytest.approx(500 * LBF_TO_N)
    # a type with its own idle rating keeps it
    m1 = build_model(anp_cfg("737800"))
    np.testing.assert_array_equal(np.asarray(m1.aircraft.thrust_idle_coeffs),
                                  coef["737800"]["IdleApproach"])


@pytest.mark.parametrize("override, words", [
    ("aircraft.idle_without_rating=zero", "aircraft.idle_without_rating"),
    ("aircraft.idle_fit_speed_kt=[260,130]", "aircraft.idle_fit_speed_kt"),
    ("aircraft.idle_fit_altitude_ft=[0]", "aircraft.idle_fit_altitude_ft"),
])
def test_bad_idle_settings_are_one_line(override, words):
    with pytest.raises(InputError, match=words.replace(".", r"\.")) as err:
        anp_cfg("747400", override)
    assert "\n" not in str(err.value)


def test_corrected_thrust_by_hand():
    from jaxarrival.model.aircraft import corrected_thrust_per_engine_lbf
    from jaxarrival.model.atmosphere import Atmosphere

    atm = Atmosphere(171233.0, 288.0, 0.006496, 2.128, 1.225, 9.80665)
    t = np.array([40000.0, 30000.0]) * LBF_TO_N * 2
    h = np.array([5000.0, 0.0]) * FT_TO_M
    d5 = (1.0 - 6.8756e-6 * 5000.0) ** 5.2559
    got = corrected_thrust_per_engine_lbf(t, h, 2.0, atm, LBF_TO_N)
    assert float(got[0]) == pytest.approx(0.5 * (40000.0 / d5 + 30000.0), rel=1e-12)


# ------------------------------------------------------------------------------------ fuel


@pytest.mark.slow
def test_fuel_flow_matches_openap_jax_for_every_mapped_type():
    import csv

    from openap.jax import FuelFlow

    from jaxarrival.model.fuel import fuel_flow_kg_s, openap_fuel_params

    rows = list(csv.DictReader((anp.ANP_DIR / "openap_map.csv").open()))
    assert {"737800", "A320-211", "7773ER", "747400"} <= {r["ACFT_ID"] for r in rows}
    for r in rows:
        t = anp.load_type(r["ACFT_ID"])  # every mapped type is a usable ANP jet
        p = openap_fuel_params(r["openap_type"], r["openap_engine"])
        assert p.engines == t.engines, r
        ref = FuelFlow(r["openap_type"], eng=r["openap_engine"])
        thrust = np.array([0.0, 0.05, 0.3, 0.7, 1.0]) * p.max_thrust_per_engine_n * p.engines
        want = np.asarray(ref.at_thrust(thrust), float)
        np.testing.assert_allclose(np.asarray(fuel_flow_kg_s(thrust, p)), want, rtol=1e-9,
                                   err_msg=r["ACFT_ID"])


def test_fuel_burnt_is_the_trapezoid_in_time():
    from jaxarrival.model.fuel import fuel_burnt_kg

    flow, t = np.array([1.0, 2.0, 4.0]), np.array([0.0, 10.0, 30.0])
    assert float(fuel_burnt_kg(flow, t)) == pytest.approx(0.5 * 3 * 10 + 0.5 * 6 * 20)


# ---------------------------------------------------------------------------- end to end


@pytest.fixture(scope="module")
def report_737800(few_observers):
    """The straight line of the 737800 in float64, K = 21, a few observers (one compile)."""
    from jaxarrival.evaluate import evaluate_trajectory, straight_line_control_points
    from jaxarrival.model import build_model

    m = build_model(anp_cfg("737800"))
    cp = straight_line_control_points(m, 6)
    return m, evaluate_trajectory(cp, few_observers[::8], m, nodes=21)


def eager_physics(model, nodes=21):
    """Node states and segments of the straight line (physics only: a small compile)."""
    import jax

    from jaxarrival.evaluate import straight_line_control_points
    from jaxarrival.evaluate.kernel import make_kernel, physics

    k = make_kernel(model, 6, nodes, np.float64)
    return k, jax.jit(lambda cp: physics(k, cp))(straight_line_control_points(model, 6))


def test_anp_report_has_fuel_thrust_limits_and_no_alpha(report_737800):
    from jaxarrival.io.report import trajectory_columns
    from jaxarrival.model.fuel import fuel_flow_kg_s

    m, rep = report_737800
    st = rep.states
    flow = np.asarray(fuel_flow_kg_s(np.asarray(st.thrust_n), m.fuel))
    np.testing.assert_allclose(rep.fuel_flow_kg_s, flow, rtol=1e-12)
    t = np.asarray(st.t_s)
    assert rep.fuel_kg == pytest.approx(float(np.sum(0.5 * (flow[1:] + flow[:-1]) * np.diff(t))))
    assert 0 < rep.fuel_kg < 1000
    # thrust violation against the Doc 29 ratings at each node, by hand
    h_ft, v_kt = np.asarray(st.h_m) / FT_TO_M, np.asarray(st.v_i_ms) / KT_TO_MS
    delta = (1.0 - 6.8756e-6 * h_ft) ** 5.2559
    hi = delta * (26089.1 - 29.10981 * v_kt + 0.143559 * h_ft) * LBF_TO_N
    lo = delta * (649.0 - 3.3 * v_kt + 0.0118 * h_ft) * LBF_TO_N
    te = np.asarray(st.thrust_n) / 2
    np.testing.assert_allclose(rep.violations.thrust, np.maximum(lo - te, te - hi) / (hi - lo),
                               rtol=1e-9, atol=1e-12)
    # the alpha kind is the lift limit: C_L in [0, C_L,max]
    cl, cl_max = np.asarray(st.cl), np.asarray(m.aircraft.alpha_max_deg)[np.asarray(st.configuration)]
    np.testing.assert_allclose(rep.violations.alpha, np.maximum(-cl, cl - cl_max) / cl_max,
                               rtol=1e-9, atol=1e-12)
    # drag = R lift
    r = np.asarray(m.aircraft.cd)[np.asarray(st.configuration), 1]
    np.testing.assert_allclose(np.asarray(st.drag_n), r * np.asarray(st.lift_n), rtol=1e-12)
    cols = trajectory_columns(rep, m)
    assert np.all(np.isnan(cols["alpha_deg"])) and np.all(np.isfinite(cols["fuel_flow_kg_s"]))
    info = dict(m.aircraft_info)
    assert info["npd_id"] == "CF567B" and info["openap_type"] == "b738"


def test_type_without_openap_model_has_no_fuel():
    from jaxarrival.evaluate.kernel import fuel
    from jaxarrival.io.report import trajectory_columns
    from jaxarrival.model import build_model

    m = build_model(anp_cfg("717200", "aircraft.wing_area_m2=92.97"))
    assert m.fuel is None and "717200" in m.fuel_note and "fuel_kg is null" in m.fuel_note
    k, (st, *_) = eager_physics(m)
    assert fuel(k, st) is None
    with pytest.raises(InputError, match="aircraft.wing_area_m2"):
        build_model(anp_cfg("717200"))


def test_corrected_npd_reading_enters_the_npd_with_fn_over_delta(model_for):
    _, plain = model_for()
    _, corr = model_for("aircraft.npd_thrust=corrected")
    assert plain.npd_thrust == "plain" and corr.npd_thrust == "corrected"
    _, (st, _, _, seg_p) = eager_physics(plain)
    _, (_, _, _, seg_c) = eager_physics(corr)
    h_ft = np.asarray(st.h_m) / FT_TO_M
    node = np.asarray(st.thrust_n) / (4 * LBF_TO_N)
    np.testing.assert_allclose(np.asarray(seg_p.thrust_per_engine_lbf), 0.5 * (node[1:] + node[:-1]),
                               rtol=1e-12)
    node = node / (1.0 - 6.8756e-6 * h_ft) ** 5.2559
    np.testing.assert_allclose(np.asarray(seg_c.thrust_per_engine_lbf), 0.5 * (node[1:] + node[:-1]),
                               rtol=1e-12)


def test_paper_aircraft_fuel_uses_openap_b744(model_for):
    m = model_for()[1]
    assert dict(m.aircraft_info)["openap_type"] == "b744"
    assert m.fuel.engines == 4 and m.fuel.max_thrust_per_engine_n == 275800.0


def test_evaluate_json_report_has_fuel_and_null_alpha(report_737800, few_observers):
    import json

    from jaxarrival.cli.evaluate import report_dict, summary_lines
    from jaxarrival.populations import Population

    m, rep = report_737800
    obs = few_observers[::8]
    pop = Population(obs[:, 0], obs[:, 1], obs[:, 2], (obs[:, 0].min(), obs[:, 0].max(), obs[:, 1].min(),
                                                       obs[:, 1].max()), "few observers", None)
    out = json.loads(json.dumps(report_dict(rep, pop, m, {})))  # plain JSON, no NaN
    assert out["fuel_kg"] == rep.fuel_kg and out["fuel_note"] is None
    assert out["node_histories"]["alpha_deg"] == [None] * 21
    assert out["node_histories"]["fuel_flow_kg_s"] == pytest.approx(rep.fuel_flow_kg_s.tolist())
    assert out["aircraft"]["anp_id"] == "737800"
    assert f"{rep.fuel_kg:.1f}" in summary_lines("x", rep)


def test_openap_numbers_are_openaps():
    from openap import Drag, prop

    from jaxarrival.model.fuel import openap_clean_polar, openap_wing_area_m2

    for t in ("b738", "b77w", "a320", "b744"):
        assert openap_wing_area_m2(t) == prop.aircraft(t)["wing"]["area"]
        polar = Drag(t).polar["clean"]
        assert openap_clean_polar(t) == (polar["cd0"], polar["k"])


@pytest.mark.parametrize("overrides, npd_id, mode", [
    (("aircraft=anp", "aircraft.anp_id=737800"), "CF567B", "A"),
    (("aircraft=anp", "aircraft.anp_id=737800", "operation=departure"), "CF567B", "D"),
    (("aircraft=anp", "aircraft.anp_id=A320-211"), None, "A"),
])
def test_a_report_states_the_npd_table_the_noise_used(model_for, overrides, npd_id, mode):
    """#28: the composed config keeps conf/noise's 747-400 table; the report states the ANP one."""
    from omegaconf import OmegaConf

    from jaxarrival.config import compose_config
    from jaxarrival.io.report import reported_config
    from jaxarrival.model.anp import npd_tables

    typed, m = model_for(*overrides)
    config = OmegaConf.to_container(compose_config("config", list(overrides)), resolve=True)
    paper = config["noise"]["npd"]
    used = reported_config(config, m)["noise"]["npd"]
    npd_id = npd_id or dict(m.aircraft_info)["npd_id"]
    assert used == {"source": used["source"], **npd_tables(npd_id, mode)}
    assert f"NPD_ID {npd_id}, Op Mode {mode}" in used["source"] and "ANP database" in used["source"]
    assert used["thrusts_lbf"] != paper["thrusts_lbf"] and config["noise"]["npd"] == paper  # not changed
    # the table the model computes with
    np.testing.assert_array_equal(np.asarray(m.noise.sel.thrust_lbf), used["thrusts_lbf"])
    np.testing.assert_allclose(np.asarray(m.noise.sel.level_db), used["sel_db"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.asarray(m.noise.lamax.level_db), used["lamax_db"], rtol=0, atol=1e-12)


def test_the_paper_aircraft_reports_its_own_table(model_for):
    from omegaconf import OmegaConf

    from jaxarrival.config import compose_config
    from jaxarrival.io.report import reported_config

    _, m = model_for()
    config = OmegaConf.to_container(compose_config("config", []), resolve=True)
    assert reported_config(config, m)["noise"] == config["noise"]  # the table as configured
    np.testing.assert_array_equal(np.asarray(m.noise.sel.thrust_lbf), config["noise"]["npd"]["thrusts_lbf"])
