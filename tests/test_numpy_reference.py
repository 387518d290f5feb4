"""Hand-checkable tests of the NumPy reference implementation (scripts/numpy_reference.py)."""

import copy
import importlib.util
import math
import os

import numpy as np
import pytest

_PATH = os.path.join(os.path.dirname(__file__), os.pardir, "scripts", "numpy_reference.py")
_spec = importlib.util.spec_from_file_location("numpy_reference", _PATH)
nr = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(nr)

CONF = os.path.join(os.path.dirname(__file__), os.pardir, "jaxarrival", "conf")


@pytest.fixture(scope="module")
def cfg():
    return nr.load_config(CONF)


def _cfg_simple():
    return nr.load_config(CONF, noise="simple")


def _npd(cfg, table, thrust_lbf, d_m):
    n = cfg["noise"]["npd"]
    return float(nr.npd_level(n[table], n["thrusts_lbf"], n["distances_ft"], thrust_lbf, d_m))


def _one_segment(p1, p2, thrust_per_engine_lbf, v_ms, mu=0.0, engines=4):
    """A synthetic two-node history: one straight segment with constant thrust, speed and bank."""
    t = thrust_per_engine_lbf * engines * nr.LBF_TO_N
    return dict(x_m=np.array([p1[0], p2[0]], float), y_m=np.array([p1[1], p2[1]], float),
                h_m=np.array([p1[2], p2[2]], float), thrust_n=np.array([t, t]),
                v_t_ms=np.array([v_ms, v_ms]), mu_rad=np.array([mu, mu]))


V_REF = 160.0 * 0.514444


def _fraction_db(q, lam, d_lam):
    """Doc 29 eq. 4-20, written out."""
    a1, a2 = -q / d_lam, -(q - lam) / d_lam
    return 10 * math.log10(
        (a2 / (1 + a2 ** 2) + math.atan(a2) - a1 / (1 + a1 ** 2) - math.atan(a1)) / math.pi)


def test_load_config(cfg):
    assert set(cfg) == {"aircraft", "scenario", "atmosphere", "constraints", "parameterization",
                        "noise", "dose_response"}
    simple = _cfg_simple()
    assert simple["noise"]["model"] == "simple"
    assert simple["noise"]["npd"] == cfg["noise"]["npd"]
    assert nr.load_config(CONF, dose_response="ansi2008")["dose_response"]["kind"] == "ansi2008"


def test_straight_line_control_points(cfg):
    P = nr.straight_line_control_points(cfg, 4)
    assert P.shape == (3, 5)
    np.testing.assert_allclose(P[:, 0], [-57869.0, 12000.0, 3048.0])
    np.testing.assert_allclose(P[:, -1], [-11341.0, 0.0, 609.6])
    np.testing.assert_allclose(np.diff(P, 2, axis=1), 0.0, atol=1e-9)


def test_npd_table_entries_and_interpolation(cfg):
    n = cfg["noise"]["npd"]
    for table in ("sel_db", "lamax_db"):
        for i, t in enumerate(n["thrusts_lbf"]):
            for j, d_ft in enumerate(n["distances_ft"]):
                assert _npd(cfg, table, t, d_ft * 0.3048) == pytest.approx(n[table][i][j], abs=1e-10)
    # midway in thrust and in log10 distance: the mean of the four corners
    assert _npd(cfg, "sel_db", 8500.0, math.sqrt(200 * 400) * 0.3048) == pytest.approx(
        (102.9 + 98.2 + 103.3 + 98.6) / 4, abs=1e-10)
    # extrapolation from the nearest two rows / columns
    assert _npd(cfg, "sel_db", 4000.0, 200 * 0.3048) == pytest.approx(102.9 - 0.4, abs=1e-10)
    assert _npd(cfg, "sel_db", 19000.0, 25000 * 0.3048) == pytest.approx(61.4 + 0.8, abs=1e-10)
    assert _npd(cfg, "sel_db", 7000.0, 100 * 0.3048) == pytest.approx(102.9 + 4.7, abs=1e-10)
    assert _npd(cfg, "lamax_db", 7000.0, 40000 * 0.3048) == pytest.approx(
        39.1 + (39.1 - 45.8) * math.log10(40000 / 25000) / math.log10(25000 / 16000), abs=1e-10)


