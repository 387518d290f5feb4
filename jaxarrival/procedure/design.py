"""The optimum as a procedure, re-flown and evaluated (docs/procedures.md).

:func:`design_procedure` runs the whole chain on one optimum: its track
(:func:`jaxarrival.procedure.fly.optimum_of`), the fewest legs (:func:`jaxarrival.procedure.fit.fit_legs`),
the fixes and their constraints, the procedure re-flown at the model's nodes and evaluated with
the same float64 model as the optimum, and the comparison of the two.
"""

from __future__ import annotations

import math
import time
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from jaxarrival.evaluate.single import TrajectoryReport, evaluate_path, make_trajectory_evaluator
from jaxarrival.model.bernstein import basis_matrices
from jaxarrival.model.feasibility import worst_by_kind
from jaxarrival.procedure.fit import Criteria, Fit, fit_legs
from jaxarrival.procedure.fly import Fix, Optimum, fixes_of, optimum_of, reflown
from jaxarrival.procedure.legs import distance_to_path
from jaxarrival.procedure.profile import solve_flyable
from jaxarrival.units import FT_TO_M, KT_TO_MS, NM_TO_M


class Procedure(NamedTuple):
    """A designed procedure and its re-flown evaluation."""

    fit: Fit
    fixes: list[Fix]
    optimum: Optimum
    report: TrajectoryReport          # the procedure re-flown
    optimum_report: TrajectoryReport  # the optimum, the same model and observers
    summary: dict[str, Any]           # what result.json's "procedure" holds


def bank_limit(model, pbn):
    """h (M,) m -> the RF radius's bank limit (M,) rad: ``pbn.bank_max_deg``, or the model's
    (an arrival's one limit; a departure's limits by height)."""
    c = model.constraints
    if pbn.bank_max_deg is not None:
        return lambda h: np.full(np.shape(h), math.radians(float(pbn.bank_max_deg)))

    def limit(h):
        out = np.full(np.shape(h), float(c.bank_max_rad))
        if c.bank_band_top_m is not None:
            for top, most in zip(tuple(c.bank_band_top_m)[::-1], tuple(c.bank_band_max_rad)[::-1]):
                out = np.where(np.asarray(h) < float(top), float(most), out)
        return out
    return limit


def end_courses(model):
    """(first leg's course, last leg's course), rad, or None where the model leaves it free: a
    departure leaves on the runway course; an arrival that must be established ends on it."""
    c = model.constraints
    first = None if c.course_rad is None else float(c.course_rad)
    last = 0.0 if math.isfinite(float(c.established_heading_max_rad)) else None
    return first, last


def criteria_of(pbn) -> Criteria:
    return Criteria(tolerance_m=float(pbn.tolerance_nm) * NM_TO_M, tailwind_ms=float(pbn.tailwind_kt) * KT_TO_MS,
                    roll_time_s=float(pbn.roll_time_s), max_turn_rad=math.radians(float(pbn.max_turn_deg)),
                    max_turns=int(pbn.max_turns))


def design_procedure(control_points_m, model, nodes: int, observers, pbn, *,
                     optimum_report: TrajectoryReport | None = None, path_evaluator=None) -> Procedure:
    """The procedure of one optimum (module docstring).

    Args:
        control_points_m: (3, n+1) the optimum's control points, m.
        model: the model it was optimised with; nodes: its K.
        observers: the observers both are evaluated on (:class:`jaxarrival.evaluate.Observers`).
        pbn: the ``pbn`` settings (conf/pbn).
        optimum_report: the optimum's float64 report, if already computed (else evaluated here).
        path_evaluator: ``make_trajectory_evaluator(2, K, observers, model, of_path=True)`` to reuse.
    """
    t0 = time.perf_counter()
    cp = np.asarray(control_points_m, np.float64)
    compiling = None
    if path_evaluator is None:  # compile the evaluator beside the fit and the profile (2 cores)
        compiling = _Compiled(make_trajectory_evaluator(2, nodes, observers, model, of_path=True), nodes)
    opt = optimum_of(cp, model, nodes, bank_limit(model, pbn))
    course0, course1 = end_courses(model)
    fit = fit_legs(opt.track, criteria_of(pbn), course0, course1)
    t_fit = time.perf_counter() - t0
    fixes = fixes_of(fit.path, opt, str(pbn.name_prefix), float(pbn.altitude_window_ft), float(pbn.speed_step_kt))
    vertical = str(pbn.vertical)
    solved = None
    if vertical == "flyable":
        solved = solve_flyable(fit.path, opt, fixes, model, nodes)
        r, r1, r2 = solved.r, solved.r1, solved.r2
    else:
        r, r1, r2 = reflown(fit.path, opt, fixes, vertical)
    if compiling is not None:
        path_evaluator = compiling.result()
    rep = evaluate_path(r, r1, r2, None, model, evaluator=path_evaluator)
    if optimum_report is None:  # the optimum through the same compiled evaluator: its path at the nodes
        _, b0, b1, b2 = basis_matrices(cp.shape[1] - 1, nodes)
        optimum_report = evaluate_path(cp @ b0.T, cp @ b1.T, cp @ b2.T, None, model, evaluator=path_evaluator)
        optimum_report = optimum_report._replace(control_points_m=cp)
    summary = _summary(fit, fixes, opt, rep, optimum_report, pbn, course0, course1)
    if solved is not None:
        summary["flyable_profile"] = {"iterations": solved.iterations, "worst_violation": solved.worst,
                                      "largest_height_change_m": solved.moved_m,
                                      "largest_shift_along_legs": solved.shifted}
    summary["time_s"] = {"fit": round(t_fit, 3), "total": round(time.perf_counter() - t0, 3)}
    return Procedure(fit, fixes, opt, rep, optimum_report, summary)


