"""A night's traffic (``traffic=FILE``; docs/traffic.md): every movement of a night on its route
group, the metrics regulators ask for, and the routes designed together.

- :mod:`jaxarrival.traffic.file`: the traffic file (YAML or CSV): route groups, each an operation,
  an entry or exit point and its movements (aircraft, count, hour);
- :mod:`jaxarrival.traffic.metrics`: the night metrics (L_night, people highly sleep disturbed,
  expected awakenings, N-above, ANSI's awakened-at-least-once), pure ``jax.numpy``;
- :mod:`jaxarrival.traffic.night`: the flights' models, the night's decision vector (shared
  ground tracks, each type's own heights), the fused evaluation of a population of nights and
  the float64 night report;
- :mod:`jaxarrival.traffic.design`: the routes designed in rounds (each alone, then each
  against the rest of the night);
- :mod:`jaxarrival.traffic.run`: the optimisation and evaluation of a traffic config and the
  run directory's files; :mod:`jaxarrival.traffic.geo`: a runway scenario's geographic files.
"""

from jaxarrival.traffic.file import Movement, Route, Traffic, read_traffic
from jaxarrival.traffic.metrics import HSDRelation, NightParams

__all__ = ["HSDRelation", "Movement", "NightParams", "Route", "Traffic", "read_traffic"]
