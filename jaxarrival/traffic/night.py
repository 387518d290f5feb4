"""A night's traffic as one problem: its flights' models, the routes' decision vector, the fused
evaluation of a whole night per candidate, and the float64 night report (docs/traffic.md).

Each (route, type) pair of a traffic file is one *flight* with its own model: the configuration
composed with the route's operation and point and the type's aircraft, so that every type flies
with its own constraints. The movements of a pair fly the same path: one event counted ``n``
times.

The decision vector of a night (:class:`Layout`), normalised in [0, 1] over the search box
like one flight's: with ``night.track=shared`` each route has its lateral free control points
(x then y, ``2(n-1)``) and each of its types its own heights (``n-1``); with ``own`` each pair has
its own ``3(n-1)``, ordered as one flight's. A route of one type is one flight's vector either way.

:func:`make_night_evaluator` evaluates a population of nights in one jitted call: the pairs
that share a kernel (the same type and operation: their models differ only in the route's start)
are mapped over their routes, every observer tile of every flight is computed, and the night's
metrics (:mod:`jaxarrival.traffic.metrics`) are taken from all of them at once, so that the
objective sees how routes share or spare the same people.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from jaxarrival.config.compose import CONF_DIR, compose_config, typed_config
from jaxarrival.errors import InputError
from jaxarrival.evaluate.kernel import (
    Observers,
    finish,
    fuel,
    make_kernel,
    physics,
    roll_arrays,
    tile_observers,
)
from jaxarrival.evaluate.sharding import shard_rows
from jaxarrival.evaluate.single import make_trajectory_evaluator
from jaxarrival.model.build import Model, build_model
from jaxarrival.model.noise import add_exposure, search_sel_db, sel_db
from jaxarrival.traffic.file import Route, Traffic
from jaxarrival.traffic.metrics import (
    NIGHT_OBJECTIVES,
    HSDRelation,
    NightParams,
    awakened_at_least_once,
    awakenings_per_observer,
    exposure,
    highly_sleep_disturbed,
    hsd_percent,
    l_night_db,
    number_above,
)

log = logging.getLogger("jaxarrival.traffic")

TRACKS = ("shared", "own")


class Flight(NamedTuple):
    """One (route, type) pair of the night: its movements fly one path."""

    route: Route
    aircraft: str
    count: int
    cfg: object   # the typed configuration of this flight (route's point, type's aircraft)
    model: Model


def night_params(night) -> NightParams:
    """The ``night`` config's numbers (:class:`jaxarrival.config.schemas.NightCfg`)."""
    h = night.hsd
    return NightParams(period_s=float(night.period_h) * 3600.0,
                       hsd=HSDRelation(float(h.a), float(h.b), float(h.c), float(h.lower_db)),
                       n_above_db=tuple(float(t) for t in night.n_above_db))


def check_night(night) -> None:
    """Value checks of ``night`` (one-line InputError naming the setting)."""
    from jaxarrival.errors import require
    from jaxarrival.parsing import is_finite_number
    require(is_finite_number(night.period_h) and 0 < night.period_h <= 24, "night.period_h",
            night.period_h, "must be in (0, 24] hours")
    require(isinstance(night.start_hour, int) and 0 <= night.start_hour <= 23, "night.start_hour",
            night.start_hour, "must be a whole hour from 0 to 23")
    require(night.track in TRACKS, "night.track", night.track, f"must be one of {', '.join(TRACKS)}")
    require(night.design in ("rounds", "joint"), "night.design", night.design, "must be rounds or joint")
    require(isinstance(night.rounds, int) and night.rounds >= 1, "night.rounds", night.rounds,
            "must be a whole number >= 1")
    require(is_finite_number(night.refine_share) and night.refine_share > 0, "night.refine_share",
            night.refine_share, "must be a number > 0")
    require(is_finite_number(night.refine_sigma) and 0 < night.refine_sigma <= 1, "night.refine_sigma",
            night.refine_sigma, "must be in (0, 1]")
    require(is_finite_number(night.hsd_tie_break) and night.hsd_tie_break >= 0, "night.hsd_tie_break",
            night.hsd_tie_break, "must be a finite number >= 0")
    for k in ("a", "b", "c", "lower_db"):
        require(is_finite_number(getattr(night.hsd, k)), f"night.hsd.{k}", getattr(night.hsd, k),
                "must be a finite number")
    require(len(night.n_above_db) >= 1 and all(is_finite_number(t) for t in night.n_above_db),
            "night.n_above_db", list(night.n_above_db), "must list one or more finite levels")


