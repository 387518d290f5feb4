"""``python -m jaxarrival.evaluate``: evaluate one trajectory on one population, in float64.

Usage::

    python -m jaxarrival.evaluate trajectory=FILE.json population=file population.path=FILE.csv \
        output=OUT.json [any override, e.g. noise.model=simple dose_response=ansi2008 \
        aircraft.wing_area_m2=541.2]

An ANP procedural profile instead of a trajectory: a departure's (docs/departures.md), an
arrival's approach (docs/ANP_MODEL.md section 8), straight or along ``track=`` waypoints::

    python -m jaxarrival.evaluate operation=departure procedure=ICAO_A aircraft=anp \
        aircraft.anp_id=737800 population=case1 output=OUT.json
    python -m jaxarrival.evaluate procedure=DEFAULT aircraft=anp aircraft.anp_id=737800 \
        population=case1 track=RUN_DIR/procedure/waypoints.csv output=OUT.json

The trajectory file is ``{"x_m": [...], "y_m": [...], "h_m": [...]}``: n+1 control points each,
end points included; the order n is the length minus one. Without ``trajectory=`` the default
straight-line trajectory of order ``parameterization.order`` is evaluated. Without
``population=file`` the named population is used (baseline, case1, case2, ``population=map``
with ``population.path=`` a map text file, or ``population=raster`` with ``population.path=`` a
census raster, .asc or GeoTIFF, and ``population.threshold_x_m=``, ``population.threshold_y_m=``,
``population.runway_heading_deg=``). Bad input: one line on stderr, exit status 2.

One evaluation writes no run directory and sweeps nothing, so this command composes its
configuration with Hydra's compose API; the optimiser, whose runs are Hydra jobs with output
directories, sweeps and launchers, is an ``@hydra.main`` app (:mod:`jaxarrival.cli.optimize`).
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from omegaconf import OmegaConf

from jaxarrival.cli.common import one_line_warnings, run_cli
from jaxarrival.cli.xla_cache import use_compilation_cache
from jaxarrival.config import EvaluateConfig, check_model_config, compose_config, typed_config
from jaxarrival.errors import InputError
from jaxarrival.parsing import is_finite_number
from jaxarrival.evaluate import as_observers, evaluate_trajectory, straight_line_control_points
from jaxarrival.geo.scenario import runway_report
from jaxarrival.limits import Limits, check_file_size
from jaxarrival.populations.base import population_label
from jaxarrival.populations.extent import footprint, outside_data, warn_if_outside
from jaxarrival.io.atomic import atomic_write_json
from jaxarrival.io.report import reported_config, trajectory_columns
from jaxarrival.io.rundir import input_digests
from jaxarrival.model import build_model
from jaxarrival.model.feasibility import worst_by_kind
from jaxarrival.populations import load_population, warn_if_box_uncovered

log = logging.getLogger("jaxarrival.evaluate")

HELP = __doc__


MAX_CONTROL_POINTS = 21
"""The most control points a trajectory file may have: order 20, parameterization.order's limit."""


def read_trajectory(path: str, limits: Limits = Limits()) -> np.ndarray:
    """Read a trajectory file into (3, n+1) control points, metres.

    Numbers written as integers are taken as floats; strings (``"1200"``), booleans and a top
    level that is a list are refused. A file over ``limits.max_input_file_mb`` is refused before
    it is read, one of more than :data:`MAX_CONTROL_POINTS` points before its numbers are looked at.

    Raises:
        InputError: missing file, not JSON, a missing or unknown key, lengths that differ, fewer
            than 3 points or more than :data:`MAX_CONTROL_POINTS`, non-numeric or non-finite
            numbers, a file over the size limit.
    """
    p = Path(path)
    where = f"trajectory file {path}"
    if not p.is_file():
        raise InputError(f"{where}: no such file")
    check_file_size(p, "trajectory file", limits)
    try:
        data = json.loads(p.read_text(encoding="utf-8-sig"))  # a byte-order mark allowed
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise InputError(f"{where}: not valid JSON ({err.msg if hasattr(err, 'msg') else err})") from None
    except RecursionError:
        raise InputError(f"{where}: not valid JSON (nested too deeply)") from None
    except OSError as err:
        raise InputError(f"{where}: cannot read ({err.strerror or err})") from None
    except ValueError as err:  # an integer of more digits than Python converts (4300)
        raise InputError(f"{where}: not valid JSON ({err})") from None
    if not isinstance(data, dict):
        raise InputError(f"{where}: expected an object with keys x_m, y_m, h_m, got {type(data).__name__}")
    keys = ("x_m", "y_m", "h_m")
    missing = [k for k in keys if k not in data]
    if missing:
        raise InputError(f"{where}: missing key {missing[0]!r} (expected x_m, y_m, h_m)")
    unknown = sorted(set(data) - set(keys))
    if unknown:
        raise InputError(f"{where}: unknown key {unknown[0]!r} (expected x_m, y_m, h_m)")
    rows = []
    for k in keys:
        v = data[k]
        if not isinstance(v, list):
            raise InputError(f"{where}: {k} must be a list of numbers, got {type(v).__name__}")
        if len(v) > MAX_CONTROL_POINTS:
            raise InputError(f"{where}: {k} has {len(v)} control points, more than {MAX_CONTROL_POINTS} "
                             "(order 20, the highest parameterization.order)")
        for i, x in enumerate(v):
            if isinstance(x, bool) or not isinstance(x, (int, float)):
                raise InputError(f"{where}: {k}[{i}] is not a number: {x!r}")
            if not is_finite_number(x):  # an int too large for a float included
                raise InputError(f"{where}: {k}[{i}] is not finite: {x!r}")
        rows.append(v)
    lengths = [len(r) for r in rows]
    if len(set(lengths)) != 1:
        raise InputError(f"{where}: x_m, y_m, h_m have different lengths {lengths}")
    if lengths[0] < 3:
        raise InputError(f"{where}: needs at least 3 control points (order 2), got {lengths[0]}")
    return np.array(rows, dtype=np.float64)


