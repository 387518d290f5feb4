"""Shared test set-up: CPU backend, float64 enabled, model builders, hard-coded trajectories.

jaxarrival must be imported before jax (it asks XLA for one CPU device per core). x64 is enabled
once for the whole session: the package's kernels take explicit dtypes, so the float32 evaluators
still run in float32. Expensive compiled evaluators are built in module-scoped fixtures of the
test modules themselves; this file provides cheap builders and data, the one finished run that
the lock and resume tests share, and a check that no test leaves logging handlers behind.
"""

from __future__ import annotations

import functools
import logging
import os
import pathlib
import sys

os.environ.setdefault("JAX_PLATFORMS", "cpu")
# Most of the suite's time is XLA compiling, and many tests (and the CLIs they start in
# subprocesses, which inherit this) compile the same functions: JAX's persistent compilation
# cache keeps each executable once. With filelock (a dev dependency) JAX guards the cache
# folder with a file lock once it has a size limit, so the pytest-xdist workers and their
# subprocesses share one folder, and what one worker compiled the other reads (a fresh clone's
# suite: 6 min 34 s against 8 min 37 s with one folder per worker). Without filelock, one folder
# per worker: a worker and its subprocesses run one at a time, so no two write one folder at once.
try:
    import filelock  # noqa: F401
    _CACHE = pathlib.Path(__file__).resolve().parent.parent / ".pytest_cache" / "jax"
    os.environ.setdefault("JAX_COMPILATION_CACHE_MAX_SIZE", str(8 * 2**30))
except ImportError:
    _CACHE = pathlib.Path(__file__).resolve().parent.parent / ".pytest_cache" / (
        "jax-" + os.environ.get("PYTEST_XDIST_WORKER", "main"))
os.environ.setdefault("JAX_COMPILATION_CACHE_DIR", str(_CACHE))
os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0")
os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES", "0")

import jaxarrival  # noqa: E402,F401  (before jax)
import jax  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

jax.config.update("jax_enable_x64", True)

TESTS_DIR = pathlib.Path(__file__).resolve().parent
REPO = TESTS_DIR.parent
CONF_DIR = REPO / "jaxarrival" / "conf"
SCRIPTS_DIR = REPO / "scripts"

# --------------------------------------------------------------------------------------------
# Hard-coded trajectories (order 6, the default). Interior control points in metres; the end
# points are the paper's scenario (docs/model.md section 1).
X0, Y0, H0 = -57869.0, 12000.0, 10000.0 * 0.3048
XF, YF, HF = -11341.0, 0.0, 2000.0 * 0.3048

# A smooth, curved, banked (both ways, up to 21 deg) trajectory that is feasible in float64 with
# a margin of 0.02 (found by a random search around the straight line with the batch evaluator,
# then rounded to whole metres). It flies every flap configuration.
FEASIBLE_CP = np.array([
    [X0, -54822.0, -45338.0, -22120.0, -49724.0, -31013.0, XF],
    [Y0, 24174.0, 23910.0, 1521.0, -6513.0, -23602.0, YF],
    [H0, 2870.0, 3126.0, 2579.0, 1595.0, 2679.0, HF],
])

# A gently curved, infeasible one (the straight line with the middle points pushed sideways).
_S = np.linspace(0.0, 1.0, 7)
STRAIGHT_CP = np.array([X0 + (XF - X0) * _S, Y0 + (YF - Y0) * _S, H0 + (HF - H0) * _S])
CURVED_CP = STRAIGHT_CP.copy()
CURVED_CP[1, 2:5] += [8000.0, -6000.0, 3000.0]
CURVED_CP[2, 2:5] += [-300.0, 200.0, -100.0]


def compose_typed(*overrides: str):
    """The typed, checked EvaluateConfig for the given Hydra overrides."""
    from jaxarrival.config import load_config

    return load_config("evaluate", overrides)[0]


@functools.lru_cache(maxsize=None)
def _model_for(overrides: tuple[str, ...]):
    from jaxarrival.model import build_model

    tc = compose_typed(*overrides)
    return tc, build_model(tc)


@pytest.fixture(scope="session")
def model_for():
    """model_for(*overrides) -> (typed config, Model), cached per override set."""
    return lambda *overrides: _model_for(tuple(overrides))


@pytest.fixture(scope="session")
def model(model_for):
    """The default model (conf/evaluate.yaml)."""
    return model_for()[1]


