"""The strategy interface every search strategy implements.

A strategy is a :class:`Strategy` of pure functions over a NamedTuple state, with explicit keys:

- ``init(key, seeds=None) -> state``: a fresh state; ``seeds`` (S, D) are points the first
  candidates should contain (e.g. the straight line), or None.
- ``ask(key, state) -> (candidates, state)``: candidates (R, P, D) in the normalised box [0, 1]^D,
  R restarts side by side, P candidates each; they are evaluated exactly as returned.
- ``tell(state, candidates, fitness) -> state``: ``fitness`` is a :class:`Fitness` of (R, P)
  arrays for those candidates.
- ``best(state) -> Elite``: each restart's best point so far by the feasibility rules.
- ``metrics(state) -> Metrics``: per-restart progress figures of the last generation.
- ``set_budget(state, generations) -> state`` (optional, None for most): a strategy that spends
  its budget in stages (the multilevel :mod:`jaxarrival.search.refine`) is told the total
  number of generations by the driver, from the stop rule.
- ``fidelity(state) -> int32 index`` (optional, None for most): a strategy whose stages are
  searched at several fidelities (refine's coarse levels on fewer nodes) says which of the
  evaluators the driver was given scores the candidates its last ``ask`` returned.
- ``fidelity_plan(state, generations) -> (F,) ints`` (optional, with ``fidelity``): how many of
  the generations still to run, were the budget ``generations`` in all, each evaluator would
  score; the driver spends a time budget by it, at each evaluator's own speed.
- ``shapes`` (optional, with ``fidelity``): per evaluator, (rows, cols, rounds): a generation
  on it is ``rounds`` ask -> evaluate -> tell iterations, each scoring the candidates
  ``[:rows, :cols]`` of the ask's (R, W, D) (the others are told +inf), with rows x cols x
  rounds = R x P, so that every generation is R P evaluations (refine's last level of fewer
  slots). None: (R, P, 1) on every evaluator.
- ``on_evaluator(f) -> (ask, tell)`` (optional, with ``fidelity``): ask and tell for the
  generations evaluator ``f`` scores, with the same results as ``ask`` and ``tell`` on a state
  at a stage that ``f`` scores and less work (refine's last level draws and tells only its own
  slots); the driver compiles one chunk per evaluator and uses them there.
- ``stages`` (optional, with ``fidelity``): per stage (refine's levels), (slots, lambda,
  CMA-ES iterations a generation), for the progress line and result.json.
- ``feasibility_tol`` (optional, None for most): a strategy that ranks by the feasibility
  rules (Deb 2000, :mod:`jaxarrival.model.feasibility`) and never reads the objective of a
  candidate whose max_violation exceeds this tolerance says so (CMA-ES and refine); the
  search's evaluators then leave out those candidates' noise (their awakenings come back +inf).

The driver (``jaxarrival.search.driver``) fuses ask -> evaluate -> tell in one ``lax.scan`` per
chunk; a strategy never sees the evaluator. Structural settings (R, P, D) are static Python
values captured when the strategy is built; numeric settings are arrays in the state or closure.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Callable, NamedTuple

if TYPE_CHECKING:  # the figures read CONVERGENCE_COLUMNS without importing JAX
    import jax

CONVERGENCE_COLUMNS = ("generation", "restart", "best_feasible", "median_feasible",
                       "feasible_share", "best_violation")
"""One row per generation and restart of :class:`Metrics` (``convergence.csv``)."""


class Fitness(NamedTuple):
    """What the evaluator returns for a batch of candidates, reshaped to (R, P)."""

    objective: jax.Array    # (R, P) awakenings (or the scalarised objective); +inf: not computable
    violation: jax.Array    # (R, P) max_violation (<= tol: feasible; +inf: not computable)
    flight_time: jax.Array  # (R, P) seconds


class Elite(NamedTuple):
    """Each restart's best point so far."""

    x: jax.Array            # (R, D) normalised free control points
    objective: jax.Array    # (R,)
    violation: jax.Array    # (R,)
    flight_time: jax.Array  # (R,)


class Metrics(NamedTuple):
    """Per restart, after a tell (a leading axis G when stacked over a chunk of generations)."""

    best_feasible: jax.Array    # (R,) lowest objective among feasible points so far; inf if none
    median_feasible: jax.Array  # (R,) median objective of the last generation's feasible points
    feasible_share: jax.Array   # (R,) share of the last generation that is feasible
    best_violation: jax.Array   # (R,) lowest max_violation seen so far


class Strategy(NamedTuple):
    """A search strategy: pure functions and its static sizes."""

    name: str
    init: Callable     # (key, seeds=None) -> state
    ask: Callable      # (key, state) -> (candidates (R, P, D), state)
    tell: Callable     # (state, candidates (R, P, D), Fitness of (R, P)) -> state
    best: Callable     # state -> Elite
    metrics: Callable  # state -> Metrics
    restarts: int          # R
    population_size: int   # P
    n_free: int            # D
    state_type: type       # the state's NamedTuple class (to read a checkpoint back)
    fitness_type: type = Fitness  # what tell takes (search.pareto.MOFitness: with fuel)
    set_budget: Callable | None = None  # (state, generations) -> state: a strategy that plans
    #                                     its budget (search.refine) is told it by the driver
    fidelity: Callable | None = None  # state -> () int32: which of the driver's evaluators scores
    #                                   the last ask's candidates (search.refine's coarse levels)
    fidelity_plan: Callable | None = None  # (state, generations) -> (F,) generations still to
    #                                   run on each evaluator, were the budget that (host side)
    shapes: tuple | None = None  # per evaluator (rows, cols, rounds) of a generation (see above)
    on_evaluator: Callable | None = None  # evaluator index -> (ask, tell) for its generations
    stages: tuple | None = None  # (L,) (slots, lambda, iterations a generation) of each stage
    #                              of a staged strategy (refine's levels, with fidelity)
    feasibility_tol: float | None = None  # the tolerance of the feasibility rules it ranks by,
    #   where it never reads an infeasible candidate's objective: the search's evaluators then
    #   skip those candidates' noise (make_batch_evaluator's feasible_only); None: not declared


class SearchSpace(NamedTuple):
    """What a strategy may know of the space it searches (NumPy, float64): the routes' order,
    their fixed end points and the box the normalised coordinates span
    (P = lo + (hi - lo) p per coordinate). The multilevel strategy builds its maps from it."""

    order: int            # parameterization.order (for search.refine: the first level's)
    ends_m: object        # (3, 2) first and last control points, metres
    lo: object            # (3,) box minimum per coordinate x, y, h, metres
    hi: object            # (3,)
    starts: object = None  # (S, 3(order-1)) starting routes, normalised (search.tracks), or None
    nodes: object = None   # parameterization.nodes K (the reports'; refine's coarse levels may use fewer)
