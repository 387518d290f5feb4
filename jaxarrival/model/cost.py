"""Sleep disturbance: dose-response curves and the number of awakenings (docs/model.md section 9)."""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import jax
import jax.numpy as jnp


class DoseResponse(NamedTuple):
    """Coefficients of both curves (conf/dose_response); ``kind`` picks one (static)."""

    fican_coeff: float = 0.0087
    fican_threshold_db: float = 30.0
    fican_exponent: float = 1.79
    fican_cap_percent: float = 100.0
    ansi_intercept: float = -6.8884
    ansi_slope_per_db: float = 0.04444


class DoseResponseKind(enum.StrEnum):
    """The dose-response curves, by their config name (``dose_response.kind``).

    A string enum, so that a member equals (and prints as) its config value; the choice is made
    once, when :class:`CostOptions` is built, and the kernel looks the curve up by member.
    """

    FICAN1997 = "fican1997"
    ANSI2008 = "ansi2008"


def dose_response_kind(kind: str | DoseResponseKind) -> DoseResponseKind:
    """The :class:`DoseResponseKind` of a config value, or ValueError naming the setting."""
    try:
        return DoseResponseKind(kind)
    except ValueError:
        known = ", ".join(k.value for k in DoseResponseKind)
        raise ValueError(f"dose_response.kind: unknown dose-response '{kind}' (known: {known})") from None


@dataclass(frozen=True)
class CostOptions:
    """Structural choices of the cost (static); a config string is turned into its kind here."""

    dose_response: DoseResponseKind = DoseResponseKind.FICAN1997
    indoor_reduction_db: float = 20.5

    def __post_init__(self):
        object.__setattr__(self, "dose_response", dose_response_kind(self.dose_response))


def fican1997_percent(sel_in_db: jax.Array, dose: DoseResponse) -> jax.Array:
    """FICAN 1997 (paper eq. 7): 0.0087 (SEL_in - 30)^1.79 for SEL_in > 30, else 0, capped at 100.

    Args:
        sel_in_db: indoor SEL, dB(A), any shape.

    Returns:
        Percent awakened in [0, 100], same shape.
    """
    excess = sel_in_db - dose.fican_threshold_db
    safe = jnp.where(excess > 0, excess, 1.0)
    p = dose.fican_coeff * jnp.exp(dose.fican_exponent * jnp.log(safe))
    return jnp.where(excess > 0, jnp.minimum(p, dose.fican_cap_percent), 0.0)


def ansi2008_percent(sel_in_db: jax.Array, dose: DoseResponse) -> jax.Array:
    """ANSI/ASA S12.9-2008 (paper eq. 8): 100 / (1 + exp(-z)), z = -6.8884 + 0.04444 SEL_in.

    Args:
        sel_in_db: indoor SEL, dB(A), any shape.

    Returns:
        Percent awakened in [0, 100], same shape.
    """
    z = dose.ansi_intercept + dose.ansi_slope_per_db * sel_in_db
    return 100.0 * jax.nn.sigmoid(z)


DOSE_RESPONSE_CURVES: dict[DoseResponseKind, Callable[[jax.Array, DoseResponse], jax.Array]] = {
    DoseResponseKind.FICAN1997: fican1997_percent,
    DoseResponseKind.ANSI2008: ansi2008_percent,
}
"""The curve of each kind: ``percent = curve(sel_in_db, dose)``."""


def percent_awakened(sel_in_db: jax.Array, dose: DoseResponse,
                     kind: str | DoseResponseKind) -> jax.Array:
    """Percent of residents behaviourally awakened by one event.

    fican1997 (FICAN 1997, paper eq. 7): 0.0087 (SEL_in - 30)^1.79 for SEL_in > 30, else 0,
    capped at 100. ansi2008 (ANSI/ASA S12.9-2008, paper eq. 8): 100 / (1 + exp(-z)),
    z = -6.8884 + 0.04444 SEL_in.

    Args:
        sel_in_db: indoor SEL, dB(A), any shape.
        kind: a :class:`DoseResponseKind` or its config name, "fican1997" or "ansi2008".

    Returns:
        Percent in [0, 100], same shape.

    Raises:
        ValueError: an unknown ``kind``.
    """
    return DOSE_RESPONSE_CURVES[dose_response_kind(kind)](sel_in_db, dose)


def awakenings(sel_db: jax.Array, residents: jax.Array, dose: DoseResponse,
               options: CostOptions) -> jax.Array:
    """Expected number of people awakened: sum over observers of residents * P(SEL - indoor) / 100.

    Args:
        sel_db: (..., N) outdoor SEL at the observers, dB(A).
        residents: (N,) residents of each observer's cell.

    Returns:
        (...,) awakenings.
    """
    curve = DOSE_RESPONSE_CURVES[options.dose_response]
    p = curve(sel_db - options.indoor_reduction_db, dose)
    return jnp.sum(p * residents, axis=-1) / 100.0
