# A Ray cluster (pip install hydra-ray-launcher; `ray start --head` or an address below):
#   python -m jaxarrival.optimize -m hydra/launcher=ray population=baseline,case1,case2
defaults:
  - ray
ray:
  init:
    address: null   # null: start a local Ray; "auto" or "ray://host:10001" for a cluster
  remote:
    num_cpus: 4
