"""Hydra sweep callbacks (``hydra.callbacks`` in ``conf/config.yaml``)."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from hydra.experimental.callback import Callback


class SweepStatus(Callback):
    """Hydra callback (``hydra.callbacks.sweep_status`` in conf/config.yaml): a sweep in which a
    job failed ends with one line naming the failed jobs and exit status 2, after every other job
    has finished (with any launcher: it reads the jobs' ``error.txt`` in the sweep directory)."""

    def on_multirun_start(self, config, **kwargs) -> None:
        self._started = time.time()

    def on_multirun_end(self, config, **kwargs) -> None:
        sweep = Path(str(config.hydra.sweep.dir))
        started = getattr(self, "_started", 0.0) - 1.0
        failed = sorted((p.parent.name for p in sweep.glob("*/error.txt")
                         if p.stat().st_mtime >= started), key=lambda n: (len(n), n))
        if failed:
            first = (sweep / failed[0] / "error.txt").read_text().strip()
            print(f"error: {len(failed)} job(s) of the sweep failed ({', '.join(failed)}); "
                  f"{failed[0]}: {first}", file=sys.stderr)
            sys.exit(2)
