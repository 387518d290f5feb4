"""What the command-line entry points share: one-line errors, one-line warnings, exit statuses."""

from __future__ import annotations

import contextlib
import logging
import sys
import warnings
from pathlib import Path
from typing import Callable, Iterator

from jaxarrival.cli.interrupt import Interrupted, InterruptGuard
from jaxarrival.errors import InputError
from jaxarrival.io.atomic import atomic_write_text, is_write_error, write_error_words
from jaxarrival.io.readers import CHECKPOINT


def write_error_line(err: OSError, run_dir: Path | None = None) -> str:
    """The one line of a run that could not write a file (a full disk, a file-size limit, a
    read-only or unwritable folder): what failed, and how to go on.

    Every file is written atomically, so those already in the directory are intact; a run
    directory holding a checkpoint is resumed with ``resume=`` once there is room (or it is
    writable, or copied where there is room).
    """
    words = write_error_words(err)
    if run_dir is None:
        return words
    if err.filename:
        with contextlib.suppress(ValueError):
            words = write_error_words(OSError(err.errno, err.strerror,
                                              str(Path(err.filename).relative_to(run_dir))))
    if (Path(run_dir) / CHECKPOINT).is_file():
        hint = (f"the files already there are intact: free space (or make it writable, or copy it "
                f"where there is room) and resume with resume={run_dir}")
    else:
        hint = "no checkpoint yet: free space (or make it writable) and run it again"
    return f"{run_dir}: {words}; {hint}"


@contextlib.contextmanager
def atomic_hydra_files() -> Iterator[None]:
    """While a Hydra app runs: its own ``.hydra/*.yaml`` go through :func:`atomic_write_text`,
    and a disk that refuses them is one line and exit status 2.

    Hydra writes them with a plain ``open()`` (``hydra.core.utils._save_config``): a full disk
    would leave an empty ``config.yaml`` and print a traceback. Hydra without that function is
    left as it is.
    """
    import hydra.core.utils as hydra_utils
    from omegaconf import OmegaConf

    original = getattr(hydra_utils, "_save_config", None)
    if original is None:
        yield
        return

    def save_config(cfg, filename: str, output_dir) -> None:
        try:
            atomic_write_text(Path(output_dir) / filename, OmegaConf.to_yaml(cfg))
        except OSError as err:
            if not is_write_error(err):
                raise
            print(f"error: {Path(output_dir).parent}: {write_error_words(err)}; free space (or make "
                  f"it writable) and run the command again", file=sys.stderr)
            sys.exit(2)

    hydra_utils._save_config = save_config
    try:
        yield
    finally:
        hydra_utils._save_config = original


def quiet_log_write_errors() -> None:
    """A log file that the disk refuses a line drops the line silently, instead of a traceback
    on stderr per line (``logging``'s "--- Logging error ---"): the run's own files fail next and
    say so in one line (:func:`write_error_line`)."""
    for handler in logging.getLogger().handlers:
        if isinstance(handler, logging.FileHandler) and not getattr(handler, "_quiet_writes", False):
            original = handler.handleError

            def handle_error(record, original=original):
                if not is_write_error(sys.exc_info()[1]):
                    original(record)

            handler.handleError = handle_error
            handler._quiet_writes = True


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

    with warnings.catch_warnings():  # the filters and showwarning back as they were, afterwards
        # a kernel the compilation cache could not keep (a full disk, a file-size limit) is
        # compiled again next time: nothing for the run to say, and a full disk is one line
        warnings.filterwarnings("ignore", message="Error writing persistent compilation cache entry")
        jax_log.setLevel(logging.WARNING)
        warnings.formatwarning = lambda message, category, *args, **kwargs: f"warning: {message}\n"
        warnings.showwarning = show_once
        try:
            yield
        finally:
            warnings.formatwarning, warnings.showwarning = fmt, show
            jax_log.setLevel(level)


def run_cli(main: Callable[[list[str]], int], argv: list[str] | None = None) -> None:
    """Run ``main(argv)``: bad input, or a disk that refuses a file, is one line on stderr and
    exit status 2, never a traceback;
    SIGINT / SIGTERM one line and exit status 130 / 143 (every file written atomically, so none is
    left half-written)."""
    argv = sys.argv[1:] if argv is None else argv
    try:
        with InterruptGuard():
            code = main(argv)
    except InputError as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    except OSError as err:
        if not is_write_error(err):
            raise
        print(f"error: {write_error_line(err)}", file=sys.stderr)
        sys.exit(2)
    except Interrupted as err:
        print(f"interrupted by {err.name}", file=sys.stderr)
        sys.exit(err.exit_status)
    sys.exit(code or 0)
