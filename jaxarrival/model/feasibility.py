"""Feasibility: one tolerance, one ranking, one worst violation per kind (docs/model.md section 6).

Constraint handling by feasibility rules (Deb 2000): a feasible individual (max_violation <= tol)
beats an infeasible one; two infeasible ones compare by max_violation; two feasible ones by the
objective (awakenings). NaN counts as +inf (the evaluator never returns NaN, but the search does
not rely on it). Every strategy, the polish and the report use these functions and the tolerance
of ``constraints.feasibility_tolerance`` (``Model.feasibility_tolerance``).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

FEASIBILITY_TOLERANCE = 1e-9  # docs/model.md section 6; conf/constraints/default.yaml


def clean(a: jax.Array) -> jax.Array:
    """NaN -> +inf (an uncomputable value ranks last)."""
    return jnp.where(jnp.isnan(a), jnp.inf, a)


def compare(a_obj, a_viol, b_obj, b_viol, tol: float = FEASIBILITY_TOLERANCE) -> jax.Array:
    """Whether a is strictly better than b by the feasibility rules (Deb 2000), elementwise.

    Feasible (max_violation <= tol) beats infeasible; two infeasible compare by max_violation;
    two feasible by the objective. NaN counts as +inf. Ties are not better.

    Args:
        a_obj, a_viol, b_obj, b_viol: broadcastable arrays of objective and max_violation.

    Returns:
        bool array of the broadcast shape.
    """
    a_obj, a_viol, b_obj, b_viol = (clean(jnp.asarray(x)) for x in (a_obj, a_viol, b_obj, b_viol))
    a_ok, b_ok = a_viol <= tol, b_viol <= tol
    return ((a_ok & ~b_ok)
            | (a_ok & b_ok & (a_obj < b_obj))
            | (~a_ok & ~b_ok & (a_viol < b_viol)))


def sort_keys(obj, viol, tol: float = FEASIBILITY_TOLERANCE):
    """(primary, secondary) keys whose lexicographic order is the feasibility-rule order."""
    obj, viol = clean(obj), clean(viol)
    ok = viol <= tol
    return (~ok).astype(jnp.int32), jnp.where(ok, obj, viol)


def ranking(obj: jax.Array, viol: jax.Array, tol: float = FEASIBILITY_TOLERANCE) -> jax.Array:
    """Indices that sort the last axis best first by the feasibility rules (stable).

    Args:
        obj, viol: (..., P) objective and max_violation.

    Returns:
        (..., P) int32 indices, best first; ties keep their index order.
    """
    primary, secondary = sort_keys(obj, viol, tol)
    return jnp.lexsort((secondary, primary), axis=-1).astype(jnp.int32)


def worst_by_kind(violations) -> dict[str, float | None]:
    """Largest signed violation per kind of a report (negative: the margin to the nearer bound).

    Args:
        violations: a ``Violations`` NamedTuple of (K,) arrays (NumPy or JAX).

    Returns:
        {kind: largest value, or None where the kind has no finite entry (-inf everywhere)}.
    """
    out = {}
    for kind in violations._fields:
        v = float(np.max(np.asarray(getattr(violations, kind))))
        out[kind] = None if v == -math.inf else v
    return out
