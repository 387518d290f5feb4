"""``python -m jaxarrival.evaluate``: the evaluate command line (:mod:`jaxarrival.cli.evaluate`)."""

from jaxarrival.cli.evaluate import entry

entry()
