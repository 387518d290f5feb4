"""The least change of the optimum's profile that makes the procedure flyable
(``pbn.vertical=flyable``, docs/procedures.md section 4).

Along the legs the re-flown aircraft is at ground distance p(tau) and height h(tau):

    p(tau) = L_p (f(tau) + sum_j a_j b_j,N(tau)),   h(tau) = h_opt(tau) + H sum_j c_j b_j,N(tau),

f = s_opt / L_opt the optimum's fraction of its way, b_j,N (j = 1 .. N-1) the Bernstein basis of
order N without its end functions (so the end points stay), H a height scale. a moves where
along the legs each speed is flown (V_I is linear in tau), c the heights. Both are zero for the
optimum's profile stretched to the legs. The solver minimises

    sum over nodes and kinds of max(v + margin, 0)^2        (v: the model's signed violations)
  + the same for the fixes' altitude windows and speed limits
  + a small weight x (|a|^2 + |c|^2)                         (stay close to the optimum)

with L-BFGS-B (SciPy) on JAX's exact gradient of the model's own inverse dynamics in float64,
the noise left out (it is evaluated once, after). The legs' ground track is the closed form of
:mod:`jaxarrival.procedure.legs` in JAX.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from scipy.optimize import minimize

from jaxarrival.evaluate.kernel import make_kernel
from jaxarrival.model.bernstein import basis_matrices
from jaxarrival.model.dynamics import path_states, violations
from jaxarrival.procedure.fly import FINE, Fix, Optimum
from jaxarrival.procedure.legs import Path, leg_table
from jaxarrival.units import FT_TO_M, KT_TO_MS

HEIGHTS_FIRST = 200
"""Iterations of the heights-only stage before the speeds may move along the legs too."""

RESTARTS = 12
"""Stages after the first at most, alternately with and without the speeds' shift (a line
search that a node crossing a leg end stops starts again from where it got)."""

KINDS = ("alpha", "thrust", "bank", "gamma")
"""The node-wise violation kinds the solver drives below zero."""


class Solved(NamedTuple):
    r: np.ndarray     # (3, K) m
    r1: np.ndarray
    r2: np.ndarray
    iterations: int
    worst: float      # the largest node violation left (<= 0: flyable)
    moved_m: float    # the largest height change from the optimum's profile, m
    shifted: float    # the largest shift along the legs, as a fraction of their length


def _legs_arrays(path: Path):
    return tuple(jnp.asarray(a) for a in leg_table(path))


def _sample(legs, s):
    """Position (K, 2), course (K,), curvature (K,) at ground distances s (K,): legs.sample in JAX."""
    starts, course0, kappa, bounds = legs
    s = jnp.clip(s, 0.0, bounds[-1])
    leg = jnp.clip(jnp.searchsorted(bounds, s, side="right") - 1, 0, kappa.shape[0] - 1)
    ds = s - bounds[leg]
    kk, c0, p0 = kappa[leg], course0[leg], starts[leg]
    c = c0 + kk * ds
    straight = kk == 0.0
    safe = jnp.where(straight, 1.0, kk)
    x = jnp.where(straight, p0[:, 0] + ds * jnp.cos(c0), p0[:, 0] + (jnp.sin(c) - jnp.sin(c0)) / safe)
    y = jnp.where(straight, p0[:, 1] + ds * jnp.sin(c0), p0[:, 1] - (jnp.cos(c) - jnp.cos(c0)) / safe)
    return jnp.stack([x, y], axis=1), c, kk


def solve_flyable(path: Path, opt: Optimum, fixes: list[Fix], model, nodes: int, order: int = 24,
                  margin: float = 1e-4, height_scale_m: float = 100.0, iters: int = 1500) -> Solved:
    """The flyable profile nearest the optimum's (module docstring)."""
    with jax.enable_x64(True):
        return _solve(path, opt, fixes, model, nodes, order, margin, height_scale_m, iters)


