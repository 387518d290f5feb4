"""Evaluate arrival trajectories: one with its full report, or a whole population in one call.

- :func:`evaluate_trajectory` (``single``): control points in metres (3, n+1) ->
  :class:`TrajectoryReport` (awakenings, flight time, feasibility, SEL and L_max per observer,
  every node history); the float64 path of every reported number.
- :func:`make_batch_evaluator` (``batch``): built once from (order, nodes, observers, model); maps
  normalised free parameters p (P, 3(n-1)) in [0, 1] to (awakenings, max_violation, flight_time),
  each (P,), in ONE jitted call, sharded over the JAX devices (``sharding``) and tiled for memory.
- ``kernel``: one trajectory, one observer tile: what both of them (and the polish) map.

Command line: ``python -m jaxarrival.evaluate trajectory=FILE.json output=OUT.json [overrides]``
(see :mod:`jaxarrival.cli.evaluate`).
"""

from jaxarrival.evaluate.batch import BatchEvaluator, make_batch_evaluator
from jaxarrival.evaluate.kernel import (
    Observers,
    as_observers,
    control_points_from_normalised,
    normalised_from_control_points,
    straight_line_control_points,
    tile_observers,
)
from jaxarrival.evaluate.single import (
    TrajectoryReport,
    evaluate_trajectory,
    make_trajectory_evaluator,
)

__all__ = [
    "BatchEvaluator", "Observers", "TrajectoryReport", "as_observers",
    "control_points_from_normalised", "evaluate_trajectory", "make_batch_evaluator",
    "make_trajectory_evaluator", "normalised_from_control_points", "straight_line_control_points",
    "tile_observers",
]
