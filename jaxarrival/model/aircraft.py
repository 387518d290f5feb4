"""Aircraft data as a pytree and the flap configuration by speed (paper tables 1-2, docs/model.md section 5)."""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from typing import List, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from omegaconf import MISSING

from jaxarrival.config.schemas import AircraftBaseCfg, FlapConfigurationCfg
from jaxarrival.errors import require
from jaxarrival.parsing import is_finite_number
from jaxarrival.registry import register_kind
from jaxarrival.units import FT_TO_M, KT_TO_MS, LBF_TO_N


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
    # Doc 29 vol. 2 appendix B thrust ratings (ANP types; None: the constant limits above).
    # Corrected net thrust per engine F_n/delta = E + F V_C + Ga h + Gb h^2 + H T (eq. B-1), lbf,
    # with V_C in kt, h in ft, T in deg C; F_n = delta(h) (F_n/delta).
    thrust_max_coeffs: jax.Array = None   # (5,) E, F, Ga, Gb, H of the maximum rating
    thrust_idle_coeffs: jax.Array = None  # (5,) of the idle rating; None: thrust_per_engine_min_n
    # A departure (jaxarrival.operations.departure): thrust_max_coeffs is the take-off rating,
    # in force up to cutback_h_m above the field, and this climb rating above it; below the
    # cutback the floor is the reduced take-off thrust's. None: one rating, one floor.
    thrust_climb_coeffs: jax.Array = None  # (5,) E, F, Ga, Gb, H of the climb rating (MaxClimb)
    thrust_takeoff_floor_coeffs: jax.Array = None  # (5,) the floor below the cutback
    cutback_h_m: float = None              # height of the cutback from take-off to climb thrust, m


def pressure_ratio(h_m: jax.Array, atm) -> jax.Array:
    """delta = p / p0 of the ISA troposphere, (1 - a h_ft)^b (Doc 29 vol. 2 appendix B), any shape.

    h_m is the model's height above the threshold; the ISA altitude is h_m + atm.elevation_m.
    """
    h_ft = (h_m + atm.elevation_m) / FT_TO_M
    return jnp.exp(atm.pressure_exponent * jnp.log1p(-atm.pressure_lapse_per_ft * h_ft))


def rated_thrust_per_engine_n(coeffs: jax.Array, v_i_ms: jax.Array, h_m: jax.Array, atm,
                              kt_to_ms: float, lbf_to_n: float) -> jax.Array:
    """Net thrust per engine of a Doc 29 rating, N (eq. B-1), broadcasting over the nodes.

    F_n = delta(h) (E + F V_C + Ga h + Gb h^2 + H T), V_C in kt (the model's indicated airspeed is
    its calibrated airspeed), h in ft, T the ISA temperature in deg C at h.

    Args:
        coeffs: (5,) E (lbf), F (lbf/kt), Ga (lbf/ft), Gb (lbf/ft^2), H (lbf/deg C).
        v_i_ms, h_m: (K,) speed (m/s) and height above the threshold (m; the ISA altitude, in
            the rating and its temperature, is h_m + atm.elevation_m).
    """
    h_ft = (h_m + atm.elevation_m) / FT_TO_M
    t_c = atm.temperature_sl_c - atm.temperature_lapse_c_per_ft * h_ft
    corrected_lbf = rating_corrected_lbf(coeffs, v_i_ms / kt_to_ms, h_ft, t_c)
    return pressure_ratio(h_m, atm) * corrected_lbf * lbf_to_n


def rating_corrected_lbf(coeffs, v_kt, h_ft, t_c):
    """Doc 29 eq. B-1, the corrected net thrust per engine F_n/delta of a rating, lbf:
    E + F V_C + Ga h + Gb h^2 + H T (V_C kt, h ft, T deg C); plain arithmetic, so it serves JAX
    arrays in the kernels and NumPy arrays at build time (:func:`jaxarrival.model.anp.fleet_idle_coefficients`).

    Args:
        coeffs: (5,) E (lbf), F (lbf/kt), Ga (lbf/ft), Gb (lbf/ft^2), H (lbf/deg C).
    """
    e, f, ga, gb, hh = (coeffs[i] for i in range(5))
    return e + f * v_kt + (ga + gb * h_ft) * h_ft + hh * t_c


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
    vi, vf = Fraction(v_initial_kt), Fraction(v_final_kt)
    bounds = [Fraction(v) for v in v_min_kt]
    out = np.empty(nodes, dtype=np.int32)
    for k in range(nodes):
        v = vi - (vi - vf) * Fraction(k, nodes - 1)
        out[k] = min(sum(v <= b for b in bounds), len(bounds) - 1)
    return out


def corrected_thrust_per_engine_lbf(thrust_n: jax.Array, h_m: jax.Array, engines, atm,
                                    lbf_to_n: float) -> jax.Array:
    """(K-1,) segment corrected net thrust per engine F_n/delta, lbf: the node average of
    T / (n delta(h)) (Doc 29: the NPD is entered with the corrected net thrust; ANP power
    parameter "CNT (lb)").

    Args:
        thrust_n, h_m: (K,) total thrust (N) and altitude (m) at the nodes.
    """
    per_node = thrust_n / (engines * lbf_to_n * pressure_ratio(h_m, atm))
    return 0.5 * (per_node[1:] + per_node[:-1])


# --------------------------------------------------------------------------------------------
# Settings: the paper's table aircraft (``aircraft.kind=table``, conf/aircraft/b747_400.yaml)


