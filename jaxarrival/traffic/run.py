"""A traffic run: the night's routes searched together, or given routes evaluated, and its files.

``python -m jaxarrival.optimize traffic=FILE [overrides]`` and ``python -m jaxarrival.evaluate
traffic=FILE [overrides]`` come here (docs/traffic.md). The optimiser of a traffic run is
``optimizer=night`` (CMA-ES sized for a night's vector) unless the command line names another
strategy; the multilevel ``refine`` works on one route's orders and is refused.

The run directory holds what one flight's does, for the night: ``config.json``,
``checkpoint.npz`` and ``convergence.csv`` after every chunk (``resume=`` continues it), then
``result.json`` (totals and the per-route, per-type breakdown), ``observers.csv`` (every metric
and each flight's SEL and L_max at every observer), ``routes.json`` (the control points, which
``evaluate trajectory=`` takes back), ``routes.csv`` (the node histories), ``night.png`` and, in
a runway scenario, ``routes.geojson``, ``contours.geojson`` (L_night and N-above) and ``map.html``.
"""

from __future__ import annotations

import logging
import math
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

import jaxarrival
from jaxarrival.errors import InputError
from jaxarrival.evaluate import Observers, as_observers
from jaxarrival.io import rundir
from jaxarrival.io.atomic import atomic_write_json, atomic_write_text
from jaxarrival.io.report import night_reported_config, noise_table_source, trajectory_columns
from jaxarrival.limits import Limits
from jaxarrival.populations import load_population
from jaxarrival.registry import lookup
from jaxarrival.traffic.file import read_traffic
from jaxarrival.traffic.metrics import NIGHT_OBJECTIVES
from jaxarrival.traffic.night import (
    FlightReport,
    night_key,
    night_objective,
    rank_nights,
    NightReport,
    build_flights,
    check_night,
    evaluate_flights,
    make_layout,
    make_night_evaluator,
    night_frame,
    night_hours,
    night_params,
    night_report,
    straight_night,
)

log = logging.getLogger("jaxarrival.traffic")

ROUTES_JSON = "routes.json"
ROUTES_CSV = "routes.csv"
NIGHT_PNG = "night.png"
ROUTES_GEOJSON = "routes.geojson"


def operations() -> tuple[str, ...]:
    """The operation kinds built (those a traffic file may name)."""
    from jaxarrival.registry import kinds
    return tuple(sorted(kinds("operation")))


def load_traffic(typed, base_overrides, schema, config_name: str):
    """(traffic, flights, population, observers, params) of a traffic config.

    Raises:
        InputError: a bad traffic file, a bad night setting or a flight that cannot be built.
    """
    check_night(typed.night)
    traffic = read_traffic(typed.traffic, operations())
    hours = night_hours(typed.night)
    for r in traffic.routes:
        for h in sorted({h for key, v in r.share if key == "respite" for hs in v for h in hs} - set(hours)):
            raise InputError(f"traffic file {typed.traffic}: route {r.group!r}: share.respite: hour {h} "
                             f"is outside the night period (night.start_hour {typed.night.start_hour}, "
                             f"night.period_h {typed.night.period_h}: hours {list(hours)})")
        for m in r.movements:
            if m.hour is not None and m.hour not in hours:
                raise InputError(f"traffic file {typed.traffic}: route {r.name!r}: hour {m.hour} is "
                                 f"outside the night period (night.start_hour {typed.night.start_hour}, "
                                 f"night.period_h {typed.night.period_h}: hours {list(hours)})")
    flights = build_flights(traffic, base_overrides, schema, config_name)
    ends = {None if f.model.frame is None else (f.model.frame.latitude_deg, f.model.frame.longitude_deg)
            for f in flights}
    if len(ends) > 1:  # one runway end: the night's observers and outputs are in its frame
        raise InputError(f"traffic file {typed.traffic}: every route must use the same runway end")
    pop = load_population(flights[0].cfg.population, flights[0].model.frame, Limits.from_config(typed.limits))
    return traffic, flights, pop, night_params(typed.night)


def night_strategy(opt, n_free: int, tol: float):
    """The configured strategy for a night's vector; ``refine`` (one route's orders) is refused."""
    if hasattr(opt, "levels"):
        raise InputError(f"optimizer={opt.strategy}: refines one route's order; a traffic run "
                         "searches every route at parameterization.order (optimizer=night, the "
                         "default of a traffic run, or cmaes, ga, de)")
    return lookup("optimizer", opt.strategy).build(opt, n_free, tol)


