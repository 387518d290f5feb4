# python -m jaxarrival.optimize [overrides]      (sweeps: -m population=baseline,case1,case2 ...)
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
  - pbn: default           # the optimum as a PBN procedure (python -m jaxarrival.procedure RUN_DIR)
  - operation: arrival      # after the constraints: operation=departure sets constraints=departure
  - optimizer: refine       # multilevel CMA-ES: orders 6, 9, 12, the best route of any (docs/howto/search.md);
                            # optimizer=cmaes: CMA-ES at parameterization.order alone; optimizer=ga: the paper's GA
  - optional search: ${operation}_${optimizer}  # an operation's own settings of a strategy, where
                            # it has them: conf/search/arrival_refine.yaml, departure_refine.yaml (coarse levels)
  - _self_

traffic: null      # a traffic file: a night's movements on route groups, optimised or
                   # evaluated together (docs/traffic.md)
objective: hsd     # what a traffic run minimises: hsd (people highly sleep disturbed, the metric
                   # Directive 2002/49/EC asks for; it sees how routes share the same people) or
                   # awakenings (expected awakenings, summed over events); the others are reported

objectives: [awakenings]  # two or three of awakenings, fuel_kg, flight_time_s: a Pareto front (README, "Trade-offs");
                          # a traffic run's front: hsd or awakenings with fuel_kg, flight_time_s
pareto:            # used only when objectives lists two or three
  slots: 16        # restarts side by side: the anchor slots minimise one objective alone, each
                   # other one its own weighted (Chebyshev) or capped (epsilon) mix of them
  anchor_slots:    # anchor slots per objective (of those listed in objectives): awakenings over
    awakenings: 4  # a map and fuel are both multimodal (4 restarts of a fuel-only search end
    fuel_kg: 4     # 541-573 kg), so each end gets the single-objective run's 4 restarts; flight
    flight_time_s: 1  # time gets one (README, "Trade-offs")
    hsd: 4         # a night's people highly sleep disturbed (traffic=FILE), as awakenings
  evaluations_per_slot: 20800  # the budget: slots x this (332 800), what each restart of the
                   # single-objective run gets (83 200 / 4); null: optimizer's stop rule alone.
                   # optimizer.generations and max_seconds still stop a front run earlier.
  population_size: null  # each slot's population (null: optimizer.population_size, 32 for CMA-ES)
  scalarisation: chebyshev  # chebyshev or epsilon (README, "Trade-offs": measured)
  archive: 64      # most non-dominated points kept and reported (pareto.csv)
  chosen_points: 4 # front points drawn as ground tracks and profiles (ends, knee, between)
  reference: null  # hypervolume reference point, one value per objective (null: see README)

limits:            # the largest inputs read; a bigger one is refused in one line that says how to
                   # raise the limit (the docs' reliability page, "Size limits")
  max_input_file_mb: 1024.0   # a population CSV, points CSV, ASCII grid, map or trajectory file, MiB
                              # (each is read whole; a GeoTIFF's and a runways.csv's size is free)
  max_observers: 10000000     # observers of a population file: CSV rows, map cells, raster cells with residents
  max_raster_cells: 50000000  # rows x columns a raster's header declares, checked before its cells are read

resume: null       # a previous run's output directory: continue it (same config) in that directory
figures: true      # write the PNG figures
# A runway scenario's run (scenario=runway / ourairports) also writes trajectory.geojson,
# contours.geojson, route.kml and map.html. The contours come from a grid of observers over the
# search box (plus 5 km) at this spacing. Levels are outdoor, dB(A): SEL 75-95 dB is indoor
# 54.5-74.5 dB with noise.indoor_reduction_db = 20.5, where FICAN 1997 gives 2.7 % to 7.8 %
# awakened; the LAmax levels are simply 10 dB lower (change either freely).
geo_outputs:
  contour_step_m: 1000.0
  sel_levels_db: [75.0, 80.0, 85.0, 90.0, 95.0]
  lamax_levels_db: [65.0, 70.0, 75.0, 80.0, 85.0]
  map_html: true   # needs folium (pip install 'jaxarrival[map]')
  figure_view: auto  # the PNG maps: auto (north up on longitude/latitude for a runway scenario,
                     # else the runway frame), geographic, or runway (landing direction to the right)

hydra:
  callbacks:
    sweep_status:     # a sweep with a failed job ends with one line and exit status 2
      _target_: jaxarrival.cli.sweep.SweepStatus
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}_${hydra:runtime.choices.population}_n${parameterization.order}
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra:job.num}_${hydra:runtime.choices.population}_n${parameterization.order}
  job:
    chdir: false
