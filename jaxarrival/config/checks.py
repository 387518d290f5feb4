"""Value checks of a typed config: one line naming the first bad setting and its value.

The schemas (:mod:`jaxarrival.config.schemas` and each kind's own) catch unknown keys, wrong
types and missing values; these functions check the values. Each kind checks its own settings
(the ``check`` it registered, :mod:`jaxarrival.registry`); these functions call it.
"""

from __future__ import annotations

from jaxarrival.config.schemas import GeoOutputsCfg, ModelConfig, OptimizeConfig, OptimizerCfg
from jaxarrival.errors import increasing, require
from jaxarrival.parsing import is_finite_number
from jaxarrival.registry import lookup, objectives


def check_model_config(cfg: ModelConfig) -> None:
    """Check the values of a typed model configuration.

    Raises:
        InputError: the first bad value, one line naming the setting and the value it got.
    """
    par = cfg.parameterization
    require(2 <= par.order <= 20, "parameterization.order", par.order, "must be between 2 and 20")
    require(par.nodes >= par.order + 2, "parameterization.nodes", par.nodes,
            f"must be at least order + 2 = {par.order + 2}")
    box = par.box
    for ax in ("x", "y", "h"):
        lo, hi = getattr(box, f"{ax}_min_m"), getattr(box, f"{ax}_max_m")
        require(is_finite_number(lo) and is_finite_number(hi) and hi > lo, f"parameterization.box.{ax}_max_m", hi,
                f"must be finite and above {ax}_min_m = {lo}")

    ac = cfg.aircraft
    op = getattr(cfg, "operation", None)
    operation = lookup("operation", getattr(op, "kind", "arrival"))
    if operation.check is not None:
        operation.check(op, cfg)
    require(ac.npd_thrust in ("plain", "corrected"), "aircraft.npd_thrust", ac.npd_thrust,
            "must be plain or corrected")
    kind = lookup("aircraft", ac.kind)
    if kind.check is not None:
        kind.check(ac, cfg)
    check_shared_settings(cfg)
    check_limits(cfg.limits)
    check_night_objective(cfg)


def check_night_objective(cfg: ModelConfig) -> None:
    """``objective``: a registered night objective, and set only where a traffic run reads it."""
    from jaxarrival.traffic.metrics import NIGHT_OBJECTIVES
    require(cfg.objective in NIGHT_OBJECTIVES, "objective", cfg.objective,
            f"must be one of {', '.join(NIGHT_OBJECTIVES)} (the registered night objectives)")
    require(bool(getattr(cfg, "traffic", None)) or cfg.objective == ModelConfig.objective, "objective",
            cfg.objective, "is what a traffic run minimises (traffic=FILE); one flight minimises its "
            "awakenings (objectives=[...] lists two or three for a front)")


def check_limits(limits) -> None:
    """Check ``limits`` (one-line InputError naming the setting)."""
    require(is_finite_number(limits.max_input_file_mb) and limits.max_input_file_mb > 0,
            "limits.max_input_file_mb", limits.max_input_file_mb, "must be positive (MiB)")
    for key in ("max_observers", "max_raster_cells"):
        v = getattr(limits, key)
        require(isinstance(v, int) and not isinstance(v, bool) and v >= 1, f"limits.{key}", v,
                "must be a whole number >= 1")


