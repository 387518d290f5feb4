"""The distributed engines of a study (issue #27): Ray and submitit, run for real on this machine.

The slow tests start a two-node Ray cluster on the loopback interface (``ray start`` twice, one
CPU each) and submitit's LocalExecutor, run the same four small jobs on each, and check that every
job's result.json (less its measured times) and trajectory.csv equal the same job run plainly
(``python -m jaxarrival.optimize``). The fast tests cover the one-line errors: a missing engine
package, a missing Hydra launcher plugin, bad settings.
"""

from __future__ import annotations

import importlib.util
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from jaxarrival.cli import precheck as precheck_module
from jaxarrival.config import compose_config
from jaxarrival.errors import InputError
from jaxarrival.study.engines import ray as ray_engine
from jaxarrival.study.engines import submitit as submitit_engine
from jaxarrival.study.job import Job, JobOutcome, run_job

REPO = Path(__file__).resolve().parent.parent
BIN = Path(sys.executable).parent
TIMING_KEYS = ("wall_time_s", "search_time_s", "evals_per_s")  # measured, differ run to run
DEVICES = "1"  # every engine below gives a job one CPU, so one JAX CPU device


def small_jobs(root: Path) -> list[Job]:
    return [Job(f"seed{i}", ("population=baseline", "optimizer=small", "optimizer.generations=2",
                             "optimizer.polish.enabled=false", "pbn.enabled=false",
                             "figures=false", "parameterization.nodes=21", f"optimizer.seed={i}"),
                str(root / f"seed{i}")) for i in range(4)]


def comparable(run_dir: Path) -> dict:
    result = json.loads((Path(run_dir) / "result.json").read_text())
    for key in TIMING_KEYS:
        result.pop(key)
    return result


def assert_same_runs(runs: dict[str, Path], plain: dict[str, Path]) -> None:
    assert sorted(runs) == sorted(plain)
    for job_id, run_dir in runs.items():
        assert comparable(run_dir) == comparable(plain[job_id]), job_id
        assert ((run_dir / "trajectory.csv").read_bytes()
                == (plain[job_id] / "trajectory.csv").read_bytes()), job_id


def run_small_study(root: Path, *settings: str) -> dict[str, Path]:
    """The four jobs as one study through the study command (``python -m jaxarrival.study``),
    in this process: {plain job id: the study job's run directory}."""
    import yaml

    from jaxarrival.study.cli import main as study_main

    overrides = list(small_jobs(root)[0].overrides[:-1])
    root.mkdir(parents=True, exist_ok=True)
    study = root / "study.yaml"
    study.write_text(yaml.safe_dump({"name": "engines", "overrides": overrides,
                                     "axes": {"optimizer.seed": [0, 1, 2, 3]},
                                     "output": str(root / "study")}))
    assert study_main([str(study), *settings]) == 0
    runs = {}
    for run_dir in sorted((root / "study" / "jobs").iterdir()):
        runs[f"seed{json.loads((run_dir / 'result.json').read_text())['seed']}"] = run_dir
    return runs


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# --------------------------------------------------------------------------------------------
# Fast: the one-line errors


@pytest.mark.parametrize("module, extra", [(ray_engine, "ray"), (submitit_engine, "slurm")])
def test_require_names_the_extra_when_the_package_is_missing(monkeypatch, module, extra):
    package = module.__name__.rsplit(".", 1)[1]
    monkeypatch.setitem(sys.modules, package, None)  # import raises ImportError
    with pytest.raises(InputError, match=rf"^study.engine={package} needs {package}, which is "
                                         rf"not installed \(pip install 'jaxarrival\[{extra}\]'\)$"):
        module.require()


def test_engine_settings_are_checked_in_one_line(tmp_path):
    pytest.importorskip("submitit")
    with pytest.raises(InputError, match="^study.cluster: must be one of local, slurm, debug"):
        submitit_engine.SubmititEngine({"cluster": "pbs", "folder": str(tmp_path)})
    with pytest.raises(InputError, match="^study.folder: "):
        submitit_engine.SubmititEngine({"cluster": "local"})
    engine = submitit_engine.SubmititEngine({"study_dir": str(tmp_path), "slurm": {
        "cpus_per_task": 2, "array_parallelism": 3, "partition": "cpu", "account": "noise"}})
    assert engine.folder == tmp_path / "submitit" and engine.array_parallelism == 3
    pytest.importorskip("ray")
    with pytest.raises(InputError, match="^study.num_cpus_per_job: must be positive, got 0.0"):
        ray_engine.RayEngine({"num_cpus_per_job": 0})


def _toy_job(job: Job) -> JobOutcome:
    return JobOutcome(job.id, "done" if job.id != "bad" else "failed", None, 0.0, None)