def traffic_run_config(cfg, overrides):
    """(composed config, typed and checked config) of a traffic optimisation: the command line's
    with ``optimizer=night`` unless it names an optimizer.

    Raises:
        InputError: a bad value. One ``objectives`` entry (the default): ``objective`` is
            what the run minimises; two or three: a night's front, whose noise metric (hsd or
            awakenings) is the one ``objectives`` lists.
    """
    from jaxarrival.config import OptimizeConfig, check_config, typed_config
    from jaxarrival.config import compose_config
    from jaxarrival.traffic.night import check_base_overrides
    check_base_overrides(overrides)
    keys = [o.split("=", 1)[0].lstrip("+~") for o in overrides]
    if "optimizer" not in keys:
        cfg = compose_config("config", [*overrides, "optimizer=night"])
    typed = typed_config(cfg, OptimizeConfig)
    check_config(typed)
    names = list(typed.objectives)
    if len(names) == 1 and "objectives" in keys:
        raise InputError(f"objectives={names}: a traffic run's one objective is objective= "
                         f"({', '.join(NIGHT_OBJECTIVES)}); objectives lists two or three for a front")
    if len(names) > 1 and not ({"hsd", "awakenings"} & set(names)):
        raise InputError(f"objectives: a night's front needs its noise metric, hsd or awakenings, "
                         f"got {names}")
    return cfg, typed


def noise_objective(typed) -> str:
    """What the night's evaluator minimises: objective, or in a front the noise metric
    ``objectives`` lists."""
    names = list(typed.objectives)
    if len(names) > 1:
        return "hsd" if "hsd" in names else "awakenings"
    return typed.objective


# --- optimise ---------------------------------------------------------------------------------