def check_shared_settings(cfg) -> None:
    """Value checks of the groups every model has: constraints, atmosphere, noise, dose-response."""
    co = cfg.constraints
    require(is_finite_number(co.bank_max_deg) and 0 < co.bank_max_deg < 90, "constraints.bank_max_deg",
            co.bank_max_deg, "must be positive and below 90")
    op = getattr(cfg, "operation", None)
    if lookup("operation", getattr(op, "kind", "arrival")).schema.descends:
        require(is_finite_number(co.gamma_min_deg) and co.gamma_min_deg < 0, "constraints.gamma_min_deg",
                co.gamma_min_deg, "must be negative (a descent)")
        require(is_finite_number(co.gamma_max_deg) and co.gamma_min_deg < co.gamma_max_deg,
                "constraints.gamma_max_deg", co.gamma_max_deg,
                f"must be above gamma_min_deg = {co.gamma_min_deg}")
        require(co.gamma_max_deg <= 0, "constraints.gamma_max_deg", co.gamma_max_deg,
                "must be <= 0 (no climbing on arrival)")
    else:  # a climb (a departure): at least level, and below vertical
        require(is_finite_number(co.gamma_min_deg) and co.gamma_min_deg >= 0, "constraints.gamma_min_deg",
                co.gamma_min_deg, "must be >= 0 (a climb; PANS-OPS's 3.3 % gradient is 1.89 deg)")
        require(is_finite_number(co.gamma_max_deg) and co.gamma_min_deg < co.gamma_max_deg < 90,
                "constraints.gamma_max_deg", co.gamma_max_deg,
                f"must be above gamma_min_deg = {co.gamma_min_deg} and below 90")
    if co.flight_time_max_s is not None:
        require(is_finite_number(co.flight_time_max_s) and co.flight_time_max_s > 0,
                "constraints.flight_time_max_s", co.flight_time_max_s, "must be positive (or null)")
    require(is_finite_number(co.feasibility_tolerance) and co.feasibility_tolerance >= 0,
            "constraints.feasibility_tolerance", co.feasibility_tolerance, "must be >= 0")
    est = co.established
    require(est.enabled is None or isinstance(est.enabled, bool), "constraints.established.enabled",
            est.enabled, "must be true, false or null (null: on for a runway scenario)")
    require(is_finite_number(est.heading_tolerance_deg) and 0 < est.heading_tolerance_deg < 180,
            "constraints.established.heading_tolerance_deg", est.heading_tolerance_deg,
            "must be in (0, 180) degrees")
    require(is_finite_number(est.gamma_min_deg) and is_finite_number(est.gamma_max_deg)
            and est.gamma_min_deg < est.gamma_max_deg, "constraints.established.gamma_max_deg",
            est.gamma_max_deg, f"must be finite and above gamma_min_deg = {est.gamma_min_deg}")

    at = cfg.atmosphere
    for key in ("k_coeff", "t0", "lapse_per_m", "exponent", "rho0_kg_m3", "g_m_s2",
                "pressure_lapse_per_ft", "pressure_exponent", "temperature_lapse_c_per_ft"):
        require(is_finite_number(getattr(at, key)) and getattr(at, key) > 0, f"atmosphere.{key}",
                getattr(at, key), "must be positive")
    require(is_finite_number(at.temperature_sl_c), "atmosphere.temperature_sl_c", at.temperature_sl_c,
            "must be finite")

    nz = cfg.noise
    require(nz.model in ("doc29", "simple"), "noise.model", nz.model, "must be doc29 or simple")
    require(nz.scaled_distance in ("dp", "doc29"), "noise.scaled_distance", nz.scaled_distance,
            "must be dp or doc29")
    for key in ("reference_speed_kt", "min_distance_m", "noise_fraction_floor"):
        require(is_finite_number(getattr(nz, key)) and getattr(nz, key) > 0, f"noise.{key}",
                getattr(nz, key), "must be positive")
    for group in ("lateral", "installation"):
        sub = getattr(nz, group)
        for key in sub.__dataclass_fields__:
            require(is_finite_number(getattr(sub, key)), f"noise.{group}.{key}", getattr(sub, key),
                    "must be finite")
    require(is_finite_number(nz.indoor_reduction_db) and nz.indoor_reduction_db >= 0,
            "noise.indoor_reduction_db", nz.indoor_reduction_db, "must be >= 0")
    npd = nz.npd
    require(len(npd.thrusts_lbf) >= 2 and increasing(npd.thrusts_lbf)
            and all(is_finite_number(t) for t in npd.thrusts_lbf),
            "noise.npd.thrusts_lbf", list(npd.thrusts_lbf), "must be at least 2 increasing thrusts")
    require(len(npd.distances_ft) >= 2 and increasing(npd.distances_ft)
            and all(is_finite_number(d) and d > 0 for d in npd.distances_ft),
            "noise.npd.distances_ft", list(npd.distances_ft),
            "must be at least 2 increasing positive distances")
    shape = (len(npd.thrusts_lbf), len(npd.distances_ft))
    for key in ("sel_db", "lamax_db"):
        rows = getattr(npd, key)
        got = (len(rows), tuple(len(r) for r in rows))
        require(len(rows) == shape[0] and all(len(r) == shape[1] for r in rows),
                f"noise.npd.{key}", got, f"must be {shape[0]} rows of {shape[1]} levels")
        for i, r in enumerate(rows):
            for j, v in enumerate(r):
                require(is_finite_number(v), f"noise.npd.{key}[{i}][{j}]", v, "must be finite")

    dr = cfg.dose_response
    require(dr.kind in ("fican1997", "ansi2008"), "dose_response.kind", dr.kind,
            "must be fican1997 or ansi2008")
    # each coefficient that is set (unset ones take the published defaults): percentages stay in
    # [0, 100] and grow with the level, so awakenings never exceed the residents
    for key, ok, why in (
            ("coeff", lambda v: v > 0, "must be positive"),
            ("threshold_db", lambda v: True, "must be finite"),
            ("exponent", lambda v: v > 0, "must be positive"),
            ("cap_percent", lambda v: 0 < v <= 100, "must be in (0, 100]"),
            ("intercept", lambda v: True, "must be finite"),
            ("slope_per_db", lambda v: v > 0, "must be positive")):
        v = getattr(dr, key)
        if v is not None:
            require(is_finite_number(v) and ok(v), f"dose_response.{key}", v, why)


