"""Evaluate arrival trajectories: one with its full report, or a whole GA population in one call.

Python API:

- :func:`evaluate_trajectory` - control points in metres (3, n+1) -> :class:`TrajectoryReport`
  (awakenings, flight time, feasibility, SEL and L_max per observer, every node history).
- :func:`make_batch_evaluator` - built once from (order, nodes, observers, model); maps normalised
  free parameters p (P, 3(n-1)) in [0, 1] to (awakenings, max_violation, flight_time), each (P,),
  in ONE jitted call, sharded over the available JAX devices and chunked for memory.

Command line: ``python -m jaxarrival.evaluate trajectory=FILE.json output=OUT.json [overrides]``
(see :mod:`jaxarrival.cli_evaluate`).
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from jaxarrival.bernstein import BernsteinBasis, make_basis
from jaxarrival.cost import awakenings as awakenings_of
from jaxarrival.dynamics import (
    NodeGrid, NodeStates, Violations, make_node_grid, max_violation, node_states, states_finite,
    violations,
)
from jaxarrival.errors import InputError
from jaxarrival.model import Model
from jaxarrival.noise import lamax_db, make_segments, sel_db
from jaxarrival.units import KT_TO_MS, LBF_TO_N


class Observers(NamedTuple):
    """Observers on the ground, runway frame."""

    x_m: jax.Array        # (N,)
    y_m: jax.Array        # (N,)
    residents: jax.Array  # (N,)


class TrajectoryReport(NamedTuple):
    """Everything about one trajectory (the arrays are NumPy)."""

    awakenings: float
    flight_time_s: float
    feasible: bool
    max_violation: float
    sel_db: np.ndarray      # (N,) outdoor SEL per observer, dB(A)
    lamax_db: np.ndarray    # (N,) LAmax per observer, dB(A)
    states: NodeStates      # (K,) node histories
    violations: Violations  # (K,) signed normalised violations by kind
    control_points_m: np.ndarray  # (3, n+1)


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


class _Kernel(NamedTuple):
    basis: BernsteinBasis
    grid: NodeGrid
    model: Model  # cast to the kernel's dtype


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


def _kernel(model: Model, order: int, nodes: int, dtype) -> _Kernel:
    return _Kernel(
        basis=make_basis(order, nodes, dtype),
        grid=make_node_grid(nodes, model.v_initial_kt, model.v_final_kt, model.v_min_kt,
                            model.aircraft, KT_TO_MS, dtype),
        model=model.cast(dtype),
    )


def _physics(k: _Kernel, control_points_m: jax.Array):
    m = k.model
    st = node_states(control_points_m, k.basis, k.grid, m.aircraft, m.atmosphere)
    viol = violations(st, k.grid, m.aircraft, m.constraints)
    finite = states_finite(st)
    seg = make_segments(st, m.aircraft.engines, LBF_TO_N)
    return st, viol, finite, seg


def _finish(k: _Kernel, st, viol, finite, sel, residents):
    m = k.model
    j = awakenings_of(sel, residents, m.dose, m.cost_options)
    ok = finite & jnp.isfinite(j)
    j = jnp.where(ok, j, jnp.inf)
    mv = max_violation(viol, ok)
    tf = jnp.where(jnp.isfinite(st.flight_time_s), st.flight_time_s, jnp.inf)
    return j, mv, tf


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


def make_trajectory_evaluator(order: int, nodes: int, observers: Observers, model: Model,
                              dtype=None, observer_tile: int = 16384) -> Callable[[jax.Array], dict]:
    """Jitted single-trajectory evaluator returning every quantity of the report as arrays.

    Args:
        dtype: float32 or float64 (default: float64 when x64 is enabled, else float32).
        observer_tile: observers per step of the map over observers (memory is bounded by
            segments x tile whatever the number of observers).
    """
    dtype = dtype or (jnp.float64 if jax.config.jax_enable_x64 else jnp.float32)
    k = _kernel(model, order, nodes, dtype)
    obs = Observers(*(jnp.asarray(a, dtype) for a in observers))
    n_obs = int(obs.x_m.shape[0])
    tiles = tile_observers(obs, observer_tile)
    opts = model.noise_options

    def levels(seg):  # (N,) SEL and LAmax, one observer tile at a time (memory)
        def one(t):
            return (sel_db(seg, t[0], t[1], k.model.noise, opts),
                    lamax_db(seg, t[0], t[1], k.model.noise, opts))
        sel, lmax = jax.lax.map(one, (tiles.x_m, tiles.y_m))
        return sel.reshape(-1)[:n_obs], lmax.reshape(-1)[:n_obs]

    @jax.jit
    def run(control_points_m):
        cp = jnp.asarray(control_points_m, dtype)
        st, viol, finite, seg = _physics(k, cp)
        sel, lmax = levels(seg)
        j, mv, tf = _finish(k, st, viol, finite, sel, obs.residents)
        ok = jnp.isfinite(j)
        sel = jnp.where(ok & jnp.isfinite(sel), sel, jnp.inf)
        lmax = jnp.where(ok & jnp.isfinite(lmax), lmax, jnp.inf)
        return dict(awakenings=j, max_violation=mv, flight_time_s=tf, sel_db=sel, lamax_db=lmax,
                    states=st, violations=viol)

    return run


def evaluate_trajectory(control_points_m, observers, model: Model, nodes: int = 201,
                        dtype=None, evaluator=None) -> TrajectoryReport:
    """Evaluate one trajectory end to end.

    Args:
        control_points_m: (3, n+1) x, y, h control points in metres, end points included; the
            order n is taken from the shape.
        observers: :class:`Observers`, a Population, or an (N, 3) array of x_m, y_m, residents.
        model: from :func:`jaxarrival.model.build_model`.
        nodes: K.
        dtype: kernel precision (default float64 if x64 is enabled, else float32).
        evaluator: a function from :func:`make_trajectory_evaluator` to reuse (same order, K);
            it was compiled for its own observers, so ``observers`` may be None and is not used.

    Returns:
        :class:`TrajectoryReport`. A trajectory the physics cannot fly is infeasible with
        max_violation = +inf and awakenings = +inf, never NaN.
    """
    cp = np.asarray(control_points_m, dtype=np.float64)
    if cp.ndim != 2 or cp.shape[0] != 3 or cp.shape[1] < 3:
        raise InputError(f"control_points_m: expected shape (3, n+1) with n >= 2, got {cp.shape}")
    if not np.all(np.isfinite(cp)):
        raise InputError("control_points_m: every control point must be finite")
    order = cp.shape[1] - 1
    if nodes < order + 2:
        raise InputError(f"parameterization.nodes: must be at least order + 2 = {order + 2}, got {nodes}")
    if evaluator is not None:
        run = evaluator  # compiled for its own observers (``observers`` is not used)
    else:
        obs = observers if isinstance(observers, Observers) else as_observers(observers, jnp.float64)
        run = make_trajectory_evaluator(order, nodes, obs, model, dtype)
    out = jax.device_get(run(cp))
    mv = float(out["max_violation"])
    return TrajectoryReport(
        awakenings=float(out["awakenings"]),
        flight_time_s=float(out["flight_time_s"]),
        feasible=bool(mv <= model.feasibility_tolerance),
        max_violation=mv,
        sel_db=np.asarray(out["sel_db"]),
        lamax_db=np.asarray(out["lamax_db"]),
        states=NodeStates(*(np.asarray(a) for a in out["states"])),
        violations=Violations(*(np.asarray(a) for a in out["violations"])),
        control_points_m=cp,
    )


class BatchEvaluator(NamedTuple):
    """A compiled population evaluator and what it was built for."""

    evaluate: Callable  # p (P, 3(n-1)) -> (awakenings (P,), max_violation (P,), flight_time_s (P,))
    order: int
    nodes: int
    n_free: int
    dtype: object
    to_control_points: Callable  # p (..., 3(n-1)) -> (..., 3, n+1) metres


def make_batch_evaluator(order: int, nodes: int, observers, model: Model, dtype=jnp.float32,
                         chunk: int = 2, observer_tile: int = 2048, devices=None) -> BatchEvaluator:
    """Build the batched population evaluator once; every call is ONE jitted call.

    The population axis is sharded over ``devices`` (default: every JAX device of the default
    backend; on the CPU jaxarrival asks XLA for one device per core, see ``jaxarrival/__init__``),
    and each device maps over its share ``chunk`` trajectories at a time and over the observers
    ``observer_tile`` at a time, so that the (chunk, segments, tile) intermediates stay small.

    Args:
        order, nodes: n and K (static).
        observers: Observers, Population, or (N, 3) array.
        model: the model (its numbers are compiled in; build a new evaluator to change them).
        dtype: float32 for the search, float64 for reporting.
        chunk: trajectories per vectorised step on one device.
        observer_tile: observers per step inside one trajectory (memory is bounded by
            chunk x segments x tile whatever the number of observers).

    Returns:
        :class:`BatchEvaluator`. ``evaluate(p)`` takes any P >= 1 (padded internally to a multiple
        of the device count); values outside [0, 1] are evaluated as given.
    """
    k = _kernel(model, order, nodes, dtype)
    obs = observers if isinstance(observers, Observers) else as_observers(observers, dtype)
    obs = Observers(*(jnp.asarray(a, dtype) for a in obs))
    opts = model.noise_options
    devices = list(devices) if devices is not None else jax.devices()
    n_dev = len(devices)
    n_free = 3 * (order - 1)

    tiles_x, tiles_y, tiles_r = tile_observers(obs, observer_tile)

    def one(p):
        cp = control_points_from_normalised(p, model, order)
        st, viol, finite, seg = _physics(k, cp)
        # observer tiles keep the (segments x tile) intermediates in cache
        sel = jax.lax.map(lambda xy: sel_db(seg, xy[0], xy[1], k.model.noise, opts),
                          (tiles_x, tiles_y))
        return _finish(k, st, viol, finite, sel.reshape(-1), tiles_r.reshape(-1))

    def local(p):  # (P_local, n_free) on one device
        return jax.lax.map(one, p, batch_size=min(chunk, p.shape[0]))

    if n_dev > 1:
        from jax.sharding import Mesh, PartitionSpec

        mesh = Mesh(np.array(devices), ("pop",))
        spec = PartitionSpec("pop")
        body = jax.shard_map(local, mesh=mesh, in_specs=spec, out_specs=(spec, spec, spec))
    else:
        body = local

    @jax.jit
    def run(p):
        p = jnp.asarray(p, dtype)
        n = p.shape[0]
        pad = (-n) % n_dev
        if pad:
            p = jnp.concatenate([p, jnp.broadcast_to(p[:1], (pad,) + p.shape[1:])])
        j, mv, tf = body(p)
        return j[:n], mv[:n], tf[:n]

    def evaluate(p):
        p = jnp.asarray(p, dtype)
        if p.ndim != 2 or p.shape[1] != n_free:
            raise InputError(f"p: expected shape (P, {n_free}) for order {order}, got {tuple(p.shape)}")
        return run(p)

    return BatchEvaluator(
        evaluate=evaluate, order=order, nodes=nodes, n_free=n_free, dtype=dtype,
        to_control_points=lambda p: control_points_from_normalised(jnp.asarray(p), model, order),
    )


if __name__ == "__main__":
    from jaxarrival.cli_evaluate import entry

    entry()
