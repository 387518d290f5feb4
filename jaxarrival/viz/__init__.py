"""Every figure of jaxarrival: run directories and notebook data -> matplotlib Figures and PNGs.

The figures are built on :class:`matplotlib.figure.Figure` directly, never through pyplot, so
importing or calling them changes no global matplotlib state (backend, current figure, rcParams)
and needs no display: ``Figure.savefig`` renders PNGs with Agg. Inputs are plain data: dicts of
numpy arrays (as :mod:`jaxarrival.io.rundir`'s readers return them), the decoded ``result.json``,
or paths. This room is the last link of the chain config -> model -> evaluator -> strategy ->
driver -> run directory -> figures (tests/test_layout.py) and reaches back up none of it.

By subject: ``maps`` (ground track, noise maps, population), ``profiles`` (3-D view and the
profiles against the constraints), ``convergence`` (progress and restarts), ``curves`` (NPD and
dose-response), ``fronts`` (a front run's trade-offs), ``run`` (a run directory -> its PNGs),
``style`` (what they share).
"""

from jaxarrival.io.readers import (
    read_convergence_csv,
    read_observers_csv,
    read_result,
    read_trajectory_csv,
)
from jaxarrival.viz.convergence import convergence, restarts_summary
from jaxarrival.viz.curves import dose_response_curves, npd_curves
from jaxarrival.viz.maps import ground_track_map, noise_maps, population_map
from jaxarrival.viz.profiles import limits_from_config, profiles, trajectory_3d
from jaxarrival.viz.fronts import chosen_profiles, chosen_tracks, pareto_front
from jaxarrival.viz.run import RUN_FIGURES, front_routes, save_front_figures, save_run_figures
from jaxarrival.viz.style import CONFIGURATION_COLOURS, FT_PER_M, configuration_colour

__all__ = [
    "CONFIGURATION_COLOURS", "FT_PER_M", "RUN_FIGURES", "chosen_profiles", "chosen_tracks",
    "configuration_colour", "convergence", "dose_response_curves", "front_routes",
    "ground_track_map", "limits_from_config", "noise_maps", "npd_curves", "pareto_front",
    "population_map", "profiles", "read_convergence_csv", "read_observers_csv", "read_result",
    "read_trajectory_csv", "restarts_summary", "save_front_figures", "save_run_figures",
    "trajectory_3d",
]
