# A Ray cluster (pip install hydra-ray-launcher; `ray start --head` or an address below):
#   python -m jaxarrival.optimize -m hydra/launcher=ray population=baseline,case1,case2
# The plugin's target is named here rather than through `defaults: [ray]`: this file is itself
# hydra/launcher/ray and comes first on the search path, so that default would load this file
# again and again (a RecursionError, with or without the plugin installed).
_target_: hydra_plugins.hydra_ray_launcher.ray_launcher.RayLauncher
ray:
  init:
    address: null   # null: start a local Ray; "auto" or "ray://host:10001" for a cluster
  remote:
    num_cpus: 4
