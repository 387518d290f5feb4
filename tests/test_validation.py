"""Every value check of issue #5, one case each: the one-line error names the setting and the value.

The checks are called directly (fast): :func:`jaxarrival.config.check_model_config`,
:func:`~jaxarrival.config.check_optimizer_config`, :func:`~jaxarrival.config.typed_config`, the
population readers and the trajectory reader. A few cases go through the optimize command to show
what a user sees: exit status 2, one line on stderr, no traceback.
"""

from __future__ import annotations

import copy
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from jaxarrival.cli.evaluate import read_trajectory
from jaxarrival.config import (
    OptimizeConfig,
    check_model_config,
    check_optimizer_config,
    compose_config,
    typed_config,
)
from jaxarrival.errors import InputError
from jaxarrival.populations import read_csv, read_map_text

REPO = Path(__file__).resolve().parent.parent
NAN, INF = math.nan, math.inf


@pytest.fixture(scope="module")
def composed():
    """The default optimize config as a plain dict (composed once)."""
    return OmegaConf.to_container(compose_config("config", ["optimizer=ga"]), resolve=True)


@pytest.fixture(scope="module")
def typed(composed):
    t = typed_config(composed, OptimizeConfig)
    check_model_config(t)  # the defaults pass
    check_optimizer_config(t.optimizer)
    return t


def _confs(t):
    return t.aircraft.configurations


