"""Close the loop: fly the recovered controls through the time-domain equations of motion.

The package recovers alpha, mu and T from the path without integrating anything (docs/model.md
section 4). Here the point-mass equations of the paper (eq. 24) are integrated forward in time,
in float64 NumPy written out in this file, with those controls; the integrated path must land on
the parameterised one at every node.

The controls jump where the flaps change, so each configuration phase is integrated on its own,
from the path's state at the phase's first node, with the controls interpolated in time (local
cubic through the four nearest nodes of the phase) between that phase's nodes only.

The node times are the exact t(tau) = int |r'|/V_T dtau (fine Simpson quadrature, done here);
the package's own trapezoidal t_s is checked against them separately (its O(1/K^2) error,
about 0.04 s at K = 201, would by itself shift the positions by metres).
"""

from __future__ import annotations

import math
from math import comb

import jax.numpy as jnp
import numpy as np
import pytest

from jaxarrival.evaluate import evaluate_trajectory

KT = 0.514444
M, S, G, RHO0 = 260000.0, 511.0, 9.80665, 1.225
V_I, V_F = 250.0 * KT, 148.0 * KT
NODES = 201
SUBSTEPS = 8  # RK4 steps per node interval (about 0.4 s each)
# docs/model.md section 5: C_L = a (alpha + 2) + b, C_D = c2 C_L^2 + c1 C_L + c0
AERO = [
    (0.075, 0.025, (0.10370, -0.0454, 0.0233)),
    (0.100, -0.200, (0.07180, -0.0307, 0.0299)),
    (0.095, -0.065, (0.05710, -0.0129, 0.0344)),
    (0.0975, 0.035, (0.07260, -0.0424, 0.0463)),
    (0.100, 0.250, (0.04696, -0.0112, 0.0723)),
]


def rho(h):
    k = 171233.0 * (288.0 - 0.006496 * h) ** -2.128
    return RHO0 / k**2


def eom(state, controls, aero):
    """Paper eq. 24: d/dt (x, y, h, V_T, gamma, chi) for controls (alpha_deg, mu, T)."""
    x, y, h, v, gam, chi = state
    alpha, mu, thrust = controls
    a, b, (c2, c1, c0) = aero
    qs = 0.5 * rho(h) * v * v * S
    cl = a * (alpha + 2.0) + b
    lift, drag = qs * cl, qs * (c2 * cl * cl + c1 * cl + c0)
    return np.array([
        v * math.cos(gam) * math.cos(chi),
        v * math.cos(gam) * math.sin(chi),
        v * math.sin(gam),
        (thrust - drag - M * G * math.sin(gam)) / M,
        (lift * math.cos(mu) - M * G * math.cos(gam)) / (M * v),
        lift * math.sin(mu) / (M * v * math.cos(gam)),
    ])


def cubic_interpolant(t_nodes, values):
    """Local cubic Lagrange interpolation through the four nearest nodes (within the phase)."""
    t_nodes, values = np.asarray(t_nodes), np.asarray(values)

    def at(t):
        i = int(np.clip(np.searchsorted(t_nodes, t) - 2, 0, len(t_nodes) - 4))
        ts, vs = t_nodes[i:i + 4], values[..., i:i + 4]
        out = 0.0
        for a in range(4):
            w = 1.0
            for b in range(4):
                if b != a:
                    w *= (t - ts[b]) / (ts[a] - ts[b])
            out = out + w * vs[..., a]
        return out

    return at


