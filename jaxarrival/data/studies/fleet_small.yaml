# A small study: two ANP jets on the paper's scenario over two of the built-in maps, two seeds
# each (8 jobs of a few seconds each with these tiny settings; not for results).
#   python -m jaxarrival.study jaxarrival/data/studies/fleet_small.yaml study.workers=2
name: fleet_small
overrides:                   # every job takes these optimize overrides
  - aircraft=anp
  - optimizer=small
  - optimizer.generations=2
  - optimizer.polish.enabled=false
  - pbn.enabled=false
  - figures=false
  - parameterization.nodes=21
axes:                        # the jobs: every combination of these values, the last axis fastest
  aircraft.anp_id: [737800, A320-211]
  population: [case1, case2]
  optimizer.seed: [0, 1]
# output: studies/fleet_small  # the study directory (the default: studies/<name>)
study:                       # how it runs (also study.KEY=VALUE on the command line)
  engine: local              # local, ray or submitit
  workers: 1                 # local: jobs at once (1: in this process)
