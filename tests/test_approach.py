"""An arrival's ANP approach profile (evaluate procedure=DEFAULT): Doc 29's approach steps
against hand computation, the profile placed between the arrival's end points and along a
given track, bad input, the CLI."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from jaxarrival.config import load_config
from jaxarrival.errors import InputError
from jaxarrival.model import build_model
from jaxarrival.model.aircraft import rating_corrected_lbf
from jaxarrival.operations.approach import approach_states
from jaxarrival.operations.track import track_points

ARR = ["aircraft=anp", "aircraft.anp_id=737800", "population=case1"]
LB = 0.45359237
FT = 0.3048


def _isa(h_ft):
    """delta, sigma of the ISA of conf/atmosphere/isa.yaml (Doc 29 appendix B's)."""
    delta = (1.0 - 6.8756e-6 * h_ft) ** 5.2559
    theta = (15.0 - 0.0019812 * h_ft + 273.15) / 288.15
    return delta, delta / theta


@pytest.fixture(scope="module")
def arr():
    cfg, _ = load_config("config", ARR)
    return cfg, build_model(cfg)


def test_the_737800_default_approach_by_hand(arr):
    """The threshold at 50 ft and D sqrt(W); each step's segment back from it (descents at
    their angle, levels over their distance); a descent's thrust by the balance of forces, an
    idle step's the idle rating at its mean speed and altitude; cut at the final point."""
    cfg, m = arr
    st, segs, flown, on_rating = approach_states(cfg, m, "DEFAULT")
    w = m.aircraft.mass_kg / LB
    by_step = {s.step: s for s in segs}
    # step 6: Descend, A_30 (R 0.117166, D 0.383611) from 2 817 ft at 139.1 kt, 3 deg, to the threshold
    s6 = by_step[6]
    v_thr = 0.383611 * math.sqrt(w)
    ground = (2817.0 - 50.0) / math.tan(math.radians(3.0))
    assert s6.s1_ft == pytest.approx(ground, rel=1e-12)
    assert s6.s2_ft == pytest.approx(-m.scenario.x_final_m / FT, rel=1e-12)  # cut at the final point
    vt1 = 139.1 / math.sqrt(_isa(2817.0)[1]) * 1.688
    vt2 = v_thr / math.sqrt(_isa(50.0)[1]) * 1.688
    a = (vt2**2 - vt1**2) / (2.0 * math.hypot(ground, 2767.0))
    g = -math.radians(3.0)
    f = w / _isa(0.5 * (2817.0 + 50.0))[0] / 2 * (0.117166 * math.cos(g) + math.sin(g) + a / 32.17)
    assert s6.thrust1_lbf == pytest.approx(f, rel=1e-9) and s6.rating == "force balance"
    # step 4: Level-Idle, 5 209 ft at 3 000 ft from 174.7 kt to step 5's 151.4 kt
    s4, s5 = by_step[4], by_step[5]
    assert s5.s1_ft - s5.s2_ft == pytest.approx((3000.0 - 2817.0) / math.tan(math.radians(3.0)), rel=1e-12)
    assert s4.s1_ft - s4.s2_ft == pytest.approx(5209.0) and s4.h1_ft == s4.h2_ft == 3000.0
    idle = rating_corrected_lbf(np.asarray(m.aircraft.thrust_idle_coeffs), 0.5 * (174.7 + 151.4), 3000.0,
                                15.0 - 0.0019812 * 3000.0)
    assert s4.thrust1_lbf == pytest.approx(float(idle), rel=1e-12) and s4.rating == "Idle"
    # the top: 6 000 ft, 3 deg down to 3 000 ft, then 25 437 + 3 671 + 5 209 ft level
    top = by_step[1]
    assert top.s1_ft == pytest.approx(s6.s1_ft + 3000.0 / math.tan(math.radians(3.0)) + 183.0
                                      / math.tan(math.radians(3.0)) + 25437.0 + 3671.0 + 5209.0, rel=1e-12)
    # from the initial point at 10 000 ft and 250 kt to the final point at 2 000 ft
    assert (st.x_m[0], st.y_m[0], st.h_m[0]) == pytest.approx((-57869.0, 12000.0, 3048.0))
    assert st.v_i_ms[0] == pytest.approx(250.0 * 1852.0 / 3600.0)
    assert (st.x_m[-1], st.y_m[-1], st.h_m[-1]) == pytest.approx((-11341.0, 0.0, 609.6), abs=0.05)
    assert np.all(np.diff(st.t_s) >= 0) and np.all(np.isfinite(st.thrust_n))
    # the straight line is too short for a 3-degree descent from 10 000 ft: one steeper idle descent
    first = segs[0]
    assert first.step_type == "Descend-Idle (initial)" and first.s2_ft == pytest.approx(top.s1_ft)
    assert 3.0 < math.degrees(math.atan2(4000.0, first.s1_ft - first.s2_ft)) < 6.0
    assert on_rating.dtype == bool and on_rating.any() and not on_rating.all()


def test_a_longer_track_flies_level_first_and_turns(arr):
    """A waypoint out of the way: the track is long enough to descend at the first step's
    angle, so the arrival first flies level at 10 000 ft; the turn banks within the limit."""
    cfg, m = arr
    track = track_points([{"x_m": -70000.0, "y_m": -15000.0}], "t", None)
    st, segs, flown, _ = approach_states(cfg, m, "DEFAULT", track=track)
    assert [s.step_type for s in segs[:2]] == ["Level (initial)", "Descend-Idle (initial)"]
    d = segs[1]
    assert math.degrees(math.atan2(d.h1_ft - d.h2_ft, d.s1_ft - d.s2_ft)) == pytest.approx(3.0, rel=1e-9)
    assert flown.points_m.tolist()[-1] == [-11341.0, 0.0] and flown.radii_m.shape == (1,)
    mu = np.abs(np.asarray(st.mu_rad))
    assert 0.0 < mu.max() <= math.radians(25.0) + 1e-9
    assert (st.x_m[-1], st.y_m[-1]) == pytest.approx((-11341.0, 0.0), abs=1e-6)


@pytest.mark.parametrize("extra, match", [
    (["scenario.initial.x_m=-25000.0", "scenario.initial.y_m=0.0"],
     r"^procedure: 737800 DEFAULT: the ground track from the initial point to the threshold is 25\.0 km, "
     r"the profile alone needs 45\.1 km"),
    (["scenario.initial.h_ft=5000.0"], r"the arrival begins at 5000 ft, below the profile's first point at 6000 ft"),
])
def test_an_approach_that_cannot_be_placed_is_one_line(extra, match):
    cfg, _ = load_config("config", ARR + extra)
    with pytest.raises(InputError, match=match) as err:
        approach_states(cfg, build_model(cfg), "DEFAULT")
    assert "\n" not in str(err.value)


@pytest.mark.slow
def test_evaluate_an_arrival_procedure_and_a_night_of_them(tmp_path, monkeypatch):
    """evaluate procedure=DEFAULT on an arrival (with track=), and a traffic file's arrival
    route with procedure: fly the same profile."""
    from jaxarrival.cli.evaluate import main
    monkeypatch.chdir(tmp_path)
    (tmp_path / "t.csv").write_text("x_m,y_m\n-70000,-15000\n")
    assert main(ARR + ["procedure=DEFAULT", "track=t.csv", "output=a.json"]) == 0
    rep = json.loads((tmp_path / "a.json").read_text())
    proc = rep["procedure"]
    assert proc["id"] == "DEFAULT" and proc["threshold_crossing_height_ft"] == 50.0
    assert proc["ground_track"]["waypoints_m"] == [[-70000.0, -15000.0], [-11341.0, 0.0]]
    assert [s["step_type"] for s in proc["segments"]][:2] == ["Level (initial)", "Descend-Idle (initial)"]
    assert rep["config"]["operation"]["threshold_crossing_height_ft"] == 50.0
    (tmp_path / "night.yaml").write_text(
        "routes:\n  - name: east\n    operation: arrival\n    point: {x_m: -57869.0, y_m: 12000.0}\n"
        "    procedure: DEFAULT\n    track: t.csv\n    movements: [{aircraft: \"737800\", count: 2}]\n")
    assert main(["traffic=night.yaml", "population=case1", "output=n.json"]) == 0
    night = json.loads((tmp_path / "n.json").read_text())
    flight = night["flights"][0]
    assert flight["source"].startswith("procedure DEFAULT along")
    assert flight["threshold_crossing_height_ft"] == 50.0
    assert flight["awakenings_per_movement"] == pytest.approx(rep["awakenings"], rel=1e-12)
    (tmp_path / "table.yaml").write_text((tmp_path / "night.yaml").read_text().replace('"737800"', "b747_400"))
    with pytest.raises(InputError, match=r"^route 'east', aircraft 'b747_400': procedure: an approach "
                                         r"profile flies an ANP jet's procedural steps"):
        main(["traffic=table.yaml", "population=case1", "output=t.json"])
