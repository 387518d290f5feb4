"""Reports state only what the computation used (issue #28).

For each aircraft kind (the paper's table; an ANP jet with its own idle rating, with the fleet's
idle fit, with a constant idle floor), each operation (arrival, departure, on the paper's frame
and on a real runway) and each objective (one, a front, a night's traffic), the configuration a
report states (result.json, evaluate's report: :func:`reported_config`; config.json:
:func:`run_config`) holds the NPD table the noise was computed with, with its source, and none
of the settings that the run does not read; and the record still rebuilds the same model
(:func:`config_from_record`).
"""

from __future__ import annotations

from pathlib import Path

import pytest
from omegaconf import OmegaConf

from jaxarrival.config import OptimizeConfig, compose_config, config_from_record, typed_config
from jaxarrival.io.report import night_reported_config, reported_config, used_settings
from jaxarrival.io.rundir import run_config
from jaxarrival.model import build_model
from jaxarrival.model.anp import npd_tables

REPO = Path(__file__).resolve().parent.parent

RUNWAY = ["scenario=ourairports",
          f"scenario.runway.runways_csv={REPO / 'jaxarrival/data/examples/runways_sample.csv'}",
          "scenario.runway.airport=EHAM", "scenario.runway.ident=18R"]
ANP_737 = ["aircraft=anp", "aircraft.anp_id=737800"]
IDLE_FIT = {"idle_reference_rating", "idle_fit_speed_kt", "idle_fit_altitude_ft"}
ISA_THRUST = {"pressure_lapse_per_ft", "pressure_exponent", "temperature_sl_c", "temperature_lapse_c_per_ft"}


def _built(overrides):
    cfg = compose_config("config", list(overrides))
    typed = typed_config(cfg, OptimizeConfig)
    return OmegaConf.to_container(cfg, resolve=True), typed, build_model(typed)


@pytest.fixture(scope="module")
def reported():
    """{case: (config as given, config.json's record, the report's config, model)}."""
    cases = {
        "paper": [],
        "anp": ANP_737,
        "anp fleet idle": ["aircraft=anp", "aircraft.anp_id=747400"],
        "anp constant idle": ["aircraft=anp", "aircraft.anp_id=747400", "aircraft.idle_without_rating=constant",
                              "aircraft.idle_thrust_per_engine_lbf=1500"],
        "anp fixed mass": [*ANP_737, "aircraft.mass_kg=60000"],
        "departure": ["operation=departure", *ANP_737],
        "runway departure": [*RUNWAY, "operation=departure", *ANP_737],
        "runway": RUNWAY,
        "front": ["objectives=[awakenings,fuel_kg]"],
        "three objectives": ["objectives=[awakenings,fuel_kg,flight_time_s]"],
        "no polish, no procedure": ["optimizer.polish.enabled=false", "pbn.enabled=false"],
    }
    out = {}
    for name, ovs in cases.items():
        given, typed, model = _built(ovs)
        record = run_config(given, typed.population.path)
        out[name] = (given, record, reported_config(record, model), model, typed)
    return out


def test_an_anp_aircraft_reports_the_npd_table_its_noise_was_computed_with(reported):
    for name, mode in (("anp", "A"), ("departure", "D"), ("runway departure", "D")):
        given, _, rep, model, _ = reported[name]
        npd = rep["noise"]["npd"]
        assert f"NPD_ID CF567B, Op Mode {mode}" in npd["source"], name
        assert npd["thrusts_lbf"] == npd_tables("CF567B", mode)["thrusts_lbf"]
        assert given["noise"]["npd"]["thrusts_lbf"] == [7000.0, 10000.0, 13000.0, 16000.0]  # the 747's
        assert npd["thrusts_lbf"] != given["noise"]["npd"]["thrusts_lbf"]
    paper = reported["paper"][2]["noise"]["npd"]
    assert paper == reported["paper"][0]["noise"]["npd"] and "source" not in paper


def test_the_paper_table_read_plainly_states_no_isa_thrust_terms(reported):
    assert not ISA_THRUST & set(reported["paper"][2]["atmosphere"])
    assert not ISA_THRUST & set(reported["paper"][1]["atmosphere"])  # config.json too
    assert ISA_THRUST <= set(reported["anp"][2]["atmosphere"])        # F_n/delta: read


