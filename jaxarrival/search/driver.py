"""The search loop: ``run_search(strategy, evaluate, rule, key, ...) -> SearchRun``; data in and out.

The strategy's R restarts run side by side; ask -> evaluate -> tell are fused in one jitted
``lax.scan`` per chunk of generations, until the stop rule holds. Progress and checkpoints go
through the ``on_chunk`` callback the caller gives (the CLI writes ``checkpoint.npz`` and
``convergence.csv`` there; a notebook may print or do nothing). What happens after the loop,
the finalisation (polish, float64 re-evaluation, ranking), is a separate step:
:func:`jaxarrival.search.finalise.finalise` for one objective, :func:`jaxarrival.search.front.finalise_front`
for a front. :func:`jaxarrival.search.assemble.plan_search` builds every input from a config.
"""

from __future__ import annotations

import logging
import math
import time
from functools import partial
from typing import Callable, NamedTuple, Optional

import jax
import jax.numpy as jnp
import numpy as np

from jaxarrival.evaluate.sharding import replicated
from jaxarrival.model.feasibility import clean
from jaxarrival.search.base import CONVERGENCE_COLUMNS, Strategy

log = logging.getLogger("jaxarrival.optimize")


def convergence_rows(start_gen: int, metrics) -> np.ndarray:
    """(G * R, 6) rows of a chunk's Metrics (leading axis G), generations start_gen + 1 ...."""
    best = np.asarray(metrics.best_feasible)       # (G, R)
    med = np.asarray(metrics.median_feasible)
    share = np.asarray(metrics.feasible_share)
    viol = np.asarray(metrics.best_violation)
    g, r = best.shape
    gens = np.repeat(np.arange(start_gen + 1, start_gen + g + 1), r)
    rest = np.tile(np.arange(r), g)
    return np.stack([gens, rest, best.reshape(-1), med.reshape(-1), share.reshape(-1),
                     viol.reshape(-1)], axis=1).astype(np.float64)


class Carry(NamedTuple):
    """What a search carries from one generation to the next (and what a checkpoint holds)."""

    state: object    # the strategy's NamedTuple state
    key: jax.Array   # (2,) uint32: the key the next generation splits


class Runner(NamedTuple):
    """A strategy fused with the batched evaluator (see :func:`make_runner`)."""

    init: Callable       # (key (2,) uint32, seeds (S, D) or None) -> Carry
    run_chunk: Callable  # (Carry, n_generations) -> (Carry, Metrics with a leading axis <= n)
    place: Callable      # Carry (NumPy, from a checkpoint) -> Carry on the devices


