"""The ANP aircraft kind (``aircraft=anp``, conf/aircraft/anp.yaml): its settings, their checks,
and the model's SI aircraft built from :func:`jaxarrival.model.anp.resolve` (docs/ANP_MODEL.md).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import ClassVar, Optional

import numpy as np
from omegaconf import MISSING

from jaxarrival.config.schemas import AircraftBaseCfg
from jaxarrival.errors import require
from jaxarrival.model.aircraft import Aircraft
from jaxarrival.model.anp import resolve
from jaxarrival.parsing import is_finite_number
from jaxarrival.registry import register_kind
from jaxarrival.units import KT_TO_MS, LBF_TO_N


@dataclass
class ANPAircraftCfg(AircraftBaseCfg):
    """conf/aircraft/anp.yaml: any ANP jet (:mod:`jaxarrival.model.anp`, docs/ANP_MODEL.md)."""

    kind: str = "anp"
    brings_approach_speed: ClassVar[bool] = True  # the type's own approach speed (ANP steps)
    has_lift_curve: ClassVar[bool] = False  # C_L bounded by C_L,max (docs/ANP_MODEL.md section 3)
    anp_id: str = MISSING
    npd_thrust: str = "corrected"
    mass_fraction_of_mlw: float = 0.9          # approach mass = fraction x max landing weight
    mass_kg: Optional[float] = None            # null: the fraction above
    steps_weight_fraction_of_mlw: float = 0.9  # weight at which ANP computed its default steps
    wing_area_m2: Optional[float] = None       # null: openap's wing area of openap_type
    stall_margin: float = 1.3                  # V_ref = stall_margin V_stall
    max_thrust_rating: str = "MaxTakeoff"
    idle_thrust_rating: str = "IdleApproach"
    idle_without_rating: str = "fleet"         # fleet (ANP fleet median idle ratio) or constant
    idle_reference_rating: str = "MaxClimb"    # the rating the fleet's idle ratio scales
    idle_fit_speed_kt: list = field(default_factory=lambda: [130.0, 260.0])
    idle_fit_altitude_ft: list = field(default_factory=lambda: [0.0, 12000.0])
    idle_thrust_per_engine_lbf: float = 0.0    # idle_without_rating=constant: this floor


def check_anp_aircraft(ac, cfg) -> None:
    """Value checks of an ANP aircraft's settings (the type itself is read by build_model)."""
    for key, lo, hi in (("mass_fraction_of_mlw", 0.0, 1.0), ("steps_weight_fraction_of_mlw", 0.0, 1.0)):
        v = getattr(ac, key)
        require(is_finite_number(v) and lo < v <= hi, f"aircraft.{key}", v, f"must be in ({lo}, {hi}]")
    for key in ("mass_kg", "wing_area_m2"):
        v = getattr(ac, key)
        if v is not None:
            require(is_finite_number(v) and v > 0, f"aircraft.{key}", v, "must be positive (or null)")
    require(is_finite_number(ac.stall_margin) and ac.stall_margin >= 1.0, "aircraft.stall_margin",
           ac.stall_margin, "must be at least 1")
    require(is_finite_number(ac.idle_thrust_per_engine_lbf) and ac.idle_thrust_per_engine_lbf >= 0,
           "aircraft.idle_thrust_per_engine_lbf", ac.idle_thrust_per_engine_lbf, "must be >= 0")
    require(ac.idle_without_rating in ("fleet", "constant"), "aircraft.idle_without_rating",
           ac.idle_without_rating, "must be fleet or constant")
    for key, top in (("idle_fit_speed_kt", 400.0), ("idle_fit_altitude_ft", 45000.0)):
        rng = list(getattr(ac, key))
        require(len(rng) == 2 and all(is_finite_number(x) for x in rng) and 0.0 <= rng[0] < rng[1] <= top
                and (key != "idle_fit_speed_kt" or rng[0] > 0.0), f"aircraft.{key}", rng,
                f"must be [low, high] with 0 < low < high <= {top:g}" if key == "idle_fit_speed_kt"
                else f"must be [low, high] with 0 <= low < high <= {top:g}")


def build_anp_aircraft(ac, ini, fin, at, nz=None):
    """An ANP jet (``aircraft=anp``): :func:`jaxarrival.model.anp.resolve` in the model's SI form.

    The ANP has no lift curve: C_L = 1 (alpha + 2) - 2, i.e. the model's "alpha" is C_L itself,
    bounded by [0, C_L,max] of each configuration, so the alpha constraint is the lift limit
    (docs/ANP_MODEL.md section 3); the reports leave alpha_deg empty.
    """
    r = resolve(ac, float(ini.v_kt), float(fin.h_ft),
                    None if fin.v_kt is None else float(fin.v_kt),
                    float(at.rho0_kg_m3), float(at.g_m_s2), KT_TO_MS,
                    temperature_sl_c=float(at.temperature_sl_c),
                    temperature_lapse_c_per_ft=float(at.temperature_lapse_c_per_ft))
    confs = list(r.configurations)
    # keep the configurations down to the one the final speed flies in
    last = next((i for i, c in enumerate(confs) if c.v_min_kt < r.final_v_kt), len(confs) - 1)
    confs = confs[:last + 1]
    confs[-1] = dataclasses.replace(confs[-1], v_min_kt=min(confs[-1].v_min_kt, r.final_v_kt))
    n = len(confs)
    aircraft = Aircraft(
        mass_kg=float(r.mass_kg), wing_area_m2=float(r.wing_area_m2), engines=float(r.anp.engines),
        thrust_per_engine_min_n=r.idle_thrust_per_engine_lbf * LBF_TO_N,
        thrust_per_engine_max_n=float(r.thrust_max_coeffs[0]) * LBF_TO_N,  # static E; the rating rules
        v_min_ms=np.array([c.v_min_kt for c in confs], dtype=np.float64) * KT_TO_MS,
        cl_slope_per_deg=np.ones(n), cl_offset=np.full(n, -2.0),
        alpha_min_deg=np.zeros(n), alpha_max_deg=np.array([c.cl_max for c in confs]),
        cd=np.array([list(c.cd) for c in confs], dtype=np.float64),
        thrust_max_coeffs=np.array(r.thrust_max_coeffs, dtype=np.float64),
        thrust_idle_coeffs=(None if r.thrust_idle_coeffs is None
                            else np.array(r.thrust_idle_coeffs, dtype=np.float64)),
    )
    info = [("name", r.name), ("kind", "anp"), ("npd_thrust", ac.npd_thrust),
            ("mass_kg", r.mass_kg), ("wing_area_m2", r.wing_area_m2),
            ("configurations", [dict(name=c.name, v_max_kt=c.v_max_kt, v_min_kt=c.v_min_kt,
                                     cd=list(c.cd), cl_max=c.cl_max, drag=c.drag_source,
                                     lift_limit=c.lift_limit_source) for c in confs])]
    info += sorted(r.sources.items())
    return (aircraft, r.npd, r.final_v_kt, [c.v_min_kt for c in confs], [c.name for c in confs],
            info)


register_kind("aircraft", "anp", ANPAircraftCfg, check=check_anp_aircraft, build=build_anp_aircraft)
