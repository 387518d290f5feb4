"""The departure side of the ANP database: default departure profiles, weights and flaps.

Reads the shipped EASA/EUROCONTROL ANP 2.3 tables (``jaxarrival/data/anp``) for one jet:

- ``Default_departure_procedural_steps``: the procedural steps of each departure profile
  (``DEFAULT``, ``ICAO_A``, ``ICAO_B``, ...) and stage length (Takeoff, Climb, Accelerate);
- ``Default_weights``: the take-off weight of each stage length;
- ``Aerodynamic_coefficients`` (op type D): per departure flap setting the take-off ground-roll
  coefficient B (ft/lbf), the take-off speed coefficient C (kt/sqrt(lbf)) and the drag/lift
  ratio R;
- the departure (op mode D) NPD rows and the thrust ratings, through :mod:`jaxarrival.model.anp`.

Pure Python at build time, in the tables' units (ft, kt, lb); docs/departures.md gives the model.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

from jaxarrival.errors import InputError
from jaxarrival.model.anp import ANP_SOURCE, jet_ratings, jet_row, npd_tables, read_table

STEP_TYPES = ("Takeoff", "Climb", "Accelerate")
"""The step types of the ANP 2.3 departure tables (every row of the shipped table is one)."""


@dataclass(frozen=True)
class DepartureStep:
    """One procedural step of a departure profile (Default_departure_procedural_steps row)."""

    number: int
    step_type: str                   # Takeoff, Climb or Accelerate
    rating: str                      # MaxTakeoff, MaxClimb, ... (Jet_engine_coefficients)
    flap_id: str
    end_altitude_ft: float | None    # Climb: the altitude it climbs to (above the field)
    rate_of_climb_fpm: float | None  # Accelerate: the average rate of climb
    end_cas_kt: float | None         # Accelerate: the calibrated airspeed it accelerates to
    accel_percent: float | None      # Accelerate: the share of the excess thrust that accelerates


@dataclass(frozen=True)
class DepartureFlap:
    """One departure row of Aerodynamic_coefficients (op type D)."""

    flap_id: str
    b_ft_per_lbf: float | None      # take-off ground roll coefficient B
    c_kt_per_sqrt_lbf: float | None  # take-off (lift-off) calibrated airspeed V_C = C sqrt(W)
    r: float                        # drag / lift


@dataclass(frozen=True)
class DepartureType:
    """What the ANP tables hold about one jet's departures (the tables' units)."""

    acft_id: str
    description: str
    engines: int
    npd_id: str
    profiles: dict      # (profile id, stage length) -> tuple[DepartureStep, ...] in step order
    weights_lb: dict    # stage length ("1".."9", or "M": the maximum weight) -> take-off weight, lb
    flaps: dict         # flap id -> DepartureFlap
    ratings: dict       # rating -> (E, F, Ga, Gb, H)
    max_takeoff_weight_lb: float | None = None  # Aircraft.csv's Max Gross Takeoff Weight (None: not given)

    def profile_ids(self) -> list[str]:
        return sorted({p for p, _ in self.profiles})

    def stages(self, profile: str) -> list[str]:
        return stage_order(s for p, s in self.profiles if p == profile)


def stage_order(stages) -> list[str]:
    """Stage lengths in the tables' order: 1, 2, ... then M (the maximum take-off weight)."""
    return sorted(stages, key=lambda s: (not s.isdigit(), int(s) if s.isdigit() else 0, s))


def stage_text(stages) -> str:
    return ", ".join(stage_order(stages))


def _float(text) -> float | None:
    text = (text or "").strip()
    return float(text) if text else None


@functools.lru_cache(maxsize=None)
def _steps_by_type() -> dict:
    out: dict = {}
    for r in read_table("Default_departure_procedural_steps"):
        key = (r["Profile_ID"].strip(), r["Stage Length"].strip())
        out.setdefault(r["ACFT_ID"].strip(), {}).setdefault(key, []).append(DepartureStep(
            number=int(r["Step Number"]), step_type=r["Step Type"].strip(),
            rating=r["Thrust Rating"].strip(), flap_id=r["Flap_ID"].strip(),
            end_altitude_ft=_float(r["End Point Altitude (ft)"]),
            rate_of_climb_fpm=_float(r["Rate Of Climb (ft/min)"]),
            end_cas_kt=_float(r["End Point CAS (kt)"]),
            accel_percent=_float(r["Accel Percentage (%)"])))
    return {acft: {k: tuple(sorted(v, key=lambda s: s.number)) for k, v in profiles.items()}
            for acft, profiles in out.items()}


