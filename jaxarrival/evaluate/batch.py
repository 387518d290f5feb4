"""The batched population evaluator the search calls: (P, D) -> (P,) arrays, one jitted call."""

from __future__ import annotations

import enum
from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp

from jaxarrival.errors import InputError
from jaxarrival.evaluate.kernel import (
    Observers,
    as_observers,
    constraint_checks,
    control_points_from_normalised,
    finish,
    flight_time,
    fuel,
    make_kernel,
    physics,
    roll_arrays,
    tile_observers,
)
from jaxarrival.evaluate.sharding import device_list, pad_rows, shard_rows
from jaxarrival.model.build import Model
from jaxarrival.model.dynamics import max_violation, node_states, states_finite, violations
from jaxarrival.model.noise import add_exposure, search_sel_db, sel_db


# segments per step of the float32 search kernel (measured: README "Benchmarks")
SEARCH_SEGMENT_BLOCK = 2


class NoiseKernel(enum.Enum):
    """Which noise kernel a float32 evaluator runs (float64 always runs the reference one)."""

    SEARCH = "search"        # the fused float32 search kernel (model.noise.search_sel_db)
    REFERENCE = "reference"  # model.noise.sel_db, in either precision


class BatchEvaluator(NamedTuple):
    """A compiled population evaluator and what it was built for."""

    evaluate: Callable  # p (P, 3(n-1)) -> (awakenings (P,), max_violation (P,), flight_time_s (P,))
    order: int
    nodes: int
    n_free: int
    dtype: object
    to_control_points: Callable  # p (..., 3(n-1)) -> (..., 3, n+1) metres
    fuel: Callable | None = None  # p (P, 3(n-1)) -> (P,) fuel burnt, kg, in dtype; None: no fuel model
    with_fuel: Callable | None = None  # p -> evaluate's three and fuel (P,) kg from the same pass


def deal_scored(scored: jax.Array, n_dev: int) -> tuple[jax.Array, jax.Array]:
    """Rows dealt out to ``n_dev`` devices in turn, the scored ones first.

    Args:
        scored: (P,) bool, the candidates whose noise is to be computed.
        n_dev: the devices the rows are split over in equal, consecutive shares.

    Returns:
        ``rows`` (P', int32 indices into the P rows; P' the multiple of ``n_dev`` at or above P)
        and ``sc`` (P', bool: the row is scored; False on a padding row). Share d (rows
        ``d P'/n_dev`` onwards) holds the scored rows d, d + n_dev, ... in their order, then
        unscored ones: each device has as many scored rows as another, give or take one, at
        the front of its share.
    """
    order_rows = jnp.argsort(~scored, stable=True).astype(jnp.int32)  # scored first, in order
    (rows,) = pad_rows([order_rows], n_dev)
    sc = jnp.arange(rows.shape[0]) < jnp.sum(scored)  # the first ones; never a padding row
    deal = jnp.arange(rows.shape[0]).reshape(-1, n_dev).T.reshape(-1)  # share d: d, d + n_dev, ...
    return rows[deal], sc[deal]


