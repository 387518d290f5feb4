"""Doc 29 noise kernels against hand computations from docs/model.md section 8.

Every expected value is written out here from the formulas of docs/model.md (NPD tables typed in from
docs/model.md, Gamma, Lambda, Delta_I, the noise fraction F); the package is only asked for its levels.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxarrival.model.dynamics import NodeStates
from jaxarrival.model.noise import (
    NoiseModel, NoiseOptions, NPDThrust, ScaledDistance, Segments, lamax_db, make_segments,
    npd_level, npd_thrust_kind, segment_sel_levels, sel_db,
)

FT = 0.3048
KT = 0.514444
LBF = 4.448222
V_REF = 160.0 * KT

THRUSTS = [7000.0, 10000.0, 13000.0, 16000.0]
DISTANCES_FT = [200.0, 400.0, 630.0, 1000.0, 2000.0, 4000.0, 6300.0, 10000.0, 16000.0, 25000.0]
SEL_TABLE = [  # docs/model.md section 8 (paper table 3)
    [102.9, 98.2, 94.9, 91.5, 86.1, 80.1, 75.6, 70.5, 65.2, 60.1],
    [103.3, 98.6, 95.2, 91.7, 86.3, 80.3, 75.8, 70.6, 65.2, 60.1],
    [103.9, 99.1, 95.7, 92.1, 86.6, 80.6, 76.1, 70.9, 65.6, 60.6],
    [104.6, 99.8, 96.3, 92.6, 87.0, 80.9, 76.5, 71.4, 66.3, 61.4],
]
LAMAX_TABLE = [  # docs/model.md section 8 (EASA ANP v2.3, PW4056 approach)
    [99.8, 92.4, 87.3, 82.0, 74.1, 65.7, 59.6, 52.8, 45.8, 39.1],
    [99.9, 92.4, 87.3, 82.0, 74.2, 65.8, 59.7, 52.8, 45.8, 39.0],
    [100.5, 92.9, 87.7, 82.4, 74.5, 66.1, 60.0, 53.1, 46.1, 39.4],
    [101.4, 93.6, 88.2, 82.9, 74.9, 66.5, 60.4, 53.6, 46.6, 40.0],
]

DOC29 = NoiseOptions(model="doc29", scaled_distance="dp")
SIMPLE = NoiseOptions(model="simple", scaled_distance="dp")


# --------------------------------------------------------------------------------------------
# Hand formulas (docs/model.md section 8)

def npd_hand(table, thrust_lbf, d_m):
    """Linear in thrust and log10(d) between, and extrapolated from, the nearest rows/columns."""
    x = math.log10(d_m / FT)
    xs = [math.log10(d) for d in DISTANCES_FT]
    j = min(max(sum(x > v for v in xs[1:-1]), 0), len(xs) - 2)
    i = min(max(sum(thrust_lbf > v for v in THRUSTS[1:-1]), 0), len(THRUSTS) - 2)
    wd = (x - xs[j]) / (xs[j + 1] - xs[j])
    wt = (thrust_lbf - THRUSTS[i]) / (THRUSTS[i + 1] - THRUSTS[i])

    def row(r):
        return table[r][j] + wd * (table[r][j + 1] - table[r][j])

    return row(i) + wt * (row(i + 1) - row(i))


def big_gamma(ell):
    return 1.089 * (1.0 - math.exp(-0.00274 * ell)) if ell <= 914.0 else 1.0


def big_lambda(beta_deg):
    return 1.137 - 0.0229 * beta_deg + 9.72 * math.exp(-0.142 * beta_deg) if beta_deg <= 50.0 else 0.0


def delta_i(phi):
    return 10.0 * math.log10((0.0039 * math.cos(phi) ** 2 + math.sin(phi) ** 2) ** 0.062
                             / (0.8786 * math.sin(2 * phi) ** 2 + math.cos(2 * phi) ** 2))


def fraction(q, lam, d_lam):
    """Doc 29 eq. 4-20 as written (fine where it does not cancel)."""
    a1, a2 = -q / d_lam, -(q - lam) / d_lam
    return (a2 / (1 + a2**2) + math.atan(a2) - a1 / (1 + a1**2) - math.atan(a1)) / math.pi


def fraction_by_quadrature(q, lam, d_lam, n=20001):
    """F = (1/pi) int_{a1}^{a2} 2/(1+a^2)^2 da by Simpson's rule: no cancellation for tiny F."""
    a = np.linspace(-q / d_lam, -(q - lam) / d_lam, n)
    f = 2.0 / (1.0 + a**2) ** 2
    h = a[1] - a[0]
    return float(h / 3 * (f[0] + f[-1] + 4 * f[1:-1:2].sum() + 2 * f[2:-1:2].sum())) / math.pi


