"""ECAC Doc 29 vol. 2 appendix B: a departure's flight profile from its procedural steps.

The take-off ground roll and the procedural-step method of the ANP default departure profiles
(``DEFAULT``, ``ICAO_A``, ``ICAO_B``), in Doc 29's units (ft, kt, lbf, lb), in float64 NumPy at
build time. docs/departures.md writes the model up; the symbols are Doc 29's:

- W take-off weight (lb), N engines, delta = p/p0, theta = T/T0 (T0 = 288.15 K), sigma =
  delta/theta, all of the ISA at the aeroplane's altitude above mean sea level;
- F_n/delta corrected net thrust per engine of a rating (eq. B-1, E + F V_C + Ga h + Gb h^2 + H T);
- B, C, R the departure flap's ground-roll coefficient, take-off speed coefficient and
  drag/lift ratio.

Steps (each profile segment starts where the previous one ends):

- **Takeoff**: the lift-off calibrated airspeed V_C = C sqrt(W); the ground roll into an 8 kt
  headwind s_TO8 = B theta (W/delta)^2 / (N F_n/delta), with F_n/delta at V_C / sqrt(2) (the
  energy-average speed of a roll at constant acceleration), corrected to the headwind w as
  s_TO = s_TO8 (V_C - w)^2 / (V_C - 8)^2.
- **Climb** to an altitude at constant V_C: sin(gamma) = K (N F_n/delta / (W/delta) - R), K = 1.01
  (V_C <= 200 kt) or 0.95, with the segment means of F_n/delta and W/delta; ground distance
  (h2 - h1) / tan(gamma), corrected from the 8 kt reference headwind to w by the factor
  (V_T - w) / (V_T - 8) (mean true airspeed).
- **Accelerate** to V_C2 at an average rate of climb ROC (ft/min): the climb gradient G =
  ROC / (60 k V_T), the level-flight acceleration a_max = g (N F_n/delta / (W/delta) - R), the
  still-air distance k^2 (V_T2^2 - V_T1^2) / (2 (a_max - G g)) (k = 1.688 ft/s per kt) and the end
  altitude h2 = h1 + distance G, iterated on h2 until it moves less than 1 ft (Doc 29 eqs. B-17,
  B-18, whose 0.95 is the 8 kt headwind at 160 kt; here the exact (V_T - w) / V_T). With an
  "Accel Percentage" P the climb takes what the acceleration leaves: G = (1 - P/100)
  (N F_n/delta / (W/delta) - R).

A thrust rating change between steps (the cutback from MaxTakeoff to MaxClimb) is a step in
thrust at the point between them. Weight stays W throughout (Doc 29).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from jaxarrival.errors import InputError
from jaxarrival.model.aircraft import rating_corrected_lbf
from jaxarrival.units import FT_TO_M

KT_TO_FT_S = 1.688  # Doc 29 appendix B's k: knots to ft/s
G_FT_S2 = 32.17     # gravitational acceleration, ft/s^2 (Doc 29 appendix B)
REFERENCE_HEADWIND_KT = 8.0  # the headwind the ANP coefficients B and K refer to


@dataclass(frozen=True)
class Air:
    """The ISA of Doc 29 appendix B at one airport (atmosphere config, aerodrome elevation)."""

    pressure_lapse_per_ft: float
    pressure_exponent: float
    temperature_sl_c: float
    temperature_lapse_c_per_ft: float
    elevation_ft: float = 0.0

    def temperature_c(self, h_ft):
        return self.temperature_sl_c - self.temperature_lapse_c_per_ft * (h_ft + self.elevation_ft)

    def delta(self, h_ft):
        """p / p0 at h_ft above the field."""
        return (1.0 - self.pressure_lapse_per_ft * (h_ft + self.elevation_ft)) ** self.pressure_exponent

    def theta(self, h_ft):
        return (self.temperature_c(h_ft) + 273.15) / 288.15

    def sigma(self, h_ft):
        return self.delta(h_ft) / self.theta(h_ft)

    @classmethod
    def of(cls, atmosphere) -> "Air":
        """The ISA of a model's atmosphere (:class:`jaxarrival.model.dynamics.Atmosphere`, its
        aerodrome elevation included)."""
        at = atmosphere
        return cls(float(at.pressure_lapse_per_ft), float(at.pressure_exponent), float(at.temperature_sl_c),
                   float(at.temperature_lapse_c_per_ft), float(at.elevation_m) / FT_TO_M)

    def tas_kt(self, cas_kt, h_ft):
        """True airspeed of a calibrated airspeed at h_ft above the field, V_T = V_C / sqrt(sigma)."""
        return cas_kt / math.sqrt(self.sigma(h_ft))


@dataclass(frozen=True)
class ProfileSegment:
    """One segment of a departure profile between two points (ft from brake release, ft above
    the field, CAS kt, corrected net thrust per engine lbf at each end)."""

    step: int
    step_type: str       # Takeoff (the ground roll), Climb, Accelerate
    rating: str
    flap_id: str
    s1_ft: float
    s2_ft: float
    h1_ft: float
    h2_ft: float
    v1_kt: float
    v2_kt: float
    thrust1_lbf: float
    thrust2_lbf: float


def _thrust(ratings: dict, rating: str, v_kt: float, h_ft: float, air: Air) -> float:
    return float(rating_corrected_lbf(ratings[rating], v_kt, h_ft + air.elevation_ft,
                                      air.temperature_c(h_ft)))


def takeoff_roll(weight_lb: float, engines: int, b: float, c: float, rating_coeffs, air: Air,
                 headwind_kt: float = 0.0) -> tuple[float, float, float]:
    """The take-off ground roll: (length ft, lift-off CAS kt, F_n/delta per engine lbf used).

    Args:
        weight_lb: W; engines: N; b, c: the take-off flap's B (ft/lbf) and C (kt/sqrt(lbf)).
        rating_coeffs: (E, F, Ga, Gb, H) of the take-off rating (eq. B-1).
        headwind_kt: w (0: still air, the airborne model's).

    Raises:
        InputError: a thrust that cannot roll (F_n/delta <= 0) or a headwind at the lift-off speed.
    """
    v_c = c * math.sqrt(weight_lb)
    thrust = float(rating_corrected_lbf(rating_coeffs, v_c / math.sqrt(2.0), air.elevation_ft,
                                        air.temperature_c(0.0)))
    if not thrust > 0:
        raise InputError(f"operation: the take-off rating gives no thrust ({thrust:.0f} lbf) at lift-off")
    if not headwind_kt < v_c:
        raise InputError(f"operation.headwind_kt: {headwind_kt} is not below the lift-off speed {v_c:.1f} kt")
    w_delta = weight_lb / air.delta(0.0)
    s8 = b * air.theta(0.0) * w_delta**2 / (engines * thrust)
    return s8 * (v_c - headwind_kt) ** 2 / (v_c - REFERENCE_HEADWIND_KT) ** 2, v_c, thrust


def fly_departure(steps, flaps: dict, ratings: dict, weight_lb: float, engines: int, air: Air,
                  headwind_kt: float = 0.0, where: str = "departure") -> tuple[ProfileSegment, ...]:
    """Fly a departure profile's procedural steps: its segments, the ground roll first.

    Args:
        steps: :class:`jaxarrival.model.anp_departure.DepartureStep` in order, Takeoff first.
        flaps: flap id -> DepartureFlap (B, C, R); ratings: rating -> (E, F, Ga, Gb, H).
        weight_lb, engines: W and N.
        where: names the profile in error messages.

    Raises:
        InputError: a step the aeroplane cannot fly (no climb gradient, an acceleration below
            0.02 g, an altitude below the current one), naming the step.
    """
    take = steps[0]
    fl = flaps[take.flap_id]
    s_to, v_c, _ = takeoff_roll(weight_lb, engines, fl.b_ft_per_lbf, fl.c_kt_per_sqrt_lbf,
                                ratings[take.rating], air, headwind_kt)
    segs = [ProfileSegment(take.number, "Takeoff", take.rating, take.flap_id, 0.0, s_to, 0.0, 0.0,
                           0.0, v_c, _thrust(ratings, take.rating, 0.0, 0.0, air),
                           _thrust(ratings, take.rating, v_c, 0.0, air))]
    s, h, v = s_to, 0.0, v_c
    for st in steps[1:]:
        r = flaps[st.flap_id].r
        label = f"{where} step {st.number} ({st.step_type})"

        def excess(v1, h1, v2, h2):  # N F_n/delta / (W/delta) - R over the segment (means)
            f = 0.5 * (_thrust(ratings, st.rating, v1, h1, air) + _thrust(ratings, st.rating, v2, h2, air))
            w_delta = 0.5 * (weight_lb / air.delta(h1) + weight_lb / air.delta(h2))
            return engines * f / w_delta - r

        if st.step_type == "Climb":
            h2 = float(st.end_altitude_ft)
            if h2 < h:
                raise InputError(f"{label}: climbs to {h2:g} ft, below the {h:.0f} ft reached")
            if h2 == h:
                continue
            k = 1.01 if v <= 200.0 else 0.95
            sin_g = k * excess(v, h, v, h2)
            if not 0.0 < sin_g < 1.0:
                raise InputError(f"{label}: the aeroplane cannot climb (sin gamma = {sin_g:.4f})")
            vt = 0.5 * (air.tas_kt(v, h) + air.tas_kt(v, h2))
            ds = (h2 - h) / math.tan(math.asin(sin_g))
            ds *= (vt - headwind_kt) / (vt - REFERENCE_HEADWIND_KT)
            v2 = v
        else:  # Accelerate
            v2 = float(st.end_cas_kt)
            if v2 <= v:
                raise InputError(f"{label}: accelerates to {v2:g} kt, not above the {v:.1f} kt flown")
            h2 = h + 250.0
            for _ in range(100):
                vt1, vt2 = air.tas_kt(v, h), air.tas_kt(v2, h2)
                vt = 0.5 * (vt1 + vt2)
                e = excess(v, h, v2, h2)
                a_max = G_FT_S2 * e
                if st.accel_percent is not None:
                    grad = (1.0 - st.accel_percent / 100.0) * e
                else:
                    grad = float(st.rate_of_climb_fpm) / (60.0 * KT_TO_FT_S * vt)
                if a_max - grad * G_FT_S2 < 0.02 * G_FT_S2:
                    raise InputError(f"{label}: the acceleration to {v2:g} kt is below 0.02 g "
                                     "(Doc 29: too small to reach the speed)")
                dist = KT_TO_FT_S**2 * (vt2**2 - vt1**2) / (2.0 * (a_max - grad * G_FT_S2))
                h_new = h + dist * grad
                done = abs(h_new - h2) < 1.0
                h2 = h_new
                if done:
                    break
            vt = 0.5 * (air.tas_kt(v, h) + air.tas_kt(v2, h2))
            ds = dist * (vt - headwind_kt) / vt
        segs.append(ProfileSegment(st.number, st.step_type, st.rating, st.flap_id, s, s + ds, h, h2,
                                   v, v2, _thrust(ratings, st.rating, v, h, air),
                                   _thrust(ratings, st.rating, v2, h2, air)))
        s, h, v = s + ds, h2, v2
    return tuple(segs)


def cut_at_altitude(segs, h_end_ft: float, ratings: dict, air: Air) -> tuple[ProfileSegment, ...]:
    """The profile up to ``h_end_ft`` above the field: the segment that crosses it is cut there
    (linearly in distance, as Doc 29 interpolates between profile points).

    Raises:
        InputError: the profile never reaches ``h_end_ft``.
    """
    out = []
    for sg in segs:
        if sg.h2_ft < h_end_ft or sg.step_type == "Takeoff":
            out.append(sg)
            continue
        f = (h_end_ft - sg.h1_ft) / (sg.h2_ft - sg.h1_ft) if sg.h2_ft > sg.h1_ft else 0.0
        v = sg.v1_kt + f * (sg.v2_kt - sg.v1_kt)
        out.append(ProfileSegment(sg.step, sg.step_type, sg.rating, sg.flap_id, sg.s1_ft,
                                  sg.s1_ft + f * (sg.s2_ft - sg.s1_ft), sg.h1_ft, h_end_ft, sg.v1_kt,
                                  v, sg.thrust1_lbf, _thrust(ratings, sg.rating, v, h_end_ft, air)))
        return tuple(out)
    raise InputError(f"scenario.initial: the profile ends at {segs[-1].h2_ft:.0f} ft above the field, "
                     f"below the exit at {h_end_ft:.0f} ft")


def sample(segs, per_segment: int = 16, extra_ft=None):
    """Profile points along the distance, each segment cut into ``per_segment`` pieces, and
    more points at the distances ``extra_ft`` (M,) that fall inside an airborne segment.

    Between its two ends a segment's altitude, CAS and thrust run linearly in distance (Doc 29);
    the ground roll's speed grows as sqrt(distance) (constant acceleration), its pieces of equal
    time. The joint of two segments appears twice, each with its own segment's thrust.

    Returns:
        dict of (M,) float64 arrays: s_ft, h_ft, v_cas_kt, thrust_lbf (corrected, per engine), and
        (M,) int ``segment`` (index into ``segs``).
    """
    cols = {k: [] for k in ("s_ft", "h_ft", "v_cas_kt", "thrust_lbf", "segment")}
    for i, sg in enumerate(segs):
        u = np.linspace(0.0, 1.0, per_segment + 1)
        if sg.step_type == "Takeoff":
            v = sg.v1_kt + u * (sg.v2_kt - sg.v1_kt)  # equal speed steps: equal times
            s = sg.s1_ft + (sg.s2_ft - sg.s1_ft) * (v**2 - sg.v1_kt**2) / (sg.v2_kt**2 - sg.v1_kt**2)
            frac = (v - sg.v1_kt) / (sg.v2_kt - sg.v1_kt)
        else:
            if extra_ft is not None and sg.s2_ft != sg.s1_ft:
                more = (np.asarray(extra_ft, float) - sg.s1_ft) / (sg.s2_ft - sg.s1_ft)
                u = np.unique(np.concatenate([u, more[(more > 0.0) & (more < 1.0)]]))
            s = sg.s1_ft + u * (sg.s2_ft - sg.s1_ft)
            v = sg.v1_kt + u * (sg.v2_kt - sg.v1_kt)
            frac = u
        cols["s_ft"].append(s)
        cols["h_ft"].append(sg.h1_ft + u * (sg.h2_ft - sg.h1_ft))
        cols["v_cas_kt"].append(v)
        cols["thrust_lbf"].append(sg.thrust1_lbf + frac * (sg.thrust2_lbf - sg.thrust1_lbf))
        cols["segment"].append(np.full(u.shape, i))
    return {k: np.concatenate(v) for k, v in cols.items()}
