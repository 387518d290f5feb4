"""The commands keep XLA's compiled kernels on disk, so that a later run loads them.

Every command (optimise, evaluate, procedure, a study's jobs) compiles its kernels when it
starts: 4-5 s for the float64 evaluator and the procedure's solver alone, more for the search.
JAX's persistent compilation cache keeps each executable in a folder, keyed by the program,
the XLA flags (so the vector width too), the JAX version and the device: a kernel loaded from it
computes the same bits as one compiled afresh (``tests/test_compilation_cache.py``).

The folder (:func:`compilation_cache_dir`): ``JAXARRIVAL_COMPILATION_CACHE=DIR``, or by default
``$XDG_CACHE_HOME/jaxarrival/xla`` (``~/.cache/jaxarrival/xla``); ``0``, ``off``, ``false``,
``none``, ``no`` or empty: none. Where only JAX's own ``JAX_COMPILATION_CACHE_DIR`` is set, JAX
uses that folder as it documents. A folder that cannot be made or written means compiling every
time; neither stops a run.

JAX writes an entry in place, so a kill or a full disk in the middle of a write would leave a
cut entry that JAX warns about at every later start and never writes again.
:func:`write_entries_atomically` has its cache write each entry to a temporary file in the
folder and rename it into place (POSIX rename is atomic), and rewrite an entry it compiled
again because it could not read it: a cut entry cannot appear, and a damaged one mends itself.
Temporaries left by a kill are removed at the next start.
"""

from __future__ import annotations

import os
import secrets
import time
from pathlib import Path

CACHE_ENV = "JAXARRIVAL_COMPILATION_CACHE"
"""The environment variable naming the folder of compiled kernels (``off``: none)."""

OFF = ("", "0", "off", "false", "none", "no")
TEMPORARY = ".jaxarrival-entry-"
"""How this module's temporary entries begin (the rest is random, then ``.tmp``)."""
STALE_S = 3600.0
"""A temporary entry older than this is left over from a killed process and removed."""
MAX_SIZE_BYTES = 4 * 2**30
"""The most the default folder holds where JAX can lock it (filelock installed): the least
recently used entries go first. Without filelock JAX keeps every entry (delete the folder at any
time: it only costs compiling again)."""


def default_cache_dir() -> str:
    """``$XDG_CACHE_HOME/jaxarrival/xla``, or ``~/.cache/jaxarrival/xla``."""
    root = os.environ.get("XDG_CACHE_HOME", "").strip() or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(root, "jaxarrival", "xla")


def compilation_cache_dir() -> str | None:
    """The folder in which the commands keep compiled kernels, or None (module docstring):
    ``JAXARRIVAL_COMPILATION_CACHE``, else the default folder unless ``JAX_COMPILATION_CACHE_DIR``
    names JAX's own."""
    value = os.environ.get(CACHE_ENV)
    if value is None:
        return None if os.environ.get("JAX_COMPILATION_CACHE_DIR") else default_cache_dir()
    value = value.strip()
    return None if value.lower() in OFF else value


def use_compilation_cache() -> str | None:
    """Keep compiled kernels on disk (module docstring): a later run, a resume, a study's next
    job or the procedure of a finished run loads them instead of compiling again.

    Returns:
        The folder used, or None (none asked for, JAX's own folder, or one that cannot be used).
    """
    import jax

    path = compilation_cache_dir()
    if path is None:
        if os.environ.get("JAX_COMPILATION_CACHE_DIR"):
            write_entries_atomically()  # JAX's own folder: its entries written safely too
        return None
    try:
        os.makedirs(path, exist_ok=True)
    except OSError:
        return None
    if not os.access(path, os.W_OK | os.X_OK) or not write_entries_atomically():
        return None
    remove_stale_temporaries(path)
    jax.config.update("jax_compilation_cache_dir", path)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    if os.environ.get(CACHE_ENV) is None and os.environ.get("JAX_COMPILATION_CACHE_MAX_SIZE") is None:
        try:
            import filelock  # noqa: F401  (JAX locks a folder with a size limit through it)
        except ImportError:
            pass
        else:
            jax.config.update("jax_compilation_cache_max_size", MAX_SIZE_BYTES)
    return path


def remove_stale_temporaries(path: str) -> None:
    """Remove the temporary entries a killed process left in ``path`` (older than STALE_S)."""
    now = time.time()
    try:
        names = os.listdir(path)
    except OSError:
        return
    for name in names:
        if name.startswith(TEMPORARY) and name.endswith(".tmp"):
            full = os.path.join(path, name)
            try:
                if now - os.path.getmtime(full) > STALE_S:
                    os.unlink(full)
            except OSError:
                pass


def _write_atomically(target: Path, value: bytes) -> None:
    """Write ``value`` to a new temporary beside ``target`` (mode 0666 less the umask, as JAX's
    own entries: a folder shared among a group stays readable) and rename it into place."""
    while True:
        tmp = str(target.parent / f"{TEMPORARY}{secrets.token_hex(8)}.tmp")
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
            break
        except FileExistsError:
            continue
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(value)
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def write_entries_atomically() -> bool:
    """Have JAX's file cache write each entry through a temporary file renamed into place
    (module docstring). True where that is in force; False where this JAX's cache is not the
    one this was written for (then the commands keep no cache of their own).

    JAX calls ``put`` only for a kernel it has just compiled: none was in the folder, or the one
    there could not be read. The entry is then written whatever is there (the same executable
    from another process, or a damaged one); the size limit and its lock are JAX's own.
    """
    try:
        from jax._src import lru_cache
    except ImportError:
        return False
    cls = getattr(lru_cache, "LRUCache", None)
    suffix, atime = getattr(lru_cache, "_CACHE_SUFFIX", None), getattr(lru_cache, "_ATIME_SUFFIX", None)
    if cls is None or not isinstance(suffix, str) or not isinstance(atime, str) \
            or not hasattr(cls, "_evict_if_needed"):
        return False
    if getattr(cls.put, "_jaxarrival_atomic", False):
        return True
    original = cls.put

    def put(self, key: str, value: bytes) -> None:
        path = getattr(self, "path", None)
        if not key or not isinstance(path, Path) or (self.eviction_enabled and len(value) > self.max_size):
            return original(self, key, value)  # JAX's own answer: an error, a warning, another file system
        if self.eviction_enabled:
            self.lock.acquire(timeout=self.lock_timeout_secs)
        try:
            if self.eviction_enabled:
                self._evict_if_needed(additional_size=len(value))
            _write_atomically(path / f"{key}{suffix}", value)
            if self.eviction_enabled:
                _write_atomically(path / f"{key}{atime}", time.time_ns().to_bytes(8, "little"))
        finally:
            if self.eviction_enabled:
                self.lock.release()

    put._jaxarrival_atomic = True
    cls.put = put
    return True
