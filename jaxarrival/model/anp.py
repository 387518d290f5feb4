"""Any ANP jet as a jaxarrival aircraft (docs/ANP_MODEL.md).

Reads the shipped EASA/EUROCONTROL ANP database, version 2.3 tables (``jaxarrival/data/anp``)
and turns one type into what the model needs: the flap configurations of its DEFAULT approach
steps (speed schedule, drag/lift ratio R, lift limit), its approach NPD tables (SEL and LAmax) by
NPD_ID, its thrust ratings (ECAC Doc 29 vol. 2 appendix B, eq. B-1) and its approach mass. Gaps
are filled from named sources (openap drag polars, the approach steps); every choice is in
docs/ANP_MODEL.md.

Pure Python and NumPy at build time; nothing here runs inside jit.
"""

from __future__ import annotations

import csv
import dataclasses
import difflib
import functools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from jaxarrival.errors import InputError
from jaxarrival.model import fuel as fuel_mod
from jaxarrival.model.aircraft import rating_corrected_lbf

ANP_DIR = Path(__file__).resolve().parent.parent / "data" / "anp"
ANP_SOURCE = "EASA/EUROCONTROL ANP database, version 2.3"
LB_TO_KG = 0.45359237
NPD_DISTANCES_FT = (200.0, 400.0, 630.0, 1000.0, 2000.0, 4000.0, 6300.0, 10000.0, 16000.0, 25000.0)
AIRBORNE_STEPS = ("Descend", "Descend-Idle", "Level", "Level-Idle", "Level-Decel", "Descend-Decel")


@functools.lru_cache(maxsize=None)
def read_table(name: str) -> tuple[dict, ...]:
    """One shipped ANP table (``<name>.csv``, semicolon-separated) as a tuple of row dicts."""
    path = ANP_DIR / f"{name}.csv"
    try:
        with path.open(newline="", encoding="ascii") as fh:
            return tuple(dict(r) for r in csv.DictReader(fh, delimiter=";"))
    except OSError as err:
        raise InputError(f"ANP table {path}: cannot read ({err.strerror or err})") from None


def _float(text: str) -> float | None:
    text = (text or "").strip()
    return float(text) if text else None


def anp_ids() -> list[str]:
    """Every ACFT_ID of the shipped ANP database."""
    return [r["ACFT_ID"] for r in read_table("Aircraft")]


@dataclass(frozen=True)
class ApproachStep:
    """One step of a type's DEFAULT approach profile (Default_approach_procedural_steps)."""

    number: int
    step_type: str                 # Descend, Descend-Idle, Level, Level-Idle, Land, Decelerate
    flap_id: str                   # "" where the table gives none
    start_altitude_ft: float | None
    start_cas_kt: float | None


@dataclass(frozen=True)
class FlapSetting:
    """One approach row of Aerodynamic_coefficients (op type A)."""

    flap_id: str
    d_kt_per_sqrt_lb: float | None  # landing speed coefficient D: V_ref = D sqrt(W)
    r: float                        # drag / lift


@dataclass(frozen=True)
class ANPType:
    """What the ANP tables hold about one jet type (the units of the tables)."""

    acft_id: str
    description: str
    engines: int
    max_landing_weight_lb: float
    npd_id: str
    power_parameter: str
    mounting: str                        # lateral directivity: Wing, Fuselage, Prop
    steps: tuple[ApproachStep, ...]      # DEFAULT approach, in order
    flaps: dict                          # flap_id -> FlapSetting (approach rows)
    ratings: dict                        # rating -> (E, F, Ga, Gb, H)


