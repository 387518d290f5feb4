"""One trajectory with its full report (the float64 path every reported number comes from)."""

from __future__ import annotations

from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from jaxarrival.errors import InputError
from jaxarrival.evaluate.kernel import (
    Observers,
    as_observers,
    finish,
    fuel,
    make_kernel,
    physics,
    physics_of_path,
    roll_arrays,
    tile_observers,
)
from jaxarrival.model.build import Model
from jaxarrival.model.dynamics import NodeStates, Violations
from jaxarrival.model.noise import add_exposure, lamax_db, sel_db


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
    fuel_kg: float | None = None             # fuel burnt (openap); None: no fuel model
    fuel_flow_kg_s: np.ndarray | None = None  # (K,) fuel flow at the nodes, kg/s; None: no model


def make_trajectory_evaluator(order: int, nodes: int, observers: Observers, model: Model,
                              dtype=None, observer_tile: int = 16384,
                              of_path: bool = False) -> Callable[..., dict]:
    """Jitted single-trajectory evaluator returning every quantity of the report as arrays.

    Args:
        of_path: False: the evaluator takes control points (3, n+1) m; True: it takes any path
            as (r, dr/dtau, d2r/dtau2) at the K nodes, (3, K) m each (``order`` is then unused).
        dtype: float32 or float64 (default: float64 when x64 is enabled, else float32).
        observer_tile: observers per step of the map over observers (memory is bounded by
            segments x tile whatever the number of observers).
    """
    dtype = dtype or (jnp.float64 if jax.config.jax_enable_x64 else jnp.float32)
    k = make_kernel(model, order, nodes, dtype)
    obs = Observers(*(jnp.asarray(a, dtype) for a in observers))
    n_obs = int(obs.x_m.shape[0])
    tiles = tile_observers(obs, observer_tile)
    opts = model.noise_options
    roll = roll_arrays(model, obs, int(tiles.x_m.size), dtype)  # a departure's ground roll; else None

    def levels(seg):  # (N,) SEL and LAmax, one observer tile at a time (memory)
        def one(t):
            return (sel_db(seg, t[0], t[1], k.model.noise, opts),
                    lamax_db(seg, t[0], t[1], k.model.noise, opts))
        sel, lmax = jax.lax.map(one, (tiles.x_m, tiles.y_m))
        sel, lmax = sel.reshape(-1), lmax.reshape(-1)
        if roll is not None:
            sel, lmax = add_exposure(sel, roll[0]), jnp.maximum(lmax, roll[1])
        return sel[:n_obs], lmax[:n_obs]

    def report(st, viol, finite, seg):
        sel, lmax = levels(seg)
        j, mv, tf = finish(k, st, viol, finite, sel, obs.residents)
        ok = jnp.isfinite(j)
        sel = jnp.where(ok & jnp.isfinite(sel), sel, jnp.inf)
        lmax = jnp.where(ok & jnp.isfinite(lmax), lmax, jnp.inf)
        out = dict(awakenings=j, max_violation=mv, flight_time_s=tf, sel_db=sel, lamax_db=lmax,
                   states=st, violations=viol)
        fu = fuel(k, st)
        if fu is not None:
            flow, burnt = fu
            out.update(fuel_flow_kg_s=flow, fuel_kg=jnp.where(ok, burnt, jnp.inf))
        return out

    if of_path:
        @jax.jit
        def run_path(r, r1, r2):
            return report(*physics_of_path(k, *(jnp.asarray(a, dtype) for a in (r, r1, r2))))
        return run_path

    @jax.jit
    def run(control_points_m):
        cp = jnp.asarray(control_points_m, dtype)
        return report(*physics(k, cp))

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
    return _report(jax.device_get(run(cp)), cp, model)


def evaluate_path(r, r1, r2, observers, model: Model, dtype=None, evaluator=None) -> TrajectoryReport:
    """Evaluate any path given at the K nodes (a procedure's legs re-flown) end to end.

    Args:
        r, r1, r2: (3, K) x, y, h in m and their first and second tau-derivatives at the nodes
            tau_k = k / (K - 1), the speeds the model's (V_I linear in tau).
        observers, model, dtype: as :func:`evaluate_trajectory`.
        evaluator: ``make_trajectory_evaluator(2, K, ..., of_path=True)`` to reuse.

    Returns:
        :class:`TrajectoryReport` with ``control_points_m`` empty (3, 0).
    """
    r = np.asarray(r, np.float64)
    if evaluator is None:
        obs = observers if isinstance(observers, Observers) else as_observers(observers, jnp.float64)
        evaluator = make_trajectory_evaluator(2, r.shape[1], obs, model, dtype, of_path=True)
    out = jax.device_get(evaluator(r, np.asarray(r1, np.float64), np.asarray(r2, np.float64)))
    return _report(out, np.zeros((3, 0)), model)


def _report(out: dict, cp: np.ndarray, model: Model) -> TrajectoryReport:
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
        fuel_kg=float(out["fuel_kg"]) if "fuel_kg" in out else None,
        fuel_flow_kg_s=np.asarray(out["fuel_flow_kg_s"]) if "fuel_flow_kg_s" in out else None,
    )