def test_submitit_debug_cluster_yields_every_outcome(tmp_path):
    pytest.importorskip("submitit")
    engine = submitit_engine.SubmititEngine({"cluster": "debug", "folder": str(tmp_path)})
    jobs = [Job(name, (), str(tmp_path / name)) for name in ("a", "bad", "c")]
    outcomes = list(engine.run(jobs, _toy_job))
    engine.close()
    assert [(o.id, o.status) for o in outcomes] == [("a", "done"), ("bad", "failed"),
                                                     ("c", "done")]


@pytest.mark.parametrize("launcher, package", [("ray", "hydra-ray-launcher"),
                                               ("slurm", "hydra-submitit-launcher")])
def test_missing_launcher_plugin_is_one_line(monkeypatch, launcher, package):
    monkeypatch.setattr(precheck_module, "_installed", lambda module: False)
    with pytest.raises(InputError) as err:
        precheck_module.precheck(["-m", f"hydra/launcher={launcher}", "population=baseline,case1"])
    assert str(err.value) == (f"hydra/launcher={launcher} needs {package}, which is not "
                              f"installed (pip install {package})")


@pytest.mark.slow
@pytest.mark.skipif(importlib.util.find_spec("hydra_plugins.hydra_ray_launcher") is not None,
                    reason="hydra-ray-launcher is installed")
def test_missing_ray_launcher_from_the_command_line(tmp_path):
    res = subprocess.run([sys.executable, "-m", "jaxarrival.optimize", "-m", "hydra/launcher=ray",
                          "population=baseline,case1", f"hydra.sweep.dir={tmp_path}"],
                         cwd=REPO, capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    assert res.stderr.strip().splitlines() == [
        "error: hydra/launcher=ray needs hydra-ray-launcher, which is not installed "
        "(pip install hydra-ray-launcher)"]


def test_ray_launcher_config_composes():
    # conf/hydra/launcher/ray.yaml once listed `defaults: [ray]`, itself: a RecursionError
    cfg = compose_config("config", ["hydra/launcher=ray"], return_hydra_config=True)
    assert cfg.hydra.launcher._target_ == "hydra_plugins.hydra_ray_launcher.ray_launcher.RayLauncher"
    assert cfg.hydra.launcher.ray.init.address is None


# --------------------------------------------------------------------------------------------
# Slow: four jobs on each engine, against the same jobs run plainly


def _plain(job: Job) -> float:
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-m", "jaxarrival.optimize", *job.overrides,
                          f"hydra.run.dir={job.run_dir}"], cwd=REPO, capture_output=True,
                         text=True, timeout=400, env={**os.environ, "JAXARRIVAL_CPU_DEVICES": DEVICES})
    assert res.returncode == 0, res.stdout + res.stderr
    return time.perf_counter() - t0


@pytest.fixture(scope="module")
def plain_runs(tmp_path_factory) -> dict[str, Path]:
    """The four jobs, each as its own ``python -m jaxarrival.optimize``, two at a time."""
    jobs = small_jobs(tmp_path_factory.mktemp("plain"))
    t0 = time.perf_counter()
    with ThreadPoolExecutor(2) as pool:
        walls = list(pool.map(_plain, jobs))
    print(f"\nplain: 4 jobs two at a time {time.perf_counter() - t0:.1f} s, "
          f"each {', '.join(f'{w:.1f}' for w in walls)} s")
    return {job.id: Path(job.run_dir) for job in jobs}


def _descendants(pids: set[int]) -> set[int]:
    """``pids`` and every process below them (from /proc)."""
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        children.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    found, todo = set(), list(pids)
    while todo:
        pid = todo.pop()
        if pid not in found:
            found.add(pid)
            todo.extend(children.get(pid, ()))
    return found


def _ray_pids(temp_dir: str) -> set[int]:
    """The processes of the Ray nodes started with ``temp_dir`` and their workers."""
    res = subprocess.run(["pgrep", "-f", temp_dir], capture_output=True, text=True)
    return _descendants({int(p) for p in res.stdout.split()}) - {os.getpid()}


def _alive(pids: set[int]) -> set[int]:
    alive = set()
    for pid in pids:
        try:
            os.kill(pid, 0)
            if Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z":
                alive.add(pid)
        except (OSError, IndexError):
            pass
    return alive


