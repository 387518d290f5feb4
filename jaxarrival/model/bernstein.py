"""Bernstein basis matrices for the state parameterization (paper eqs. 13-17, docs/model.md section 2).

A coordinate of order n is r(tau) = sum_i P_i b_{i,n}(tau), b_{i,n}(tau) = C(n, i) tau^i (1-tau)^(n-i).
The derivatives come from the differences of the control points:
dr/dtau = n sum_i (P_{i+1} - P_i) b_{i,n-1}, d2r/dtau2 = n(n-1) sum_i (P_{i+2} - 2P_{i+1} + P_i) b_{i,n-2}.
Here they are folded into three (K, n+1) matrices acting on the control points, built once per (n, K)
in float64 NumPy and reused for every individual.
"""

from __future__ import annotations

from math import comb
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np


class BernsteinBasis(NamedTuple):
    """Basis matrices at K nodes uniform in tau for order n.

    Each matrix maps control points (n+1,) to node values (K,): ``values = value @ P``.
    """

    tau: jax.Array     # (K,) nodes in [0, 1]
    value: jax.Array   # (K, n+1) b_{i,n}(tau_k)
    first: jax.Array   # (K, n+1) d/dtau
    second: jax.Array  # (K, n+1) d2/dtau2


def _basis(order: int, tau: np.ndarray) -> np.ndarray:
    """(K, order+1) Bernstein basis b_{i,order}(tau) in float64; order 0 gives ones."""
    i = np.arange(order + 1)
    coeff = np.array([comb(order, int(k)) for k in i], dtype=np.float64)
    t = tau[:, None]
    return coeff * t**i * (1.0 - t) ** (order - i)


def basis_matrices(order: int, nodes: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Bernstein value, first and second derivative matrices at ``nodes`` uniform nodes.

    Args:
        order: polynomial order n >= 2.
        nodes: number of nodes K >= 2, tau_k = k / (K - 1).

    Returns:
        tau (K,), value (K, n+1), first (K, n+1), second (K, n+1), all float64 NumPy arrays.
    """
    if order < 2:
        raise ValueError(f"parameterization.order: must be at least 2, got {order}")
    if nodes < 2:
        raise ValueError(f"parameterization.nodes: must be at least 2, got {nodes}")
    n = order
    tau = np.linspace(0.0, 1.0, nodes)
    value = _basis(n, tau)
    b1 = _basis(n - 1, tau)  # (K, n)
    first = np.zeros((nodes, n + 1))
    first[:, 1:] += n * b1   # coefficient of P_{i+1}
    first[:, :-1] -= n * b1  # coefficient of P_i
    b2 = n * (n - 1) * _basis(n - 2, tau)  # (K, n-1)
    second = np.zeros((nodes, n + 1))
    second[:, 2:] += b2
    second[:, 1:-1] -= 2.0 * b2
    second[:, :-2] += b2
    return tau, value, first, second


def make_basis(order: int, nodes: int, dtype=np.float32) -> BernsteinBasis:
    """The basis matrices as device arrays of ``dtype`` (see :func:`basis_matrices`)."""
    return BernsteinBasis(*(jnp.asarray(a, dtype=dtype) for a in basis_matrices(order, nodes)))


def elevation_matrix(n: int, m: int) -> np.ndarray:
    """Degree elevation: the (m+1, n+1) matrix E with sum_j (E P)_j b_{j,m} = sum_i P_i b_{i,n}.

    A curve of order n is exactly a curve of order m >= n; one step n -> n+1 gives
    Q_0 = P_0, Q_i = i/(n+1) P_{i-1} + (1 - i/(n+1)) P_i, Q_{n+1} = P_n (Farin, "Curves and
    Surfaces for CAGD", 5th ed., section 6.1), and E is the product of the steps. Every row
    sums to one and is non-negative: elevated control points are convex combinations of the
    original ones (so they stay in any box that holds those).

    Args:
        n, m: orders, 0 <= n <= m.

    Returns:
        E, float64.
    """
    if not 0 <= n <= m:
        raise ValueError(f"elevation_matrix: need 0 <= n <= m, got n={n}, m={m}")
    E = np.eye(n + 1)
    for k in range(n, m):
        step = np.zeros((k + 2, k + 1))
        i = np.arange(1, k + 1)
        step[0, 0] = step[k + 1, k] = 1.0
        step[i, i - 1] = i / (k + 1)
        step[i, i] = 1.0 - i / (k + 1)
        E = step @ E
    return E
