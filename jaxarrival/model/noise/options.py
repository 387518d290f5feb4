"""The noise model's numbers (conf/noise) and its structural choices, resolved once at build."""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import NamedTuple

from jaxarrival.model.noise.npd import NPDTable


class NoiseParams(NamedTuple):
    """Numbers of the noise model (conf/noise)."""

    sel: NPDTable
    lamax: NPDTable
    v_ref_ms: float
    d_min_m: float
    f_floor: float
    gamma_a: float
    gamma_k_per_m: float
    gamma_l_max_m: float
    lambda_a: float
    lambda_b_per_deg: float
    lambda_c: float
    lambda_k_per_deg: float
    lambda_beta_max_deg: float
    inst_a: float
    inst_exponent: float
    inst_b: float


class NoiseModel(enum.StrEnum):
    """``noise.model``: the full Doc 29 segment level, or without lateral terms (``simple``)."""

    DOC29 = "doc29"    # minus lateral attenuation, plus engine installation (eqs. 4-15 to 4-19)
    SIMPLE = "simple"  # NPD level, duration and noise fraction only


class ScaledDistance(enum.StrEnum):
    """``noise.scaled_distance``: the d_lambda of the noise fraction (eq. 4-20)."""

    DP = "dp"          # d_lambda = d_p (the paper's table holds SEL only)
    DOC29 = "doc29"    # d_lambda = d0 10^((L_E - L_max)/10)


class NPDThrust(enum.StrEnum):
    """``aircraft.npd_thrust``: the thrust the NPD tables are entered with."""

    PLAIN = "plain"          # F_n
    CORRECTED = "corrected"  # F_n / delta (Doc 29; docs/ANP_MODEL.md section 5)


def _choice(kind: type[enum.StrEnum], value, setting: str):
    try:
        return kind(value)
    except ValueError:
        known = ", ".join(k.value for k in kind)
        raise ValueError(f"{setting}: unknown value {value!r} (known: {known})") from None


def npd_thrust_kind(value: str | NPDThrust) -> NPDThrust:
    """The :class:`NPDThrust` of a config value, or ValueError naming the setting."""
    return _choice(NPDThrust, value, "aircraft.npd_thrust")


@dataclass(frozen=True)
class NoiseOptions:
    """Structural choices of the noise model (static: they change the compiled function).

    Config strings are turned into their enums here, once, when the model is built; the kernels
    branch on the members (string enums: a member equals and prints as its config value).
    """

    model: NoiseModel = NoiseModel.DOC29
    scaled_distance: ScaledDistance = ScaledDistance.DP

    def __post_init__(self):
        object.__setattr__(self, "model", _choice(NoiseModel, self.model, "noise.model"))
        object.__setattr__(self, "scaled_distance",
                           _choice(ScaledDistance, self.scaled_distance, "noise.scaled_distance"))
