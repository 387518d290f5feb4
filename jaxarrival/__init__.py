"""jaxarrival: noise-optimal arrival trajectories (Bernstein paths, Doc 29 noise, FICAN awakenings).

On the CPU, XLA shows one device unless told otherwise; jaxarrival asks for one host device per
core (before JAX is imported) so that the batched evaluator can shard a GA population over every
core. Set ``JAXARRIVAL_CPU_DEVICES=1`` (or your own ``--xla_force_host_platform_device_count`` in
``XLA_FLAGS``) to opt out; it has no effect once JAX has been imported.
"""

import os as _os
import sys as _sys

__version__ = "0.1.0"


def _request_cpu_devices() -> None:
    flags = _os.environ.get("XLA_FLAGS", "")
    if "jax" in _sys.modules or "xla_force_host_platform_device_count" in flags:
        return
    count = _os.environ.get("JAXARRIVAL_CPU_DEVICES") or str(
        len(_os.sched_getaffinity(0)) if hasattr(_os, "sched_getaffinity") else (_os.cpu_count() or 1)
    )
    _os.environ["XLA_FLAGS"] = f"{flags} --xla_force_host_platform_device_count={int(count)}".strip()


_request_cpu_devices()
