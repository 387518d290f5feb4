"""ISA speed conversion and density, no wind (paper eqs. 3-4, docs/model.md section 3)."""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp


class Atmosphere(NamedTuple):
    """ISA constants (conf/atmosphere/isa.yaml)."""

    k_coeff: float      # 171233
    t0: float           # 288
    lapse_per_m: float  # 0.006496 per metre
    exponent: float     # 2.128
    rho0_kg_m3: float   # 1.225
    g_m_s2: float       # 9.80665
    elevation_m: float = 0.0  # the threshold's elevation: h = 0 there, the ISA altitude is h + this
    # ISA pressure and temperature for the Doc 29 corrected net thrust (ANP types, the corrected
    # NPD reading): delta = (1 - pressure_lapse_per_ft h_ft)^pressure_exponent, T = T_sl - lapse h_ft.
    pressure_lapse_per_ft: float = 6.8756e-6
    pressure_exponent: float = 5.2559
    temperature_sl_c: float = 15.0
    temperature_lapse_c_per_ft: float = 0.0019812


def tas_factor(h_m: jax.Array, atm: Atmosphere) -> tuple[jax.Array, jax.Array]:
    """Ratio k = V_T / V_I and its altitude derivative (paper eqs. 3-4).

    k(h) = k_coeff (t0 - lapse h)^(-exponent); dk/dh = lapse exponent k / (t0 - lapse h).
    Above the altitude where t0 - lapse h <= 0 the result is not finite (the caller flags it).

    Args:
        h_m: height above the threshold, metres, any shape (the ISA altitude is
            ``h_m + atm.elevation_m``; 0 for the paper's sea-level runway).

    Returns:
        (k, dk/dh in 1/m), same shape as ``h_m``.
    """
    u = atm.t0 - atm.lapse_per_m * (h_m + atm.elevation_m)
    k = atm.k_coeff * jnp.exp(-atm.exponent * jnp.log(u))
    return k, atm.lapse_per_m * atm.exponent * k / u


def density(h_m: jax.Array, atm: Atmosphere) -> jax.Array:
    """Air density rho = rho0 / k(h)^2, kg/m^3, so that 1/2 rho V_T^2 = 1/2 rho0 V_I^2."""
    k, _ = tas_factor(h_m, atm)
    return atm.rho0_kg_m3 / k**2
