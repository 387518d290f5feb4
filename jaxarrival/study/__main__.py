"""``python -m jaxarrival.study STUDY.yaml [study.KEY=VALUE ...]`` (:mod:`jaxarrival.study.cli`)."""

from jaxarrival.study.cli import entry

if __name__ == "__main__":
    entry()
