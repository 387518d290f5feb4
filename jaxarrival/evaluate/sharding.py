"""Rows over devices: the one shard_map + padding that the evaluator, the polish and the search share.

On the CPU jaxarrival asks XLA for one host device per core (``jaxarrival/__init__``); a batch of
rows (trajectories, restarts) is padded to a multiple of the device count with copies of its
first row, split over the devices along the "pop" mesh axis, and trimmed back.
"""

from __future__ import annotations

from typing import Callable, Sequence

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

AXIS = "pop"


def device_list(devices: Sequence | None = None) -> list:
    """The devices to shard over (default: every device of the default backend)."""
    return list(devices) if devices is not None else jax.devices()


def replicated(devices: Sequence | None = None) -> NamedSharding:
    """A sharding that keeps an array whole on every device (the search state's home)."""
    return NamedSharding(Mesh(np.array(device_list(devices)), (AXIS,)), PartitionSpec())


def pad_rows(arrays: Sequence[jax.Array], multiple: int) -> tuple[jax.Array, ...]:
    """Pad each array's leading axis to a multiple of ``multiple`` with copies of its first row."""
    n = arrays[0].shape[0]
    pad = (-n) % multiple
    if not pad:
        return tuple(arrays)
    return tuple(jnp.concatenate([a, jnp.broadcast_to(a[:1], (pad,) + a.shape[1:])])
                 for a in arrays)


def shard_rows(local: Callable, devices: Sequence | None = None, n_out: int = 1) -> Callable:
    """Run ``local`` on each device's share of the rows; pad and trim around it.

    Args:
        local: (rows_local, ...) arrays -> an array or a tuple of ``n_out`` arrays with the same
            leading axis; traced once per device share (under ``jax.shard_map`` when there are
            several devices).
        devices: the devices (default: every device).
        n_out: how many arrays ``local`` returns (1: a single array).

    Returns:
        ``f(*arrays)`` with the same outputs as ``local`` on all rows, for any number of rows.
    """
    devs = device_list(devices)
    n_dev = len(devs)
    if n_dev > 1:
        spec = PartitionSpec(AXIS)
        out_specs = spec if n_out == 1 else (spec,) * n_out
        body = jax.shard_map(local, mesh=Mesh(np.array(devs), (AXIS,)), in_specs=spec,
                             out_specs=out_specs)
    else:
        body = local

    def run(*arrays):
        n = arrays[0].shape[0]
        out = body(*pad_rows(arrays, n_dev))
        return out[:n] if n_out == 1 else tuple(o[:n] for o in out)

    return run