# (id, mutation of the typed config, the setting the message starts with, text of the value)
MODEL_CASES = [
    ("order_below_2", lambda t: setattr(t.parameterization, "order", 1), "parameterization.order", "got 1"),
    ("order_above_20", lambda t: setattr(t.parameterization, "order", 21), "parameterization.order", "got 21"),
    ("nodes_below_order_plus_2", lambda t: setattr(t.parameterization, "nodes", 7),
     "parameterization.nodes", "got 7"),
    ("final_speed_not_below_initial", lambda t: setattr(t.scenario.final, "v_kt", 250.0),
     "scenario.final.v_kt", "got 250.0"),
    ("final_speed_above_initial", lambda t: setattr(t.scenario.final, "v_kt", 260.0),
     "scenario.final.v_kt", "got 260.0"),
    ("initial_point_outside_box_x", lambda t: setattr(t.scenario.initial, "x_m", -80000.0),
     "scenario.initial.x_m", "got -80000.0"),
    ("final_point_outside_box_h", lambda t: setattr(t.scenario.final, "h_ft", 20000.0),
     "scenario.final.h_ft", "(6096.0 m) must lie inside the search box [0.0, 3500.0] m, got 20000.0"),
    ("final_point_outside_box_y", lambda t: setattr(t.scenario.final, "y_m", 30000.0),
     "scenario.final.y_m", "got 30000.0"),
    ("empty_box_x", lambda t: setattr(t.parameterization.box, "x_max_m", -75000.0),
     "parameterization.box.x_max_m", "got -75000.0"),
    ("inverted_box_h", lambda t: setattr(t.parameterization.box, "h_max_m", -1.0),
     "parameterization.box.h_max_m", "got -1.0"),
    ("flap_speeds_not_decreasing", lambda t: setattr(_confs(t)[1], "v_min_kt", 220.0),
     "aircraft.configurations[1].v_min_kt", "got 220.0"),
    ("flap_schedule_gap", lambda t: setattr(_confs(t)[2], "v_max_kt", 200.0),
     "aircraft.configurations[2].v_max_kt", "got 200.0"),
    ("flap_schedule_misses_initial_speed", lambda t: setattr(_confs(t)[0], "v_max_kt", 240.0),
     "aircraft.configurations[0].v_max_kt", "got 240.0"),
    ("flap_schedule_misses_final_speed", lambda t: setattr(_confs(t)[4], "v_min_kt", 150.0),
     "aircraft.configurations[4].v_min_kt", "got 150.0"),
    ("alpha_min_equals_alpha_max", lambda t: setattr(_confs(t)[2], "alpha_min_deg", 12.0),
     "aircraft.configurations[2].alpha_min_deg", "got 12.0"),
    ("alpha_min_above_alpha_max", lambda t: setattr(_confs(t)[0], "alpha_min_deg", 9.0),
     "aircraft.configurations[0].alpha_min_deg", "got 9.0"),
    ("thrust_min_not_below_max", lambda t: setattr(t.aircraft, "thrust_per_engine_min_lbf", 56750.0),
     "aircraft.thrust_per_engine_min_lbf", "got 56750.0"),
    ("bank_limit_negative", lambda t: setattr(t.constraints, "bank_max_deg", -25.0),
     "constraints.bank_max_deg", "got -25.0"),
    ("bank_limit_90", lambda t: setattr(t.constraints, "bank_max_deg", 90.0),
     "constraints.bank_max_deg", "got 90.0"),
    ("gamma_min_positive", lambda t: setattr(t.constraints, "gamma_min_deg", 6.0),
     "constraints.gamma_min_deg", "got 6.0"),
    ("gamma_max_positive", lambda t: setattr(t.constraints, "gamma_max_deg", 3.0),
     "constraints.gamma_max_deg", "got 3.0"),
    ("npd_sel_missing_row", lambda t: t.noise.npd.sel_db.pop(), "noise.npd.sel_db", "(3, "),
    ("npd_lamax_short_row", lambda t: t.noise.npd.lamax_db[1].pop(), "noise.npd.lamax_db", "9,"),
    ("npd_distances_not_increasing", lambda t: t.noise.npd.distances_ft.__setitem__(3, 500.0),
     "noise.npd.distances_ft", "500.0"),
    ("npd_thrusts_not_increasing", lambda t: t.noise.npd.thrusts_lbf.__setitem__(2, 10000.0),
     "noise.npd.thrusts_lbf", "10000.0"),
    ("npd_sel_nan_level", lambda t: t.noise.npd.sel_db[0].__setitem__(4, NAN),
     "noise.npd.sel_db[0][4]", "must be finite, got nan"),
    ("npd_lamax_inf_level", lambda t: t.noise.npd.lamax_db[2].__setitem__(0, INF),
     "noise.npd.lamax_db[2][0]", "must be finite, got inf"),
    ("indoor_reduction_negative", lambda t: setattr(t.noise, "indoor_reduction_db", -1.0),
     "noise.indoor_reduction_db", "got -1.0"),
    ("lateral_coefficient_nan", lambda t: setattr(t.noise.lateral, "gamma_a", NAN),
     "noise.lateral.gamma_a", "got nan"),
    ("dose_cap_above_100", lambda t: setattr(t.dose_response, "cap_percent", 150.0),
     "dose_response.cap_percent", "got 150.0"),
    ("dose_coeff_nan", lambda t: setattr(t.dose_response, "coeff", NAN),
     "dose_response.coeff", "got nan"),
    ("dose_slope_not_positive", lambda t: setattr(t.dose_response, "slope_per_db", 0.0),
     "dose_response.slope_per_db", "got 0.0"),
    ("unknown_noise_model", lambda t: setattr(t.noise, "model", "doc30"), "noise.model", "'doc30'"),
    ("unknown_night_objective", lambda t: (setattr(t, "traffic", "night.yaml"), setattr(t, "objective", "lden")),
     "objective", "must be one of hsd, awakenings"),
    ("night_objective_of_one_flight", lambda t: setattr(t, "objective", "awakenings"),
     "objective", "is what a traffic run minimises (traffic=FILE)"),
]


@pytest.mark.parametrize("mutate, setting, value", [c[1:] for c in MODEL_CASES],
                         ids=[c[0] for c in MODEL_CASES])
def test_model_value_check(typed, mutate, setting, value):
    t = copy.deepcopy(typed)
    mutate(t)
    with pytest.raises(InputError) as e:
        check_model_config(t)
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith(setting + ": ") and value in msg, msg


OPTIMIZER_CASES = [
    ("seed_negative", "seed", -1, "got -1"),
    ("seed_too_large", "seed", 2**63, f"got {2**63}"),
    ("population_size_3", "population_size", 3, "got 3"),
    ("elite_not_below_population", "elite", 48, "got 48"),
    ("survival_unknown", "survival", "best", "got 'best'"),
    ("variation_unknown", "variation", "pso", "got 'pso'"),
    ("observer_tile_0", "observer_tile", 0, "got 0"),
]


