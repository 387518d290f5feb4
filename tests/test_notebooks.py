"""The notebooks: committed without outputs, run top to bottom, draw every figure, show our numbers.

Each notebook is executed with nbclient in a fresh kernel of this interpreter (a ``python3``
kernelspec written into a temporary JUPYTER_PATH, so no user kernelspec can stand in for it), with
the small settings (``JAXARRIVAL_NOTEBOOK_SMALL=1``). Each notebook prints one last line,
``NOTEBOOK_SUMMARY {json}`` (``notebooks/_support.py: summary_line``): the figures it
showed and the numbers it displayed, which the tests compare with the package's own.
"""

from __future__ import annotations

import base64
import json
import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest

from jaxarrival.errors import InputError

REPO = Path(__file__).resolve().parent.parent
NOTEBOOKS = REPO / "notebooks"
sys.path.insert(0, str(NOTEBOOKS))
import _support as nbs  # noqa: E402  (notebooks/_support.py, the notebooks' helpers)
TOUR = NOTEBOOKS / "01_model_tour.ipynb"
RESULTS = NOTEBOOKS / "02_results.ipynb"
TRADEOFFS = NOTEBOOKS / "03_tradeoffs.ipynb"
DEPARTURES = NOTEBOOKS / "04_departures.ipynb"
NIGHT = NOTEBOOKS / "05_night.ipynb"
K = 41  # the notebooks' small setting
CASES = ("baseline", "case1", "case2")
TIMEOUT_S = 300  # per cell


# --------------------------------------------------------------------------------------------
# Committed state (plain JSON: needs none of the Jupyter packages)


pytestmark = pytest.mark.slow  # executes both notebooks


@pytest.mark.parametrize("path", sorted(NOTEBOOKS.glob("*.ipynb")) or [TOUR], ids=lambda p: p.name)
def test_committed_notebook_has_no_outputs(path):
    assert path.is_file(), f"{path} is missing"
    nb = json.loads(path.read_text(encoding="utf-8"))
    for i, cell in enumerate(nb["cells"]):
        if cell["cell_type"] != "code":
            continue
        assert cell.get("outputs") == [], f"{path.name} cell {i} has outputs: clear them before committing"
        assert cell.get("execution_count") is None, f"{path.name} cell {i} has an execution count"


@pytest.mark.parametrize("path", [TOUR, RESULTS, TRADEOFFS, DEPARTURES, NIGHT], ids=lambda p: p.name)
def test_notebook_is_valid_with_a_parameters_cell(path):
    nbformat = pytest.importorskip("nbformat")
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    assert nb.metadata["kernelspec"]["name"] == "python3"
    tagged = [c for c in nb.cells if "parameters" in c.get("metadata", {}).get("tags", [])]
    assert len(tagged) == 1 and "JAXARRIVAL_NOTEBOOK_SMALL" in tagged[0].source
    assert nb.cells.index(tagged[0]) <= 1, "the parameters cell comes first"


# --------------------------------------------------------------------------------------------
# Running them


@pytest.fixture(scope="module")
def kernel_env(tmp_path_factory):
    """os.environ for the kernels: a python3 kernelspec of this interpreter, small settings."""
    pytest.importorskip("nbclient")
    pytest.importorskip("nbformat")
    pytest.importorskip("ipykernel")
    root = tmp_path_factory.mktemp("jupyter")
    spec = root / "data" / "kernels" / "python3"
    spec.mkdir(parents=True)
    (spec / "kernel.json").write_text(json.dumps({
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "Python 3 (jaxarrival tests)", "language": "python",
    }))
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("JUPYTER_PATH", str(root / "data"))
        mp.setenv("JUPYTER_RUNTIME_DIR", str(root / "runtime"))
        mp.setenv("IPYTHONDIR", str(root / "ipython"))
        mp.setenv("JAX_PLATFORMS", "cpu")
        mp.setenv("JAXARRIVAL_NOTEBOOK_SMALL", "1")
        for var in ("JAXARRIVAL_RESULTS", "JAXARRIVAL_NOTEBOOK_OUT", "JAXARRIVAL_NOTEBOOK_NODES",
                    "JAXARRIVAL_NOTEBOOK_POPULATION", "JAXARRIVAL_NOTEBOOK_CASES",
                    "JAXARRIVAL_NOTEBOOK_ORDERS", "JAXARRIVAL_NOTEBOOK_POLISH_STEPS",
                    "JAXARRIVAL_NOTEBOOK_DPI"):
            mp.delenv(var, raising=False)
        yield mp