def segments(p1s, p2s, thrust_lbf, speed_ms=V_REF, mu_rad=0.0, dtype=jnp.float64) -> Segments:
    """Segments built by hand from end points (S, 3), with constant thrust, speed and bank."""
    p1, p2 = np.atleast_2d(np.asarray(p1s, float)), np.atleast_2d(np.asarray(p2s, float))
    d = p2 - p1
    lam = np.linalg.norm(d, axis=1)
    horiz = np.linalg.norm(d[:, :2], axis=1)
    u = d / lam[:, None]
    uh = d[:, :2] / np.where(horiz > 0, horiz, 1.0)[:, None]
    n = p1.shape[0]
    full = lambda v: np.broadcast_to(np.asarray(v, float), (n,))  # noqa: E731
    cols = dict(x1=p1[:, 0], y1=p1[:, 1], z1=p1[:, 2], ux=u[:, 0], uy=u[:, 1], uz=u[:, 2],
                length_m=lam, uhx=uh[:, 0], uhy=uh[:, 1], thrust_per_engine_lbf=full(thrust_lbf),
                speed_ms=full(speed_ms), mu_rad=full(mu_rad))
    return Segments(**{k: jnp.asarray(v, dtype) for k, v in cols.items()})


_segment_sel_levels = jax.jit(segment_sel_levels, static_argnums=(4,))
_sel_db = jax.jit(sel_db, static_argnums=(4,))
_lamax_db = jax.jit(lamax_db, static_argnums=(4,))
_npd_level = jax.jit(npd_level)


def levels(seg, obs_xy, params, options):
    obs = np.atleast_2d(np.asarray(obs_xy, float))
    dt = seg.x1.dtype
    out = _segment_sel_levels(seg, jnp.asarray(obs[:, 0], dt), jnp.asarray(obs[:, 1], dt), params,
                             options)
    return np.asarray(out, dtype=np.float64)


@pytest.fixture(scope="module")
def params(model):
    return model.cast(jnp.float64).noise


@pytest.fixture(scope="module")
def params32(model):
    return model.cast(jnp.float32).noise


# --------------------------------------------------------------------------------------------
# NPD tables

def test_configured_tables_are_the_model_md_tables(params):
    np.testing.assert_array_equal(np.asarray(params.sel.thrust_lbf), THRUSTS)
    np.testing.assert_array_equal(np.asarray(params.sel.level_db), SEL_TABLE)
    np.testing.assert_array_equal(np.asarray(params.lamax.level_db), LAMAX_TABLE)
    np.testing.assert_allclose(10 ** np.asarray(params.sel.log10_dist_m),
                               np.asarray(DISTANCES_FT) * FT, rtol=1e-14)


@pytest.mark.parametrize("which, table", [("sel", SEL_TABLE), ("lamax", LAMAX_TABLE)])
def test_every_npd_entry_is_reproduced(params, which, table):
    t, d = np.meshgrid(THRUSTS, np.asarray(DISTANCES_FT) * FT, indexing="ij")
    got = np.asarray(_npd_level(getattr(params, which), jnp.asarray(t), jnp.asarray(d)))
    assert got.shape == (4, 10)
    np.testing.assert_allclose(got, table, rtol=0, atol=1e-10)


L200 = math.log10(2.0)  # log10(400 / 200)