def jet_row(acft_id: str) -> dict:
    """The Aircraft.csv row of one ANP jet.

    Raises:
        InputError: an unknown id (naming the closest ids) or a propeller type, in one line.
    """
    rows = {r["ACFT_ID"]: r for r in read_table("Aircraft")}
    if acft_id not in rows:
        close = difflib.get_close_matches(acft_id, list(rows), n=3, cutoff=0.4)
        if not close:
            close = [i for i in rows if i.upper().startswith(acft_id.upper()[:3])][:3]
        hint = f" (closest: {', '.join(close)})" if close else ""
        raise InputError(f"aircraft.anp_id: {acft_id!r} is not in the {ANP_SOURCE}{hint}")
    row = rows[acft_id]
    if row["Engine Type"].strip() != "Jet":
        raise InputError(f"aircraft.anp_id: {acft_id!r} ({row['Description'].strip()}) is a "
                         f"{row['Engine Type'].strip().lower()} type; jaxarrival models jets only "
                         "(Doc 29 appendix B jet thrust)")
    return row


def load_type(acft_id: str) -> ANPType:
    """Read one ANP jet.

    Raises:
        InputError: an unknown id (naming the closest ids), a propeller type, a type without
            DEFAULT approach steps or without approach NPD rows: one line naming it.
    """
    acft_id = str(acft_id)
    row = jet_row(acft_id)
    steps = tuple(
        ApproachStep(number=int(r["Step Number"]), step_type=r["Step Type"].strip(),
                     flap_id=r["Flap_ID"].strip(), start_altitude_ft=_float(r["Start Altitude(ft)"]),
                     start_cas_kt=_float(r["Start CAS (kt)"]))
        for r in read_table("Default_approach_procedural_steps")
        if r["ACFT_ID"] == acft_id and r["Profile_ID"].strip() == "DEFAULT")
    steps = tuple(sorted(steps, key=lambda s: s.number))
    airborne = [s for s in steps if s.step_type in AIRBORNE_STEPS and s.start_cas_kt is not None]
    if not airborne:
        raise InputError(f"aircraft.anp_id: {acft_id!r} has no DEFAULT approach steps in the "
                         f"{ANP_SOURCE}")
    flaps = {}
    for r in read_table("Aerodynamic_coefficients"):
        if r["ACFT_ID"] == acft_id and r["Op Type"].strip() == "A" and _float(r["R"]) is not None:
            fid = r["Flap_ID"].strip()
            flaps[fid] = FlapSetting(flap_id=fid, d_kt_per_sqrt_lb=_float(r["D"]), r=float(r["R"]))
    ratings = dict(jet_ratings().get(acft_id, {}))
    t = ANPType(
        acft_id=acft_id, description=row["Description"].strip(),
        engines=int(row["Number Of Engines"]),
        max_landing_weight_lb=float(row["Max Gross Landing Weight (lb)"]),
        npd_id=row["NPD_ID"].strip(), power_parameter=row["Power Parameter"].strip(),
        mounting=row["Lateral Directivity Identifier"].strip(),
        steps=steps, flaps=flaps, ratings=ratings)
    npd_tables(t.npd_id, "A")  # raises when the type has no approach NPD
    return t


def npd_tables(npd_id: str, op_mode: str = "A") -> dict:
    """The SEL and LAmax NPD tables of one NPD_ID and operation (A approach, D departure).

    Returns:
        {"thrusts_lbf": [R], "distances_ft": [10], "sel_db": [R x 10], "lamax_db": [R x 10]} with
        the power settings increasing (ANP power parameter, lb).

    Raises:
        InputError: no rows of either metric, or the two metrics at different power settings.
    """
    by_metric: dict[str, dict[float, list[float]]] = {"SEL": {}, "LAmax": {}}
    cols = [f"L_{int(d)}ft" for d in NPD_DISTANCES_FT]
    for r in read_table("NPD_data"):
        if r["NPD_ID"] == npd_id and r["Op Mode"].strip() == op_mode and r["Noise Metric"] in by_metric:
            by_metric[r["Noise Metric"]][float(r["Power Setting"])] = [float(r[c]) for c in cols]
    sel, lmax = by_metric["SEL"], by_metric["LAmax"]
    what = "approach" if op_mode == "A" else "departure"
    if len(sel) < 2 or len(lmax) < 2:
        raise InputError(f"aircraft.anp_id: NPD {npd_id!r} has fewer than two {what} SEL and LAmax "
                         f"rows in the {ANP_SOURCE}")
    if sorted(sel) != sorted(lmax):
        raise InputError(f"aircraft.anp_id: NPD {npd_id!r} lists SEL and LAmax {what} rows at "
                         "different power settings")
    thrusts = sorted(sel)
    return {"thrusts_lbf": thrusts, "distances_ft": list(NPD_DISTANCES_FT),
            "sel_db": [sel[p] for p in thrusts], "lamax_db": [lmax[p] for p in thrusts]}


