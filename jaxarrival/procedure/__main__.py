"""``python -m jaxarrival.procedure RUN_DIR``: the procedure command line (:mod:`jaxarrival.cli.procedure`)."""

from jaxarrival.cli.procedure import entry

entry()