def optimize_night(typed, out_dir: Path, config_dict: dict, base_overrides, *, resume_dir=None,
                   guard=None, schema=None) -> dict:
    """Search the night's routes together and write the run directory (see the module docstring).

    Args:
        typed: the validated OptimizeConfig with ``traffic`` set.
        out_dir: the run directory (the resumed one when resuming).
        config_dict: the resolved configuration (config.json, result.json).
        base_overrides: the command line's overrides (each flight's configuration is composed
            from them with its route's operation, point and aircraft).
        resume_dir: continue the run saved there.
        guard: the interrupt guard of the CLI (None: no signal handling).
    """
    from jaxarrival.config import OptimizeConfig
    from jaxarrival.search.driver import (
        Carry,
        StopRule,
        generations_done,
        run_search,
        single_objective_monitor,
    )

    t_start = time.perf_counter()
    schema = schema or OptimizeConfig
    traffic, flights, pop, params = load_traffic(typed, base_overrides, schema, "config")
    opt, par = typed.optimizer, typed.parameterization
    layout = make_layout(flights, int(par.order), typed.night.track)
    objective = noise_objective(typed)
    front_run = len(typed.objectives) > 1
    if front_run:
        from jaxarrival.traffic.split import optimised_groups
        for entry in optimised_groups(flights):
            raise InputError(f"traffic file {typed.traffic}: route {entry!r}: share.split: optimise "
                             "chooses the split for one objective; a front (objectives=...) takes a given split")
    tol = max(f.model.feasibility_tolerance for f in flights)
    night_strategy(opt, layout.n_free, tol)  # refine is refused
    obs = as_observers(pop)
    tie = float(typed.night.hsd_tie_break)
    ev = make_night_evaluator(flights, layout, int(par.nodes), obs, params, objective, tie,
                              chunk=opt.eval_chunk, observer_tile=opt.observer_tile)
    if front_run:  # a night's front: the one-flight front's slots over the night's vector
        from jaxarrival.search.assemble import make_search_strategy, stop_rule
        from jaxarrival.search.front import front_evaluator, front_monitor
        strategy = make_search_strategy(typed, layout.n_free, tol)
        evaluate, rule, monitor = front_evaluator(ev, typed.objectives), stop_rule(opt, typed.pareto), front_monitor()
    else:
        strategy = night_strategy(opt, layout.n_free, tol)
        evaluate, monitor = ev.evaluate, single_objective_monitor(name=objective)
        rule = StopRule(generations=opt.generations, evaluations=opt.max_evaluations,
                        seconds=opt.max_seconds, stall_generations=opt.stall_generations,
                        stall_tolerance=opt.stall_tolerance)
    seeds = straight_night(flights, layout)[None] if opt.seed_straight_line else None
    inputs = rundir.input_digests(typed)
    rundir.check_writable(out_dir)
    frame = night_frame(flights)
    cfg = rundir.run_config(config_dict, typed.population.path, inputs, None if frame is None else frame.record())
    digest = rundir.config_sha256(cfg)
    ckpt = out_dir / rundir.CHECKPOINT
    log.info("night: %d routes, %d flights (route x type), %d movements, %d free parameters, "
             "minimising %s", len(traffic.routes), len(flights), traffic.movements, layout.n_free,
             objective)
    rounds = not front_run and typed.night.design == "rounds"
    with rundir.lock_run_dir(out_dir):
        carry = conv = None
        if resume_dir is not None:
            rundir.check_resume(resume_dir, cfg, None if rounds else rundir.CHECKPOINT)
        if resume_dir is not None and not rounds:
            state, key, conv = rundir.load_checkpoint(ckpt, strategy.name, strategy.state_type, digest)
            carry = Carry(state, key)
            rundir.remove_stale_temporaries(out_dir)
            rundir.write_convergence(out_dir / rundir.CONVERGENCE_CSV, conv)
        else:
            rundir.remove_stale_temporaries(out_dir)
            rundir.write_config(out_dir, cfg)

        convergence_csv = rundir.ConvergenceWriter(out_dir / rundir.CONVERGENCE_CSV)

        def on_chunk(c, rows):
            rundir.save_checkpoint(ckpt, strategy.name, c.state, c.key, rows, digest)
            if len(rows):
                convergence_csv.write(rows)
            if guard is not None:
                guard.check()

        def on_search_end():
            if guard is not None:
                guard.deferring = False
                guard.check()

        if guard is not None:
            guard.deferring = True
        cache: dict = {}

        def nights_of(fl, lay, points):  # (F, D) -> float64 NightReports of the flights ``fl``
            return [night_report(flight_reports_of(fl, lay, p, obs, int(par.nodes), "optimised", cache),
                                 np.asarray(pop.residents), params, fl)
                    for p in np.asarray(points, np.float64)]

        def reevaluate(points):  # (F, D) -> float64 finalists, as the one-flight finalisation's
            return [dict(report=r, awakenings=r.awakenings, feasible=r.feasible,
                         max_violation=r.max_violation, flight_time_s=r.flight_time_s, p=p)
                    for r, p in zip(nights_of(flights, layout, points), np.asarray(points, np.float64))]

        front = None
        if rounds:
            candidates, nights, search = night_rounds(typed, flights, layout, obs, pop, params, objective,
                                                      tie, nights_of, out_dir, digest, guard)
            best = rank_nights(nights, objective, tie)
            rep = nights[best]
            search.update(best_round=best + 1, rounds=[night_totals(r) for r in nights],
                          control_points_normalised=np.asarray(candidates[best]).tolist())
        else:
            run = run_search(strategy, evaluate, rule, jax.random.PRNGKey(int(opt.seed)), seeds=seeds,
                             carry=carry, convergence=conv, checkpoint_every=opt.checkpoint_every,
                             monitor=monitor, on_chunk=on_chunk, on_search_end=on_search_end)
            search = dict(strategy=run.strategy, design="joint", stop_reason=run.stop_reason,
                          evaluations=generations_done(run.convergence) * run.per_generation,
                          search_time_s=run.search_seconds,
                          nights_per_s=(run.generations_here * run.per_generation / run.search_seconds
                                        if run.search_seconds > 0 and run.generations_here else None))
            if front_run:
                from jaxarrival.search.front import finalise_front, objective_row
                straight = night_report(flight_reports_of(flights, layout, straight_night(flights, layout),
                                                          obs, int(par.nodes), "straight line", cache),
                                        np.asarray(pop.residents), params, flights)
                front = finalise_front(run, strategy, typed.objectives, reevaluate,
                                       objective_row(straight, typed.objectives), typed.pareto.chosen_points)
                rep = front.finalists[front.best_restart]["report"]
                search["point"] = "knee of the front"
            else:
                elite = strategy.best(run.carry.state)
                points = np.asarray(elite.x, np.float64)
                reports = nights_of(flights, layout, points)
                best = rank_nights(reports, objective, tie)
                rep = reports[best]
                search.update(best_restart=best, restarts=[night_totals(r) for r in reports],
                              search_objective_float32=float(np.asarray(elite.objective)[best]),
                              control_points_normalised=points[best].tolist())
        if front is None:  # a shared entry's split (split: optimise) for the designed tracks
            rep, flights, split = split_anew(rep, flights, pop, params, objective, tie)
            if split is not None:
                search["split"] = split
        result = night_result(rep, traffic, flights, typed, pop, params, config_dict, inputs, search,
                              wall_time_s=time.perf_counter() - t_start)
        if front is not None:
            result["pareto"] = night_front_dict(front)
            rundir.write_pareto_csv(out_dir / rundir.PARETO_CSV, front)
            (out_dir / rundir.PARETO_DIR).mkdir(exist_ok=True)
            for i in front.front["chosen"]:
                atomic_write_json(out_dir / rundir.PARETO_DIR / f"point_{i}_routes.json",
                                  routes_json(front.finalists[i]["report"]))
        write_night_files(out_dir, rep, flights, pop, params, typed, result)
    log.info("night: %.1f people highly sleep disturbed, %.1f expected awakenings, feasible %s; "
             "wrote %s", rep.hsd, rep.awakenings, rep.feasible, out_dir)
    return result