def night_hours(night) -> tuple[int, ...]:
    """The hours of the day in the night period (23:00-07:00: 23, 0, ..., 6)."""
    n = max(1, math.ceil(float(night.period_h)))
    return tuple((int(night.start_hour) + i) % 24 for i in range(n))


# --- the flights' models ----------------------------------------------------------------------

RESERVED = ("aircraft", "operation", "traffic", "resume", "trajectory", "procedure")
"""Overrides a traffic run takes from the traffic file (or refuses): its routes name the aircraft,
the operation and the point."""


def aircraft_overrides(aircraft: str) -> list[str]:
    """The overrides that choose a type: a conf/aircraft option, else an ANP ACFT_ID."""
    option = Path(CONF_DIR) / "aircraft" / f"{aircraft}.yaml"
    if aircraft != "anp" and option.is_file():
        return [f"aircraft={aircraft}"]
    return ["aircraft=anp", f"aircraft.anp_id={aircraft}"]


def point_overrides(route: Route) -> list[str]:
    """``scenario.initial.*`` overrides of a route's point: the keys it gives, and null for the
    scenario's alternatives to them (a fix clears a bearing or angle, and back; a height above
    the threshold clears an altitude, and back)."""
    keys = dict(route.point)
    out = [f"scenario.initial.{k}={v!r}" for k, v in keys.items()]
    clears = []
    if "latitude_deg" in keys or "longitude_deg" in keys:
        clears = ["bearing_deg", "angle_off_centreline_deg", "distance_nm"]
    elif "bearing_deg" in keys:
        clears = ["angle_off_centreline_deg", "latitude_deg", "longitude_deg"]
    elif "angle_off_centreline_deg" in keys:
        clears = ["bearing_deg", "latitude_deg", "longitude_deg"]
    if "h_ft" in keys or "altitude_ft" in keys:
        clears.append("altitude_ft" if "h_ft" in keys else "h_ft")
    return out + [f"scenario.initial.{k}=null" for k in clears if k not in keys]


def check_base_overrides(overrides) -> list[str]:
    """The command line's overrides that every flight of a traffic run takes; one that sets what
    the traffic file gives (the aircraft, the operation) is refused in one line; the night's own
    settings (traffic, objective) are not a flight's."""
    out = []
    for ov in overrides:
        key = ov.split("=", 1)[0].lstrip("+~")
        if key in ("traffic", "resume", "objective", "hydra") or key.startswith("hydra."):
            continue
        if key.split(".")[0] in ("aircraft", "operation"):
            raise InputError(f"{key}: a traffic run takes each route's aircraft and operation from "
                             f"the traffic file; remove {ov!r}")
        out.append(ov)
    return out


