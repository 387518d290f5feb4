"""Inverse dynamics, flap configuration, trapezoidal time and violations (docs/model.md sections 3-6)."""

from __future__ import annotations

import math
from math import comb

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxarrival.model.aircraft import configuration_index, node_configuration
from jaxarrival.model.bernstein import make_basis
from jaxarrival.model.dynamics import (
    Constraints, NodeStates, make_node_grid, max_violation, node_states, states_finite, violations,
)

KT = 0.514444
LBF = 4.448222
M, S, G, RHO0 = 260000.0, 511.0, 9.80665, 1.225
V_I, V_F = 250.0 * KT, 148.0 * KT
# docs/model.md section 5: (v_min_kt, cl slope, cl offset, alpha range, cd)
CONFS = [
    (218.0, 0.075, 0.025, (2.0, 8.5), (0.10370, -0.0454, 0.0233)),
    (198.0, 0.100, -0.200, (5.0, 10.5), (0.07180, -0.0307, 0.0299)),
    (178.0, 0.095, -0.065, (5.0, 12.0), (0.05710, -0.0129, 0.0344)),
    (158.0, 0.0975, 0.035, (4.0, 13.5), (0.07260, -0.0424, 0.0463)),
    (148.0, 0.100, 0.250, (2.5, 13.5), (0.04696, -0.0112, 0.0723)),
]


def conf_by_hand(v_kt: float) -> int:
    """up if V > 218, flaps 1 if 198 < V <= 218, ..., flaps 20 if V <= 158 (docs/model.md section 5)."""
    for c, (v_min, *_rest) in enumerate(CONFS[:-1]):
        if v_kt > v_min:
            return c
    return len(CONFS) - 1


def k_isa(h):
    return 171233.0 * (288.0 - 0.006496 * h) ** -2.128


def bernstein(n, tau):
    i = np.arange(n + 1)
    return np.array([comb(n, int(j)) for j in i]) * tau[:, None] ** i * (1 - tau[:, None]) ** (n - i)


def path_by_hand(cp, tau):
    """r, r', r'' of the Bernstein curve from the difference form of docs/model.md section 2."""
    n = cp.shape[1] - 1
    return (cp @ bernstein(n, tau).T, n * np.diff(cp, axis=1) @ bernstein(n - 1, tau).T,
            n * (n - 1) * np.diff(cp, 2, axis=1) @ bernstein(n - 2, tau).T)


_KERNELS: dict = {}


def _kernel(order: int, nodes: int, model):
    key = (order, nodes, id(model))
    if key not in _KERNELS:
        basis = make_basis(order, nodes, jnp.float64)
        grid = make_node_grid(nodes, model.v_initial_kt, model.v_final_kt, model.v_min_kt,
                              model.aircraft, KT, jnp.float64)
        _KERNELS[key] = (basis, grid, model.cast(jnp.float64), model)  # keeps model alive
    return _KERNELS[key][:3]


_node_states = jax.jit(node_states)


def states_for(cp, nodes, model) -> NodeStates:
    basis, grid, m = _kernel(cp.shape[1] - 1, nodes, model)
    st = _node_states(jnp.asarray(cp), basis, grid, m.aircraft, m.atmosphere)
    return NodeStates(*(np.asarray(a) for a in st))


# --------------------------------------------------------------------------------------------
# Flap configuration

def test_k52_puts_node_16_exactly_at_218_kt_in_flaps_1(model):
    conf = node_configuration(52, 250.0, 148.0, model.v_min_kt)
    v_kt = [250.0 - 2.0 * k for k in range(52)]  # 102 kt over 51 intervals
    assert v_kt[16] == 218.0 and v_kt[26] == 198.0 and v_kt[36] == 178.0 and v_kt[46] == 158.0
    np.testing.assert_array_equal(conf, [conf_by_hand(v) for v in v_kt])
    assert conf[15] == 0 and conf[16] == 1  # 218 kt exactly: flaps 1
    assert (conf[26], conf[36], conf[46]) == (2, 3, 4)
    assert model.configuration_names[conf[16]] == "flaps 1"
    # the per-node coefficients are gathered from the node's configuration
    grid = make_node_grid(52, 250.0, 148.0, model.v_min_kt, model.aircraft, KT, jnp.float64)
    np.testing.assert_array_equal(np.asarray(grid.configuration), conf)
    assert float(grid.alpha_min_deg[16]) == 5.0 and float(grid.alpha_max_deg[16]) == 10.5
    assert float(grid.alpha_min_deg[15]) == 2.0
    np.testing.assert_array_equal(np.asarray(grid.cd[16]), CONFS[1][4])
    np.testing.assert_allclose(np.asarray(grid.v_i_ms), np.asarray(v_kt) * KT, rtol=1e-14)


