"""What the command-line entry points share: one-line errors, one-line warnings, exit statuses."""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import warnings
from typing import Callable, Iterator

from jaxarrival.cli.interrupt import Interrupted, InterruptGuard
from jaxarrival.errors import InputError


CACHE_ENV = "JAXARRIVAL_COMPILATION_CACHE"
"""The environment variable naming the folder of compiled kernels (off: ``0``, ``off``, empty)."""


def compilation_cache_dir() -> str | None:
    """The folder in which the commands keep XLA's compiled kernels between runs, or None.

    ``JAXARRIVAL_COMPILATION_CACHE`` names it (``0``, ``off``, ``false`` or empty: no cache);
    unset, it is ``$XDG_CACHE_HOME/jaxarrival/xla`` (``~/.cache/jaxarrival/xla``), unless JAX's
    own ``JAX_COMPILATION_CACHE_DIR`` is set, which JAX then reads itself.
    """
    value = os.environ.get(CACHE_ENV)
    if value is not None:
        value = value.strip()
        return None if value.lower() in ("", "0", "off", "false", "none", "no") else value
    if os.environ.get("JAX_COMPILATION_CACHE_DIR"):
        return None
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "jaxarrival", "xla")


def use_compilation_cache() -> str | None:
    """Keep compiled kernels on disk (:func:`compilation_cache_dir`): a later run, a resume, a
    study's next job or the procedure of a finished run loads them instead of compiling again.

    A kernel loaded from the cache is the executable XLA compiled for the same program, flags
    (``XLA_FLAGS``, so the vector width too), JAX version and device, so results are bit-identical
    with and without it (docs/reliability.md). A folder that cannot be made or written (a
    read-only home) means compiling every time, as a failed write of one entry (a full disk: one
    warning) does; neither stops a run.

    Returns:
        The folder used, or None.
    """
    path = compilation_cache_dir()
    if path is None:
        return None
    try:
        os.makedirs(path, exist_ok=True)
    except OSError:
        return None
    if not os.access(path, os.W_OK | os.X_OK):
        return None
    import jax

    jax.config.update("jax_compilation_cache_dir", path)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    return path


@contextlib.contextmanager
def one_line_warnings() -> Iterator[None]:
    """While a command runs: warnings print as ``warning: <message>``, each message once (a
    warning raised from several places, or in a loop, does not repeat), and JAX logs only
    warnings.

    Both are put back as they were when the command returns (in-process callers, tests and
    notebooks keep their own settings).
    """
    jax_log = logging.getLogger("jax")
    level, fmt, show = jax_log.level, warnings.formatwarning, warnings.showwarning
    seen: set[str] = set()

    def show_once(message, category, filename, lineno, file=None, line=None):
        text = f"{category.__name__}: {message}"
        if text not in seen:
            seen.add(text)
            show(message, category, filename, lineno, file, line)

    jax_log.setLevel(logging.WARNING)
    warnings.formatwarning = lambda message, category, *args, **kwargs: f"warning: {message}\n"
    warnings.showwarning = show_once
    try:
        yield
    finally:
        warnings.formatwarning, warnings.showwarning = fmt, show
        jax_log.setLevel(level)


def run_cli(main: Callable[[list[str]], int], argv: list[str] | None = None) -> None:
    """Run ``main(argv)``: bad input is one line on stderr and exit status 2, never a traceback;
    SIGINT / SIGTERM one line and exit status 130 / 143 (every file written atomically, so none is
    left half-written)."""
    argv = sys.argv[1:] if argv is None else argv
    try:
        with InterruptGuard():
            code = main(argv)
    except InputError as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    except Interrupted as err:
        print(f"interrupted by {err.name}", file=sys.stderr)
        sys.exit(err.exit_status)
    sys.exit(code or 0)
