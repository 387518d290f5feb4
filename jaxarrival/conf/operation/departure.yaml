# @package _global_
# A departure of any ANP jet (docs/departures.md): brake release, the take-off ground roll, the
# climb-out to the exit (scenario.initial: in the paper's frame the arrival's start, 10 000 ft and
# 250 kt; in a runway scenario a bearing and distance or a fix, an altitude, a speed):
#   python -m jaxarrival.optimize operation=departure aircraft=anp aircraft.anp_id=737800 population=case1
# The PANS-OPS limits come with constraints=departure (chosen here); the default search's coarse
# levels with conf/search/departure_refine.yaml.
defaults:
  - override /constraints: departure
operation:
  kind: departure
  stage_length: 1             # ANP stage length (1, 2, ... or M): the take-off weight (Default_weights)
  schedule_profile: DEFAULT   # the ANP departure profile whose steps give the flap schedule by speed
  takeoff_rating: MaxTakeoff  # Doc 29 eq. B-1 rating in force up to the cutback ...
  climb_rating: MaxClimb      # ... and above it
  cutback_height_ft: 1500.0   # above the field: ICAO procedure A's thrust cutback height (the later of
                              # A's and B's; PANS-OPS allows no thrust reduction below 800 ft)
  takeoff_thrust_floor_fraction: 0.75  # below the cutback at least 75 % of the take-off rating (the
                              # least reduced take-off thrust AMC 25-13 allows); above it the idle floor
                              # of aircraft=anp (its IdleApproach rating, or the fleet's)
  runway_length_m: 3000.0     # paper frame only (no runway given): brake release on the reciprocal
                              # runway this far beyond the arrival's threshold (our choice: a 3 km runway)
  takeoff_stall_margin: 1.2   # V_C = C sqrt(W) is 1.2 V_stall (CS-25.107: V2 >= 1.2 V_S)
  stall_margin: 1.3           # a flap without C: its lowest scheduled speed is 1.3 V_stall
  roll_pieces: 16             # noise segments of the ground roll, of equal time
  start_of_roll_directivity: true  # Doc 29 vol. 2 eq. 4-21 behind the start of roll