@pytest.mark.parametrize("nodes", [21, 41, 103, 201])
def test_node_configuration_follows_the_rule(model, nodes):
    conf = node_configuration(nodes, 250.0, 148.0, model.v_min_kt)
    from fractions import Fraction
    v = [Fraction(250) - Fraction(102) * Fraction(k, nodes - 1) for k in range(nodes)]
    # exact rational speeds: a node on a switch speed goes to the slower configuration
    np.testing.assert_array_equal(conf, [conf_by_hand(float(x)) for x in v])
    assert conf[0] == 0 and conf[-1] == 4 and np.all(np.diff(conf) >= 0)


def test_configuration_index_at_and_near_switch_speeds(model):
    v_kt = np.array([250.0, 218.001, 218.0, 217.999, 198.0, 178.0, 158.001, 158.0, 148.0, 140.0])
    got = np.asarray(configuration_index(jnp.asarray(v_kt * KT), model.cast(jnp.float64).aircraft))
    np.testing.assert_array_equal(got, [0, 0, 1, 1, 2, 3, 3, 4, 4, 4])


# --------------------------------------------------------------------------------------------
# A level deceleration, all in closed form

def test_level_deceleration_by_hand(model):
    nodes, h, length = 101, 1000.0, 40000.0
    cp = np.array([np.linspace(-50000.0, -50000.0 + length, 5), np.zeros(5), np.full(5, h)])
    st = states_for(cp, nodes, model)
    tau = np.linspace(0.0, 1.0, nodes)
    v_i = V_I - (V_I - V_F) * tau
    k = k_isa(h)
    v_t = k * v_i
    qs = 0.5 * RHO0 * v_i**2 * S
    cl = M * G / qs
    conf = np.array([conf_by_hand(250.0 - 102.0 * t) for t in tau])
    slope = np.array([CONFS[c][1] for c in conf])
    offset = np.array([CONFS[c][2] for c in conf])
    cdc = np.array([CONFS[c][4] for c in conf])
    alpha = (cl - offset) / slope - 2.0
    cd = cdc[:, 0] * cl**2 + cdc[:, 1] * cl + cdc[:, 2]
    tau_dot = v_t / length
    v_t_dot = k * (-(V_I - V_F) * tau_dot)  # h constant: dk/dh term vanishes
    thrust = M * v_t_dot + qs * cd

    np.testing.assert_array_equal(st.configuration, conf)
    np.testing.assert_allclose(st.x_m, -50000.0 + length * tau, rtol=1e-13)
    np.testing.assert_allclose(st.h_m, h, rtol=1e-13)
    np.testing.assert_allclose(st.v_i_ms, v_i, rtol=1e-13)
    np.testing.assert_allclose(st.v_t_ms, v_t, rtol=1e-12)
    np.testing.assert_allclose(st.gamma_rad, 0.0, atol=1e-15)
    np.testing.assert_allclose(st.chi_rad, 0.0, atol=1e-15)
    np.testing.assert_allclose(st.mu_rad, 0.0, atol=1e-15)
    np.testing.assert_allclose(st.lift_n, M * G, rtol=1e-12)
    np.testing.assert_allclose(st.cl, cl, rtol=1e-12)
    np.testing.assert_allclose(st.alpha_deg, alpha, rtol=1e-12)
    np.testing.assert_allclose(st.cd, cd, rtol=1e-12)
    np.testing.assert_allclose(st.drag_n, qs * cd, rtol=1e-12)
    np.testing.assert_allclose(st.thrust_n, thrust, rtol=1e-11)
    # time: the trapezoidal rule of dt/dtau = L / V_T on the nodes; exact t_f in closed form
    dt_dtau = length / v_t
    t_trap = np.concatenate([[0.0], np.cumsum(0.5 * (dt_dtau[1:] + dt_dtau[:-1]) / (nodes - 1))])
    np.testing.assert_allclose(st.t_s, t_trap, rtol=1e-13)
    assert float(st.flight_time_s) == st.t_s[-1]
    t_exact = length * math.log(V_I / V_F) / (k * (V_I - V_F))
    assert float(st.flight_time_s) == pytest.approx(t_exact, rel=2e-5)
    assert float(st.flight_time_s) != pytest.approx(t_exact, rel=1e-9)  # it is the trapezoid


