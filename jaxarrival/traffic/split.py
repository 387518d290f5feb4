"""A shared entry's split as a decision (``share: {tracks: N, split: optimise}``, docs/traffic.md
section 2a).

The tracks of an entry whose split is ``optimise`` are designed for the even split (every type
flies every track, flyably, whatever its count), then the movements are split anew for the
designed tracks: a flight's per-event SEL and L_max do not depend on how many movements fly it,
so the night's objective of any split is exact from the flights' float64 reports without flying
anything again. The split is searched by exact coordinate descent: for one shared entry and one
type at a time, every way of sharing that type's movements between the entry's tracks (whole
movements) is evaluated with the rest held, and the best kept, sweep after sweep until no sweep
improves the night. The even split the tracks were designed for is where it starts, so the night
it reports is never worse than the even split's on the night's objective.
"""

from __future__ import annotations

import itertools
import logging
import math

from jaxarrival.errors import InputError

log = logging.getLogger("jaxarrival.traffic")

MAX_WAYS = 20_000   # ways of splitting one type's movements tried at once (else one move at a time)
MAX_SWEEPS = 50


def optimised_groups(flights) -> dict:
    """{entry: {type: [flight indices, one per track, in track order]}} of the entries whose
    split is ``optimise``."""
    out: dict = {}
    for i, f in enumerate(flights):
        r = f.route
        if r.group is not None and dict(r.share).get("split") == "optimise":
            out.setdefault(r.group, {}).setdefault(f.aircraft, []).append(i)
    return out


def _compositions(n: int, parts: int):
    """Every way of writing n as an ordered sum of ``parts`` whole numbers >= 0."""
    for cuts in itertools.combinations(range(n + parts - 1), parts - 1):
        prev, out = -1, []
        for c in cuts:
            out.append(c - prev - 1)
            prev = c
        out.append(n + parts - 2 - prev)
        yield out


def best_split(report, flights, value, rebuild):
    """The night of the best split of every ``optimise`` entry's movements for its designed tracks.

    Args:
        report: the night's float64 NightReport as designed (its flights' counts: the even split).
        flights: the night's flights (their routes say which entries share).
        value: NightReport -> the night's objective and feasibility as a sortable key.
        rebuild: (NightReport, counts (F,)) -> the NightReport of the same flights with ``counts``.

    Returns:
        (the NightReport of the split found, the counts (F,), a record of the search for
        result.json: each entry's split before and after and the sweeps).
    """
    groups = optimised_groups(flights)
    counts = [fr.count for fr in report.flights]
    if not groups:
        return report, counts, None
    best_key, best = value(report), report
    start = list(counts)
    sweeps, evaluated = 0, 1
    for sweeps in range(1, MAX_SWEEPS + 1):
        improved = False
        for entry, types in groups.items():
            for aircraft, idx in types.items():
                n = sum(counts[i] for i in idx)
                if math.comb(n + len(idx) - 1, len(idx) - 1) <= MAX_WAYS:
                    options = _compositions(n, len(idx))
                else:  # too many: one movement from one track to another
                    here = [counts[i] for i in idx]
                    options = ([c - (k == a) + (k == b) for k, c in enumerate(here)]
                               for a, b in itertools.permutations(range(len(idx)), 2) if here[a] > 0)
                for option in options:
                    trial = list(counts)
                    for i, c in zip(idx, option):
                        trial[i] = c
                    if trial == counts:
                        continue
                    rep = rebuild(best, trial)
                    evaluated += 1
                    key = value(rep)
                    if key < best_key:
                        best_key, best, counts, improved = key, rep, trial, True
        if not improved:
            break
    record = {}
    for entry, types in groups.items():
        record[entry] = {"method": "exact coordinate descent over whole movements, from the even split",
                         "even_split": {a: [start[i] for i in idx] for a, idx in types.items()},
                         "split_found": {a: [counts[i] for i in idx] for a, idx in types.items()},
                         "tracks": [flights[i].route.name for i in next(iter(types.values()))]}
    log.info("split: %d sweeps, %d splits evaluated; %s", sweeps, evaluated,
             "; ".join(f"{e}: {r['split_found']}" for e, r in record.items()))
    return best, counts, {"entries": record, "sweeps": sweeps, "splits_evaluated": evaluated}


def counts_from_routes(flights, given: dict, where: str) -> list[int] | None:
    """The movements an ``optimise`` entry's flights fly by a ``routes.json``'s ``movements``
    (as an optimisation wrote it), checked against the traffic file's totals; None where the
    night has no such entry or the file gives none."""
    groups = optimised_groups(flights)
    if not groups or not any(isinstance(v, int) for v in given.values()):
        return None
    counts = [f.count for f in flights]
    for entry, types in groups.items():
        for aircraft, idx in types.items():
            got = [given.get((flights[i].route.name, aircraft)) for i in idx]
            if any(not isinstance(g, int) or g < 0 for g in got):
                raise InputError(f"{where}: routes of the shared entry {entry!r}, {aircraft}: every "
                                 "track needs its movements (a whole number >= 0), as an optimisation writes them")
            total = sum(counts[i] for i in idx)
            if sum(got) != total:
                raise InputError(f"{where}: the shared entry {entry!r} flies {total} movements of "
                                 f"{aircraft} in the traffic file, the routes give {sum(got)}")
            for i, g in zip(idx, got):
                counts[i] = g
    return counts
