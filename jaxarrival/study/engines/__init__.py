"""Where a study's jobs run: engines behind one small interface, found by name.

An engine is made by its factory from the study's settings, ``ENGINES[name](settings)``, and
has::

    workers: int                                         # jobs it runs at once (progress, time left)
    run(jobs: list[Job], fn) -> Iterator[JobOutcome]     # fn(job) -> JobOutcome, i.e. run_job;
                                                         # outcomes as jobs finish, any order
    close() -> None                                      # give back processes, clusters, ...

``run`` yields one :class:`jaxarrival.study.job.JobOutcome` per job; ``fn`` never raises (a
job's failure is its outcome). The study calls ``close`` when it ends, also on Ctrl-C.

Each engine is one module of this package that registers its factory (:func:`register`):
``local`` (this machine) always; ``ray`` and ``submitit`` where their modules exist. Those are
imported only when chosen, so that a missing optional package is one line, only then.
"""

from __future__ import annotations

import importlib
import importlib.util
from typing import Callable, Iterator, Protocol

from jaxarrival.errors import InputError
from jaxarrival.study.job import Job, JobOutcome

ENGINES: dict[str, Callable] = {}
"""{name: factory(settings: StudySettings) -> Engine}, filled by the engines' modules."""

OPTIONAL = {"ray": "ray", "submitit": "submitit"}
"""Engines in modules of their own that need an optional package: {name: extra of jaxarrival}."""


class Engine(Protocol):
    """What the study needs of an engine (see the module's docstring)."""

    workers: int

    def run(self, jobs: list[Job], fn: Callable[[Job], JobOutcome]) -> Iterator[JobOutcome]: ...

    def close(self) -> None: ...


def register(name: str, factory: Callable) -> Callable:
    """Add an engine under ``name`` (its module calls this when imported); returns ``factory``."""
    ENGINES[name] = factory
    return factory


def known() -> list[str]:
    """The names an engine can be chosen by: the registered ones and the optional modules there."""
    return sorted(set(ENGINES) | {n for n in OPTIONAL if importlib.util.find_spec(f"{__name__}.{n}")})


def get_engine(name: str) -> Callable:
    """The factory of engine ``name``, importing its module if it is an optional one.

    Raises:
        InputError: ``study.engine: unknown engine`` or ``study.engine=ray needs ray (pip install
            'jaxarrival[ray]')``.
    """
    if name not in ENGINES and name in known():
        try:
            importlib.import_module(f"{__name__}.{name}")
        except ImportError as err:
            package = (err.name or OPTIONAL[name]).split(".")[0]
            raise InputError(f"study.engine={name} needs {package} "
                             f"(pip install 'jaxarrival[{OPTIONAL[name]}]')") from None
    if name not in ENGINES:
        raise InputError(f"study.engine: unknown engine {name!r} (known: {', '.join(known())})")
    return ENGINES[name]


from jaxarrival.study.engines import local  # noqa: E402,F401  (registers "local")
