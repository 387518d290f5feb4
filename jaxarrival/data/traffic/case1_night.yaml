# A night on the paper's case1 map (docs/traffic.md): 40 arrivals of three types from three
# entry points, 10 000 ft and 250 kt (scenario=paper's initial height and speed), to the
# glide-slope intercept of the paper's runway. Positions in the paper's runway frame, metres.
#   python -m jaxarrival.optimize population=case1 traffic=jaxarrival/data/traffic/case1_night.yaml
routes:
  - name: east                  # the paper's start (eqs. 22-23)
    operation: arrival
    point: {x_m: -57869.0, y_m: 12000.0}
    movements:
      - {aircraft: b747_400, count: 4, hour: 5}   # the paper's table aircraft
      - {aircraft: "737800", count: 8}            # ANP types
      - {aircraft: A320-211, count: 6}
  - name: north                 # the map's northern edge
    operation: arrival
    point: {x_m: -40000.0, y_m: 24000.0}
    movements:
      - {aircraft: b747_400, count: 2}
      - {aircraft: "737800", count: 6}
      - {aircraft: A320-211, count: 4}
  - name: south                 # the map's south-western edge
    operation: arrival
    point: {x_m: -70000.0, y_m: -20000.0}
    movements:
      - {aircraft: b747_400, count: 2, hour: 6}
      - {aircraft: "737800", count: 4}
      - {aircraft: A320-211, count: 4}
