"""A departure's take-off ground roll: its path on the runway, its noise at every observer.

The roll is the same for every candidate route (it depends on the aeroplane, its weight and the
runway only), so its sound exposure at each observer is computed once, in float64, when an
evaluator is built, and added to the airborne route's (energies add: SEL = 10 log10(10^(SEL_air/10)
+ 10^(SEL_roll/10)); L_max is the larger of the two). The roll runs from brake release to
lift-off on the runway centreline at constant acceleration (Doc 29 appendix B), cut into pieces
of equal time; each piece is a Doc 29 noise segment with the thrust of its ends (the take-off
rating at that speed) and their mean speed, by the same segment method as the airborne route.

Observers behind the start of roll get Doc 29's start-of-roll directivity (vol. 2, eq. 4-21, for
turbofan jets; our reading): at the angle psi between the take-off direction and the line from
the start of roll to the observer, for 90 deg <= psi <= 180 deg,

    dSOR = 51.44 - 1.553 psi + 0.015147 psi^2 - 0.000047173 psi^3   dB

(0 at 90 deg, +1.8 dB near 130 deg, -12.4 dB straight behind), scaled by 762 m / d_SOR beyond
d_SOR = 762 m from the start of roll; it is added to the roll's levels (not the airborne
route's) at those observers.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from jaxarrival.model.noise import NoiseOptions, NoiseParams, lamax_db, sel_db
from jaxarrival.model.noise.segments import Segments

SOR_COEFFS_DB = (51.44, -1.553, 0.015147, -0.000047173)  # Doc 29 eq. 4-21, psi in degrees
SOR_REFERENCE_M = 762.0  # beyond this distance from the start of roll dSOR falls as 1/d


class GroundRoll(NamedTuple):
    """The take-off ground roll, runway frame, SI, float64 NumPy: M points from brake release
    (index 0) to lift-off (index M-1)."""

    x_m: np.ndarray         # (M,) along the centreline
    y_m: np.ndarray         # (M,)
    v_t_ms: np.ndarray      # (M,) true airspeed (groundspeed in still air)
    thrust_n: np.ndarray    # (M,) total net thrust, all engines
    thrust_per_engine_lbf: np.ndarray  # (M-1,) the NPD's thrust of each piece (corrected, per engine)
    t_s: np.ndarray         # (M,) time since brake release
    course_rad: float       # the take-off direction in the runway frame
    length_m: float
    liftoff_cas_kt: float
    fuel_kg: float | None   # fuel burnt on the roll (openap); None: no fuel model
    directivity: bool = True  # Doc 29's start-of-roll directivity behind the start of roll

    def levels(self, ox, oy, params: NoiseParams, options: NoiseOptions):
        """(SEL (N,), L_max (N,)) of the roll at observers ox, oy (m), dB(A), float64."""
        return roll_levels(self, ox, oy, params, options, self.directivity)


def roll_segments(roll: GroundRoll) -> Segments:
    """The roll's M-1 noise segments (float64), on the ground (z = 0)."""
    x, y = np.asarray(roll.x_m, np.float64), np.asarray(roll.y_m, np.float64)
    dx, dy = np.diff(x), np.diff(y)
    length = np.hypot(dx, dy)
    ux, uy = dx / length, dy / length
    zero = np.zeros_like(length)
    v = np.asarray(roll.v_t_ms, np.float64)
    return Segments(x1=x[:-1], y1=y[:-1], z1=zero, ux=ux, uy=uy, uz=zero, length_m=length,
                    uhx=ux, uhy=uy, thrust_per_engine_lbf=np.asarray(roll.thrust_per_engine_lbf),
                    speed_ms=0.5 * (v[1:] + v[:-1]), mu_rad=zero)


def sor_directivity_db(roll: GroundRoll, ox: np.ndarray, oy: np.ndarray) -> np.ndarray:
    """(N,) Doc 29's start-of-roll directivity dSOR at each observer, dB (0 ahead of the start)."""
    dx, dy = np.asarray(ox, np.float64) - roll.x_m[0], np.asarray(oy, np.float64) - roll.y_m[0]
    d = np.hypot(dx, dy)
    ahead = dx * math.cos(roll.course_rad) + dy * math.sin(roll.course_rad)
    psi = np.degrees(np.arctan2(np.abs(dx * math.sin(roll.course_rad) - dy * math.cos(roll.course_rad)),
                                ahead))
    c0, c1, c2, c3 = SOR_COEFFS_DB
    delta = c0 + psi * (c1 + psi * (c2 + psi * c3))
    delta = np.where(d > SOR_REFERENCE_M, delta * SOR_REFERENCE_M / np.maximum(d, 1e-9), delta)
    return np.where(psi >= 90.0, delta, 0.0)


def roll_levels(roll: GroundRoll, ox, oy, params: NoiseParams, options: NoiseOptions,
                directivity: bool = True, tile: int = 8192) -> tuple[np.ndarray, np.ndarray]:
    """(SEL (N,), L_max (N,)) of the ground roll at each observer, dB(A), float64.

    Args:
        params, options: the model's noise numbers (its departure NPD) and choices.
        directivity: add the start-of-roll directivity behind the start of roll.
    """
    ox, oy = np.asarray(ox, np.float64), np.asarray(oy, np.float64)
    with jax.enable_x64(True):
        seg = Segments(*(jnp.asarray(a, jnp.float64) for a in roll_segments(roll)))
        p64 = jax.tree.map(lambda a: jnp.asarray(a, jnp.float64), params)
        sel, lmax = [], []
        for i in range(0, ox.shape[0], tile):  # host loop over observer tiles, once per evaluator
            x, y = jnp.asarray(ox[i:i + tile]), jnp.asarray(oy[i:i + tile])
            sel.append(np.asarray(sel_db(seg, x, y, p64, options)))
            lmax.append(np.asarray(lamax_db(seg, x, y, p64, options)))
    sel = np.concatenate(sel) if sel else np.zeros(0)
    lmax = np.concatenate(lmax) if lmax else np.zeros(0)
    if directivity:
        d = sor_directivity_db(roll, ox, oy)
        sel, lmax = sel + d, lmax + d
    return sel, lmax
