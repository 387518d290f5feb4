"""Unit conversions used at the edges (configuration, NPD tables, reports); SI inside.

docs/model.md: 1 kt = 0.514444 m/s, 1 ft = 0.3048 m, 1 lbf = 4.448222 N.
"""

KT_TO_MS = 0.514444
FT_TO_M = 0.3048
LBF_TO_N = 4.448222
NM_TO_M = 1852.0  # the international nautical mile, exact (used at the edges: scenario distances)
