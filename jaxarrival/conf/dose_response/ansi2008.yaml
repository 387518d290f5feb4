# ANSI/ASA S12.9-2008 Part 6 (paper eq. 8): P = 100 / (1 + exp(-z)), z = intercept + slope SEL_in.
kind: ansi2008
intercept: -6.8884
slope_per_db: 0.04444