@pytest.fixture(scope="session")
def baseline():
    """The built-in uniform population map (1 728 observers)."""
    from jaxarrival.populations import builtin_map

    return builtin_map("baseline")


@pytest.fixture(scope="session")
def nr():
    """The independent NumPy reference (scripts/numpy_reference.py), imported through sys.path."""
    if str(SCRIPTS_DIR) not in sys.path:
        sys.path.insert(0, str(SCRIPTS_DIR))
    import numpy_reference

    return numpy_reference


@pytest.fixture(scope="session")
def few_observers(baseline):
    """A few dozen observers of the baseline map: every 37th cell (47 observers), (N, 3)."""
    obs = np.stack([baseline.x_m, baseline.y_m, baseline.residents], axis=1)[::37]
    return np.ascontiguousarray(obs)


@pytest.fixture(scope="session")
def trajectories():
    """Hard-coded order-6 trajectories by name (copies): straight (infeasible on thrust), curved
    (infeasible), feasible (curved and banked both ways)."""
    return {"straight": STRAIGHT_CP.copy(), "curved": CURVED_CP.copy(), "feasible": FEASIBLE_CP.copy()}


@pytest.fixture(scope="session")
def feasible_cp(trajectories):
    return trajectories["feasible"]


@pytest.fixture(scope="session")
def conf_dir() -> pathlib.Path:
    return CONF_DIR


@pytest.fixture(scope="session")
def compose():
    """compose(*overrides) -> the typed, checked config (not cached: for one-off configs)."""
    return compose_typed


# One finished run, made by a small sweep in-process through the Hydra entry point, shared by the
# lock and resume tests (test_locks_interrupts.py, test_resume.py): session-scoped so that it
# runs once; those tests are one xdist_group, so that under make test (--dist loadgroup) it runs
# on one worker only.

@pytest.fixture(scope="session")
def sweep_with_locked_job(tmp_path_factory):
    """-m optimizer.seed=0,1 with job 0's directory locked by another process: job 0 fails, job 1
    finishes (the finished run below)."""
    from helpers import SMALL, hold_lock, run_main, write_small_grid

    work = tmp_path_factory.mktemp("work")
    write_small_grid(work / "grid.csv")
    sweep = work / "multi"
    (sweep / "0").mkdir(parents=True)
    holder = hold_lock(sweep / "0")
    try:
        code, err = run_main(["-m", *SMALL, "optimizer.seed=0,1", f"hydra.sweep.dir={sweep}",
                              "hydra.sweep.subdir=${hydra:job.num}"], work)
    finally:
        holder.kill()
        holder.wait()
    return work, sweep, code, err


@pytest.fixture(scope="session")
def finished(sweep_with_locked_job):
    work, sweep, _, _ = sweep_with_locked_job
    assert (sweep / "1" / "result.json").is_file()
    return work, sweep / "1"


@pytest.fixture(autouse=True)
def _no_leftover_log_handlers():
    """Fail the test after which the root (or hydra) logger holds a handler that is not pytest's.

    Such a handler outlives the test that made it: one bound to that test's captured stdout
    (Hydra's job logging does this in an in-process run, see NO_HYDRA_LOGGING in
    tests/helpers.py) writes into a stream pytest has moved on from, in every later test of the
    process. Removed and closed here, so that one test fails and not the ones after it.
    """
    yield
    leftover = [(logger, h) for logger in (logging.getLogger(), logging.getLogger("hydra"))
                for h in logger.handlers if not type(h).__module__.startswith("_pytest")]
    for logger, h in leftover:
        logger.removeHandler(h)
        h.close()
    if leftover:
        pytest.fail("the test left logging handlers behind: "
                    + ", ".join(f"{logger.name}: {h!r}" for logger, h in leftover), pytrace=False)


# Hypothesis: one fixed profile (no deadline: the first example compiles; derandomized, so a run
# is reproducible and CI cannot go red on a new random example). HYPOTHESIS_PROFILE=explore
# draws fresh examples for a hunt.
from hypothesis import settings as _hyp_settings  # noqa: E402

_hyp_settings.register_profile("jaxarrival", deadline=None, derandomize=True, print_blob=True)
_hyp_settings.register_profile("explore", deadline=None, derandomize=False, print_blob=True)
_hyp_settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "jaxarrival"))
