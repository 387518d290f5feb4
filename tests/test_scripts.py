"""The benchmark scripts run and print what their docstrings promise (tiny settings; no timing)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import SCRIPTS_DIR


pytestmark = pytest.mark.slow  # the benchmark scripts end to end


def _json_lines(args: list[str]) -> list[dict]:
    res = subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    return [json.loads(line) for line in res.stdout.splitlines() if line.startswith("{")]


def test_bench_scale_prints_one_json_line_per_setting():
    rows = _json_lines([str(SCRIPTS_DIR / "bench_scale.py"), "--sweeps", "observers",
                        "--observers", "40", "1728", "--repeats", "1", "--observer-tile", "512"])
    assert [r["observers"] for r in rows] == [40, 1728]
    for r in rows:
        assert "error" not in r, r
        assert {"observers", "population", "evals_per_s", "peak_rss_mb", "ns_per_pair"} <= set(r)
        assert r["population"] == 256 and r["segments"] == 200
        assert r["evals_per_s"] > 0 and r["peak_rss_mb"] > 0 and r["ns_per_pair"] > 0


@pytest.mark.parametrize("strategy", ["ga", "cmaes"])
def test_bench_optimize_runs_the_configured_strategy(strategy):
    (row,) = _json_lines([str(SCRIPTS_DIR / "bench_optimize.py"), "--population-size", "8",
                          "--restarts", "2", "--generations", "1", "--repeats", "1",
                          "parameterization.nodes=21", f"optimizer={strategy}"])
    assert row["evaluations_per_generation"] == 16 and row["strategy"] == strategy
    assert row["generations_per_s"] > 0 and row["evaluator_evals_per_s"] > 0


def test_bench_search_reports_runs_and_time_to_target(tmp_path):
    out = tmp_path / "bench.jsonl"
    rows = _json_lines([str(SCRIPTS_DIR / "bench_search.py"), "--cases", "case2", "--strategies",
                        "cmaes", "de", "--seeds", "2", "--budget", "96", "--set",
                        "cmaes:population_size=8", "--set", "cmaes:restarts=2", "--set",
                        "cmaes:checkpoint_every=3", "--set", "de:population_size=8", "--set",
                        "de:restarts=2", "--set", "de:checkpoint_every=3", "--out", str(out),
                        "parameterization.order=4", "parameterization.nodes=21"])

    runs = [r["run"] for r in rows if "run" in r]
    summary = [r["summary"] for r in rows if "summary" in r]
    assert [(r["strategy"], r["seed"]) for r in runs] == [("cmaes", 0), ("cmaes", 1), ("de", 0), ("de", 1)]
    for r in runs:
        assert r["evaluations"] == 96 and [t[0] for t in r["trace"]] == [48, 96]
        bests = [t[2] for t in r["trace"]]
        assert bests == sorted(bests, reverse=True)  # best so far never gets worse
    target = min(r["final_best"] for r in runs)
    assert {s["strategy"] for s in summary} == {"cmaes", "de"}
    for s in summary:
        assert s["target"] == target and s["seeds"] == 2
        assert s["reached_5pct"] >= s["reached_2pct"] >= s["reached_1pct"]
    assert sum(s["reached_1pct"] for s in summary) >= 1  # the run that found the target got there
    assert out.read_text().count("\n") == len(rows)
    table = subprocess.run([sys.executable, str(SCRIPTS_DIR / "bench_search.py"), "--table", str(out)],
                           capture_output=True, text=True, timeout=120).stdout.splitlines()
    assert table[0].startswith("| case | strategy | within 5 %") and len(table) == 2 + len(summary)
    assert all(line.startswith("| case2 | ") for line in table[2:])


@pytest.mark.slow
def test_compare_departures_runs_every_variant_and_writes_the_table(tmp_path):
    out, docs = tmp_path / "runs", tmp_path / "docs"
    small = ["optimizer=cmaes", "optimizer.population_size=16", "optimizer.restarts=2",
             "optimizer.polish.enabled=false", "parameterization.order=4", "parameterization.nodes=41"]
    cmd = [sys.executable, str(SCRIPTS_DIR / "compare_departures.py"), "run", str(out), "--types",
           "737800", "--maps", "case1", "--budget", "512", *[f"--override={o}" for o in small]]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr
    (line,) = [json.loads(x) for x in done.stdout.splitlines() if x.startswith("{")]
    assert line["aircraft"] == "737800" and line["map"] == "case1"
    assert {"ICAO_A", "ICAO_B", "optimised"} <= set(line)
    table = subprocess.run([sys.executable, str(SCRIPTS_DIR / "compare_departures.py"), "table",
                            str(out), "--docs", str(docs)], capture_output=True, text=True, timeout=900)
    assert table.returncode == 0, table.stderr
    rows = json.loads((docs / "comparison.json").read_text())
    (row,) = rows
    for key in ("ICAO_A", "ICAO_B", "vertical", "optimised"):
        assert row[key]["awakenings"] > 0, key
    # the vertical optimum flies on to the exit fix: that leg only adds noise and fuel
    assert row["vertical"]["awakenings"] >= row["vertical"]["to_exit_altitude_only"]["awakenings"]
    assert row["vertical"]["fuel_kg"] > row["vertical"]["to_exit_altitude_only"]["fuel_kg"]
    assert (docs / "comparison.md").read_text().count("| 737800 | case1 |") == 1
    assert (docs / "profiles_737800_case1.png").stat().st_size > 10_000



def test_bench_kill_anywhere_small_run_five_kills_bit_identical(tmp_path):
    """Five SIGKILLs at seeded random moments of a small run, resumed after each: every file
    parses after every kill and the end is byte for byte the uninterrupted run's. (Seed 7 puts
    the three uniform moments at 15 % to 65 % of the run, the other two in the float64
    re-evaluation and the writing.)"""
    from helpers import write_small_grid

    write_small_grid(tmp_path / "grid.csv")
    res = subprocess.run(
        [sys.executable, str(SCRIPTS_DIR / "bench_kill_anywhere.py"), "--kills", "5", "--seed", "7",
         "--workdir", str(tmp_path), "optimizer=small", "optimizer.generations=30",
         "optimizer.polish.enabled=false", "population=file", "population.path=grid.csv"],
        capture_output=True, text=True, timeout=900)
    rows = [json.loads(line) for line in res.stdout.splitlines() if line.startswith("{")]
    assert res.returncode == 0, res.stdout + res.stderr
    kills, summary = [r for r in rows if "kill" in r], rows[-1]
    assert kills and all(r["files_ok"] for r in kills), kills
    assert sum(r["alive"] for r in kills) == summary["killed"] >= 3, kills
    assert summary["bit_identical"] and summary["files_ok_after_every_kill"], summary
    assert summary["differences"] == [] and summary["uninterrupted_s"] > 0
    # two of the five after the search: the float64 re-evaluation and the writing
    assert any(r["phase"] != "start-up or search" for r in kills if r["alive"]), kills
    targets = [r["target_s"] for r in kills]
    assert targets == sorted(targets) and targets[-1] <= summary["uninterrupted_s"]
    # not vacuous: the comparison sees a changed digit, and a temporary file that looks like a result
    sys.path.insert(0, str(SCRIPTS_DIR))
    try:
        import bench_kill_anywhere as bench
    finally:
        sys.path.remove(str(SCRIPTS_DIR))
    conv = tmp_path / "killed" / "convergence.csv"
    text = conv.read_text()
    conv.write_text(text[:-2] + ("1" if text[-2] != "1" else "2") + "\n")
    assert bench.differences(tmp_path / "uninterrupted", tmp_path / "killed") == ["convergence.csv"]
    (tmp_path / "killed" / "result.json.tmp").write_text("{")
    assert any("could take for a result" in p for p in bench.check_run_dir(tmp_path / "killed"))


def test_bench_search_runs_the_commands_coarse_levels():
    """With optimizer.coarse_nodes, bench_search scores the coarse levels on their own evaluator,
    as the command does: the same evaluations and the same best as the command's search, and the
    evaluations count the generations each chunk ran (fewer than asked where a level changes
    evaluator)."""
    sys.path.insert(0, str(SCRIPTS_DIR))
    from _setup import load_setup

    from jaxarrival.search.assemble import search

    small = ["parameterization.nodes=21", "optimizer.max_order=8", "optimizer.coarse_nodes=11"]
    sets = ["population_size=8", "restarts=2", "checkpoint_every=4", "last_share=0.5"]
    rows = _json_lines([str(SCRIPTS_DIR / "bench_search.py"), "--cases", "case1", "--strategies",
                        "refine", "--seeds", "1", "--first-seed", "3", "--budget", "768",
                        *[a for s in sets for a in ("--set", f"refine:{s}")], *small])
    (run,) = [r["run"] for r in rows if "run" in r]
    typed, model, pop = load_setup("config", ["population=case1", "optimizer=refine", *small,
                                              *[f"optimizer.{s}" for s in sets], "optimizer.seed=3",
                                              "optimizer.max_evaluations=768",
                                              "optimizer.polish.enabled=false"])
    got = search(typed, pop, model)
    assert run["evaluations"] == got.evaluations
    assert run["final_best"] == got.search_objective
    steps = np.diff([0] + [t[0] for t in run["trace"]])
    assert set(steps) <= set(range(0, 4 * 16 + 1, 16)) and min(steps) < 64  # a short chunk
    assert run["levels"]["level_end"][0] > 0


def test_search_evidence_gathers_the_runs_a_command_then_quotes(tmp_path):
    """bench_search's runs, gathered by search_evidence, are found again from the command's own
    settings (overrides, not bench_search's --set), with their spread and best known value."""
    sys.path.insert(0, str(SCRIPTS_DIR))
    from jaxarrival.config import load_config
    from jaxarrival.search.evidence import evidence_for, load_evidence

    runs, evidence = tmp_path / "runs.jsonl", tmp_path / "evidence.json"
    sets = ["population_size=8", "restarts=2", "checkpoint_every=6"]
    small = ["parameterization.order=4", "parameterization.nodes=21"]
    _json_lines([str(SCRIPTS_DIR / "bench_search.py"), "--cases", "case1", "--strategies", "cmaes",
                 "--seeds", "2", "--budget", "480", *[a for s in sets for a in ("--set", f"cmaes:{s}")],
                 "--out", str(runs), *small])
    lines = _json_lines([str(SCRIPTS_DIR / "search_evidence.py"), str(runs), "--measured", "a test",
                         "--out", str(evidence)])
    assert [line["case"] for line in lines] == ["case1"]
    finals = [json.loads(x)["run"]["final_best_float64"] for x in runs.read_text().splitlines()
              if x.startswith('{"run"')]
    data = load_evidence(evidence)
    cfg = load_config("config", ["population=case1", "optimizer=cmaes", "optimizer.seed=5", *small,
                                 *[f"optimizer.{s}" for s in sets], "optimizer.max_evaluations=480"])[0]
    ev = evidence_for(cfg, {}, max(finals), data)
    assert ev["measured"] and ev["best_known"] == min(finals)
    assert ev["seeds"]["seeds"] == 2 and ev["seeds"]["max"] == max(finals)
    assert ev["this_route_above_best_known"] == pytest.approx(max(finals) / min(finals) - 1)
    # a larger budget is another search of the same problem: its best known, no spread
    other = load_config("config", ["population=case1", "optimizer=cmaes", *small,
                                   *[f"optimizer.{s}" for s in sets], "optimizer.max_evaluations=960"])[0]
    assert evidence_for(other, {}, 1.0, data)["seeds"] is None
    # a reference lower than every run is the best known, with where it comes from
    _json_lines([str(SCRIPTS_DIR / "search_evidence.py"), str(runs), "--measured", "a test",
                 "--reference", f"case1={min(finals) - 1}=a longer run", "--out", str(evidence)])
    entry = load_evidence(evidence)["problems"][0]
    assert entry["best_known"] == min(finals) - 1 and entry["best_known_from"] == "a longer run"


def test_bench_search_keeps_runs_of_other_budgets_apart(tmp_path):
    """A rerun (same case, strategy, seed, settings and budget) replaces the earlier line; the
    same seed with another budget is another run, in read_runs and in the table's rows."""
    sys.path.insert(0, str(SCRIPTS_DIR))
    from bench_search import read_runs, summaries

    def line(budget, final, seed=0):
        return json.dumps({"run": {"case": "case1", "strategy": "refine", "seed": seed, "sets": {},
                                   "overrides": [], "budget": budget, "evaluations": budget,
                                   "final_best": final, "final_best_float64": final,
                                   "seconds": 1.0, "trace": [[budget, 1.0, final]]}})

    path = tmp_path / "runs.jsonl"
    path.write_text("\n".join([line(100, 5.0), line(500, 3.0), line(100, 4.0), line(100, 6.0, seed=1)]))
    runs = read_runs([str(path)])
    assert sorted((r["budget"], r["seed"], r["final_best"]) for r in runs) == \
        [(100, 0, 4.0), (100, 1, 6.0), (500, 0, 3.0)]
    rows = summaries(runs, {})
    assert sorted((r["budget"], r["seeds"], r["final_best"]) for r in rows) == [(100, 2, 4.0), (500, 1, 3.0)]


def test_search_evidence_leaves_the_file_as_it_was_when_a_run_cannot_make_evidence(tmp_path):
    """A run line whose final value is no awakenings value (0) makes no valid evidence: one line,
    exit status 2, and the file it would have replaced is unchanged."""
    out, runs = tmp_path / "evidence.json", tmp_path / "runs.jsonl"
    out.write_text('{"about": "before", "problems": []}\n')
    runs.write_text(json.dumps({"run": {
        "case": "case1", "strategy": "cmaes", "seed": 0, "sets": {}, "overrides": [], "budget": 10,
        "evaluations": 10, "problem_sha256": "p", "search_sha256": "s", "final_best": 0.0,
        "final_best_float64": 0.0}}) + "\n")
    res = subprocess.run([sys.executable, str(SCRIPTS_DIR / "search_evidence.py"), str(runs),
                          "--measured", "a test", "--out", str(out)],
                         capture_output=True, text=True, timeout=300)
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1 and "damaged search evidence" in lines[0], res.stderr
    assert out.read_text() == '{"about": "before", "problems": []}\n'