def split_anew(rep: NightReport, flights, pop, params, objective: str, tie: float):
    """(the night, its flights, a record or None) after :func:`jaxarrival.traffic.split.best_split`
    of every ``split: optimise`` entry's movements for its designed tracks."""
    from jaxarrival.traffic.split import best_split
    residents = np.asarray(pop.residents)

    def rebuild(r, counts):
        return night_report([fr._replace(count=c) for fr, c in zip(r.flights, counts)], residents, params, flights)

    rep, counts, record = best_split(rep, flights, lambda r: night_key(r, objective, tie), rebuild)
    if record is None:
        return rep, flights, None
    return rep, [f._replace(count=c) for f, c in zip(flights, counts)], record


def night_rounds(typed, flights, layout, obs, pop, params, objective, tie, nights_of, out_dir: Path,
                 digest: str, guard):
    """``night.design=rounds`` (:mod:`jaxarrival.traffic.design`): each route alone, then against
    the rest of the night, in turns; every finished route search kept in ``rounds.npz``.

    Returns:
        (the night's vector after each round, their float64 NightReports, result.json's ``search``).
    """
    from jaxarrival.search.driver import StopRule, run_search, single_objective_monitor
    from jaxarrival.traffic.design import ROUNDS_NPZ, design_in_rounds

    opt = typed.optimizer
    totals = {"evaluations": 0, "flight_evaluations": 0, "search_time_s": 0.0, "searches": 0}

    def on_chunk(c, rows):
        if guard is not None:
            guard.check()

    def search_block(strategy, evaluate, key, seeds, evaluations):
        rule = StopRule(generations=opt.generations, evaluations=evaluations, seconds=opt.max_seconds,
                        stall_generations=opt.stall_generations, stall_tolerance=opt.stall_tolerance)
        if guard is not None:
            guard.deferring = True
        run = run_search(strategy, evaluate, rule, key, seeds=seeds, checkpoint_every=opt.checkpoint_every,
                         monitor=single_objective_monitor(name=objective), on_chunk=on_chunk)
        if guard is not None:
            guard.deferring = False
            guard.check()
        done = int(run.convergence[-1, 0]) * run.per_generation if len(run.convergence) else 0
        totals["evaluations"] += done
        totals["search_time_s"] += run.search_seconds
        totals["searches"] += 1
        return np.asarray(strategy.best(run.carry.state).x), run.convergence

    def on_search(conv):
        if len(conv):
            rundir.write_convergence(out_dir / rundir.CONVERGENCE_CSV, conv)

    candidates, nights = design_in_rounds(
        flights, layout, typed, obs, pop, params, objective, tie, search_block, nights_of,
        out_dir / ROUNDS_NPZ, digest, jax.random.PRNGKey(int(opt.seed)), on_search=on_search)
    search = {"strategy": opt.strategy, "design": "rounds", "rounds_run": int(typed.night.rounds),
              "route_searches": totals["searches"], "evaluations_here": totals["evaluations"],
              "search_time_s": totals["search_time_s"],
              "stop_reason": f"{int(typed.night.rounds)} rounds of every route"}
    return candidates, nights, search


def night_front_dict(search) -> dict:
    """result.json's ``pareto`` of a night's front: each point's night totals, first objective
    ascending, the knee (the run's reported night), the chosen points (``pareto/point_<i>_routes.json``)."""
    fr = search.front
    points = [dict(night_totals(f["report"]), control_points_normalised=np.asarray(f["p"]).tolist())
              for f in (search.finalists if len(fr["values"]) else [])]
    return {"objectives": list(fr["objectives"]), "points": points, "knee": fr["knee"],
            "chosen": list(fr["chosen"]), "hypervolume": fr["hypervolume"],
            "hypervolume_reference": np.asarray(fr["reference"], float).tolist(),
            "straight_line": dict(zip(fr["objectives"], fr["straight_line"])),
            "archive_points": fr["archive_points"]}


