# Path and control constraints checked at every node (docs/model.md section 6). Angle-of-attack ranges
# belong to the flap configurations and thrust limits to the aircraft (conf/aircraft).
bank_max_deg: 25.0
gamma_min_deg: -6.0
gamma_max_deg: 0.0          # no climbing on arrival
flight_time_max_s: null     # optional upper bound on the flight time, off by default
feasibility_tolerance: 1.0e-9
# Established on the final approach course at the end point (the glide-slope intercept, the final
# approach point): the heading within heading_tolerance_deg of the runway course and the
# flight-path angle in [gamma_min_deg, gamma_max_deg] there. It stands for ICAO Doc 8168
# (PANS-OPS) Vol. I: an aircraft is established on the final approach track before it intercepts
# the glide path (ILS: within half-scale localizer deflection), joining the track at an angle of
# at most 30 deg in the intermediate segment, which is flown level or nearly so, and the glide
# path is intercepted from below. The end point lies on the extended centreline by construction,
# so the lateral part holds; 5 deg is our choice of "aligned": a 5 deg heading error drifts the
# ~225 m of half-scale deflection at an 11 km final approach point in about 2.6 km (40 s at
# 148 kt). The flight-path angle runs from level (0, intercepting from below) to 0.5 deg steeper
# than a 3 deg glide path. enabled: null turns it on for a runway scenario (scenario=runway) and
# off for a runway-frame one (the paper's cases, whose numbers it must not change).
established:
  enabled: null
  heading_tolerance_deg: 5.0
  gamma_min_deg: -3.5
  gamma_max_deg: 0.0
