# ECAC Doc 29 (4th ed., vol. 2) / ICAO Doc 9911 segment method (docs/model.md section 8).
model: doc29               # doc29: with lateral attenuation and engine installation; simple: without
scaled_distance: dp        # dp: d_lambda = d_p (the paper's table holds SEL only); doc29: from L_E - L_max
reference_speed_kt: 160.0  # V_ref of the duration correction (eq. 4-14)
min_distance_m: 30.0       # floor on the slant distances (Doc 29's recommendation)
noise_fraction_floor: 1.0e-15   # floor on the finite-segment fraction F (-150 dB)
indoor_reduction_db: 20.5  # outdoor-to-indoor, average insulation (paper IV.C)
# NPD, Boeing 747-400 / PW4056, approach (paper table 3 = EASA ANP v2.3 NPD id PW4056).
# Rows: thrust per engine; columns: slant distance. Linear in thrust, linear in log10(distance),
# extrapolated linearly from the nearest two rows or columns.
npd:
  thrusts_lbf: [7000.0, 10000.0, 13000.0, 16000.0]
  distances_ft: [200.0, 400.0, 630.0, 1000.0, 2000.0, 4000.0, 6300.0, 10000.0, 16000.0, 25000.0]
  sel_db:
    - [102.9, 98.2, 94.9, 91.5, 86.1, 80.1, 75.6, 70.5, 65.2, 60.1]
    - [103.3, 98.6, 95.2, 91.7, 86.3, 80.3, 75.8, 70.6, 65.2, 60.1]
    - [103.9, 99.1, 95.7, 92.1, 86.6, 80.6, 76.1, 70.9, 65.6, 60.6]
    - [104.6, 99.8, 96.3, 92.6, 87.0, 80.9, 76.5, 71.4, 66.3, 61.4]
  # LAmax, same engine and operation (EASA ANP v2.3, PW4056 approach).
  lamax_db:
    - [99.8, 92.4, 87.3, 82.0, 74.1, 65.7, 59.6, 52.8, 45.8, 39.1]
    - [99.9, 92.4, 87.3, 82.0, 74.2, 65.8, 59.7, 52.8, 45.8, 39.0]
    - [100.5, 92.9, 87.7, 82.4, 74.5, 66.1, 60.0, 53.1, 46.1, 39.4]
    - [101.4, 93.6, 88.2, 82.9, 74.9, 66.5, 60.4, 53.6, 46.6, 40.0]
# Lateral attenuation (eqs. 4-15 to 4-19, SAE AIR 5662): Gamma(l) Lambda(beta).
# Gamma(l) = gamma_a (1 - exp(-gamma_k_per_m l)) for l <= gamma_l_max_m, else 1;
# Lambda(beta) = lambda_a - lambda_b_per_deg beta + lambda_c exp(-lambda_k_per_deg beta) for
# beta <= lambda_beta_max_deg, else 0.
lateral:
  gamma_a: 1.089
  gamma_k_per_m: 0.00274
  gamma_l_max_m: 914.0
  lambda_a: 1.137
  lambda_b_per_deg: 0.0229
  lambda_c: 9.72
  lambda_k_per_deg: 0.142
  lambda_beta_max_deg: 50.0
# Engine installation, wing-mounted engines (eq. 4-18):
# dI(phi) = 10 log10[(a cos^2 phi + sin^2 phi)^exponent / (b sin^2 2phi + cos^2 2phi)].
installation:
  a: 0.0039
  exponent: 0.062
  b: 0.8786
