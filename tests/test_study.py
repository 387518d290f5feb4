"""The study command: its file, its jobs, restarts, engines, progress and summary.

The fast tests run the study with a stand-in for :func:`jaxarrival.study.job.run_job` that
writes what a finished run writes (config.json, result.json) and counts its calls; the slow ones
run real optimisations: equal to the plain command's, and a study killed half-way."""

from __future__ import annotations

import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from helpers import digests, run_main
from jaxarrival.errors import InputError
from jaxarrival.study import cli, engines
from jaxarrival.study.job import JobOutcome
from jaxarrival.study.plan import job_ids, plan
from jaxarrival.study.progress import Progress
from jaxarrival.study.run import run_study
from jaxarrival.study.spec import StudySettings, load_spec

TINY = ["optimizer=small", "optimizer.generations=2", "optimizer.polish.enabled=false",
        "pbn.enabled=false", "figures=false", "parameterization.nodes=21"]
TIMING_KEYS = ("wall_time_s", "search_time_s", "evals_per_s")


def write_study(folder: Path, axes: dict, name: str = "tiny", overrides=TINY, **extra) -> Path:
    path = folder / f"{name}.yaml"
    lines = [f"name: {name}", f"overrides: [{', '.join(overrides)}]", "axes:"]
    lines += [f"  {k}: {json.dumps(v)}" for k, v in axes.items()]
    lines += [f"{k}: {json.dumps(v)}" for k, v in extra.items()]
    path.write_text("\n".join(lines) + "\n")
    return path


# --------------------------------------------------------------------------------------------
# The study file: one line and exit status 2 for anything wrong, nothing written