def airborne_steps(t: ANPType) -> list[ApproachStep]:
    """The DEFAULT approach steps flown in the air (before Land), with a start CAS."""
    out = []
    for s in t.steps:
        if s.step_type == "Land":
            break
        if s.step_type in AIRBORNE_STEPS and s.start_cas_kt is not None:
            out.append(s)
    return out


def approach_speed_at(t: ANPType, h_ft: float) -> float:
    """CAS (kt) of the DEFAULT approach where it passes altitude ``h_ft``.

    The profile points are the airborne steps' (start altitude, start CAS); CAS is linear in
    altitude between two points of a descent (linear in distance on a constant descent angle,
    Doc 29 appendix B-10); the last step's CAS holds down to the runway. Where a level step sits
    exactly at ``h_ft`` the speed at its end (the slower) is taken.
    """
    pts = []
    alt = None
    for s in airborne_steps(t):
        alt = s.start_altitude_ft if s.start_altitude_ft is not None else alt
        pts.append((alt, s.start_cas_kt))
    if pts[0][0] is not None and h_ft >= pts[0][0]:
        return float(pts[0][1])
    for (a1, v1), (a2, v2) in zip(pts, pts[1:]):
        if a1 is None or a2 is None:
            continue
        if a1 >= h_ft > a2:
            return float(v1 + (h_ft - a1) / (a2 - a1) * (v2 - v1))
        if a1 == a2 == h_ft:
            continue
    return float(pts[-1][1])


@dataclass(frozen=True)
class Configuration:
    """One flap configuration of the schedule (knots; drag as C_D = cd[0] C_L^2 + cd[1] C_L + cd[2])."""

    name: str
    flap_id: str | None      # ANP flap id; None for an openap clean polar
    v_max_kt: float
    v_min_kt: float
    cd: tuple[float, float, float]
    cl_max: float
    drag_source: str         # "ANP R" or "openap clean polar"
    lift_limit_source: str   # "ANP D" or "default approach steps"


def step_groups(t: ANPType) -> list[tuple[str, float, float]]:
    """Speed ranges of the airborne steps: (flap id or "", top CAS, lowest CAS of the range).

    A new range starts where the flap id changes, or, for steps without a flap id, where the
    start CAS drops (each such drop is a flap extension of the default procedure). The lowest CAS
    of a range is the start CAS of the next range (the speed at which the next flap is selected);
    for the last range it is the last airborne step's start CAS.
    """
    groups: list[list] = []
    prev = None
    for s in airborne_steps(t):
        new = prev is None or s.flap_id != prev.flap_id or (
            not s.flap_id and s.start_cas_kt < prev.start_cas_kt)
        if new:
            groups.append([s.flap_id, s.start_cas_kt])
        prev = s
    out = []
    for i, (fid, top) in enumerate(groups):
        low = groups[i + 1][1] if i + 1 < len(groups) else airborne_steps(t)[-1].start_cas_kt
        out.append((fid, float(top), float(low)))
    return out


