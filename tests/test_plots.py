"""Tests for jaxarrival.viz: readers round-trip, every figure's titles / labels / aspect, PNGs."""

from __future__ import annotations

import csv
import json
import math
import pathlib

import matplotlib
import numpy as np
import pytest
from matplotlib.figure import Figure

from jaxarrival import viz as plots
from jaxarrival.viz import style
from jaxarrival.errors import InputError

NAMES = ["flaps up, gear up", "flaps 1", "flaps 5", "flaps 10", "flaps 20, gear down"]
K = 21
ROWS, COLS = 4, 6
DX, DY = 10000.0, 5000.0
X_MIN, Y_MAX = -60000.0, 15000.0
TRAJ_COLUMNS = ["t_s", "distance_m", "x_m", "y_m", "h_m", "v_i_kt", "v_t_kt", "gamma_deg", "chi_deg",
                "alpha_deg", "mu_deg", "thrust_per_engine_lbf", "cl", "cd", "configuration",
                "configuration_index", "violation_alpha", "violation_thrust", "violation_bank",
                "violation_gamma"]
OBS_COLUMNS = ["x_m", "y_m", "residents", "sel_db", "lamax_db", "percent_awakened", "awakenings"]
CONV_COLUMNS = ["generation", "restart", "best_feasible", "median_feasible", "feasible_share",
                "best_violation"]


def synthetic_trajectory() -> dict[str, np.ndarray]:
    tau = np.linspace(0.0, 1.0, K)
    x = -57869.0 + (57869.0 - 11341.0) * tau
    y = 12000.0 * (1.0 - tau) + 3000.0 * np.sin(np.pi * tau)
    h = 3048.0 + (609.6 - 3048.0) * tau
    pts = np.stack([x, y, h], 1)
    dist = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    v_i = 250.0 - 102.0 * tau
    idx = np.array([0] * 5 + [1] * 4 + [2] * 4 + [3] * 4 + [4] * 4)
    return {
        "t_s": dist / 120.0, "distance_m": dist, "x_m": x, "y_m": y, "h_m": h,
        "v_i_kt": v_i, "v_t_kt": v_i * (1.0 + 0.15 * (1.0 - tau)), "gamma_deg": -2.0 - np.sin(3 * tau),
        "chi_deg": 5.0 * np.cos(np.pi * tau), "alpha_deg": 3.0 + 6.0 * tau,
        "mu_deg": 15.0 * np.sin(2 * np.pi * tau), "thrust_per_engine_lbf": 8000.0 + 6000.0 * tau,
        "cl": 0.5 + tau, "cd": 0.05 + 0.05 * tau,
        "configuration": np.array([NAMES[i] for i in idx]), "configuration_index": idx,
        "violation_alpha": np.full(K, -0.1), "violation_thrust": np.full(K, -0.2),
        "violation_bank": np.full(K, -math.inf), "violation_gamma": np.linspace(-0.5, 0.01, K),
    }


def synthetic_observers() -> dict[str, np.ndarray]:
    cols_x = X_MIN + DX * (np.arange(COLS) + 0.5)
    rows_y = Y_MAX - DY * (np.arange(ROWS) + 0.5)  # first row northernmost
    gx, gy = np.meshgrid(cols_x, rows_y)
    residents = np.tile([0.0, 3000.0, 6000.0], ROWS * COLS // 3)
    sel = 90.0 - 10.0 * np.log10(1.0 + np.hypot(gx.ravel(), gy.ravel()) / 1000.0)
    pct = 0.0087 * np.clip(sel - 20.5 - 30.0, 0.0, None) ** 1.79
    return {"x_m": gx.ravel(), "y_m": gy.ravel(), "residents": residents, "sel_db": sel,
            "lamax_db": sel - 8.0, "percent_awakened": pct, "awakenings": residents * pct / 100.0}


def synthetic_convergence() -> dict[str, np.ndarray]:
    gen = np.repeat(np.arange(3), 2)
    rst = np.tile(np.arange(2), 3)
    best = np.array([math.inf, 9000.0, 8000.0, 7000.0, 7500.0, 6500.0])
    return {"generation": gen, "restart": rst, "best_feasible": best,
            "median_feasible": np.where(np.isfinite(best), best * 1.3, math.inf),
            "feasible_share": np.array([0.0, 0.1, 0.2, 0.3, 0.5, 0.6]),
            "best_violation": np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0])}


