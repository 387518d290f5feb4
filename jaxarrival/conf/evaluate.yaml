# python -m jaxarrival.evaluate trajectory=FILE.json output=OUT.json [overrides]
defaults:
  - scenario: paper
  - aircraft: b747_400      # after the scenario: aircraft=anp sets scenario.final.v_kt (its approach speed)
  - atmosphere: isa
  - constraints: default
  - parameterization: default
  - noise: doc29
  - dose_response: fican1997
  - population: baseline
  - night: default         # a traffic run's night period and metrics (traffic=FILE)
  - operation: arrival      # after the constraints: operation=departure sets constraints=departure
  - _self_

traffic: null      # a traffic file: a night's movements on route groups, optimised or
                   # evaluated together (docs/traffic.md)
objective: hsd     # what a traffic run minimises: hsd (people highly sleep disturbed, the metric
                   # Directive 2002/49/EC asks for; it sees how routes share the same people) or
                   # awakenings (expected awakenings, summed over events); the others are reported
limits:            # the largest inputs read; a bigger one is refused in one line that says how to
                   # raise the limit (the docs' reliability page, "Size limits")
  max_input_file_mb: 1024.0   # a population CSV, points CSV, ASCII grid, map or trajectory file, MiB
                              # (each is read whole; a GeoTIFF's and a runways.csv's size is free)
  max_observers: 10000000     # observers of a population file: CSV rows, map cells, raster cells with residents
  max_raster_cells: 50000000  # rows x columns a raster's header declares, checked before its cells are read
trajectory: null   # JSON {"x_m": [...], "y_m": [...], "h_m": [...]}; null: the straight-line default
procedure: null    # aircraft=anp: an ANP procedural profile instead of a trajectory: an arrival's
                   # approach (DEFAULT; docs/ANP_MODEL.md section 8), flown between its end points,
                   # or with operation=departure a departure's (DEFAULT, ICAO_A, ICAO_B) flown
                   # straight out (docs/departures.md)
track: null        # with procedure: fly it along this ground track instead, a CSV of fly-by
                   # waypoints (x_m, y_m or latitude_deg, longitude_deg; radius_m) or a
                   # procedure's waypoints.csv (docs/departures.md section 4)
output: null       # where to write the JSON report; null: print the summary only
precision: float64 # the CLI reports in float64