def flight_reports_of(flights, layout, p, obs: Observers, nodes: int, source: str,
                      cache: dict | None = None) -> list[FlightReport]:
    """The float64 reports of a night's vector ``p`` (D,) (``cache``: as for
    :func:`jaxarrival.traffic.night.evaluate_flights`)."""
    with jax.enable_x64(True):
        q = jnp.asarray(p, jnp.float64)
        cps = [np.asarray(layout.control_points(q, i, f.model)) for i, f in enumerate(flights)]
    return evaluate_flights(flights, cps, obs, nodes, [source] * len(flights), cache)


# --- evaluate ---------------------------------------------------------------------------------

def read_routes(path: str, flights, with_movements: bool = False):
    """{(route, aircraft): (3, n+1) control points} from a ``routes.json`` (as a traffic run
    writes it) or a ``routes.csv`` of control points (route, aircraft, x_m, y_m, h_m, in order);
    with ``with_movements``, also {(route, aircraft): the movements a routes.json gives (None
    where it gives none)}, read in the same pass.

    Raises:
        InputError: an unreadable or malformed file, or one naming a route or type the traffic
            file does not have.
    """
    from jaxarrival.io.readers import read_json_object
    p = Path(path)
    where = f"trajectory file {path}"
    if not p.is_file():
        raise InputError(f"{where}: no such file")
    out: dict = {}
    moves: dict = {}
    if p.suffix.lower() == ".csv":
        import csv
        try:
            rows = list(csv.DictReader(p.read_text(encoding="utf-8-sig").splitlines()))
        except (OSError, UnicodeDecodeError, csv.Error) as err:
            raise InputError(f"{where}: cannot read ({err})") from None
        need = ("route", "aircraft", "x_m", "y_m", "h_m")
        if not rows or any(c not in rows[0] for c in need):
            raise InputError(f"{where}: expected columns {', '.join(need)}")
        for i, r in enumerate(rows, start=2):
            try:
                xyz = [float(r[c]) for c in ("x_m", "y_m", "h_m")]
            except (TypeError, ValueError):
                raise InputError(f"{where}: line {i}: x_m, y_m, h_m must be numbers") from None
            if not all(math.isfinite(v) for v in xyz):
                raise InputError(f"{where}: line {i}: x_m, y_m, h_m must be finite")
            out.setdefault((r["route"], r["aircraft"]), []).append(xyz)
        out = {k: np.asarray(v, np.float64).T for k, v in out.items()}
    else:
        data = read_json_object(p, "trajectory file")
        routes = data.get("routes")
        if not isinstance(routes, dict):
            raise InputError(f"{where}: expected {{\"routes\": {{route: {{aircraft: {{x_m, y_m, h_m}}}}}}}}")
        for rname, types in routes.items():
            if not isinstance(types, dict):
                raise InputError(f"{where}: routes.{rname} must map aircraft to control points")
            for ac, cp in types.items():
                try:
                    arr = np.asarray([cp[k] for k in ("x_m", "y_m", "h_m")], np.float64)
                except (KeyError, TypeError, ValueError, OverflowError):  # an int beyond a float
                    raise InputError(f"{where}: routes.{rname}.{ac}: needs x_m, y_m, h_m lists of "
                                     "numbers of one length") from None
                if arr.ndim != 2 or not np.all(np.isfinite(arr)):
                    raise InputError(f"{where}: routes.{rname}.{ac}: x_m, y_m, h_m must be finite "
                                     "lists of one length")
                out[(rname, ac)] = arr
                moves[(rname, ac)] = cp.get("movements")
    known = {(f.route.name, f.aircraft) for f in flights}
    for k, cp in out.items():
        if k not in known:
            raise InputError(f"{where}: route {k[0]!r}, aircraft {k[1]!r} is not in the traffic file")
        if cp.shape[1] < 3:
            raise InputError(f"{where}: route {k[0]!r}, aircraft {k[1]!r}: needs at least 3 control points")
    return (out, moves) if with_movements else out