def check_geo_outputs(geo: GeoOutputsCfg) -> None:
    """Check ``geo_outputs`` (one-line InputError naming the setting)."""
    require(is_finite_number(geo.contour_step_m) and geo.contour_step_m >= 50.0, "geo_outputs.contour_step_m",
            geo.contour_step_m, "must be at least 50 m")
    for key in ("sel_levels_db", "lamax_levels_db"):
        levels = list(getattr(geo, key))
        require(all(is_finite_number(v) for v in levels) and increasing(levels), f"geo_outputs.{key}",
                levels, "must be finite levels in increasing order (may be empty)")
    require(geo.figure_view in ("auto", "geographic", "runway"), "geo_outputs.figure_view", geo.figure_view,
            "must be auto, geographic or runway")


def check_pbn(pbn) -> None:
    """Check ``pbn`` (one-line InputError naming the setting)."""
    for key, positive in (("tolerance_nm", True), ("roll_time_s", False), ("tailwind_kt", False),
                          ("altitude_window_ft", False), ("speed_step_kt", True)):
        v = getattr(pbn, key)
        ok = is_finite_number(v) and (v > 0 if positive else v >= 0)
        require(ok, f"pbn.{key}", v, "must be positive" if positive else "must be at least 0")
    require(is_finite_number(pbn.max_turn_deg) and 0 < pbn.max_turn_deg < 180, "pbn.max_turn_deg",
            pbn.max_turn_deg, "must be in (0, 180) degrees")
    require(isinstance(pbn.max_turns, int) and 0 <= pbn.max_turns <= 30, "pbn.max_turns", pbn.max_turns,
            "must be a whole number from 0 to 30")
    if pbn.bank_max_deg is not None:
        require(is_finite_number(pbn.bank_max_deg) and 0 < pbn.bank_max_deg < 90, "pbn.bank_max_deg",
                pbn.bank_max_deg, "must be in (0, 90) degrees or null (the model's)")
    require(pbn.vertical in ("flyable", "optimum", "constraints"), "pbn.vertical", pbn.vertical,
            "must be flyable, optimum or constraints")
    require(isinstance(pbn.name_prefix, str) and pbn.name_prefix.isalnum() and 1 <= len(pbn.name_prefix) <= 3,
            "pbn.name_prefix", pbn.name_prefix, "must be 1 to 3 letters or digits (fix names have five)")
    at = pbn.paper_frame
    require(is_finite_number(at.latitude_deg) and -90.0 < at.latitude_deg < 90.0, "pbn.paper_frame.latitude_deg",
            at.latitude_deg, "must be in (-90, 90) degrees")
    require(is_finite_number(at.longitude_deg) and -180.0 <= at.longitude_deg <= 180.0,
            "pbn.paper_frame.longitude_deg", at.longitude_deg, "must be in [-180, 180] degrees")
    require(is_finite_number(at.course_true_deg), "pbn.paper_frame.course_true_deg", at.course_true_deg,
            "must be a finite number of degrees")


