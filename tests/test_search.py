"""The strategy interface and the driver: every strategy behind the same init / ask / tell, fused
with the evaluator in one lax.scan per chunk; the stop rule; resume; the CLI with each strategy."""

from __future__ import annotations

import dataclasses
import json

import jaxarrival  # noqa: F401  (before jax: one CPU device per core)
import jax
import numpy as np
import pytest

from helpers import small_model, small_observers
from jaxarrival.config import load_config
from jaxarrival.evaluate import make_batch_evaluator
from jaxarrival.model.feasibility import compare
from jaxarrival.populations import Population
from jaxarrival.registry import kinds
from jaxarrival.search import assemble, driver
from jaxarrival.search.base import CONVERGENCE_COLUMNS, Elite, Metrics

ORDER, NODES = 4, 21
STRATEGIES = sorted(kinds("optimizer"))


def tree_equal(a, b) -> bool:
    la, lb = jax.tree.leaves(a), jax.tree.leaves(b)
    return len(la) == len(lb) and all(np.array_equal(np.asarray(x), np.asarray(y)) for x, y in zip(la, lb))


@pytest.fixture(scope="module")
def problem():
    model = small_model(ORDER, NODES)
    obs = small_observers()
    ev = make_batch_evaluator(ORDER, NODES, obs, model)
    pop = Population(x_m=obs[:, 0], y_m=obs[:, 1], residents=obs[:, 2],
                     extent_m=(-80e3, 5e3, -30e3, 30e3), name="small", grid_shape=None)
    return model, ev, pop


def small_opt(name: str, **kw):
    typed, _ = load_config("config", [f"optimizer={name}", "optimizer.restarts=2",
                                      "optimizer.population_size=8", "optimizer.checkpoint_every=3",
                                      f"parameterization.order={ORDER}",
                                      f"parameterization.nodes={NODES}"])
    if hasattr(typed.optimizer, "max_order"):  # a multilevel strategy: one level, at ORDER
        kw.setdefault("max_order", ORDER)
    return dataclasses.replace(typed, optimizer=dataclasses.replace(typed.optimizer, **kw))


@pytest.fixture(scope="module", params=STRATEGIES)
def run(request, problem):
    """(name, strategy, runner, carry after 1 generation, after 7, the metrics of 6)."""
    model, ev, _ = problem
    typed = small_opt(request.param)
    strategy = assemble.make_strategy(typed.optimizer, ev.n_free, model.feasibility_tolerance,
                                      assemble.search_space(typed, model))
    calls = {"n": 0}

    def counting(p):  # runs at trace time only
        calls["n"] += 1
        return ev.evaluate(p)

    runner = driver.make_runner(strategy, counting)
    first, _ = runner.run_chunk(runner.init(jax.random.PRNGKey(3)), 1)
    seven, metrics = runner.run_chunk(first, 6)
    return dict(name=request.param, strategy=strategy, runner=runner, first=first, seven=seven,
                metrics=metrics, calls=calls, ev=ev)


@pytest.mark.slow
def test_every_strategy_has_the_interface(run):
    s = run["strategy"]
    assert s.name == run["name"] and (s.restarts, s.population_size, s.n_free) == (2, 8, 9)
    assert isinstance(run["seven"].state, s.state_type)
    assert kinds("optimizer")[run["name"]].build is not None
    x, _ = s.ask(jax.random.PRNGKey(0), run["seven"].state)
    assert x.shape == (2, 8, 9)
    x = np.asarray(x)
    assert np.all(np.isfinite(x)) and np.all((x >= 0.0) & (x <= 1.0))
    m = run["metrics"]
    assert isinstance(m, Metrics) and all(f.shape == (6, 2) for f in m)
    assert isinstance(s.best(run["seven"].state), Elite)


