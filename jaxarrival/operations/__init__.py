"""The operations a model flies: each a kind of the ``operation`` config group (one module and
one ``conf/operation/<name>.yaml``, registered at import).

- ``arrival`` (the default): the paper's arrival, the model :func:`jaxarrival.model.build_model`
  builds today (docs/model.md);
- ``departure``: brake release, the take-off ground roll and the climb-out to an exit fix, for any
  ANP jet (docs/departures.md); :mod:`jaxarrival.operations.procedures` flies the ANP default
  departure profiles (ECAC Doc 29 appendix B), the references an optimised departure is
  compared with.
"""