def build_flights(traffic: Traffic, base_overrides, schema, config_name: str = "config",
                  check: Callable | None = None) -> list[Flight]:
    """Compose, check and build the model of every (route, type) pair of ``traffic``.

    Args:
        traffic: the traffic file read (:func:`jaxarrival.traffic.file.read_traffic`).
        base_overrides: the command line's overrides (:func:`check_base_overrides` is applied).
        schema: the typed config class (OptimizeConfig or EvaluateConfig).
        check: the typed config's value checks (default: the model's).

    Raises:
        InputError: one line naming the route and type before the setting that is wrong (an
            unknown type, a point outside the limits of its aircraft, ...).
    """
    from jaxarrival.config.checks import check_model_config
    check = check or check_model_config
    base = check_base_overrides(base_overrides)
    flights = []
    for route, aircraft, count in traffic.pairs():
        ovs = [*base, f"operation={route.operation}", *aircraft_overrides(aircraft),
               *point_overrides(route)]
        try:
            typed = typed_config(compose_config(config_name, ovs), schema)
            check(typed)
            model = build_model(typed)
        except InputError as err:
            raise InputError(f"traffic file {traffic.path}: route {route.name!r}, aircraft "
                             f"{aircraft!r}: {err}") from None
        flights.append(Flight(route, aircraft, count, typed, model))
    return flights


# --- the decision vector ----------------------------------------------------------------------

class Layout(NamedTuple):
    """Where each flight's free control points sit in a night's decision vector (static)."""

    order: int
    n_free: int                 # D
    index: tuple                # per flight: (3, n-1) int indices into the vector (x, y, h rows)

    def control_points(self, p: jax.Array, flight: int, model: Model) -> jax.Array:
        """(3, n+1) control points, metres, of ``flight`` from a night's vector p (D,)."""
        idx = jnp.asarray(np.asarray(self.index[flight]))
        inner = p[idx]
        lo = jnp.asarray(model.box.lo, p.dtype)[:, None]
        hi = jnp.asarray(model.box.hi, p.dtype)[:, None]
        ends = jnp.asarray(model.end_points_m, p.dtype)
        return jnp.concatenate([ends[:, :1], lo + (hi - lo) * inner, ends[:, 1:]], axis=1)

    def free(self, control_points_m: np.ndarray, flight: int, model: Model, p: np.ndarray) -> np.ndarray:
        """Write ``flight``'s (3, n+1) control points into the vector ``p`` (D,) (normalised;
        a shared track takes the last flight's x, y written)."""
        inner = np.asarray(control_points_m, np.float64)[:, 1:-1]
        q = (inner - model.box.lo[:, None]) / (model.box.hi - model.box.lo)[:, None]
        p = np.array(p, np.float64)
        p[np.asarray(self.index[flight])] = q
        return p


def make_layout(flights: list[Flight], order: int, track: str = "shared") -> Layout:
    """The :class:`Layout` of the flights at ``order``: shared ground tracks per route, or own."""
    m = order - 1
    index, routes, at = [], {}, 0
    for f in flights:
        if track == "own" or f.route.name not in routes:
            xy = np.arange(at, at + 2 * m).reshape(2, m)
            at += 2 * m
            if track == "shared":
                routes[f.route.name] = xy
        else:
            xy = routes[f.route.name]
        h = np.arange(at, at + m).reshape(1, m)
        at += m
        index.append(np.concatenate([xy, h]).astype(np.int32))
    return Layout(order=order, n_free=at, index=tuple(index))


def kernel_groups(flights: list[Flight]) -> list[list[int]]:
    """Flights whose models differ only in where the route starts (the same type, operation and
    point keys other than the position), in order: each group runs one kernel over its routes."""
    position = {"x_m", "y_m", "bearing_deg", "angle_off_centreline_deg", "distance_nm", "latitude_deg",
                "longitude_deg"}
    groups: dict[tuple, list[int]] = {}
    for i, f in enumerate(flights):
        rest = tuple((k, v) for k, v in f.route.point if k not in position)
        groups.setdefault((f.aircraft, f.route.operation, rest), []).append(i)
    return list(groups.values())


def night_frame(flights: list[Flight]):
    """The frame the night's observers and outputs are given in: the first flight's (None: the
    paper's runway frame, which every operation shares)."""
    return flights[0].model.frame