@pytest.mark.slow
def test_best_so_far_never_gets_worse(run):
    m = run["metrics"]
    j = np.asarray(m.best_feasible)
    v = np.where(np.isfinite(j), 0.0, np.asarray(m.best_violation))
    assert not np.asarray(compare(j[:-1], v[:-1], j[1:], v[1:])).any()
    elite = run["strategy"].best(run["seven"].state)
    # the elite is what the evaluator says of its point
    oj, ov, _ = run["ev"].evaluate(elite.x)
    np.testing.assert_allclose(np.asarray(elite.objective), np.asarray(oj), rtol=1e-6)
    np.testing.assert_allclose(np.asarray(elite.violation), np.asarray(ov), rtol=1e-6, atol=1e-7)


@pytest.mark.slow
def test_chunks_equal_one_chunk_and_a_numpy_carry_does_not_recompile(run, tmp_path):
    from jaxarrival.io.rundir import load_checkpoint, save_checkpoint

    runner, first = run["runner"], run["first"]
    a, m1 = runner.run_chunk(first, 2)
    save_checkpoint(tmp_path / "c.npz", run["name"], a.state, a.key, np.zeros((0, 6)))
    state, key, _ = load_checkpoint(tmp_path / "c.npz", run["name"], run["strategy"].state_type)
    before = run["calls"]["n"]
    b, m2 = runner.run_chunk(driver.Carry(state, key), 4)
    c, _ = runner.run_chunk(driver.Carry(state, key), 4)
    assert run["calls"]["n"] <= before + 1  # a chunk length compiles once; the reload does not
    assert tree_equal(b, run["seven"]) and tree_equal(c, b)
    assert tree_equal(jax.tree.map(lambda x, y: np.concatenate([x, y]), m1, m2), run["metrics"])


@pytest.mark.slow
def test_same_seed_same_search_other_seed_other_search(run):
    runner = run["runner"]
    again, _ = runner.run_chunk(runner.init(jax.random.PRNGKey(3)), 1)
    assert tree_equal(again, run["first"])
    other, _ = runner.run_chunk(runner.init(jax.random.PRNGKey(4)), 1)
    assert not tree_equal(other.state, run["first"].state)


@pytest.mark.slow
def test_checkpoint_of_another_strategy_or_format_is_refused(tmp_path, run):
    from jaxarrival.errors import InputError
    from jaxarrival.io.rundir import load_checkpoint, save_checkpoint

    c = run["first"]
    save_checkpoint(tmp_path / "c.npz", run["name"], c.state, c.key, np.zeros((0, 6)))
    other = "cmaes" if run["name"] != "cmaes" else "ga"
    with pytest.raises(InputError, match=f"holds a {run['name']} search"):
        load_checkpoint(tmp_path / "c.npz", other, run["strategy"].state_type)
    np.savez(tmp_path / "old.npz", population=np.zeros(3), generation=np.asarray(4))
    with pytest.raises(InputError, match="format 1"):
        load_checkpoint(tmp_path / "old.npz", run["name"], run["strategy"].state_type)


# --------------------------------------------------------------------------------------------
# The stop rule


def _conv(bests: list[list[float]]) -> np.ndarray:
    rows = [[g + 1, r, b, b, 1.0, 0.0] for g, per in enumerate(bests) for r, b in enumerate(per)]
    return np.array(rows, float).reshape(-1, len(CONVERGENCE_COLUMNS))


