"""The model of the paper (docs/model.md): Bernstein paths, ISA atmosphere, the aircraft and its flap
configurations, inverse dynamics, Doc 29 noise, FICAN/ANSI awakenings, feasibility.

``build`` turns the typed configuration into the :class:`Model` bundle the kernels take.
"""

from jaxarrival.model.build import Model, SearchBox, build_model

__all__ = ["Model", "SearchBox", "build_model"]
