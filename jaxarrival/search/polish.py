"""Gradient polish of the GA's best trajectories with optax (projected Adam in [0, 1]^D).

The GA ends near an optimum but rarely on it; a few hundred gradient steps from each restart's
best individual usually shave off a little more. The objective, in the normalised coordinates p,
is

    f(p) = J(p) / J(p0) + penalty * sum_{kinds, nodes} relu(v(p) + margin)^2

with J the awakenings (docs/model.md section 9) and v the signed, normalised violations of every node
(docs/model.md section 6). The smooth sum of squares replaces the max of the GA (whose gradient only
sees one node); the margin keeps the iterates slightly inside the constraints, so that the last
ones are feasible rather than a hair outside. After each Adam step p is clipped back into [0, 1]
(projected gradient).

Safety: every iterate's true (J, max_violation) comes with its gradient; the polisher keeps the
best iterate by the feasibility rules, skips non-finite gradients, and at the end re-checks that
best point with the batched evaluator. The polished point replaces p0 only if the batched
evaluator finds it better by the feasibility rules (for a feasible p0: feasible with
max_violation <= tol and fewer awakenings). So the polish never returns a worse or infeasible
point than it was given, and never NaN.

The differentiable objective reuses the kernels of :func:`jaxarrival.evaluate.make_batch_evaluator`
(``make_kernel``, ``physics``, ``sel_db``, ``awakenings_of``), so the model is the same; only the
reductions differ (no max, no inf substitution on the differentiated path).
"""

from __future__ import annotations

from functools import partial
from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp
import optax

from jaxarrival.evaluate.batch import make_batch_evaluator
from jaxarrival.evaluate.kernel import (
    Observers,
    as_observers,
    control_points_from_normalised,
    make_kernel,
    physics,
    roll_arrays,
    tile_observers,
)
from jaxarrival.evaluate.sharding import replicated, shard_rows
from jaxarrival.model.cost import awakenings as awakenings_of
from jaxarrival.model.dynamics import Violations, max_violation
from jaxarrival.model.feasibility import FEASIBILITY_TOLERANCE, compare
from jaxarrival.model.noise import add_exposure, sel_db


class Objective(NamedTuple):
    """What the differentiable objective returns for one trajectory."""

    awakenings: jax.Array     # () awakenings; not masked (may be non-finite for unflyable paths)
    violations: Violations    # per-node signed normalised violations, (K,) each (time: ())
    max_violation: jax.Array  # () as the batched evaluator: +inf when not finite
    finite: jax.Array         # () bool: states and awakenings finite


def make_objective(order: int, nodes: int, observers, model, dtype=jnp.float32,
                   observer_tile: int = 2048) -> Callable:
    """A differentiable single-trajectory objective of the normalised free control points.

    The awakenings are summed over observer tiles, each tile under ``jax.checkpoint`` when there
    are several: the gradient recomputes a tile's levels instead of storing them, so its memory
    is bounded by segments x tile whatever the number of observers (at one more forward pass).

    Args:
        order, nodes: n and K.
        observers: Observers, Population, or (N, 3) array.
        model: the model.
        dtype: kernel precision.
        observer_tile: observers per tile.

    Returns:
        ``objective(p (D,)) -> Objective``; not jitted, for use under jit/grad/vmap.
    """
    k = make_kernel(model, order, nodes, dtype)
    obs = observers if isinstance(observers, Observers) else as_observers(observers, dtype)
    obs = Observers(*(jnp.asarray(a, dtype) for a in obs))
    tiles = tile_observers(obs, observer_tile)
    opts = model.noise_options
    # a departure's ground roll (the same at every candidate): its exposure, tiled as the
    # observers, joins each tile's, as in the evaluators; an arrival has none
    roll = roll_arrays(model, obs, int(tiles.x_m.size), dtype)
    per_tile = tuple(tiles) if roll is None else (*tiles, roll[0].reshape(tiles.x_m.shape))

    def tile_awakenings(seg, t):
        sel = sel_db(seg, t[0], t[1], k.model.noise, opts)
        if roll is not None:
            sel = add_exposure(sel, t[3])
        return awakenings_of(sel, t[2], k.model.dose, k.model.cost_options)

    if tiles.x_m.shape[0] > 1:  # one tile: nothing to save by recomputing
        tile_awakenings = jax.checkpoint(tile_awakenings)

    def objective(p):
        cp = control_points_from_normalised(p, model, order)
        st, viol, finite, seg = physics(k, cp)
        j = jnp.sum(jax.lax.map(lambda t: tile_awakenings(seg, t), per_tile))
        ok = finite & jnp.isfinite(j)
        return Objective(awakenings=j, violations=viol, max_violation=max_violation(viol, ok),
                         finite=ok)

    return objective


def smooth_violation(viol: Violations, margin: float = 0.0) -> jax.Array:
    """sum over kinds and nodes of relu(v + margin)^2; a kind that is off (-inf) adds 0."""
    total = 0.0
    for v in viol:
        v = jnp.where(jnp.isfinite(v), v, -1.0)  # double where: no inf into the square's gradient
        total = total + jnp.sum(jax.nn.relu(v + margin) ** 2)
    return total


class PolishResult(NamedTuple):
    p_best: jax.Array      # (R, D) the polished point where it is better, else p0
    awakenings: jax.Array  # (R,) batched-evaluator awakenings of p_best
    violation: jax.Array   # (R,) batched-evaluator max_violation of p_best
    gain: jax.Array        # (R,) awakenings(p0) - awakenings(p_best) when both feasible, else 0