def execute(path: Path, mp: pytest.MonkeyPatch, **env: str):
    """Run a notebook top to bottom in a fresh kernel; returns (executed notebook, summary)."""
    import nbclient
    import nbformat

    with mp.context() as m:
        for key, value in env.items():
            m.setenv(key, value)
        nb = nbformat.read(path, as_version=4)
        client = nbclient.NotebookClient(nb, timeout=TIMEOUT_S, kernel_name="python3",
                                        resources={"metadata": {"path": str(NOTEBOOKS)}})
        client.execute()
    return nb, summary_of(nb)


def _outputs(nb):
    for cell in nb.cells:
        yield from cell.get("outputs", []) if cell.cell_type == "code" else ()


def _text(nb) -> str:
    parts = []
    for out in _outputs(nb):
        if out.output_type == "stream":
            parts.append(out.text)
        for mime in ("text/plain", "text/markdown"):
            if mime in out.get("data", {}):
                parts.append(out["data"][mime])
    return "\n".join(parts)


def summary_of(nb) -> dict:
    lines = [ln for ln in _text(nb).splitlines() if ln.startswith(nbs.SUMMARY_MARKER)]
    assert len(lines) == 1, "the notebook printed no (or more than one) summary line"
    return json.loads(lines[0][len(nbs.SUMMARY_MARKER):])