def test_stop_rule():
    rule = driver.StopRule(generations=None, evaluations=None, seconds=None, stall_generations=None,
                           stall_tolerance=1e-3)
    conv = _conv([[np.inf, 900.0], [800.0, 850.0], [800.0, 799.9], [799.5, 799.9]])
    np.testing.assert_array_equal(driver.overall_best(conv), [900.0, 800.0, 799.9, 799.5])
    assert driver.stop_reason(rule, conv, 16, 0.0) is None
    assert driver.stop_reason(rule._replace(generations=4), conv, 16, 0.0) == "4 generations"
    assert driver.stop_reason(rule._replace(generations=5), conv, 16, 0.0) is None
    assert driver.stop_reason(rule._replace(evaluations=64), conv, 16, 0.0) == "64 evaluations"
    assert driver.stop_reason(rule._replace(evaluations=65), conv, 16, 0.0) is None
    assert driver.stop_reason(rule._replace(seconds=10.0), conv, 16, 10.5) == "10 s"
    # less than half of the next chunk's 5 s left: stop before it rather than overrun
    assert "the next chunk" in driver.stop_reason(rule._replace(seconds=10.0), conv, 16, 8.0, ahead=5.0)
    assert driver.stop_reason(rule._replace(seconds=10.0), conv, 16, 7.0, ahead=5.0) is None
    assert driver.stop_reason(rule, conv, 16, 8.0, ahead=5.0) is None  # no time budget
    # stall: over the last 2 generations the best went 800 -> 799.5 (0.06 %): below 0.1 %, stop
    assert "no gain" in driver.stop_reason(rule._replace(stall_generations=2), conv, 16, 0.0)
    assert driver.stop_reason(rule._replace(stall_generations=3), conv, 16, 0.0) is None  # 900 -> 799.5
    # no feasible point yet: never a stall
    assert driver.stop_reason(rule._replace(stall_generations=1), _conv([[np.inf]] * 3), 16, 0.0) is None
    assert driver.agreement(np.array([100.0, 100.9, 102.0, np.inf])) == 2


def test_a_config_without_a_stop_rule_is_refused():
    from jaxarrival.errors import InputError

    with pytest.raises(InputError, match="stop rule"):
        load_config("config", ["optimizer=cmaes", "optimizer.max_evaluations=null"])
    with pytest.raises(InputError, match="optimizer.sigma0"):
        load_config("config", ["optimizer=ga", "+optimizer.sigma0=0.3"])
    with pytest.raises(InputError, match="optimizer.strategy"):
        load_config("config", ["optimizer.strategy=nonesuch"])


# --------------------------------------------------------------------------------------------
# run_search: stop, resume, polish, float64


@pytest.mark.slow
@pytest.mark.parametrize("name", ["cmaes", "de"])
def test_run_search_resumes_bit_identically(problem, name):
    model, _, pop = problem
    typed = small_opt(name, generations=None, max_evaluations=16 * 9, polish=dataclasses.replace(
        small_opt(name).optimizer.polish, enabled=False))
    saved = []

    def keep(carry, conv):
        saved.append((jax.tree.map(np.asarray, carry), conv.copy()))

    plan = assemble.plan_search(typed, pop, model)

    def search(**kw):
        return plan.finalise(assemble.run_plan(plan, **kw))

    full = search(on_chunk=keep)
    assert full.stop_reason == "144 evaluations" and full.evaluations == 144
    assert len(saved) == 4  # the initial carry and 3 chunks of 3 generations
    assert full.convergence.shape == (9 * 2, len(CONVERGENCE_COLUMNS))
    carry, conv = saved[2]
    resumed = search(carry=driver.Carry(*carry), convergence=conv)
    assert tree_equal(resumed.carry, full.carry)
    np.testing.assert_array_equal(resumed.convergence, full.convergence)
    np.testing.assert_array_equal(resumed.points, full.points)
    assert resumed.finalists[resumed.best_restart]["awakenings"] == full.finalists[full.best_restart]["awakenings"]
    # the reported numbers are float64 re-evaluations of the points
    best = full.finalists[full.best_restart]
    assert best["report"].sel_db.dtype == np.float64
    if best["feasible"] or name == "de":
        assert best["awakenings"] == pytest.approx(full.search_objective, rel=1e-4)
    else:  # CMA-ES ranks by the feasibility rules: it never scored an unflyable route's noise
        assert full.search_objective == np.inf
    # the straight line, re-evaluated in the same float64 pass, is the straight line's report;
    # the finalists are what they are without it
    from jaxarrival.evaluate import evaluate_trajectory, straight_line_control_points
    from jaxarrival.search.finalise import reevaluate_float64
    line = evaluate_trajectory(straight_line_control_points(model, typed.parameterization.order), pop, model,
                               nodes=typed.parameterization.nodes, dtype=np.float64)
    assert full.reference["awakenings"] == pytest.approx(line.awakenings, rel=1e-12)
    assert full.reference["flight_time_s"] == pytest.approx(line.flight_time_s, rel=1e-12)
    alone = reevaluate_float64(full.points, typed.parameterization.order, typed.parameterization.nodes, pop, model)
    assert [f["awakenings"] for f in alone] == [f["awakenings"] for f in full.finalists]


