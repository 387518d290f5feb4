"""Kinds that register themselves: one small registry keyed by (group, name), and the objectives.

A *kind* is one choice of a config group that brings its own settings: a search strategy
(``optimizer.strategy``), an aircraft kind (``aircraft.kind``), ... It is one module and one
YAML file. The module defines the kind's schema (a dataclass) and, at import, registers it::

    register_kind("optimizer", "cmaes", CMAESOptimizerCfg, check=check_cmaes, build=from_config)

The YAML file (``conf/<group>/<option>.yaml``) names the kind in the group's key
(``strategy: cmaes``). The config loader looks the kind up here, and never lists the kinds
itself: where a name is not registered yet, it imports the modules of the group's packages
(each built-in kind registers when its module is imported), so a new module in
``jaxarrival/search/`` is found without an edit anywhere else. A kind defined outside the
package (a notebook, a test, a plug-in) registers the same way, before the config is loaded.

The objectives a run may minimise (``objectives=[...]``) register here too, by name
(:func:`register_objective`; the built-in ones are :mod:`jaxarrival.search.objectives`), so that
the config checks know them without importing the search.

This module is a leaf: it imports nothing of jaxarrival but the error type, so that any room
(model, search, populations) can register into it and the config loader can look kinds up.
"""

from __future__ import annotations

import importlib
import pkgutil
from typing import Any, Callable, NamedTuple, Optional

from jaxarrival.errors import InputError


class Group(NamedTuple):
    """A config group whose options are kinds."""

    name: str                # the group, e.g. "optimizer"
    key: str                 # the field that names the kind, e.g. "strategy"
    default: Optional[str]   # the kind where the key is not given (None: the key is required)
    packages: tuple          # dotted package names whose modules define the built-in kinds


class Kind(NamedTuple):
    """One registered kind."""

    group: str
    name: str
    schema: type                      # the dataclass the group's settings are merged into
    check: Optional[Callable] = None  # (section, whole config) -> None; raises InputError
    build: Optional[Callable] = None  # what the kind builds (a strategy's from_config, ...)


GROUPS: dict[str, Group] = {}
KINDS: dict[tuple[str, str], Kind] = {}
"""What is registered: read them, register through the functions."""

_IMPORTED: set[str] = set()  # packages whose modules have all been imported


def register_group(name: str, key: str, default: Optional[str], packages: tuple = ()) -> Group:
    """Declare a config group of kinds (the loader's schemas do this for the built-in groups)."""
    group = Group(name, key, default, tuple(packages))
    GROUPS[name] = group
    return group


def register_kind(group: str, name: str, schema: type, *, check: Optional[Callable] = None,
                  build: Optional[Callable] = None) -> Kind:
    """Register (or replace) kind ``name`` of ``group``.

    Args:
        group: the config group, e.g. "optimizer".
        name: the kind's name, the value of the group's key in its YAML file.
        schema: the dataclass of the group's settings for this kind.
        check: value checks, ``check(section, config)``, raising a one-line InputError.
        build: what the kind builds (for a strategy: ``from_config(opt, n_free, tol)``).

    Raises:
        ValueError: a group nobody declared, or a schema that is not a dataclass.
    """
    if group not in GROUPS:
        raise ValueError(f"register_kind: unknown group {group!r} (known: {', '.join(sorted(GROUPS))})")
    if not hasattr(schema, "__dataclass_fields__"):
        raise ValueError(f"register_kind: the schema of {group} {name!r} must be a dataclass, "
                         f"got {schema!r}")
    kind = Kind(group, name, schema, check, build)
    KINDS[(group, name)] = kind
    return kind


def import_modules(packages) -> None:
    """Import every module of each package once (what is defined there registers at import)."""
    for package in packages:
        if package in _IMPORTED:
            continue
        _IMPORTED.add(package)
        pkg = importlib.import_module(package)
        for info in pkgutil.iter_modules(pkg.__path__, prefix=f"{package}."):
            importlib.import_module(info.name)


def discover(group: str) -> None:
    """Import every module of the group's packages once (built-in kinds register at import)."""
    import_modules(GROUPS[group].packages)


def kinds(group: str) -> dict[str, Kind]:
    """Every kind of ``group`` by name (built-in ones discovered first)."""
    discover(group)
    return {name: k for (g, name), k in KINDS.items() if g == group}


def lookup(group: str, name: Any) -> Kind:
    """The kind ``name`` of ``group``.

    Raises:
        InputError: an unknown kind, in one line naming the setting and the known kinds.
    """
    if (group, name) not in KINDS:
        discover(group)
    if (group, name) not in KINDS:
        known = ", ".join(sorted(kinds(group)))
        raise InputError(f"{group}.{GROUPS[group].key}: must be one of {known}, got {name!r}")
    return KINDS[(group, name)]


# --------------------------------------------------------------------------------------------
# Objectives (jaxarrival.search.objectives.Objective values, keyed by their ``name``)

OBJECTIVES: dict[str, Any] = {}
"""The registered objectives by name (read it; register through :func:`register_objective`)."""

OBJECTIVE_PACKAGES = ("jaxarrival.search",)
"""Where the built-in objectives are defined (imported once before the first look-up)."""

def register_objective(objective):
    """Register (or replace) an objective under its ``name``; returns it."""
    OBJECTIVES[objective.name] = objective
    return objective


def objectives() -> dict[str, Any]:
    """Every registered objective by name (the built-in ones discovered first)."""
    import_modules(OBJECTIVE_PACKAGES)
    return dict(OBJECTIVES)


def lookup_objective(name: str):
    """The objective ``name``.

    Raises:
        InputError: an unknown objective (one line naming the known ones).
    """
    if name not in OBJECTIVES:
        objectives()
    if name not in OBJECTIVES:
        raise InputError(f"objectives: unknown objective {name!r} (known: {', '.join(OBJECTIVES)})")
    return OBJECTIVES[name]
