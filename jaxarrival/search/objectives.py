"""What a run may minimise: the objectives that ``objectives=[...]`` lists, registered by name.

An objective is one :class:`Objective`: how to read it from the batch evaluator's fitness of a
generation (float32, inside the fused search call) and from a float64 trajectory report (what
the run reports). The built-in ones are awakenings, fuel_kg, flight_time_s and hsd (a night's
people highly sleep disturbed: ``traffic=FILE`` runs only); a new one is
registered with :func:`jaxarrival.registry.register_objective` from its own module (or a
notebook, or a test) and is then accepted by the config checks and the front search without an
edit elsewhere.
"""

from __future__ import annotations

import math
from typing import Callable, NamedTuple

from jaxarrival.registry import register_objective


class Objective(NamedTuple):
    """One objective."""

    name: str               # as listed in ``objectives``
    unit: str               # of the reported value
    of_fitness: Callable    # search.pareto.MOFitness of (...,) arrays -> (...,) array (jit-safe)
    of_report: Callable     # float64 TrajectoryReport -> float (None where not computable)
    needs_fuel: bool = False  # whether the batch evaluator must compute fuel for it
    description: str = ""


def report_value(objective: Objective, report) -> float:
    """The objective's float64 value of a report; +inf where it is not computable (no fuel model)."""
    value = objective.of_report(report)
    return math.inf if value is None else float(value)


register_objective(Objective(
    "awakenings", "people", lambda f: f.objective, lambda rep: rep.awakenings,
    description="expected awakenings over the population (docs/model.md section 9)"))
register_objective(Objective(
    "fuel_kg", "kg", lambda f: f.fuel_kg, lambda rep: rep.fuel_kg, needs_fuel=True,
    description="fuel burnt along the trajectory (openap's fuel flow at the computed thrust)"))
register_objective(Objective(
    "flight_time_s", "s", lambda f: f.flight_time, lambda rep: rep.flight_time_s,
    description="flight time from the initial to the final point"))
register_objective(Objective(
    "hsd", "people", lambda f: f.objective, lambda rep: getattr(rep, "hsd", None),
    description="people highly sleep disturbed by a night's traffic (traffic=FILE; "
                "docs/traffic.md section 3)"))
