"""A study's progress, for a person: jobs done, failed, running and the time left.

In a terminal a live line (rich's progress bar where rich is installed, ``pip install
'jaxarrival[study]'``, else a line redrawn with a carriage return); elsewhere (a log file, CI) one
plain line per finished job::

    study fleet: 3/12 done, 1 failed, 2 running, ~14 min left

The time left is the mean wall time of the jobs finished in this start, times the jobs left,
over the engine's workers.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO


def duration_words(seconds: float) -> str:
    """``~40 s``, ``~14 min``, ``~3.2 h`` (rounded, for a person)."""
    if seconds < 90:
        return f"~{max(1, round(seconds))} s"
    if seconds < 90 * 60:
        return f"~{round(seconds / 60)} min"
    return f"~{seconds / 3600:.1f} h"


class Progress:
    """What a study has done so far, shown as it changes.

    Args:
        name: the study's name. total: its jobs. done, failed: those finished before this start.
        workers: jobs run at once (the engine's). stream: where to write (default stderr).
        live: draw a live line (default: whether ``stream`` is a terminal).
    """

    def __init__(self, name: str, total: int, done: int = 0, failed: int = 0, workers: int = 1,
                 stream: TextIO | None = None, live: bool | None = None) -> None:
        self.name, self.total, self.workers = name, total, max(1, workers)
        self.done, self.failed = done, failed
        self.stream = stream or sys.stderr
        self.live = self.stream.isatty() if live is None else live
        self._walls: list[float] = []
        self._rich = None
        self._width = 0
        self._t0 = time.perf_counter()

    @property
    def left(self) -> int:
        return self.total - self.done - self.failed

    @property
    def running(self) -> int:
        return min(self.workers, self.left)

    def seconds_left(self) -> float | None:
        """The estimate of the time left, s (None before the first job of this start ends)."""
        if not self._walls:
            return None
        return sum(self._walls) / len(self._walls) * self.left / self.workers

    def line(self) -> str:
        """``study NAME: 3/12 done, 1 failed, 2 running, ~14 min left``."""
        parts = [f"{self.done}/{self.total} done"]
        if self.failed:
            parts.append(f"{self.failed} failed")
        if self.left:
            parts.append(f"{self.running} running")
            eta = self.seconds_left()
            parts.append(f"{duration_words(eta)} left" if eta is not None else "time left unknown")
        return f"study {self.name}: " + ", ".join(parts)

    def start(self) -> None:
        """Show the state before the first job of this start."""
        if self.live:
            try:
                from rich.console import Console
                from rich.progress import BarColumn, Progress as RichProgress, TextColumn
            except ImportError:
                pass
            else:
                self._rich = RichProgress(TextColumn("{task.description}"), BarColumn(),
                                          console=Console(file=self.stream), transient=False)
                self._task = self._rich.add_task(self.line(), total=self.total,
                                                 completed=self.done + self.failed)
                self._rich.start()
                return
        self._show()

    def finished(self, status: str, wall_s: float) -> None:
        """One more job finished (``done`` or ``failed``) after ``wall_s`` seconds."""
        if status == "done":
            self.done += 1
        else:
            self.failed += 1
        self._walls.append(float(wall_s))
        self._show()

    def note(self, text: str) -> None:
        """A line of its own (a failed job's reason), above the live line."""
        if self._rich is not None:
            self._rich.console.print(text, markup=False, highlight=False)
        elif self.live:
            self.stream.write("\r" + text.ljust(self._width) + "\n")
            self.stream.flush()
            self._show()
        else:
            print(text, file=self.stream, flush=True)

    def stop(self) -> None:
        """End the live line (the final state stays on screen)."""
        if self._rich is not None:
            self._rich.stop()
            self._rich = None
        elif self.live:
            self.stream.write("\n")
            self.stream.flush()

    def _show(self) -> None:
        text = self.line()
        if self._rich is not None:
            self._rich.update(self._task, description=text, completed=self.done + self.failed)
        elif self.live:
            self.stream.write("\r" + text.ljust(self._width))
            self._width = len(text)
            self.stream.flush()
        else:
            print(text, file=self.stream, flush=True)
