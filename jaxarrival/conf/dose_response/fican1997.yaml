# FICAN 1997 (paper eq. 7): P = coeff (SEL_in - threshold)^exponent percent for SEL_in > threshold,
# else 0, capped at cap_percent.
kind: fican1997
coeff: 0.0087
threshold_db: 30.0
exponent: 1.79
cap_percent: 100.0