def make_runner(strategy: Strategy, evaluate: Callable, dtype=jnp.float32, devices=None) -> Runner:
    """Fuse ask -> evaluate -> tell of ``strategy`` into one jitted ``lax.scan`` per chunk.

    Args:
        strategy: a :class:`jaxarrival.search.base.Strategy`.
        evaluate: (M, D) -> (objective, max_violation, flight_time), each (M,), jit-safe
            (``BatchEvaluator.evaluate``); called once per generation with all restarts'
            candidates, M = R * P. For a strategy with ``fidelity``: a tuple of them, one per
            fidelity; each chunk runs on the one the state names at its start, and ends its
            generations early where the state moves to another (run_chunk's metrics then have
            fewer rows than asked). Where the strategy gives ``shapes``, a generation on an
            evaluator is that many ask -> evaluate -> tell iterations of the candidates
            ``[:rows, :cols]`` (an inner ``lax.scan``), the others told +inf, so that every
            generation is R P evaluations.
        dtype: the search precision.
        devices: the devices the evaluator shards over; the carry stays replicated over them, so
            a carry from init, a chunk or a checkpoint never triggers a recompile.

    Returns:
        :class:`Runner`. ``init(key, seeds)`` splits ``key`` once (the carried key, the
        strategy's init key); every generation splits the carried key once (the next key, the
        ask key), so chunks of any length give the same result as one long chunk.
    """
    R, P, D = strategy.restarts, strategy.population_size, strategy.n_free
    home = replicated(devices)

    def place(tree):
        return jax.tree.map(lambda a: jax.device_put(jnp.asarray(a), home), tree)

    evaluators = tuple(evaluate) if isinstance(evaluate, (tuple, list)) else (evaluate,)
    staged = strategy.fidelity is not None
    if len(evaluators) > 1 and not staged:
        raise ValueError(f"make_runner: {len(evaluators)} evaluators for a strategy of one fidelity")
    shapes = strategy.shapes or ((R, P, 1),) * len(evaluators)
    if len(shapes) < len(evaluators) or any(r * c * k != R * P for r, c, k in shapes):
        raise ValueError(f"make_runner: shapes {shapes} must give each of the {len(evaluators)} "
                         f"evaluators {R * P} evaluations a generation")

    def evaluate_all(x, fid):  # (R, W, D) -> Fitness of (R, W): +inf where not scored
        rows, cols, _ = shapes[fid]
        width = x.shape[1]
        if (rows, cols) == (R, width):
            out = evaluators[fid](x.reshape(R * width, D))
            return strategy.fitness_type(*(clean(jnp.asarray(a, dtype).reshape(R, width)) for a in out))
        out = evaluators[fid](x[:rows, :cols].reshape(rows * cols, D))
        pad = jnp.full((R, width), jnp.inf, dtype)
        return strategy.fitness_type(*(pad.at[:rows, :cols].set(clean(jnp.asarray(a, dtype).reshape(rows, cols)))
                                       for a in out))

    def step(state, ask_key, fid):  # one ask -> evaluate -> tell
        ask, tell = (strategy.ask, strategy.tell) if strategy.on_evaluator is None else strategy.on_evaluator(fid)
        x, state = ask(ask_key, state)
        return tell(state, x, evaluate_all(x, fid))

    def generation(carry: Carry, _, fid: int = 0):
        key, ask_key = jax.random.split(carry.key)
        rounds = shapes[fid][2]
        if rounds == 1:
            state = step(carry.state, ask_key, fid)
        else:  # several iterations of fewer candidates (refine's last level of fewer slots)
            state, _ = jax.lax.scan(lambda s, k: (step(s, k, fid), None), carry.state,
                                    jax.random.split(ask_key, rounds))
        new = Carry(state, key)
        if not staged:
            return new, strategy.metrics(state)
        # a generation of another fidelity than this chunk's is left undone (the carry as it
        # was): the chunk's remaining generations wait for the next chunk, on their evaluator
        done = strategy.fidelity(carry.state) == fid
        new = jax.tree.map(lambda a, b: jnp.where(done, a, b), new, carry)
        return new, (strategy.metrics(new.state), done)

    @partial(jax.jit, static_argnums=(1, 2), out_shardings=home)
    def _chunk(carry, n, fid):
        return jax.lax.scan(partial(generation, fid=fid), carry, None, length=n)

    @partial(jax.jit, out_shardings=home)
    def _init(key, seeds):
        key, init_key = jax.random.split(key)
        return Carry(strategy.init(init_key, seeds), key)

    def init(key: jax.Array, seeds=None) -> Carry:
        return _init(key, None if seeds is None else jnp.asarray(seeds, dtype))

    def run_chunk(carry: Carry, n_generations: int):
        n_generations = int(n_generations)
        if n_generations < 1:
            raise ValueError(f"n_generations: must be at least 1, got {n_generations}")
        carry = place(Carry(*carry))
        if not staged:
            return _chunk(carry, n_generations, 0)
        fid = int(np.asarray(strategy.fidelity(carry.state)))
        if not 0 <= fid < len(evaluators):
            raise ValueError(f"fidelity {fid}: the runner has {len(evaluators)} evaluators")
        carry, (metrics, done) = _chunk(carry, n_generations, fid)
        k = int(np.sum(np.asarray(done)))  # a prefix: once undone, the carry no longer moves
        return carry, jax.tree.map(lambda a: a[:k], metrics)

    return Runner(init=init, run_chunk=run_chunk, place=place)


class StopRule(NamedTuple):
    """When a search stops (checked after every chunk; the first that holds ends it)."""

    generations: Optional[int]      # tells (the initial population's evaluation is one)
    evaluations: Optional[int]      # candidate evaluations (rounded up to whole chunks)
    seconds: Optional[float]        # wall time of this process's search loop (not reproducible)
    stall_generations: Optional[int]  # no relative gain of stall_tolerance in the overall best
    stall_tolerance: float          # over this many generations


def generations_done(convergence: np.ndarray) -> int:
    """Generations recorded in convergence rows (0 before the first chunk)."""
    return int(convergence[-1, 0]) if len(convergence) else 0


