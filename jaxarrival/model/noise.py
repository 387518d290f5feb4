"""ECAC Doc 29 segment method: segment levels, SEL and L_max at every observer.

MODEL.md section 8; equation numbers are Doc 29 4th edition, volume 2. The flight path is cut into
the K-1 straight segments between consecutive nodes; observers stand on the ground (z = 0).

For segment P1 -> P2 (length lambda, unit vector u, horizontal unit direction u_h) and observer O:

- q = (O - P1).u, foot point C = P1 + q u, d_p = max(|O - C|, d_min) (d_min = 30 m);
- NPD level L(P, d_p), linear in thrust and in log10(distance), extrapolated linearly from the
  nearest two rows or columns (eqs. 4-3 to 4-5);
- duration correction 10 log10(V_ref / V_seg) (eq. 4-14);
- noise fraction 10 log10(F) (eq. 4-20), alpha1 = -q/d_lambda, alpha2 = -(q - lambda)/d_lambda,
  F floored at 1e-15; d_lambda = d_p (``scaled_distance: dp``, the default: the paper's table holds
  SEL only) or d0 10^((L_E - L_max)/10), d0 = (2/pi) V_ref 1 s (``scaled_distance: doc29``);
- ``model: doc29``: minus the lateral attenuation Gamma(l) Lambda(beta) (eqs. 4-15 to 4-19) and
  plus the wing-mounted engine installation correction dI(phi) (eq. 4-18), with l the horizontal
  distance to the ground track, beta the elevation of S = P1 + clip(q, 0, lambda) u, and the
  depression angle phi = max(phi_C - s mu, 0), phi_C = atan2(z_C, l), s = +1 for an observer left
  of the direction of flight, -1 right, 0 on the track. ``model: simple`` leaves both out.

SEL = 10 log10 sum_j 10^(L_seg,j / 10). L_max = max_j L_max(P, d_s) (+ dI - Gamma Lambda), with
d_s = max(|O - S|, d_min), no duration or fraction correction (eq. 4-9a).

Documented simplifications (as MODEL.md): segment thrust, speed and bank are the node averages;
no impedance adjustment; no atmospheric-absorption adjustment.

Speed: the (observer x segment) pairs dominate the cost of an evaluation. In float32 the kernels
keep trig and non-integer powers off the pairs: the NPD table is a sum of hinge terms in log10(d)
with per-segment coefficients; atan and atan2 are a polynomial (error below 4e-8 rad); the
depression angle enters through cos(2 phi), built from the angle-difference formulas. In float64
the same formulas use the library's atan2, sin and cos, so the float64 path is the exact reference
and the float32 path its fast twin (tests compare them).

The float32 search evaluator uses :func:`search_sel_db` instead (issue 12): the same model
rearranged so that XLA fuses all the pair arithmetic into one loop (see the section "The float32
search kernel" below); :func:`sel_db` stays the reference and the polish's differentiable kernel.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from jaxarrival.model.dynamics import NodeStates

_LN10_OVER_10 = math.log(10.0) / 10.0
_TEN_OVER_LN10 = 10.0 / math.log(10.0)
# Odd polynomial for atan on [0, 1] (least-squares minimax fit; max error 3.8e-8 rad).
_ATAN_COEFFS = (
    0.9999993355919463, -0.3332986080100447, 0.199465656372154, -0.13908628871426731,
    0.09642194558181155, -0.05591227889352808, 0.02186291946833897, -0.004054555470518619,
)


class NPDTable(NamedTuple):
    """One NPD table with distances as log10(metres)."""

    thrust_lbf: jax.Array    # (R,) thrust per engine, increasing
    log10_dist_m: jax.Array  # (D,) log10 of the slant distances in metres, increasing
    level_db: jax.Array      # (R, D)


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


class Segments(NamedTuple):
    """The K-1 straight segments of one trajectory (MODEL.md section 7), shape (S,) each."""

    x1: jax.Array
    y1: jax.Array
    z1: jax.Array
    ux: jax.Array       # unit direction P1 -> P2
    uy: jax.Array
    uz: jax.Array
    length_m: jax.Array
    uhx: jax.Array      # horizontal unit direction (0, 0 for a vertical segment)
    uhy: jax.Array
    thrust_per_engine_lbf: jax.Array  # node average of total thrust / engines
    speed_ms: jax.Array               # node average of the true airspeed
    mu_rad: jax.Array                 # node average of the bank angle


def make_segments(states: NodeStates, engines: float, lbf_to_n: float) -> Segments:
    """Cut the node path into straight segments with node-averaged thrust, speed and bank."""
    x, y, z = states.x_m, states.y_m, states.h_m
    dx, dy, dz = x[1:] - x[:-1], y[1:] - y[:-1], z[1:] - z[:-1]
    length = jnp.sqrt(dx**2 + dy**2 + dz**2)
    horiz = jnp.sqrt(dx**2 + dy**2)
    inv_len = jnp.where(length > 0, 1.0 / jnp.where(length > 0, length, 1.0), 0.0)
    inv_h = jnp.where(horiz > 0, 1.0 / jnp.where(horiz > 0, horiz, 1.0), 0.0)
    avg = lambda a: 0.5 * (a[1:] + a[:-1])  # noqa: E731
    return Segments(
        x1=x[:-1], y1=y[:-1], z1=z[:-1],
        ux=dx * inv_len, uy=dy * inv_len, uz=dz * inv_len, length_m=length,
        uhx=dx * inv_h, uhy=dy * inv_h,
        thrust_per_engine_lbf=avg(states.thrust_n) / (engines * lbf_to_n),
        speed_ms=avg(states.v_t_ms),
        mu_rad=avg(states.mu_rad),
    )


# --------------------------------------------------------------------------------------------
# NPD interpolation
# --------------------------------------------------------------------------------------------

def npd_rows(table: NPDTable, thrust_lbf: jax.Array) -> jax.Array:
    """Levels at every tabulated distance for the given thrusts, linear in thrust (eq. 4-3).

    Outside the thrust range the two nearest rows extrapolate linearly.

    Args:
        thrust_lbf: (...,) thrust per engine, lbf.

    Returns:
        (..., D) levels, dB.
    """
    t = table.thrust_lbf
    r = jnp.sum(thrust_lbf[..., None] > t[1:-1], axis=-1)  # interval index 0..R-2
    t0, t1 = t[r], t[r + 1]
    w = (thrust_lbf - t0) / (t1 - t0)
    lo, hi = table.level_db[r], table.level_db[r + 1]
    return lo + w[..., None] * (hi - lo)


def hinge_coefficients(table: NPDTable, rows: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Write the piecewise-linear level in x = log10(d) as c0 + c1 x + sum_k a_k max(x - X_k, 0).

    X_k are the interior tabulated distances; the first and last pieces extend beyond the table,
    which is the linear extrapolation from the nearest two columns (eqs. 4-4, 4-5).

    Args:
        rows: (..., D) levels at the tabulated distances.

    Returns:
        c0 (...,), c1 (...,), a (..., D-2).
    """
    xk = table.log10_dist_m
    slopes = (rows[..., 1:] - rows[..., :-1]) / (xk[1:] - xk[:-1])  # (..., D-1)
    c1 = slopes[..., 0]
    c0 = rows[..., 0] - c1 * xk[0]
    return c0, c1, slopes[..., 1:] - slopes[..., :-1]