def convert(x_m, y_m, src, dst):
    """Points (x_m, y_m) given in frame ``src`` in frame ``dst`` (a departure's runway frame is
    turned round from an arrival's at the same runway; the paper frame, None, is shared): exact
    through longitude and latitude."""
    if src is None or dst is None or src == dst:
        return np.asarray(x_m, np.float64), np.asarray(y_m, np.float64)
    lon, lat = src.to_lonlat(np.asarray(x_m, np.float64), np.asarray(y_m, np.float64))
    return tuple(np.asarray(a, np.float64) for a in dst.from_lonlat(lon, lat))


def observers_of(flight: Flight, observers: Observers, night) -> Observers:
    """The night's observers in ``flight``'s frame (the same arrays where the frames agree)."""
    frame = flight.model.frame
    if frame is None or night is None or frame == night:
        return observers
    dtype = jnp.asarray(observers.x_m).dtype
    x, y = convert(np.asarray(observers.x_m), np.asarray(observers.y_m), night, frame)
    return Observers(jnp.asarray(x, dtype), jnp.asarray(y, dtype), observers.residents)


# --- the fused night evaluator ----------------------------------------------------------------

class NightEvaluator(NamedTuple):
    """A compiled evaluator of nights (the batch evaluator's interface, for the search)."""

    evaluate: Callable   # p (M, D) -> (objective (M,), max_violation (M,), flight_time_s (M,))
    n_free: int
    dtype: object
    layout: Layout
    with_fuel: Callable | None = None  # p -> evaluate's three and the night's fuel (M,) kg
    fuel: Callable | None = None


class Background(NamedTuple):
    """The rest of a night, held fixed while some of its flights are searched (a night's later
    rounds, :mod:`jaxarrival.traffic.design`): their exposure and awakenings."""

    energy: np.ndarray   # (N,) sum over the fixed events of n_e 10^(SEL_e/10), float64
    awakenings: float    # their expected awakenings