def report_dict(report, population, model, config: dict, inputs: dict | None = None) -> dict:
    """The JSON report of one evaluated trajectory (see the README for the keys).

    ``inputs``: :func:`jaxarrival.io.rundir.input_digests` of the population and trajectory files.
    """
    st = report.states
    by_kind = worst_by_kind(report.violations)
    # every column of trajectory.csv (jaxarrival.io.report), as lists
    histories = {k: _nan_to_none(np.asarray(v).tolist())
                 for k, v in trajectory_columns(report, model).items()}
    return {
        "awakenings": report.awakenings,
        "flight_time_s": report.flight_time_s,
        "fuel_kg": report.fuel_kg,
        "fuel_note": model.fuel_note,
        "feasible": report.feasible,
        "max_violation": report.max_violation,
        "max_violation_by_kind": by_kind,
        "order": int(report.control_points_m.shape[1] - 1),
        "nodes": int(st.t_s.shape[0]),
        "control_points_m": {k: report.control_points_m[i].tolist()
                             for i, k in enumerate(("x_m", "y_m", "h_m"))},
        "residents": float(np.sum(population.residents)),
        "population_footprint_m": footprint(population).tolist(),
        "outside_population_data": outside_data(population, st.t_s, st.x_m, st.y_m),
        "sel_db": report.sel_db.tolist(),
        "lamax_db": report.lamax_db.tolist(),
        "observers": np.stack([population.x_m, population.y_m, population.residents], 1).tolist(),
        "node_histories": histories,
        "inputs": inputs or {},
        **({"runway": runway_report(model.frame, model.end_points_m)} if model.frame is not None else {}),
        "aircraft": dict(model.aircraft_info),
        **({"operation": dict(model.operation_info)} if model.operation_info else {}),
        "config": reported_config(config, model),
    }


def _nan_to_none(values: list) -> list:
    """NaN (a quantity the model does not have) as JSON null."""
    return [None if isinstance(v, float) and math.isnan(v) else v for v in values]


def summary_lines(name: str, rep) -> str:
    kinds = rep.violations._fields
    worst = {k: float(np.max(getattr(rep.violations, k))) for k in kinds}
    binding = max(worst, key=worst.get)
    fuel = "null" if rep.fuel_kg is None else f"{rep.fuel_kg:.1f}"
    return (f"{name:<12} {rep.awakenings:>12.1f} {rep.flight_time_s:>10.1f} {fuel:>10} "
            f"{'yes' if rep.feasible else 'no':>9} {rep.max_violation:>10.4f}  {binding}")


SUMMARY_HEADER = (f"{'population':<12} {'awakenings':>12} {'time (s)':>10} {'fuel (kg)':>10} "
                  f"{'feasible':>9} {'max viol.':>10}  worst constraint")