class _Compiled:
    """An evaluator compiled ahead of time in a thread (XLA compiles without the GIL)."""

    def __init__(self, fn, nodes: int):
        import threading
        self._fn, self._out, self._err = fn, None, None
        self._thread = threading.Thread(target=self._work, args=(nodes,), daemon=True)
        self._thread.start()

    def _work(self, nodes):
        try:
            with jax.enable_x64(True):  # thread-local: the caller's precision
                spec = jax.ShapeDtypeStruct((3, nodes), jnp.float64)
                self._out = self._fn.lower(spec, spec, spec).compile()
        except Exception as err:  # noqa: BLE001 - re-raised in the caller's thread
            self._err = err

    def result(self):
        self._thread.join()
        if self._err is not None:
            raise self._err
        return self._out


def _met(rep: TrajectoryReport, fixes: list[Fix]) -> dict:
    """The re-flown path's height and speed at each fix against its constraints (1 ft and
    0.5 kt of slack for the interpolation between nodes)."""
    st = rep.states
    x, y = np.asarray(st.x_m), np.asarray(st.y_m)
    d = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    worst_alt = worst_speed = 0.0
    for f in fixes:
        h_ft = float(np.interp(f.s_m, d, np.asarray(st.h_m))) / FT_TO_M
        v_kt = float(np.interp(f.s_m, d, np.asarray(st.v_i_ms))) / KT_TO_MS
        worst_alt = max(worst_alt, f.alt_lo_ft - h_ft - 1.0, h_ft - f.alt_hi_ft - 1.0)
        over = v_kt - f.speed_kt if f.speed_kind == "AT_OR_BELOW" else abs(v_kt - f.speed_kt)
        worst_speed = max(worst_speed, over - 0.5)
    return {"altitude_excess_ft": round(worst_alt, 2), "speed_excess_kt": round(worst_speed, 2),
            "met": worst_alt == 0.0 and worst_speed == 0.0}


def _summary(fit: Fit, fixes, opt: Optimum, rep, orep, pbn, course0, course1) -> dict:
    path = fit.path
    xy = np.column_stack([np.asarray(rep.states.x_m), np.asarray(rep.states.y_m)])
    flown_dev = float(distance_to_path(path, xy).max())
    dh = np.abs(np.asarray(rep.states.h_m) - opt.r[2, ::(opt.tau.size - 1) // (xy.shape[0] - 1)])

    def rel(a, b):
        return None if not (math.isfinite(a) and math.isfinite(b) and b) else (a - b) / b

    def num(v):
        return None if v is None or not math.isfinite(v) else float(v)

    return {
        "legs": int(2 * path.turns + 1 - np.sum(path.tf_lengths[1:-1] <= 1e-6)) if path.turns else 1,
        "turns": path.turns,
        "fix_count": len(fixes),
        "deviation_m": fit.deviation_m,
        "deviation_nm": fit.deviation_m / NM_TO_M,
        "tolerance_nm": float(pbn.tolerance_nm),
        "criteria": {k: {"value": v[0], "limit": v[1], "met": v[2]} for k, v in fit.checks.items()},
        "criteria_met": all(v[2] for v in fit.checks.values()),
        "stop_reason": fit.stop_reason,
        "tried": fit.tried,
        "vertical": str(pbn.vertical),
        "largest_height_difference_m": float(dh.max()),
        "reflown_off_legs_m": flown_dev,
        "constraints_at_fixes": _met(rep, fixes),
        "first_course_fixed_deg": None if course0 is None else math.degrees(course0),
        "last_course_fixed_deg": None if course1 is None else math.degrees(course1),
        "length_m": path.total_length_m,
        "optimum_length_m": float(opt.s[-1]),
        "procedure": {"awakenings": num(rep.awakenings), "fuel_kg": num(rep.fuel_kg),
                      "flight_time_s": num(rep.flight_time_s), "feasible": rep.feasible,
                      "max_violation": num(rep.max_violation),
                      "worst_violation": worst_by_kind(rep.violations)},
        "optimum": {"awakenings": num(orep.awakenings), "fuel_kg": num(orep.fuel_kg),
                    "flight_time_s": num(orep.flight_time_s), "feasible": orep.feasible,
                    "max_violation": num(orep.max_violation)},
        "awakenings_change": rel(rep.awakenings, orep.awakenings),
        "fuel_change": None if rep.fuel_kg is None or orep.fuel_kg is None else rel(rep.fuel_kg, orep.fuel_kg),
        "settings": {k: getattr(pbn, k) for k in ("tolerance_nm", "max_turns", "bank_max_deg", "tailwind_kt",
                                                   "roll_time_s", "max_turn_deg", "altitude_window_ft",
                                                   "speed_step_kt", "vertical", "name_prefix")},
    }
