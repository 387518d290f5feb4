# An arrival to a runway end read from an OurAirports-format runways.csv (ourairports.com/data,
# public domain: le_*/he_* ends with latitude, longitude, elevation, true heading, displaced
# threshold). Everything else as scenario=runway: the start is placed relative to the runway read
# (scenario.initial.angle_off_centreline_deg, distance_nm, h_ft above its threshold), e.g.
#   scenario=ourairports scenario.runway.runways_csv=runways.csv scenario.runway.airport=EHAM
#   scenario.runway.ident=18R scenario.initial.angle_off_centreline_deg=-20
defaults:
  - runway
  - _self_
runway:
  latitude_deg: null
  longitude_deg: null
  elevation_ft: null
  heading_true_deg: null
  runways_csv: null   # required: the file (a relative path is taken from the working directory)
  airport: null       # required: airport_ident, e.g. EGLL
  ident: null         # required: the runway end landed on, e.g. 27L
  name: null          # default: 'AIRPORT IDENT'
