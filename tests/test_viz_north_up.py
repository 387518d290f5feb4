"""The maps of a runway scenario north up on longitude and latitude (issue 26), the runway-frame
view as an option, the population data's extent, and the population's short label."""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest
from matplotlib.collections import PathCollection, QuadMesh

from jaxarrival.geo.frame import RunwayFrame
from jaxarrival.viz import chosen_tracks, ground_track_map, noise_maps, population_map, trajectory_3d
from jaxarrival.viz.procedure import procedure_figure
from jaxarrival.viz.run import save_run_figures
from jaxarrival.viz.style import frame_of, population_label, run_title

RUNWAY = {"name": "EHAM 18R", "airport": "EHAM", "ident": "18R", "latitude_deg": 52.3552,
          "longitude_deg": 4.7113, "elevation_ft": -13.0, "elevation_m": -3.9624,
          "course_true_deg": 183.0, "displaced_threshold_ft": 886.0, "source": "test"}
FRAME = RunwayFrame(52.3552, 4.7113, -3.9624, 183.0, "EHAM 18R")
ROWS, COLS, DX = 3, 4, 5000.0
X_MIN, Y_MAX = -20000.0, 7500.0
RING = [[-20000.0, -7500.0], [0.0, -7500.0], [0.0, 7500.0], [-20000.0, 7500.0], [-20000.0, -7500.0]]
POPULATION_FILE = "/data/census/worldpop_ams_1km.tif"


def trajectory(k: int = 9) -> dict[str, np.ndarray]:
    tau = np.linspace(0.0, 1.0, k)
    return {"x_m": -18000.0 + 15000.0 * tau, "y_m": 4000.0 * (1.0 - tau), "h_m": 1500.0 - 1200.0 * tau,
            "configuration_index": (tau > 0.5).astype(int)}


def observers() -> dict[str, np.ndarray]:
    gx, gy = np.meshgrid(X_MIN + DX * (np.arange(COLS) + 0.5), Y_MAX - DX * (np.arange(ROWS) + 0.5))
    res = np.tile([0.0, 100.0, 300.0], ROWS * COLS // 3)
    sel = 80.0 - gx.ravel() / 1e3
    return {"x_m": gx.ravel(), "y_m": gy.ravel(), "residents": res, "sel_db": sel,
            "awakenings": res * 0.01}


def result(runway: bool = True, footprint: bool = False, name: str = POPULATION_FILE) -> dict:
    pop = {"name": name, "grid_shape": [ROWS, COLS],
           "extent_m": [X_MIN, X_MIN + COLS * DX, Y_MAX - ROWS * DX, Y_MAX]}
    if footprint:
        pop["footprint_m"] = RING
    out = {"awakenings": 12.0, "flight_time_s": 300.0, "feasible": True, "population": pop,
           "configuration_names": ["clean", "landing"]}
    if runway:
        out["runway"] = dict(RUNWAY)
    return out


def plotted(line) -> tuple[np.ndarray, np.ndarray]:
    return np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)


def map_axes(fig):
    return [ax for ax in fig.axes if ax.get_xlabel().startswith(("longitude", "x, along"))]


def test_population_label_is_the_base_name():
    assert population_label(POPULATION_FILE) == "worldpop_ams_1km.tif"
    assert population_label(r"C:\census\ghs_pop.tif") == "ghs_pop.tif"
    assert population_label("case1") == "case1"
    assert population_label(None) == ""
    title = run_title("Ground track", result())
    assert "worldpop_ams_1km.tif" in title and "/data/census" not in title


def test_frame_of_builds_the_runway_frame():
    assert frame_of(result()) == FRAME
    assert frame_of(result(runway=False)) is None
    no_metres = result()
    del no_metres["runway"]["elevation_m"]
    assert frame_of(no_metres).elevation_m == pytest.approx(-13.0 * 0.3048)
    with pytest.raises(ValueError, match="course_true_deg"):
        frame_of({"runway": {"latitude_deg": 52.0, "longitude_deg": 4.0}})