BAD = {
    "unknown key": ("name: s\naxes: {optimizer.seed: [0]}\nseeds: 3\n", "seeds: unknown key"),
    "no axes": ("name: s\noverrides: [figures=false]\n", "axes: expected a mapping"),
    "empty axis": ("name: s\naxes: {optimizer.seed: []}\n", "axes.optimizer.seed: expected a non-empty list"),
    "not a scalar": ("name: s\naxes: {optimizer.seed: [0, [1, 2]]}\n", "axes.optimizer.seed: a value is not a scalar"),
    "not YAML": ("name: s\naxes: {optimizer.seed: [0\n", "not valid YAML"),
    "hydra key": ("name: s\naxes: {hydra.run.dir: [a, b]}\n", "is set by the study"),
    "bad setting": ("name: s\naxes: {optimizer.seed: [0]}\nstudy: {workers: two}\n", "study.workers: expected int"),
    "unknown option": ("name: s\naxes: {population: [baseline, nosuch]}\n",
                       "jobs/population-nosuch: population: unknown option 'nosuch'"),
    "bad value": ("name: s\naxes: {optimizer.seed: [0]}\noverrides: [parameterization.order=1]\n",
                  "jobs/seed-0: parameterization.order"),
    "unknown engine": ("name: s\naxes: {optimizer.seed: [0]}\nstudy: {engine: nosuch}\n",
                       "study.engine: unknown engine 'nosuch'"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_a_bad_study_file_is_one_line(case, tmp_path, monkeypatch, capsys):
    text, want = BAD[case]
    path = tmp_path / "s.yaml"
    path.write_text(text)
    monkeypatch.chdir(tmp_path)
    assert cli.main([str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"error: {path}: "), err
    assert want in err, err
    assert "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.yaml"]  # nothing written


def test_a_missing_file_and_a_bad_argument(tmp_path, capsys):
    assert cli.main([str(tmp_path / "none.yaml")]) == 2
    assert capsys.readouterr().err == f"error: {tmp_path / 'none.yaml'}: file: no such file\n"
    path = write_study(tmp_path, {"optimizer.seed": [0]})
    assert cli.main([str(path), "optimizer.seed=3"]) == 2
    assert "optimizer.seed=3: expected study.KEY=VALUE" in capsys.readouterr().err


def test_settings_from_the_file_and_the_command_line(tmp_path):
    path = write_study(tmp_path, {"optimizer.seed": [0]}, study={"workers": 3, "engine": "local"})
    spec = load_spec(path, ["study.retry_failed=true", "study.workers=2"])
    assert spec.settings == StudySettings(workers=2, retry_failed=True)
    assert spec.output == Path.cwd() / "studies" / "tiny"
    with pytest.raises(InputError, match="study.workers: at least 1"):
        load_spec(path, ["study.workers=0"])
    # the engines' settings: a number for a float, one SLURM parameter at a time
    spec = load_spec(path, ["study.engine=submitit", "study.num_cpus_per_job=2", "study.slurm={mem_gb: 4}",
                            "study.slurm.partition=compute"])
    assert spec.settings.num_cpus_per_job == 2.0 and spec.settings.slurm == {"mem_gb": 4, "partition": "compute"}
    with pytest.raises(InputError, match=r"study.poll_s: expected a number, got 'x'"):
        load_spec(path, ["study.poll_s=x"])
    with pytest.raises(InputError, match=r"study.slurm: expected a mapping"):
        load_spec(path, ["study.slurm=3"])


def test_job_ids_are_the_product_readable_and_stable():
    axes = (("aircraft.anp_id", (737800, "A320-211")), ("optimizer.seed", (0, 1)))
    assert job_ids(axes) == ["anp_id-737800_seed-0", "anp_id-737800_seed-1",
                             "anp_id-A320-211_seed-0", "anp_id-A320-211_seed-1"]
    # a value added to an axis leaves the other jobs' ids as they were
    more = job_ids((axes[0], ("optimizer.seed", (0, 1, 2))))
    assert set(job_ids(axes)) < set(more) and len(more) == 6
    # values that read alike once made safe get a hash, so ids stay unique
    odd = job_ids((("population.path", ("a/b.csv", "a b.csv")),))
    assert len(set(odd)) == 2 and all(i.startswith("path-a-b.csv-") for i in odd)
    # two axes with the same last key part are named in full
    assert job_ids((("a.seed", (1,)), ("b.seed", (2,)))) == ["a.seed-1_b.seed-2"]


# --------------------------------------------------------------------------------------------
# Restarts, with a stand-in for run_job


class FakeRun:
    """Writes what a finished run writes (or error.txt for the ids in ``fail``); counts calls."""

    def __init__(self, planned, fail=()):
        self.configs = {p.job.id: p.expected_config for p in planned}
        self.fail = set(fail)
        self.calls: list = []

    def __call__(self, job):
        self.calls.append(job)
        run_dir = Path(job.run_dir)
        run_dir.mkdir(parents=True, exist_ok=True)
        (run_dir / "config.json").write_text(json.dumps(self.configs[job.id]))
        if job.id in self.fail:
            (run_dir / "error.txt").write_text("population.path: bad file\n")
            return JobOutcome(job.id, "failed", "population.path: bad file", 0.1, 50.0)
        seed = int(job.id.rsplit("-", 1)[-1])
        (run_dir / "result.json").write_text(json.dumps(
            {"awakenings": 100.0 + seed, "fuel_kg": 500.0 - seed, "flight_time_s": 600.0, "feasible": True,
             "evaluations": 32, "wall_time_s": 0.1}))
        return JobOutcome(job.id, "done", None, 0.1, 50.0)


@pytest.fixture
def study(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    spec = load_spec(write_study(tmp_path, {"population": ["baseline", "case1"], "optimizer.seed": [0, 1]}))
    return spec, plan(spec)


@pytest.mark.slow  # a few seconds: Hydra composes every job's config
def test_a_restart_skips_finished_jobs_and_not_failed_ones(study):
    spec, planned = study
    first = FakeRun(planned, fail={"population-case1_seed-1"})
    report = run_study(spec, fn=first, stream=io.StringIO())
    assert [j.id for j in first.calls] == [p.job.id for p in planned]
    assert report.failed == {"population-case1_seed-1": "population.path: bad file"}
    again = FakeRun(planned)
    report = run_study(spec, fn=again, stream=io.StringIO())
    assert again.calls == [] and len(report.skipped) == 3
    assert report.failed == {"population-case1_seed-1": "population.path: bad file"}
    jobs_csv = (spec.output / "jobs.csv").read_text().splitlines()
    assert jobs_csv[0] == "id,population,optimizer.seed,status,reason,wall_s,peak_rss_mb"
    assert jobs_csv[4].startswith("population-case1_seed-1,case1,1,failed,population.path: bad file,")
    summary = (spec.output / "summary.csv").read_text().splitlines()
    assert summary[0] == ("id,population,optimizer.seed,status,awakenings,fuel_kg,flight_time_s,"
                          "feasible,evaluations,wall_time_s,reason")
    assert summary[1] == "population-baseline_seed-0,baseline,0,done,100,500,600,True,32,0.1,"
    assert "## Failed jobs" in (spec.output / "summary.md").read_text()
    assert (spec.output / "summary.png").stat().st_size > 1000
    retry = FakeRun(planned)
    report = run_study(load_spec(spec.path, ["study.retry_failed=true"]), fn=retry, stream=io.StringIO())
    assert [j.id for j in retry.calls] == ["population-case1_seed-1"] and not report.failed


@pytest.mark.slow  # a few seconds: Hydra composes every job's config
def test_a_job_of_other_overrides_is_an_error_naming_it(study, tmp_path):
    spec, planned = study
    run_study(spec, fn=FakeRun(planned), stream=io.StringIO())
    path = write_study(tmp_path, {"population": ["baseline", "case1"], "optimizer.seed": [0, 1]},
                       overrides=[*TINY[:1], "optimizer.generations=3", *TINY[2:]])
    with pytest.raises(InputError, match=r"jobs/population-baseline_seed-0: .* holds a run of other "
                                         r"overrides: optimizer.generations \(2 in the run, 3 now\)"):
        run_study(load_spec(path), fn=FakeRun(planned), stream=io.StringIO())


@pytest.mark.slow  # a few seconds: Hydra composes every job's config
def test_a_job_cut_short_resumes_from_its_checkpoint(study):
    spec, planned = study
    cut = Path(planned[1].job.run_dir)
    cut.mkdir(parents=True)
    (cut / "config.json").write_text(json.dumps(planned[1].expected_config))
    (cut / "checkpoint.npz").write_bytes(b"")
    fake = FakeRun(planned)
    run_study(spec, fn=fake, stream=io.StringIO())
    resumed = [j for j in fake.calls if j.id == planned[1].job.id][0]
    assert resumed.overrides[-1] == f"resume={cut}"
    assert all(not j.overrides[-1].startswith("resume=") for j in fake.calls if j.id != planned[1].job.id)


@pytest.mark.slow  # a few seconds: Hydra composes every job's config
def test_summary_only_runs_nothing(study):
    spec, planned = study
    run_study(spec, fn=FakeRun(planned, fail={"population-case1_seed-1"}), stream=io.StringIO())
    (spec.output / "summary.csv").unlink()
    fake = FakeRun(planned)
    run_study(load_spec(spec.path, ["study.summary_only=true", "study.retry_failed=true"]), fn=fake,
              stream=io.StringIO())
    assert fake.calls == [] and len((spec.output / "summary.csv").read_text().splitlines()) == 5


@pytest.mark.slow  # a few seconds: Hydra composes every job's config
def test_a_real_failed_job_leaves_its_reason(tmp_path, monkeypatch):
    """run_job itself: a population file that exists but is not one fails the job, not the study."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bad.csv").write_text("not,a\npopulation\n")
    path = write_study(tmp_path, {"optimizer.seed": [0]},
                       overrides=[*TINY, "population=file", "population.path=bad.csv"])
    report = run_study(load_spec(path), stream=io.StringIO())
    reason = report.failed["seed-0"]
    assert "bad.csv" in reason and "unknown column" in reason and "\n" not in reason
    assert (tmp_path / "studies/tiny/jobs/seed-0/error.txt").read_text() == reason + "\n"


# --------------------------------------------------------------------------------------------
# Engines and progress


@pytest.mark.slow  # a few seconds: Hydra composes every job's config
def test_the_local_pool_runs_every_job(study):
    spec, planned = study
    engine = engines.get_engine("local")(StudySettings(workers=2))
    try:
        outcomes = list(engine.run([p.job for p in planned], _outcome_of))
    finally:
        engine.close()
    assert sorted(o.id for o in outcomes) == sorted(p.job.id for p in planned)
    assert len({o.reason for o in outcomes}) == 2  # two worker processes, neither this one
    assert str(os.getpid()) not in {o.reason for o in outcomes}


def _outcome_of(job):
    time.sleep(0.5)
    return JobOutcome(job.id, "done", str(os.getpid()), 0.5, None)


def test_an_engine_missing_its_package_is_one_line(tmp_path, monkeypatch):
    (tmp_path / "toy.py").write_text("import no_such_package_here\n")
    monkeypatch.setattr(engines, "__path__", [*engines.__path__, str(tmp_path)])
    monkeypatch.setitem(engines.OPTIONAL, "toy", "toy")
    with pytest.raises(InputError) as err:
        engines.get_engine("toy")
    assert str(err.value) == ("study.engine=toy needs no_such_package_here "
                              "(pip install 'jaxarrival[toy]')")
    assert "toy" in engines.known() and "local" in engines.known()


def test_progress_in_plain_lines():
    out = io.StringIO()
    p = Progress("fleet", 12, done=1, failed=1, workers=2, stream=out)
    p.start()
    p.finished("done", 80.0)   # 80 s x 9 left / 2 workers
    p.finished("done", 200.0)  # 140 s x 8 / 2
    assert out.getvalue().splitlines() == [
        "study fleet: 1/12 done, 1 failed, 2 running, time left unknown",
        "study fleet: 2/12 done, 1 failed, 2 running, ~6 min left",
        "study fleet: 3/12 done, 1 failed, 2 running, ~9 min left"]
    p.stop()


def test_progress_live_line():
    out = io.StringIO()
    p = Progress("fleet", 2, workers=1, stream=out, live=True)
    p.start()
    p.finished("done", 1.0)
    p.note("a note")
    p.finished("failed", 1.0)
    p.stop()
    assert "1/2 done" in out.getvalue() and "a note" in out.getvalue()


# --------------------------------------------------------------------------------------------
# End to end: real optimisations


def _without_timing(result: dict) -> dict:
    return {k: v for k, v in result.items() if k not in TIMING_KEYS}


@pytest.mark.slow
def test_a_study_equals_the_plain_runs_and_restarts(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    path = write_study(tmp_path, {"optimizer.seed": [0, 1]})
    assert cli.main([str(path)]) == 0
    err = capsys.readouterr().err
    assert "study tiny: 2/2 done, 0 failed (2 run now, 0 done before)" in err
    jobs = tmp_path / "studies" / "tiny" / "jobs"
    for seed in (0, 1):
        plain = tmp_path / f"plain{seed}"
        code, stderr = run_main([*TINY, f"optimizer.seed={seed}", f"hydra.run.dir={plain}"], tmp_path)
        assert code == 0, stderr
        a = json.loads((jobs / f"seed-{seed}" / "result.json").read_text())
        b = json.loads((plain / "result.json").read_text())
        assert _without_timing(a) == _without_timing(b)
    before = digests(jobs)
    mtimes = {p: p.stat().st_mtime_ns for p in jobs.rglob("*")}
    assert cli.main([str(path)]) == 0
    assert "(0 run now, 2 done before)" in capsys.readouterr().err
    assert digests(jobs) == before and {p: p.stat().st_mtime_ns for p in jobs.rglob("*")} == mtimes


@pytest.mark.slow
def test_a_study_killed_half_way_finishes_the_rest(tmp_path):
    path = write_study(tmp_path, {"optimizer.seed": [0, 1, 2]})
    cmd = [sys.executable, "-m", "jaxarrival.study", str(path)]
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(cmd, cwd=tmp_path, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    first = tmp_path / "studies" / "tiny" / "jobs" / "seed-0"
    deadline = time.monotonic() + 300
    while not (first / "result.json").is_file() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert (first / "result.json").is_file()
    assert not (tmp_path / "studies/tiny/jobs/seed-2/result.json").is_file()
    kept = digests(first)
    res = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=400)
    assert res.returncode == 0, res.stderr
    assert "3/3 done, 0 failed" in res.stderr and "1 done before" in res.stderr, res.stderr
    assert digests(first) == kept
    rows = (tmp_path / "studies/tiny/jobs.csv").read_text().splitlines()[1:]
    assert [r.split(",")[2] for r in rows] == ["done"] * 3  # id, optimizer.seed, status


@pytest.mark.slow  # a few seconds: Hydra composes every job's config
def test_the_example_study_plans_and_is_the_one_in_the_docs(tmp_path, monkeypatch):
    repo = Path(__file__).resolve().parent.parent
    example = repo / "jaxarrival" / "data" / "studies" / "fleet_small.yaml"
    monkeypatch.chdir(tmp_path)
    planned = plan(load_spec(example))
    assert len(planned) == 8 and planned[0].job.id == "anp_id-737800_population-case1_seed-0"
    body = example.read_text()
    assert body[body.index("name:"):].strip() in (repo / "docs" / "howto" / "studies.md").read_text()


def test_the_fleet_is_a_study(tmp_path):
    import sys

    import yaml

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "scripts"))
    try:
        import anp_fleet
    finally:
        sys.path.pop(0)
    jets = anp_fleet.jet_ids()
    assert "737800" in jets and "A320-211" in jets and len(jets) > 50
    from jaxarrival.model.anp import anp_ids
    assert len(jets) < len(anp_ids())  # the propeller types are left out
    path = anp_fleet.study_file(tmp_path / "fleet", ["737800", "A320-211"], 512, "ray")
    study = yaml.safe_load(path.read_text())
    assert study["axes"] == {"aircraft.anp_id": ["737800", "A320-211"], "population": ["baseline", "case1", "case2"]}
    assert "optimizer.max_evaluations=512" in study["overrides"] and study["study"] == {"engine": "ray"}
    from jaxarrival.study.spec import load_spec
    assert load_spec(path).output == tmp_path / "fleet"
