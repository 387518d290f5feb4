"""The segment method's reference kernels: segments of a trajectory, the pair geometry, the noise
fraction, lateral attenuation and engine installation, and the event SEL and L_max (Doc 29
eqs. 4-9a to 4-20; the package docstring gives the model). Float64 is the exact reference; in
float32 the pair arithmetic keeps trig and non-integer powers off the pairs (``fast``)."""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp

from jaxarrival.model.dynamics import NodeStates
from jaxarrival.model.noise.npd import hinge_coefficients, hinge_level, npd_rows
from jaxarrival.model.noise.options import NoiseModel, NoiseOptions, NoiseParams, ScaledDistance

_LN10_OVER_10 = math.log(10.0) / 10.0
TEN_OVER_LN10 = 10.0 / math.log(10.0)
# Odd polynomial for atan on [0, 1] (least-squares minimax fit; max error 3.8e-8 rad).
_ATAN_COEFFS = (
    0.9999993355919463, -0.3332986080100447, 0.199465656372154, -0.13908628871426731,
    0.09642194558181155, -0.05591227889352808, 0.02186291946833897, -0.004054555470518619,
)


class Segments(NamedTuple):
    """The K-1 straight segments of one trajectory (docs/model.md section 7), shape (S,) each."""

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
# Pair kernels
# --------------------------------------------------------------------------------------------

def poly_atan01(t: jax.Array) -> jax.Array:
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
    a = poly_atan01(t)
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
    return TEN_OVER_LN10 * (params.inst_exponent * log_num - jnp.log(den))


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
    duration = TEN_OVER_LN10 * jnp.log(params.v_ref_ms / seg.speed_ms)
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
    return TEN_OVER_LN10 * jnp.log(segment_sel_energy(seg, ox, oy, params, options))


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
    return TEN_OVER_LN10 * jnp.log(energy)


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


def add_exposure(sel_db_route: jax.Array, energy: jax.Array) -> jax.Array:
    """SEL of a route and of a part every route shares (a departure's ground roll) together:
    10 log10(10^(SEL/10) + E), E the shared part's exposure 10^(SEL_shared/10); any dtype."""
    return TEN_OVER_LN10 * jnp.log(jnp.exp(_LN10_OVER_10 * sel_db_route) + energy)
