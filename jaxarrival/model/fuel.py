"""Fuel flow from thrust (openap's fuel model) and the fuel burnt along a trajectory.

The fuel flow is openap's (TU Delft open aircraft performance model, ``openap.FuelFlow.at_thrust``,
openap 2.6): with the thrust ratio per engine x = (T / n) / T_max and the smooth limits

    x' = 0.03 + [ln(1 + e^(50 (x - 0.03))) - ln(1 + e^(45 (x - 1.2)))] / ln(1 + e^50),

the flow is  n * scale * (c1 - exp(-c2 (x' e^(c3 x') - ln(c1) / c2)))  kg/s, with c1, c2, c3 the
type's fitted coefficients (openap ``data/fuel/fuel_models.csv``, or its ``default`` row scaled by
the engine's ICAO take-off fuel flow) and T_max the engine's maximum static thrust (openap engine
table). :func:`openap_fuel_params` reads those numbers from the installed openap once, at build
time (from openap's data files); :func:`fuel_flow_kg_s` evaluates the formula in JAX (any dtype, jit/vmap/grad friendly) and is
checked against ``openap.jax.FuelFlow.at_thrust`` in the tests.
"""

from __future__ import annotations

import csv
import functools
import importlib.util
import math
import os
from typing import NamedTuple

import jax
import jax.numpy as jnp
import yaml

from jaxarrival.errors import InputError


class FuelParams(NamedTuple):
    """openap's fuel model of one aircraft type and engine (SI)."""

    c1: float
    c2: float
    c3: float
    scale: float                     # engine fuel-flow scale (1 for the fitted engine)
    max_thrust_per_engine_n: float   # openap engine table, maximum static thrust
    engines: float


def fuel_flow_kg_s(thrust_n: jax.Array, p: FuelParams) -> jax.Array:
    """Fuel flow of all engines, kg/s, at total net thrust ``thrust_n`` (N), any shape.

    openap ``FuelFlow.at_thrust`` (see the module docstring); the thrust ratio is limited smoothly
    to [0.03, 1.2], so an idle or negative thrust burns the idle flow, never a negative one.
    """
    x = (thrust_n / p.engines) / p.max_thrust_per_engine_n
    # log(1 + e^z) as logaddexp(0, z): the same value, no overflow for large z
    x = (jnp.logaddexp(0.0, 50.0 * (x - 0.03)) - jnp.logaddexp(0.0, 45.0 * (x - 1.2))) \
        / math.log1p(math.exp(50.0)) + 0.03
    per_engine = p.scale * (p.c1 - jnp.exp(-p.c2 * (x * jnp.exp(p.c3 * x) - math.log(p.c1) / p.c2)))
    return per_engine * p.engines


def fuel_burnt_kg(flow_kg_s: jax.Array, t_s: jax.Array) -> jax.Array:
    """() fuel burnt, kg: trapezoidal integral of the node fuel flows (K,) over the node times (K,)."""
    return jnp.sum(0.5 * (flow_kg_s[1:] + flow_kg_s[:-1]) * (t_s[1:] - t_s[:-1]))


def _openap_data_dir() -> str:
    """The installed openap's data folder, found without importing openap (which imports pandas:
    seconds of start-up for every command)."""
    spec = importlib.util.find_spec("openap")
    if spec is None or not spec.submodule_search_locations:
        raise InputError("fuel: openap is not installed (pip install openap)")
    return os.path.join(list(spec.submodule_search_locations)[0], "data")


@functools.lru_cache(maxsize=None)
def _openap_aircraft(openap_type: str) -> dict:
    """openap ``prop.aircraft(type)``: its ``data/aircraft/<type>.yml``."""
    path = os.path.join(_openap_data_dir(), "aircraft", f"{openap_type.lower()}.yml")
    if not os.path.isfile(path):
        raise InputError(f"aircraft.openap_type: openap has no aircraft {openap_type!r}")
    with open(path) as fh:
        return yaml.safe_load(fh)


@functools.lru_cache(maxsize=None)
def _openap_engine(name: str) -> dict:
    """openap ``prop.engine(name)``: the first row of ``data/engine/engines.csv`` whose name starts
    with ``name`` (case-insensitive), as openap picks it."""
    with open(os.path.join(_openap_data_dir(), "engine", "engines.csv"), newline="") as fh:
        for row in csv.DictReader(fh):
            if row["name"].upper().startswith(name.strip().upper()):
                return row
    raise InputError(f"aircraft.openap_engine: openap has no engine {name!r}")


@functools.lru_cache(maxsize=None)
def openap_fuel_params(openap_type: str, engine: str | None = None) -> FuelParams:
    """openap's fuel-model numbers for one type and engine, as openap's ``FuelFlow`` builds them
    (openap 2.6 ``fuel.py``: ``_load_fuel_model`` and ``at_thrust``), read from openap's data files.

    Args:
        openap_type: openap ICAO type code (e.g. ``b738``).
        engine: an engine of openap's engine table (None: the type's openap default engine).

    Raises:
        InputError: openap is not installed, or does not know the type or the engine.
    """
    ac = _openap_aircraft(openap_type)
    eng_name = engine or ac["engine"]["default"]
    eng = _openap_engine(eng_name)
    with open(os.path.join(_openap_data_dir(), "fuel", "fuel_models.csv"), newline="") as fh:
        models = {r["typecode"].lower(): r for r in csv.DictReader(fh)}
    key = openap_type.lower() if openap_type.lower() in models else "default"
    row = models[key]
    if key == "default":
        scale = float(eng["ff_to"])
    elif eng_name.upper() != row["engine_type"].upper():
        scale = float(eng["ff_to"]) / float(_openap_engine(row["engine_type"])["ff_to"])
    else:
        scale = 1.0
    return FuelParams(c1=float(row["c1"]), c2=float(row["c2"]), c3=float(row["c3"]), scale=scale,
                      max_thrust_per_engine_n=float(eng["max_thrust"]),
                      engines=float(ac["engine"]["number"]))


def openap_wing_area_m2(openap_type: str) -> float:
    """The type's wing area in openap's aircraft table, m^2."""
    return float(_openap_aircraft(openap_type)["wing"]["area"])


@functools.lru_cache(maxsize=None)
def openap_clean_polar(openap_type: str) -> tuple[float, float]:
    """(C_D0, k) of openap's clean drag polar C_D = C_D0 + k C_L^2 (``openap.Drag(type).polar``:
    its ``data/dragpolar/<type>.yml``)."""
    path = os.path.join(_openap_data_dir(), "dragpolar", f"{openap_type.lower()}.yml")
    if not os.path.isfile(path):
        raise InputError(f"aircraft.openap_type: openap has no drag polar of {openap_type!r}")
    with open(path) as fh:
        clean = yaml.safe_load(fh)["clean"]
    return float(clean["cd0"]), float(clean["k"])
