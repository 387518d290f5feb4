"""NPD interpolation (Doc 29 eqs. 4-3 to 4-5): levels linear in thrust and in log10(distance),
extrapolated from the nearest two rows or columns, and the same table as a sum of hinge terms in
log10(d) with per-segment coefficients (the form the pair kernels evaluate)."""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp


class NPDTable(NamedTuple):
    """One NPD table with distances as log10(metres)."""

    thrust_lbf: jax.Array    # (R,) thrust per engine, increasing
    log10_dist_m: jax.Array  # (D,) log10 of the slant distances in metres, increasing
    level_db: jax.Array      # (R, D)


def npd_rows(table: NPDTable, thrust_lbf: jax.Array) -> jax.Array:
    """Levels at every tabulated distance for the given thrusts, linear in thrust (eq. 4-3).

    Outside the thrust range the two nearest rows extrapolate linearly.

    Args:
        thrust_lbf: (...,) thrust per engine, lbf.

    Returns:
        (..., D) levels, dB.
    """
    t = table.thrust_lbf
    r = jnp.sum(thrust_lbf[..., None] > t[1:-1], axis=-1)  # interval index 0..R-2
    t0, t1 = t[r], t[r + 1]
    w = (thrust_lbf - t0) / (t1 - t0)
    lo, hi = table.level_db[r], table.level_db[r + 1]
    return lo + w[..., None] * (hi - lo)


def hinge_coefficients(table: NPDTable, rows: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Write the piecewise-linear level in x = log10(d) as c0 + c1 x + sum_k a_k max(x - X_k, 0).

    X_k are the interior tabulated distances; the first and last pieces extend beyond the table,
    which is the linear extrapolation from the nearest two columns (eqs. 4-4, 4-5).

    Args:
        rows: (..., D) levels at the tabulated distances.

    Returns:
        c0 (...,), c1 (...,), a (..., D-2).
    """
    xk = table.log10_dist_m
    slopes = (rows[..., 1:] - rows[..., :-1]) / (xk[1:] - xk[:-1])  # (..., D-1)
    c1 = slopes[..., 0]
    c0 = rows[..., 0] - c1 * xk[0]
    return c0, c1, slopes[..., 1:] - slopes[..., :-1]


def hinge_level(table: NPDTable, coeffs, log10_d: jax.Array) -> jax.Array:
    """Evaluate the hinge form of :func:`hinge_coefficients` at log10(d / 1 m), broadcasting."""
    c0, c1, a = coeffs
    level = c0 + c1 * log10_d
    for k in range(a.shape[-1]):  # over the table's columns (static, a handful)
        level = level + a[..., k] * jnp.maximum(log10_d - table.log10_dist_m[k + 1], 0.0)
    return level


def npd_level(table: NPDTable, thrust_lbf: jax.Array, distance_m: jax.Array) -> jax.Array:
    """NPD level at any thrust per engine (lbf) and slant distance (m), broadcasting (eqs. 4-3 to 4-5)."""
    thrust_lbf, distance_m = jnp.broadcast_arrays(thrust_lbf, distance_m)
    coeffs = hinge_coefficients(table, npd_rows(table, thrust_lbf))
    return hinge_level(table, coeffs, jnp.log10(distance_m))