def test_an_anp_aircraft_states_only_the_idle_and_mass_settings_it_used(reported):
    own = reported["anp"][2]["aircraft"]
    assert not IDLE_FIT & set(own) and not {"idle_without_rating", "idle_thrust_per_engine_lbf"} & set(own)
    assert own["mass_fraction_of_mlw"] == 0.9 and "mass_kg" not in own
    fleet = reported["anp fleet idle"][2]["aircraft"]
    assert IDLE_FIT <= set(fleet) and "idle_thrust_per_engine_lbf" not in fleet
    assert fleet["idle_without_rating"] == "fleet"
    constant = reported["anp constant idle"][2]["aircraft"]
    assert constant["idle_thrust_per_engine_lbf"] == 1500 and not IDLE_FIT & set(constant)
    assert constant["idle_without_rating"] == "constant"
    fixed = reported["anp fixed mass"][2]["aircraft"]
    assert fixed["mass_kg"] == 60000 and "mass_fraction_of_mlw" not in fixed
    assert dict(reported["anp fixed mass"][3].aircraft_info)["mass"] == "aircraft.mass_kg"


def test_a_departure_states_no_arrival_settings(reported):
    for name in ("departure", "runway departure"):
        given, _, rep, model, _ = reported[name]
        assert model.operation == "departure"
        assert "final" in given["scenario"] and "final" not in rep["scenario"]
        assert not {"mass_fraction_of_mlw", "steps_weight_fraction_of_mlw", "stall_margin",
                    "max_thrust_rating"} & set(rep["aircraft"])
        assert rep["operation"]["stage_length"] == given["operation"]["stage_length"]
    assert "runway_length_m" in reported["departure"][2]["operation"]           # the paper frame's
    assert "runway_length_m" not in reported["runway departure"][2]["operation"]  # a real runway's own


def test_groups_a_run_does_not_read_are_left_out(reported):
    for name, (given, record, rep, _, _) in reported.items():
        assert {"pareto", "night", "traffic"} <= set(given), name
        assert "night" not in record and "traffic" not in record and "night" not in rep, name
        front = len(given["objectives"]) > 1
        assert ("pareto" in record) == front and ("pareto" in rep) == front, name
        runway = bool(given["scenario"].get("runway"))
        assert ("geo_outputs" in rep) == runway and ("geo_outputs" in record) == runway, name
    off = reported["no polish, no procedure"][2]
    assert off["pbn"] == {"enabled": False} and off["optimizer"]["polish"] == {"enabled": False}
    assert reported["paper"][2]["constraints"]["established"] == {"enabled": False}  # null: off here
    runway = reported["runway"][2]["constraints"]["established"]
    assert runway["enabled"] is None and runway["heading_tolerance_deg"] == 5.0  # null: on here
    assert reported["departure"][2]["constraints"]["established"] == {"enabled": False}


def test_a_night_states_each_flights_own_aircraft_not_the_base_one(reported):
    given = {**reported["paper"][0], "traffic": "night.csv"}
    anp = [reported["anp"][3], reported["departure"][3]]
    night = night_reported_config(given, anp)
    assert "night" in night and night["traffic"] == "night.csv"
    assert "aircraft" not in night and "operation" not in night and "npd" not in night["noise"]
    mixed = night_reported_config(given, [reported["paper"][3], *anp])
    assert mixed["noise"]["npd"] == given["noise"]["npd"]  # the paper's table: read by a flight


@pytest.mark.slow
def test_a_record_rebuilds_the_model_it_describes(reported):
    for name, (_, record, rep, model, typed) in reported.items():
        for saved in (record, rep):
            again = config_from_record(saved)
            assert again.optimizer == typed.optimizer and again.parameterization == typed.parameterization, name
            assert dict(build_model(again).aircraft_info) == dict(model.aircraft_info), name


def test_used_settings_is_idempotent_and_leaves_its_input_alone(reported):
    given = reported["front"][0]
    before = repr(given)
    once = used_settings(given)
    assert used_settings(once) == once and repr(given) == before