@dataclass
class AircraftCfg(AircraftBaseCfg):
    """conf/aircraft/b747_400.yaml: an aircraft given by its tables (the paper's)."""

    kind: str = "table"
    mass_kg: float = MISSING
    wing_area_m2: float = MISSING
    engines: int = MISSING
    thrust_per_engine_min_lbf: float = MISSING
    thrust_per_engine_max_lbf: float = MISSING
    configurations: List[FlapConfigurationCfg] = MISSING


def check_table_aircraft(ac, cfg) -> None:
    """Value checks of a table aircraft (``aircraft.kind=table``) against the scenario it flies."""
    sc = cfg.scenario
    for key in ("mass_kg", "wing_area_m2"):
        require(is_finite_number(getattr(ac, key)) and getattr(ac, key) > 0, f"aircraft.{key}",
                getattr(ac, key), "must be positive")
    require(ac.engines >= 1, "aircraft.engines", ac.engines, "must be at least 1")
    require(is_finite_number(ac.thrust_per_engine_min_lbf) and is_finite_number(ac.thrust_per_engine_max_lbf)
            and ac.thrust_per_engine_min_lbf < ac.thrust_per_engine_max_lbf,
            "aircraft.thrust_per_engine_min_lbf", ac.thrust_per_engine_min_lbf,
            f"must be below thrust_per_engine_max_lbf = {ac.thrust_per_engine_max_lbf}")
    confs = ac.configurations
    require(len(confs) >= 1, "aircraft.configurations", len(confs), "needs at least one configuration")
    for i, c in enumerate(confs):
        where = f"aircraft.configurations[{i}]"
        for key in ("v_max_kt", "v_min_kt", "cl_slope_per_deg", "cl_offset", "alpha_min_deg",
                    "alpha_max_deg"):
            require(is_finite_number(getattr(c, key)), f"{where}.{key}", getattr(c, key), "must be finite")
        require(c.v_min_kt < c.v_max_kt, f"{where}.v_min_kt", c.v_min_kt,
                f"must be below v_max_kt = {c.v_max_kt}")
        require(c.alpha_min_deg < c.alpha_max_deg, f"{where}.alpha_min_deg", c.alpha_min_deg,
                f"must be below alpha_max_deg = {c.alpha_max_deg}")
        require(c.cl_slope_per_deg > 0, f"{where}.cl_slope_per_deg", c.cl_slope_per_deg,
                "must be positive")
        require(len(c.cd) == 3 and all(is_finite_number(v) for v in c.cd), f"{where}.cd", list(c.cd),
                "must be three finite coefficients [C_L^2, C_L, 1]")
        if i > 0:
            prev = confs[i - 1]
            require(c.v_max_kt == prev.v_min_kt, f"{where}.v_max_kt", c.v_max_kt,
                    f"must equal the previous configuration's v_min_kt = {prev.v_min_kt} "
                    "(the schedule's speeds must decrease without gaps)")
    require(confs[0].v_max_kt >= sc.initial.v_kt, "aircraft.configurations[0].v_max_kt",
            confs[0].v_max_kt, f"must cover scenario.initial.v_kt = {sc.initial.v_kt}")
    require(confs[-1].v_min_kt <= sc.final.v_kt, f"aircraft.configurations[{len(confs) - 1}].v_min_kt",
            confs[-1].v_min_kt, f"must cover scenario.final.v_kt = {sc.final.v_kt}")


def build_table_aircraft(ac, ini, fin, at, nz):
    """The aircraft of conf/aircraft/<table>.yaml (the paper's): its configurations as given.

    Returns:
        (Aircraft, NPD table dict, final speed kt, each configuration's lower speed kt, the
        configurations' names, the (key, value) pairs result.json reports of the aircraft).
    """
    confs = list(ac.configurations)
    aircraft = Aircraft(
        mass_kg=float(ac.mass_kg),
        wing_area_m2=float(ac.wing_area_m2),
        engines=float(ac.engines),
        thrust_per_engine_min_n=float(ac.thrust_per_engine_min_lbf) * LBF_TO_N,
        thrust_per_engine_max_n=float(ac.thrust_per_engine_max_lbf) * LBF_TO_N,
        v_min_ms=np.array([c.v_min_kt for c in confs], dtype=np.float64) * KT_TO_MS,
        cl_slope_per_deg=np.array([c.cl_slope_per_deg for c in confs], dtype=np.float64),
        cl_offset=np.array([c.cl_offset for c in confs], dtype=np.float64),
        alpha_min_deg=np.array([c.alpha_min_deg for c in confs], dtype=np.float64),
        alpha_max_deg=np.array([c.alpha_max_deg for c in confs], dtype=np.float64),
        cd=np.array([list(c.cd) for c in confs], dtype=np.float64),
    )
    npd = {k: getattr(nz.npd, k) for k in ("thrusts_lbf", "distances_ft", "sel_db", "lamax_db")}
    info = [("name", ac.name), ("kind", "table"), ("npd_thrust", getattr(ac, "npd_thrust", "plain")),
            ("openap_type", getattr(ac, "openap_type", None)),
            ("openap_engine", getattr(ac, "openap_engine", None))]
    return (aircraft, npd, float(fin.v_kt), [float(c.v_min_kt) for c in confs],
            [c.name for c in confs], info)


register_kind("aircraft", "table", AircraftCfg, check=check_table_aircraft, build=build_table_aircraft)