def _solve(path, opt, fixes, model, nodes, order, margin, height_scale_m, iters):
    f64 = jnp.float64
    k = make_kernel(model, 2, nodes, f64)
    node = slice(0, None, FINE)
    L_opt, L_p = float(opt.s[-1]), float(path.total_length_m)
    rho = np.hypot(opt.r1[0], opt.r1[1])
    rho_p = (opt.r1[0] * opt.r2[0] + opt.r1[1] * opt.r2[1]) / rho
    f0, f1, f2 = (jnp.asarray(a[node] / L_opt) for a in (opt.s, rho, rho_p))
    h0, h1, h2 = (jnp.asarray(a[2, node]) for a in (opt.r, opt.r1, opt.r2))
    _, B0, B1, B2 = basis_matrices(order, nodes)
    B0, B1, B2 = (jnp.asarray(b[:, 1:-1]) for b in (B0, B1, B2))
    n = order - 1
    legs = _legs_arrays(path)
    start, end = jnp.asarray(opt.r[:, 0]), jnp.asarray(opt.r[:, -1])
    v_i = k.grid.v_i_ms
    fix_s = jnp.asarray([f.s_m for f in fixes[1:-1]])
    lo = jnp.asarray([f.alt_lo_ft * FT_TO_M for f in fixes[1:-1]])
    hi = jnp.asarray([f.alt_hi_ft * FT_TO_M for f in fixes[1:-1]])
    vmax = jnp.asarray([f.speed_kt * KT_TO_MS if f.speed_kind == "AT_OR_BELOW" else np.inf
                        for f in fixes[1:-1]])
    window = jnp.maximum(hi - lo, 30.0)

    def build(z, shift):
        a, c = z[:n] * shift, z[n:] * height_scale_m  # shift: 0 (heights only) or 1
        p, p1, p2 = L_p * (f0 + B0 @ a), L_p * (f1 + B1 @ a), L_p * (f2 + B2 @ a)
        xy, psi, kap = _sample(legs, p)
        cs, sn = jnp.cos(psi), jnp.sin(psi)
        r = jnp.stack([xy[:, 0], xy[:, 1], h0 + B0 @ c])
        r = r.at[:, 0].set(start).at[:, -1].set(end)
        r1 = jnp.stack([cs * p1, sn * p1, h1 + B1 @ c])
        r2 = jnp.stack([cs * p2 - sn * kap * p1 ** 2, sn * p2 + cs * kap * p1 ** 2, h2 + B2 @ c])
        return r, r1, r2, p, p1

    def parts(z, shift):
        r, r1, r2, p, p1 = build(z, shift)
        st = path_states(r, r1, r2, k.grid, k.model.aircraft, k.model.atmosphere)
        viol = violations(st, k.grid, k.model.aircraft, k.model.constraints, k.model.atmosphere)
        worst = jnp.max(jnp.stack([jnp.max(getattr(viol, kind)) for kind in KINDS]))
        # a smooth hinge: its slope does not vanish as a violation nears zero (a squared hinge's
        # does, and the search then crawls)
        beta = 10.0 / margin
        nodes_pen = sum(jnp.sum(jax.nn.softplus(beta * (getattr(viol, kind) + margin))) for kind in KINDS) / beta
        pen = 0.0
        h_fix = jnp.interp(fix_s, p, r[2])
        v_fix = jnp.interp(fix_s, p, v_i)
        pen += jnp.sum(jnp.maximum(lo - h_fix + 1.0, 0.0) ** 2 / window ** 2)
        pen += jnp.sum(jnp.maximum(h_fix - hi + 1.0, 0.0) ** 2 / window ** 2)
        pen += jnp.sum(jnp.where(jnp.isfinite(vmax), jnp.maximum(v_fix - vmax + 0.1, 0.0) ** 2, 0.0)) / 25.0
        pen += jnp.sum(jnp.maximum(-p1, 0.0) ** 2)  # p must grow with tau
        return 1e2 * nodes_pen + 1e4 * pen + 1e-6 * jnp.sum(z ** 2), (worst, r, r1, r2, p)

    value_grad = jax.jit(jax.value_and_grad(parts, has_aux=True))  # one compilation for both stages
    seen = {}

    def stage(z0, shifting, most=iters):
        shift = jnp.asarray(1.0 if shifting else 0.0)

        def fun(z):
            (v, aux), g = value_grad(jnp.asarray(z), shift)
            seen[np.asarray(z).tobytes()] = aux
            return float(v), np.asarray(g, np.float64)

        def flyable(intermediate_result):  # stop once every node is flyable with half the margin
            aux = seen.get(np.asarray(intermediate_result.x).tobytes())
            if aux is not None and float(aux[0]) <= -0.5 * margin:
                raise StopIteration

        res = minimize(fun, z0, jac=True, method="L-BFGS-B", callback=flyable,
                       options=dict(maxiter=most, ftol=1e-16, gtol=1e-14))
        fun(res.x)
        return res.x, int(res.nit), seen[np.asarray(res.x).tobytes()]

    # heights first (smooth: no node crosses a leg end); then, if still unflyable, where along
    # the legs each speed is flown too (a node crossing a leg end makes the penalty jump, so
    # this stage may stop early; it keeps what it gains)
    z, nit, aux = stage(np.zeros(2 * n), False, HEIGHTS_FIRST)
    stale, shifting = 0, True
    for _ in range(RESTARTS):  # then the speeds along the legs too, alternating with heights only
        if float(aux[0]) <= -0.5 * margin or nit >= iters or stale >= 2:
            break
        z2, nit2, aux2 = stage(z, shifting, iters - nit)
        nit += nit2
        if float(aux2[0]) < float(aux[0]):
            z, aux, stale = z2, aux2, 0
        else:
            stale += 1
        shifting = not shifting
    worst = float(aux[0])
    r, r1, r2, p = (np.asarray(a) for a in aux[1:])
    return Solved(r, r1, r2, nit, worst,
                  float(np.max(np.abs(r[2] - np.asarray(h0)))),
                  float(np.max(np.abs(p / L_p - np.asarray(f0)))))