@pytest.mark.parametrize("key, value, words", [c[1:] for c in OPTIMIZER_CASES],
                         ids=[c[0] for c in OPTIMIZER_CASES])
def test_optimizer_value_check(typed, key, value, words):
    opt = copy.deepcopy(typed.optimizer)
    setattr(opt, key, value)
    with pytest.raises(InputError) as e:
        check_optimizer_config(opt)
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith(f"optimizer.{key}: ") and words in msg, msg


CMAES_CASES = [
    ("sigma0_0", "sigma0", 0.0, "got 0.0"),
    ("sigma0_above_1", "sigma0", 1.5, "got 1.5"),
    ("means_inverted", "mean_high", 0.1, "mean_low (0.2) < mean_high"),
    ("restart_stall_0", "restart_stall_generations", 0, "got 0"),
    ("tol_x_negative", "tol_x", -1.0, "got -1.0"),
    ("budget_0", "max_evaluations", 0, "got 0"),
    ("seconds_negative", "max_seconds", -5.0, "got -5.0"),
    ("stall_tolerance_1", "stall_tolerance", 1.0, "got 1.0"),
]


@pytest.mark.parametrize("key, value, words", [c[1:] for c in CMAES_CASES],
                         ids=[c[0] for c in CMAES_CASES])
def test_cmaes_value_check(key, value, words):
    from jaxarrival.config import load_config

    opt = copy.deepcopy(load_config("config", ["optimizer=cmaes"])[0].optimizer)
    setattr(opt, key, value)
    with pytest.raises(InputError) as e:
        check_optimizer_config(opt)
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith(f"optimizer.{key}: ") and words in msg, msg


def test_one_to_one_survival_needs_differential_variation(typed):
    opt = copy.deepcopy(typed.optimizer)
    opt.variation = "sbx"  # with the default survival (one_to_one)
    with pytest.raises(InputError, match=r"^optimizer.survival: one_to_one needs "
                                         r"optimizer.variation=differential .*got 'one_to_one'$"):
        check_optimizer_config(opt)
    opt.survival = "plus"
    check_optimizer_config(opt)


STRUCTURE_CASES = [
    ("unknown_key", lambda c: c["parameterization"].__setitem__("ordr", 6), "parameterization.ordr: "),
    ("wrong_type", lambda c: c["parameterization"].__setitem__("order", "six"),
     "parameterization.order: "),
    ("missing_value", lambda c: c["aircraft"].pop("mass_kg"), "aircraft.mass_kg: missing value"),
    # OmegaConf names only "v_max_kt" inside a list: typed_config finds the path
    ("wrong_type_in_list", lambda c: c["aircraft"]["configurations"][3].__setitem__("v_max_kt", "fast"),
     "aircraft.configurations[3].v_max_kt: "),
]


@pytest.mark.parametrize("mutate, words", [c[1:] for c in STRUCTURE_CASES],
                         ids=[c[0] for c in STRUCTURE_CASES])
def test_structure_check(composed, mutate, words):
    c = copy.deepcopy(composed)
    mutate(c)
    with pytest.raises(InputError) as e:
        typed_config(c, OptimizeConfig)
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith(words), msg


# --------------------------------------------------------------------------------------------
# Data files

CSV_CASES = [
    ("no_residents", "x_m,y_m,residents\n0,0,0\n10,0,0\n", "zero residents"),
    ("duplicate_header", "x_m,y_m,y_m\n0,0,1\n", "duplicate column 'y_m'"),
    ("missing_header_column", "x_m,y_m\n0,0\n", "missing column 'residents'"),
    ("no_header", "0,0,5\n1,1,5\n", "unknown column '0'"),
    ("non_numeric_field", "x_m,y_m,residents\n0,zero,5\n", "'zero' is not a number"),
    ("nan_residents", "x_m,y_m,residents\n0,0,nan\n", "'nan' is not finite"),
    ("negative_residents", "x_m,y_m,residents\n0,0,5\n1,0,-2\n", "-2.0 is negative"),
    ("ragged_row", "x_m,y_m,residents\n0,0,5,7\n", "expected 3 fields"),
]


