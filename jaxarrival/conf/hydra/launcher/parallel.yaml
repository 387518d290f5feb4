# Jobs of a sweep in parallel processes on one machine (hydra-joblib-launcher):
#   python -m jaxarrival.optimize -m hydra/launcher=parallel population=baseline,case1
# Each job uses every core it is given; on a 2-core machine two jobs share them.
defaults:
  - joblib
n_jobs: 2