@pytest.mark.parametrize("thrust, d_ft, expected", [
    # inside: midway in thrust and in log10 distance -> mean of the four corners
    (8500.0, math.sqrt(200 * 400), (102.9 + 98.2 + 103.3 + 98.6) / 4),
    (11500.0, 1000.0, (91.7 + 92.1) / 2),
    (7000.0, 300.0, 102.9 + (98.2 - 102.9) * math.log10(1.5) / L200),
    # thrust below 7 000 lbf: extrapolated from the 7 000 and 10 000 lbf rows
    (4000.0, 630.0, 94.9 - (95.2 - 94.9)),
    (2000.0, 2000.0, 86.1 - (86.3 - 86.1) * 5000 / 3000),
    # thrust above 16 000 lbf: from the 13 000 and 16 000 lbf rows
    (20000.0, 4000.0, 80.9 + (80.9 - 80.6) * 4000 / 3000),
    # distance below 200 ft: from the 200 and 400 ft columns
    (7000.0, 100.0, 102.9 + (102.9 - 98.2)),
    (13000.0, 30.0 / FT, 103.9 + (103.9 - 99.1) * math.log10(200 / (30 / FT)) / L200),
    # distance above 25 000 ft: from the 16 000 and 25 000 ft columns
    (10000.0, 40000.0, 60.1 + (60.1 - 65.2) * math.log10(40000 / 25000) / math.log10(25000 / 16000)),
    # both outside: 20 000 lbf at 100 ft
    (20000.0, 100.0, (104.6 + (104.6 - 99.8)) + ((104.6 + 4.8) - (103.9 + 4.8)) * 4000 / 3000),
])
def test_npd_interpolation_and_extrapolation_by_hand(params, thrust, d_ft, expected):
    got = float(_npd_level(params.sel, jnp.asarray(thrust), jnp.asarray(d_ft * FT)))
    assert got == pytest.approx(expected, abs=1e-10)
    assert got == pytest.approx(npd_hand(SEL_TABLE, thrust, d_ft * FT), abs=1e-10)


@pytest.mark.parametrize("thrust, d_ft", [(2000.0, 98.0), (8000.0, 5000.0), (18000.0, 30000.0),
                                          (14500.0, 150.0), (5000.0, 12000.0)])
def test_lamax_interpolation_by_hand(params, thrust, d_ft):
    got = float(_npd_level(params.lamax, jnp.asarray(thrust), jnp.asarray(d_ft * FT)))
    assert got == pytest.approx(npd_hand(LAMAX_TABLE, thrust, d_ft * FT), abs=1e-10)


# --------------------------------------------------------------------------------------------
# Single segments

@pytest.mark.parametrize("options", [SIMPLE, DOC29], ids=["simple", "doc29"])
def test_long_level_segment_overhead_full_fraction(params, options):
    h = 300.0
    seg = segments([-50000.0, 0.0, h], [50000.0, 0.0, h], 10000.0)
    got = levels(seg, [0.0, 0.0], params, options)[0, 0]
    # F -> 1 (1 - 9e-8), Delta_V = 0; under the track ell = 0 -> Gamma = 0, phi = 90 deg -> dI = 0
    delta_f = 10 * math.log10(fraction(50000.0, 100000.0, h))
    assert delta_f == pytest.approx(0.0, abs=1e-6)
    assert got == pytest.approx(npd_hand(SEL_TABLE, 10000.0, h) + delta_f, abs=1e-9)
    assert delta_i(math.pi / 2) == pytest.approx(0.0, abs=1e-12)


def test_observer_under_segment_start_half_fraction_and_duration(params):
    h = 300.0
    seg_ref = segments([0.0, 0.0, h], [80000.0, 0.0, h], 12000.0, speed_ms=V_REF)
    seg_fast = segments([0.0, 0.0, h], [80000.0, 0.0, h], 12000.0, speed_ms=2 * V_REF)
    full = npd_hand(SEL_TABLE, 12000.0, h)
    half = 10 * math.log10(0.5)
    for options in (SIMPLE, DOC29):
        assert levels(seg_ref, [0.0, 0.0], params, options)[0, 0] == pytest.approx(full + half, abs=1e-7)
        # twice the reference speed halves the exposure: Delta_V = 10 log10(1/2)
        assert levels(seg_fast, [0.0, 0.0], params, options)[0, 0] == pytest.approx(
            full + 2 * half, abs=1e-7)