def main(argv: list[str]) -> int:
    if any(a in ("-h", "--help") for a in argv):
        print(HELP)
        return 0
    cfg = compose_config("evaluate", argv)
    if cfg.get("traffic"):  # the routes name the aircraft and operation: refuse them here first
        from jaxarrival.traffic.night import check_base_overrides
        check_base_overrides(argv)
    typed = typed_config(cfg, EvaluateConfig)
    if typed.precision not in ("float64", "float32"):
        raise InputError(f"precision: must be float64 or float32, got {typed.precision!r}")
    resolved = OmegaConf.to_container(cfg, resolve=True)
    if typed.traffic:  # a night's traffic (docs/traffic.md)
        return evaluate_traffic_cli(typed, argv, resolved)
    cp = read_trajectory(typed.trajectory, Limits.from_config(typed.limits)) if typed.trajectory else None
    if cp is not None:  # the trajectory's order is the one evaluated, and the one reported
        order = int(cp.shape[1] - 1)
        typed = dataclasses.replace(typed, parameterization=dataclasses.replace(
            typed.parameterization, order=order))
        resolved["parameterization"]["order"] = order
    check_model_config(typed)
    if typed.precision == "float64":
        jax.config.update("jax_enable_x64", True)

    if typed.procedure is not None and getattr(typed.aircraft, "kind", "table") != "anp":
        raise InputError(f"procedure: {typed.procedure!r} is an ANP procedural profile; it needs "
                         "aircraft=anp (aircraft.anp_id=...), a departure's with operation=departure")
    if typed.procedure is not None and cp is not None:
        raise InputError("procedure: give a trajectory file or a procedure, not both")
    if typed.track is not None and typed.procedure is None:
        raise InputError(f"track: {typed.track!r} is the ground track an ANP procedural profile is "
                         "flown along; it needs procedure=")
    model = build_model(typed)
    pop = load_population(typed.population, model.frame, Limits.from_config(typed.limits))
    box = OmegaConf.to_container(OmegaConf.structured(typed.parameterization.box))
    warn_if_box_uncovered(pop, box, typed.population.margin_m, model.frame)
    if typed.procedure is not None:
        return evaluate_procedure_cli(typed, model, pop, resolved)
    if cp is None:
        cp = straight_line_control_points(model, typed.parameterization.order)
    else:
        gap = np.abs(cp[:, [0, -1]] - model.end_points_m).max()
        if gap > 1.0:
            log.warning("the trajectory's end points are %.0f m from the scenario's", gap)
    dtype = jnp.float64 if typed.precision == "float64" else jnp.float32
    rep = evaluate_trajectory(cp, as_observers(pop, dtype), model,
                              nodes=typed.parameterization.nodes, dtype=dtype)
    warn_if_outside(pop, outside_data(pop, rep.states.t_s, rep.states.x_m, rep.states.y_m))
    print(SUMMARY_HEADER)
    print(summary_lines(population_label(pop.name), rep))
    if typed.output:
        atomic_write_json(typed.output, report_dict(rep, pop, model, resolved, input_digests(typed)))
        print(f"wrote {typed.output}")
    return 0


def evaluate_procedure_cli(typed, model, pop, resolved: dict) -> int:
    """``procedure=``: an ANP procedural profile (a departure's, docs/departures.md; an
    arrival's approach, docs/ANP_MODEL.md section 8), straight or along ``track=``, evaluated by
    the same model."""
    from jaxarrival.operations.approach import evaluate_approach
    from jaxarrival.operations.profile import evaluate_procedure, profile_table
    from jaxarrival.operations.track import read_track, track_record

    track = None if typed.track is None else read_track(typed.track, model.frame)
    arrival = model.operation == "arrival"
    fly = evaluate_approach if arrival else evaluate_procedure
    rep, segs, flown = fly(typed, model, typed.procedure, as_observers(pop, jnp.float64), track=track)
    if track is not None:
        ground = track_record(track, flown, rep.states)
    else:
        ground = ("the straight line from the initial point to the final point" if arrival
                  else "straight out along the runway course")
    warn_if_outside(pop, outside_data(pop, rep.states.t_s, rep.states.x_m, rep.states.y_m))
    print(SUMMARY_HEADER)
    print(summary_lines(population_label(pop.name), rep))
    if typed.output:
        out = report_dict(rep, pop, model, resolved, input_digests(typed))
        for key in ("order", "control_points_m"):
            out.pop(key)
        out["procedure"] = {"id": typed.procedure, "ground_track": ground, "segments": profile_table(segs)}
        if model.operation == "departure":
            out["procedure"]["stage_length"] = str(typed.operation.stage_length)
        else:
            out["procedure"]["distances"] = "before the threshold, ft"
            out["procedure"]["threshold_crossing_height_ft"] = float(typed.operation.threshold_crossing_height_ft)
        atomic_write_json(typed.output, out)
        print(f"wrote {typed.output}")
    return 0


def evaluate_traffic_cli(typed, argv: list[str], resolved: dict) -> int:
    """``traffic=FILE``: every flight of the night flies its route from ``trajectory=`` (a
    routes.json or routes.csv), its route's ``procedure``, or the straight line; the night's
    metrics in float64 (docs/traffic.md)."""
    from jaxarrival.traffic.night import check_base_overrides
    from jaxarrival.traffic.run import evaluate_night, night_result, summary_text, write_observers

    if typed.precision != "float64":
        raise InputError("precision: a traffic evaluation reports in float64")
    if typed.procedure is not None:
        raise InputError("procedure: a traffic file gives each departure route's procedure")
    jax.config.update("jax_enable_x64", True)
    rep, parts = evaluate_night(typed, check_base_overrides(argv))
    print(summary_text(rep, parts["flights"]))
    if typed.output:
        out = night_result(rep, parts["traffic"], parts["flights"], typed, parts["population"],
                           parts["params"], resolved, input_digests(typed))
        atomic_write_json(typed.output, out)
        observers = Path(typed.output).with_suffix(".observers.csv")
        write_observers(observers, rep, parts["population"])
        print(f"wrote {typed.output}, {observers}")
    return 0


def entry() -> None:
    """Console-script entry point."""
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    use_compilation_cache()
    with one_line_warnings():
        run_cli(main)


if __name__ == "__main__":
    entry()