@pytest.mark.parametrize("model", ["simple", "doc29"])
def test_long_level_segment_overhead_gives_full_fraction(cfg, model):
    c = cfg if model == "doc29" else _cfg_simple()
    h = 300.0
    hist = _one_segment((-50000.0, 0.0, h), (50000.0, 0.0, h), 10000.0, V_REF)
    obs = np.array([[0.0, 0.0, 1.0]])
    sel, lamax = nr.noise_levels(hist, obs, c)
    # F -> 1, Delta_V = 0; overhead: ell = 0 so Gamma = 0 and phi = 90 deg so Delta_I = 0
    d_ft = h / 0.3048
    expected = 95.2 + (91.7 - 95.2) * math.log10(d_ft / 630) / math.log10(1000 / 630)
    assert _fraction_db(50000.0, 100000.0, h) == pytest.approx(0.0, abs=1e-6)
    assert sel[0] == pytest.approx(expected + _fraction_db(50000.0, 100000.0, h), abs=1e-9)
    assert lamax[0] == pytest.approx(
        87.3 + (82.0 - 87.3) * math.log10(d_ft / 630) / math.log10(1000 / 630), abs=1e-10)


def test_half_segment_and_duration_correction(cfg):
    c = _cfg_simple()
    h = 300.0
    hist = _one_segment((0.0, 0.0, h), (80000.0, 0.0, h), 10000.0, 2 * V_REF)
    sel, _ = nr.noise_levels(hist, np.array([[0.0, 0.0, 1.0]]), c)
    full = _npd(c, "sel_db", 10000.0, h)
    # observer under the start: F = 1/2 (-3.01 dB); twice the reference speed: -3.01 dB
    assert _fraction_db(0.0, 80000.0, h) == pytest.approx(10 * math.log10(0.5), abs=1e-6)
    assert sel[0] == pytest.approx(full + _fraction_db(0.0, 80000.0, h) - 10 * math.log10(2),
                                   abs=1e-9)


def test_sideline_lateral_attenuation_and_installation_by_hand(cfg):
    h, ell, mu = 300.0, 500.0, 0.1
    hist = _one_segment((-60000.0, 0.0, h), (60000.0, 0.0, h), 12000.0, V_REF, mu=mu)
    obs = np.array([[0.0, -ell, 1.0], [0.0, ell, 1.0]])  # right, left of a flight along +x
    sel, lamax = nr.noise_levels(hist, obs, cfg)
    beta = math.degrees(math.atan2(h, ell))
    big_gamma = 1.089 * (1 - math.exp(-0.00274 * ell))
    big_lambda = 1.137 - 0.0229 * beta + 9.72 * math.exp(-0.142 * beta)

    def delta_i(phi):
        return 10 * math.log10((0.0039 * math.cos(phi) ** 2 + math.sin(phi) ** 2) ** 0.062
                               / (0.8786 * math.sin(2 * phi) ** 2 + math.cos(2 * phi) ** 2))

    d = math.hypot(h, ell)
    phi_c = math.atan2(h, ell)
    base_e, base_m = _npd(cfg, "sel_db", 12000.0, d), _npd(cfg, "lamax_db", 12000.0, d)
    delta_f = _fraction_db(60000.0, 120000.0, d)  # F = 1 - 4e-7: -1.7e-6 dB
    for k, s in ((0, -1.0), (1, +1.0)):
        extra = delta_i(max(phi_c - s * mu, 0.0)) - big_gamma * big_lambda
        assert sel[k] == pytest.approx(base_e + delta_f + extra, abs=1e-9)
        assert lamax[k] == pytest.approx(base_m + extra, abs=1e-10)
    # the bank makes the two sides differ (left: phi_C - mu, right: phi_C + mu)
    assert abs(sel[0] - sel[1]) > 0.01


