"""Evaluate the default (straight-line) trajectory on the three built-in populations.

    .venv/bin/python scripts/evaluate_default.py [overrides...]

Prints one row per population: awakenings, flight time, feasibility and the worst constraint.
The straight line is infeasible (it needs less than idle thrust while it decelerates on a constant
flight-path angle): that is expected, and the table shows why.
"""

from __future__ import annotations

import sys

import jax

import jaxarrival  # noqa: F401  (before jax)

jax.config.update("jax_enable_x64", True)

from jaxarrival.cli.common import run_cli  # noqa: E402
from jaxarrival.cli.evaluate import SUMMARY_HEADER, summary_lines  # noqa: E402
from jaxarrival.config import load_config  # noqa: E402
from jaxarrival.evaluate import (  # noqa: E402
    as_observers,
    evaluate_trajectory,
    make_trajectory_evaluator,
    straight_line_control_points,
)
from jaxarrival.model import build_model  # noqa: E402
from jaxarrival.populations import load_population  # noqa: E402


def main(argv: list[str]) -> int:
    print(SUMMARY_HEADER)
    for name in ("baseline", "case1", "case2"):
        typed, _ = load_config("evaluate", [f"population={name}", *argv])
        model = build_model(typed)
        obs = as_observers(load_population(typed.population), jax.numpy.float64)
        order, nodes = typed.parameterization.order, typed.parameterization.nodes
        cp = straight_line_control_points(model, order)
        rep = evaluate_trajectory(cp, obs, model, nodes=nodes,
                                  evaluator=make_trajectory_evaluator(order, nodes, obs, model))
        print(summary_lines(name, rep))
    return 0


if __name__ == "__main__":
    run_cli(main, sys.argv[1:])
