"""The search's progress per restart and the spread of the restarts' results."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator
from mpl_toolkits.mplot3d import Axes3D  # noqa: F401

from jaxarrival.viz.style import as_conv, as_result, run_title


def _by_restart(conv: Mapping[str, np.ndarray], key: str) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    gen = np.asarray(conv["generation"])
    rst = np.asarray(conv["restart"])
    vals = np.asarray(conv[key], float)
    out = {}
    for r in np.unique(rst):
        sel = rst == r
        order = np.argsort(gen[sel], kind="stable")
        out[int(r)] = (gen[sel][order], vals[sel][order])
    return out


def convergence(conv, result=None) -> Figure:
    """GA convergence: best feasible awakenings per generation, one line per restart.

    Panels: best feasible awakenings (median of the feasible individuals thin and dashed where the
    table has it; a restart with no feasible individual yet, 'inf', leaves a gap), the feasible
    share of each restart's population, and the best max_violation (symlog, 0 once feasible).

    Args:
        conv: convergence dict or convergence.csv path.
        result: result.json dict or path (title), optional.

    Returns:
        The Figure (2 or 3 Axes sharing the generation axis).
    """
    conv = as_conv(conv)
    result = as_result(result)
    keys = ["best_feasible"] + [k for k in ("feasible_share", "best_violation") if k in conv]
    fig = Figure(figsize=(10, 3.2 * len(keys) + 1.0), layout="constrained")
    axes = fig.subplots(len(keys), 1, sharex=True, squeeze=False)[:, 0]
    restarts = sorted(int(r) for r in np.unique(np.asarray(conv["restart"])))
    palette = [f"C{i % 10}" for i in range(len(restarts))]
    colour = dict(zip(restarts, palette))
    best = _by_restart(conv, "best_feasible")
    median = _by_restart(conv, "median_feasible") if "median_feasible" in conv else {}
    ax = axes[0]
    for r in restarts:
        g, v = best[r]
        ax.plot(g, np.where(np.isfinite(v), v, np.nan), color=colour[r], linewidth=1.8,
                marker="o" if g.size < 30 else None, markersize=3, label=f"restart {r}")
        if r in median:
            gm, vm = median[r]
            ax.plot(gm, np.where(np.isfinite(vm), vm, np.nan), color=colour[r], linewidth=0.8,
                    linestyle="--", alpha=0.6)
    ax.set_ylabel("best feasible awakenings (people)")
    ax.set_title("Best feasible awakenings per generation" + (" (dashed: median of feasible)" if median else ""))
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8, ncol=max(1, math.ceil(len(restarts) / 8)))
    for ax, key in zip(axes[1:], keys[1:]):
        series = _by_restart(conv, key)
        for r in restarts:
            g, v = series[r]
            ax.plot(g, v, color=colour[r], linewidth=1.5, label=f"restart {r}")
        ax.grid(True, alpha=0.3)
        if key == "feasible_share":
            ax.set_ylabel("feasible share (fraction)")
            ax.set_title("Share of feasible individuals")
            ax.set_ylim(-0.03, 1.03)
        else:
            ax.set_ylabel("best max violation (normalised, -)")
            ax.set_title("Smallest constraint violation")
            ax.set_yscale("symlog", linthresh=1e-4)
    axes[-1].set_xlabel("generation")
    axes[-1].xaxis.set_major_locator(MaxNLocator(integer=True))
    fig.suptitle(run_title("GA convergence", result))
    return fig


def restarts_summary(result) -> Figure:
    """Final awakenings of every restart as bars (filled feasible, hatched infeasible).

    Args:
        result: result.json dict or path with restarts.awakenings (R,) and restarts.feasible (R,).

    Returns:
        The Figure (one Axes).
    """
    result = as_result(result)
    rs = result.get("restarts")
    if not isinstance(rs, Mapping) or "awakenings" not in rs:
        raise ValueError("result: no restarts.awakenings")
    awak = np.array([np.nan if v is None else float(v) for v in rs["awakenings"]], dtype=float)
    feas = np.asarray(rs.get("feasible", [True] * awak.size), dtype=bool)
    fig = Figure(figsize=(max(6, 0.6 * awak.size + 3), 4.5), layout="constrained")
    ax = fig.add_subplot()
    xs = np.arange(awak.size)
    shown = np.where(np.isfinite(awak), awak, 0.0)
    ax.bar(xs[feas], shown[feas], color="tab:blue", label="feasible")
    if np.any(~feas):
        ax.bar(xs[~feas], shown[~feas], color="white", edgecolor="tab:red", hatch="//", label="infeasible")
    ok = feas & np.isfinite(awak)
    if np.any(ok):
        ax.axhline(np.min(awak[ok]), color="k", linestyle="--", linewidth=1.0,
                   label=f"best {np.min(awak[ok]):,.0f}")
    ax.set_xticks(xs)
    ax.set_xlabel("restart")
    ax.set_ylabel("awakenings (people)")
    ax.set_title(run_title("Final awakenings per restart", result))
    ax.legend(loc="best", fontsize=8)
    ax.grid(True, axis="y", alpha=0.3)
    return fig
