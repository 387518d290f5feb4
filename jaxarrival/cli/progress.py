"""A single run's progress bar in a terminal: evaluations done of the budget, the best so far,
the time left (rich, where installed: ``pip install 'jaxarrival[study]'``).

Elsewhere (a log file, CI, a notebook's captured stderr) nothing is drawn: the search's log lines
("cmaes | generation 125/400 | ... | 265 evals/s") are the progress there, as they are in a
terminal too.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Callable, Iterator
from typing import Optional, TextIO


@contextlib.contextmanager
def search_progress(stream: Optional[TextIO] = None, live: Optional[bool] = None,
                    width: Optional[int] = None,
                    ) -> Iterator[Optional[Callable[[int, Optional[int], str], None]]]:
    """While a search runs: ``progress(evaluations, total, text)`` drawing a bar, or None.

    Args:
        stream: where to draw (default stderr).
        live: draw (default: whether ``stream`` is a terminal and rich is installed).
        width: the line's width in characters (default: the terminal's).

    Yields:
        The callback for :func:`jaxarrival.search.driver.run_search`'s ``progress``, or None
        when nothing is drawn.
    """
    stream = stream or sys.stderr
    try:
        from rich.console import Console
        from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                                   TimeElapsedColumn, TimeRemainingColumn)
    except ImportError:
        yield None
        return
    if not (stream.isatty() if live is None else live):
        yield None
        return
    console = Console(file=stream, force_terminal=True if live else None, width=width)
    bar = Progress(BarColumn(bar_width=20), MofNCompleteColumn(), TextColumn("evaluations"),
                   TimeElapsedColumn(), TextColumn("left"), TimeRemainingColumn(),
                   TextColumn("{task.description}"), console=console, transient=False)
    task = bar.add_task("search", total=None)

    def progress(evaluations: int, total: Optional[int], text: str) -> None:
        bar.update(task, completed=evaluations, total=total, description=text)

    with bar:
        yield progress
