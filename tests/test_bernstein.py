"""Bernstein basis matrices (docs/model.md section 2): exact identities and derivatives by jax.jacfwd."""

from __future__ import annotations

from math import comb

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxarrival.model.bernstein import basis_matrices, make_basis


@pytest.mark.parametrize("order", [2, 3, 4, 6, 9])
@pytest.mark.parametrize("nodes", [2, 21, 41])
def test_partition_of_unity_and_end_points(order, nodes):
    tau, value, first, second = basis_matrices(order, nodes)
    assert tau.shape == (nodes,) and value.shape == first.shape == second.shape == (nodes, order + 1)
    np.testing.assert_array_equal(tau, np.linspace(0.0, 1.0, nodes))
    np.testing.assert_allclose(value.sum(axis=1), 1.0, rtol=0, atol=1e-14)
    assert np.all(value >= 0.0)
    # r(0) = P_0 and r(1) = P_n exactly
    e0, en = np.zeros(order + 1), np.zeros(order + 1)
    e0[0], en[-1] = 1.0, 1.0
    np.testing.assert_array_equal(value[0], e0)
    np.testing.assert_array_equal(value[-1], en)
    # derivatives of a constant vanish; end tangents are n (P_1 - P_0) and n (P_n - P_{n-1})
    np.testing.assert_allclose(first.sum(axis=1), 0.0, atol=1e-12)
    np.testing.assert_allclose(second.sum(axis=1), 0.0, atol=1e-10)
    P = np.arange(order + 1, dtype=float) ** 2 + 3.0
    assert first[0] @ P == pytest.approx(order * (P[1] - P[0]), rel=1e-13)
    assert first[-1] @ P == pytest.approx(order * (P[-1] - P[-2]), rel=1e-13)
    assert second[0] @ P == pytest.approx(order * (order - 1) * (P[2] - 2 * P[1] + P[0]), rel=1e-12)


def _curve(P: jnp.ndarray, tau: jnp.ndarray) -> jnp.ndarray:
    """The value polynomial sum_i C(n, i) tau^i (1 - tau)^(n - i) P_i, written out."""
    n = P.shape[0] - 1
    return sum(comb(n, i) * tau**i * (1.0 - tau) ** (n - i) * P[i] for i in range(n + 1))


@jax.jit
def _jacfwd_derivatives(P: jnp.ndarray, tau: jnp.ndarray):
    """Value, d/dtau and d2/dtau2 of the curve and of each basis function, by forward-mode AD."""
    n = P.shape[0] - 1
    curve = lambda t: _curve(P, t)  # noqa: E731
    basis = lambda t: jnp.stack([comb(n, i) * t**i * (1 - t) ** (n - i)  # noqa: E731
                                 for i in range(n + 1)])
    d = lambda f: jax.vmap(jax.jacfwd(f))(tau)  # noqa: E731
    return (jax.vmap(curve)(tau), d(curve), d(jax.jacfwd(curve)), d(basis),
            d(jax.jacfwd(basis)))


@pytest.mark.parametrize("order", [2, 3, 6, 8])
def test_derivative_matrices_equal_jacfwd_of_the_value_polynomial(order):
    tau, value, first, second = basis_matrices(order, 21)
    rng = np.random.default_rng(order)
    P = rng.uniform(-5e4, 5e4, order + 1)
    val, d1, d2, b1, b2 = (np.asarray(a) for a in _jacfwd_derivatives(jnp.asarray(P),
                                                                       jnp.asarray(tau)))
    scale = np.max(np.abs(P))
    np.testing.assert_allclose(value @ P, val, rtol=0, atol=1e-11 * scale)
    np.testing.assert_allclose(first @ P, d1, rtol=0, atol=1e-10 * scale)
    np.testing.assert_allclose(second @ P, d2, rtol=0, atol=1e-9 * scale)
    # the matrices as a whole: the derivative of each basis function
    np.testing.assert_allclose(first, b1, rtol=0, atol=1e-11)
    np.testing.assert_allclose(second, b2, rtol=0, atol=1e-10)
    assert np.abs(second @ P).max() > 1e3  # not a trivially flat test curve


def test_make_basis_dtype_and_values():
    b32 = make_basis(4, 21, jnp.float32)
    b64 = make_basis(4, 21, jnp.float64)
    assert b32.value.dtype == jnp.float32 and b64.second.dtype == jnp.float64
    _, value, first, second = basis_matrices(4, 21)
    np.testing.assert_array_equal(np.asarray(b64.value), value)
    np.testing.assert_array_equal(np.asarray(b64.first), first)
    np.testing.assert_allclose(np.asarray(b32.second), second, rtol=1e-6)


@pytest.mark.parametrize("order, nodes", [(1, 21), (0, 21), (4, 1)])
def test_basis_rejects_bad_sizes(order, nodes):
    with pytest.raises(ValueError, match="parameterization"):
        basis_matrices(order, nodes)