def check_optimizer_config(opt: OptimizerCfg, cfg=None) -> None:
    """Check the optimiser settings (one-line InputError naming the setting and the value)."""
    require(opt.population_size >= 4, "optimizer.population_size", opt.population_size,
            "must be at least 4")
    require(opt.restarts >= 1, "optimizer.restarts", opt.restarts, "must be at least 1")
    for key in ("generations", "max_evaluations", "stall_generations"):
        v = getattr(opt, key)
        require(v is None or v >= 1, f"optimizer.{key}", v, "must be at least 1 (or null: no limit)")
    require(opt.max_seconds is None or (is_finite_number(opt.max_seconds) and opt.max_seconds > 0),
            "optimizer.max_seconds", opt.max_seconds, "must be positive (or null: no limit)")
    require(any(getattr(opt, k) is not None for k in ("generations", "max_evaluations", "max_seconds",
                                                     "stall_generations")),
            "optimizer.generations", opt.generations, "the search needs a stop rule: set one of "
            "optimizer.generations, max_evaluations, max_seconds or stall_generations")
    require(is_finite_number(opt.stall_tolerance) and 0 <= opt.stall_tolerance < 1,
            "optimizer.stall_tolerance", opt.stall_tolerance, "must be in [0, 1)")
    require(0 <= opt.seed < 2**63, "optimizer.seed", opt.seed, "must be an integer in [0, 2**63)")
    require(opt.checkpoint_every >= 1, "optimizer.checkpoint_every", opt.checkpoint_every,
            "must be at least 1")
    require(opt.eval_chunk >= 1, "optimizer.eval_chunk", opt.eval_chunk, "must be at least 1")
    require(opt.observer_tile >= 1, "optimizer.observer_tile", opt.observer_tile, "must be at least 1")
    kind = lookup("optimizer", opt.strategy)
    if kind.check is not None:
        kind.check(opt, cfg)  # the whole config where the caller has it (None: the section alone)
    pol = opt.polish
    require(pol.steps >= 0, "optimizer.polish.steps", pol.steps, "must be >= 0")
    require(is_finite_number(pol.learning_rate) and pol.learning_rate > 0, "optimizer.polish.learning_rate",
            pol.learning_rate, "must be positive")
    require(is_finite_number(pol.penalty) and pol.penalty > 0, "optimizer.polish.penalty", pol.penalty,
            "must be positive")


def anchor_counts(cfg: OptimizeConfig) -> tuple[int, ...]:
    """A front run's anchor slots per objective, in ``objectives``' order (1 where unlisted)."""
    return tuple(int(dict(cfg.pareto.anchor_slots).get(n, 1)) for n in cfg.objectives)


def check_objectives_config(cfg: OptimizeConfig) -> None:
    """Check ``objectives`` and ``pareto`` (one-line InputError naming the setting)."""
    names = list(cfg.objectives)
    known = list(objectives())
    require(1 <= len(names) <= 3 and len(set(names)) == len(names)
            and all(isinstance(n, str) and n in known for n in names), "objectives",
            names, f"must list one to three distinct of {', '.join(known)}")
    require(len(names) != 1 or names[0] == "awakenings", "objectives", names,
            "a single objective must be awakenings (list two or three for a front)")
    require("hsd" not in names or getattr(cfg, "traffic", None), "objectives", names,
            "hsd is a night's metric: it needs traffic=FILE (docs/traffic.md)")
    require(not ({"hsd", "awakenings"} <= set(names)), "objectives", names,
            "a night's front minimises one noise metric: hsd or awakenings, not both")
    require(len(names) == 1 or cfg.optimizer.stall_generations is None, "optimizer.stall_generations",
            cfg.optimizer.stall_generations, "a front run stops by generations, evaluations or "
            "seconds (the stall rule watches one objective)")
    par = cfg.pareto
    anchors = dict(par.anchor_slots)
    for key, count in anchors.items():
        require(key in known, f"pareto.anchor_slots.{key}", count,
                f"is not an objective (one of {', '.join(known)})")
        require(isinstance(count, int) and not isinstance(count, bool) and count >= 1,
                f"pareto.anchor_slots.{key}", count, "must be a whole number >= 1")
    n_anchor = sum(anchor_counts(cfg)) if len(names) > 1 else 0
    require(len(names) == 1 or par.slots >= n_anchor + 1, "pareto.slots", par.slots,
            f"must be at least {n_anchor + 1} for {len(names)} objectives with {n_anchor} anchor "
            "slots (pareto.anchor_slots)")
    require(par.population_size is None or (isinstance(par.population_size, int)
                                           and par.population_size >= 4),
            "pareto.population_size", par.population_size, "must be a whole number >= 4 or null")
    require(par.evaluations_per_slot is None or (isinstance(par.evaluations_per_slot, int)
                                                and par.evaluations_per_slot >= 1),
            "pareto.evaluations_per_slot", par.evaluations_per_slot, "must be a whole number >= 1 or null")
    require(par.scalarisation in ("chebyshev", "epsilon"), "pareto.scalarisation", par.scalarisation,
            "must be chebyshev or epsilon")
    require(par.archive >= 2, "pareto.archive", par.archive, "must be at least 2")
    require(1 <= par.chosen_points <= 8, "pareto.chosen_points", par.chosen_points, "must be in 1..8")
    if par.reference is not None:
        ref = list(par.reference)
        require(len(ref) == len(names) and all(is_finite_number(v) and v > 0 for v in ref),
                "pareto.reference", ref, f"must be {len(names)} positive numbers (one per objective) "
                "or null")

