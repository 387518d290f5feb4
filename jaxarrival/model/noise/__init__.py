"""ECAC Doc 29 segment method: segment levels, SEL and L_max at every observer.

docs/model.md section 8; equation numbers are Doc 29 4th edition, volume 2. The flight path is cut into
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

Documented simplifications (as docs/model.md): segment thrust, speed and bank are the node averages;
no impedance adjustment; no atmospheric-absorption adjustment.

Speed: the (observer x segment) pairs dominate the cost of an evaluation. In float32 the kernels
keep trig and non-integer powers off the pairs: the NPD table is a sum of hinge terms in log10(d)
with per-segment coefficients; atan and atan2 are a polynomial (error below 4e-8 rad); the
depression angle enters through cos(2 phi), built from the angle-difference formulas. In float64
the same formulas use the library's atan2, sin and cos, so the float64 path is the exact reference
and the float32 path its fast twin (tests compare them).

The float32 search evaluator uses :func:`search_sel_db` instead (issue 12): the same model
rearranged so that XLA fuses all the pair arithmetic into one loop (the module ``search``);
:func:`sel_db` stays the reference and the polish's differentiable kernel.

The subjects, one module each: ``npd`` (NPD interpolation), ``options`` (the numbers and the
structural choices), ``segments`` (segment geometry, corrections and the reference SEL / L_max),
``search`` (the fused float32 search kernel). Everything public is importable from here, as it
was when this was one module.
"""

from jaxarrival.model.noise.npd import NPDTable, hinge_coefficients, hinge_level, npd_level, npd_rows
from jaxarrival.model.noise.options import (
    NoiseModel,
    NoiseOptions,
    NoiseParams,
    NPDThrust,
    ScaledDistance,
    npd_thrust_kind,
)
from jaxarrival.model.noise.search import (
    SearchColumns,
    exp2_bits,
    log2_bits,
    recip_bits,
    search_columns,
    search_pair_energy,
    search_sel_db,
)
from jaxarrival.model.noise.segments import (
    TEN_OVER_LN10,
    Segments,
    add_exposure,
    atan2_upper,
    installation_db,
    lamax_db,
    make_segments,
    poly_atan01,
    segment_sel_energy,
    segment_sel_levels,
    sel_db,
)

__all__ = [
    "NPDTable", "NPDThrust", "NoiseModel", "NoiseOptions", "NoiseParams", "ScaledDistance",
    "SearchColumns", "Segments", "TEN_OVER_LN10", "add_exposure", "atan2_upper", "exp2_bits", "hinge_coefficients",
    "hinge_level", "installation_db", "lamax_db", "log2_bits", "make_segments", "npd_level",
    "npd_rows", "npd_thrust_kind", "poly_atan01", "recip_bits", "search_columns",
    "search_pair_energy", "search_sel_db", "segment_sel_energy", "segment_sel_levels", "sel_db",
]