def evaluate_night(typed, base_overrides, schema=None) -> tuple[NightReport, dict]:
    """Evaluate a night's given routes in float64: each flight flies its control points from
    ``trajectory=`` (a routes.json or routes.csv), else its route's ``procedure`` (a departure's
    ANP profile), else the straight line (said in the log)."""
    from jaxarrival.config import EvaluateConfig
    from jaxarrival.evaluate import straight_line_control_points
    schema = schema or EvaluateConfig
    traffic, flights, pop, params = load_traffic(typed, base_overrides, schema, "evaluate")
    given, moves = read_routes(typed.trajectory, flights, with_movements=True) if typed.trajectory else ({}, {})
    if moves:
        from jaxarrival.traffic.split import counts_from_routes
        counts = counts_from_routes(flights, moves, f"trajectory file {typed.trajectory}")
        if counts is not None:  # a shared entry's split as the optimisation found it
            flights = [f._replace(count=c) for f, c in zip(flights, counts)]
    cps, sources = [], []
    for f in flights:
        key = (f.route.name, f.aircraft)
        if key in given:
            cps.append(given[key])
            sources.append("given")
        elif f.route.procedure is not None:
            cps.append(f.route.procedure)
            sources.append(f"procedure {f.route.procedure}" + (
                "" if f.route.track is None else " along its track" if not isinstance(f.route.track, str)
                else f" along {f.route.track}"))
        else:
            cps.append(straight_line_control_points(f.model, int(typed.parameterization.order)))
            sources.append("straight line")
            log.info("route %r, %s: no trajectory given: the straight line", f.route.name, f.aircraft)
    obs = as_observers(pop, jnp.float64)
    flights_rep = evaluate_flights(flights, cps, obs, int(typed.parameterization.nodes), sources)
    rep = night_report(flights_rep, np.asarray(pop.residents), params, flights)
    return rep, dict(traffic=traffic, flights=flights, population=pop, params=params)


# --- what a run reports -----------------------------------------------------------------------

def night_totals(rep: NightReport) -> dict:
    """The night's totals (result.json ``night``)."""
    out = {"hsd": rep.hsd, "awakenings": rep.awakenings,
           "awakened_at_least_once_ansi2008_withdrawn": rep.awakened_once,
           "fuel_kg": rep.fuel_kg, "flight_time_s": rep.flight_time_s,
           "feasible": rep.feasible, "max_violation": rep.max_violation,
           "l_night_max_db": float(np.max(rep.l_night_db)) if rep.l_night_db.size else None}
    for t in rep.n_above:
        out[f"n{t:g}_person_events"] = rep.person_events_above(t)
        out[f"n{t:g}_people_with_one_or_more"] = rep.people_with_event_above(t)
    return out


def flight_rows(rep: NightReport, flights) -> list[dict]:
    """Per route and type: movements, the per-movement and the night's numbers, the path."""
    from jaxarrival.model.feasibility import worst_by_kind
    rows = []
    for fr, f in zip(rep.flights, flights):
        r = fr.report
        cp = r.control_points_m
        rows.append({
            "route": fr.route, "operation": f.route.operation, "aircraft": fr.aircraft,
            "movements": fr.count, "source": fr.source,
            **({"shares_entry": f.route.group} if f.route.group else {}),
            **({"threshold_crossing_height_ft": float(f.cfg.operation.threshold_crossing_height_ft)}
               if fr.source.startswith("procedure") and f.model.operation == "arrival" else {}),
            "hours": sorted({m.hour for m in f.route.movements if m.aircraft == fr.aircraft
                             and m.hour is not None}),
            "awakenings_per_movement": r.awakenings, "awakenings": fr.count * r.awakenings,
            "fuel_kg_per_movement": r.fuel_kg,
            "fuel_kg": None if r.fuel_kg is None else fr.count * r.fuel_kg,
            "flight_time_s": r.flight_time_s, "feasible": r.feasible,
            "max_violation": r.max_violation, "constraint_report": worst_by_kind(r.violations),
            "control_points_m": ({k: cp[i].tolist() for i, k in enumerate(("x_m", "y_m", "h_m"))}
                                 if cp.size else None),
            "aircraft_model": dict(f.model.aircraft_info),
            "noise_table": noise_table_source(f.model),
        })
    return rows


def _listed(value):
    """A read setting's tuples as JSON lists (nested ones too)."""
    return [_listed(v) for v in value] if isinstance(value, tuple) else value


def shared_entries(traffic, rep: NightReport, per_route: dict) -> dict:
    """Each shared entry (a route with ``share``): its setting and its tracks' movements (as
    flown: an optimised split's) and awakenings, so that concentrating and spreading a night's
    movements can be compared."""
    flown = {(fr.route, fr.aircraft): fr.count for fr in rep.flights}
    out = {}
    for r in traffic.routes:
        if r.group is None:
            continue
        g = out.setdefault(r.group, {**{k: _listed(v) for k, v in r.share}, "tracks_flown": {}})
        row = per_route.get(r.name, {})
        g["tracks_flown"][r.name] = {
            "movements": {t: flown[(r.name, t)] for t in r.types},
            "awakenings": row.get("awakenings"),
            "hours": sorted({m.hour for m in r.movements if m.hour is not None and m.count > 0}),
        }
    return out