def make_polisher(order: int, nodes: int, observers, model, *, steps: int = 200,
                  learning_rate: float = 2e-3, penalty: float = 1e3, dtype=jnp.float32,
                  margin: float = 1e-3, tol: float = FEASIBILITY_TOLERANCE,
                  evaluator=None, devices=None, observer_tile: int = 2048) -> Callable:
    """Build the polisher once; each call polishes R points in one jitted call.

    Args:
        order, nodes, observers, model: as for :func:`jaxarrival.evaluate.make_batch_evaluator`.
        steps: Adam iterations (static).
        learning_rate: peak Adam step in normalised units (cosine-decayed to 1 % over the steps).
        penalty: weight of the smooth violation against the awakenings relative to J(p0).
        dtype: precision of the differentiated kernel.
        margin: the penalty acts on v + margin (normalised), to stay a little inside.
        tol: feasibility tolerance for the final check (docs/model.md: 1e-9).
        evaluator: a BatchEvaluator to re-check with (default: one built here with ``dtype``).
        devices: devices to shard the R points over (default: every device, as the evaluator).
        observer_tile: observers per tile of the objective and of the evaluator built here.

    Returns:
        ``polish(p0 (R, D)) -> PolishResult(p_best, awakenings, violation, gain)``, unpackable as
        a 4-tuple.

    Raises:
        ValueError: steps < 1 or a negative learning rate, penalty or margin.
    """
    if int(steps) < 1:
        raise ValueError(f"optimizer.polish.steps: must be at least 1, got {steps!r}")
    for name, value in (("learning_rate", learning_rate), ("penalty", penalty), ("margin", margin)):
        if not float(value) >= 0.0:
            raise ValueError(f"optimizer.polish.{name}: must be >= 0, got {value!r}")
    steps = int(steps)
    n_free = 3 * (order - 1)
    objective = make_objective(order, nodes, observers, model, dtype, observer_tile)
    ev = evaluator or make_batch_evaluator(order, nodes, observers, model, dtype=dtype,
                                           devices=devices, observer_tile=observer_tile)
    schedule = optax.cosine_decay_schedule(learning_rate, steps, alpha=0.01)
    opt = optax.adam(schedule)

    def loss_fn(p, j_scale):
        out = objective(p)
        loss = out.awakenings / j_scale + penalty * smooth_violation(out.violations, margin)
        return loss, out

    grad_fn = jax.value_and_grad(loss_fn, has_aux=True)

    def polish_one(p0, j_scale):
        """Adam from p0; returns the best iterate by the feasibility rules (kernel's values)."""

        def body(carry, _):
            p, opt_state, best_p, best_j, best_v = carry
            (loss, out), g = grad_fn(p, j_scale)
            j = jnp.where(out.finite, out.awakenings, jnp.inf)
            v = out.max_violation
            better = compare(j, v, best_j, best_v, tol)
            best_p = jnp.where(better, p, best_p)
            best_j = jnp.where(better, j, best_j)
            best_v = jnp.where(better, v, best_v)
            good = jnp.isfinite(loss) & jnp.all(jnp.isfinite(g))
            g = jnp.where(good, g, 0.0)
            updates, new_state = opt.update(g, opt_state, p)
            new_p = jnp.clip(optax.apply_updates(p, updates), 0.0, 1.0)
            # a step from a non-finite point goes back to the best point so far
            new_p = jnp.where(good, new_p, best_p)
            return (new_p, new_state, best_p, best_j, best_v), None

        inf = jnp.zeros_like(p0[0]) + jnp.inf  # derived from p0: varying under shard_map
        carry = (p0, opt.init(p0), p0, inf, inf)
        (p, _, best_p, best_j, best_v), _ = jax.lax.scan(body, carry, None, length=steps)
        # the last iterate has not been checked inside the loop
        out = objective(p)
        j = jnp.where(out.finite, out.awakenings, jnp.inf)
        better = compare(j, out.max_violation, best_j, best_v, tol)
        return jnp.where(better, p, best_p)

    def local(p0, j_scale):
        return jax.vmap(polish_one)(p0, j_scale)

    body_fn = shard_rows(local, devices)
    home = replicated(devices)

    @partial(jax.jit, out_shardings=home)
    def run(p0):
        j0, v0, _ = ev.evaluate(p0)
        j_scale = jnp.where(jnp.isfinite(j0) & (j0 > 0), j0, 1.0)
        cand = body_fn(p0, j_scale)
        cand = jnp.where(jnp.isfinite(cand), jnp.clip(cand, 0.0, 1.0), p0)
        j1, v1, _ = ev.evaluate(cand)
        accept = compare(j1, v1, j0, v0, tol)
        p_best = jnp.where(accept[:, None], cand, p0)
        j = jnp.where(accept, j1, j0)
        v = jnp.where(accept, v1, v0)
        both = accept & (v0 <= tol) & (v1 <= tol)
        gain = jnp.where(both, j0 - j1, jnp.zeros_like(j0))
        return PolishResult(p_best=p_best, awakenings=j, violation=v, gain=gain)

    def polish(p0) -> PolishResult:
        """Polish each row of p0 (R, D) in [0, 1]; see :func:`make_polisher`."""
        p0 = jnp.asarray(p0, dtype)
        if p0.ndim != 2 or p0.shape[1] != n_free:
            raise ValueError(f"p0: expected shape (R, {n_free}) for order {order}, got {tuple(p0.shape)}")
        # one fixed input placement: a GA output, a NumPy array or an earlier result never recompile
        return run(jax.device_put(p0, home))

    return polish