def test_ground_track_is_north_up_on_longitude_and_latitude():
    traj = trajectory()
    north_x, north_y = FRAME.bearing_distance(0.0, 5000.0)  # 5 km due north of the threshold
    traj["x_m"][-1], traj["y_m"][-1] = north_x, north_y
    fig = ground_track_map(traj, observers(), result())
    (ax,) = map_axes(fig)
    assert ax.get_xlabel() == "longitude [deg E]" and ax.get_ylabel() == "latitude [deg N]"
    assert ax.get_aspect() == pytest.approx(1.0 / math.cos(math.radians(52.3552)))
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    assert x0 < 4.7113 < x1 and 4.3 < x0 and x1 < 5.1
    assert y0 < 52.3552 < y1 and 52.1 < y0 and y1 < 52.6
    # the route as drawn is the runway frame's points through RunwayFrame.to_lonlat
    lon, lat = FRAME.to_lonlat(traj["x_m"], traj["y_m"])
    drawn = [plotted(line) for line in ax.get_lines() if line.get_linewidth() == pytest.approx(2.2)]
    xs = np.concatenate([d[0] for d in drawn])
    ys = np.concatenate([d[1] for d in drawn])
    np.testing.assert_allclose(np.unique(xs), np.unique(lon), rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.unique(ys), np.unique(lat), rtol=0, atol=1e-9)
    # a point due north of the threshold plots above it, at its longitude
    assert lat[-1] > 52.3552 + 0.04 and lon[-1] == pytest.approx(4.7113, abs=1e-6)
    runway_marker = [line for line in ax.get_lines() if line.get_marker() == "s"]
    assert plotted(runway_marker[0])[0] == pytest.approx([4.7113]) and \
        plotted(runway_marker[0])[1] == pytest.approx([52.3552])
    # the map grid, turned against north, is a pcolormesh of the cells' corners, not an image
    assert not ax.images
    (mesh,) = [c for c in ax.collections if isinstance(c, QuadMesh)]
    corners = mesh.get_coordinates()
    assert corners.shape == (ROWS + 1, COLS + 1, 2)
    clon, clat = FRAME.to_lonlat(X_MIN, Y_MAX)  # the north-west corner of the first row's first cell
    np.testing.assert_allclose(corners[0, 0], [clon, clat], atol=1e-9)
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "runway EHAM 18R, threshold" in labels
    assert "worldpop_ams_1km.tif" in ax.get_title() and "/data" not in ax.get_title()


def test_runway_view_keeps_the_runway_frame():
    fig = ground_track_map(trajectory(), observers(), result(), view="runway")
    paper = ground_track_map(trajectory(), observers(), result(runway=False))
    (ax,), (ref,) = map_axes(fig), map_axes(paper)
    assert ax.get_xlabel() == ref.get_xlabel() == "x, along the runway (km)"
    assert ax.get_aspect() == 1.0
    assert ax.get_xlim() == ref.get_xlim() and ax.get_ylim() == ref.get_ylim()
    assert len(ax.images) == 1
    np.testing.assert_allclose(ax.images[0].get_extent(), [-20.0, 0.0, -7.5, 7.5])
    # the paper run is runway-frame whatever the view asks for
    assert map_axes(ground_track_map(trajectory(), observers(), result(runway=False),
                                     view="auto"))[0].get_xlabel().startswith("x, along")
    with pytest.raises(ValueError, match="view"):
        ground_track_map(trajectory(), None, result(), view="north")


@pytest.mark.parametrize("view", ["geographic", "runway"])
def test_footprint_is_dashed_on_every_map(view):
    ring = np.asarray(RING)
    want = FRAME.to_lonlat(ring[:, 0], ring[:, 1]) if view == "geographic" else (ring[:, 0] / 1e3,
                                                                                   ring[:, 1] / 1e3)
    res = result(footprint=True)

    def footprint_lines(ax):
        return [line for line in ax.get_lines() if line.get_label() == "population data ends here"]

    figs = [ground_track_map(trajectory(), observers(), res, view=view),
            noise_maps(observers(), res, trajectory(), view=view),
            population_map(observers(), res, view=view),
            chosen_tracks([trajectory()], ["point 0"], observers(), res, view=view)]
    for fig in figs:
        for ax in map_axes(fig):
            (line,) = footprint_lines(ax)
            assert line.get_linestyle() == "--"
            np.testing.assert_allclose(plotted(line), want, atol=1e-9)
    legend_texts = [t.get_text() for t in figs[0].legends[0].get_texts()]
    assert "population data ends here" in legend_texts
    (ax3d,) = trajectory_3d(trajectory(), observers(), res, view=view).axes
    assert "population data ends here" in [t.get_text() for t in ax3d.get_legend().get_texts()]
    # without a footprint nothing is drawn
    for ax in map_axes(ground_track_map(trajectory(), observers(), result(), view=view)):
        assert not footprint_lines(ax)