def test_trapezoidal_time_on_a_curved_path_and_its_convergence(model, feasible_cp):
    """t_s is the cumulative trapezoid of |r'|/V_T on the nodes; its error falls as 1/K^2."""
    errors = {}
    fine_tau = np.linspace(0.0, 1.0, 64 * 400 + 1)
    r, r1, _ = path_by_hand(feasible_cp, fine_tau)
    f = np.linalg.norm(r1, axis=0) / (k_isa(r[2]) * (V_I - (V_I - V_F) * fine_tau))
    hstep = fine_tau[1]
    t_exact = hstep / 3 * (f[0] + f[-1] + 4 * f[1:-1:2].sum() + 2 * f[2:-1:2].sum())  # Simpson
    for nodes in (101, 201):
        st = states_for(feasible_cp, nodes, model)
        tau = np.linspace(0.0, 1.0, nodes)
        r, r1, _ = path_by_hand(feasible_cp, tau)
        g = np.linalg.norm(r1, axis=0) / (k_isa(r[2]) * (V_I - (V_I - V_F) * tau))
        t_trap = np.concatenate([[0.0], np.cumsum(0.5 * (g[1:] + g[:-1]) / (nodes - 1))])
        np.testing.assert_allclose(st.t_s, t_trap, rtol=1e-12)
        assert float(st.flight_time_s) == st.t_s[-1]
        errors[nodes] = float(st.flight_time_s) - t_exact
    assert abs(errors[201]) < 0.1
    assert errors[101] / errors[201] == pytest.approx(4.0, rel=0.05)


def test_node_angles_and_speeds_by_hand_on_a_curved_path(model, feasible_cp):
    nodes = 201
    st = states_for(feasible_cp, nodes, model)
    tau = np.linspace(0.0, 1.0, nodes)
    (x, y, h), (xp, yp, hp), (xpp, ypp, hpp) = path_by_hand(feasible_cp, tau)
    np.testing.assert_allclose(np.stack([st.x_m, st.y_m, st.h_m]), [x, y, h], rtol=0, atol=1e-8)
    np.testing.assert_allclose(st.gamma_rad, np.arctan2(hp, np.hypot(xp, yp)), atol=1e-12)
    np.testing.assert_allclose(np.unwrap(st.chi_rad), np.unwrap(np.arctan2(yp, xp)), atol=1e-12)
    v_i = V_I - (V_I - V_F) * tau
    np.testing.assert_allclose(st.v_t_ms, k_isa(h) * v_i, rtol=1e-12)
    # bank from the turn rate: tan(mu) = V_T cos(gamma) chi_dot / (V_T gamma_dot + g cos(gamma))
    tau_dot = st.v_t_ms / np.sqrt(xp**2 + yp**2 + hp**2)
    chi_dot = tau_dot * (xp * ypp - yp * xpp) / (xp**2 + yp**2)
    rho_h = np.hypot(xp, yp)
    gamma_dot = tau_dot * (hpp * rho_h - hp * (xp * xpp + yp * ypp) / rho_h) / (rho_h**2 + hp**2)
    g = st.gamma_rad
    mu = np.arctan2(st.v_t_ms * np.cos(g) * chi_dot, st.v_t_ms * gamma_dot + G * np.cos(g))
    np.testing.assert_allclose(st.mu_rad, mu, atol=1e-12)
    assert np.degrees(np.abs(st.mu_rad)).max() > 10.0  # it really banks
    # positive mu banks left, i.e. turns toward +y: sign(mu) = sign(chi_dot)
    turning = np.abs(chi_dot) > 1e-4
    np.testing.assert_array_equal(np.sign(st.mu_rad[turning]), np.sign(chi_dot[turning]))


# --------------------------------------------------------------------------------------------
# Violations

def _states(alpha, thrust_per_engine_lbf, mu_deg, gamma_deg, flight_time=600.0):
    a = lambda v: jnp.asarray(np.asarray(v, float))  # noqa: E731
    z = a(np.zeros(len(alpha)))
    return NodeStates(
        t_s=z, x_m=z, y_m=z, h_m=z, v_i_ms=z, v_t_ms=z, gamma_rad=a(np.radians(gamma_deg)),
        chi_rad=z, alpha_deg=a(alpha), mu_rad=a(np.radians(mu_deg)),
        thrust_n=a(np.asarray(thrust_per_engine_lbf) * 4 * LBF), lift_n=z, drag_n=z, cl=z, cd=z,
        configuration=jnp.zeros(len(alpha), jnp.int32), flight_time_s=a(flight_time))