def hinge_level(table: NPDTable, coeffs, log10_d: jax.Array) -> jax.Array:
    """Evaluate the hinge form of :func:`hinge_coefficients` at log10(d / 1 m), broadcasting."""
    c0, c1, a = coeffs
    level = c0 + c1 * log10_d
    for k in range(a.shape[-1]):  # over the table's columns (static, a handful)
        level = level + a[..., k] * jnp.maximum(log10_d - table.log10_dist_m[k + 1], 0.0)
    return level


def npd_level(table: NPDTable, thrust_lbf: jax.Array, distance_m: jax.Array) -> jax.Array:
    """NPD level at any thrust per engine (lbf) and slant distance (m), broadcasting (eqs. 4-3 to 4-5)."""
    thrust_lbf, distance_m = jnp.broadcast_arrays(thrust_lbf, distance_m)
    coeffs = hinge_coefficients(table, npd_rows(table, thrust_lbf))
    return hinge_level(table, coeffs, jnp.log10(distance_m))


# --------------------------------------------------------------------------------------------
# Pair kernels
# --------------------------------------------------------------------------------------------

def _poly_atan01(t: jax.Array) -> jax.Array:
    """atan(t) for t in [0, 1] by an odd polynomial (vectorises, unlike the library's atan)."""
    t2 = t * t
    acc = _ATAN_COEFFS[-1]
    for c in _ATAN_COEFFS[-2::-1]:
        acc = acc * t2 + c
    return acc * t


def atan2_upper(y: jax.Array, x: jax.Array, fast: bool) -> jax.Array:
    """atan2(y, x) for y >= 0 (result in [0, pi]); a polynomial when ``fast``."""
    if not fast:
        return jnp.arctan2(y, x)
    ax = jnp.abs(x)
    big = jnp.maximum(y, ax)
    small = jnp.minimum(y, ax)
    t = small / jnp.where(big > 0, big, 1.0)
    a = _poly_atan01(t)
    a = jnp.where(y > ax, 0.5 * math.pi - a, a)
    return jnp.where(x < 0, math.pi - a, a)


