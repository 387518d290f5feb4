"""The search evidence result.json quotes: problem and search keys, the shipped file, the words."""

from __future__ import annotations

import dataclasses
import hashlib
import json

import pytest

from jaxarrival.config import load_config
from jaxarrival.errors import InputError
from jaxarrival.search.evidence import (
    EVIDENCE_PATH, evidence_for, evidence_words, load_evidence, problem_key, search_key, seed_summary,
)


def typed(*overrides):
    return load_config("config", list(overrides))[0]


@pytest.fixture(scope="module")
def case1():
    return typed("population=case1")


@pytest.mark.slow
def test_the_order_and_the_search_are_not_the_problem(case1):
    key = problem_key(case1, {})
    same = typed("population=case1", "optimizer=cmaes", "parameterization.order=8", "optimizer.seed=3")
    assert problem_key(same, {}) == key
    assert problem_key(typed("population=case2"), {}) != key
    assert problem_key(typed("population=case1", "parameterization.nodes=101"), {}) != key
    assert problem_key(typed("population=case1", "aircraft=anp", "aircraft.anp_id=737800"), {}) != key
    anp = typed("population=case1", "aircraft=anp", "aircraft.anp_id=737800")
    assert problem_key(typed("population=case1", "aircraft=anp", "aircraft.anp_id=737800",
                             "operation=departure"), {}) != problem_key(anp, {})
    # a file counts by its content, not by its path
    a = {"population.path": {"path": "/a/grid.csv", "sha256": "ab"}}
    b = {"population.path": {"path": "/b/other.csv", "sha256": "ab"}}
    c = {"population.path": {"path": "/a/grid.csv", "sha256": "cd"}}
    assert problem_key(case1, a) == problem_key(case1, b) != problem_key(case1, c)
    assert problem_key(typed("population=file", "population.path=/a/grid.csv"), a) == \
        problem_key(typed("population=file", "population.path=/b/grid.csv"), a)
    # the seed is not the search's; its settings and the order it starts at are
    s = search_key(case1)
    assert search_key(typed("population=case1", "optimizer.seed=7")) == s
    assert search_key(typed("population=case2")) == s
    assert search_key(typed("population=case1", "optimizer.max_evaluations=1000")) != s
    assert search_key(typed("population=case1", "parameterization.order=5")) != s
    # a setting added later, at the value that does what the search did before it, keeps the
    # key of the runs made before it; any other value is another search
    before = ["optimizer.max_evaluations=124800", "optimizer.first_share=0.4", "optimizer.last_share=0.45"]
    later = ("last_nodes", "last_restarts", "last_population_size", "give_up", "feasibility_margin",
             "inherit_shape")
    old = typed("population=case1", *before, *(f"optimizer.{k}=null" for k in later))
    ref = dataclasses.asdict(old.optimizer)
    for k in (*later, "seed"):
        del ref[k]
    assert search_key(old) == hashlib.sha256(json.dumps(
        {"optimizer": ref, "order": 6}, sort_keys=True, separators=(",", ":")).encode()).hexdigest()
    assert search_key(typed("population=case1", *before, "optimizer.last_nodes=201")) != search_key(old)


def data_for(cfg, finals, best=100.0, other=False):
    search = {"search_sha256": "x" * 64 if other else search_key(cfg), "settings": "optimizer=refine",
              "measured": "today", "seed_list": list(range(len(finals))), "finals": finals}
    return {"about": "test", "problems": [{"case": "case1", "problem_sha256": problem_key(cfg, {}),
                                           "best_known": best, "best_known_from": "seed 0",
                                           "searches": [search]}]}


def test_evidence_of_a_measured_problem_and_search(case1):
    ev = evidence_for(case1, {}, 100.5, data_for(case1, [100.0, 100.9, 101.5, 130.0]))
    assert ev["measured"] and ev["case"] == "case1" and ev["best_known"] == 100.0
    assert ev["this_route_above_best_known"] == pytest.approx(0.005)
    seeds = ev["seeds"]
    assert (seeds["seeds"], seeds["min"], seeds["max"]) == (4, 100.0, 130.0)
    assert seeds["median"] == pytest.approx(101.2) and seeds["within_1pct_of_best_known"] == 2
    assert seeds["worst_above_best_known"] == pytest.approx(0.3)
    assert "+0.50 % from the best known 100.0" in evidence_words(ev) and "2 within 1 %" in evidence_words(ev)
    # the problem measured, these settings not: the best known, no spread
    other = evidence_for(case1, {}, 99.0, data_for(case1, [100.0], other=True))
    assert other["seeds"] is None and other["this_route_above_best_known"] == pytest.approx(-0.01)
    assert "optimizer=refine" in other["note"] and "not run over seeds" in evidence_words(other)
    # another problem: not measured, and it says so
    none = evidence_for(typed("population=case2"), {}, 99.0, data_for(case1, [100.0]))
    assert none == {"measured": False, "source": none["source"], "note": none["note"]}
    assert "not known" in none["note"] and "not measured" in evidence_words(none)


def test_seed_summary_counts_within_one_percent():
    s = seed_summary([101.0, 101.0000001, 99.0], 100.0)
    assert s["within_1pct_of_best_known"] == 2 and s["min"] == 99.0


@pytest.mark.parametrize("text", ["{not json", json.dumps({"problems": {}}),
                                  json.dumps({"problems": [{"problem_sha256": "a", "best_known": "x",
                                                            "searches": []}]}),
                                  json.dumps({"problems": [{"problem_sha256": "a", "best_known": 1.0,
                                                            "searches": [{"search_sha256": "b",
                                                                          "finals": [None]}]}]}),
                                  json.dumps({"problems": [{"problem_sha256": "a", "best_known": 1.0,
                                                            "searches": [{"search_sha256": "b",
                                                                          "finals": []}]}]}),
                                  json.dumps({"problems": [{"problem_sha256": "a", "best_known": 0.0,
                                                            "searches": []}]}),
                                  '{"problems": [{"problem_sha256": "a", "best_known": NaN, "searches": []}]}'])
def test_a_damaged_evidence_file_is_one_line(tmp_path, text):
    path = tmp_path / "evidence.json"
    path.write_text(text)
    with pytest.raises(InputError) as err:
        load_evidence(path)
    assert str(err.value).startswith(str(path)) and "\n" not in str(err.value)


def test_the_shipped_evidence_is_consistent():
    """Every search's values are at or above its problem's best known value, and every problem's
    best known is one of its runs' values or a stated reference."""
    data = load_evidence(EVIDENCE_PATH)
    for entry in data["problems"]:
        finals = [v for s in entry["searches"] for v in s["finals"]]
        assert min(finals) >= entry["best_known"]
        assert min(finals) == entry["best_known"] or "seed" not in entry["best_known_from"]
        for s in entry["searches"]:
            assert len(s["finals"]) == len(s["seed_list"]) == len(set(s["seed_list"]))



@pytest.mark.parametrize("case", ["baseline", "case1", "case2"])
def test_the_shipped_evidence_covers_the_default_on_each_paper_map(case):
    """The default's runs are in the shipped file, 20 seeds a map: a change of the default search
    that moves its results must come with its runs (scripts/search_evidence.py)."""
    ev = evidence_for(typed(f"population={case}"), {}, 1.0e9)
    assert ev["measured"] and ev["case"] == case
    assert ev["seeds"] is not None and ev["seeds"]["seeds"] >= 20