def test_violation_normalisation_by_hand(model):
    m = model.cast(jnp.float64)
    # three nodes: 250 kt (clean, alpha in [2, 8.5]), 199 kt (flaps 1, [5, 10.5]), 148 kt (flaps 20)
    grid = make_node_grid(3, 250.0, 148.0, model.v_min_kt, model.aircraft, KT, jnp.float64)
    np.testing.assert_array_equal(np.asarray(grid.configuration), [0, 1, 4])
    st = _states(alpha=[10.0, 5.0, 3.0], thrust_per_engine_lbf=[1000.0, 30000.0, 60000.0],
                 mu_deg=[30.0, -25.0, 5.0], gamma_deg=[1.0, -3.0, -7.5])
    on = Constraints(m.constraints.bank_max_rad, m.constraints.gamma_min_rad,
                     m.constraints.gamma_max_rad, jnp.asarray(500.0))
    viol = violations(st, grid, m.aircraft, on)
    np.testing.assert_allclose(viol.alpha, [(10 - 8.5) / 6.5, 0.0, max(2.5 - 3, 3 - 13.5) / 11.0],
                               atol=1e-12)
    np.testing.assert_allclose(viol.thrust, [(2000 - 1000) / 54750, max(2000 - 30000, 30000 - 56750)
                                             / 54750, (60000 - 56750) / 54750], rtol=1e-10)
    np.testing.assert_allclose(viol.bank, [(30 - 25) / 25, 0.0, (5 - 25) / 25], atol=1e-12)
    np.testing.assert_allclose(viol.gamma, [1 / 6, max(-6 + 3, -3) / 6, 1.5 / 6], atol=1e-12)
    assert float(viol.time) == pytest.approx((600.0 - 500.0) / 500.0)
    worst = float(max_violation(viol, jnp.asarray(True)))
    assert worst == pytest.approx(1.5 / 6)  # gamma at the last node is the worst
    # not finite -> +inf, whatever the margins
    assert float(max_violation(viol, jnp.asarray(False))) == math.inf
    # the time bound off: -inf, and it never decides
    off = viol._replace(time=violations(st, grid, m.aircraft, m.constraints).time)
    assert float(off.time) == -math.inf
    assert float(max_violation(off, jnp.asarray(True))) == pytest.approx(worst)


def test_flight_time_bound_from_the_config(model_for):
    _, on = model_for("constraints.flight_time_max_s=450")
    _, off = model_for()
    assert on.constraints.flight_time_max_s == 450.0 and off.constraints.flight_time_max_s == math.inf
    grid = make_node_grid(3, 250.0, 148.0, on.v_min_kt, on.aircraft, KT, jnp.float64)
    st = _states([5.0, 6.0, 7.0], [3000.0] * 3, [0.0] * 3, [-3.0] * 3, flight_time=540.0)
    m = on.cast(jnp.float64)
    assert float(violations(st, grid, m.aircraft, m.constraints).time) == pytest.approx(0.2)


def test_states_finite_flags_nan_and_inf():
    st = _states([5.0, 5.0], [3000.0, 3000.0], [0.0, 0.0], [-3.0, -3.0])
    assert bool(states_finite(st))
    assert not bool(states_finite(st._replace(cl=jnp.asarray([1.0, np.nan]))))
    assert not bool(states_finite(st._replace(flight_time_s=jnp.asarray(np.inf))))


def test_non_finite_physics_is_infinite_not_nan(model, feasible_cp):
    """All control points identical: zero path speed; above the ISA formula's range: k is NaN."""
    still = np.repeat(feasible_cp[:, :1], 7, axis=1)
    st = states_for(still, 21, model)
    assert np.isnan(st.alpha_deg[0]) and np.isnan(st.thrust_n[0])  # 0/0 at the first node
    high = feasible_cp.copy()
    high[2, 3] = 1e6
    st_high = states_for(high, 21, model)
    assert not np.all(np.isfinite(st_high.v_t_ms))  # 288 - 0.006496 h < 0
    _, grid, m = _kernel(6, 21, model)
    for s in (st, st_high):
        s = NodeStates(*(jnp.asarray(a) for a in s))
        viol = violations(s, grid, m.aircraft, m.constraints)
        assert not bool(states_finite(s))
        assert float(max_violation(viol, states_finite(s))) == math.inf