def _lateral_case(h, ell, mu_deg, heading_deg, thrust=12000.0, speed=1.2 * V_REF):
    """A 120 km level segment through (cx, cy) at heading theta; observers at +-ell sideways."""
    th = math.radians(heading_deg)
    u = np.array([math.cos(th), math.sin(th), 0.0])
    left = np.array([-math.sin(th), math.cos(th)])
    centre = np.array([-20000.0, 5000.0, h])
    half = 60000.0
    seg = segments(centre - half * u, centre + half * u, thrust, speed, math.radians(mu_deg))
    obs = np.array([centre[:2] + ell * left, centre[:2] - ell * left])  # left, right
    return seg, obs, half


@pytest.mark.parametrize("h, ell, mu_deg, heading_deg", [
    (300.0, 500.0, 0.0, 0.0),      # no bank: both sides equal
    (300.0, 500.0, 10.0, 0.0),     # left bank
    (300.0, 500.0, -12.0, 30.0),   # right bank, diagonal track
    (1000.0, 500.0, 15.0, 120.0),  # beta > 50 deg: Lambda = 0
    (300.0, 1500.0, 20.0, 200.0),  # ell > 914 m: Gamma = 1
    (300.0, 500.0, 40.0, -90.0),   # bank beyond phi_C: phi clipped to 0 on the left
])
def test_lateral_attenuation_and_installation_by_hand(params, h, ell, mu_deg, heading_deg):
    thrust, speed = 12000.0, 1.2 * V_REF
    seg, obs, half = _lateral_case(h, ell, mu_deg, heading_deg, thrust, speed)
    got = levels(seg, obs, params, DOC29)[0]
    d = math.hypot(h, ell)
    beta = math.degrees(math.atan2(h, ell))
    phi_c = math.atan2(h, ell)
    mu = math.radians(mu_deg)
    base = (npd_hand(SEL_TABLE, thrust, d) + 10 * math.log10(V_REF / speed)
            + 10 * math.log10(fraction(half, 2 * half, d)))
    for k, s in ((0, +1.0), (1, -1.0)):  # left, right of the direction of flight
        phi = max(phi_c - s * mu, 0.0)
        expected = base + delta_i(phi) - big_gamma(ell) * big_lambda(beta)
        assert got[k] == pytest.approx(expected, abs=1e-9)
    if mu_deg == 0.0:
        assert got[0] == pytest.approx(got[1], abs=1e-9)
    else:
        assert abs(got[0] - got[1]) > 0.01
    simple = levels(seg, obs, params, SIMPLE)[0]
    np.testing.assert_allclose(simple, base, rtol=0, atol=1e-9)


def test_left_bank_lowers_phi_for_a_left_observer(params):
    h, ell, mu = 300.0, 500.0, math.radians(10.0)
    phi_c = math.atan2(h, ell)
    banked, obs, _ = _lateral_case(h, ell, 10.0, 0.0)
    level, _, _ = _lateral_case(h, ell, 0.0, 0.0)
    d_banked = levels(banked, obs, params, DOC29)[0] - levels(level, obs, params, DOC29)[0]
    # left observer: phi = phi_C - mu; right observer: phi = phi_C + mu
    assert d_banked[0] == pytest.approx(delta_i(phi_c - mu) - delta_i(phi_c), abs=1e-9)
    assert d_banked[1] == pytest.approx(delta_i(phi_c + mu) - delta_i(phi_c), abs=1e-9)
    # ... and not the other way round (the two differ by far more than the tolerance)
    assert abs((delta_i(phi_c + mu) - delta_i(phi_c)) - d_banked[0]) > 0.05