def synthetic_result() -> dict:
    return {
        "awakenings": 1234.5, "flight_time_s": 456.7, "feasible": True,
        "population": {"name": "tiny", "grid_shape": [ROWS, COLS], "cell_dx_m": DX, "cell_dy_m": DY,
                       "extent_m": [X_MIN, X_MIN + COLS * DX, Y_MAX - ROWS * DY, Y_MAX]},
        "scenario": {"initial": {"x_m": -57869.0, "y_m": 12000.0, "h_m": 3048.0},
                     "final": {"x_m": -11341.0, "y_m": 0.0, "h_m": 609.6}},
        "configuration_names": NAMES,
        "restarts": {"awakenings": [1300.0, 1234.5], "feasible": [True, True]},
        "config": {"aircraft": {"thrust_per_engine_min_lbf": 2000.0, "thrust_per_engine_max_lbf": 56750.0,
                                "configurations": [{"alpha_min_deg": 2.0, "alpha_max_deg": 8.5}] * 5},
                   "constraints": {"bank_max_deg": 25.0, "gamma_min_deg": -6.0, "gamma_max_deg": 0.0},
                   "parameterization": {"box": {"x_min_m": -55000.0, "x_max_m": 0.0,
                                                "y_min_m": -5000.0, "y_max_m": 15000.0}}},
    }


def write_csv(path: pathlib.Path, columns: list[str], data: dict[str, np.ndarray]) -> None:
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(columns)
        for i in range(len(data[columns[0]])):
            w.writerow([repr(float(data[c][i])) if isinstance(data[c][i], (float, np.floating))
                        else str(data[c][i]) for c in columns])


@pytest.fixture()
def run_dir(tmp_path) -> pathlib.Path:
    write_csv(tmp_path / "trajectory.csv", TRAJ_COLUMNS, synthetic_trajectory())
    write_csv(tmp_path / "observers.csv", OBS_COLUMNS, synthetic_observers())
    write_csv(tmp_path / "convergence.csv", CONV_COLUMNS, synthetic_convergence())
    (tmp_path / "result.json").write_text(json.dumps(synthetic_result()), encoding="utf-8")
    return tmp_path


def map_axes(fig: Figure):
    """The Axes of a figure that are maps (not colorbars)."""
    return [ax for ax in fig.axes if ax.get_xlabel().startswith("x, along")]


def legend_labels(ax) -> list[str]:
    leg = ax.get_legend()
    return [t.get_text() for t in leg.get_texts()] if leg is not None else []


# --------------------------------------------------------------------------------------------
# Readers


def test_readers_round_trip(run_dir):
    traj = plots.read_trajectory_csv(run_dir / "trajectory.csv")
    ref = synthetic_trajectory()
    assert set(traj) == set(TRAJ_COLUMNS)
    for k in TRAJ_COLUMNS:
        if k == "configuration":
            assert traj[k].dtype.kind == "U"
            assert list(traj[k]) == list(ref[k])  # names with commas survive quoting
        elif k == "configuration_index":
            assert traj[k].dtype == np.int64
            np.testing.assert_array_equal(traj[k], ref[k])
        else:
            assert traj[k].dtype == np.float64
            np.testing.assert_array_equal(traj[k], ref[k])  # -inf included
    obs = plots.read_observers_csv(run_dir)  # a directory works too
    for k, v in synthetic_observers().items():
        np.testing.assert_array_equal(obs[k], v)
    conv = plots.read_convergence_csv(run_dir / "convergence.csv")
    assert conv["generation"].dtype == np.int64 and conv["restart"].dtype == np.int64
    assert math.isinf(conv["best_feasible"][0])
    np.testing.assert_array_equal(conv["best_feasible"], synthetic_convergence()["best_feasible"])
    assert plots.read_result(run_dir) == synthetic_result()


def test_readers_reject_bad_files(tmp_path):
    bad = tmp_path / "trajectory.csv"
    bad.write_text("x_m,y_m\n1,2\n")
    with pytest.raises(InputError, match="h_m"):
        plots.read_trajectory_csv(bad)
    bad.write_text("x_m,y_m,h_m\n1,2\n")
    with pytest.raises(InputError, match="row 1"):
        plots.read_trajectory_csv(bad)
    (tmp_path / "c.csv").write_text("generation,restart,best_feasible\n0.5,0,1\n")
    with pytest.raises(InputError, match="integers"):
        plots.read_convergence_csv(tmp_path / "c.csv")
    (tmp_path / "result.json").write_text("[1, 2]")
    with pytest.raises(InputError, match="JSON object"):
        plots.read_result(tmp_path)
    with pytest.raises(InputError, match="cannot read"):
        plots.read_observers_csv(tmp_path / "missing.csv")