def assign_flaps(t: ANPType, groups) -> list[str | None]:
    """A flap id for every speed range; None where only an openap clean polar can fill it.

    Ranges with a flap id keep it. A run of ranges without one between two named ranges (or
    before the first) takes the type's unused approach flap settings whose R lies between the
    neighbours' R, in increasing R, slowest range last (flaps extend as the speed drops and R
    grows with the flap; with more settings than ranges, the highest-R ones); when there are
    fewer settings than ranges, the faster ranges of the
    run keep the previous named setting, or, at the start of the schedule, the openap clean
    polar (None).
    """
    named = [g[0] for g in groups]
    used = {f for f in named if f}
    for f in used:
        if f not in t.flaps:
            raise InputError(f"aircraft.anp_id: {t.acft_id!r}: approach step flap {f!r} has no "
                             f"drag/lift ratio R in the {ANP_SOURCE}")
    out: list[str | None] = list(f or None for f in named)
    i = 0
    while i < len(out):
        if out[i] is not None:
            i += 1
            continue
        j = i
        while j < len(out) and out[j] is None:
            j += 1
        r_lo = t.flaps[out[i - 1]].r if i > 0 else -math.inf
        r_hi = t.flaps[out[j]].r if j < len(out) else math.inf
        cand = sorted((fs for fid, fs in t.flaps.items() if fid not in used and r_lo < fs.r < r_hi),
                      key=lambda fs: fs.r)
        run = j - i
        take = cand[-run:] if len(cand) >= run else cand
        for k, fs in enumerate(take):
            out[j - len(take) + k] = fs.flap_id
            used.add(fs.flap_id)
        for k in range(i, j - len(take)):
            out[k] = out[i - 1] if i > 0 else None
        i = j
    return out


def openap_entry(acft_id: str) -> dict | None:
    """The row of ``openap_map.csv`` for an ANP type (openap_type, openap_engine, note), or None."""
    path = ANP_DIR / "openap_map.csv"
    with path.open(newline="", encoding="ascii") as fh:
        for r in csv.DictReader(fh):
            if r["ACFT_ID"] == acft_id:
                return r
    return None


def wing_area(ac, acft_id: str, openap_type: str | None) -> tuple[float, str]:
    """(wing area m^2, where it came from): ``aircraft.wing_area_m2``, else openap's of the type.

    Raises:
        InputError: neither gives one.
    """
    if ac.wing_area_m2 is not None:
        return float(ac.wing_area_m2), "aircraft.wing_area_m2"
    if openap_type is not None:
        return fuel_mod.openap_wing_area_m2(openap_type), f"openap {openap_type}"
    raise InputError(f"aircraft.wing_area_m2: the ANP has no wing area and {acft_id!r} has no "
                     "openap type (set aircraft.wing_area_m2 or aircraft.openap_type)")


def openap_names(ac, acft_id: str) -> tuple[str | None, str | None]:
    """(openap type, engine) of an ANP type: the settings, else ``openap_map.csv``'s."""
    entry = openap_entry(acft_id)
    op_type = ac.openap_type or (entry["openap_type"] if entry else None)
    op_engine = ac.openap_engine or (entry["openap_engine"] if entry and not ac.openap_type else None)
    return op_type, op_engine


@dataclass(frozen=True)
class ANPAircraft:
    """An ANP type resolved into the model's numbers (knots, lbf, kg; see :func:`resolve`)."""

    anp: ANPType
    name: str
    mass_kg: float
    wing_area_m2: float
    configurations: tuple[Configuration, ...]
    thrust_max_coeffs: tuple[float, ...]       # E, F, Ga, Gb, H
    thrust_idle_coeffs: tuple[float, ...] | None
    idle_thrust_per_engine_lbf: float          # used when thrust_idle_coeffs is None
    npd: dict                                  # npd_tables(npd_id, "A")
    final_v_kt: float
    openap_type: str | None
    openap_engine: str | None
    sources: dict                              # what came from where, for result.json


