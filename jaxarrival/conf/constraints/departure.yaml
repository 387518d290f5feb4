# A departure's path and control limits (operation=departure; docs/departures.md). Thrust limits
# are the ratings in force (conf/operation/departure.yaml), lift limits the flaps'.
bank_max_deg: 25.0          # ICAO Doc 8168 (PANS-OPS) vol. II, departure turns: 25 deg above 3 000 ft
gamma_min_deg: 1.8903       # the procedure design gradient 3.3 % (PANS-OPS): atan(0.033) = 1.8903 deg
gamma_max_deg: 20.0         # our bound (the thrust limits bind long before)
flight_time_max_s: null
feasibility_tolerance: 1.0e-9
established:
  enabled: false            # an arrival's (on the final approach course at its end)
  heading_tolerance_deg: 5.0
  gamma_min_deg: -3.5
  gamma_max_deg: 0.0
departure:
  bank_limits:              # PANS-OPS vol. II departure turns: 15 deg below 1 000 ft (305 m),
    - {below_ft: 1000.0, max_deg: 15.0}   # 20 deg from 1 000 to 3 000 ft (915 m), 25 deg above
    - {below_ft: 3000.0, max_deg: 20.0}
  straight_below_ft: 394.0  # PANS-OPS: no turn before 120 m (394 ft) above the field ...
  straight_tolerance_deg: 15.0  # ... a straight departure's track within 15 deg of the runway's
