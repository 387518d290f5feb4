# Path and control constraints checked at every node (MODEL.md section 6). Angle-of-attack ranges
# belong to the flap configurations and thrust limits to the aircraft (conf/aircraft).
bank_max_deg: 25.0
gamma_min_deg: -6.0
gamma_max_deg: 0.0          # no climbing on arrival
flight_time_max_s: null     # optional upper bound on the flight time, off by default
feasibility_tolerance: 1.0e-9