def _cl_max(v_kt: float, mass_kg: float, wing_area_m2: float, rho0: float, g: float,
            margin: float, kt_to_ms: float) -> float:
    """C_L,max such that ``v_kt`` is ``margin`` times the stall speed at ``mass_kg``:
    C_L,max = margin^2 2 m g / (rho0 S V^2) (docs/ANP_MODEL.md section 3)."""
    v = v_kt * kt_to_ms
    return margin**2 * 2.0 * mass_kg * g / (rho0 * wing_area_m2 * v * v)


def resolve(ac, v_initial_kt: float, h_final_ft: float, v_final_kt: float | None, rho0: float,
            g: float, kt_to_ms: float, *, temperature_sl_c: float,
            temperature_lapse_c_per_ft: float) -> ANPAircraft:
    """Build an ANP type's configurations, limits, NPD and speeds from ``aircraft=anp`` settings.

    Args:
        ac: :class:`jaxarrival.model.anp_kind.ANPAircraftCfg`.
        v_initial_kt, h_final_ft: the scenario's initial speed and final altitude.
        v_final_kt: the scenario's final speed (None: the type's approach speed at h_final_ft).
        rho0, g: sea-level density and gravity of the atmosphere config.
        temperature_sl_c, temperature_lapse_c_per_ft: its ISA temperature (eq. B-1's T), for
            the idle of a type without an idle rating.

    Raises:
        InputError: one line naming the setting (unknown type, propeller, no steps, a rating
            or drag that neither ANP nor openap gives, a wing area nobody gives).
    """
    t = load_type(ac.anp_id)
    op_type, op_engine = openap_names(ac, t.acft_id)
    sources: dict = {"anp": ANP_SOURCE, "anp_id": t.acft_id, "npd_id": t.npd_id,
                     "openap_type": op_type, "openap_engine": op_engine}

    mlw_kg = t.max_landing_weight_lb * LB_TO_KG
    mass = float(ac.mass_kg) if ac.mass_kg is not None else ac.mass_fraction_of_mlw * mlw_kg
    sources["mass"] = ("aircraft.mass_kg" if ac.mass_kg is not None
                       else f"{ac.mass_fraction_of_mlw:g} x ANP max landing weight")
    area, sources["wing_area"] = wing_area(ac, t.acft_id, op_type)

    groups = step_groups(t)
    flaps = assign_flaps(t, groups)
    merged: list[list] = []  # [flap id or None, top, low]
    for (_, top, low), fid in zip(groups, flaps):
        if merged and merged[-1][0] == fid:
            merged[-1][2] = low
        else:
            merged.append([fid, top, low])
    steps_mass = ac.steps_weight_fraction_of_mlw * mlw_kg
    confs = []
    for i, (fid, top, low) in enumerate(merged):
        if fid is None:
            if op_type is None:
                raise InputError(f"aircraft.anp_id: {t.acft_id!r}: the default approach flies "
                                 f"{top:g}-{low:g} kt without a flap setting and the type has no "
                                 "openap drag polar to fill it (set aircraft.openap_type)")
            cd0, k = fuel_mod.openap_clean_polar(op_type)
            cd, name, drag_src = (k, 0.0, cd0), "clean (openap polar)", f"openap {op_type} clean polar"
        else:
            fs = t.flaps[fid]
            cd, name, drag_src = (0.0, fs.r, 0.0), f"flaps {fid}", "ANP R"
        fs = t.flaps.get(fid) if fid else None
        if fs is not None and fs.d_kt_per_sqrt_lb is not None:
            # V_ref = D sqrt(W) = margin V_stall at any weight W: C_L,max does not depend on W
            v_ref = fs.d_kt_per_sqrt_lb * math.sqrt(mass / LB_TO_KG)
            cl_max = _cl_max(v_ref, mass, area, rho0, g, ac.stall_margin, kt_to_ms)
            lift_src = "ANP D"
        else:
            cl_max = _cl_max(low, steps_mass, area, rho0, g, ac.stall_margin, kt_to_ms)
            lift_src = "default approach steps"
        confs.append(Configuration(name=name, flap_id=fid, v_max_kt=top, v_min_kt=low, cd=cd,
                                   cl_max=cl_max, drag_source=drag_src, lift_limit_source=lift_src))
    if v_final_kt is None:
        v_final_kt = approach_speed_at(t, h_final_ft)
        sources["final_speed"] = f"ANP default approach CAS at {h_final_ft:g} ft"
    else:
        sources["final_speed"] = "scenario.final.v_kt"
    if v_final_kt >= v_initial_kt:
        raise InputError(f"scenario.final.v_kt: {t.acft_id!r} would end at {v_final_kt:.1f} kt, not "
                         f"below scenario.initial.v_kt = {v_initial_kt}")
    confs[0] = _replace(confs[0], v_max_kt=max(confs[0].v_max_kt, v_initial_kt))
    confs[-1] = _replace(confs[-1], v_min_kt=min(confs[-1].v_min_kt, v_final_kt))
    if ac.max_thrust_rating not in t.ratings:
        raise InputError(f"aircraft.max_thrust_rating: {t.acft_id!r} has no {ac.max_thrust_rating!r} "
                         f"rating (it has: {', '.join(sorted(t.ratings)) or 'none'})")
    idle, idle_sources = idle_thrust(ac, t, temperature_sl_c, temperature_lapse_c_per_ft)
    sources.update(idle_sources)
    sources["max_thrust"] = f"ANP {ac.max_thrust_rating}"
    return ANPAircraft(
        anp=t, name=ac.name or f"{t.description} (ANP {t.acft_id})", mass_kg=mass,
        wing_area_m2=area, configurations=tuple(confs),
        thrust_max_coeffs=t.ratings[ac.max_thrust_rating], thrust_idle_coeffs=idle,
        idle_thrust_per_engine_lbf=float(ac.idle_thrust_per_engine_lbf),
        npd=npd_tables(t.npd_id, "A"), final_v_kt=float(v_final_kt),
        openap_type=op_type, openap_engine=op_engine, sources=sources)