@pytest.mark.parametrize("text, words", [c[1:] for c in CSV_CASES], ids=[c[0] for c in CSV_CASES])
def test_population_csv_check(tmp_path, text, words):
    path = tmp_path / "pop.csv"
    path.write_text(text)
    with pytest.raises(InputError) as e:
        read_csv(path)
    msg = str(e.value)
    assert "\n" not in msg and str(path) in msg and words in msg, msg


MAP_CASES = [
    ("unknown_symbol", "...\n.x.\n", "unknown symbol 'x'"),
    ("ragged_rows", "...\n..\n", "row 2 has 2 characters, expected 3"),
    ("no_residents", "ooo\nooo\n", "zero residents"),
    ("empty", "\n\n", "empty map"),
]


@pytest.mark.parametrize("text, words", [c[1:] for c in MAP_CASES], ids=[c[0] for c in MAP_CASES])
def test_population_map_check(text, words):
    with pytest.raises(InputError) as e:
        read_map_text(text, x_min_m=0.0, y_max_m=0.0, cell_dx_m=100.0, cell_dy_m=100.0,
                      symbols={".": 10.0, "o": 0.0}, name="my.map")
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith("my.map: ") and words in msg, msg


TRAJECTORY_CASES = [
    ("nan", {"x_m": [0, NAN, 2], "y_m": [0, 1, 2], "h_m": [0, 1, 2]}, "x_m[1] is not finite"),
    ("inf", {"x_m": [0, 1, 2], "y_m": [0, 1, 2], "h_m": [0, 1, INF]}, "h_m[2] is not finite"),
    ("lengths_differ", {"x_m": [0, 1, 2], "y_m": [0, 1, 2, 3], "h_m": [0, 1, 2]}, "different lengths"),
    ("too_short", {"x_m": [0, 1], "y_m": [0, 1], "h_m": [0, 1]}, "at least 3 control points"),
    ("not_numbers", {"x_m": [0, "1", 2], "y_m": [0, 1, 2], "h_m": [0, 1, 2]}, "x_m[1] is not a number"),
]


@pytest.mark.parametrize("data, words", [c[1:] for c in TRAJECTORY_CASES],
                         ids=[c[0] for c in TRAJECTORY_CASES])
def test_trajectory_file_check(tmp_path, data, words):
    path = tmp_path / "traj.json"
    path.write_text(json.dumps(data))  # NaN / Infinity as Python's json writes them
    with pytest.raises(InputError) as e:
        read_trajectory(str(path))
    msg = str(e.value)
    assert "\n" not in msg and str(path) in msg and words in msg, msg


# --------------------------------------------------------------------------------------------
# What a user sees


def _optimize_cli(args, cwd):
    return subprocess.run([sys.executable, "-m", "jaxarrival.optimize", *args], cwd=cwd,
                          env={**os.environ, "PYTHONUNBUFFERED": "1"}, capture_output=True,
                          text=True, timeout=120)


@pytest.mark.parametrize("args, line", [
    # a subprocess each (4-5 s): two run in the slow tier, the file's in both
    pytest.param(["noise.indoor_reduction_db=-1"], "error: noise.indoor_reduction_db: must be >= 0, got -1.0",
                 marks=pytest.mark.slow),
    # was an OverflowError traceback from jax.random.PRNGKey
    pytest.param([f"optimizer.seed={2**63}"], f"error: optimizer.seed: must be an integer in [0, 2**63), got {2**63}",
                 marks=pytest.mark.slow),
    (["population=file", "population.path=bad.csv"],
     "error: {cwd}/bad.csv line 3, column residents: 'nan' is not finite"),
], ids=["indoor_reduction", "seed_overflow", "population_nan_residents"])
def test_cli_bad_value_is_one_line_exit_2(tmp_path, args, line):
    (tmp_path / "bad.csv").write_text("x_m,y_m,residents\n-40000,0,10\n-30000,0,nan\n")
    res = _optimize_cli([*args, f"hydra.run.dir={tmp_path / 'out'}"], cwd=tmp_path)
    assert res.returncode == 2, res.stdout + res.stderr
    assert res.stderr.strip().splitlines() == [line.format(cwd=tmp_path)], res.stderr
    assert "Traceback" not in res.stdout + res.stderr
