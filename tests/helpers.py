"""Small builders shared by the GA and polish tests (imported as ``helpers``; tests/ is on the path)."""

from __future__ import annotations

import numpy as np

from jaxarrival.config import load_config
from jaxarrival.model import build_model


def small_model(order: int, nodes: int):
    """The default model at another order and number of nodes."""
    typed, _ = load_config("evaluate", [f"parameterization.order={order}",
                                        f"parameterization.nodes={nodes}"])
    return build_model(typed)


def small_observers(n: int = 30, seed: int = 0) -> np.ndarray:
    """(n, 3) random observers (x_m, y_m, residents) over the approach."""
    rng = np.random.default_rng(seed)
    return np.stack([rng.uniform(-70e3, 0.0, n), rng.uniform(-20e3, 20e3, n),
                     rng.choice([3000.0, 6000.0], n)], axis=1)


def write_small_grid(path) -> None:
    """A 7 x 9 grid of observers (CSV) covering the search box with margin, empty round the runway."""
    import csv

    xs = np.linspace(-80e3, 5e3, 9)
    ys = np.linspace(-30e3, 30e3, 7)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["x_m", "y_m", "residents"])
        for y in ys:
            for x in xs:
                w.writerow([x, y, 0 if abs(x) < 10e3 and abs(y) < 5e3 else 4000])
