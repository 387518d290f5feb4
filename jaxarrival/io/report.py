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


def reported_config(config: dict, model) -> dict:
    """The configuration as a report states it: the tables the computation used, not the ones
    it set aside.

    An ANP aircraft's noise comes from its own ANP NPD table (the approach table; a departure's
    departure table), not from ``conf/noise``'s table of the paper's Boeing 747-400, which the
    composed configuration still holds: ``noise.npd`` becomes the table used, with its source
    (the database, NPD_ID and operation mode). Anything else is the configuration as given.

    Args:
        config: the resolved configuration (a plain dict; not changed).
        model: the model it built (its ``aircraft_info`` and ``operation``).

    Returns:
        A new dict (or ``config`` itself when nothing differs).
    """
    import copy

    info = dict(model.aircraft_info)
    if info.get("kind") != "anp" or not isinstance(config.get("noise"), dict):
        return config
    from jaxarrival.model.anp import ANP_SOURCE, npd_tables

    mode = "D" if getattr(model, "operation", "arrival") == "departure" else "A"
    out = copy.deepcopy(config)
    out["noise"]["npd"] = {
        "source": (f"{ANP_SOURCE}: NPD_data.csv, NPD_ID {info['npd_id']}, Op Mode {mode} "
                   f"({'departure' if mode == 'D' else 'approach'}), the table the noise was computed with"),
        **npd_tables(info["npd_id"], mode)}
    return out
