# International Standard Atmosphere, no wind (paper eqs. 3-4; MODEL.md section 3).
# k(h) = k_coeff * (t0 - lapse * h)^(-exponent), V_T = k(h) V_I, rho = rho0 / k^2.
# dk/dh = lapse * exponent * k_coeff * (t0 - lapse h)^(-exponent - 1)  (0.006496 * 2.128 = 0.013823488).
k_coeff: 171233.0
t0: 288.0
lapse_per_m: 0.006496
exponent: 2.128
rho0_kg_m3: 1.225
g_m_s2: 9.80665