def make_night_evaluator(flights: list[Flight], layout: Layout, nodes: int, observers: Observers,
                         params: NightParams, objective: str = "hsd", tie_break: float = 0.0,
                         dtype=jnp.float32,
                         chunk: int = 2, observer_tile: int = 2048, devices=None,
                         segment_block: int = 2, background: Background | None = None) -> NightEvaluator:
    """Build the night's population evaluator once; every call is ONE jitted call.

    Per candidate night every flight's SEL at every observer is computed (each kernel group's
    routes mapped over, each observer tile in turn), then the night: ``hsd`` people highly
    sleep disturbed by the L_night of all events together (plus ``tie_break`` times the
    awakenings), or ``awakenings``, the sum over events
    of each event's expected awakenings (counts as weights). The violation is the worst of any
    flight's, the flight time the night's total (movement-seconds); an unflyable flight makes
    the night's objective +inf, never NaN.

    Args:
        flights, layout: from :func:`build_flights` and :func:`make_layout`.
        nodes: K; observers: (N,) the population; params: the night's numbers.
        objective: "hsd" or "awakenings".
        tie_break: with "hsd", the night's value is hsd + tie_break x awakenings (``night.hsd_tie_break``).
        dtype, chunk, observer_tile, devices, segment_block: as for
            :func:`jaxarrival.evaluate.make_batch_evaluator`.
        background: the rest of the night, fixed (None: these flights are the whole night): its
            exposure joins theirs in L_night; its awakenings are added, except for an objective
            that adds the awakenings (``adds_awakenings``: hsd, awakenings), whose values then
            leave out the rest's, a constant.
    """
    order = layout.order
    try:
        chosen = NIGHT_OBJECTIVES[objective]
    except KeyError:
        raise InputError(f"objective: unknown {objective!r} (known: {', '.join(NIGHT_OBJECTIVES)})") from None
    night = night_frame(flights)
    obs = Observers(*(jnp.asarray(np.asarray(a, np.float64), dtype) for a in observers))
    groups = kernel_groups(flights)
    # each group's observers in its own frame (a departure's is turned round from an arrival's)
    group_obs = [observers_of(flights[g[0]], obs, night) for g in groups]
    tiles = [tile_observers(o, observer_tile) for o in group_obs]
    residents = tiles[0].residents.reshape(-1)
    kernels = [make_kernel(flights[g[0]].model, order, nodes, dtype) for g in groups]
    rolls = [roll_arrays(flights[g[0]].model, o, int(residents.size), dtype)
             for g, o in zip(groups, group_obs)]
    order_of = [i for g in groups for i in g]  # events in group order
    counts = jnp.asarray([flights[i].count for i in order_of], dtype)
    hsd_rel = HSDRelation(*(jnp.asarray(v, dtype) for v in params.hsd))
    period = jnp.asarray(params.period_s, dtype)
    has_fuel = all(f.model.fuel is not None for f in flights)
    search = jnp.dtype(dtype) != jnp.float64
    pad = int(residents.size) - int(np.asarray(observers.x_m).shape[0])
    bg_energy = jnp.asarray(np.concatenate([np.zeros(int(np.asarray(observers.x_m).shape[0]))
                                            if background is None else np.asarray(background.energy),
                                            np.zeros(pad)]), dtype)
    # an objective that adds the awakenings sees the fixed rest's as a constant: left out, so
    # that float32 resolves these flights' own awakenings as a night of them alone does
    bg_awakenings = jnp.asarray(0.0 if background is None or chosen.adds_awakenings
                                else background.awakenings, dtype)

    def flight_values(k, roll, tile, cp):
        st, viol, finite, seg = physics(k, cp)
        opts = k.model.noise_options

        def levels(xy):
            if search:
                return search_sel_db(seg, xy[0], xy[1], k.model.noise, opts, segment_block=segment_block)
            return sel_db(seg, xy[0], xy[1], k.model.noise, opts)

        sel = jax.lax.map(levels, (tile.x_m, tile.y_m)).reshape(-1)
        if roll is not None:
            sel = add_exposure(sel, roll[0])
        j, mv, tf = finish(k, st, viol, finite, sel, residents)
        burnt = fuel(k, st)[1] if has_fuel else jnp.zeros((), dtype)
        return sel, j, mv, tf, burnt

    def night_states(p):
        parts = []
        for g, k, roll, tile in zip(groups, kernels, rolls, tiles):
            cps = jnp.stack([layout.control_points(p, i, flights[i].model) for i in g])
            parts.append(jax.vmap(lambda cp, k=k, roll=roll, tile=tile: flight_values(k, roll, tile, cp))(cps))
        sel, j, mv, tf, burnt = (jnp.concatenate([q[i] for q in parts]) for i in range(5))
        ok = jnp.all(jnp.isfinite(j))
        woken = jnp.sum(counts * j) + bg_awakenings
        value = chosen.fused(exposure(sel, counts) + bg_energy, woken, residents,
                                      NightParams(period, hsd_rel, params.n_above_db),
                                      jnp.asarray(tie_break, dtype))
        value = jnp.where(ok & jnp.isfinite(value), value, jnp.inf)
        return value, jnp.max(mv), jnp.sum(counts * tf), jnp.sum(counts * burnt)

    def one(p):
        return night_states(p)[:3]

    def compiled(single, n_out):
        def local(p):
            return jax.lax.map(single, p, batch_size=min(chunk, p.shape[0]))

        body = shard_rows(local, devices, n_out=n_out)
        run = jax.jit(lambda p: body(jnp.asarray(p, dtype)))

        def call(p):
            p = jnp.asarray(p, dtype)
            if p.ndim != 2 or p.shape[1] != layout.n_free:
                raise InputError(f"p: expected shape (P, {layout.n_free}) for this night, got {tuple(p.shape)}")
            return run(p)

        return call

    return NightEvaluator(evaluate=compiled(one, 3), n_free=layout.n_free, dtype=dtype, layout=layout,
                          with_fuel=compiled(night_states, 4) if has_fuel else None)


# --- the float64 night report -----------------------------------------------------------------