def test_doc29_scaled_distance_short_segment(cfg):
    c = copy.deepcopy(cfg)
    c["noise"]["scaled_distance"] = "doc29"
    c["noise"]["model"] = "simple"
    h, lam = 400.0, 1000.0
    hist = _one_segment((0.0, 0.0, h), (lam, 0.0, h), 9000.0, V_REF)
    obs = np.array([[-2000.0, 0.0, 1.0]])  # before the segment, on the track
    sel, _ = nr.noise_levels(hist, obs, c)
    d_p = h
    le, lm = _npd(c, "sel_db", 9000.0, d_p), _npd(c, "lamax_db", 9000.0, d_p)
    d_lam = 2 / math.pi * V_REF * 10 ** ((le - lm) / 10)
    q = -2000.0  # (O - P1) . u
    assert sel[0] == pytest.approx(le + _fraction_db(q, lam, d_lam), abs=1e-9)
    assert d_lam != pytest.approx(d_p, rel=0.1)  # the choice matters here


def test_dose_response(cfg):
    sel = np.array([40.0, 50.5, 60.5, 300.0])  # indoor 19.5, 30, 40, 279.5 (capped)
    p = nr.percent_awakened(sel, cfg)
    np.testing.assert_allclose(p, [0.0, 0.0, 0.0087 * 10 ** 1.79, 100.0])
    ansi = nr.load_config(CONF, dose_response="ansi2008")
    z = -6.8884 + 0.04444 * 40.0
    assert nr.percent_awakened(np.array([60.5]), ansi)[0] == pytest.approx(100 / (1 + math.exp(-z)))


def test_level_deceleration_by_hand(cfg):
    """Straight, level flight along x at 1 000 m: every node quantity has a closed form."""
    c = cfg
    K, h, length = 101, 1000.0, 40000.0
    P = np.array([np.linspace(-50000.0, -50000.0 + length, 5), np.zeros(5), np.full(5, h)])
    out = nr.evaluate(P, np.array([[0.0, 0.0, 0.0]]), c, nodes=K)
    k = 171233.0 * (288.0 - 0.006496 * h) ** -2.128
    v_i, v_f = 250 * 0.514444, 148 * 0.514444
    tau = np.linspace(0, 1, K)
    V_I = v_i - (v_i - v_f) * tau
    V_T = k * V_I
    m, S, g = 260000.0, 511.0, 9.80665
    qS = 0.5 * 1.225 * V_I ** 2 * S
    cl = m * g / qS
    np.testing.assert_allclose(out["v_t_ms"], V_T, rtol=1e-12)
    np.testing.assert_allclose(out["gamma_rad"], 0.0, atol=1e-15)
    np.testing.assert_allclose(out["mu_rad"], 0.0, atol=1e-15)
    np.testing.assert_allclose(out["cl"], cl, rtol=1e-12)
    conf = out["configuration"]
    assert conf[0] == 0 and conf[-1] == 4
    # first node (250 kt, clean) and last (148 kt, flaps 20)
    assert out["alpha_deg"][0] == pytest.approx((cl[0] - 0.025) / 0.075 - 2)
    assert out["alpha_deg"][-1] == pytest.approx((cl[-1] - 0.25) / 0.1 - 2)
    cd_last = 0.04696 * cl[-1] ** 2 - 0.0112 * cl[-1] + 0.0723
    thrust_last = m * k * (-(v_i - v_f) * V_T[-1] / length) + qS[-1] * cd_last
    assert out["thrust_n"][-1] == pytest.approx(thrust_last, rel=1e-12)
    # exact flight time L ln(V_i/V_f) / (k (V_i - V_f)); trapezoid error O(1/K^2)
    t_exact = length * math.log(v_i / v_f) / (k * (v_i - v_f))
    assert out["flight_time_s"] == pytest.approx(t_exact, rel=1e-4)
    assert out["violation_gamma"].max() == pytest.approx(0.0, abs=1e-15)  # level: on the bound
    assert out["violation_bank"].max() == pytest.approx(-1.0)
    assert np.all(np.isneginf(out["violation_time"]))


def test_configuration_switch_speed_goes_to_slower_configuration(cfg):
    c = copy.deepcopy(cfg)
    c["scenario"]["initial"]["v_kt"] = 250.0
    c["scenario"]["final"]["v_kt"] = 150.0
    P = nr.straight_line_control_points(c, 3)
    out = nr.evaluate(P, np.array([[0.0, 0.0, 0.0]]), c, nodes=101)
    v_kt = 250.0 - 100.0 * out["tau"]
    expected = np.select([v_kt > 218, v_kt > 198, v_kt > 178, v_kt > 158], [0, 1, 2, 3], 4)
    np.testing.assert_array_equal(out["configuration"], expected)
    at = {218.0: 1, 198.0: 2, 178.0: 3, 158.0: 4}
    for v, conf in at.items():
        idx = np.nonzero(v_kt == v)[0]
        assert idx.size == 1 and out["configuration"][idx[0]] == conf


