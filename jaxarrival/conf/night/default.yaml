# A night's traffic (traffic=FILE; docs/traffic.md): the period and its metrics.
period_h: 8.0        # Directive 2002/49/EC annex I: the night period is 8 hours ...
start_hour: 23       # ... 23:00-07:00 by default (a movement's hour must fall in it)
track: shared        # shared: the types of a route fly its ground track, each its own profile;
                     # own: each type its own 3-D path
# How the routes are designed together (jaxarrival/traffic/design.py; docs/traffic.md section 2):
# rounds: first each route alone (optimizer.max_evaluations of its own flights: a one-route
# run's search), then each again with the rest of the night fixed, in turns; the best night of
# any round. joint: one search over the whole night's vector (measured slower, section 7).
design: rounds
rounds: 2            # in all: 1 is each route alone
refine_share: 0.5    # a later round's budget per route, times optimizer.max_evaluations
refine_sigma: 0.02   # its initial step (normalised) around the route's current design, with no
                     # restarts in place (measured on case1's east route, 4 000 evaluations:
                     # 0.02 gains 5.8 %, 0.05 0.7 %, 0.05 with restarts nothing)
# %HSD = a + b L_night + c L_night^2 (Commission Directive (EU) 2020/367, annex III of Directive
# 2002/49/EC, aircraft noise, after WHO 2018), applied where L_night >= lower_db, else 0: 40 dB,
# the lower end of the exposure range of the studies behind it and the WHO guideline value
# (our choice; the directive's noise maps start at 50 dB).
hsd:
  a: 19.4312
  b: -0.9336
  c: 0.0126
  lower_db: 40.0
# objective=hsd (the top-level setting, conf/config.yaml): the search minimises hsd + hsd_tie_break x awakenings, so that routes that
# leave every observer's L_night below hsd.lower_db (HSD 0: the optimised night of case1's
# example does) are still ranked, by their expected awakenings; 1e-6 moves HSD by at most 0.3 of
# a person on the paper maps (a night there wakes under 300 000). Reports give both unweighted.
hsd_tie_break: 1.0e-6
n_above_db: [60.0, 70.0]  # N60, N70: events whose outdoor L_max exceeds these, dB(A)
# Contours (night.png, and contours.geojson in a runway scenario), on the grid of
# geo_outputs.contour_step_m: L_night 40 dB is the WHO 2018 guideline value for aircraft noise at
# night, the directive's noise maps report 50-54, 55-59, ... dB; N-above: at least this many events.
l_night_levels_db: [40.0, 45.0, 50.0, 55.0, 60.0]
n_above_levels: [1.0, 5.0, 10.0, 20.0]