@pytest.mark.slow
def test_cli_with_each_strategy(tmp_path):
    from helpers import write_small_grid
    from test_optimize_cli import run_optimize

    write_small_grid(tmp_path / "grid.csv")
    for name in ("de",):  # cmaes through the CLI: tests/test_reliability.py (killed and resumed)
        out = tmp_path / name
        res = run_optimize([f"optimizer={name}", "parameterization.order=4",
                            "parameterization.nodes=21", "optimizer.restarts=2",
                            "optimizer.population_size=8", "optimizer.max_evaluations=96",
                            "optimizer.checkpoint_every=3", "figures=false", "population=file",
                            f"population.path={tmp_path / 'grid.csv'}", f"hydra.run.dir={out}"])
        assert res.returncode == 0, res.stdout + res.stderr
        r = json.loads((out / "result.json").read_text())
        assert r["strategy"] == name and r["stop_reason"] == "96 evaluations"
        assert f"{name} | generation 6 | 96/96 evaluations" in res.stdout + res.stderr


def test_search_progress_bar_in_a_terminal_only():
    import io

    pytest.importorskip("rich")
    from jaxarrival.cli.progress import search_progress

    with search_progress(io.StringIO()) as progress:  # not a terminal: nothing drawn
        assert progress is None
    out = io.StringIO()
    with search_progress(out, live=True, width=160) as progress:
        progress(3200, 12800, "cmaes | best feasible awakenings 4100.0")
        progress(12800, 12800, "cmaes | best feasible awakenings 4040.0")
    import re
    text = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", out.getvalue())  # the terminal's colours out
    assert "12800/12800 evaluations" in text and "cmaes | best feasible awakenings 4040.0" in text


@pytest.mark.slow
def test_plan_search_scores_the_last_level_on_last_nodes(problem):
    """optimizer.last_nodes: the last level's evaluator scores the noise on those nodes and the
    limits on parameterization.nodes; the coarse levels' on coarse_nodes; the time plan's costs
    are their segments; without coarse levels last_nodes is not used."""
    import jax.numpy as jnp

    model, _, pop = problem
    order = ORDER + 2
    typed = small_opt("refine", max_order=order, order_step=1, coarse_nodes=ORDER + 4,
                      last_nodes=NODES - 4)
    plan = assemble.plan_search(typed, pop, model)
    assert plan.costs == (NODES - 5, ORDER + 3)
    p = jax.random.uniform(jax.random.PRNGKey(3), (4, 3 * (order - 1)), minval=0.3, maxval=0.7)
    tol = plan.strategy.feasibility_tol  # the search's: less the arrival's feasibility margin
    assert tol == pytest.approx(model.feasibility_tolerance - typed.optimizer.feasibility_margin)
    for evaluate, nodes in zip(plan.evaluate, (NODES - 4, ORDER + 4)):
        want = make_batch_evaluator(order, nodes, pop, model, check_nodes=NODES,
                                    feasible_only=tol).evaluate(p)
        for got, ref in zip(evaluate(jnp.asarray(p)), want):
            np.testing.assert_array_equal(np.asarray(got), np.asarray(ref))
    same = assemble.plan_search(dataclasses.replace(
        typed, optimizer=dataclasses.replace(typed.optimizer, last_nodes=NODES)), pop, model)
    assert same.costs == (NODES - 1, ORDER + 3)
    alone = assemble.plan_search(dataclasses.replace(
        typed, optimizer=dataclasses.replace(typed.optimizer, coarse_nodes=None, last_restarts=None,
                                             last_population_size=None)), pop, model)
    assert alone.costs is None and callable(alone.evaluate)
    # a last level of its own slots without coarse levels: its own evaluator, on the same nodes
    slots = assemble.plan_search(dataclasses.replace(
        typed, optimizer=dataclasses.replace(typed.optimizer, coarse_nodes=None, last_restarts=1,
                                             last_population_size=32)),
        pop, model)
    assert slots.costs == (NODES - 1, NODES - 1) and len(slots.evaluate) == 2
    assert slots.strategy.shapes[0][:2] == (1, typed.optimizer.restarts * typed.optimizer.population_size)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["cmaes", "refine"])
