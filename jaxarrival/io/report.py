"""A TrajectoryReport as named columns, in the units users read (kt, lbf, degrees).

One place for the conversion that ``trajectory.csv`` and ``observers.csv`` (the optimiser), the
evaluate command's JSON report and the notebooks' plots all use.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from jaxarrival.model.cost import percent_awakened
from jaxarrival.units import KT_TO_MS, LBF_TO_N

TRAJECTORY_COLUMNS: tuple[str, ...] = (
    "t_s", "distance_m", "x_m", "y_m", "h_m", "v_i_kt", "v_t_kt", "gamma_deg", "chi_deg",
    "alpha_deg", "mu_deg", "thrust_per_engine_lbf", "cl", "cd", "configuration",
    "configuration_index", "violation_alpha", "violation_thrust", "violation_bank",
    "violation_gamma", "fuel_flow_kg_s",
)
"""The columns of :func:`trajectory_columns` (and of ``trajectory.csv``), in order."""

OBSERVER_COLUMNS: tuple[str, ...] = (
    "x_m", "y_m", "residents", "sel_db", "lamax_db", "percent_awakened", "awakenings",
)
"""The columns of :func:`observer_columns` (and of ``observers.csv``), in order."""


def trajectory_columns(rep, model) -> dict[str, np.ndarray]:
    """The node histories of a report, one (K,) array per column of TRAJECTORY_COLUMNS.

    Args:
        rep: :class:`jaxarrival.evaluate.TrajectoryReport`.
        model: the :class:`jaxarrival.model.Model` it was evaluated with.

    Returns:
        {column: (K,) array}: time (s), distance flown along the path (m), position (m), V_I and
        V_T (kt), gamma, chi, alpha, mu (deg), thrust per engine (lbf), C_L, C_D, the flap
        configuration's name and index, the signed normalised violation of each kind and the
        fuel flow (kg/s). alpha_deg (an ANP type has no lift curve) and fuel_flow_kg_s (no fuel
        model) are NaN where the model does not have them.
    """
    st, viol = rep.states, rep.violations
    x, y, h = (np.asarray(a, float) for a in (st.x_m, st.y_m, st.h_m))
    seg = np.sqrt(np.diff(x) ** 2 + np.diff(y) ** 2 + np.diff(h) ** 2)
    idx = np.asarray(st.configuration).astype(np.int64)
    names = list(model.configuration_names)
    out = {
        "t_s": np.asarray(st.t_s, float),
        "distance_m": np.concatenate([[0.0], np.cumsum(seg)]),
        "x_m": x, "y_m": y, "h_m": h,
        "v_i_kt": np.asarray(st.v_i_ms, float) / KT_TO_MS,
        "v_t_kt": np.asarray(st.v_t_ms, float) / KT_TO_MS,
        "gamma_deg": np.degrees(np.asarray(st.gamma_rad, float)),
        "chi_deg": np.degrees(np.asarray(st.chi_rad, float)),
        # an ANP type has no lift curve (its alpha kind is the lift limit): no angle of attack
        "alpha_deg": (np.asarray(st.alpha_deg, float) if getattr(model, "has_alpha", True)
                      else np.full(x.shape, np.nan)),
        "mu_deg": np.degrees(np.asarray(st.mu_rad, float)),
        "thrust_per_engine_lbf": np.asarray(st.thrust_n, float) / (float(model.aircraft.engines) * LBF_TO_N),
        "cl": np.asarray(st.cl, float),
        "cd": np.asarray(st.cd, float),
        "configuration": np.array([names[i] if 0 <= i < len(names) else f"configuration {i}" for i in idx]),
        "configuration_index": idx,
    }
    for kind in viol._fields:
        out[f"violation_{kind}"] = np.broadcast_to(np.asarray(getattr(viol, kind), float), x.shape)
    flow = getattr(rep, "fuel_flow_kg_s", None)
    out["fuel_flow_kg_s"] = (np.asarray(flow, float) if flow is not None
                             else np.full(x.shape, np.nan))  # nan: no fuel model (fuel_kg null)
    return out


def observer_columns(rep, pop, model) -> dict[str, Any]:
    """The noise at every observer of a report, one (N,) array per column of OBSERVER_COLUMNS.

    Percent and number awakened come from :func:`jaxarrival.model.cost.percent_awakened` with the
    model's dose-response and indoor reduction.
    """
    sel = np.asarray(rep.sel_db, float)
    pct = np.asarray(percent_awakened(sel - model.cost_options.indoor_reduction_db, model.dose,
                                      model.cost_options.dose_response), float)
    res = np.asarray(pop.residents, float)
    return {"x_m": np.asarray(pop.x_m, float), "y_m": np.asarray(pop.y_m, float), "residents": res,
            "sel_db": sel, "lamax_db": np.asarray(rep.lamax_db, float), "percent_awakened": pct,
            "awakenings": res * pct / 100.0}


# Settings a run does not read, each with the condition under which it does not (used_settings).
_IDLE_FIT = ("idle_reference_rating", "idle_fit_speed_kt", "idle_fit_altitude_ft")
_ISA_THRUST = ("pressure_lapse_per_ft", "pressure_exponent", "temperature_sl_c",
               "temperature_lapse_c_per_ft")


def _switched_off(section: Any) -> bool:
    return isinstance(section, dict) and section.get("enabled") is False


def used_settings(config: dict) -> dict:
    """The configuration less the settings the run it describes does not read.

    What the configuration alone decides (``config.json``, which ``resume`` and a study compare,
    and every report):

    * ``pareto``: only a run with two or three ``objectives`` reads it;
    * ``night``, ``objective`` and ``traffic``: only a traffic run (``traffic=FILE``);
    * ``geo_outputs``: only a runway scenario (``scenario.runway``) writes geographic files;
    * a part switched off (``pbn``, ``optimizer.polish``, ``constraints.established``; the
      latter's ``enabled: null`` is off in a runway frame such as the paper's) keeps
      ``enabled: false`` alone;
    * a departure on a real runway (``scenario.runway``) has its length: the paper frame's
      ``operation.runway_length_m`` goes;
    * an arrival's ``operation.threshold_crossing_height_ft`` is read only where an ANP approach
      profile is flown (``procedure=``, or a traffic file's routes);
    * the paper's aircraft table read with ``npd_thrust: plain`` never computes F_n/delta: the
      ISA pressure and temperature terms of ``atmosphere`` go.

    Args:
        config: the resolved configuration (a plain dict; not changed).

    Returns:
        A new dict.
    """
    import copy

    out = copy.deepcopy(config)
    if len(out.get("objectives") or ()) < 2:
        out.pop("pareto", None)
    if not out.get("traffic"):
        out.pop("night", None)
        out.pop("objective", None)
        out.pop("traffic", None)
    scenario = out.get("scenario")
    runway = isinstance(scenario, dict) and bool(scenario.get("runway"))
    if not runway:
        out.pop("geo_outputs", None)
    established = (out.get("constraints") or {}).get("established")
    if isinstance(established, dict) and established.get("enabled") is None and not runway:
        established["enabled"] = False  # null: on for a runway scenario, off in a runway frame
    for parent, key in ((out, "pbn"), (out.get("optimizer"), "polish"), (out.get("constraints"), "established")):
        if isinstance(parent, dict) and _switched_off(parent.get(key)):
            parent[key] = {"enabled": False}
    operation = out.get("operation")
    if isinstance(operation, dict) and operation.get("kind") == "departure" and runway:
        operation.pop("runway_length_m", None)  # the paper frame's runway; a real one has its own
    if isinstance(operation, dict) and not out.get("procedure") and not out.get("traffic"):
        operation.pop("threshold_crossing_height_ft", None)  # only an approach profile reads it
    aircraft, atmosphere = out.get("aircraft"), out.get("atmosphere")
    if (isinstance(aircraft, dict) and aircraft.get("kind", "table") == "table"
            and aircraft.get("npd_thrust") == "plain" and isinstance(atmosphere, dict)):
        for key in _ISA_THRUST:
            atmosphere.pop(key, None)
    return out


def reported_config(config: dict, model) -> dict:
    """The configuration as a report states it: the tables and settings the computation used,
    with their sources, and none that it set aside.

    :func:`used_settings`, then what the model built tells:

    * an ANP aircraft's noise comes from its own ANP NPD table (the approach table; a
      departure's departure table), not from ``conf/noise``'s table of the paper's Boeing
      747-400: ``noise.npd`` becomes the table used, with its source (the database, NPD_ID and
      operation mode);
    * of an ANP aircraft's idle settings only those of the way its idle thrust was found (its own
      rating; the fleet's ratio and its fit; the constant floor), of its mass settings only the one
      that gave the mass (``mass_kg`` or the fraction of the landing weight); a departure's mass
      comes from the ANP weights of its stage length and its thrust from ``operation``, so the
      approach's mass, steps weight, stall margin and maximum thrust rating go;
    * a departure flies from brake release to ``scenario.initial``: ``scenario.final`` goes.

    Args:
        config: the resolved configuration (a plain dict; not changed).
        model: the model it built (its ``aircraft_info`` and ``operation``).

    Returns:
        A new dict.
    """
    out = used_settings(config)
    departure = getattr(model, "operation", "arrival") == "departure"
    if departure and isinstance(out.get("scenario"), dict):
        out["scenario"].pop("final", None)
    info = dict(model.aircraft_info)
    if info.get("kind") != "anp":
        return out
    from jaxarrival.model.anp import npd_tables

    if isinstance(out.get("noise"), dict):
        out["noise"]["npd"] = {"source": f"{noise_table_source(model)}, the table the noise was computed with",
                               **npd_tables(info["npd_id"], "D" if departure else "A")}
    aircraft = out.get("aircraft")
    if isinstance(aircraft, dict):
        idle = str(info.get("idle_thrust", ""))
        if idle.startswith("ANP "):          # the type's own idle rating
            unused = (*_IDLE_FIT, "idle_without_rating", "idle_thrust_per_engine_lbf")
        elif idle.startswith("aircraft.idle_thrust_per_engine_lbf"):  # the constant floor
            unused = _IDLE_FIT
        else:                                # the fleet's idle ratio, fitted
            unused = ("idle_thrust_per_engine_lbf",)
        if departure:  # the mass: aircraft.mass_kg, else the stage length's ANP weight
            unused += ("mass_fraction_of_mlw", "steps_weight_fraction_of_mlw", "stall_margin",
                       "max_thrust_rating")
        elif aircraft.get("mass_kg") is not None:  # the mass given, not the landing weight's fraction
            unused += ("mass_fraction_of_mlw",)
        if aircraft.get("mass_kg") is None:
            unused += ("mass_kg",)
        for key in unused:
            aircraft.pop(key, None)
    return out


def noise_table_source(model) -> str:
    """Where the NPD table a model's noise comes from, in words (a report's ``noise_table``)."""
    info = dict(model.aircraft_info)
    if info.get("kind") != "anp":
        return "noise.npd of the configuration"
    from jaxarrival.model.anp import ANP_SOURCE

    mode = "D" if getattr(model, "operation", "arrival") == "departure" else "A"
    return (f"{ANP_SOURCE}: NPD_data.csv, NPD_ID {info['npd_id']}, Op Mode {mode} "
            f"({'departure' if mode == 'D' else 'approach'})")


def night_reported_config(config: dict, models) -> dict:
    """A traffic run's configuration as its report states it: :func:`used_settings`, less what
    each flight sets for itself.

    Every flight composes its own ``aircraft`` and ``operation`` (its type and kind of movement,
    reported per flight as ``aircraft_model`` and ``operation``), so the night's configuration
    states neither; ``noise.npd`` stays only when a flight reads it (the paper's aircraft table),
    each flight's table being its ``noise_table``.

    Args:
        config: the resolved configuration of the night (a plain dict; not changed).
        models: the model of every flight.
    """
    out = used_settings(config)
    out.pop("aircraft", None)
    out.pop("operation", None)
    noise = out.get("noise")
    if isinstance(noise, dict) and all(dict(m.aircraft_info).get("kind") == "anp" for m in models):
        noise.pop("npd", None)
    return out