@pytest.fixture
def ray_cluster(monkeypatch):
    """A head and a worker node on 127.0.0.1, one CPU each; torn down by process id.

    Not ``ray stop``: it stops every Ray of this user on the machine, not only these two nodes.
    Token authentication on, with a token of this cluster's own in the environment of its nodes
    and of this process (the study's drivers inherit it): Ray enables it by default for a new
    cluster in the version installed here (2.61) and refuses to start a head without a token;
    Rays from 2.52 take the same token, older ones ignore both.
    """
    import secrets

    pytest.importorskip("ray")
    temp_dir = tempfile.mkdtemp(prefix="jaxarrival-ray-", dir="/tmp")  # short: Ray's sockets
    port = free_port()
    monkeypatch.setenv("RAY_AUTH_MODE", "token")
    monkeypatch.setenv("RAY_AUTH_TOKEN", secrets.token_hex(32))
    env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0"}
    common = ["--num-cpus=1", "--disable-usage-stats", f"--temp-dir={temp_dir}",
              "--object-store-memory=100000000", "--node-ip-address=127.0.0.1"]

    def node_ports():
        return [f"--{name}={free_port()}" for name in (
            "node-manager-port", "object-manager-port", "dashboard-agent-listen-port",
            "dashboard-agent-grpc-port", "metrics-export-port", "runtime-env-agent-port")]

    t0 = time.perf_counter()
    try:
        for args in (["--head", f"--port={port}", "--include-dashboard=false"],
                     [f"--address=127.0.0.1:{port}"]):
            res = subprocess.run([str(BIN / "ray"), "start", *args, *common, *node_ports()],
                                 env=env, capture_output=True, text=True, timeout=180)
            assert res.returncode == 0, res.stdout + res.stderr
        start_s = time.perf_counter() - t0
        yield {"address": f"127.0.0.1:{port}", "start_s": start_s, "temp_dir": temp_dir}
    finally:
        pids = _ray_pids(temp_dir)
        for sig in (signal.SIGTERM, signal.SIGKILL):
            for pid in _alive(pids):
                try:
                    os.kill(pid, sig)
                except OSError:
                    pass
            deadline = time.monotonic() + 15
            while _alive(pids) and time.monotonic() < deadline:
                time.sleep(0.2)
        left = _alive(_ray_pids(temp_dir) | pids)
        assert not left, f"Ray processes left: {left}"


def _rss_mb(pids) -> list[float]:
    out = []
    for pid in pids:
        try:
            status = Path(f"/proc/{pid}/status").read_text()
        except OSError:
            continue
        out += [int(line.split()[1]) / 1024 for line in status.splitlines()
                if line.startswith("VmRSS:")]
    return out


@pytest.mark.slow
@pytest.mark.xdist_group("study_engines")
def test_ray_engine_on_a_two_node_cluster_equals_plain_runs(ray_cluster, plain_runs, tmp_path):
    jobs = small_jobs(tmp_path)
    engine = ray_engine.RayEngine({"address": ray_cluster["address"], "num_cpus_per_job": 1})
    t0 = time.perf_counter()
    try:
        outcomes = list(engine.run(jobs, run_job))
        wall = time.perf_counter() - t0
        nodes = [n for n in engine.ray.nodes() if n["Alive"]]
        workers = _rss_mb(p for p in _ray_pids(ray_cluster["temp_dir"])
                          if Path(f"/proc/{p}/cmdline").read_bytes().startswith(b"ray::"))
    finally:
        engine.close()
    assert len(nodes) == 2
    assert sorted(o.id for o in outcomes) == [j.id for j in jobs]
    assert all(o.status == "done" for o in outcomes), outcomes
    print(f"\nray: cluster start {ray_cluster['start_s']:.1f} s, connect {engine.init_s:.1f} s, "
          f"4 jobs {wall:.1f} s (incl. connect), each {[round(o.wall_s, 1) for o in outcomes]} s, "
          f"peak RSS {[round(o.peak_rss_mb) for o in outcomes]} MiB, "
          f"worker RSS after {[round(r) for r in workers]} MiB")
    assert_same_runs({j.id: Path(j.run_dir) for j in jobs}, plain_runs)
    # the same four jobs as a study on that cluster, through the study command
    assert_same_runs(run_small_study(tmp_path / "cli", "study.engine=ray",
                                     f"study.address={ray_cluster['address']}"), plain_runs)


@pytest.mark.slow
@pytest.mark.xdist_group("study_engines")
def test_submitit_local_engine_equals_plain_runs(plain_runs, tmp_path):
    pytest.importorskip("submitit")
    jobs = small_jobs(tmp_path / "jobs")
    # two at a time, one CPU each: the same share of this machine as the Ray cluster's
    engine = submitit_engine.SubmititEngine({"cluster": "local", "folder": str(tmp_path / "sub"),
                                             "slurm": {"cpus_per_task": 1, "timeout_min": 10,
                                                       "array_parallelism": 2},
                                             "poll_s": 0.2})
    t0 = time.perf_counter()
    try:
        outcomes = list(engine.run(jobs, run_job))
    finally:
        engine.close()
    wall = time.perf_counter() - t0
    assert sorted(o.id for o in outcomes) == [j.id for j in jobs]
    assert all(o.status == "done" for o in outcomes), outcomes
    print(f"\nsubmitit local: 4 jobs {wall:.1f} s, each {[round(o.wall_s, 1) for o in outcomes]} s, "
          f"peak RSS {[round(o.peak_rss_mb) for o in outcomes]} MiB")
    assert_same_runs({j.id: Path(j.run_dir) for j in jobs}, plain_runs)
    # the same four jobs as a study through submitit's local executor, by the study command
    assert_same_runs(run_small_study(tmp_path / "cli", "study.engine=submitit",
                                     "study.slurm={cpus_per_task: 1, array_parallelism: 2}"), plain_runs)