def night_result(rep: NightReport, traffic, flights, typed, pop, params, config_dict, inputs,
                 search=None, wall_time_s=None) -> dict:
    """The content of a traffic run's ``result.json`` (and of ``evaluate traffic= output=``)."""
    per_route, rows = {}, flight_rows(rep, flights)
    for row in rows:
        r = per_route.setdefault(row["route"], {"operation": row["operation"], "movements": 0,
                                                "awakenings": 0.0, "fuel_kg": 0.0})
        if row.get("shares_entry"):
            r["shares_entry"] = row["shares_entry"]
        r["movements"] += row["movements"]
        r["awakenings"] += row["awakenings"]
        r["fuel_kg"] = None if r["fuel_kg"] is None or row["fuel_kg"] is None else r["fuel_kg"] + row["fuel_kg"]
    out = {
        "objective": typed.objective,
        "objective_value": night_objective(rep, typed.objective, float(typed.night.hsd_tie_break)),
        "hsd_tie_break": float(typed.night.hsd_tie_break) if typed.objective == "hsd" else None,
        "night": night_totals(rep),
        "routes": per_route,
        "flights": rows,
        "traffic": {"path": traffic.path, "routes": len(traffic.routes), "flights": len(flights),
                    "movements": traffic.movements, "track": typed.night.track,
                    "shared_entries": shared_entries(traffic, rep, per_route)},
        "metrics": {
            "period_h": float(typed.night.period_h), "start_hour": int(typed.night.start_hour),
            "hsd": dict(params.hsd._asdict()), "n_above_db": list(params.n_above_db),
            "dose_response": flights[0].model.cost_options.dose_response.value,
            "indoor_reduction_db": float(flights[0].model.cost_options.indoor_reduction_db),
            "sources": {
                "hsd": "Commission Directive (EU) 2020/367, annex III of Directive 2002/49/EC "
                       "(aircraft), after WHO 2018; applied where L_night >= hsd.lower_db",
                "l_night": "Directive 2002/49/EC annex I: 10 log10(1/T sum 10^(SEL/10))",
                "awakenings": "single-event dose-response (dose_response) summed over events",
                "n_above": "events whose outdoor L_max exceeds each level",
                "awakened_at_least_once_ansi2008_withdrawn": "ANSI/ASA S12.9-2008 part 6, "
                       "withdrawn by ASA in 2018: for comparison only",
            },
        },
        "population": {"name": pop.name, "path": typed.population.path,
                       "observers": int(len(pop.x_m)), "residents": float(np.sum(pop.residents))},
        **({"runway": night_frame(flights).record()} if night_frame(flights) is not None else {}),
        "order": int(typed.parameterization.order), "nodes": int(typed.parameterization.nodes),
        "versions": {"jaxarrival": jaxarrival.__version__, "jax": jax.__version__,
                     "backend": jax.default_backend(), "devices": len(jax.devices())},
        "inputs": inputs,
        "config": night_reported_config(config_dict, [f.model for f in flights]),
    }
    if search is not None:
        out["search"] = search
        out["seed"] = int(typed.optimizer.seed)
    if wall_time_s is not None:
        out["wall_time_s"] = wall_time_s
    return out


def flight_label(fr) -> str:
    return f"{fr.route}/{fr.aircraft}"


def observer_table(rep: NightReport, pop) -> dict[str, np.ndarray]:
    """observers.csv's columns: position, residents, every night metric, each flight's SEL and L_max."""
    cols = {"x_m": np.asarray(pop.x_m, float), "y_m": np.asarray(pop.y_m, float),
            "residents": rep.residents, "l_night_db": rep.l_night_db,
            "hsd_percent": rep.hsd_percent, "hsd": rep.residents * rep.hsd_percent / 100.0,
            "awakenings": rep.awakenings_per_observer,
            "awakened_once_probability_ansi2008_withdrawn": rep.awakened_once_probability}
    for t, n in rep.n_above.items():
        cols[f"n{t:g}"] = n
    for fr in rep.flights:
        cols[f"sel_db:{flight_label(fr)}"] = fr.report.sel_db
        cols[f"lamax_db:{flight_label(fr)}"] = fr.report.lamax_db
    return cols


def write_observers(path: Path, rep: NightReport, pop) -> None:
    cols = observer_table(rep, pop)
    names = list(cols)
    rows = [[rundir.fmt(v) for v in r] for r in zip(*(cols[c] for c in names))]
    atomic_write_text(path, rundir.csv_text(names, rows))


def routes_json(rep: NightReport) -> dict:
    """``routes.json``: every flight's control points, by route and type (``evaluate trajectory=``)."""
    out: dict = {}
    for fr in rep.flights:
        cp = fr.report.control_points_m
        if cp.size:
            out.setdefault(fr.route, {})[fr.aircraft] = {**{k: cp[i].tolist() for i, k in
                                                            enumerate(("x_m", "y_m", "h_m"))},
                                                         "movements": int(fr.count)}
    return {"routes": out}