def test_configuration_runs_join_and_colours():
    idx = np.array([0, 0, 1, 1, 1, 4])
    assert style.runs(idx) == [(0, 0, 3), (1, 2, 6), (4, 5, 6)]
    assert [plots.configuration_colour(i) for i in range(5)] == ["red", "gold", "blue", "green", "black"]
    # indices are recovered from names when the index column is missing
    traj = {k: v for k, v in synthetic_trajectory().items() if k != "configuration_index"}
    np.testing.assert_array_equal(style.configuration_indices(traj, NAMES),
                                  synthetic_trajectory()["configuration_index"])


def test_grid_detection(run_dir):
    obs = plots.read_observers_csv(run_dir)
    meta = synthetic_result()["population"]
    rows, cols, extent = style.map_grid(obs, meta)
    assert (rows, cols) == (ROWS, COLS)
    assert extent == pytest.approx((-60.0, 0.0, -5.0, 15.0))
    # without an extent it is rebuilt from the cell centres
    assert style.map_grid(obs, {"grid_shape": [ROWS, COLS]})[2] == pytest.approx(extent)
    # scrambled order is not drawn as a grid
    shuffled = {k: v[::-1] for k, v in obs.items()}
    assert style.map_grid(shuffled, meta) is None
    assert style.map_grid(obs, {"grid_shape": None}) is None


# --------------------------------------------------------------------------------------------
# Figures


def test_trajectory_3d(run_dir):
    traj = plots.read_trajectory_csv(run_dir)
    fig = plots.trajectory_3d(traj, plots.read_observers_csv(run_dir), plots.read_result(run_dir))
    assert isinstance(fig, Figure)
    (ax,) = fig.axes
    assert ax.name == "3d"
    assert "km" in ax.get_xlabel() and "km" in ax.get_ylabel() and "ft" in ax.get_zlabel()
    assert "Trajectory" in ax.get_title() and "tiny" in ax.get_title()
    labels = legend_labels(ax)
    assert labels[:5] == NAMES and {"start", "end", "runway"} <= set(labels)
    # x and y true to scale: box aspect proportional to the axis ranges
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    bx, by, _ = ax.get_box_aspect()
    assert bx / by == pytest.approx((x1 - x0) / (y1 - y0), rel=1e-6)
    assert ax.get_zlim()[1] >= 10000.0
    # colours of the path in the paper's order
    colours = [matplotlib.colors.to_hex(line.get_color()) for line in ax.get_lines()[:5]]
    assert colours == [matplotlib.colors.to_hex(c) for c in plots.CONFIGURATION_COLOURS]


def test_ground_track_map(run_dir):
    fig = plots.ground_track_map(run_dir / "trajectory.csv", run_dir / "observers.csv", run_dir / "result.json")
    (ax,) = map_axes(fig)
    assert ax.get_aspect() == 1.0
    assert "km" in ax.get_xlabel() and "km" in ax.get_ylabel()
    assert ax.get_title().startswith("Ground track")
    assert len(ax.images) == 1 and ax.images[0].get_array().shape == (ROWS, COLS)
    np.testing.assert_allclose(ax.images[0].get_extent(), [-60.0, 0.0, -5.0, 15.0])
    # first row northernmost: the image's first row holds the first COLS observers' residents,
    # coded as categories 0, 1, 2 for 0, 3 000, 6 000 residents
    levels = np.array([0.0, 3000.0, 6000.0])
    np.testing.assert_array_equal(levels[ax.images[0].get_array()[0].astype(int)],
                                  synthetic_observers()["residents"][:COLS])
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels[:5] == NAMES
    assert {"runway", "extended centreline", "start", "end", "search box"} <= set(labels)
    cbar_labels = [a.get_ylabel() for a in fig.axes if a not in map_axes(fig)]
    assert "residents per cell" in cbar_labels


def test_ground_track_without_grid_scatters(run_dir):
    result = synthetic_result()
    result["population"]["grid_shape"] = None
    fig = plots.ground_track_map(synthetic_trajectory(), synthetic_observers(), result)
    (ax,) = map_axes(fig)
    assert not ax.images and ax.collections  # scatter instead of imshow
    assert ax.get_aspect() == 1.0
    # and with no observers at all
    fig = plots.ground_track_map(synthetic_trajectory())
    assert map_axes(fig)[0].get_aspect() == 1.0


