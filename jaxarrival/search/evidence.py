"""How good a search's answer is, measured: the benchmark runs shipped with the package.

A search returns the best route it found, not a proof that no better one exists. What tells a
user how far the answer may be from the best route is measurement: many seeds of the same search
on the same problem (``scripts/bench_search.py``), and the lowest value any run of any settings
has found for that problem (the *best known*). ``scripts/search_evidence.py`` gathers those runs
into ``jaxarrival/data/search_evidence.json``; :func:`evidence_for` finds a run's problem and
search settings there and says, in result.json's ``evidence``:

- the best known value of the problem and where it comes from, and how far this run's route is
  above it;
- for the same search settings, the spread of the final value over the seeds measured, and how
  many seeds ended within 1 % of the best known;
- or, where the file has no run of the problem or of the settings, that it was not measured.

A *problem* is everything that decides the objective of a route: the aircraft, the operation,
the scenario, the atmosphere, the constraints, the parameterization's nodes and box, the noise
and dose-response models, the population (its file by content, not by path) and the objectives.
The *search* is the optimizer's settings less its seed, and the order of the curves it starts
at (``parameterization.order``): the order is how the search represents a route, not part of
the problem, so runs at every order share one best known value. Each is identified by the SHA-256 of its
canonical JSON (:func:`problem_key`, :func:`search_key`), so a run matches an entry only where
every one of those settings is the same.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from pathlib import Path
from typing import Optional

import numpy as np

from jaxarrival.errors import InputError

EVIDENCE_PATH = Path(__file__).resolve().parent.parent / "data" / "search_evidence.json"

# the sections of the config that decide a route's objective (the rest: the search, the outputs)
PROBLEM_SECTIONS = ("aircraft", "operation", "scenario", "atmosphere", "constraints",
                    "parameterization", "noise", "dose_response", "population", "objectives")
# file names inside those sections: a file is identified by its content (the run's input digests)
_PATH_KEYS = ("path", "runways_csv")
WITHIN = 0.01  # "within 1 %" of the best known, the issue's and the docs' measure
# optimizer settings added after runs were first gathered, with the value that does what the
# search did before they existed: left out of the search key while they hold it, so that the
# runs made before them keep their key (optimizer.last_nodes, last_restarts,
# last_population_size, give_up and feasibility_margin, 2026-12-24)
_ADDED_LATER = {"last_nodes": None, "last_restarts": None, "last_population_size": None,
                "give_up": None, "feasibility_margin": None, "inherit_shape": None}


def _plain(value):
    """A config section as plain JSON values, less its file paths."""
    if dataclasses.is_dataclass(value):
        value = dataclasses.asdict(value)
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items() if k not in _PATH_KEYS}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _sha256(obj) -> str:
    text = json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def problem_key(typed, inputs: dict) -> str:
    """SHA-256 (hex) of a typed config's problem (:data:`PROBLEM_SECTIONS`) and of its input
    files' contents (``inputs``: :func:`jaxarrival.io.rundir.input_digests`; their paths are
    left out, so that the key is the same on every machine)."""
    problem = {name: _plain(getattr(typed, name)) for name in PROBLEM_SECTIONS}
    problem["parameterization"].pop("order", None)  # the search's representation (search_key)
    problem["inputs"] = {setting: d["sha256"] for setting, d in sorted((inputs or {}).items())}
    return _sha256(problem)


def search_key(typed) -> str:
    """SHA-256 (hex) of a typed config's optimizer settings, less the seed (and less a setting of
    :data:`_ADDED_LATER` at its earlier meaning), with the order the search starts at
    (``parameterization.order``)."""
    opt = _plain(typed.optimizer)
    opt.pop("seed", None)
    for name, before in _ADDED_LATER.items():
        if name in opt and opt[name] == before:
            del opt[name]
    return _sha256({"optimizer": opt, "order": int(typed.parameterization.order)})


def load_evidence(path: Path = EVIDENCE_PATH) -> dict:
    """The evidence file, checked: {"about": str, "problems": [entry, ...]}.

    Raises:
        InputError: the file is unreadable or damaged (one line naming it).
    """
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as err:
        raise InputError(f"{path}: unreadable search evidence ({type(err).__name__})") from None
    return check_evidence(data, path)


def check_evidence(data, name) -> dict:
    """``data`` if it has the layout of an evidence file, else InputError naming ``name``: every
    problem with a key, a finite positive best known value and searches of at least one such
    final value each."""
    def value(v):  # an awakenings value: a finite positive number
        return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0

    ok = isinstance(data, dict) and isinstance(data.get("problems"), list)
    for entry in data.get("problems", []) if ok else []:
        ok = ok and isinstance(entry, dict) and isinstance(entry.get("problem_sha256"), str) \
            and value(entry.get("best_known")) \
            and isinstance(entry.get("searches"), list) \
            and all(isinstance(s, dict) and isinstance(s.get("search_sha256"), str)
                    and isinstance(s.get("finals"), list) and len(s["finals"]) > 0
                    and all(value(v) for v in s["finals"])
                    for s in entry["searches"])
    if not ok:
        raise InputError(f"{name}: damaged search evidence: not the layout scripts/search_evidence.py writes")
    return data


def seed_summary(finals, best_known: float) -> dict:
    """The spread of a search's final values over its seeds, against the best known value."""
    v = np.asarray(finals, np.float64)
    return {"seeds": int(v.size), "min": float(v.min()), "median": float(np.median(v)),
            "max": float(v.max()),
            "within_1pct_of_best_known": int(np.sum(v <= best_known * (1.0 + WITHIN))),
            "worst_above_best_known": float(v.max() / best_known - 1.0)}


