"""Aircraft data as a pytree and the flap configuration by speed (paper tables 1-2, MODEL.md section 5)."""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp


class Aircraft(NamedTuple):
    """Point-mass aircraft with a flap schedule of C configurations, SI units.

    Configurations are ordered from the clean one (fastest) to the landing one.
    """

    mass_kg: float
    wing_area_m2: float
    engines: float
    thrust_per_engine_min_n: float
    thrust_per_engine_max_n: float
    v_min_ms: jax.Array          # (C,) lower speed bound of each configuration, m/s (indicated)
    cl_slope_per_deg: jax.Array  # (C,) C_L = cl_slope (alpha_deg + 2) + cl_offset
    cl_offset: jax.Array         # (C,)
    alpha_min_deg: jax.Array     # (C,)
    alpha_max_deg: jax.Array     # (C,)
    cd: jax.Array                # (C, 3) C_D = cd[0] C_L^2 + cd[1] C_L + cd[2]


def configuration_index(v_i_ms: jax.Array, aircraft: Aircraft) -> jax.Array:
    """Flap configuration of each node.

    A node at speed V belongs to the first configuration whose lower bound is below V, so a node
    exactly at a switch speed belongs to the slower (more extended) configuration; a node at or
    below every lower bound belongs to the last configuration.

    Args:
        v_i_ms: (K,) indicated airspeed, m/s.

    Returns:
        (K,) int32 index into the configurations.
    """
    at_or_below = v_i_ms[..., None] <= aircraft.v_min_ms  # (K, C)
    n_conf = aircraft.v_min_ms.shape[-1]
    return jnp.minimum(jnp.sum(at_or_below, axis=-1), n_conf - 1).astype(jnp.int32)


def node_configuration(nodes: int, v_initial_kt: float, v_final_kt: float, v_min_kt) -> "np.ndarray":
    """Configuration index of each of K uniform nodes, decided in exact rational arithmetic.

    Node k flies V_k = V_i - (V_i - V_f) k / (K - 1) (paper eq. 16). The rule is the one of
    :func:`configuration_index`; it is evaluated here with fractions so that a node that falls
    exactly on a switch speed (e.g. K = 52 puts node 16 at 218 kt) is put in the slower
    configuration whatever the floating-point rounding of V_k.

    Returns:
        (K,) int32 NumPy array.
    """
    from fractions import Fraction

    import numpy as np

    vi, vf = Fraction(v_initial_kt), Fraction(v_final_kt)
    bounds = [Fraction(v) for v in v_min_kt]
    out = np.empty(nodes, dtype=np.int32)
    for k in range(nodes):
        v = vi - (vi - vf) * Fraction(k, nodes - 1)
        out[k] = min(sum(v <= b for b in bounds), len(bounds) - 1)
    return out