class FlightReport(NamedTuple):
    """One flight of the night, float64 (its report is one movement's)."""

    route: str
    aircraft: str
    count: int
    report: object   # jaxarrival.evaluate.TrajectoryReport of one movement
    source: str      # what was flown: "optimised", "given", "straight line", "procedure ICAO_B"


class NightReport(NamedTuple):
    """The night's metrics, float64: totals and per observer (docs/traffic.md section 3)."""

    hsd: float                    # people highly sleep disturbed
    awakenings: float             # expected awakenings, summed over events
    awakened_once: float          # people woken at least once (ANSI S12.9-2008 pt 6, withdrawn)
    fuel_kg: float | None         # the night's fuel (None: a type without a fuel model)
    flight_time_s: float          # movement-seconds flown
    feasible: bool
    max_violation: float
    l_night_db: np.ndarray        # (N,)
    hsd_percent: np.ndarray       # (N,)
    awakenings_per_observer: np.ndarray  # (N,)
    awakened_once_probability: np.ndarray  # (N,)
    n_above: dict                 # {threshold dB: (N,) events above}
    flights: tuple                # FlightReport per (route, type)
    residents: np.ndarray         # (N,)

    def person_events_above(self, threshold: float) -> float:
        return float(np.sum(self.residents * self.n_above[threshold]))

    def people_with_event_above(self, threshold: float) -> float:
        return float(np.sum(self.residents * (self.n_above[threshold] >= 1)))


def night_report(flight_reports: list[FlightReport], residents: np.ndarray, params: NightParams,
                 flights: list[Flight]) -> NightReport:
    """The night's float64 metrics from its flights' per-event SEL and L_max."""
    with jax.enable_x64(True):
        sel = jnp.asarray(np.stack([f.report.sel_db for f in flight_reports]), jnp.float64)
        lmax = jnp.asarray(np.stack([f.report.lamax_db for f in flight_reports]), jnp.float64)
        counts = jnp.asarray([f.count for f in flight_reports], jnp.float64)
        res = jnp.asarray(residents, jnp.float64)
        model = flights[0].model
        energy = exposure(sel, counts)
        ln = l_night_db(energy, params.period_s)
        pct = hsd_percent(ln, params.hsd)
        per_obs = awakenings_per_observer(sel, counts, res, model.dose, model.cost_options)
        once = awakened_at_least_once(sel, counts, model.dose, model.cost_options)
        above = {t: np.asarray(number_above(lmax, counts, t)) for t in params.n_above_db}
        hsd = float(highly_sleep_disturbed(energy, res, params))
        out = dict(l_night=np.asarray(ln), pct=np.asarray(pct), per_obs=np.asarray(per_obs),
                   once=np.asarray(once))
    # the night's expected awakenings: each flight's own (float64) number times its movements,
    # so that a night of one movement is exactly that flight's
    aw = float(sum(f.count * f.report.awakenings for f in flight_reports))
    reps = [f.report for f in flight_reports]
    feasible = all(r.feasible for r in reps)
    worst = max(r.max_violation for r in reps)
    fuels = [r.fuel_kg for r in reps]
    fuel_kg = None if any(x is None for x in fuels) else float(sum(f.count * f.report.fuel_kg
                                                                    for f in flight_reports))
    if not all(math.isfinite(r.awakenings) for r in reps):
        hsd = aw = math.inf
    return NightReport(
        hsd=hsd, awakenings=aw, awakened_once=float(np.sum(residents * out["once"])),
        fuel_kg=fuel_kg, flight_time_s=float(sum(f.count * f.report.flight_time_s for f in flight_reports)),
        feasible=feasible, max_violation=worst, l_night_db=out["l_night"], hsd_percent=out["pct"],
        awakenings_per_observer=out["per_obs"], awakened_once_probability=out["once"],
        n_above=above, flights=tuple(flight_reports), residents=np.asarray(residents, np.float64))