def stop_reason(rule: StopRule, convergence: np.ndarray, per_gen: int, seconds: float,
                ahead: float = 0.0) -> str | None:
    """Why the search should stop now, or None.

    Args:
        rule: the :class:`StopRule`.
        convergence: (rows, len(CONVERGENCE_COLUMNS)) rows so far (generation, restart, best, ...).
        per_gen: evaluations per generation.
        seconds: search seconds in this process.
        ahead: seconds the next chunk is expected to take (0: not known). A time budget stops
            where less than half of that is left, so that the search ends as near its budget as
            whole chunks allow, before it as often as after it.
    """
    gen = generations_done(convergence)
    if rule.generations is not None and gen >= rule.generations:
        return f"{gen} generations"
    if rule.evaluations is not None and gen * per_gen >= rule.evaluations:
        return f"{gen * per_gen} evaluations"
    if rule.seconds is not None and seconds >= rule.seconds:
        return f"{seconds:.0f} s"
    if rule.seconds is not None and seconds + 0.5 * ahead >= rule.seconds:
        return (f"{seconds:.0f} s (of {rule.seconds:g} s: the next chunk, about {ahead:.0f} s, "
                "would end past it)")
    k = rule.stall_generations
    if k and gen > k:
        best = overall_best(convergence)
        now, then = best[gen - 1], best[gen - 1 - k]
        if math.isfinite(now) and math.isfinite(then) and then - now <= rule.stall_tolerance * abs(then):
            return f"no gain of {100 * rule.stall_tolerance:g} % in {k} generations"
    return None


