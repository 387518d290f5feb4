"""``python -m jaxarrival.optimize [overrides]``: the optimiser's command line.

The Hydra app lives in :mod:`jaxarrival.cli.optimize`, the search in
:mod:`jaxarrival.search.driver`; this module only keeps ``python -m jaxarrival.optimize`` working.
"""

from jaxarrival.cli.optimize import main

if __name__ == "__main__":
    main()
