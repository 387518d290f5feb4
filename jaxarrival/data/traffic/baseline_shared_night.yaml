# Sharing the night (docs/traffic.md section 2a): 40 arrivals of three types from the paper's
# start on the uniform baseline map, shared between two tracks half and half. Remove the share
# line to put every movement on one track, or give a respite schedule instead:
#   share: {tracks: 2, respite: [[23, 0, 1, 2], [3, 4, 5, 6]]}   (every movement then needs an hour)
#   python -m jaxarrival.optimize population=baseline traffic=jaxarrival/data/traffic/baseline_shared_night.yaml
routes:
  - name: east                  # the paper's start (eqs. 22-23)
    operation: arrival
    point: {x_m: -57869.0, y_m: 12000.0}
    share: {tracks: 2, split: [1, 1]}
    movements:
      - {aircraft: b747_400, count: 4, hour: 5}   # the paper's table aircraft
      - {aircraft: "737800", count: 20}           # ANP types
      - {aircraft: A320-211, count: 16}