def exact_node_times(cp, nodes, refine=64):
    """t(tau_k) = int_0^tau_k |r'| / V_T dtau by Simpson's rule on a grid 64 times finer."""
    n = cp.shape[1] - 1
    tau = np.linspace(0.0, 1.0, (nodes - 1) * refine + 1)
    i = np.arange(n)
    b1 = np.array([comb(n - 1, int(j)) for j in i]) * tau[:, None] ** i * (1 - tau[:, None]) ** (n - 1 - i)
    i = np.arange(n + 1)
    b0 = np.array([comb(n, int(j)) for j in i]) * tau[:, None] ** i * (1 - tau[:, None]) ** (n - i)
    speed = np.linalg.norm(n * np.diff(cp, axis=1) @ b1.T, axis=0)
    h = cp[2] @ b0.T
    v_t = 171233.0 * (288.0 - 0.006496 * h) ** -2.128 * (V_I - (V_I - V_F) * tau)
    f = speed / v_t
    step = tau[1] - tau[0]
    pairs = step / 3 * (f[:-2:2] + 4 * f[1:-1:2] + f[2::2])  # Simpson over each pair of steps
    t = np.concatenate([[0.0], np.cumsum(pairs)])
    return t[:: refine // 2]


@pytest.fixture(scope="module")
def report(model, feasible_cp):
    return evaluate_trajectory(feasible_cp, np.array([[0.0, 0.0, 1.0]]), model, nodes=NODES,
                               dtype=jnp.float64)


def test_the_trajectory_is_smooth_curved_banked_and_feasible(report):
    st = report.states
    assert report.feasible and report.max_violation < -0.01
    assert np.degrees(st.mu_rad).max() > 5.0 and np.degrees(st.mu_rad).min() < -15.0
    assert np.ptp(np.unwrap(st.chi_rad)) > math.radians(60)
    np.testing.assert_array_equal(np.unique(st.configuration), [0, 1, 2, 3, 4])


def test_trapezoidal_node_times_are_close_to_the_exact_ones(report, feasible_cp):
    t = exact_node_times(feasible_cp, NODES)
    assert t.shape == (NODES,)
    err = np.abs(report.states.t_s - t)
    assert err.max() < 0.1            # the trapezoid's O(1/K^2) error
    assert err.max() > 1e-4           # ... which is why the exact times are used below


def test_integrated_path_lands_on_the_parameterised_one(report, feasible_cp):
    st = report.states
    t_nodes = exact_node_times(feasible_cp, NODES)
    controls = np.stack([st.alpha_deg, st.mu_rad, st.thrust_n])
    conf = st.configuration
    worst_pos, worst_speed_kt, worst_gamma = 0.0, 0.0, 0.0
    checked = 0
    for c in np.unique(conf):
        idx = np.nonzero(conf == c)[0]
        assert np.all(np.diff(idx) == 1) and idx.size >= 4  # one contiguous phase
        u_of_t = cubic_interpolant(t_nodes[idx], controls[:, idx])
        j0 = idx[0]
        state = np.array([st.x_m[j0], st.y_m[j0], st.h_m[j0], st.v_t_ms[j0], st.gamma_rad[j0],
                          st.chi_rad[j0]])
        for a, b in zip(idx[:-1], idx[1:]):
            dt = (t_nodes[b] - t_nodes[a]) / SUBSTEPS
            t = t_nodes[a]
            for _ in range(SUBSTEPS):
                k1 = eom(state, u_of_t(t), AERO[c])
                k2 = eom(state + 0.5 * dt * k1, u_of_t(t + 0.5 * dt), AERO[c])
                k3 = eom(state + 0.5 * dt * k2, u_of_t(t + 0.5 * dt), AERO[c])
                k4 = eom(state + dt * k3, u_of_t(t + dt), AERO[c])
                state = state + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
                t += dt
            pos = math.dist(state[:3], (st.x_m[b], st.y_m[b], st.h_m[b]))
            worst_pos = max(worst_pos, pos)
            worst_speed_kt = max(worst_speed_kt, abs(state[3] - st.v_t_ms[b]) / KT)
            worst_gamma = max(worst_gamma, abs(state[4] - st.gamma_rad[b]))
            checked += 1
    assert checked == NODES - 5  # every node but the first of each of the five phases
    # the issue asks for 1 m and 0.01 kt; the loop closes 100 times better than that (5 mm,
    # 4e-5 kt), so the bounds are 10 times tighter than asked: a 0.1 % error in the thrust
    # (0.56 m, 0.0065 kt) fails here.
    assert worst_pos < 0.1, f"position off by {worst_pos:.3f} m"
    assert worst_speed_kt < 0.001, f"speed off by {worst_speed_kt:.5f} kt"
    assert worst_gamma < 2e-5