def test_profiles(run_dir):
    result = plots.read_result(run_dir)
    fig = plots.profiles(plots.read_trajectory_csv(run_dir), result,
                         plots.limits_from_config(result["config"]))
    assert isinstance(fig, Figure)
    axes = np.array(fig.axes).reshape(6, 2)
    assert axes[-1, 0].get_xlabel() == "distance flown (km)"
    assert axes[-1, 1].get_xlabel() == "time (s)"
    ylabels = [a.get_ylabel() for a in axes[:, 0]]
    for unit in ("(ft)", "(kt)", "(lbf)", "(deg)"):
        assert any(unit in s for s in ylabels)
    assert fig.get_suptitle().startswith("Node histories")
    assert [t.get_text() for t in fig.legends[0].get_texts()] == NAMES
    # distance axis in km: the last distance is the path length
    dist_km = synthetic_trajectory()["distance_m"][-1] / 1e3
    assert max(np.max(line.get_xdata()) for line in axes[0, 0].get_lines()) == pytest.approx(dist_km)
    # idle thrust as a dashed line; rated, far above the curve, only named (the curve stays readable)
    thrust_lines = {tuple(line.get_ydata()) for line in axes[2, 0].get_lines() if line.get_linestyle() == "--"}
    assert (2000.0, 2000.0) in thrust_lines and (56750.0, 56750.0) not in thrust_lines
    assert legend_labels(axes[2, 0]) == ["idle 2,000 lbf", "rated 56,750 lbf (off scale)"]
    assert axes[2, 0].get_ylim()[1] < 20000.0
    bank_lines = {tuple(line.get_ydata()) for line in axes[4, 0].get_lines() if line.get_linestyle() == "--"}
    assert bank_lines == {(25.0, 25.0), (-25.0, -25.0)}
    # altitude in feet
    assert max(np.max(line.get_ydata()) for line in axes[0, 0].get_lines()) == pytest.approx(10000.0, rel=1e-6)


def test_limits_from_config():
    lim = plots.limits_from_config(synthetic_result()["config"])
    assert lim["thrust_per_engine_min_lbf"] == 2000.0 and lim["bank_max_deg"] == 25.0
    assert lim["alpha_ranges_deg"] == [(2.0, 8.5)] * 5
    assert plots.limits_from_config(None) == {}
    assert plots.limits_from_config({"aircraft": {"thrust_per_engine_min_lbf": "x"}}) == {}


def test_noise_maps(run_dir):
    fig = plots.noise_maps(plots.read_observers_csv(run_dir), plots.read_result(run_dir),
                           traj=plots.read_trajectory_csv(run_dir))
    maps = map_axes(fig)
    assert len(maps) == 2
    assert all(ax.get_aspect() == 1.0 for ax in maps)
    assert "SEL" in maps[0].get_title() or "exposure" in maps[0].get_title()
    assert "Awakenings" in maps[1].get_title()
    cbar_labels = [a.get_ylabel() for a in fig.axes if a not in maps]
    assert any("dB(A)" in s for s in cbar_labels) and any("awakenings" in s for s in cbar_labels)
    assert [t.get_text() for t in fig.legends[0].get_texts()][:5] == NAMES
    assert maps[0].get_xlim() == pytest.approx((-60.0, 0.0))
    total = synthetic_observers()["awakenings"].sum()
    assert f"{total:,.0f}" in maps[1].get_title()


def test_convergence(run_dir):
    fig = plots.convergence(plots.read_convergence_csv(run_dir), plots.read_result(run_dir))
    axes = fig.axes
    assert len(axes) == 3
    assert axes[-1].get_xlabel() == "generation"
    assert "awakenings" in axes[0].get_ylabel()
    best_lines = [line for line in axes[0].get_lines() if line.get_linestyle() == "-"]
    assert len(best_lines) == 2  # one per restart
    assert legend_labels(axes[0]) == ["restart 0", "restart 1"]
    # 'inf' (no feasible individual yet) leaves a gap, not a spike
    assert np.isnan(best_lines[0].get_ydata()[0])
    assert "feasible share" in axes[1].get_ylabel()


