"""Inverse dynamics: from the Bernstein path to every state and control at the nodes.

docs/model.md section 4 (paper eqs. 3-4, 16, 24). Nothing is integrated in time: each quantity is an
explicit function of the control points. Pure functions of arrays; ``jit``/``vmap`` friendly.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from jaxarrival.model.aircraft import Aircraft, node_configuration, rated_thrust_per_engine_n
from jaxarrival.model.atmosphere import Atmosphere, tas_factor
from jaxarrival.model.bernstein import BernsteinBasis
from jaxarrival.units import KT_TO_MS, LBF_TO_N


class Scenario(NamedTuple):
    """End points and speeds of the arrival, SI (conf/scenario)."""

    x_initial_m: float
    y_initial_m: float
    h_initial_m: float
    v_initial_ms: float
    x_final_m: float
    y_final_m: float
    h_final_m: float
    v_final_ms: float


class Constraints(NamedTuple):
    """Path and control bounds (conf/constraints); alpha and thrust bounds come with the aircraft."""

    bank_max_rad: float
    gamma_min_rad: float
    gamma_max_rad: float
    flight_time_max_s: float  # +inf when off
    # established on the final approach course at the end point (docs/model.md section 6; off: inf)
    established_heading_max_rad: float = float("inf")  # |chi_K| bound (the course is chi = 0)
    established_gamma_min_rad: float = float("-inf")   # flight-path angle bounds at the end point
    established_gamma_max_rad: float = float("inf")
    # A departure (jaxarrival.operations.departure; None: an arrival's single bank limit and no
    # course to hold): PANS-OPS's bank limits by height, and the runway course held below the
    # earliest turn height (a straight departure: the track within a tolerance of the runway's).
    bank_band_top_m: tuple = None    # (B,) heights above the field below which ...
    bank_band_max_rad: tuple = None  # (B,) ... each bank limit holds (bank_max_rad above them all)
    course_rad: float = None         # the runway's take-off course in the runway frame, radians
    straight_below_m: float = None   # the earliest turn height above the field, m
    straight_heading_max_rad: float = None  # the largest |track - course| below it, radians


class NodeGrid(NamedTuple):
    """What the K nodes share for every trajectory: tau, speed and flap configuration.

    The configuration of a node depends on its speed only, and the speed on tau only (eq. 16), so
    the per-node aerodynamic coefficients are gathered once, on the host.
    """

    tau: jax.Array            # (K,)
    v_i_ms: jax.Array         # (K,) indicated airspeed, m/s
    configuration: jax.Array  # (K,) int32 index into the aircraft's configurations
    cl_slope_per_deg: jax.Array  # (K,)
    cl_offset: jax.Array      # (K,)
    alpha_min_deg: jax.Array  # (K,)
    alpha_max_deg: jax.Array  # (K,)
    cd: jax.Array             # (K, 3)


class NodeStates(NamedTuple):
    """States and controls at the K nodes of one trajectory (SI; angles in radians except alpha)."""

    t_s: jax.Array         # (K,) time since the start
    x_m: jax.Array         # (K,)
    y_m: jax.Array         # (K,)
    h_m: jax.Array         # (K,)
    v_i_ms: jax.Array      # (K,) indicated airspeed
    v_t_ms: jax.Array      # (K,) true airspeed
    gamma_rad: jax.Array   # (K,) flight-path angle
    chi_rad: jax.Array     # (K,) heading, from +x toward +y
    alpha_deg: jax.Array   # (K,) angle of attack, degrees
    mu_rad: jax.Array      # (K,) bank angle, positive banks left (turns toward +y)
    thrust_n: jax.Array    # (K,) total thrust, all engines
    lift_n: jax.Array      # (K,)
    drag_n: jax.Array      # (K,)
    cl: jax.Array          # (K,)
    cd: jax.Array          # (K,)
    configuration: jax.Array  # (K,) int32
    flight_time_s: jax.Array  # () trapezoidal integral of dt/dtau


class Violations(NamedTuple):
    """Signed, normalised constraint violations at the nodes (docs/model.md section 6).

    Each is the distance beyond the nearer bound divided by the width of the range (bank: by its
    limit): positive when violated, negative inside (then it is the margin left), 0 on a bound.
    """

    alpha: jax.Array   # (K,) against the node's configuration range
    thrust: jax.Array  # (K,) thrust per engine against [idle, rated]
    bank: jax.Array    # (K,) |mu| against the bank limit
    gamma: jax.Array   # (K,) against [gamma_min, gamma_max]
    time: jax.Array    # () flight time against its upper bound; -inf when off
    established: jax.Array  # () on course: an arrival's end point's heading and flight-path
                            # angle, a departure's track below the earliest turn height; -inf off


VIOLATION_KINDS = Violations._fields


def make_node_grid(
    nodes: int,
    v_initial_kt: float,
    v_final_kt: float,
    v_min_kt,
    aircraft: Aircraft,
    kt_to_ms: float,
    dtype=np.float32,
) -> NodeGrid:
    """Build the node grid: tau_k = k/(K-1), V_I (eq. 16) and the configuration of each node.

    Args:
        nodes: K.
        v_initial_kt, v_final_kt: indicated airspeed at the start and the end, knots.
        v_min_kt: (C,) lower speed bound of each configuration, knots.
        aircraft: the aircraft (its per-configuration coefficients are gathered per node).
        kt_to_ms: the knot in m/s.
    """
    tau = np.linspace(0.0, 1.0, nodes)
    v_i = (v_initial_kt - (v_initial_kt - v_final_kt) * tau) * kt_to_ms
    conf = node_configuration(nodes, v_initial_kt, v_final_kt, v_min_kt)
    pick = lambda a: jnp.asarray(np.asarray(a)[conf], dtype=dtype)  # noqa: E731
    return NodeGrid(
        tau=jnp.asarray(tau, dtype=dtype),
        v_i_ms=jnp.asarray(v_i, dtype=dtype),
        configuration=jnp.asarray(conf),
        cl_slope_per_deg=pick(aircraft.cl_slope_per_deg),
        cl_offset=pick(aircraft.cl_offset),
        alpha_min_deg=pick(aircraft.alpha_min_deg),
        alpha_max_deg=pick(aircraft.alpha_max_deg),
        cd=pick(aircraft.cd),
    )


def _trapezoid_cumulative(f: jax.Array, dx: jax.Array) -> jax.Array:
    """Cumulative trapezoidal integral of f (K,) on a uniform grid of step dx; starts at 0."""
    inc = 0.5 * (f[1:] + f[:-1]) * dx
    return jnp.concatenate([jnp.zeros((1,), f.dtype), jnp.cumsum(inc)])


def node_states(
    control_points_m: jax.Array,
    basis: BernsteinBasis,
    grid: NodeGrid,
    aircraft: Aircraft,
    atm: Atmosphere,
) -> NodeStates:
    """Every state and control at the nodes of one trajectory (docs/model.md section 4).

    Args:
        control_points_m: (3, n+1) control points of x, y, h in metres, end points included.
        basis: Bernstein matrices for order n at the K nodes.
        grid: node speeds and configurations.

    Returns:
        NodeStates of shape (K,) each. A path the physics cannot fly (zero path speed, vertical
        tangent, altitude above the ISA model's range) gives non-finite entries; the callers turn
        those into an infeasible trajectory with max_violation = +inf.
    """
    r = control_points_m @ basis.value.T    # (3, K)
    r1 = control_points_m @ basis.first.T   # dr/dtau
    r2 = control_points_m @ basis.second.T  # d2r/dtau2
    return path_states(r, r1, r2, grid, aircraft, atm)


def path_states(r: jax.Array, r1: jax.Array, r2: jax.Array, grid: NodeGrid, aircraft: Aircraft,
                atm: Atmosphere) -> NodeStates:
    """Every state and control at the nodes of any path given by its position and its first and
    second tau-derivatives at the nodes (:func:`node_states` for a Bernstein path; a procedure's
    legs for :mod:`jaxarrival.procedure`).

    Args:
        r, r1, r2: (3, K) x, y, h in m, dr/dtau and d2r/dtau2 in m, at the grid's nodes.
    """
    m, g = aircraft.mass_kg, atm.g_m_s2
    x, y, h = r
    xp, yp, hp = r1
    xpp, ypp, hpp = r2

    speed_tau = jnp.sqrt(xp**2 + yp**2 + hp**2)  # |r'|, m per unit tau
    rho_h = jnp.sqrt(xp**2 + yp**2)
    rho_h_p = (xp * xpp + yp * ypp) / rho_h

    v_i = grid.v_i_ms
    k, dk_dh = tas_factor(h, atm)
    v_t = k * v_i
    tau_dot = v_t / speed_tau  # 1/s
    dt_dtau = speed_tau / v_t
    dtau = grid.tau[1] - grid.tau[0]
    t = _trapezoid_cumulative(dt_dtau, dtau)

    gamma = jnp.arctan2(hp, rho_h)
    chi = jnp.arctan2(yp, xp)
    gamma_dot = tau_dot * (hpp * rho_h - hp * rho_h_p) / (rho_h**2 + hp**2)
    chi_dot = tau_dot * (xp * ypp - yp * xpp) / rho_h**2

    v_i_dot = -(grid.v_i_ms[0] - grid.v_i_ms[-1]) * tau_dot
    h_dot = v_t * jnp.sin(gamma)
    v_t_dot = k * v_i_dot + dk_dh * v_i * h_dot  # eq. 4

    l_cos_mu = m * v_t * gamma_dot + m * g * jnp.cos(gamma)
    l_sin_mu = m * v_t * jnp.cos(gamma) * chi_dot
    lift = jnp.sqrt(l_cos_mu**2 + l_sin_mu**2)
    mu = jnp.arctan2(l_sin_mu, l_cos_mu)

    qs = 0.5 * atm.rho0_kg_m3 * v_i**2 * aircraft.wing_area_m2
    cl = lift / qs
    alpha = (cl - grid.cl_offset) / grid.cl_slope_per_deg - 2.0
    cd = (grid.cd[:, 0] * cl + grid.cd[:, 1]) * cl + grid.cd[:, 2]
    drag = qs * cd
    thrust = m * v_t_dot + drag + m * g * jnp.sin(gamma)

    return NodeStates(
        t_s=t, x_m=x, y_m=y, h_m=h, v_i_ms=v_i, v_t_ms=v_t, gamma_rad=gamma, chi_rad=chi,
        alpha_deg=alpha, mu_rad=mu, thrust_n=thrust, lift_n=lift, drag_n=drag, cl=cl, cd=cd,
        configuration=grid.configuration, flight_time_s=t[-1],
    )


def _outside(v: jax.Array, lo, hi) -> jax.Array:
    """max(lo - v, v - hi) / (hi - lo): signed normalised distance beyond the nearer bound."""
    return jnp.maximum(lo - v, v - hi) / (hi - lo)


def thrust_limits_per_engine_n(states: NodeStates, aircraft: Aircraft, atm: Atmosphere | None):
    """(idle, maximum) thrust per engine at the nodes, N: the aircraft's constants, or for an ANP
    type its Doc 29 ratings at each node's speed and altitude (docs/ANP_MODEL.md section 4)."""
    lo, hi = aircraft.thrust_per_engine_min_n, aircraft.thrust_per_engine_max_n
    if aircraft.thrust_max_coeffs is None:
        return lo, hi
    def rated(c):
        return rated_thrust_per_engine_n(c, states.v_i_ms, states.h_m, atm, KT_TO_MS, LBF_TO_N)

    hi = rated(aircraft.thrust_max_coeffs)
    if aircraft.thrust_idle_coeffs is not None:
        lo = rated(aircraft.thrust_idle_coeffs)
    if aircraft.thrust_climb_coeffs is not None:  # a departure: the limits in force by height
        below = states.h_m <= aircraft.cutback_h_m
        hi = jnp.where(below, hi, rated(aircraft.thrust_climb_coeffs))
        lo = jnp.where(below, rated(aircraft.thrust_takeoff_floor_coeffs), lo)
    return lo, hi


def violations(
    states: NodeStates, grid: NodeGrid, aircraft: Aircraft, constraints: Constraints,
    atm: Atmosphere | None = None,
) -> Violations:
    """Signed, normalised violation of each constraint at each node (docs/model.md section 6).

    ``atm`` is needed only by an aircraft with Doc 29 thrust ratings (an ANP type).
    """
    thrust_e = states.thrust_n / aircraft.engines
    thrust_lo, thrust_hi = thrust_limits_per_engine_n(states, aircraft, atm)
    if np.isfinite(constraints.flight_time_max_s):
        time = (states.flight_time_s - constraints.flight_time_max_s) / constraints.flight_time_max_s
    else:
        time = jnp.full((), -jnp.inf, states.flight_time_s.dtype)
    if np.isfinite(constraints.established_heading_max_rad):
        # the runway course is chi = 0 in the runway frame; chi is in (-pi, pi]
        heading = ((jnp.abs(states.chi_rad[-1]) - constraints.established_heading_max_rad)
                   / constraints.established_heading_max_rad)
        gamma_end = _outside(states.gamma_rad[-1], constraints.established_gamma_min_rad,
                             constraints.established_gamma_max_rad)
        established = jnp.maximum(heading, gamma_end)
    else:
        established = jnp.full((), -jnp.inf, states.chi_rad.dtype)
    bank_max = constraints.bank_max_rad
    if constraints.bank_band_top_m is not None:  # a departure: the limit of each node's height
        for top, most in zip(constraints.bank_band_top_m[::-1], constraints.bank_band_max_rad[::-1]):
            bank_max = jnp.where(states.h_m < top, most, bank_max)
    if constraints.course_rad is not None:  # a departure: on the runway course below turn height
        off = jnp.abs(jnp.remainder(states.chi_rad - constraints.course_rad + jnp.pi, 2 * jnp.pi) - jnp.pi)
        tol = constraints.straight_heading_max_rad
        below = jnp.where(states.h_m < constraints.straight_below_m, (off - tol) / tol, -jnp.inf)
        established = jnp.maximum(established, jnp.max(below))
    return Violations(
        alpha=_outside(states.alpha_deg, grid.alpha_min_deg, grid.alpha_max_deg),
        thrust=_outside(thrust_e, thrust_lo, thrust_hi),
        bank=(jnp.abs(states.mu_rad) - bank_max) / bank_max,
        gamma=_outside(states.gamma_rad, constraints.gamma_min_rad, constraints.gamma_max_rad),
        time=time,
        established=established,
    )


def states_finite(states: NodeStates) -> jax.Array:
    """() bool: every node quantity of the trajectory is finite."""
    leaves = [a for name, a in states._asdict().items() if name != "configuration"]
    return jnp.all(jnp.stack([jnp.all(jnp.isfinite(a)) for a in leaves]))


def max_violation(viol: Violations, finite: jax.Array) -> jax.Array:
    """() largest violation over nodes and kinds; +inf when the trajectory is not finite."""
    worst = jnp.max(jnp.stack([jnp.max(v) for v in viol]))
    return jnp.where(finite & jnp.isfinite(worst), worst, jnp.inf)