def test_straight_line_default_on_a_few_observers(cfg):
    P = nr.straight_line_control_points(cfg, 6)
    obs = np.array([[-40000.0, 5000.0, 3000.0], [-20000.0, 0.0, 3000.0], [0.0, -10000.0, 3000.0]])
    out = nr.evaluate(P, obs, cfg)
    assert np.all(np.isfinite(out["sel_db"])) and np.all(np.isfinite(out["lamax_db"]))
    assert np.isfinite(out["awakenings"]) and out["awakenings"] > 0
    assert not out["feasible"]
    # a straight line at constant tau-speed: constant gamma, no bank, thrust below idle at first
    dh = 609.6 - 3048.0
    dxy = math.hypot(-11341.0 + 57869.0, 12000.0)
    np.testing.assert_allclose(out["gamma_rad"], math.atan2(dh, dxy), rtol=1e-12)
    np.testing.assert_allclose(out["mu_rad"], 0.0, atol=1e-12)
    assert out["max_violation"] == pytest.approx(out["violation_thrust"].max())
    assert out["violation_thrust"][0] > 0
    # flight time against a fine quadrature of |r'|/V_T
    fine = nr.inverse_dynamics(P, cfg, nodes=20001)
    assert out["flight_time_s"] == pytest.approx(fine["flight_time_s"], rel=1e-4)
    assert out["t_s"][-1] == out["flight_time_s"]
    for key in ("tau", "t_s", "x_m", "alpha_deg", "thrust_n", "configuration", "violation_alpha",
                "violation_thrust", "violation_bank", "violation_gamma", "violation_time"):
        assert out[key].shape == (201,)


def test_not_finite_is_infeasible_with_inf(cfg):
    P = nr.straight_line_control_points(cfg, 4)
    P[2, 2] = 1e6  # above the ISA formula's validity: k(h) is NaN
    out = nr.evaluate(P, np.array([[0.0, 0.0, 3000.0]]), cfg, nodes=21)
    assert out["max_violation"] == np.inf and not out["feasible"] and out["awakenings"] == np.inf


def test_recovered_controls_satisfy_the_equations_of_motion(cfg):
    """Curved, descending, decelerating path: finite differences in time of V_T, gamma and chi
    against the point-mass equations (paper eq. 24) with the recovered L, mu, T and D."""
    P = nr.straight_line_control_points(cfg, 6)
    P[1, 2:5] += [8000.0, -6000.0, 3000.0]
    P[2, 2:5] += [-300.0, 200.0, -100.0]
    out = nr.inverse_dynamics(P, cfg, nodes=4001)
    m, S, g = 260000.0, 511.0, 9.80665
    t, V, gam, chi = out["t_s"], out["v_t_ms"], out["gamma_rad"], out["chi_rad"]
    qS = 0.5 * 1.225 * out["v_i_ms"] ** 2 * S
    L, D, T, mu = qS * out["cl"], qS * out["cd"], out["thrust_n"], out["mu_rad"]
    inner = slice(5, -5)
    dVdt = np.gradient(V, t)[inner]
    dgdt = np.gradient(gam, t)[inner]
    dcdt = np.gradient(np.unwrap(chi), t)[inner]
    np.testing.assert_allclose(m * dVdt, (T - D - m * g * np.sin(gam))[inner], atol=20.0)
    np.testing.assert_allclose(m * V[inner] * dgdt, (L * np.cos(mu) - m * g * np.cos(gam))[inner],
                               atol=50.0)
    np.testing.assert_allclose(m * V[inner] * np.cos(gam[inner]) * dcdt, (L * np.sin(mu))[inner],
                               atol=50.0)
    assert np.abs(mu).max() > np.radians(2)  # the path really turns
    # the path speed is V_T
    speed = np.hypot(np.hypot(np.gradient(out["x_m"], t), np.gradient(out["y_m"], t)),
                     np.gradient(out["h_m"], t))
    np.testing.assert_allclose(speed[inner], V[inner], rtol=1e-6)