def budget_generations(rule: StopRule, per_gen: int, done: int = 0, rate: Optional[float] = None,
                       elapsed: float = 0.0) -> Optional[int]:
    """The generations the stop rule will allow in all, for a strategy that plans its budget.

    The least of ``rule.generations``, the evaluations' ceil(evaluations / per_gen), and for a
    time budget the ``done`` generations so far plus what the rest of the time (``elapsed``
    seconds of it spent) allows at ``rate`` generations per second; None when no rule bounds
    it (for a time budget alone: before a rate is known).
    """
    caps = []
    if rule.generations is not None:
        caps.append(int(rule.generations))
    if rule.evaluations is not None:
        caps.append(-(-int(rule.evaluations) // int(per_gen)))
    if rule.seconds is not None and rate is not None and rate > 0:
        caps.append(done + int(max(rule.seconds - elapsed, 0.0) * rate))
    return max(1, min(caps)) if caps else None


def timed_budget_generations(rule: StopRule, per_gen: int, done: int, elapsed: float, rates,
                             remaining: Callable) -> int:
    """The generations a time budget allows in all, for a strategy whose generations run at
    several speeds (refine's coarse levels): the largest total whose generations still to run,
    each at the speed of the evaluator that scores it, fill the time left; capped as
    :func:`budget_generations` caps it by ``rule.generations`` and ``rule.evaluations``.

    Args:
        rule: the :class:`StopRule` (``seconds`` set).
        per_gen: evaluations per generation.
        done: generations run so far.
        elapsed: seconds of the budget spent.
        rates: (F,) generations per second of each evaluator, all > 0.
        remaining: total -> (F,) generations still to run on each evaluator were the budget
            ``total`` generations in all (``Strategy.fidelity_plan``); nondecreasing in total,
            all zero at ``done``.
    """
    rates = np.asarray(rates, np.float64)
    left = max(float(rule.seconds) - float(elapsed), 0.0)

    def need(total):  # seconds the rest of a budget of ``total`` generations takes
        return float(np.sum(np.asarray(remaining(total), np.float64) / rates))

    lo, hi = int(done), int(done) + int(left * float(rates.max())) + 1  # need(hi) > left
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if need(mid) <= left else (lo, mid)
    caps = budget_generations(rule._replace(seconds=None), per_gen)
    return max(1, lo if caps is None else min(lo, caps))


def fill_rates(measured: dict, costs) -> Optional[np.ndarray]:
    """(F,) generations per second of each evaluator: the measured ones (index -> rate), and for
    the others the rate of the evaluator measured latest for the first time (the dict's last
    key), scaled by the evaluators' relative ``costs`` (F,) per evaluation; None before any is
    measured."""
    if not measured:
        return None
    costs = np.asarray(costs, np.float64)
    k, rate = next(reversed(measured.items()))
    out = rate * costs[k] / costs
    for f, r in measured.items():
        out[f] = r
    return out


def overall_best(convergence: np.ndarray) -> np.ndarray:
    """(G,) the best feasible objective over all restarts after each generation 1..G."""
    gens = convergence[:, 0].astype(np.int64)
    out = np.full(int(gens.max()) if len(gens) else 0, np.inf)
    np.minimum.at(out, gens - 1, convergence[:, 2])
    return np.minimum.accumulate(out)


def agreement(best_per_restart: np.ndarray, within: float = 0.01) -> int:
    """How many restarts end within ``within`` (relative) of the best restart (feasible only)."""
    b = np.asarray(best_per_restart, float)
    ok = np.isfinite(b)
    if not ok.any():
        return 0
    return int(np.sum(b[ok] <= b[ok].min() * (1.0 + within)))


class Monitor(NamedTuple):
    """What a kind of run adds to each chunk: convergence columns and a progress line."""

    extra_columns: int  # columns after CONVERGENCE_COLUMNS in the convergence rows
    chunk: Callable     # (carry, metrics, rows, restarts) -> (rows with the extra columns, text)


def single_objective_monitor(stage: Optional[Callable] = None, name: str = "awakenings",
                             live: Optional[Callable] = None) -> Monitor:
    """The progress of a one-objective run: the best feasible value and the restarts' agreement.

    Args:
        stage: carry -> text of the stage the search is in (a multilevel search's order and
            level), put first; None: no stage.
        name: what the objective is called in the line (a night's: hsd or awakenings).
        live: carry -> how many of the restarts, the first ones, are searching (a multilevel
            search's last level of fewer slots); None: all of them.
    """

    def chunk(carry, metrics, rows, restarts):
        n = restarts if live is None else int(live(carry))
        last = np.asarray(metrics.best_feasible)[-1]
        best = float(np.min(last))
        text = (f"best feasible {name} {f'{best:.1f}' if math.isfinite(best) else 'none yet'} | "
                f"{agreement(last[:n])}/{n} restarts within 1 %")
        if stage is not None:
            text = f"{stage(carry)} | {text}"
        return rows, text

    return Monitor(0, chunk)


class SearchRun(NamedTuple):
    """What the search loop leaves: the final state and the history, float32, unfinalised."""

    carry: Carry               # the final strategy state and key
    convergence: np.ndarray    # (rows, len(CONVERGENCE_COLUMNS) + extra) per generation and restart
    stop_reason: str           # which stop rule ended the search
    search_seconds: float      # wall time of the search loop in this process, s
    generations_here: int      # generations run in this process (not counting a resumed part)
    per_generation: int        # evaluations per generation
    strategy: str              # the strategy's name


def run_search(strategy: Strategy, evaluate: Callable, rule: StopRule, key: jax.Array, *,
               seeds=None, carry: Optional[Carry] = None, convergence: Optional[np.ndarray] = None,
               checkpoint_every: int = 25, dtype=jnp.float32, monitor: Optional[Monitor] = None,
               on_chunk: Optional[Callable] = None,
               on_search_end: Optional[Callable] = None,
               progress: Optional[Callable] = None, costs=None) -> SearchRun:
    """Search until the stop rule holds.

    Args:
        strategy: the :class:`jaxarrival.search.base.Strategy` (R restarts of P candidates).
        evaluate: (M, D) -> the fitness arrays, each (M,), jit-safe (``BatchEvaluator.evaluate``
            or a front's evaluator); called once per generation with all restarts' candidates.
            For a strategy with ``fidelity``, a tuple of them, one per fidelity (see
            :func:`make_runner`).
        rule: the :class:`StopRule`.
        key: (2,) uint32, the run's key (``jax.random.PRNGKey(seed)``); unused when resuming.
        seeds: (S, D) points the first candidates contain (e.g. the straight line), or None.
        carry, convergence: a checkpointed :class:`Carry` and its convergence rows to continue
            from (None: a fresh start).
        checkpoint_every: generations per chunk (the callback's period).
        dtype: the search precision.
        monitor: the run kind's :class:`Monitor` (default: :func:`single_objective_monitor`).
        on_chunk: called as ``on_chunk(carry, convergence)`` after the initial state and after
            every chunk.
        on_search_end: called with no arguments when the stop rule holds (the CLI stops
            deferring interrupts there).
        progress: called as ``progress(evaluations, total, text)`` after every chunk
            (``total`` the stop rule's evaluations, or generations times the generation's
            evaluations, None when only time or stalling stops it; ``text`` the chunk's line):
            a terminal's progress bar (:mod:`jaxarrival.cli.progress`). None: the log lines only.
        costs: for a strategy of several fidelities, the relative cost of an evaluation on each
            evaluator (e.g. their segments): a time budget plans an evaluator's generations at
            its own measured speed, and at this ratio to a measured one until it has run (None:
            all alike).

    A time budget (``rule.seconds``) is re-planned after every chunk from the speeds measured on
    chunks that compiled nothing (each evaluator's first chunk in a process compiles it), and
    stops where less than half of the next chunk's time is left.

    Returns:
        :class:`SearchRun`.
    """
    monitor = monitor or single_objective_monitor()
    on_chunk = on_chunk or (lambda c, rows: None)
    runner = make_runner(strategy, evaluate, dtype)
    per_gen = strategy.restarts * strategy.population_size
    if carry is None:
        carry = runner.init(key, seeds)
        total = budget_generations(rule, per_gen)
        if strategy.set_budget is not None and total is not None:
            carry = runner.place(Carry(strategy.set_budget(carry.state, total), carry.key))
        convergence = np.zeros((0, len(CONVERGENCE_COLUMNS) + monitor.extra_columns))
        on_chunk(carry, convergence)
    else:
        carry = runner.place(carry)
        log.info("resuming at generation %d", generations_done(convergence))

    staged = strategy.fidelity is not None
    fidelity_of = (lambda c: int(np.asarray(strategy.fidelity(c.state)))) if staged else (lambda c: 0)
    n_fid = len(evaluate) if isinstance(evaluate, (tuple, list)) else 1
    costs = np.ones(n_fid) if costs is None else np.asarray(costs, np.float64)
    rates: dict = {}  # evaluator -> generations per second, on chunks that compiled nothing
    compiled: set = set()
    t_loop = time.perf_counter()
    gens_here = 0
    reason = stop_reason(rule, convergence, per_gen, 0.0)
    while reason is None:
        gen = generations_done(convergence)
        n = asked = checkpoint_every
        if rule.generations is not None:
            n = asked = min(n, rule.generations - gen)
        fid = fidelity_of(carry)
        t0 = time.perf_counter()
        carry, metrics = runner.run_chunk(carry, n)
        jax.block_until_ready(carry)
        dt = time.perf_counter() - t0
        n = int(np.shape(jax.tree.leaves(metrics)[0])[0])  # fewer where a stage ended early
        if fid in compiled and n == asked:
            rates[fid] = asked / dt
        compiled.add(fid)
        if strategy.set_budget is not None and rule.seconds is not None:
            # a time budget: re-plan the stages from the speeds measured (not from a process's
            # first chunk, which includes the compilation)
            elapsed = time.perf_counter() - t_loop
            total = None
            if strategy.fidelity_plan is None and gens_here > 0:
                total = budget_generations(rule, per_gen, gen + n, n / dt, elapsed)
            elif strategy.fidelity_plan is not None and rates:
                state = carry.state
                total = timed_budget_generations(
                    rule, per_gen, gen + n, elapsed, fill_rates(rates, costs),
                    lambda t: strategy.fidelity_plan(state, t))
            if total is not None:
                carry = runner.place(Carry(strategy.set_budget(carry.state, total), carry.key))
        rows, text = monitor.chunk(carry, metrics, convergence_rows(gen, metrics), strategy.restarts)
        convergence = np.concatenate([convergence, rows])
        gens_here += n
        on_chunk(carry, convergence)
        g, e = gen + n, (gen + n) * per_gen
        share = float(np.mean(np.asarray(metrics.feasible_share)[-1]))
        log.info("%s | generation %s | %s evaluations | %s | feasible share %.0f%% | %.0f evals/s",
                 strategy.name, f"{g}/{rule.generations}" if rule.generations else g,
                 f"{e}/{rule.evaluations}" if rule.evaluations else e, text, 100 * share,
                 n * per_gen / dt)
        if progress is not None:
            total = rule.evaluations or (rule.generations * per_gen if rule.generations else None)
            progress(e, total, f"{strategy.name} | {text}")
        nxt = fidelity_of(carry)
        ahead = checkpoint_every / rates[nxt] if nxt in rates else 0.0
        reason = stop_reason(rule, convergence, per_gen, time.perf_counter() - t_loop, ahead)
    search_seconds = time.perf_counter() - t_loop
    log.info("search stopped: %s", reason)
    if on_search_end is not None:
        on_search_end()
    return SearchRun(carry=carry, convergence=convergence, stop_reason=reason,
                     search_seconds=search_seconds, generations_here=gens_here,
                     per_generation=per_gen, strategy=strategy.name)