def idle_thrust(ac, t, temperature_sl_c: float, temperature_lapse_c_per_ft: float):
    """The idle rating of an ANP jet under the ``aircraft=anp`` settings (docs/ANP_MODEL.md
    section 4): its own ``idle_thrust_rating``, else the fleet's (``idle_without_rating=fleet``),
    else None (the constant ``idle_thrust_per_engine_lbf``).

    Args:
        t: anything with ``acft_id`` and ``ratings`` (an :class:`ANPType`, a departure's type).

    Returns:
        ((E, F, Ga, Gb, H) or None, {"idle_thrust": where it came from, ...} for result.json).
    """
    sources: dict = {}
    idle = t.ratings.get(ac.idle_thrust_rating)
    if idle is not None:
        sources["idle_thrust"] = f"ANP {ac.idle_thrust_rating}"
    elif ac.idle_without_rating == "fleet":
        idle, fit = fleet_idle_coefficients(t, ac.idle_thrust_rating, ac.idle_reference_rating,
                                            ac.idle_fit_speed_kt, ac.idle_fit_altitude_ft,
                                            temperature_sl_c, temperature_lapse_c_per_ft)
        sources["idle_thrust"] = (
            f"no ANP {ac.idle_thrust_rating}: the median {ac.idle_thrust_rating}/"
            f"{ac.idle_reference_rating} ratio of the {fit['reference_types']} ANP jets with both "
            f"({fit['ratio_range'][0]:.3f}-{fit['ratio_range'][1]:.3f} over the envelope) times this "
            f"type's {ac.idle_reference_rating}, fitted to eq. B-1 (rms {fit['rms_lbf']:.0f} lbf)")
        sources["idle_thrust_coefficients"] = list(idle)
    else:
        sources["idle_thrust"] = (f"aircraft.idle_thrust_per_engine_lbf "
                                  f"({ac.idle_thrust_per_engine_lbf:g} lbf; no ANP idle rating)")
    return idle, sources