def load_departure_type(acft_id: str) -> DepartureType:
    """Read one ANP jet's departure data.

    Raises:
        InputError: an unknown or propeller type (as :func:`jaxarrival.model.anp.load_type`), or
            a type without departure profiles, weights, NPD rows or take-off flap coefficients:
            one line naming it.
    """
    acft = str(acft_id)
    row = jet_row(acft)  # unknown id, propeller type: their own one-line errors
    npd_id = row["NPD_ID"].strip()
    profiles = _steps_by_type().get(acft)
    if not profiles:
        raise InputError(f"aircraft.anp_id: {acft!r} has no default departure profiles in the "
                         f"{ANP_SOURCE} (operation=departure needs them)")
    weights = {r["Stage Length"].strip(): float(r["Weight (lb)"])
               for r in read_table("Default_weights") if r["ACFT_ID"].strip() == acft}
    if not weights:
        raise InputError(f"aircraft.anp_id: {acft!r} has no departure weights (Default_weights) in "
                         f"the {ANP_SOURCE}")
    flaps = {}
    for r in read_table("Aerodynamic_coefficients"):
        if r["ACFT_ID"].strip() == acft and r["Op Type"].strip() == "D" and _float(r["R"]) is not None:
            fid = r["Flap_ID"].strip()
            flaps[fid] = DepartureFlap(fid, _float(r["B"]), _float(r["C"]), float(r["R"]))
    try:
        npd_tables(npd_id, "D")
    except InputError:
        raise InputError(f"aircraft.anp_id: {acft!r} (NPD {npd_id!r}) has no departure SEL and "
                         f"LAmax rows in the {ANP_SOURCE}") from None
    return DepartureType(acft_id=acft, description=row["Description"].strip(),
                         engines=int(row["Number Of Engines"]), npd_id=npd_id, profiles=profiles, weights_lb=weights, flaps=flaps,
                         ratings=dict(jet_ratings().get(acft, {})),
                         max_takeoff_weight_lb=_float(row.get("Max Gross Takeoff Weight (lb)")))


def departure_profile(t: DepartureType, profile: str, stage: str,
                      setting: str = "operation.schedule_profile") -> tuple[DepartureStep, ...]:
    """The steps of one profile and stage length, checked against the tables they refer to.

    Raises:
        InputError: a profile id the type does not have (named as ``setting``), a stage length
            it does not list (``operation.stage_length``), or a step whose flap or rating the
            tables do not give.
    """
    ids = t.profile_ids()
    if profile not in ids:
        raise InputError(f"{setting}: {t.acft_id!r} has no departure profile {profile!r} in "
                         f"the {ANP_SOURCE} (it has: {', '.join(ids)})")
    stages = t.stages(profile)
    if stage not in stages:
        raise InputError(f"operation.stage_length: {t.acft_id!r} profile {profile} has stage lengths "
                         f"{stage_text(stages)} in the {ANP_SOURCE}, got {stage!r}")
    steps = t.profiles[(profile, stage)]
    where = f"{t.acft_id!r} {profile} stage {stage}"
    if not steps or steps[0].step_type != "Takeoff":
        raise InputError(f"aircraft.anp_id: {where} does not start with a Takeoff step")
    for s in steps:
        if s.step_type not in STEP_TYPES:
            raise InputError(f"aircraft.anp_id: {where} step {s.number} has the unknown type "
                             f"{s.step_type!r} (known: {', '.join(STEP_TYPES)})")
        if s.flap_id not in t.flaps:
            raise InputError(f"aircraft.anp_id: {where} step {s.number} flies flap {s.flap_id!r}, "
                             f"which has no departure R in the {ANP_SOURCE}")
        if s.rating not in t.ratings:
            raise InputError(f"aircraft.anp_id: {where} step {s.number} flies {s.rating!r}, which "
                             f"the type's Jet_engine_coefficients do not give")
    take = t.flaps[steps[0].flap_id]
    if take.b_ft_per_lbf is None or take.c_kt_per_sqrt_lbf is None:
        raise InputError(f"aircraft.anp_id: {where}: take-off flap {take.flap_id!r} has no B and C "
                         f"coefficients in the {ANP_SOURCE}")
    return steps


def stage_weight_lb(t: DepartureType, stage: str) -> float:
    """The take-off weight of a stage length (Default_weights), lb.

    Raises:
        InputError: a stage length the type does not list.
    """
    if stage not in t.weights_lb:
        raise InputError(f"operation.stage_length: {t.acft_id!r} has stage lengths "
                         f"{stage_text(t.weights_lb)} in the {ANP_SOURCE} Default_weights, got {stage!r}")
    return t.weights_lb[stage]