def route_track(f: Flight):
    """The ground track a flight's route flies its procedure along (None: straight out)."""
    from jaxarrival.operations.track import track_of
    t = f.route.track
    if t is None:
        return None
    value = t if isinstance(t, str) else [dict(w) for w in t]
    return track_of(value, f"route {f.route.name!r}: track", f.model.frame)


def evaluate_flights(flights: list[Flight], cps: list, observers: Observers, nodes: int,
                     sources: list[str], cache: dict | None = None) -> list[FlightReport]:
    """Each flight's float64 report: the given (3, n+1) control points, or, where ``cps[i]`` is
    a procedure name, the ANP procedural profile (a departure's:
    :func:`jaxarrival.operations.profile.evaluate_procedure`; an arrival's:
    :func:`jaxarrival.operations.approach.evaluate_approach`), along the route's track if it has one.

    Args:
        cache: a dict the compiled float64 evaluators and the reports are kept in (pass the same
            one to evaluate several nights on the same observers without compiling or computing
            a flight's report again; only with the same ``observers``).
    """
    from jaxarrival.evaluate import evaluate_trajectory
    out = []
    cache = {} if cache is None else cache
    night = night_frame(flights)
    with jax.enable_x64(True):
        obs = Observers(*(jnp.asarray(np.asarray(a, np.float64), jnp.float64) for a in observers))
        for f, cp, src in zip(flights, cps, sources):
            here = observers_of(f, obs, night)
            if isinstance(cp, str):
                from jaxarrival.operations.approach import evaluate_approach
                from jaxarrival.operations.profile import evaluate_procedure
                fly = evaluate_approach if f.model.operation == "arrival" else evaluate_procedure
                try:
                    rep = fly(f.cfg, f.model, cp, here, track=route_track(f))[0]
                except InputError as err:
                    raise InputError(f"route {f.route.name!r}, aircraft {f.aircraft!r}: {err}") from None
            else:
                cp = np.asarray(cp, np.float64)
                key = (id(f.model), cp.shape[1])
                if key not in cache:
                    cache[key] = make_trajectory_evaluator(cp.shape[1] - 1, nodes, here, f.model, jnp.float64)
                # the same flight on the same path: its report again (a night's rounds re-evaluate
                # nights that differ in one route)
                seen = ("report", key, cp.tobytes())
                rep = cache.get(seen)
                if rep is None:
                    rep = cache[seen] = evaluate_trajectory(cp, here, f.model, nodes=nodes,
                                                            dtype=jnp.float64, evaluator=cache[key])
            out.append(FlightReport(f.route.name, f.aircraft, f.count, rep, src))
    return out


def straight_night(flights: list[Flight], layout: Layout) -> np.ndarray:
    """The night's vector of straight lines between each flight's end points (clipped to [0, 1])."""
    from jaxarrival.evaluate import straight_line_control_points
    p = np.full(layout.n_free, 0.5)
    for i, f in enumerate(flights):
        p = layout.free(straight_line_control_points(f.model, layout.order), i, f.model, p)
    return np.clip(p, 0.0, 1.0)


def night_objective(rep: NightReport, objective: str, tie_break: float = 0.0) -> float:
    """What the search minimised, in float64 (a registered night objective's ``of_report``)."""
    return NIGHT_OBJECTIVES[objective].of_report(rep, tie_break)


def rank_nights(reports: list[NightReport], objective: str, tie_break: float = 0.0) -> int:
    """The best night by the feasibility rules, as one flight's finalists are ranked
    (:func:`jaxarrival.search.finalise.rank_finalists`): feasible first, an infeasible one by its
    violation, then the objective."""
    return min(range(len(reports)), key=lambda i: night_key(reports[i], objective, tie_break))


def night_key(r: NightReport, objective: str, tie_break: float = 0.0) -> tuple:
    """A night's place in :func:`rank_nights`' order (smaller is better)."""
    return (not r.feasible, r.max_violation if not r.feasible else 0.0,
            night_objective(r, objective, tie_break))
