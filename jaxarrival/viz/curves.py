"""The model's curves: the NPD table and the dose-response relations."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d import Axes3D  # noqa: F401

# --------------------------------------------------------------------------------------------
# Notebook figures


def npd_curves(distances_ft, thrusts_lbf, sel_db, lamax_db=None) -> Figure:
    """NPD curves: SEL (and L_Amax) against slant distance, one line per thrust, log distance axis.

    Args:
        distances_ft: (D,) tabulated distances, ft.
        thrusts_lbf: (T,) tabulated thrusts per engine, lbf.
        sel_db: (T, D) SEL, dB(A) (docs/model.md §8 table).
        lamax_db: (T, D) L_Amax, dB(A), optional (a second panel).

    Returns:
        The Figure (1 or 2 Axes).
    """
    d = np.asarray(distances_ft, float)
    t = np.asarray(thrusts_lbf, float)
    tables = [("SEL", np.asarray(sel_db, float))]
    if lamax_db is not None:
        tables.append(("L_Amax", np.asarray(lamax_db, float)))
    for name, tab in tables:
        if tab.shape != (t.size, d.size):
            raise ValueError(f"npd_curves: {name} table has shape {tab.shape}, expected "
                             f"(thrusts, distances) = {(t.size, d.size)}")
    fig = Figure(figsize=(6.5 * len(tables), 5), layout="constrained")
    axes = fig.subplots(1, len(tables), sharey=True, squeeze=False)[0]
    colours = [f"C{i % 10}" for i in range(t.size)]
    for ax, (name, tab) in zip(axes, tables):
        for i in range(t.size):
            ax.plot(d, tab[i], marker="o", markersize=3, color=colours[i], label=f"{t[i]:,.0f} lbf")
        ax.set_xscale("log")
        ax.set_xlabel("slant distance (ft)")
        ax.set_ylabel(f"{name} (dB(A))")
        ax.set_title(f"{name} against distance")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(title="thrust per engine", fontsize=8)
    fig.suptitle("Noise-power-distance curves")
    return fig


def _curve_values(curve, sel_in: np.ndarray, name: str) -> np.ndarray:
    v = curve(sel_in) if callable(curve) else curve
    v = np.asarray(v, float)
    if v.shape != sel_in.shape:
        raise ValueError(f"dose_response_curves: {name} has shape {v.shape}, expected {sel_in.shape}")
    return v


def dose_response_curves(sel_in_db, fican=None, ansi=None, curves: Mapping[str, Any] | None = None) -> Figure:
    """Percent awakened against indoor SEL, as in the paper's figure 2.

    Each curve is either an array over ``sel_in_db`` or a function of it (e.g.
    ``lambda s: np.asarray(cost.percent_awakened(s, DoseResponse(), "fican1997"))``).

    Args:
        sel_in_db: (M,) indoor SEL, dB(A).
        fican: FICAN 1997 curve (solid), optional.
        ansi: ANSI 2008 curve (dashed), optional.
        curves: more curves, {label: array or function}.

    Returns:
        The Figure (one Axes).
    """
    sel_in = np.asarray(sel_in_db, float)
    items: list[tuple[str, Any, str]] = []
    if fican is not None:
        items.append(("FICAN 1997", fican, "-"))
    if ansi is not None:
        items.append(("ANSI S12.9-2008", ansi, "--"))
    for label, curve in (curves or {}).items():
        items.append((str(label), curve, "-."))
    if not items:
        raise ValueError("dose_response_curves: pass fican, ansi or curves")
    fig = Figure(figsize=(7.5, 5), layout="constrained")
    ax = fig.add_subplot()
    for i, (label, curve, style) in enumerate(items):
        ax.plot(sel_in, _curve_values(curve, sel_in, label), linestyle=style, color=f"C{i}",
                linewidth=2.0, label=label)
    ax.set_xlabel("indoor sound exposure level, SEL_in (dB(A))")
    ax.set_ylabel("percent awakened (%)")
    ax.set_title("Dose-response: percent of awakenings against indoor SEL")
    ax.set_xlim(float(np.min(sel_in)), float(np.max(sel_in)))
    ax.set_ylim(bottom=0.0)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left")
    return fig