def make_batch_evaluator(order: int, nodes: int, observers, model: Model, dtype=jnp.float32,
                         chunk: int = 2, observer_tile: int = 2048, devices=None,
                         segment_block: int = SEARCH_SEGMENT_BLOCK,
                         kernel: NoiseKernel | str = NoiseKernel.SEARCH,
                         check_nodes: int | None = None,
                         feasible_only: float | None = None) -> BatchEvaluator:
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
        segment_block: segments per step of the float32 search kernel.
        kernel: a :class:`NoiseKernel` (or its value): ``SEARCH`` (default), in float32 the
            fused search kernel :func:`jaxarrival.model.noise.search_sel_db`, within 1e-4 of
            float64 awakenings; ``REFERENCE``: :func:`jaxarrival.model.noise.sel_db` in either
            precision (the earlier float32 kernel, for benchmarks). In float64 both are the
            exact reference kernel, so every reported number is the same.
        check_nodes: the constraints (and finiteness) are checked on this many nodes instead of
            ``nodes`` (None: on ``nodes``): a coarse evaluator (few noise segments, for a
            multilevel search's first levels) that still keeps to the limits between its nodes
            as the fine one checks them.
        feasible_only: where given, ``evaluate`` computes the noise of the candidates whose
            max_violation is at most this tolerance alone: every other candidate (and every
            non-finite one) comes back with awakenings +inf, its max_violation and flight time
            as ever. A search that ranks by the feasibility rules (Deb 2000,
            :mod:`jaxarrival.model.feasibility`) with this tolerance never reads an infeasible
            candidate's objective, so its ranking is unchanged; about half a generation is
            infeasible, and the noise is almost all the cost. The limits are checked first, on
            every candidate; the feasible ones are then scored ``chunk`` at a time, first in
            line, and the chunks with none are skipped. None: every candidate's noise.

    Returns:
        :class:`BatchEvaluator`. ``evaluate(p)`` takes any P >= 1 (padded internally to a multiple
        of the device count); values outside [0, 1] are evaluated as given. ``with_fuel(p)``
        (a model with a fuel model only) also returns each trajectory's fuel, computed from the
        same node states in the same call (a front run that minimises fuel uses it).
    """
    k = make_kernel(model, order, nodes, dtype)
    k_check = (None if check_nodes is None or int(check_nodes) == int(nodes)
               else make_kernel(model, order, int(check_nodes), dtype))
    obs = observers if isinstance(observers, Observers) else as_observers(observers, dtype)
    obs = Observers(*(jnp.asarray(a, dtype) for a in obs))
    opts = model.noise_options
    n_free = 3 * (order - 1)

    try:
        kernel = NoiseKernel(kernel)
    except ValueError:
        known = " or ".join(repr(k.value) for k in NoiseKernel)
        raise ValueError(f"kernel: expected {known}, got {kernel!r}") from None
    tiles_x, tiles_y, tiles_r = tile_observers(obs, observer_tile)
    roll = roll_arrays(model, obs, int(tiles_r.size), dtype)  # a departure's ground roll; else None
    if jnp.dtype(dtype) == jnp.float64 or kernel is NoiseKernel.REFERENCE:
        def levels(seg, x, y):
            return sel_db(seg, x, y, k.model.noise, opts)
    else:  # the fused float32 search kernel: the same model, within 1e-4 of float64 awakenings
        def levels(seg, x, y):
            return search_sel_db(seg, x, y, k.model.noise, opts, segment_block=segment_block)

    def one_states(p):
        cp = control_points_from_normalised(p, model, order)
        st, viol, finite, seg = physics(k, cp)
        if k_check is not None:
            viol, finite_check = constraint_checks(k_check, cp)
            finite = finite & finite_check
        # observer tiles keep the (segments x tile) intermediates in cache
        sel = jax.lax.map(lambda xy: levels(seg, xy[0], xy[1]), (tiles_x, tiles_y)).reshape(-1)
        if roll is not None:
            sel = add_exposure(sel, roll[0])
        return st, finish(k, st, viol, finite, sel, tiles_r.reshape(-1))

    def one(p):
        return one_states(p)[1]

    def one_with_fuel(p):
        st, out = one_states(p)
        return (*out, fuel(k, st)[1])

    def checks(p):  # one candidate's (max_violation, flight time) without its noise
        cp = control_points_from_normalised(p, model, order)
        st = node_states(cp, k.basis, k.grid, k.model.aircraft, k.model.atmosphere)
        finite = states_finite(st)
        if k_check is None:
            viol = violations(st, k.grid, k.model.aircraft, k.model.constraints, k.model.atmosphere)
        else:
            viol, finite_check = constraint_checks(k_check, cp)
            finite = finite & finite_check
        return max_violation(viol, finite), flight_time(st)

    def scored_first(p, scored):  # (P_local, n_free), (P_local,) scored rows first -> one's outputs
        n = p.shape[0]
        bs = min(chunk, n)
        blocks = pad_rows([p], bs)[0].reshape(-1, bs, p.shape[1])
        todo = (jnp.sum(scored) + bs - 1) // bs  # the blocks with a scored row: the first ones
        inf = jnp.where(blocks[..., 0] == blocks[..., 0], jnp.inf, jnp.inf).astype(dtype)
        out0 = (inf, inf, inf)  # (made from p: under shard_map, varying over the devices too)

        def body(carry):  # one block of bs candidates, as lax.map would score it
            i, out = carry
            res = jax.vmap(one)(jax.lax.dynamic_index_in_dim(blocks, i, keepdims=False))
            return i + 1, tuple(jax.lax.dynamic_update_index_in_dim(o, r, i, 0)
                                for o, r in zip(out, res))

        out = jax.lax.while_loop(lambda c: c[0] < todo, body, (jnp.int32(0), out0))[1]
        return tuple(o.reshape(-1)[:n] for o in out)

    n_dev = len(device_list(devices))

    def feasible_first(p):  # (P, n_free) -> one's three outputs, noise of the feasible alone
        # The limits of every candidate first, then the noise of the scored ones, dealt out to
        # the devices in turn: each device gets as many of them as another, give or take one
        # (split in order, one device could get most of a generation's flyable candidates and
        # the others wait for it). Each candidate's numbers do not depend on its device.
        n = p.shape[0]
        mv, tf = check_rows(p)
        scored = mv <= feasible_only  # False for +inf and NaN
        rows, sc = deal_scored(scored, n_dev)
        j_s, mv_s, tf_s = noise_rows(p[rows], sc)
        at = jnp.zeros((n,), jnp.int32).at[jnp.where(sc, rows, n)].set(  # a scored row's place
            jnp.arange(rows.shape[0], dtype=jnp.int32), mode="drop")
        j_s, mv_s, tf_s = j_s[at], mv_s[at], tf_s[at]
        return (jnp.where(scored, j_s, jnp.inf), jnp.where(scored, mv_s, mv),
                jnp.where(scored, tf_s, tf))

    def mapped(single):
        def local(p):  # (P_local, n_free) on one device
            return jax.lax.map(single, p, batch_size=min(chunk, p.shape[0]))
        return local

    check_rows = shard_rows(mapped(checks), devices, n_out=2)
    noise_rows = shard_rows(scored_first, devices, n_out=3)

    def compiled(body):  # (P, n_free) -> the outputs, on every device
        run = jax.jit(lambda p: body(jnp.asarray(p, dtype)))

        def call(p):
            p = jnp.asarray(p, dtype)
            if p.ndim != 2 or p.shape[1] != n_free:
                raise InputError(f"p: expected shape (P, {n_free}) for order {order}, got {tuple(p.shape)}")
            return run(p)

        return call

    @jax.jit
    def fuel_only(p):  # (P, n_free) -> (P,): the fuel of each trajectory (physics only, no noise)
        def one_fuel(q):
            st = physics(k, control_points_from_normalised(q, model, order))[0]
            return fuel(k, st)[1]
        return jax.vmap(one_fuel)(jnp.asarray(p, dtype))

    has_fuel = model.fuel is not None
    if feasible_only is not None and not float(feasible_only) == float(feasible_only):
        raise ValueError(f"feasible_only: a tolerance or None, got {feasible_only!r}")
    evaluate = compiled(shard_rows(mapped(one), devices, n_out=3) if feasible_only is None
                        else feasible_first)
    fuel_of = fuel_only if has_fuel else None
    with_fuel = compiled(shard_rows(mapped(one_with_fuel), devices, n_out=4)) if has_fuel else None

    return BatchEvaluator(
        evaluate=evaluate, order=order, nodes=nodes, n_free=n_free, dtype=dtype,
        to_control_points=lambda p: control_points_from_normalised(jnp.asarray(p), model, order),
        fuel=fuel_of, with_fuel=with_fuel,
    )
