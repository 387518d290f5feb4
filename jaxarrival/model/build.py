"""The whole model in SI units, built from the configuration: aircraft, scenario, noise, cost.

:class:`Model` is a frozen bundle of the small NamedTuples that the kernels take. It holds no
observers and no parameterization: those are given when an evaluator is built.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from jaxarrival.geo.scenario import scenario_end_points
from jaxarrival.model.aircraft import Aircraft
from jaxarrival.model.atmosphere import Atmosphere
from jaxarrival.model.cost import CostOptions, DoseResponse
from jaxarrival.model.dynamics import Constraints, Scenario
from jaxarrival.model.fuel import FuelParams, openap_fuel_params
from jaxarrival.model.noise import NoiseOptions, NoiseParams, NPDTable, NPDThrust, npd_thrust_kind
from jaxarrival.registry import lookup
from jaxarrival.units import FT_TO_M, KT_TO_MS


log = logging.getLogger("jaxarrival.model")


class SearchBox(NamedTuple):
    """Box of the free control points, metres: P = lo + (hi - lo) p, p in [0, 1]."""

    lo: np.ndarray  # (3,) x, y, h
    hi: np.ndarray  # (3,)


@dataclass(frozen=True)
class Model:
    """Every number of the model, SI, plus the static choices (noise model, dose-response)."""

    aircraft: Aircraft
    atmosphere: Atmosphere
    scenario: Scenario
    constraints: Constraints
    noise: NoiseParams
    dose: DoseResponse
    noise_options: NoiseOptions
    cost_options: CostOptions
    box: SearchBox
    v_min_kt: tuple[float, ...]        # lower speed bound of each configuration, knots
    configuration_names: tuple[str, ...]
    v_initial_kt: float
    v_final_kt: float
    feasibility_tolerance: float = 1e-9
    frame: Any = None  # jaxarrival.geo.RunwayFrame of a runway scenario; None: runway-frame only
    npd_thrust: NPDThrust = NPDThrust.PLAIN  # NPD entered with F_n (plain) or F_n/delta (corrected)
    has_alpha: bool = True             # False: an ANP type (no lift curve; the alpha kind is C_L/C_L,max)
    fuel: FuelParams | None = None     # openap's fuel model; None: fuel not available
    fuel_note: str | None = None       # why fuel is not available
    aircraft_info: tuple = ()          # (key, value) pairs: what the aircraft came from (result.json)
    operation: str = "arrival"         # the operation kind (conf/operation): arrival or departure
    # The part of the event every candidate shares (a departure's take-off ground roll,
    # jaxarrival.operations.takeoff.GroundRoll; None: none): its ``levels(ox, oy, params,
    # options) -> (SEL (N,), L_max (N,))`` in float64 join each route's, its ``fuel_kg`` its fuel.
    roll: Any = None
    operation_info: tuple = ()         # (key, value) pairs: what the operation came from (result.json)

    def __post_init__(self):
        # the config's string becomes its enum once, here; the kernel branches on the member
        object.__setattr__(self, "npd_thrust", npd_thrust_kind(self.npd_thrust))

    def cast(self, dtype) -> "Model":
        """The same model with every numeric leaf as a ``dtype`` array (for float32 or float64 kernels)."""

        def to(a):
            return jnp.asarray(a, dtype=dtype)

        def tree(nt):
            return jax.tree.map(to, nt)

        return dataclasses.replace(
            self,
            aircraft=tree(self.aircraft), atmosphere=tree(self.atmosphere),
            scenario=tree(self.scenario), constraints=tree(self.constraints),
            noise=tree(self.noise), dose=tree(self.dose), fuel=tree(self.fuel),
        )

    @property
    def end_points_m(self) -> np.ndarray:
        """(3, 2) initial and final x, y, h in metres."""
        s = self.scenario
        return np.array([[float(s.x_initial_m), float(s.x_final_m)],
                         [float(s.y_initial_m), float(s.y_final_m)],
                         [float(s.h_initial_m), float(s.h_final_m)]])


def _npd(thrusts_lbf, distances_ft, levels) -> NPDTable:
    return NPDTable(
        thrust_lbf=np.asarray(thrusts_lbf, dtype=np.float64),
        log10_dist_m=np.log10(np.asarray(distances_ft, dtype=np.float64) * FT_TO_M),
        level_db=np.asarray(levels, dtype=np.float64),
    )


def build_model(cfg) -> Model:
    """Build the SI model of the configured operation (``operation.kind``: arrival, the default,
    or departure) from a validated configuration (see :mod:`jaxarrival.config`)."""
    op = getattr(cfg, "operation", None)
    return lookup("operation", getattr(op, "kind", "arrival")).build(cfg)


def build_arrival_model(cfg) -> Model:
    """Build an arrival's SI model from a validated configuration (see :mod:`jaxarrival.config`).

    Args:
        cfg: the typed configuration (``jaxarrival.config.ModelConfig`` or anything with the same
            attributes: aircraft, scenario, atmosphere, constraints, parameterization, noise,
            dose_response).
    """
    ac, sc, at, co = cfg.aircraft, cfg.scenario, cfg.atmosphere, cfg.constraints
    nz, dr, box = cfg.noise, cfg.dose_response, cfg.parameterization.box
    ini, fin, frame = scenario_end_points(sc)
    kind = lookup("aircraft", getattr(ac, "kind", "table"))
    built = kind.build(ac, ini, fin, at, nz)
    aircraft, npd, v_final_kt, v_min_kt, names, info = built
    fuel, fuel_note = fuel_model(ac, dict(info).get("openap_type"), dict(info).get("openap_engine"),
                                  dict(info).get("anp_id"))
    scenario = Scenario(
        x_initial_m=float(ini.x_m), y_initial_m=float(ini.y_m),
        h_initial_m=float(ini.h_ft) * FT_TO_M, v_initial_ms=float(ini.v_kt) * KT_TO_MS,
        x_final_m=float(fin.x_m), y_final_m=float(fin.y_m),
        h_final_m=float(fin.h_ft) * FT_TO_M, v_final_ms=float(v_final_kt) * KT_TO_MS,
    )
    t_max = co.flight_time_max_s
    est = getattr(co, "established", None)
    est_on = est is not None and (est.enabled if est.enabled is not None else frame is not None)
    constraints = Constraints(
        bank_max_rad=math.radians(co.bank_max_deg),
        gamma_min_rad=math.radians(co.gamma_min_deg),
        gamma_max_rad=math.radians(co.gamma_max_deg),
        flight_time_max_s=math.inf if t_max is None else float(t_max),
        established_heading_max_rad=math.radians(est.heading_tolerance_deg) if est_on else math.inf,
        established_gamma_min_rad=math.radians(est.gamma_min_deg) if est_on else -math.inf,
        established_gamma_max_rad=math.radians(est.gamma_max_deg) if est_on else math.inf,
    )
    atmosphere = atmosphere_of(at, frame)
    noise = noise_params(nz, npd)
    dose = dose_response_of(dr)
    return Model(
        aircraft=aircraft, atmosphere=atmosphere, scenario=scenario, constraints=constraints,
        noise=noise, dose=dose,
        noise_options=NoiseOptions(model=nz.model, scaled_distance=nz.scaled_distance),
        cost_options=CostOptions(dose_response=dr.kind,
                                 indoor_reduction_db=float(nz.indoor_reduction_db)),
        box=SearchBox(lo=np.array([box.x_min_m, box.y_min_m, box.h_min_m], dtype=np.float64),
                      hi=np.array([box.x_max_m, box.y_max_m, box.h_max_m], dtype=np.float64)),
        v_min_kt=tuple(v_min_kt),
        configuration_names=tuple(names),
        v_initial_kt=float(ini.v_kt),
        v_final_kt=float(v_final_kt),
        feasibility_tolerance=float(co.feasibility_tolerance),
        npd_thrust=str(getattr(ac, "npd_thrust", "plain")),
        has_alpha=kind.schema.has_lift_curve,
        fuel=fuel, fuel_note=fuel_note,
        aircraft_info=tuple(info),
        frame=frame,
    )


def atmosphere_of(at, frame) -> Atmosphere:
    """The atmosphere config in the model's form (the runway's elevation from its frame)."""
    return Atmosphere(
        k_coeff=float(at.k_coeff), t0=float(at.t0), lapse_per_m=float(at.lapse_per_m),
        exponent=float(at.exponent), rho0_kg_m3=float(at.rho0_kg_m3), g_m_s2=float(at.g_m_s2),
        elevation_m=0.0 if frame is None else float(frame.elevation_m),
        **{k: float(getattr(at, k, Atmosphere._field_defaults[k]))
           for k in ("pressure_lapse_per_ft", "pressure_exponent", "temperature_sl_c",
                     "temperature_lapse_c_per_ft")},
    )


def noise_params(nz, npd: dict) -> NoiseParams:
    """The noise config's numbers with an NPD table dict (thrusts_lbf, distances_ft, sel_db, lamax_db)."""
    lat, inst = nz.lateral, nz.installation
    return NoiseParams(
        sel=_npd(npd["thrusts_lbf"], npd["distances_ft"], npd["sel_db"]),
        lamax=_npd(npd["thrusts_lbf"], npd["distances_ft"], npd["lamax_db"]),
        v_ref_ms=float(nz.reference_speed_kt) * KT_TO_MS,
        d_min_m=float(nz.min_distance_m),
        f_floor=float(nz.noise_fraction_floor),
        gamma_a=float(lat.gamma_a), gamma_k_per_m=float(lat.gamma_k_per_m),
        gamma_l_max_m=float(lat.gamma_l_max_m), lambda_a=float(lat.lambda_a),
        lambda_b_per_deg=float(lat.lambda_b_per_deg), lambda_c=float(lat.lambda_c),
        lambda_k_per_deg=float(lat.lambda_k_per_deg),
        lambda_beta_max_deg=float(lat.lambda_beta_max_deg),
        inst_a=float(inst.a), inst_exponent=float(inst.exponent), inst_b=float(inst.b),
    )