def evidence_for(typed, inputs: dict, awakenings: float, data: Optional[dict] = None) -> dict:
    """result.json's ``evidence`` of a one-objective run: what the shipped benchmark runs say
    about how far its route (``awakenings``, float64) may be from the best route.

    Args:
        typed: the run's typed config (after ``population.clip_box``, as searched).
        inputs: the run's input digests.
        awakenings: the reported route's objective.
        data: the evidence (:func:`load_evidence`; None: the shipped file).
    """
    data = load_evidence() if data is None else data
    source = f"jaxarrival/data/search_evidence.json ({data.get('about', '')})"
    pkey, skey = problem_key(typed, inputs), search_key(typed)
    entry = next((e for e in data["problems"] if e["problem_sha256"] == pkey), None)
    if entry is None:
        return {"measured": False, "source": source,
                "note": "no benchmark run of this problem (map, aircraft, operation and model "
                        "settings) is shipped, so how far this route may be from the best one is "
                        "not known: scripts/bench_search.py runs seeds, scripts/search_evidence.py "
                        "gathers them"}
    best = float(entry["best_known"])
    out = {"measured": True, "source": source, "case": entry.get("case"),
           "best_known": best, "best_known_from": entry.get("best_known_from"),
           "this_route_above_best_known": float(awakenings / best - 1.0)}
    search = next((s for s in entry["searches"] if s["search_sha256"] == skey), None)
    if search is None:
        out["seeds"] = None
        out["note"] = ("the spread over seeds was measured for other search settings of this "
                       "problem only: " + "; ".join(s.get("settings", "?") for s in entry["searches"]))
    else:
        out["seeds"] = {**seed_summary(search["finals"], best), "settings": search.get("settings"),
                        "measured": search.get("measured")}
    return out


def evidence_words(ev: dict) -> str:
    """The log's sentence of result.json's ``evidence``."""
    if not ev["measured"]:
        return "no benchmark of this problem is shipped: how near the best this route is, is not measured"
    text = (f"{100 * ev['this_route_above_best_known']:+.2f} % from the best known "
            f"{ev['best_known']:.1f} of this problem ({ev['case']})")
    seeds = ev["seeds"]
    if seeds is None:
        return text + "; these search settings were not run over seeds"
    return (text + f"; over {seeds['seeds']} seeds of these settings {seeds['min']:.1f} to "
            f"{seeds['max']:.1f}, {seeds['within_1pct_of_best_known']} within 1 %")
