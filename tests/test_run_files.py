"""The files of a run directory read back (issue #16): inputs pinned by content in config.json and
checked on resume; the readers of config.json, result.json and the CSVs, of population files and
the trajectory file: damaged or foreign files refused in one line, files written by other programs
(BOM, CRLF, integers for floats) read as the plain ones; the sweep summary refusing a damaged
result.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest
from helpers import READERS, digests, one_line, save_tiny_checkpoint

from jaxarrival.errors import InputError
from jaxarrival.io import rundir

# --------------------------------------------------------------------------------------------
# Inputs pinned by content; config.json checked on reading


class _Pop(NamedTuple):
    kind: str
    path: str | None


class _Typed(NamedTuple):
    population: _Pop
    trajectory: str | None = None


def _run(tmp_path, text="x_m,y_m,residents\n0,0,1\n"):
    pop = tmp_path / "pop.csv"
    pop.write_text(text)
    typed = _Typed(_Pop("csv", str(pop)))
    cfg = rundir.run_config({"population": {"kind": "csv", "path": "pop.csv"}, "resume": None,
                             "optimizer": {"seed": 0}}, str(pop), rundir.input_digests(typed))
    run = tmp_path / "run"
    run.mkdir()
    rundir.write_config(run, cfg)
    save_tiny_checkpoint(run / "checkpoint.npz", rundir.config_sha256(cfg))
    return pop, typed, cfg, run


def test_input_digests_name_every_input_file(tmp_path):
    pop, typed, cfg, run = _run(tmp_path)
    sha = hashlib.sha256(pop.read_bytes()).hexdigest()
    assert cfg["inputs"] == {"population.path": {"path": str(pop), "sha256": sha}}
    assert json.loads((run / "config.json").read_text())["inputs"]["population.path"]["sha256"] == sha
    traj = tmp_path / "t.json"
    traj.write_text("{}")
    both = rundir.input_paths(_Typed(_Pop("raster", "pop.csv"), str(traj)))
    assert list(both) == ["population.path", "trajectory"] and both["trajectory"] == traj
    assert rundir.input_paths(_Typed(_Pop("builtin", None))) == {}
    grid = tmp_path / "pop.asc"
    grid.write_text("")
    (tmp_path / "pop.prj").write_text("")  # an ESRI grid's CRS beside it is an input too
    runway = type("Scenario", (), {"runway": type("Runway", (), {"runways_csv": str(traj)})()})()
    typed_grid = type("Typed", (), {"population": _Pop("raster", str(grid)), "scenario": runway})()
    assert rundir.input_paths(typed_grid) == {
        "population.path": grid, "population.path (.prj)": tmp_path / "pop.prj",
        "scenario.runway.runways_csv": traj}
    with pytest.raises(InputError, match="^population.path: cannot read"):
        rundir.input_digests(_Typed(_Pop("csv", str(tmp_path / "gone.csv"))))


def test_resume_refuses_a_changed_input_file(tmp_path):
    pop, typed, cfg, run = _run(tmp_path)
    rundir.check_resume(run, cfg)  # unchanged: accepted
    before = digests(run)
    pop.write_text("x_m,y_m,residents\n0,0,2\n")  # same path, other residents
    now = rundir.run_config({"population": {"kind": "csv", "path": "pop.csv"}, "resume": None,
                             "optimizer": {"seed": 0}}, str(pop), rundir.input_digests(typed))
    with pytest.raises(InputError) as err:
        rundir.check_resume(run, now)
    assert f"population.path {pop} has changed since the run started" in one_line(err.value)
    assert digests(run) == before


@pytest.mark.parametrize("text, words", [
    ('{"population": {"kind": "cs', "not valid JSON, cut short or damaged"),
    ("[1, 2]", "expected a JSON object, got list"),
    ("\udcff", "not UTF-8"),
    ("[" * 100000 + "]" * 100000, "not valid JSON"),
    ('{"optimizer": {"seed": 0}}', "records no input digests"),
])
def test_resume_refuses_a_damaged_or_foreign_config_json(tmp_path, text, words):
    _, _, cfg, run = _run(tmp_path)
    (run / "config.json").write_bytes(text.encode("utf-8", "surrogateescape"))
    before = digests(run)
    with pytest.raises(InputError) as err:
        rundir.check_resume(run, cfg)
    assert words in one_line(err.value)
    assert digests(run) == before


def test_config_json_with_a_bom_and_integers_for_floats(tmp_path):
    """config.json saved again by another program: BOM, 5000 for 5000.0: the same config."""
    _, _, cfg, run = _run(tmp_path)
    cfg["population"]["margin_m"] = 5000.0
    saved = json.loads(json.dumps(cfg))
    saved["population"]["margin_m"] = 5000
    (run / "config.json").write_bytes(b"\xef\xbb\xbf" + json.dumps(saved).encode())
    rundir.check_resume(run, cfg)


# --------------------------------------------------------------------------------------------
# The readers of a run's files: damaged, foreign, written by other programs


def _run_files(tmp_path) -> Path:
    run = tmp_path / "files"
    run.mkdir()
    (run / "trajectory.csv").write_text(
        "t_s,x_m,y_m,h_m,configuration,configuration_index\n0.0,1.0,2.0,3.0,clean,0\n"
        "1.5,4.0,5.0,6.0,flaps 1,1\n")
    (run / "observers.csv").write_text("x_m,y_m,residents,sel_db\n1.0,2.0,3.0,inf\n4,5,6,70.5\n")
    (run / "convergence.csv").write_text(
        "generation,restart,best_feasible,median_feasible,feasible_share,best_violation\n"
        "1,0,inf,inf,0.0,0.5\n1,1,12.5,13.0,0.25,0.0\n")
    (run / "result.json").write_text(json.dumps(
        {"awakenings": 12.5, "feasible": True, "control_points_m": {"x_m": [1.0, 2.0]}}))
    return run


def _same(a, b):
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for k in a:
            _same(a[k], b[k])
    else:
        assert np.array_equal(np.asarray(a), np.asarray(b)) and np.asarray(a).dtype == np.asarray(b).dtype


@pytest.mark.parametrize("name", sorted(READERS))
def test_readers_take_bom_and_crlf_as_plain(tmp_path, name):
    run = _run_files(tmp_path)
    plain = READERS[name](run / name)
    text = (run / name).read_text()
    (run / name).write_bytes(b"\xef\xbb\xbf" + text.replace("\n", "\r\n").encode())
    _same(READERS[name](run / name), plain)


def test_result_json_with_integers_where_floats_are_expected(tmp_path):
    run = _run_files(tmp_path)
    (run / "result.json").write_text('{"awakenings": 12, "feasible": true, "control_points_m": {}}')
    r = rundir.read_result(run)
    assert r["awakenings"] == 12.0


@pytest.mark.parametrize("name, data, words", [
    ("trajectory.csv", b"t_s,x_m,y_m,h_m\n0.0,1.0,2.0,3.0\n1.5,4.0,5.0,6.", "cut short"),
    ("observers.csv", b"x_m,y_m,residents\n1.0,2\xff.0,3.0\n", "not UTF-8"),
    ("observers.csv", b"", "empty file"),
    ("convergence.csv", b"generation,restart,best_feasible\n1,0,inf\n1,1\n", "row 2 has 2 values"),
    ("convergence.csv", b"generation,restart,best_feasible\n1.5,0,inf\n", "must hold integers"),
    ("trajectory.csv", b"x_m,y_m\n1,2\n", "missing column(s) ['h_m']"),
    ("result.json", b'{"awakenings": 12.5, "feas', "not valid JSON, cut short"),
    ("result.json", b'{"x_m": [1, 2]}', "not a jaxarrival result (no 'awakenings')"),
    ("result.json", b"[1, 2]", "expected a JSON object, got list"),
])
def test_readers_refuse_damaged_or_foreign_files_in_one_line(tmp_path, name, data, words):
    run = _run_files(tmp_path)
    (run / name).write_bytes(data)
    with pytest.raises(InputError) as err:
        READERS[name](run)
    assert words in one_line(err.value) and str(run / name) in str(err.value)


# population files and the trajectory file, written by other programs

def test_population_csv_map_and_raster_with_bom_and_crlf(tmp_path):
    from jaxarrival.populations import read_ascii_grid, read_csv, read_map_file

    def both(name, text, read):
        plain, other = tmp_path / f"plain_{name}", tmp_path / f"bom_crlf_{name}"
        plain.write_text(text)
        other.write_bytes(b"\xef\xbb\xbf" + text.replace("\n", "\r\n").encode())
        a, b = read(plain), read(other)
        for field in ("x_m", "y_m", "residents", "extent_m"):
            assert np.array_equal(getattr(a, field), getattr(b, field)), (name, field)
        assert a.grid_shape == b.grid_shape
        return a

    pop = both("p.csv", "x_m,y_m,residents\n0,0,1\n10,5,2.5\n", read_csv)
    assert pop.residents.tolist() == [1.0, 2.5]
    m = both("m.map", "o.\n.o\n", lambda p: read_map_file(
        p, x_min_m=0, y_max_m=0, cell_dx_m=100, cell_dy_m=100, symbols={"o": 10, ".": 0}))
    assert m.grid_shape == (2, 2)
    asc = ("ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 100\nNODATA_value -9999\n"
           "5 0\n-9999 7\n")
    r = both("g.asc", asc, lambda p: read_ascii_grid(p, threshold_x_m=0, threshold_y_m=0,
                                                   runway_heading_deg=90))
    assert sorted(r.residents.tolist()) == [5.0, 7.0]


@pytest.mark.parametrize("text, words", [
    ('{"x_m": ["1", "2", "3"], "y_m": [0, 0, 0], "h_m": [1, 1, 1]}', "x_m[0] is not a number: '1'"),
    ('{"x_m": "1, 2, 3", "y_m": [0, 0, 0], "h_m": [1, 1, 1]}', "x_m must be a list of numbers, got str"),
    ('[[1, 2, 3], [0, 0, 0], [1, 1, 1]]', "expected an object with keys x_m, y_m, h_m, got list"),
    ('{"x_m": [1, 2, true], "y_m": [0, 0, 0], "h_m": [1, 1, 1]}', "x_m[2] is not a number: True"),
    ("[" * 100000, "not valid JSON"),
])
def test_trajectory_file_with_strings_or_a_list_is_refused(tmp_path, text, words):
    from jaxarrival.cli.evaluate import read_trajectory

    path = tmp_path / "t.json"
    path.write_text(text)
    with pytest.raises(InputError) as err:
        read_trajectory(str(path))
    assert one_line(err.value).startswith(f"trajectory file {path}: ") and words in str(err.value)


def test_trajectory_file_with_integers_and_a_bom(tmp_path):
    from jaxarrival.cli.evaluate import read_trajectory

    path = tmp_path / "t.json"
    path.write_bytes(b"\xef\xbb\xbf" + b'{"x_m": [-57869, -30000, -11341],\r\n "y_m": [12000, 0, 0],'
                     b' "h_m": [3048, 1500.5, 609.6]}')
    cp = read_trajectory(str(path))
    assert cp.dtype == np.float64 and cp.tolist() == [[-57869.0, -30000.0, -11341.0],
                                                      [12000.0, 0.0, 0.0], [3048.0, 1500.5, 609.6]]


def test_summarize_sweep_refuses_a_damaged_result_in_one_line(tmp_path):
    from conftest import SCRIPTS_DIR

    sys.path.insert(0, str(SCRIPTS_DIR))
    try:
        import summarize_sweep
    finally:
        sys.path.remove(str(SCRIPTS_DIR))
    (tmp_path / "0").mkdir()
    (tmp_path / "0" / "result.json").write_text('{"awakenings": 12.5, "feasible": tr')
    (tmp_path / "1" / ".hydra").mkdir(parents=True)
    (tmp_path / "1" / ".hydra" / "config.yaml").write_text("population: [name\n")
    before = digests(tmp_path)
    with pytest.raises(InputError) as err:
        summarize_sweep.main([str(tmp_path)])
    assert one_line(err.value).startswith(f"result {tmp_path / '0' / 'result.json'}: not valid JSON")
    (tmp_path / "0" / "result.json").unlink()
    with pytest.raises(InputError) as err:
        summarize_sweep.main([str(tmp_path)])
    assert one_line(err.value).startswith(f"{tmp_path / '1' / '.hydra' / 'config.yaml'}: damaged, not YAML")
    del before["0/result.json"]
    assert digests(tmp_path) == before


def test_convergence_writer_writes_the_bytes_of_a_whole_rewrite(tmp_path):
    """After every chunk the writer formats only the new rows; the file is the whole table's, as
    write_convergence writes it, also with inf/nan, a front's 7th column, and rows that do not
    continue the last ones (a new table)."""
    rng = np.random.default_rng(0)
    conv = rng.random((120, 7))
    conv[:, 0], conv[:, 1] = np.repeat(np.arange(1, 31), 4), np.tile(np.arange(4), 30)
    conv[3, 2], conv[9, 3], conv[10, 6] = np.inf, np.nan, -np.inf
    whole, chunked = tmp_path / "whole.csv", tmp_path / "chunked.csv"
    writer = rundir.ConvergenceWriter(chunked)
    for table in [conv[:, :6][:k] for k in (8, 40, 120)] + [conv[:k] for k in (4, 64)] + [conv[5:9]]:
        rundir.write_convergence(whole, table)
        writer.write(table)
        assert chunked.read_bytes() == whole.read_bytes()
    assert len(rundir.read_convergence_csv(chunked)["generation"]) == 4