def dose_response_of(dr) -> DoseResponse:
    """The dose-response config's coefficients (unset ones: the published defaults)."""
    defaults = DoseResponse()
    return DoseResponse(
        fican_coeff=_or(dr.coeff, defaults.fican_coeff),
        fican_threshold_db=_or(dr.threshold_db, defaults.fican_threshold_db),
        fican_exponent=_or(dr.exponent, defaults.fican_exponent),
        fican_cap_percent=_or(dr.cap_percent, defaults.fican_cap_percent),
        ansi_intercept=_or(dr.intercept, defaults.ansi_intercept),
        ansi_slope_per_db=_or(dr.slope_per_db, defaults.ansi_slope_per_db),
    )


def fuel_model(ac, openap_type, openap_engine, anp_id):
    """openap's fuel model of the aircraft, or (None, why) when it has none (said once, here)."""
    if openap_type is None:
        what = f"ANP type {anp_id!r}" if anp_id else f"aircraft {ac.name!r}"
        note = (f"{what} has no openap fuel model (jaxarrival/data/anp/openap_map.csv; set "
                "aircraft.openap_type): fuel_kg is null")
        log.warning("fuel: %s", note)
        return None, note
    return openap_fuel_params(openap_type, openap_engine), None


def _or(value, default) -> float:
    return float(default if value is None else value)