def _noise_fraction(q, length, d_lambda, floor, fast: bool):
    """Finite-segment noise fraction F (Doc 29 eq. 4-20), floored.

    F = (1/pi)[alpha2/(1+alpha2^2) + atan alpha2 - alpha1/(1+alpha1^2) - atan alpha1] is
    rearranged so that neither difference cancels: with a1 = -q/d, a2 = (lambda - q)/d,
    a2/(1+a2^2) - a1/(1+a1^2) = (a2 - a1)(1 - a1 a2) / ((1+a1^2)(1+a2^2)) and
    atan a2 - atan a1 = atan2(a2 - a1, 1 + a1 a2) (a2 >= a1).
    """
    inv_d = 1.0 / d_lambda
    a1 = -q * inv_d
    a2 = (length - q) * inv_d
    diff = length * inv_d
    p = a1 * a2
    alg = diff * (1.0 - p) / ((1.0 + a1 * a1) * (1.0 + a2 * a2))
    f = (alg + atan2_upper(diff, 1.0 + p, fast)) * (1.0 / math.pi)
    return jnp.maximum(f, floor)


def _lateral_terms(seg_cols, lat, q, params: NoiseParams, fast: bool):
    """Engine installation and lateral attenuation (doc29 model), as three pair arrays.

    Returns ``(log_num, den, atten_db)`` with dI(phi) = 10 log10(num^exponent / den)
    (eq. 4-18, num = a cos^2 phi + sin^2 phi, den = b sin^2 2phi + cos^2 2phi) and
    atten_db = Gamma(l) Lambda(beta) (eqs. 4-15 to 4-19), so that callers can fold
    10^(dI/10) into an energy without a logarithm of ``den``.

    Args:
        seg_cols: per-segment columns (broadcast against the observers).
        lat: cross(u_h, O - P1): signed horizontal distance to the ground track, positive on the
            left of the direction of flight.
        q: projection of O - P1 on u.
    """
    z1, uz, length, mu = seg_cols.z1, seg_cols.uz, seg_cols.length_m, seg_cols.mu_rad
    ell = jnp.abs(lat)
    side = jnp.sign(lat)
    # Lateral attenuation: elevation of the nearest point S of the segment.
    z_s = z1 + jnp.clip(q, 0.0, length) * uz
    beta_deg = atan2_upper(jnp.maximum(z_s, 0.0), ell, fast) * (180.0 / math.pi)
    ell_c = jnp.minimum(ell, params.gamma_l_max_m)  # keeps exp away from subnormals
    gamma_l = jnp.where(ell <= params.gamma_l_max_m,
                        params.gamma_a * (1.0 - jnp.exp(-params.gamma_k_per_m * ell_c)), 1.0)
    beta_c = jnp.minimum(beta_deg, params.lambda_beta_max_deg)
    lambda_b = jnp.where(
        beta_deg <= params.lambda_beta_max_deg,
        params.lambda_a - params.lambda_b_per_deg * beta_c
        + params.lambda_c * jnp.exp(-params.lambda_k_per_deg * beta_c),
        0.0,
    )
    # Engine installation at the depression angle phi = max(phi_C - s mu, 0).
    z_c = z1 + q * uz
    if fast:
        r = jnp.sqrt(z_c * z_c + ell * ell)
        inv_r = jnp.where(r > 0, 1.0 / jnp.where(r > 0, r, 1.0), 0.0)
        sin_c = jnp.where(r > 0, z_c * inv_r, 0.0)
        cos_c = jnp.where(r > 0, ell * inv_r, 1.0)
        cos_m = jnp.where(side == 0, 1.0, jnp.cos(mu))  # cos(s mu); mu is per segment
        sin_m = side * jnp.sin(mu)                        # sin(s mu)
        sin_phi = sin_c * cos_m - cos_c * sin_m
        cos_phi = cos_c * cos_m + sin_c * sin_m
        cos2 = cos_phi * cos_phi - sin_phi * sin_phi
        # phi < 0  <=>  phi_C < s mu, with phi_C in [-pi/2, pi/2]
        s_mu = side * mu
        clipped = jnp.where(s_mu >= 0.5 * math.pi, True,
                            jnp.where(s_mu < -0.5 * math.pi, False, sin_c < sin_m))
        cos2 = jnp.where(clipped, 1.0, cos2)
    else:
        phi = jnp.maximum(jnp.arctan2(z_c, ell) - side * mu, 0.0)
        cos2 = jnp.cos(2.0 * phi)
    a, b = params.inst_a, params.inst_b
    num = 0.5 * (1.0 + a) + 0.5 * (a - 1.0) * cos2         # a cos^2 phi + sin^2 phi
    den = b * (1.0 - cos2 * cos2) + cos2 * cos2             # b sin^2 2phi + cos^2 2phi
    return jnp.log(num), den, gamma_l * lambda_b


def installation_db(log_num, den, params: NoiseParams):
    """dI = 10 log10(num^exponent / den), dB, from :func:`_lateral_terms`'s pieces."""
    return _TEN_OVER_LN10 * (params.inst_exponent * log_num - jnp.log(den))