def test_the_search_skips_the_noise_of_infeasible_candidates_and_is_the_same_search(
        problem, name, monkeypatch):
    """A strategy that ranks by the feasibility rules declares their tolerance
    (``Strategy.feasibility_tol``: refine's less its feasibility margin), and plan_search's
    evaluators then leave out the noise of the candidates beyond it. The search is the same one,
    bit for bit: the same convergence, the same best routes."""
    model, _, pop = problem
    kw = dict(max_order=ORDER + 1, order_step=1, coarse_nodes=ORDER + 4, last_restarts=1,
              last_population_size=16, feasibility_margin=1e-5) if name == "refine" else {}
    typed = small_opt(name, **kw)
    plan = assemble.plan_search(typed, pop, model)
    want_tol = model.feasibility_tolerance - (1e-5 if name == "refine" else 0.0)
    assert plan.strategy.feasibility_tol == pytest.approx(want_tol, rel=0, abs=1e-15)
    build = assemble.make_search_strategy
    monkeypatch.setattr(assemble, "make_search_strategy",
                        lambda *a, **k: build(*a, **k)._replace(feasibility_tol=None))
    plain = assemble.plan_search(typed, pop, model)
    rule = driver.StopRule(24, None, None, None, 1e-4)
    runs = [assemble.run_plan(q._replace(rule=rule, checkpoint_every=12)) for q in (plan, plain)]
    conv = [r.convergence for r in runs]
    shares = conv[0][:, CONVERGENCE_COLUMNS.index("feasible_share")]
    assert shares.min() < 1.0 and shares.max() > 0.0  # infeasible candidates were skipped
    np.testing.assert_array_equal(conv[0], conv[1])
    elites = [plan.strategy.best(r.carry.state) for r in runs]
    np.testing.assert_array_equal(np.asarray(elites[0].x), np.asarray(elites[1].x))
    np.testing.assert_array_equal(np.asarray(elites[0].violation), np.asarray(elites[1].violation))
    feasible = np.asarray(elites[0].violation) <= want_tol
    assert feasible.any()
    np.testing.assert_array_equal(np.asarray(elites[0].objective)[feasible],
                                  np.asarray(elites[1].objective)[feasible])


def test_strategies_that_may_read_an_infeasible_objective_score_every_candidate(problem):
    """Only the strategies that declare their feasibility rules skip any noise: the others (the
    paper's GA, DE) and a front's archive score every candidate."""
    model, _, pop = problem
    for name in STRATEGIES:
        typed = small_opt(name)
        s = assemble.make_strategy(typed.optimizer, 3 * (ORDER - 1), model.feasibility_tolerance,
                                   assemble.search_space(typed, model))
        assert (s.feasibility_tol is not None) == (name in ("cmaes", "refine")), name
    # a front's slots (the epsilon / Chebyshev wrapper around CMA-ES or refine) keep every value
    front, _ = load_config("config", ["optimizer=cmaes", "optimizer.restarts=2",
                                      "optimizer.population_size=8", "pareto.slots=3",
                                      "pareto.anchor_slots.awakenings=1",
                                      "pareto.anchor_slots.flight_time_s=1",
                                      "objectives=[awakenings,flight_time_s]",
                                      f"parameterization.order={ORDER}",
                                      f"parameterization.nodes={NODES}"])
    s = assemble.make_search_strategy(front, 3 * (ORDER - 1), model.feasibility_tolerance,
                                      assemble.search_space(front, model))
    assert s.name.endswith("+pareto") and s.feasibility_tol is None