def test_inclined_segment_observer_beyond_the_end_foot_point_under_ground(params):
    """Descending segment; the observer is past its end, where the extended line is underground."""
    p1, p2 = np.array([0.0, 0.0, 1000.0]), np.array([10000.0, 0.0, 500.0])
    o = np.array([25000.0, 400.0, 0.0])
    mu = math.radians(5.0)
    thrust, speed = 9000.0, 0.9 * V_REF
    seg = segments(p1, p2, thrust, speed, mu)
    got = levels(seg, o[:2], params, DOC29)[0, 0]
    lam = np.linalg.norm(p2 - p1)
    u = (p2 - p1) / lam
    q = float((o - p1) @ u)
    c = p1 + q * u
    assert q > lam and c[2] < 0.0  # past the end; foot point C under the ground
    d_p = max(float(np.linalg.norm(o - c)), 30.0)
    ell = 400.0  # horizontal distance to the ground track (the x axis)
    s_pt = p1 + min(max(q, 0.0), lam) * u  # nearest point of the segment: P2
    beta = math.degrees(math.atan2(max(s_pt[2], 0.0), ell))
    phi = max(math.atan2(c[2], ell) - (+1.0) * mu, 0.0)  # observer on the left (y > 0)
    assert phi == 0.0
    expected = (npd_hand(SEL_TABLE, thrust, d_p) + 10 * math.log10(V_REF / speed)
                + 10 * math.log10(fraction(q, lam, d_p)) + delta_i(phi)
                - big_gamma(ell) * big_lambda(beta))
    assert got == pytest.approx(expected, abs=1e-8)
    # L_max: shortest distance to the segment (to P2), no duration or fraction correction
    d_s = float(np.linalg.norm(o - p2))
    lmax = float(_lamax_db(seg, jnp.asarray([o[0]]), jnp.asarray([o[1]]), params, DOC29)[0])
    assert lmax == pytest.approx(npd_hand(LAMAX_TABLE, thrust, d_s) + delta_i(phi)
                                 - big_gamma(ell) * big_lambda(beta), abs=1e-9)


def test_thirty_metre_floor(params):
    thrust = 10000.0
    at = {h: levels(segments([-50000.0, 0.0, h], [50000.0, 0.0, h], thrust), [0.0, 0.0], params,
                    SIMPLE)[0, 0] for h in (5.0, 20.0, 40.0)}
    floor = npd_hand(SEL_TABLE, thrust, 30.0)  # extrapolated below the 200 ft column
    assert at[5.0] == pytest.approx(floor, abs=1e-7)
    assert at[20.0] == pytest.approx(floor, abs=1e-7)
    assert at[40.0] == pytest.approx(npd_hand(SEL_TABLE, thrust, 40.0), abs=1e-7)
    assert at[40.0] < floor - 1.0
    # L_max floors the distance to the segment the same way
    seg = segments([-500.0, 0.0, 10.0], [500.0, 0.0, 10.0], thrust)
    lmax = float(_lamax_db(seg, jnp.asarray([0.0]), jnp.asarray([0.0]), params, SIMPLE)[0])
    assert lmax == pytest.approx(npd_hand(LAMAX_TABLE, thrust, 30.0), abs=1e-9)


def test_noise_fraction_floor_and_tiny_fractions(params):
    h, lam, thrust = 10.0, 100.0, 10000.0
    seg = segments([0.0, 0.0, h], [lam, 0.0, h], thrust)
    base = npd_hand(SEL_TABLE, thrust, 30.0)  # d_p = max(10, 30)
    # 1 000 km before the segment: F < (2/pi)(lambda/d)/(1+a1^2)^2 = 1.7e-18, floored at 1e-15
    q = -1.0e6
    a1 = -q / 30.0
    assert (2 / math.pi) * (lam / 30.0) / (1 + a1**2) ** 2 < 1e-15
    got = levels(seg, [q, 0.0], params, SIMPLE)[0, 0]
    assert got == pytest.approx(base - 150.0, abs=1e-9)
    # 10 km before: F = 1.7e-10 is above the floor and must come out without cancellation
    q = -1.0e4
    f = fraction_by_quadrature(q, lam, 30.0)
    assert 1e-11 < f < 1e-9
    got = levels(seg, [q, 0.0], params, SIMPLE)[0, 0]
    assert got == pytest.approx(base + 10 * math.log10(f), abs=1e-6)
    # a zero-length segment contributes F = 0 -> the floor, not NaN
    point = segments([0.0, 0.0, 300.0], [0.0, 0.0, 299.0], thrust)
    point = point._replace(uz=jnp.zeros(1), length_m=jnp.zeros(1))
    for options in (SIMPLE, DOC29):
        got = levels(point, [100.0, 50.0], params, options)[0, 0]
        assert np.isfinite(got) and got < -40.0