@functools.lru_cache(maxsize=None)
def jet_ratings() -> dict:
    """Every jet's Doc 29 thrust ratings from the shipped ``Jet_engine_coefficients`` table:
    {ACFT_ID: {rating: (E, F, Ga, Gb, H)}} in the table's units (empty cells are 0)."""
    out: dict = {}
    for r in read_table("Jet_engine_coefficients"):
        out.setdefault(r["ACFT_ID"], {})[r["Thrust Rating"].strip()] = tuple(
            _float(r[k]) or 0.0 for k in ("E", "F", "Ga", "Gb", "H"))
    return out


def fleet_idle_coefficients(t: ANPType, idle_rating: str, reference_rating: str,
                            speed_kt, altitude_ft, temperature_sl_c: float,
                            temperature_lapse_c_per_ft: float) -> tuple[tuple[float, ...], dict]:
    """Idle coefficients for a jet without an idle rating, from the ANP jets that have one.

    Over a grid of the approach envelope (``speed_kt`` and ``altitude_ft`` ranges, 10 kt and
    500 ft steps) each reference jet (every ANP jet with both ``idle_rating`` and
    ``reference_rating``) gives the ratio r_k(V, h) of its idle to its reference corrected net
    thrust; the idle of type ``t`` is the fleet median, r(V, h) = median_k r_k, times its own
    reference rating, fitted by least squares to eq. B-1's form (E, F, Ga, Gb; H = 0, since ISA
    T is linear in h). The ratios are formed in the ISA of the atmosphere config,
    T = temperature_sl_c - temperature_lapse_c_per_ft h (deg C, h in ft). docs/ANP_MODEL.md
    section 4.

    Returns:
        ((E, F, Ga, Gb, 0.0) in lbf, {"reference_types": n, "rms_lbf": fit residual,
        "ratio_range": (min, max) of r over the grid}).

    Raises:
        InputError: the type has no ``reference_rating`` or no reference jet exists.
    """
    if reference_rating not in t.ratings:
        raise InputError(f"aircraft.idle_reference_rating: {t.acft_id!r} has no {reference_rating!r} "
                         f"rating to scale the fleet's idle from (it has: {', '.join(sorted(t.ratings))})")
    refs = [(d[idle_rating], d[reference_rating]) for d in jet_ratings().values()
            if idle_rating in d and reference_rating in d]
    if not refs:
        raise InputError(f"aircraft.idle_thrust_rating: no ANP jet has both {idle_rating!r} and "
                         f"{reference_rating!r} ratings to derive an idle from")
    v = np.arange(speed_kt[0], speed_kt[1] + 1e-9, 10.0)
    h = np.arange(altitude_ft[0], altitude_ft[1] + 1e-9, 500.0)
    vv, hh = (a.ravel() for a in np.meshgrid(v, h))
    t_c = temperature_sl_c - temperature_lapse_c_per_ft * hh

    def b1(c):
        return rating_corrected_lbf(c, vv, hh, t_c)

    ratio = np.median([b1(i) / b1(m) for i, m in refs], axis=0)
    target = ratio * b1(t.ratings[reference_rating])
    a = np.stack([np.ones_like(vv), vv, hh, hh * hh], axis=1)
    coef, *_ = np.linalg.lstsq(a, target, rcond=None)
    rms = float(np.sqrt(np.mean((a @ coef - target) ** 2)))
    return (tuple(float(c) for c in coef) + (0.0,),
            {"reference_types": len(refs), "rms_lbf": rms,
             "ratio_range": (float(ratio.min()), float(ratio.max()))})


def _replace(c: Configuration, **kw) -> Configuration:
    return dataclasses.replace(c, **kw)
