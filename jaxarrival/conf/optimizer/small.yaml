# @package _global_
# Tiny settings for tests and notebooks (optimizer=small): the default strategy at a size that
# runs in seconds. Not for results.
defaults:
  - ga@optimizer
  - _self_

parameterization:
  order: 4
  nodes: 21
optimizer:
  population_size: 8
  restarts: 2
  generations: 12
  checkpoint_every: 2
  eval_chunk: 2
  polish:
    steps: 5
