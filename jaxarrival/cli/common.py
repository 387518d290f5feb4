"""What the command-line entry points share: one-line errors, one-line warnings, exit statuses."""

from __future__ import annotations

import contextlib
import logging
import sys
import warnings
from typing import Callable, Iterator

from jaxarrival.cli.interrupt import Interrupted, InterruptGuard
from jaxarrival.errors import InputError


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
