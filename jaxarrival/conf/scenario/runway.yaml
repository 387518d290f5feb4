# An arrival to a real runway (docs/model.md section 1's frame on the Earth: jaxarrival.geo). The
# runway frame is an azimuthal equidistant projection centred at the threshold, x along the true
# course. Give the threshold (latitude_deg, longitude_deg, elevation_ft, heading_true_deg) or a
# runway end from an OurAirports-format runways.csv (runways_csv, airport, ident); e.g.
#   scenario.runway.runways_csv=airports/runways.csv scenario.runway.airport=EGLL scenario.runway.ident=27L
# The example below: London Heathrow 27L as OurAirports lists it
# (threshold 51.464957 N, 0.434048 W, 77 ft, 270 deg true).
runway:
  latitude_deg: 51.464957
  longitude_deg: -0.434048
  elevation_ft: 77.0
  heading_true_deg: 270.0
  runways_csv: null   # scenario=ourairports reads the runway from this file instead
  airport: null
  ident: null
  name: EGLL 27L
# Start: a distance from the threshold in a direction relative to the runway read, and a height
# above its threshold, so that it suits any runway: angle_off_centreline_deg is measured at the
# threshold, clockwise seen from above, from the extended centreline on the approach side (the
# landing aircraft's left is positive). 31.9 NM at 11.7 deg: 57.9 km before the threshold and 12 km
# left of the extended centreline, 10 000 ft above the threshold: the paper's start (for EGLL 27L
# 101.7 deg true). Instead of the angle a true bearing_deg, or a fix (latitude_deg, longitude_deg,
# then angle_off_centreline_deg and distance_nm null); instead of h_ft an altitude_ft above MSL.
initial:
  angle_off_centreline_deg: 11.7
  bearing_deg: null
  distance_nm: 31.9
  latitude_deg: null
  longitude_deg: null
  h_ft: 10000.0
  altitude_ft: null
  v_kt: 250.0
# End: the glide-slope intercept on the extended centreline, where a glide path of glide_path_deg
# through threshold_crossing_height_ft over the threshold (ICAO Annex 10: the ILS reference datum,
# 50 ft) reaches intercept_height_ft above the threshold: 11 341 m out for 3 deg, 50 ft, 2 000 ft.
final:
  glide_path_deg: 3.0
  threshold_crossing_height_ft: 50.0
  intercept_height_ft: 2000.0
  v_kt: 148.0