def write_routes_csv(path: Path, rep: NightReport, flights) -> None:
    """``routes.csv``: the node histories of every flight, route and aircraft first."""
    header, rows = None, []
    for fr, f in zip(rep.flights, flights):
        cols = trajectory_columns(fr.report, f.model)
        names = list(cols)
        header = header or ["route", "aircraft", *names]
        text = {"configuration", "configuration_index"}
        for k in range(len(cols["t_s"])):
            rows.append([fr.route, fr.aircraft, *(str(cols[c][k]) if c in text else rundir.fmt(cols[c][k])
                                                   for c in names)])
    atomic_write_text(path, rundir.csv_text(header, rows))


def write_night_files(out_dir: Path, rep: NightReport, flights, pop, params, typed, result: dict) -> None:
    """Every file of a traffic run but the search's (see the module docstring); result.json last."""
    write_observers(out_dir / rundir.OBSERVERS_CSV, rep, pop)
    atomic_write_json(out_dir / ROUTES_JSON, routes_json(rep))
    write_routes_csv(out_dir / ROUTES_CSV, rep, flights)
    frame = flights[0].model.frame
    grid = night_grid(rep, flights, typed, params) if frame is not None else None
    if frame is not None:
        from jaxarrival.traffic.geo import write_night_geographic
        written = write_night_geographic(out_dir, frame, rep, flights, pop, grid, typed, result)
        log.info("wrote %s", ", ".join(written))
    rundir.write_result(out_dir, result)
    if typed.figures:
        from jaxarrival.viz.night import save_night_figure
        save_night_figure(out_dir / NIGHT_PNG, rep, flights, pop, grid, result,
                          typed.night.l_night_levels_db)


def night_grid(rep: NightReport, flights, typed, params):
    """(x (nx,), y (ny,), {metric: (ny, nx)}) of L_night and each N-above on the contour grid of
    ``geo_outputs.contour_step_m`` (the night's flights re-evaluated there in float64)."""
    from jaxarrival.geo.export import contour_grid
    step = float(getattr(getattr(typed, "geo_outputs", None), "contour_step_m", 1000.0) or 1000.0)
    gx, gy = contour_grid(typed.parameterization.box, step)
    xx, yy = np.meshgrid(gx, gy)
    obs = Observers(*(np.asarray(a, np.float64) for a in (xx.ravel(), yy.ravel(), np.ones(xx.size))))
    cps = [fr.report.control_points_m if fr.report.control_points_m.size else fr.source.split(" ", 1)[1]
           for fr in rep.flights]
    grid_rep = evaluate_flights(flights, cps, obs, int(typed.parameterization.nodes),
                                [fr.source for fr in rep.flights])
    night = night_report(grid_rep, np.ones(xx.size), params, flights)
    metrics = {"l_night_db": night.l_night_db.reshape(xx.shape)}
    for t, n in night.n_above.items():
        metrics[f"n{t:g}"] = np.asarray(n, float).reshape(xx.shape)
    return gx, gy, metrics


def summary_text(rep: NightReport, flights) -> str:
    """The table the CLI prints: one line per flight, then the night's totals."""
    lines = [f"{'route':<12} {'aircraft':<10} {'moves':>5} {'awak./move':>11} {'fuel/move':>10} "
             f"{'feasible':>8}  source"]
    for fr in rep.flights:
        r = fr.report
        fuel = "null" if r.fuel_kg is None else f"{r.fuel_kg:.1f}"
        lines.append(f"{fr.route:<12} {fr.aircraft:<10} {fr.count:>5} {r.awakenings:>11.1f} "
                     f"{fuel:>10} {'yes' if r.feasible else 'no':>8}  {fr.source}")
    t = night_totals(rep)
    fuel = "null" if t["fuel_kg"] is None else f"{t['fuel_kg']:.0f} kg"
    above = ", ".join(f"N{k:g} {rep.person_events_above(k):.0f} person-events" for k in rep.n_above)
    lines.append(f"night: {t['hsd']:.1f} highly sleep disturbed, {t['awakenings']:.1f} expected "
                 f"awakenings, L_night max {t['l_night_max_db']:.1f} dB, {above}, fuel {fuel}, "
                 f"feasible {'yes' if t['feasible'] else 'no'}")
    return "\n".join(lines)


def read_night_result(path) -> dict:
    """A traffic run's result.json, read back (a damaged file: one InputError line)."""
    from jaxarrival.io.readers import read_json_object
    data = read_json_object(Path(path), "result file")
    if "night" not in data or "flights" not in data:
        raise InputError(f"result file {path}: not a traffic run's result (no 'night' and 'flights')")
    return data

