"""The trajectory kernel: control points -> node states -> violations -> noise segments.

One trajectory and one observer tile at a time; :mod:`jaxarrival.evaluate.batch` and
:mod:`jaxarrival.evaluate.single` map it over populations and observers, and the polish
differentiates it.
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from jaxarrival.errors import InputError
from jaxarrival.model.bernstein import BernsteinBasis, make_basis
from jaxarrival.model.build import Model
from jaxarrival.model.cost import awakenings as awakenings_of
from jaxarrival.model.dynamics import (
    NodeGrid,
    make_node_grid,
    max_violation,
    node_states,
    path_states,
    states_finite,
    violations,
)
from jaxarrival.model.aircraft import corrected_thrust_per_engine_lbf
from jaxarrival.model.fuel import fuel_burnt_kg, fuel_flow_kg_s
from jaxarrival.model.noise import NPDThrust, make_segments
from jaxarrival.units import KT_TO_MS, LBF_TO_N


class Observers(NamedTuple):
    """Observers on the ground, runway frame."""

    x_m: jax.Array        # (N,)
    y_m: jax.Array        # (N,)
    residents: jax.Array  # (N,)


def as_observers(population, dtype=jnp.float32) -> Observers:
    """Observers from anything with x_m, y_m, residents (a Population) or an (N, 3) array."""
    if hasattr(population, "x_m"):
        x, y, r = population.x_m, population.y_m, population.residents
    else:
        arr = np.asarray(population, dtype=np.float64)
        if arr.ndim != 2 or arr.shape[1] != 3:
            raise InputError(f"observers: expected an (N, 3) array of x_m, y_m, residents, "
                             f"got shape {arr.shape}")
        x, y, r = arr.T
    return Observers(*(jnp.asarray(np.asarray(a, dtype=np.float64), dtype=dtype) for a in (x, y, r)))


def straight_line_control_points(model: Model, order: int) -> np.ndarray:
    """The default trajectory: control points evenly spaced on the line between the end points.

    Returns:
        (3, order+1) control points, metres. (It is infeasible: the straight line flies the whole
        deceleration at one flight-path angle, which the thrust and alpha limits do not allow.)
    """
    ends = model.end_points_m
    s = np.linspace(0.0, 1.0, order + 1)
    return ends[:, :1] + (ends[:, 1:] - ends[:, :1]) * s


def npd_segments_plain(seg, st, model):
    """The NPD entered with the net thrust per engine F_n (the paper's table)."""
    return seg


def npd_segments_corrected(seg, st, model):
    """The NPD entered with the corrected net thrust per engine F_n/delta (Doc 29; ANP types,
    docs/ANP_MODEL.md section 5)."""
    return seg._replace(thrust_per_engine_lbf=corrected_thrust_per_engine_lbf(
        st.thrust_n, st.h_m, model.aircraft.engines, model.atmosphere, LBF_TO_N))


NPD_THRUST = {NPDThrust.PLAIN: npd_segments_plain, NPDThrust.CORRECTED: npd_segments_corrected}
"""``aircraft.npd_thrust``: the thrust the NPD table is entered with, chosen when a kernel is built."""


class Kernel(NamedTuple):
    """What a trajectory kernel is built from: the basis, the node grid, the model in its dtype."""

    basis: BernsteinBasis
    grid: NodeGrid
    model: Model  # cast to the kernel's dtype
    npd_segments: Callable = npd_segments_plain  # (segments, states, model) -> the NPD's thrust


def tile_observers(obs: Observers, tile: int) -> Observers:
    """Observers cut into tiles of at most ``tile`` for memory-bounded maps over the observers.

    Args:
        obs: (N,) observers.
        tile: most observers per tile (>= 1; more than N gives one tile of N).

    Returns:
        Observers of shape (T, t), T = ceil(N / tile) tiles of t = ceil(N / T) observers,
        row-major in the original order. The padding repeats the first observer with no residents, so it adds nothing to awakenings;
        ``.reshape(-1)[:N]`` of a per-tile result gives the per-observer result.
    """
    n_obs = int(obs.x_m.shape[0])
    if int(tile) < 1:
        raise InputError(f"observer_tile: must be at least 1, got {tile!r}")
    n_tiles = -(-n_obs // min(int(tile), n_obs))
    tile = -(-n_obs // n_tiles)  # tiles as even as can be: at most n_tiles - 1 padded observers
    pad = n_tiles * tile - n_obs

    def cut(a, fill):
        return jnp.concatenate([a, jnp.broadcast_to(fill, (pad,))]).reshape(n_tiles, tile)

    return Observers(cut(obs.x_m, obs.x_m[0]), cut(obs.y_m, obs.y_m[0]),
                     cut(obs.residents, jnp.zeros((), obs.residents.dtype)))


def make_kernel(model: Model, order: int, nodes: int, dtype) -> Kernel:
    """The basis, node grid and model cast for one (order, K, dtype)."""
    return Kernel(
        basis=make_basis(order, nodes, dtype),
        grid=make_node_grid(nodes, model.v_initial_kt, model.v_final_kt, model.v_min_kt,
                            model.aircraft, KT_TO_MS, dtype),
        model=model.cast(dtype),
        npd_segments=NPD_THRUST[model.npd_thrust],
    )


def physics(k: Kernel, control_points_m: jax.Array):
    """Node states, signed violations, finiteness and noise segments of one trajectory (3, n+1) m."""
    m = k.model
    st = node_states(control_points_m, k.basis, k.grid, m.aircraft, m.atmosphere)
    return physics_of_states(k, st)


def constraint_checks(k: Kernel, control_points_m: jax.Array):
    """(signed violations, finiteness) of one trajectory (3, n+1) m at ``k``'s nodes, without its
    noise segments (a coarse evaluator checks the constraints on the fine nodes)."""
    m = k.model
    st = node_states(control_points_m, k.basis, k.grid, m.aircraft, m.atmosphere)
    return violations(st, k.grid, m.aircraft, m.constraints, m.atmosphere), states_finite(st)


def physics_of_path(k: Kernel, r: jax.Array, r1: jax.Array, r2: jax.Array):
    """:func:`physics` of any path given at the nodes: position, dr/dtau, d2r/dtau2 (3, K) m."""
    m = k.model
    return physics_of_states(k, path_states(r, r1, r2, k.grid, m.aircraft, m.atmosphere))


def physics_of_states(k: Kernel, st):
    """Violations, finiteness and noise segments of one trajectory's node states."""
    m = k.model
    viol = violations(st, k.grid, m.aircraft, m.constraints, m.atmosphere)
    finite = states_finite(st)
    seg = k.npd_segments(make_segments(st, m.aircraft.engines, LBF_TO_N), st, m)
    return st, viol, finite, seg


def fuel(k: Kernel, st):
    """(fuel flow (K,) kg/s, fuel burnt () kg) of one trajectory's node states, or None when the
    model has no fuel model (openap's flow at the inverse-dynamics thrust, trapezoid in time).
    A departure's fuel includes its take-off ground roll's."""
    if k.model.fuel is None:
        return None
    flow = fuel_flow_kg_s(st.thrust_n, k.model.fuel)
    burnt = fuel_burnt_kg(flow, st.t_s)
    if k.model.roll is not None and k.model.roll.fuel_kg is not None:
        burnt = burnt + k.model.roll.fuel_kg
    return flow, burnt


def roll_arrays(model: Model, obs: Observers, size: int, dtype):
    """The exposure and L_max of the part of the event every candidate shares (a departure's
    ground roll, ``model.roll``) at the observers, or None where there is none (an arrival).

    Args:
        obs: (N,) observers; size: the length of the padded per-observer arrays (>= N).

    Returns:
        (energy (size,), L_max (size,) dB) in ``dtype``: 10^(SEL/10) to add to each route's
        exposure (:func:`jaxarrival.model.noise.add_exposure`) and the L_max to compare with its;
        the padding has no exposure and L_max = -inf.
    """
    if model.roll is None:
        return None
    sel, lmax = model.roll.levels(np.asarray(obs.x_m), np.asarray(obs.y_m), model.noise,
                                  model.noise_options)
    pad = size - sel.shape[0]
    energy = np.concatenate([np.power(10.0, sel / 10.0), np.zeros(pad)])
    lmax = np.concatenate([lmax, np.full(pad, -np.inf)])
    return jnp.asarray(energy, dtype), jnp.asarray(lmax, dtype)


def finish(k: Kernel, st, viol, finite, sel, residents):
    """(awakenings, max_violation, flight_time) of one trajectory from its per-observer SEL (N,).

    An unflyable or non-finite trajectory gets awakenings = max_violation = +inf, never NaN.
    """
    m = k.model
    j = awakenings_of(sel, residents, m.dose, m.cost_options)
    ok = finite & jnp.isfinite(j)
    j = jnp.where(ok, j, jnp.inf)
    return j, max_violation(viol, ok), flight_time(st)


def flight_time(st) -> jax.Array:
    """() flight time of one trajectory's node states, s; +inf where it is not finite."""
    return jnp.where(jnp.isfinite(st.flight_time_s), st.flight_time_s, jnp.inf)


def control_points_from_normalised(p: jax.Array, model: Model, order: int) -> jax.Array:
    """Free parameters in [0, 1] -> control points in metres, end points included.

    Args:
        p: (..., 3(n-1)) normalised free control points, coordinate-major:
            [x_1..x_{n-1}, y_1..y_{n-1}, h_1..h_{n-1}].

    Returns:
        (..., 3, n+1) control points, metres: P = lo + (hi - lo) p inside, the scenario's end
        points at i = 0 and i = n (paper eqs. 18-19).
    """
    n = order
    lo = jnp.asarray(model.box.lo, p.dtype)[:, None]
    hi = jnp.asarray(model.box.hi, p.dtype)[:, None]
    ends = jnp.asarray(model.end_points_m, p.dtype)
    inner = p.reshape(p.shape[:-1] + (3, n - 1))
    inner = lo + (hi - lo) * inner
    first = jnp.broadcast_to(ends[:, :1], inner.shape[:-1] + (1,))
    last = jnp.broadcast_to(ends[:, 1:], inner.shape[:-1] + (1,))
    return jnp.concatenate([first, inner, last], axis=-1)


def normalised_from_control_points(control_points_m: np.ndarray, model: Model) -> np.ndarray:
    """Inverse of :func:`control_points_from_normalised` for the free points: (3, n+1) -> (3(n-1),)."""
    cp = np.asarray(control_points_m, dtype=np.float64)
    inner = cp[:, 1:-1]
    return ((inner - model.box.lo[:, None]) / (model.box.hi - model.box.lo)[:, None]).reshape(-1)
