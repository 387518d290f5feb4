"""Night metrics of a set of noise events at every observer (docs/traffic.md section 3).

An *event* is one movement: its outdoor SEL and L_max at each observer (Doc 29, the same
model as one flight). A night's events are ``(E, N)`` arrays of levels with a count per event
(the movements that fly the same route and type are one event counted ``n`` times). Every
function is pure ``jax.numpy``, so that the float32 search fuses it into the night's evaluation
and the float64 report computes the same formula.

- **Expected awakenings** (:func:`awakenings_per_observer`): the single-event dose-response of
  ``dose_response`` (FICAN 1997 by default, ANSI/ASA S12.9-2008 part 6 on request) at the indoor
  SEL, summed over events: sum_e n_e sum_i R_i P(SEL_e,i - D_in) / 100.
- **L_night** (:func:`l_night_db`): the equivalent continuous A-weighted level of the night
  period T (Directive 2002/49/EC annex I; 8 h, 23:00-07:00, by default):
  L_night = 10 log10( (1/T) sum_e n_e 10^(SEL_e/10) ), T in seconds (SEL is referred to 1 s).
- **People highly sleep disturbed** (:func:`hsd_percent`): the exposure-response relation for
  aircraft noise of Commission Directive (EU) 2020/367 (annex III of Directive 2002/49/EC), after
  the WHO 2018 guidelines' review: %HSD = 19.4312 - 0.9336 L_night + 0.0126 L_night^2, applied
  where L_night >= 40 dB (the lower end of the studies' exposure range and the WHO guideline
  value; 0 below; our choice, ``night.hsd.lower_db``), times the residents.
- **Number above** (:func:`number_above`): N60, N70: the events whose L_max exceeds the
  threshold (outdoor, dB(A)), as many airports publish them (Australian Department of
  Infrastructure's "N-above" contours).
- **Awakened at least once** (:func:`awakened_at_least_once`): ANSI/ASA S12.9-2008 part 6:
  1 - prod_e (1 - p_e)^n_e with p_e the standard's logistic at the indoor SEL. ASA withdrew the
  standard in 2018: reported for comparison only, never the objective.
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import jax.numpy as jnp

from jaxarrival.model.cost import DOSE_RESPONSE_CURVES, CostOptions, DoseResponse


class HSDRelation(NamedTuple):
    """%HSD = a + b L_night + c L_night^2 where L_night >= lower_db, else 0 (conf/night)."""

    a: float = 19.4312
    b: float = -0.9336
    c: float = 0.0126
    lower_db: float = 40.0


class NightParams(NamedTuple):
    """The numbers of the night metrics (conf/night/default.yaml)."""

    period_s: float = 8 * 3600.0                      # T of L_night
    hsd: HSDRelation = HSDRelation()
    n_above_db: tuple = (60.0, 70.0)                  # N-above thresholds, outdoor L_max


def exposure(sel_db: jnp.ndarray, counts: jnp.ndarray) -> jnp.ndarray:
    """The night's sound exposure at each observer, as sum_e n_e 10^(SEL_e/10) (1 s reference).

    Args:
        sel_db: (E, N) outdoor SEL of each event at each observer, dB(A); -inf: no sound.
        counts: (E,) movements of each event.

    Returns:
        (N,) the sum (dimensionless energy; 10 log10 of it is the night's SEL).
    """
    return jnp.sum(counts[:, None] * jnp.power(10.0, sel_db / 10.0), axis=0)


def l_night_db(energy: jnp.ndarray, period_s) -> jnp.ndarray:
    """L_night (dB(A)) of a night's exposure (:func:`exposure`, (N,)) over ``period_s`` seconds;
    -inf where there is none."""
    safe = jnp.where(energy > 0, energy, 1.0)
    return jnp.where(energy > 0, 10.0 * jnp.log10(safe / period_s), -jnp.inf)


def hsd_percent(l_night: jnp.ndarray, rel: HSDRelation) -> jnp.ndarray:
    """Percent highly sleep disturbed at L_night (any shape), Directive (EU) 2020/367 annex III:
    a + b L + c L^2 for L >= rel.lower_db, else 0."""
    safe = jnp.where(l_night >= rel.lower_db, l_night, rel.lower_db)
    p = rel.a + rel.b * safe + rel.c * safe * safe
    return jnp.where(l_night >= rel.lower_db, jnp.clip(p, 0.0, 100.0), 0.0)


def highly_sleep_disturbed(energy: jnp.ndarray, residents: jnp.ndarray, params: NightParams) -> jnp.ndarray:
    """People highly sleep disturbed: sum_i R_i %HSD(L_night,i) / 100 (a scalar)."""
    return jnp.sum(residents * hsd_percent(l_night_db(energy, params.period_s), params.hsd)) / 100.0


def awakenings_per_observer(sel_db: jnp.ndarray, counts: jnp.ndarray, residents: jnp.ndarray,
                            dose: DoseResponse, options: CostOptions) -> jnp.ndarray:
    """(N,) expected awakenings of the night at each observer: R_i sum_e n_e P(SEL_e,i - D_in)/100,
    the single-event dose-response of ``options.dose_response`` (jaxarrival.model.cost). Their
    sum is the night's expected awakenings, sum_e n_e awakenings(SEL_e)."""
    curve = DOSE_RESPONSE_CURVES[options.dose_response]
    p = curve(sel_db - options.indoor_reduction_db, dose)
    return residents * jnp.sum(counts[:, None] * p, axis=0) / 100.0


def number_above(lmax_db: jnp.ndarray, counts: jnp.ndarray, threshold_db: float) -> jnp.ndarray:
    """(N,) events with L_max above ``threshold_db`` at each observer (lmax_db (E, N), counts (E,))."""
    return jnp.sum(counts[:, None] * (lmax_db > threshold_db), axis=0)


def ansi_probability(sel_db: jnp.ndarray, dose: DoseResponse, options: CostOptions) -> jnp.ndarray:
    """ANSI/ASA S12.9-2008 part 6 probability that one event wakes a sleeper: 1/(1 + e^-z),
    z = intercept + slope SEL_in (any shape; the coefficients of ``dose_response``)."""
    z = dose.ansi_intercept + dose.ansi_slope_per_db * (sel_db - options.indoor_reduction_db)
    return 1.0 / (1.0 + jnp.exp(-z))


def awakened_at_least_once(sel_db: jnp.ndarray, counts: jnp.ndarray, dose: DoseResponse,
                           options: CostOptions) -> jnp.ndarray:
    """(N,) probability of being woken at least once in the night (ANSI S12.9-2008 part 6,
    withdrawn in 2018; for comparison only): 1 - prod_e (1 - p_e)^n_e."""
    p = ansi_probability(sel_db, dose, options)
    log_stay = jnp.sum(counts[:, None] * jnp.log1p(-jnp.minimum(p, 1.0 - 1e-12)), axis=0)
    return 1.0 - jnp.exp(log_stay)


# --- what a traffic run may minimise (objective) ------------------------------------------------

class NightObjective(NamedTuple):
    """One night objective: its value inside the fused night evaluation and from a float64 report.

    ``fused(energy (N,), woken (), residents (N,), params, tie_break) -> ()``: energy is the night's
    exposure (:func:`exposure`, the fixed rest of the night included), woken its expected
    awakenings; ``of_report(report, tie_break) -> float`` reads a
    :class:`jaxarrival.traffic.night.NightReport`.
    """

    name: str
    fused: Callable
    of_report: Callable
    description: str = ""
    adds_awakenings: bool = False  # the value is g(energy) + c x woken: a fixed rest's awakenings
                                   # are a constant, left out of a later round's search values


NIGHT_OBJECTIVES: dict[str, NightObjective] = {}
"""The night objectives by name (the ``objective`` setting); :func:`register_night_objective` adds one."""


def register_night_objective(objective: NightObjective) -> NightObjective:
    """Register (or replace) a night objective: the config checks and the night's evaluator find
    it by name (from a module of its own, a notebook or a test)."""
    NIGHT_OBJECTIVES[objective.name] = objective
    return objective


register_night_objective(NightObjective(
    "hsd",
    lambda energy, woken, residents, params, tie: highly_sleep_disturbed(energy, residents, params)
    + tie * woken,
    lambda rep, tie: rep.hsd + tie * rep.awakenings,
    "people highly sleep disturbed (+ night.hsd_tie_break x expected awakenings)", adds_awakenings=True))
register_night_objective(NightObjective(
    "awakenings", lambda energy, woken, residents, params, tie: woken,
    lambda rep, tie: rep.awakenings, "expected awakenings, summed over events", adds_awakenings=True))