def _columns(seg: Segments) -> Segments:
    """Per-segment quantities as (S, 1) columns to broadcast against (N,) observers."""
    return Segments(*(a[:, None] for a in seg))


def _geometry(cols: Segments, ox, oy):
    """Pair geometry: w = O - P1, q = w.u, |w x u|^2 and the signed distance to the ground track."""
    wx, wy, wz = ox - cols.x1, oy - cols.y1, -cols.z1
    q = wx * cols.ux + wy * cols.uy + wz * cols.uz
    cx = wy * cols.uz - wz * cols.uy
    cy = wz * cols.ux - wx * cols.uz
    cz = wx * cols.uy - wy * cols.ux
    dp2 = cx * cx + cy * cy + cz * cz  # |O - C|^2 without the cancellation of |w|^2 - q^2
    lat = cols.uhx * wy - cols.uhy * wx
    return wx, wy, wz, q, dp2, lat


def segment_sel_energy(seg: Segments, ox: jax.Array, oy: jax.Array, params: NoiseParams,
                       options: NoiseOptions) -> jax.Array:
    """Sound exposure of every segment at every observer, 10^(L_seg/10) (relative energy).

    L_seg = L_NPD(P, d_p) + 10 log10(V_ref/V) + 10 log10(F) [+ dI(phi) - Gamma Lambda]. The
    energy is formed as F / den * exp(ln10/10 (L_NPD + dV - Gamma Lambda) + exponent ln num), so
    that only one exponential and no logarithm of F or of dI's denominator sit on the pairs.

    Args:
        seg: (S,) segments of one trajectory.
        ox, oy: (N,) observer positions, metres (on the ground).

    Returns:
        (S, N) energies; SEL = 10 log10 of their sum over segments.
    """
    fast = seg.x1.dtype != jnp.float64
    cols = _columns(seg)
    wx, wy, wz, q, dp2, lat = _geometry(cols, ox, oy)
    dp = jnp.maximum(jnp.sqrt(dp2), params.d_min_m)
    log_dp = jnp.log10(dp)
    sel_coef = hinge_coefficients(params.sel, npd_rows(params.sel, seg.thrust_per_engine_lbf))
    duration = _TEN_OVER_LN10 * jnp.log(params.v_ref_ms / seg.speed_ms)
    # the duration correction is per segment: fold it into the hinge's constant term
    sel_coef = (sel_coef[0] + duration,) + sel_coef[1:]
    level = hinge_level(params.sel, tuple(c[:, None] for c in sel_coef), log_dp)
    if options.scaled_distance is ScaledDistance.DOC29:
        lmax_coef = hinge_coefficients(params.lamax,
                                       npd_rows(params.lamax, seg.thrust_per_engine_lbf))
        lmax = hinge_level(params.lamax, tuple(c[:, None] for c in lmax_coef), log_dp)
        d0 = (2.0 / math.pi) * params.v_ref_ms * 1.0
        d_lambda = d0 * jnp.exp(_LN10_OVER_10 * (level - duration[:, None] - lmax))
    else:
        d_lambda = dp
    frac = _noise_fraction(q, cols.length_m, d_lambda, params.f_floor, fast)
    if options.model is NoiseModel.DOC29:
        log_num, den, atten = _lateral_terms(cols, lat, q, params, fast)
        exponent = _LN10_OVER_10 * (level - atten) + params.inst_exponent * log_num
        return frac / den * jnp.exp(exponent)
    return frac * jnp.exp(_LN10_OVER_10 * level)


def segment_sel_levels(seg: Segments, ox: jax.Array, oy: jax.Array, params: NoiseParams,
                       options: NoiseOptions) -> jax.Array:
    """Sound exposure level of every segment at every observer, dB(A); shape (S, N)."""
    return _TEN_OVER_LN10 * jnp.log(segment_sel_energy(seg, ox, oy, params, options))