def pngs(nb) -> list[bytes]:
    """Every PNG shown: image/png outputs and the images inside HTML rows."""
    out = []
    for o in _outputs(nb):
        data = o.get("data", {})
        if "image/png" in data:
            out.append(base64.b64decode(data["image/png"]))
        if "text/html" in data:
            out += [base64.b64decode(m) for m in
                    re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', data["text/html"])]
    return out


def check_figures(nb, summary, expected_names):
    assert [f["name"] for f in summary["figures"]] == list(expected_names)
    images = pngs(nb)
    assert len(images) == len(expected_names)
    for png, fig in zip(images, summary["figures"]):
        assert png.startswith(b"\x89PNG\r\n\x1a\n") and len(png) > 2000, fig["name"]
        width, height = int.from_bytes(png[16:20], "big"), int.from_bytes(png[20:24], "big")
        assert abs(width - fig["width"]) <= 2 and abs(height - fig["height"]) <= 2, fig
        assert fig["title"], f"{fig['name']} has no title"


def check_kernel(summary):
    assert Path(summary["python"]).resolve() == Path(sys.executable).resolve()
    assert Path(summary["jaxarrival"]).resolve().parent == REPO / "jaxarrival"
    assert summary["small"] is True


@pytest.fixture(scope="module")
def evaluator(model_for, baseline):
    """The float64 evaluator of the small notebooks' setting (order 6, K = 41, baseline map)."""
    import jax.numpy as jnp

    from jaxarrival.evaluate import as_observers, make_trajectory_evaluator

    _, model = model_for(f"parameterization.nodes={K}")
    obs = as_observers(baseline, jnp.float64)
    return model, obs, make_trajectory_evaluator(6, K, obs, model, jnp.float64)


def evaluate(evaluator, cp):
    import jax.numpy as jnp

    from jaxarrival.evaluate import evaluate_trajectory

    model, obs, run = evaluator
    return evaluate_trajectory(cp, obs, model, nodes=K, dtype=jnp.float64, evaluator=run)


def close(a, b, rtol=1e-9):
    if a is None or b is None:
        return a is b
    return math.isclose(float(a), float(b), rel_tol=rtol, abs_tol=1e-9)


# --------------------------------------------------------------------------------------------
# 01_model_tour


@pytest.fixture(scope="module")
def tour(kernel_env):
    return execute(TOUR, kernel_env)


def test_model_tour_draws_every_figure(tour):
    nb, summary = tour
    check_kernel(summary)
    names = ["npd_curves", "dose_response", "population_baseline", "population_case1", "population_case2"]
    for traj in ("straight line", "feasible example"):
        names.append(f"profiles: {traj}")
    for traj in ("straight line", "feasible example"):
        names += [f"ground_track: {traj}", f"noise_maps: {traj}"]
    check_figures(nb, summary, names)
    titles = {f["name"]: f["title"] for f in summary["figures"]}
    assert titles["npd_curves"] == "Noise-power-distance curves"
    assert titles["dose_response"].startswith("Dose-response")
    for case in CASES:
        assert titles[f"population_{case}"] == f"Population {case}: 5,136,000 residents"
    assert titles["noise_maps: feasible example"].startswith("Noise and sleep disturbance (population baseline")


def test_model_tour_numbers_come_from_the_package(tour, evaluator, feasible_cp):
    import jax.numpy as jnp

    from jaxarrival.model.cost import percent_awakened
    from jaxarrival.evaluate import straight_line_control_points
    from jaxarrival.populations import builtin_map

    nb, summary = tour
    model = evaluator[0]
    assert summary["nodes"] == K and summary["population"] == "baseline"
    np.testing.assert_array_equal(nbs.FEASIBLE_EXAMPLE_CP, feasible_cp)

    for row in summary["dose_response"]:
        s = jnp.float64(row["sel_in_db"])
        assert close(row["fican1997"], percent_awakened(s, model.dose, "fican1997"))
        assert close(row["ansi2008"], percent_awakened(s, model.dose, "ansi2008"))
    for row in summary["populations"]:
        pop = builtin_map(row["map"])
        assert row["residents"] == float(pop.residents.sum()) and row["observers"] == pop.x_m.size
        assert row["empty_cells"] == int(np.sum(pop.residents == 0))

    text = _text(nb)
    for name, cp in (("straight line", straight_line_control_points(model, 6)),
                     ("feasible example", feasible_cp)):

        rep = evaluate(evaluator, cp)
        shown = summary["trajectories"][name]
        assert close(shown["awakenings"], rep.awakenings)
        assert close(shown["flight_time_s"], rep.flight_time_s)
        assert shown["feasible"] == rep.feasible
        assert close(shown["max_violation"], rep.max_violation)
        for kind in rep.violations._fields:
            worst = float(np.max(getattr(rep.violations, kind)))
            assert close(shown["max_violation_by_kind"][kind], worst if math.isfinite(worst) else None), kind
        # the cells' awakenings add up to the report's total, and the notebook says so
        assert close(shown["awakenings_by_cell_sum"], rep.awakenings, rtol=1e-9)
        assert close(shown["sel_max_db"], float(np.max(rep.sel_db)))
        assert f"(report: {rep.awakenings:.1f})" in text
    # the straight line fails on thrust only (README), the example is feasible
    straight = summary["trajectories"]["straight line"]["status_by_kind"]
    assert straight["thrust"] == "violated"
    assert all(v != "violated" for k, v in straight.items() if k != "thrust")
    assert summary["trajectories"]["feasible example"]["feasible"] is True


# --------------------------------------------------------------------------------------------
# 02_results


RESULT_FIGURES = ([f"trajectory_3d: {c}" for c in CASES] + [f"ground_track: {c}" for c in CASES]
                  + [f"convergence: {c}" for c in CASES] + [f"restarts: {c}" for c in CASES]
                  + ["sweep_orders"])


@pytest.fixture(scope="module")
def results_run(kernel_env, tmp_path_factory):
    """02_results without results: it optimises the three cases (tiny) into ``out``."""
    out = tmp_path_factory.mktemp("notebook_results")
    nb, summary = execute(RESULTS, kernel_env, JAXARRIVAL_NOTEBOOK_OUT=str(out))
    return out, nb, summary


def test_results_optimises_when_given_nothing(results_run, evaluator):
    import jax.numpy as jnp

    from jaxarrival import viz as plots
    from jaxarrival.evaluate import control_points_from_normalised

    out, nb, summary = results_run
    check_kernel(summary)
    assert summary["optimised_here"] is True and Path(summary["results_dir"]) == out
    check_figures(nb, summary, RESULT_FIGURES)
    assert summary["best"] == {c: f"{i}_{c}_n6" for i, c in enumerate(CASES)}

    # every number shown is the run's result.json, which optimize() wrote
    for row in summary["rows"]:
        res = plots.read_result(out / row["job"])
        assert row["case"] == res["population"]["name"] and row["order"] == 6
        assert res["config"]["parameterization"]["nodes"] == K
        assert res["config"]["optimizer"]["generations"] == 10
        for key in ("awakenings", "flight_time_s", "feasible", "max_violation"):
            assert close(row[key], res[key]), key
    # and the best trajectory's awakenings are the package's float64 evaluation of its points
    model = evaluator[0]
    res = plots.read_result(out / summary["best"]["baseline"])
    p = jnp.asarray(res["control_points_normalised"], jnp.float64)
    rep = evaluate(evaluator, np.asarray(control_points_from_normalised(p, model, 6)))
    shown = next(r for r in summary["rows"] if r["case"] == "baseline")
    assert close(shown["awakenings"], rep.awakenings, rtol=1e-9)
    assert close(shown["flight_time_s"], rep.flight_time_s, rtol=1e-9)

    # the comparison table is scripts/summarize_sweep.py's, with the paper's numbers
    sweep = nbs.load_summarize_sweep()
    collected = {r["job"]: r for r in sweep.collect(out)}
    for row in summary["rows"]:
        assert close(collected[row["job"]]["awakenings"], row["awakenings"])
    for row in summary["compare"]:
        assert row["paper_awakenings"] == sweep.PAPER[row["case"]]["awakenings"]
        assert row["paper_flight_time_s"] == sweep.PAPER[row["case"]]["flight_time_s"]
    text = _text(nb)
    assert sweep.markdown(sweep.collect(out)).split("\n")[0] in text


def test_results_reads_a_multirun_directory(results_run, kernel_env):
    out, _, first = results_run
    nb, summary = execute(RESULTS, kernel_env, JAXARRIVAL_RESULTS=str(out))
    assert summary["optimised_here"] is False
    check_figures(nb, summary, RESULT_FIGURES)
    assert summary["rows"] == first["rows"] and summary["best"] == first["best"]


def test_find_runs(results_run, tmp_path):
    out = results_run[0]
    jobs = nbs.find_runs(out)
    assert [j.name for j in jobs] == [f"{i}_{c}_n6" for i, c in enumerate(CASES)]
    assert nbs.find_runs(jobs[1]) == [jobs[1]]  # a run directory itself
    with pytest.raises(InputError, match="holds no run"):
        nbs.find_runs(tmp_path)
    with pytest.raises(InputError, match="not a directory"):
        nbs.find_runs(tmp_path / "missing")


# --------------------------------------------------------------------------------------------
# 03_tradeoffs


@pytest.fixture(scope="module")
def tradeoffs_run(kernel_env, tmp_path_factory):
    """03_tradeoffs without results: it runs a tiny front of each map into ``out``."""
    out = tmp_path_factory.mktemp("notebook_fronts")
    nb, summary = execute(TRADEOFFS, kernel_env, JAXARRIVAL_NOTEBOOK_OUT=str(out))
    return out, nb, summary


def test_tradeoffs_shows_each_maps_front_from_its_run(tradeoffs_run):
    from jaxarrival import viz as plots

    out, nb, summary = tradeoffs_run
    check_kernel(summary)
    assert summary["optimised_here"] is True and Path(summary["results_dir"]) == out
    jobs = [f"{i}_{c}_front" for i, c in enumerate(CASES)]
    assert [r["job"] for r in summary["fronts"]] == jobs
    names = [f"front: {c}" for c in CASES]
    for job, case in zip(jobs, CASES):
        if job in summary["routes"]:
            names += [f"front tracks: {case}", f"front profiles: {case}"]
    check_figures(nb, summary, names)
    assert summary["routes"], "no map's front had chosen points to draw"
    for row, job in zip(summary["fronts"], jobs):
        res = plots.read_result(out / job)
        pr = res["pareto"]
        assert res["config"]["objectives"] == ["awakenings", "fuel_kg"]
        assert res["config"]["parameterization"]["nodes"] == K
        assert row["case"] == res["population"]["name"] and row["points"] == len(pr["points"])
        assert close(row["hypervolume"], pr["hypervolume"])
        quiet, low = (pr["points"][pr["best_of_each_objective"][n]] for n in ("awakenings", "fuel_kg"))
        knee = pr["points"][pr["knee"]]
        for n in ("awakenings", "fuel_kg", "flight_time_s"):
            assert close(row[f"quiet_{n}"], quiet[n]) and close(row[f"knee_{n}"], knee[n])
            assert close(row[f"low_fuel_{n}"], low[n])
        assert row["quiet_awakenings"] == min(p["awakenings"] for p in pr["points"])
        assert row["low_fuel_fuel_kg"] == min(p["fuel_kg"] for p in pr["points"])
        if low["awakenings"] > quiet["awakenings"]:
            rate = (quiet["fuel_kg"] - low["fuel_kg"]) / (low["awakenings"] - quiet["awakenings"])
            assert close(row["fuel_per_awakening_kg"], rate)


def test_tradeoffs_route_table_is_the_chosen_points_files(tradeoffs_run):
    from jaxarrival import viz as plots

    out, _, summary = tradeoffs_run
    for job, shown in summary["routes"].items():
        fr = plots.front_routes(out / job)
        pr = fr["result"]["pareto"]
        assert [r["point"] for r in shown["rows"]] == pr["chosen"]
        for row, traj in zip(shown["rows"], fr["trajs"]):
            p = pr["points"][row["point"]]
            assert close(row["awakenings"], p["awakenings"]) and close(row["fuel_kg"], p["fuel_kg"])
            # the fuel-flow column integrates to the front's float64 fuel
            assert close(row["fuel_from_flow_kg"], p["fuel_kg"], rtol=1e-9)
            x, y = np.asarray(traj["x_m"]), np.asarray(traj["y_m"])
            assert close(row["track_km"], np.sum(np.hypot(np.diff(x), np.diff(y))) / 1e3)
            t, h = np.asarray(traj["t_s"]), np.asarray(traj["h_m"])
            low = 0.5 * (h[1:] + h[:-1]) < 5000 * 0.3048
            assert close(row["below_5000ft_s"], np.sum(np.diff(t)[low]))
            assert 0.0 < row["below_5000ft_s"] < t[-1] - t[0]  # it starts at 10 000 ft, ends at 2 000
        roles = [r["role"] for r in shown["rows"]]
        assert roles.count("quietest end") == 1 and roles.count("lowest-fuel end") <= 1


def test_tradeoffs_reads_a_multirun_directory(tradeoffs_run, kernel_env):
    out, _, first = tradeoffs_run
    nb, summary = execute(TRADEOFFS, kernel_env, JAXARRIVAL_RESULTS=str(out))
    assert summary["optimised_here"] is False
    assert summary["fronts"] == first["fronts"] and summary["routes"] == first["routes"]
    assert [f["name"] for f in summary["figures"]] == [f["name"] for f in first["figures"]]


def test_departures_notebook_shows_the_procedures_as_the_package_evaluates_them(kernel_env):
    from jaxarrival.config import load_config
    from jaxarrival.model import build_model
    from jaxarrival.operations.profile import evaluate_procedure
    from jaxarrival.populations import load_population

    nb, summary = execute(DEPARTURES, kernel_env)
    assert [f["name"] for f in summary["figures"]] == ["procedures", "optimum and procedures"]
    assert all(len(p) > 1000 for p in pngs(nb))
    cfg, _ = load_config("evaluate", ["operation=departure", "aircraft=anp", "aircraft.anp_id=737800",
                                      "population=case1"])
    model = build_model(cfg)
    pop = load_population(cfg.population, model.frame)
    for proc in ("ICAO_A", "ICAO_B"):
        rep, _, _ = evaluate_procedure(cfg, model, proc, pop)
        assert summary["procedures"][proc]["awakenings"] == pytest.approx(rep.awakenings, rel=1e-12)
        assert summary["procedures"][proc]["fuel_kg"] == pytest.approx(rep.fuel_kg, rel=1e-12)
    assert math.isfinite(summary["optimised"]["awakenings"])


def test_night_notebook_shows_both_nights_as_the_package_evaluates_them(kernel_env):
    from jaxarrival.config import load_config
    from jaxarrival.traffic.run import evaluate_night

    nb, summary = execute(NIGHT, kernel_env)
    assert [f["name"] for f in summary["figures"]] == ["today", "designed"]
    assert all(len(p) > 1000 for p in pngs(nb))
    traffic = REPO / "jaxarrival" / "data" / "traffic" / "case1_night.yaml"
    routes = REPO / "docs" / "results" / "traffic" / "case1_night" / "routes.json"
    base = ["population=case1", f"traffic={traffic}", "parameterization.nodes=41"]
    for name, extra in (("today", []), ("designed", [f"trajectory={routes}"])):
        typed, _ = load_config("evaluate", base + extra)
        rep, _ = evaluate_night(typed, base + extra)
        for key, value in (("hsd", rep.hsd), ("awakenings", rep.awakenings), ("fuel_kg", rep.fuel_kg)):
            assert summary[name][key] == pytest.approx(value, rel=1e-12), (name, key)
    assert summary["designed"]["feasible"] in (True, False)