def test_doc29_scaled_distance_by_hand(params):
    options = NoiseOptions(model="simple", scaled_distance="doc29")
    h, lam, thrust, speed = 400.0, 1000.0, 9000.0, 0.8 * V_REF
    seg = segments([0.0, 0.0, h], [lam, 0.0, h], thrust, speed)
    got = levels(seg, [-2000.0, 0.0], params, options)[0, 0]  # before the segment, on the track
    # d_lambda from the two NPD levels at d_p, without the duration correction
    le, lm = npd_hand(SEL_TABLE, thrust, h), npd_hand(LAMAX_TABLE, thrust, h)
    d_lam = (2 / math.pi) * V_REF * 10 ** ((le - lm) / 10)
    expected = le + 10 * math.log10(V_REF / speed) + 10 * math.log10(fraction(-2000.0, lam, d_lam))
    assert got == pytest.approx(expected, abs=1e-9)
    assert abs(d_lam - h) > 0.1 * h  # the choice matters here
    dp_level = levels(seg, [-2000.0, 0.0], params, SIMPLE)[0, 0]
    assert abs(got - dp_level) > 0.1


@pytest.mark.slow
def test_split_segment_energy_equals_the_whole(params):
    """F is an integral along the line: the halves' energies add up to the whole's (simple model)."""
    p1, p2 = np.array([-30000.0, 2000.0, 800.0]), np.array([-5000.0, -1000.0, 300.0])
    cuts = np.array([0.0, 0.13, 0.5, 0.77, 1.0])
    pts = p1 + (p2 - p1) * cuts[:, None]
    obs = np.array([[-20000.0, 1500.0], [-40000.0, -3000.0], [0.0, 0.0], [-10000.0, 9000.0]])
    parts = segments(pts[:-1], pts[1:], 11000.0, 0.8 * V_REF)
    whole = segments(p1, p2, 11000.0, 0.8 * V_REF)
    ox, oy = jnp.asarray(obs[:, 0]), jnp.asarray(obs[:, 1])
    sel_parts = np.asarray(_sel_db(parts, ox, oy, params, SIMPLE))
    lev = np.asarray(segment_sel_levels(parts, ox, oy, params, SIMPLE))
    np.testing.assert_allclose(sel_parts, 10 * np.log10(np.sum(10 ** (lev / 10), axis=0)), atol=1e-10)
    np.testing.assert_allclose(sel_parts, np.asarray(_sel_db(whole, ox, oy, params, SIMPLE)),
                               atol=1e-9)
    # L_max is the loudest segment
    lmax_parts = np.asarray(_lamax_db(parts, ox, oy, params, DOC29))
    single = [np.asarray(_lamax_db(segments(pts[i], pts[i + 1], 11000.0, 0.8 * V_REF), ox, oy,
                                   params, DOC29)) for i in range(4)]
    np.testing.assert_allclose(lmax_parts, np.max(single, axis=0), atol=1e-12)


