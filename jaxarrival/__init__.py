"""jaxarrival: noise-optimal arrival trajectories (Bernstein paths, Doc 29 noise, FICAN awakenings).

On the CPU, XLA shows one device unless told otherwise; jaxarrival asks for one host device per
core so that the batched evaluator can shard a population over every core. XLA reads the request
(``--xla_force_host_platform_device_count`` in ``XLA_FLAGS``) when JAX starts its CPU backend, at
the first JAX computation, not at ``import jax``: so ``import jax`` before ``import jaxarrival`` is
fine. Only if JAX has already computed something is it too late; jaxarrival then says so once
(a :class:`UserWarning` naming the setting) and works on the devices JAX has.

Set ``JAXARRIVAL_CPU_DEVICES=1`` (or your own ``--xla_force_host_platform_device_count`` in
``XLA_FLAGS``) to opt out.

On a CPU with AVX-512, jaxarrival also asks XLA for 512-bit vectors
(``--xla_cpu_prefer_vector_width=512``; XLA's default is 256): the float32 search kernel is
compute-bound and runs about 1.9 times faster with them (README "Benchmarks"); the float64
report numbers are bit-identical either way (checked on the three maps). Set
``JAXARRIVAL_CPU_VECTOR_WIDTH=256`` (or your own ``--xla_cpu_prefer_vector_width``) to opt out.

What the import changed is on record, and can be undone: :data:`XLA_FLAGS_BEFORE` is the
environment's ``XLA_FLAGS`` as it was (None: unset), :data:`XLA_FLAGS_ADDED` the flags jaxarrival
appended (empty when it appended none), and :func:`restore_xla_flags` puts ``XLA_FLAGS`` back as it
was. Like the request itself, the undo takes effect only if it comes before JAX's first
computation (after it, JAX keeps the devices it started with). The import reads
``/proc/cpuinfo`` (:func:`cpu_has_avx512`) and the CPU affinity mask; nothing else.
"""

import os as _os
import sys as _sys
import warnings as _warnings

__version__ = "0.1.0"


def _cpu_count() -> int:
    if hasattr(_os, "sched_getaffinity"):
        return len(_os.sched_getaffinity(0))
    return _os.cpu_count() or 1


def _jax_backend_started() -> bool:
    """Whether JAX has already created its backends (then XLA_FLAGS is read and fixed)."""
    if "jax" not in _sys.modules:
        return False
    try:
        from jax._src import xla_bridge  # late: only when JAX is already imported; never imports it
    except ImportError:  # a JAX without this module: assume the worst
        return True
    return bool(getattr(xla_bridge, "_backends", None))


def cpu_has_avx512() -> bool:
    """Whether the CPU reports AVX-512 Foundation (Linux /proc/cpuinfo; False where unknown)."""
    try:
        with open("/proc/cpuinfo", encoding="ascii", errors="replace") as f:
            for line in f:
                if line.startswith("flags"):
                    return "avx512f" in line.split()
    except OSError:
        pass
    return False


def vector_width_flag() -> str:
    """The --xla_cpu_prefer_vector_width request, or "" (see the module docstring)."""
    width = (_os.environ.get("JAXARRIVAL_CPU_VECTOR_WIDTH") or "").strip()
    if width and not (width.isdigit() and int(width) in (128, 256, 512)):
        _warnings.warn(f"jaxarrival: JAXARRIVAL_CPU_VECTOR_WIDTH must be 128, 256 or 512, got "
                       f"{width!r}; leaving XLA's default", stacklevel=3)
        return ""
    if not width and cpu_has_avx512():
        width = "512"
    return f"--xla_cpu_prefer_vector_width={width}" if width else ""


def _request_cpu_devices() -> tuple[str, ...]:
    """Append the device-count and vector-width requests to XLA_FLAGS; returns what it appended."""
    flags = _os.environ.get("XLA_FLAGS", "")
    if _jax_backend_started():
        if "xla_force_host_platform_device_count" in flags:
            return ()
        count = int(_os.environ.get("JAXARRIVAL_CPU_DEVICES") or _cpu_count())
        if count > 1:
            _warnings.warn(
                f"jaxarrival: JAX had started before jaxarrival was imported, so it keeps the CPU "
                f"devices it has; for one CPU device per core ({count}), set XLA_FLAGS="
                f"--xla_force_host_platform_device_count={count} before the first JAX "
                f"computation, or import jaxarrival first", stacklevel=3)
        return ()
    add = []
    if "xla_force_host_platform_device_count" not in flags:
        count = int(_os.environ.get("JAXARRIVAL_CPU_DEVICES") or _cpu_count())
        add.append(f"--xla_force_host_platform_device_count={count}")
    if "xla_cpu_prefer_vector_width" not in flags:
        add.append(vector_width_flag())
    add = [a for a in add if a]
    _os.environ["XLA_FLAGS"] = " ".join([flags] + add).strip()
    return tuple(add)


def restore_xla_flags() -> None:
    """Put ``XLA_FLAGS`` back as it was before ``import jaxarrival`` (unset if it was unset).

    Effective only before JAX's first computation, when XLA reads the flags; after it, JAX keeps
    the CPU devices it started with (and this says so in a :class:`UserWarning`).
    """
    if XLA_FLAGS_BEFORE is None:
        _os.environ.pop("XLA_FLAGS", None)
    else:
        _os.environ["XLA_FLAGS"] = XLA_FLAGS_BEFORE
    if XLA_FLAGS_ADDED and _jax_backend_started():
        _warnings.warn("jaxarrival: XLA_FLAGS restored, but JAX has already started and keeps the "
                       "devices it has", stacklevel=2)


XLA_FLAGS_BEFORE: str | None = _os.environ.get("XLA_FLAGS")
"""The environment's ``XLA_FLAGS`` before ``import jaxarrival`` changed it (None: it was unset)."""

XLA_FLAGS_ADDED: tuple[str, ...] = _request_cpu_devices()
"""The flags ``import jaxarrival`` appended to ``XLA_FLAGS`` (see the module docstring)."""
