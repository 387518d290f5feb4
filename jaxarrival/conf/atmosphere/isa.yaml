# International Standard Atmosphere, no wind (paper eqs. 3-4; docs/model.md section 3).
# k(h) = k_coeff * (t0 - lapse * h)^(-exponent), V_T = k(h) V_I, rho = rho0 / k^2.
# dk/dh = lapse * exponent * k_coeff * (t0 - lapse h)^(-exponent - 1)  (0.006496 * 2.128 = 0.013823488).
k_coeff: 171233.0
t0: 288.0
lapse_per_m: 0.006496
exponent: 2.128
rho0_kg_m3: 1.225
g_m_s2: 9.80665
# Pressure ratio and temperature of the ISA troposphere (ECAC Doc 29 vol. 2 appendix B; ICAO Doc
# 7488): delta = p/p0 = (1 - pressure_lapse_per_ft h_ft)^pressure_exponent, T = 15 - 0.0019812 h_ft
# deg C. Used for the corrected net thrust F_n/delta (ANP thrust ratings, the corrected NPD reading).
pressure_lapse_per_ft: 6.8756e-6
pressure_exponent: 5.2559
temperature_sl_c: 15.0
temperature_lapse_c_per_ft: 0.0019812
