"""The arrival (``operation=arrival``, conf/operation/arrival.yaml, the default): the paper's
arrival from the scenario's initial point to its final one (docs/model.md), the model
:func:`jaxarrival.model.build.build_arrival_model` builds.
"""

from __future__ import annotations

from dataclasses import dataclass

from jaxarrival.config.schemas import OperationBaseCfg
from jaxarrival.errors import InputError, require
from jaxarrival.parsing import is_finite_number
from jaxarrival.geo.scenario import check_end_in_box, scenario_end_points
from jaxarrival.model.build import build_arrival_model
from jaxarrival.registry import register_kind
from jaxarrival.units import FT_TO_M


@dataclass
class ArrivalCfg(OperationBaseCfg):
    """conf/operation/arrival.yaml: an arrival (its numbers are the scenario's and the constraints')."""

    kind: str = "arrival"
    threshold_crossing_height_ft: float = 50.0  # an ANP approach profile (evaluate procedure=) crosses the threshold this high


def check_arrival(op, cfg) -> None:
    """The arrival's checks (``operation=arrival``): its end points against the search box and
    an end speed below the start's (its flight-path angles: :func:`check_shared_settings`)."""
    require(is_finite_number(op.threshold_crossing_height_ft) and 0 <= op.threshold_crossing_height_ft < 1000,
            "operation.threshold_crossing_height_ft", op.threshold_crossing_height_ft, "must be in [0, 1000) ft")
    if cfg.constraints.departure is not None:
        raise InputError("constraints.departure: set, but it is a departure's (operation=departure); "
                         "an arrival takes constraints=default")
    box = cfg.parameterization.box
    ac = cfg.aircraft
    sc = cfg.scenario
    ends = scenario_end_points(sc)
    if sc.final.v_kt is None:
        require(ac.brings_approach_speed, "scenario.final.v_kt", None,
                "must be set (only an ANP aircraft brings its own approach speed)")
    for end, pt in zip(("initial", "final"), ends[:2]):
        if ends.frame is not None:
            check_end_in_box(end, pt, box, ends.frame, getattr(sc, end))
            continue
        for ax, val, key in (("x", pt.x_m, "x_m"), ("y", pt.y_m, "y_m"), ("h", pt.h_ft * FT_TO_M, "h_ft")):
            lo, hi = getattr(box, f"{ax}_min_m"), getattr(box, f"{ax}_max_m")
            require(lo <= val <= hi, f"scenario.{end}.{key}", getattr(pt, key),
                    (f"in metres ({val:.1f} m) " if ax == "h" else "")
                    + f"must lie inside the search box [{lo}, {hi}] m")
    if sc.final.v_kt is not None:
        require(sc.final.v_kt < sc.initial.v_kt, "scenario.final.v_kt", sc.final.v_kt,
                f"must be below scenario.initial.v_kt = {sc.initial.v_kt} (an arrival decelerates)")


register_kind("operation", "arrival", ArrivalCfg, check=check_arrival, build=build_arrival_model)