def test_restarts_summary():
    fig = plots.restarts_summary({"restarts": {"awakenings": [5.0, 3.0, None], "feasible": [True, True, False]}})
    (ax,) = fig.axes
    assert ax.get_xlabel() == "restart" and "awakenings" in ax.get_ylabel()
    assert "best 3" in legend_labels(ax)


def test_npd_curves():
    d = [200, 400, 630, 1000]
    t = [7000, 10000]
    sel = [[102.9, 98.2, 94.9, 91.5], [103.3, 98.6, 95.2, 91.7]]
    fig = plots.npd_curves(d, t, sel, np.array(sel) - 3.0)
    assert len(fig.axes) == 2
    assert all(ax.get_xscale() == "log" and "ft" in ax.get_xlabel() for ax in fig.axes)
    assert "dB(A)" in fig.axes[0].get_ylabel()
    assert legend_labels(fig.axes[0]) == ["7,000 lbf", "10,000 lbf"]
    with pytest.raises(ValueError, match="shape"):
        plots.npd_curves(d, t, [[1.0, 2.0]])


def test_dose_response_curves():
    s = np.linspace(20.0, 110.0, 91)
    fican = lambda v: np.minimum(0.0087 * np.clip(v - 30.0, 0.0, None) ** 1.79, 100.0)  # noqa: E731
    ansi = 100.0 / (1.0 + np.exp(-(-6.8884 + 0.04444 * s)))
    fig = plots.dose_response_curves(s, fican, ansi)
    (ax,) = fig.axes
    assert "dB(A)" in ax.get_xlabel() and "%" in ax.get_ylabel()
    assert legend_labels(ax) == ["FICAN 1997", "ANSI S12.9-2008"]
    np.testing.assert_allclose(ax.get_lines()[0].get_ydata(), fican(s))
    with pytest.raises(ValueError):
        plots.dose_response_curves(s)


def test_population_map(run_dir):
    fig = plots.population_map(run_dir / "observers.csv", run_dir / "result.json")
    (ax,) = map_axes(fig)
    assert ax.get_aspect() == 1.0
    assert "tiny" in ax.get_title() and f"{synthetic_observers()['residents'].sum():,.0f}" in ax.get_title()
    labels = legend_labels(ax)
    assert {"0 residents", "3,000 residents", "6,000 residents", "runway", "start", "end"} <= set(labels)
    assert ax.get_xlim() == pytest.approx((-60.0, 0.0))


def test_population_map_from_population():
    from jaxarrival.populations import builtin_map

    fig = plots.population_map(builtin_map("case1"))
    (ax,) = map_axes(fig)
    assert ax.get_xlim() == pytest.approx((-80.0, 10.0)) and ax.get_ylim() == pytest.approx((-30.0, 30.0))


# --------------------------------------------------------------------------------------------
# Run directory


@pytest.mark.slow
def test_save_run_figures(run_dir, tmp_path):
    paths = plots.save_run_figures(run_dir, dpi=30)
    names = [p.name for p in paths]
    assert names == ["trajectory_3d.png", "ground_track.png", "profiles.png", "noise_maps.png",
                     "convergence.png", "restarts.png"]
    for p in paths:
        assert p.parent == run_dir and p.stat().st_size > 1000
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(run_dir.glob("*.tmp"))
    # without a convergence table that figure is skipped
    (run_dir / "convergence.csv").unlink()
    out = tmp_path / "figs"
    names = [p.name for p in plots.save_run_figures(run_dir, dpi=30, out_dir=out)]
    assert "convergence.png" not in names and "profiles.png" in names
    assert all((out / n).exists() for n in names)


@pytest.mark.slow
def test_no_global_pyplot_state(run_dir, tmp_path):
    """The figures never go through pyplot: no pyplot figure, no rcParams or backend change."""
    import matplotlib
    import matplotlib.pyplot as plt

    before = plt.get_fignums()
    backend = matplotlib.get_backend()
    rc = dict(matplotlib.rcParams)
    figs = [plots.ground_track_map(synthetic_trajectory(), synthetic_observers(), synthetic_result()),
            plots.profiles(synthetic_trajectory(), synthetic_result())]
    plots.save_run_figures(run_dir, dpi=30, out_dir=tmp_path / "figs")
    assert all(f.axes for f in figs)  # real figures were drawn...
    assert plt.get_fignums() == before  # ...none of them through pyplot
    assert matplotlib.get_backend() == backend
    assert dict(matplotlib.rcParams) == rc