def sel_db(seg: Segments, ox: jax.Array, oy: jax.Array, params: NoiseParams,
           options: NoiseOptions, segment_block: int = 4) -> jax.Array:
    """Event SEL at each observer, 10 log10 sum_j 10^(L_seg,j/10), dB(A); shape (N,).

    The energy is summed over blocks of ``segment_block`` segments in a ``lax.scan``, so that
    the (block x observers) intermediates stay in cache (on the CPU this is about 1.7 times
    faster than one (segments x observers) pass). A last, partial block is padded with copies of
    the last segment that are masked out.
    """
    n_seg = int(seg.x1.shape[0])
    blk = max(1, min(int(segment_block), n_seg))
    n_blk = -(-n_seg // blk)
    pad = n_blk * blk - n_seg
    mask = jnp.concatenate([jnp.ones((n_seg,), ox.dtype), jnp.zeros((pad,), ox.dtype)])
    blocks = Segments(*(jnp.concatenate([a, jnp.broadcast_to(a[-1:], (pad,))]).reshape(n_blk, blk)
                        for a in seg))

    def body(acc, xs):
        block, m = xs
        energy = segment_sel_energy(block, ox, oy, params, options)
        return acc + jnp.sum(energy * m[:, None], axis=0), None

    # derived from the segments so that it varies with them (as the carry must under shard_map)
    start = jnp.zeros(ox.shape, ox.dtype) + 0.0 * seg.x1[0]
    energy, _ = jax.lax.scan(body, start, (blocks, mask.reshape(n_blk, blk)))
    return _TEN_OVER_LN10 * jnp.log(energy)


def lamax_db(seg: Segments, ox: jax.Array, oy: jax.Array, params: NoiseParams,
             options: NoiseOptions) -> jax.Array:
    """Event L_max (LAmax) at each observer, dB(A); shape (N,).

    L_max,seg = L_max(P, d_s) (+ dI - Gamma Lambda for doc29), d_s = max(|O - S|, d_min) with S
    the nearest point of the segment; the event's L_max is the largest over segments (eq. 4-9a).
    """
    fast = seg.x1.dtype != jnp.float64
    cols = _columns(seg)
    wx, wy, wz, q, dp2, lat = _geometry(cols, ox, oy)
    qs = jnp.clip(q, 0.0, cols.length_m)
    sx, sy, sz = wx - qs * cols.ux, wy - qs * cols.uy, wz - qs * cols.uz
    ds = jnp.maximum(jnp.sqrt(sx * sx + sy * sy + sz * sz), params.d_min_m)
    coef = hinge_coefficients(params.lamax, npd_rows(params.lamax, seg.thrust_per_engine_lbf))
    level = hinge_level(params.lamax, tuple(c[:, None] for c in coef), jnp.log10(ds))
    if options.model is NoiseModel.DOC29:
        log_num, den, atten = _lateral_terms(cols, lat, q, params, fast)
        level = level + installation_db(log_num, den, params) - atten
    return jnp.max(level, axis=0)


# --------------------------------------------------------------------------------------------
# The float32 search kernel: one fused loop over the (segment x observer) pairs
# --------------------------------------------------------------------------------------------
#
# XLA's CPU fusion will not duplicate an "expensive" operation (divide, sqrt, log, exp) into
# several consumers, and hands a sum over segments to a library reduction, so the pair
# arithmetic above is cut into some twenty loops, each writing and reading back a
# (segments x tile) array, and the per-segment arithmetic is fused into (recomputed in) them.
# The search kernel below uses only multiplies, adds, compare-selects and integer operations on
# the pairs (log2 and exp2 from the float's bits and a polynomial, 1/x by Newton steps, max/min
# as one compare-select), accumulates over segments by plain additions, and takes every
# per-segment quantity (table rows, duration, bank-angle trigonometry, constants in log2-energy
# units) from arrays computed before the loop: XLA then emits ONE loop per block of segments
# that computes every pair's energy and adds it up in registers (measured: README "Benchmarks").

_LOG2_10_OVER_10 = math.log2(10.0) / 10.0   # dB -> log2 of the energy
_LOG10_2 = math.log10(2.0)
# log2(1 + u) for u in [sqrt(1/2) - 1, sqrt(2) - 1] (near-minimax fit; max error 4.2e-8).
_LOG2_COEFFS = (
    4.004697780162559e-08, 1.4426946874897877, -0.721360796043334, 0.4809452000826591,
    -0.3600059190885262, 0.2865792930705742, -0.2506115609688132, 0.23777259383202148,
    -0.14541913504025605,
)
# 2^f for f in [-1/2, 1/2] (near-minimax fit; max relative error 7.6e-8).
_EXP2_COEFFS = (
    1.0000000754915035, 0.6931472253902834, 0.2402210736513568, 0.05550297327260946,
    0.00967603684573806, 0.0013409995906266236,
)


def _max(a, b):
    """max(a, b) as one compare-and-select (x86 maxps), not NaN-propagating ``jnp.maximum``.

    XLA lowers ``jnp.maximum`` with NaN and signed-zero semantics to several instructions per
    vector; the search kernel's operands are finite (a non-finite trajectory is rejected by
    ``finish`` before its levels count), so the plain comparison gives the same numbers.
    """
    return jnp.where(a > b, a, b)


def _min(a, b):
    """min(a, b) as one compare-and-select (see :func:`_max`)."""
    return jnp.where(a < b, a, b)


def _horner(coeffs, x):
    acc = coeffs[-1]
    for c in coeffs[-2::-1]:
        acc = acc * x + c
    return acc


def log2_bits(x: jax.Array) -> jax.Array:
    """log2(x) for positive normal float32 x, from the exponent bits and a polynomial (4e-8).

    The mantissa is taken in [sqrt(1/2), sqrt(2)) so that the polynomial's argument stays small.
    Only integer and multiply-add operations: XLA fuses it like an addition.
    """
    i = jax.lax.bitcast_convert_type(x, jnp.int32)
    e = jax.lax.shift_right_arithmetic(i - 0x3F3504F3, jnp.int32(23))  # 0x3F3504F3 = sqrt(1/2)
    m = jax.lax.bitcast_convert_type(i - jax.lax.shift_left(e, jnp.int32(23)), jnp.float32)
    return e.astype(jnp.float32) + _horner(_LOG2_COEFFS, m - 1.0)


def exp2_bits(y: jax.Array, bounded: bool = False) -> jax.Array:
    """2^y for float32 y, from a polynomial and the exponent bits (relative error 8e-8).

    y is clipped to [-126, 127] (the normal float32 range): below, 2^-126 ~ 1e-38 stands for 0.
    ``bounded``: the caller guarantees y in [-126, 127] (no clip).
    """
    if not bounded:
        y = _min(_max(y, -126.0), 127.0)
    n = jnp.floor(y + 0.5)
    scale = jax.lax.bitcast_convert_type(
        jax.lax.shift_left(n.astype(jnp.int32) + 127, jnp.int32(23)), jnp.float32)
    return _horner(_EXP2_COEFFS, y - n) * scale


def recip_bits(x: jax.Array) -> jax.Array:
    """1/x for positive normal float32 x below 1e36: a bit-pattern guess (5 %) and three Newton steps.

    Relative error below 2e-7; multiply-adds only (XLA fuses it, where it would store a
    division's result that several operations use).
    """
    x = _min(x, 1e36)
    y = jax.lax.bitcast_convert_type(0x7EF311C3 - jax.lax.bitcast_convert_type(x, jnp.int32),
                                     jnp.float32)
    for _ in range(3):
        y = y * (2.0 - x * y)
    return y


class SearchColumns(NamedTuple):
    """Per-segment quantities of the float32 search kernel, (S,) each (see :func:`search_columns`)."""

    hx: jax.Array      # horizontal unit direction (1, 0 for a vertical segment)
    hy: jax.Array
    ca: jax.Array      # -(P1 . h): along-track horizontal offset a = h . O + ca
    clat: jax.Array    # signed distance to the ground track lat = h x O + clat (left > 0)
    c: jax.Array       # horizontal fraction of u (cos of the climb angle)
    s: jax.Array       # u_z
    z1: jax.Array      # height of P1, m
    z1c: jax.Array     # z1 c
    z1s: jax.Array     # z1 s
    length_m: jax.Array
    c0: jax.Array      # NPD level constant + duration correction, log2-energy units
    c1: jax.Array      # slope in x = log2(d_p^2), log2-energy units
    hinge: jax.Array   # (S, D-2) hinge slopes in x
    lm0: jax.Array     # the L_max table in the same form (scaled_distance doc29), else zeros
    lm1: jax.Array
    lm_hinge: jax.Array
    tan_mu: jax.Array  # tan(mu) (sign(mu) 1e30 for |mu| >= pi/2)
    cos_2mu: jax.Array
    sin_2mu: jax.Array


def _hinge_log2(table: NPDTable, thrust_lbf: jax.Array, offset_db=0.0):
    """NPD hinge form in x = log2(d^2) and log2-energy units: (c0, c1, slopes (S, D-2))."""
    c0, c1, a = hinge_coefficients(table, npd_rows(table, thrust_lbf))
    rho = 0.5 * _LOG10_2  # log10(d) = rho log2(d^2)
    return (_LOG2_10_OVER_10 * (c0 + offset_db), _LOG2_10_OVER_10 * rho * c1,
            _LOG2_10_OVER_10 * rho * a)


def search_columns(seg: Segments, params: NoiseParams, options: NoiseOptions) -> SearchColumns:
    """Everything of the float32 search kernel that depends on the segment only, (S,) each."""
    horiz = jnp.sqrt(seg.ux * seg.ux + seg.uy * seg.uy)
    flat = (seg.uhx == 0) & (seg.uhy == 0)
    hx = jnp.where(flat, 1.0, seg.uhx)
    hy = jnp.where(flat, 0.0, seg.uhy)
    duration = _TEN_OVER_LN10 * jnp.log(params.v_ref_ms / seg.speed_ms)
    c0, c1, hinge = _hinge_log2(params.sel, seg.thrust_per_engine_lbf, duration)
    if options.scaled_distance is ScaledDistance.DOC29:
        lm0, lm1, lm_hinge = _hinge_log2(params.lamax, seg.thrust_per_engine_lbf)
        # 1/d_lambda = 2^(L_max - L_E) / d0: fold -log2(d0) and the duration (not part of L_E)
        d0 = (2.0 / math.pi) * params.v_ref_ms * 1.0
        lm0 = lm0 + _LOG2_10_OVER_10 * duration - jnp.log2(d0)
    else:
        lm0 = lm1 = jnp.zeros_like(c0)
        lm_hinge = jnp.zeros_like(hinge)
    mu = seg.mu_rad
    tan_mu = jnp.where(jnp.abs(mu) < 0.5 * math.pi, jnp.tan(mu), jnp.sign(mu) * 1e30)
    return SearchColumns(
        hx=hx, hy=hy, ca=-(seg.x1 * hx + seg.y1 * hy), clat=hy * seg.x1 - hx * seg.y1,
        c=horiz, s=seg.uz, z1=seg.z1, z1c=seg.z1 * horiz, z1s=seg.z1 * seg.uz,
        length_m=seg.length_m, c0=c0, c1=c1, hinge=hinge, lm0=lm0, lm1=lm1, lm_hinge=lm_hinge,
        tan_mu=tan_mu, cos_2mu=jnp.cos(2.0 * mu), sin_2mu=jnp.sin(2.0 * mu),
    )


def search_pair_energy(col: SearchColumns, ox: jax.Array, oy: jax.Array, params: NoiseParams,
                       options: NoiseOptions, breaks: tuple, lm_breaks: tuple) -> jax.Array:
    """Energy 10^(L_seg/10) of every (segment, observer) pair, float32, fused arithmetic only.

    The same model as :func:`segment_sel_energy` (MODEL.md section 8), rearranged:

    - geometry in the segment's frame (h along track, n across, z up; u = c h + s z):
      a = h.(O - P1), lat = n.(O - P1), q = a c - z1 s, d_p^2 = lat^2 + (a s + z1 c)^2;
    - the NPD hinge form in x = log2(max(d_p^2, d_min^2)) with ``breaks`` the tabulated
      distances as log2(d^2); levels in log2-energy units, so the energy is one exp2;
    - noise fraction with X = 1 + alpha1 alpha2, Y = lambda/d, (1+alpha1^2)(1+alpha2^2) = Q:
      pi F = Y (2 - X)/Q + atan2(Y, X); one reciprocal 1/(max(Y,|X|) Q den) yields atan's
      argument, Y(2 - X)/(Q den) and 1/den (den of the installation term);
    - depression angle: cos 2phi = [(lat^2 - z_C^2) cos 2mu + 2 lat z_C sin 2mu]/(lat^2 + z_C^2)
      (cos(2 phi_C - 2 s mu) with s l = lat), clipped (phi < 0) where z_C < lat tan mu;
    - num^0.062 through log2(num) in the exponent.

    Args:
        col: per-segment values of :func:`search_columns` that broadcast against the observers
            (one segment's scalars, as :func:`search_sel_db` passes them, or (S, 1) columns).
        ox, oy: (N,) observers, metres.
        breaks, lm_breaks: the NPD tables' interior distances as log2(d^2) (Python floats).

    Returns:
        Energies (float32), the broadcast shape of ``col`` and the observers.
    """
    a = col.hx * ox + col.hy * oy + col.ca
    lat = col.hx * oy - col.hy * ox + col.clat
    e = a * col.s + col.z1c
    q = a * col.c - col.z1s
    lat2 = lat * lat
    dp2 = _max(lat2 + e * e, _max(params.d_min_m * params.d_min_m, 1e-30))  # normal float
    x = log2_bits(dp2)
    level = col.c0 + col.c1 * x
    for k, xk in enumerate(breaks):
        level = level + col.hinge[..., k] * _max(x - xk, 0.0)
    if options.scaled_distance is ScaledDistance.DOC29:
        lm = col.lm0 + col.lm1 * x
        for k, xk in enumerate(lm_breaks):
            lm = lm + col.lm_hinge[..., k] * _max(x - xk, 0.0)
        inv_d = exp2_bits(lm - level)  # 1/d_lambda = 2^(L_max - L_E) / d0 (folded in lm0)
    else:
        inv_d = exp2_bits(-0.5 * x, bounded=True)  # 1/d_p; x = log2(d_p^2) in [-100, 128]
    length = col.length_m
    a1 = -q * inv_d
    a2 = (length - q) * inv_d
    y = length * inv_d
    xx = 1.0 + a1 * a2
    qq = (1.0 + a1 * a1) * (1.0 + a2 * a2)
    ax = jnp.abs(xx)
    big = _max(y, ax)
    small = _min(y, ax)
    exponent = level
    if options.model is NoiseModel.DOC29:
        ell = jnp.abs(lat)
        z_c = col.z1 + q * col.s
        zc2 = z_c * z_c
        r2 = lat2 + zc2
        cos_2mu = jnp.where(lat == 0.0, 1.0, col.cos_2mu)
        numer = (lat2 - zc2) * cos_2mu + 2.0 * lat * z_c * col.sin_2mu
        clipped = (z_c < lat * col.tan_mu) | (r2 == 0.0)
        cos2 = jnp.where(clipped, 1.0, numer * recip_bits(jnp.where(r2 > 0.0, r2, 1.0)))
        ia, ib = params.inst_a, params.inst_b
        num = 0.5 * (1.0 + ia) + 0.5 * (ia - 1.0) * cos2
        den = ib + (1.0 - ib) * (cos2 * cos2)
        # lateral attenuation Gamma(l) Lambda(beta), beta the elevation of S
        z_s = _max(col.z1 + _min(_max(q, 0.0), length) * col.s, 0.0)
        big2 = _max(z_s, ell)
        t2 = _min(_min(z_s, ell) * recip_bits(jnp.where(big2 > 0.0, big2, 1.0)), 1.0)
        p2 = _poly_atan01(t2)
        beta = jnp.where(z_s > ell, 0.5 * math.pi - p2, p2)  # radians
        deg = 180.0 / math.pi
        log2e = 1.0 / math.log(2.0)
        lam = (params.lambda_a - (params.lambda_b_per_deg * deg) * beta
               + params.lambda_c * exp2_bits(-(params.lambda_k_per_deg * deg * log2e) * beta))
        lam = jnp.where(beta <= params.lambda_beta_max_deg / deg, lam, 0.0)
        gam = jnp.where(ell <= params.gamma_l_max_m,
                        params.gamma_a * (1.0 - exp2_bits(
                            -(params.gamma_k_per_m * log2e) * _min(ell, params.gamma_l_max_m))),
                        1.0)
        exponent = exponent - _LOG2_10_OVER_10 * (gam * lam) + params.inst_exponent * log2_bits(num)
        bq = big * qq
        r = recip_bits(bq * den)
        inv_den = bq * r
        t = small * (qq * den) * r
        alg = y * (2.0 - xx) * big * r               # Y (2 - X) / (Q den)
    else:
        r = recip_bits(big * qq)
        inv_den = 1.0
        t = small * qq * r
        alg = y * (2.0 - xx) * big * r
    p = _poly_atan01(_min(t, 1.0))
    p = jnp.where(y > ax, 0.5 * math.pi - p, p)
    p = jnp.where(xx < 0.0, math.pi - p, p)
    frac = _max((alg + p * inv_den) * (1.0 / math.pi), params.f_floor * inv_den)
    return frac * exp2_bits(exponent)


def search_sel_db(seg: Segments, ox: jax.Array, oy: jax.Array, params: NoiseParams,
                  options: NoiseOptions, segment_block: int = 2) -> jax.Array:
    """Event SEL at each observer for the float32 search, dB(A); shape (N,).

    The model of :func:`sel_db` evaluated by :func:`search_pair_energy`. A ``lax.scan`` goes over
    blocks of ``segment_block`` segments; inside a block the pair energies are added to the
    (N,) running sum as one unrolled elementwise expression (no reduce operation, which XLA's
    CPU backend would hand to a library call that takes the elementwise work apart), so that
    each step is ONE fused loop over the observers. The float32 search evaluator calls it;
    reports come from :func:`sel_db` in float64.

    Args:
        seg: (S,) segments of one trajectory (float32).
        ox, oy: (N,) observers, metres.
        params: the noise numbers; concrete (not traced): the NPD distances are compiled in.
        segment_block: segments per scan step (>= 1; a last partial block is masked).
    """
    # per-segment arithmetic once, outside the loop (as scan inputs they are stored, not fused
    # into, and so recomputed by, the loop over pairs)
    col = search_columns(seg, params, options)
    rho = 0.5 * _LOG10_2
    breaks = tuple(float(v) / rho for v in np.asarray(params.sel.log10_dist_m)[1:-1])
    lm_breaks = tuple(float(v) / rho for v in np.asarray(params.lamax.log10_dist_m)[1:-1])
    n_seg = int(seg.x1.shape[0])
    blk = max(1, min(int(segment_block), n_seg))
    n_blk = -(-n_seg // blk)
    pad = n_blk * blk - n_seg
    mask = jnp.concatenate([jnp.ones((n_seg,), ox.dtype), jnp.zeros((pad,), ox.dtype)])
    blocks = SearchColumns(*(
        jnp.concatenate([c, jnp.broadcast_to(c[-1:], (pad,) + c.shape[1:])]).reshape(
            (n_blk, blk) + c.shape[1:]) for c in col))

    def body(acc, xs):
        block, m = xs
        # unrolled over the block: one elementwise expression of (N,) arrays, no reduce op,
        # so that XLA emits one loop for the whole block and the accumulation
        for b in range(blk):
            cb = SearchColumns(*(c[b] for c in block))
            acc = acc + m[b] * search_pair_energy(cb, ox, oy, params, options, breaks, lm_breaks)
        return acc, None

    start = jnp.zeros(ox.shape, ox.dtype) + 0.0 * seg.x1[0]
    energy, _ = jax.lax.scan(body, start, (blocks, mask.reshape(n_blk, blk)))
    return _TEN_OVER_LN10 * jnp.log(energy)
