# A night at a real runway (docs/traffic.md): London Heathrow 27L (scenario=runway's example),
# arrivals from three entry fixes and departures to two exits, by true bearing and geodesic
# distance from the threshold; altitudes above mean sea level (the threshold is at 77 ft).
# The population here is the paper's case1 map laid on the runway frame (a real census raster
# or a points CSV works the same: population=geographic / population=points):
#   python -m jaxarrival.optimize scenario=runway population=case1 traffic=jaxarrival/data/traffic/egll_night.yaml
routes:
  - name: east                  # the paper's start, 31.9 NM at 101.7 deg (scenario=runway's own)
    operation: arrival
    point: {bearing_deg: 101.7, distance_nm: 31.9, altitude_ft: 10077.0}
    movements:
      - {aircraft: "737800", count: 6}
      - {aircraft: A320-211, count: 4, hour: 6}
  - name: north-east
    operation: arrival
    point: {bearing_deg: 75.0, distance_nm: 28.0, altitude_ft: 10077.0}
    movements:
      - {aircraft: "737800", count: 4}
      - {aircraft: "747400", count: 2, hour: 5}
  - name: south-east
    operation: arrival
    point: {bearing_deg: 115.0, distance_nm: 30.0, altitude_ft: 10077.0}
    movements:
      - {aircraft: A320-211, count: 4}
  - name: west                  # departures off 27L: brake release on its threshold, climbing west
    operation: departure
    point: {bearing_deg: 281.7, distance_nm: 31.9, altitude_ft: 10077.0}
    procedure: ICAO_B           # what evaluate flies where no route is given
    movements:
      - {aircraft: "737800", count: 3, hour: 23}
      - {aircraft: A320-211, count: 2}
  - name: south-west
    operation: departure
    point: {bearing_deg: 250.0, distance_nm: 30.0, altitude_ft: 10077.0}
    procedure: ICAO_A
    movements:
      - {aircraft: "737800", count: 2}