@pytest.mark.parametrize("h, ell, mu_deg, heading_deg", [
    (300.0, 500.0, 10.0, 0.0), (300.0, 500.0, -12.0, 30.0), (1000.0, 500.0, 15.0, 120.0),
    (300.0, 500.0, 40.0, -90.0), (600.0, 3000.0, 24.0, 75.0), (50.0, 120.0, -20.0, 10.0),
])
def test_float32_fast_kernels_match_the_exact_float64_ones(params, params32, h, ell, mu_deg,
                                                           heading_deg):
    seg64, obs, _ = _lateral_case(h, ell, mu_deg, heading_deg)
    seg32 = Segments(*(a.astype(jnp.float32) for a in seg64))
    # observers round the middle and past the ends too
    more = np.concatenate([obs, obs + [70000.0, 0.0], obs - [65000.0, 300.0]])
    for options in (SIMPLE, DOC29):
        exact = levels(seg64, more, params, options)
        fast = levels(seg32, more, params32, options)
        np.testing.assert_allclose(fast, exact, rtol=0, atol=0.01)
    ox, oy = jnp.asarray(more[:, 0], jnp.float32), jnp.asarray(more[:, 1], jnp.float32)
    l32 = np.asarray(_lamax_db(seg32, ox, oy, params32, DOC29), np.float64)
    l64 = np.asarray(_lamax_db(seg64, jnp.asarray(more[:, 0]), jnp.asarray(more[:, 1]), params, DOC29))
    np.testing.assert_allclose(l32, l64, rtol=0, atol=0.01)


def test_make_segments_node_averages():
    k = np.arange(4.0)
    zeros = jnp.zeros(4)
    states = NodeStates(
        t_s=jnp.asarray(k), x_m=jnp.asarray([0.0, 3.0, 3.0, 3.0]), y_m=jnp.asarray([0.0, 4.0, 4.0, 4.0]),
        h_m=jnp.asarray([100.0, 100.0, 100.0, 90.0]), v_i_ms=zeros, v_t_ms=jnp.asarray([80.0, 90.0, 100.0, 110.0]),
        gamma_rad=zeros, chi_rad=zeros, alpha_deg=zeros, mu_rad=jnp.asarray([0.0, 0.2, 0.4, -0.4]),
        thrust_n=jnp.asarray([4.0, 8.0, 12.0, 16.0]) * 1000 * LBF, lift_n=zeros, drag_n=zeros,
        cl=zeros, cd=zeros, configuration=jnp.zeros(4, jnp.int32), flight_time_s=jnp.asarray(3.0))
    seg = jax.jit(make_segments, static_argnums=(1, 2))(states, 4.0, LBF)
    np.testing.assert_allclose(seg.thrust_per_engine_lbf, [1500.0, 2500.0, 3500.0], rtol=1e-12)
    np.testing.assert_allclose(seg.speed_ms, [85.0, 95.0, 105.0])
    np.testing.assert_allclose(seg.mu_rad, [0.1, 0.3, 0.0], atol=1e-15)
    np.testing.assert_allclose(seg.length_m, [5.0, 0.0, 10.0])
    np.testing.assert_allclose(np.stack([seg.ux, seg.uy, seg.uz]),
                               [[0.6, 0.0, 0.0], [0.8, 0.0, 0.0], [0.0, 0.0, -1.0]], atol=1e-15)
    # a vertical segment has no ground track; a zero-length one no direction
    np.testing.assert_allclose(np.stack([seg.uhx, seg.uhy]), [[0.6, 0.0, 0.0], [0.8, 0.0, 0.0]])


def test_options_resolve_config_strings_once():
    """A config string becomes its enum when the options are built; a wrong one fails there."""
    opts = NoiseOptions(model="simple", scaled_distance="doc29")
    assert opts.model is NoiseModel.SIMPLE and opts.scaled_distance is ScaledDistance.DOC29
    assert opts == NoiseOptions(NoiseModel.SIMPLE, ScaledDistance.DOC29)
    assert hash(opts) == hash(NoiseOptions(NoiseModel.SIMPLE, ScaledDistance.DOC29))
    assert opts.model == "simple" and f"{opts.scaled_distance}" == "doc29"  # as the YAML spells it
    assert npd_thrust_kind("corrected") is NPDThrust.CORRECTED
    with pytest.raises(ValueError, match=r"noise.model: unknown value 'doc30' \(known: doc29, simple\)"):
        NoiseOptions(model="doc30")
    with pytest.raises(ValueError, match="noise.scaled_distance: unknown value 'ds'"):
        NoiseOptions(scaled_distance="ds")
    with pytest.raises(ValueError, match="aircraft.npd_thrust: unknown value 'net'"):
        npd_thrust_kind("net")