def test_noise_and_population_maps_north_up():
    fig = noise_maps(observers(), result(), trajectory())
    maps = map_axes(fig)
    assert len(maps) == 2 and all(ax.get_xlabel() == "longitude [deg E]" for ax in maps)
    assert all(not ax.images and any(isinstance(c, QuadMesh) for c in ax.collections) for ax in maps)
    pop = population_map(observers(), result())
    (ax,) = map_axes(pop)
    assert ax.get_ylabel() == "latitude [deg N]"
    assert ax.get_title().startswith("Population worldpop_ams_1km.tif:")
    # one marker per observer, at its longitude and latitude
    lon, lat = FRAME.to_lonlat(observers()["x_m"], observers()["y_m"])
    drawn = np.concatenate([c.get_offsets() for c in ax.collections if isinstance(c, PathCollection)])
    np.testing.assert_allclose(np.sort(drawn[:, 0]), np.sort(lon), atol=1e-9)
    np.testing.assert_allclose(np.sort(drawn[:, 1]), np.sort(lat), atol=1e-9)


def test_trajectory_3d_horizontal_axes_are_geographic():
    fig = trajectory_3d(trajectory(), observers(), result())
    (ax,) = fig.axes
    assert ax.get_xlabel() == "longitude [deg E]" and ax.get_ylabel() == "latitude [deg N]"
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    assert x0 < 4.7113 < x1 and y0 < 52.3552 < y1
    bx, by, _ = ax.get_box_aspect()
    # equal distances: the x box side is the longitude range shortened by cos(latitude)
    cos = math.cos(math.radians(52.3552))
    assert bx / by == pytest.approx((x1 - x0) * cos / (y1 - y0), rel=1e-6)
    runway = trajectory_3d(trajectory(), observers(), result(), view="runway").axes[0]
    assert runway.get_xlabel() == "x, along the runway (km)"


def test_procedure_figure_north_up_with_a_frame():
    traj = trajectory()
    legs = [np.column_stack([traj["x_m"][:5], traj["y_m"][:5]]),
            np.column_stack([traj["x_m"][4:], traj["y_m"][4:]])]
    fixes = [{"name": "FIX1", "x_m": traj["x_m"][0], "y_m": traj["y_m"][0]}]
    fig = procedure_figure(traj, traj, legs, fixes, frame=FRAME, footprint_m=RING)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "longitude [deg E]"
    lon, lat = FRAME.to_lonlat(legs[0][:, 0], legs[0][:, 1])
    tf = [line for line in ax.get_lines() if line.get_label() == "TF legs"][0]
    np.testing.assert_allclose(plotted(tf), (lon, lat), atol=1e-9)
    assert any(line.get_label() == "population data ends here" for line in ax.get_lines())
    assert procedure_figure(traj, traj, legs, fixes, frame=FRAME, view="runway").axes[0].get_xlabel() == "x (km)"


def test_night_figure_north_up_with_a_frame():
    pytest.importorskip("jax")
    gx, gy = np.meshgrid(np.linspace(-20000.0, 0.0, 5), np.linspace(-8000.0, 8000.0, 5))
    pop = SimpleNamespace(x_m=gx.ravel(), y_m=gy.ravel(), residents=np.full(25, 10.0))
    traj = trajectory()
    states = SimpleNamespace(**{k: traj[k] for k in ("x_m", "y_m", "h_m")})
    fr = SimpleNamespace(route="west", aircraft="A320", count=3, report=SimpleNamespace(states=states))
    rep = SimpleNamespace(flights=[fr], l_night_db=40.0 + 10.0 * np.exp(-np.hypot(gx, gy).ravel() / 8e3))
    flights = [SimpleNamespace(model=SimpleNamespace(frame=FRAME))]
    from jaxarrival.viz.night import night_figure
    ax = night_figure(rep, flights, pop, footprint_m=RING).axes[0]
    assert ax.get_xlabel() == "longitude [deg E]"
    route = [line for line in ax.get_lines() if line.get_label() == "west"][0]
    np.testing.assert_allclose(plotted(route), FRAME.to_lonlat(traj["x_m"], traj["y_m"]), atol=1e-9)
    assert night_figure(rep, flights, pop, view="runway").axes[0].get_xlabel().startswith("x (km")


def test_save_run_figures_takes_the_view(tmp_path):
    traj = trajectory()
    traj.update(configuration=np.where(traj["configuration_index"] == 0, "clean", "landing"))
    (tmp_path / "result.json").write_text(json.dumps(result()), encoding="utf-8")
    written = save_run_figures(tmp_path, traj=traj, observers=observers(), dpi=20, view="runway")
    assert {p.name for p in written} >= {"ground_track.png", "noise_maps.png", "trajectory_3d.png"}
    with pytest.raises(ValueError, match="view"):
        save_run_figures(tmp_path, traj=traj, dpi=20, view="map")
