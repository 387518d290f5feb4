"""The float32 search kernel (issue 12): the model of :func:`jaxarrival.model.noise.sel_db`
rearranged so that XLA fuses all the (segment x observer) pair arithmetic into one loop."""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from jaxarrival.model.noise.npd import NPDTable, hinge_coefficients, npd_rows
from jaxarrival.model.noise.options import NoiseModel, NoiseOptions, NoiseParams, ScaledDistance
from jaxarrival.model.noise.segments import TEN_OVER_LN10, Segments, poly_atan01

# --------------------------------------------------------------------------------------------
# The float32 search kernel: one fused loop over the (segment x observer) pairs
# --------------------------------------------------------------------------------------------
#
# XLA's CPU fusion will not duplicate an "expensive" operation (divide, sqrt, log, exp) into
# several consumers, and hands a sum over segments to a library reduction, so the pair
# arithmetic of ``segments`` is cut into some twenty loops, each writing and reading back a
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
    duration = TEN_OVER_LN10 * jnp.log(params.v_ref_ms / seg.speed_ms)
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

    The same model as :func:`segment_sel_energy` (docs/model.md section 8), rearranged:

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
        p2 = poly_atan01(t2)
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
    p = poly_atan01(_min(t, 1.0))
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
    return TEN_OVER_LN10 * jnp.log(energy)
