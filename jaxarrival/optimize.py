"""The optimiser driver: ``python -m jaxarrival.optimize [overrides]`` (Hydra).

Finds the arrival trajectory that wakes the fewest people: a real-coded GA over the normalised
free control points (R restarts side by side, one jitted call per chunk of generations), then an
optax polish of each restart's best, then a float64 re-evaluation of the finalists. Sweeps are
Hydra multiruns::

    python -m jaxarrival.optimize -m population=baseline,case1,case2 parameterization.order=4,6,8

Each run writes into its Hydra output directory, every file atomically (temporary file + rename):
``config.json``, ``checkpoint.npz`` and ``convergence.csv`` after every chunk of
``optimizer.checkpoint_every`` generations, then ``result.json``, ``trajectory.csv``,
``observers.csv`` and the figures. ``resume=<run dir>`` continues an interrupted run in that
directory, bit-identically to an uninterrupted one.

The library function is :func:`optimize`; :func:`hydra_main` only validates, calls and writes.
"""

from __future__ import annotations

import csv
import io
import json
import logging
import math
import os
import sys
import time
from pathlib import Path

import numpy as np
from hydra.experimental.callback import Callback

from jaxarrival.cli_common import CONF_DIR, atomic_write_json, atomic_write_text, compose_config
from jaxarrival.errors import InputError

log = logging.getLogger("jaxarrival.optimize")

CHECKPOINT = "checkpoint.npz"
CONFIG_JSON = "config.json"
CONVERGENCE_COLUMNS = ("generation", "restart", "best_feasible", "median_feasible",
                       "feasible_share", "best_violation")


# --------------------------------------------------------------------------------------------
# Files
# --------------------------------------------------------------------------------------------

def _csv_text(header, rows) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    return buf.getvalue()


def _fmt(x) -> str:
    if isinstance(x, str):
        return x
    x = float(x)
    return repr(x) if math.isfinite(x) else ("inf" if x > 0 else "-inf")


def save_checkpoint(path: Path, state, conv: np.ndarray) -> None:
    """GA state and convergence rows as an .npz (no pickle), written atomically."""
    arrays = {name: np.asarray(getattr(state, name)) for name in state._fields}
    arrays["convergence"] = conv
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "wb") as f:
        f.write(buf.getvalue())
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def load_checkpoint(path: Path, state_cls):
    """Read a checkpoint written by :func:`save_checkpoint` (``allow_pickle=False``)."""
    import jax.numpy as jnp

    try:
        with np.load(path, allow_pickle=False) as data:
            state = state_cls(**{name: jnp.asarray(data[name]) for name in state_cls._fields})
            conv = np.array(data["convergence"])
    except (OSError, KeyError, ValueError) as err:
        raise InputError(f"resume: cannot read {path}: {err}") from None
    return state, conv


def _config_for_compare(cfg: dict) -> dict:
    out = {k: v for k, v in cfg.items() if k not in ("hydra", "resume")}
    return json.loads(json.dumps(out))


def _first_difference(a, b, prefix="") -> str | None:
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            d = _first_difference(a.get(k), b.get(k), f"{prefix}.{k}" if prefix else str(k))
            if d:
                return d
        return None
    return None if a == b else f"{prefix} ({b!r} in the run, {a!r} now)"


def _remove_stale_temporaries(out_dir: Path) -> None:
    """Delete the temporary files (``.<name>*.tmp``) that a killed run left behind."""
    for tmp in out_dir.glob(".*.tmp"):
        if tmp.is_file():
            tmp.unlink(missing_ok=True)


def check_writable(out_dir: Path) -> None:
    """Fail before the long run if the output directory cannot be written."""
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        probe = out_dir / ".write-test.tmp"
        probe.write_text("ok")
        probe.unlink()
    except OSError as err:
        raise InputError(f"output directory {out_dir}: cannot be written ({err.strerror or err})") from None


# --------------------------------------------------------------------------------------------
# The optimisation
# --------------------------------------------------------------------------------------------

def _convergence_rows(start_gen: int, metrics) -> np.ndarray:
    best = np.asarray(metrics.best_feasible)       # (G, R)
    med = np.asarray(metrics.median_feasible)
    share = np.asarray(metrics.feasible_share)
    viol = np.asarray(metrics.best_violation)
    g, r = best.shape
    gens = np.repeat(np.arange(start_gen + 1, start_gen + g + 1), r)
    rest = np.tile(np.arange(r), g)
    return np.stack([gens, rest, best.reshape(-1), med.reshape(-1), share.reshape(-1),
                     viol.reshape(-1)], axis=1).astype(np.float64)


def _write_convergence(path: Path, conv: np.ndarray) -> None:
    rows = [[str(int(r[0])), str(int(r[1]))] + [_fmt(v) for v in r[2:]] for r in conv]
    atomic_write_text(path, _csv_text(CONVERGENCE_COLUMNS, rows))


def _ga_params(opt, n_free: int):
    import jax.numpy as jnp

    from jaxarrival.ga import GAParams

    mut = opt.mutation_prob if opt.mutation_prob is not None else 1.0 / n_free
    f = lambda v: jnp.asarray(v, jnp.float32)  # noqa: E731
    return GAParams(crossover_prob=f(opt.crossover_prob), crossover_eta=f(opt.crossover_eta),
                    mutation_prob=f(mut), mutation_eta=f(opt.mutation_eta),
                    differential_weight=f(opt.differential_weight))


def optimize(typed, out_dir: Path, config_dict: dict, resume_dir: Path | None = None) -> dict:
    """Run the whole optimisation and write every output file into ``out_dir``.

    Args:
        typed: the validated :class:`jaxarrival.config.OptimizeConfig`.
        out_dir: where the files go (the resumed run's directory when resuming).
        config_dict: the resolved configuration, recorded in config.json and result.json.
        resume_dir: continue the run saved there.

    Returns:
        The result dictionary written to result.json.
    """
    import jax
    import jax.numpy as jnp

    from jaxarrival.evaluate import (
        as_observers, make_batch_evaluator, normalised_from_control_points,
        straight_line_control_points,
    )
    from jaxarrival.ga import GAState, best_of, make_ga
    from jaxarrival.model import build_model
    from jaxarrival.population import load_population, warn_if_box_uncovered

    t_start = time.perf_counter()
    opt, par = typed.optimizer, typed.parameterization
    order, nodes = par.order, par.nodes
    model = build_model(typed)
    pop = load_population(typed.population)
    box = {k: getattr(par.box, k) for k in ("x_min_m", "x_max_m", "y_min_m", "y_max_m")}
    warn_if_box_uncovered(pop, box, typed.population.margin_m)

    check_writable(out_dir)
    _remove_stale_temporaries(out_dir)
    ckpt_path = out_dir / CHECKPOINT
    compare_cfg = _config_for_compare(config_dict)
    if typed.population.path is not None and isinstance(compare_cfg.get("population"), dict):
        # the file itself, not the path as given: a resume from another working directory with
        # the same relative path must not read another file unnoticed
        compare_cfg["population"]["path"] = str(typed.population.path)
    if resume_dir is not None:
        saved_cfg_path = resume_dir / CONFIG_JSON
        if not (resume_dir / CHECKPOINT).is_file() or not saved_cfg_path.is_file():
            raise InputError(f"resume: {resume_dir} holds no run (no {CHECKPOINT} and {CONFIG_JSON})")
        saved = json.loads(saved_cfg_path.read_text())
        diff = _first_difference(compare_cfg, saved)
        if diff:
            raise InputError(f"resume: {resume_dir} holds a run of another config: {diff}")
    else:
        atomic_write_json(out_dir / CONFIG_JSON, compare_cfg)

    ev = make_batch_evaluator(order, nodes, pop, model, chunk=opt.eval_chunk,
                              observer_tile=opt.observer_tile)
    ga = make_ga(ev.evaluate, restarts=opt.restarts, population_size=opt.population_size,
                 n_free=ev.n_free, elite=opt.elite, tournament=opt.tournament,
                 survival=opt.survival, variation=opt.variation)
    params = _ga_params(opt, ev.n_free)
    per_gen = opt.restarts * opt.population_size

    if resume_dir is not None:
        state, conv = load_checkpoint(ckpt_path, GAState)
        log.info("resuming %s at generation %d", resume_dir, int(state.generation))
    else:
        seeds = None
        if opt.seed_straight_line:
            line = straight_line_control_points(model, order)
            seeds = np.clip(normalised_from_control_points(line, model), 0.0, 1.0)[None, :]
        state = ga.init(jax.random.PRNGKey(opt.seed), params, seeds=seeds)
        conv = np.zeros((0, len(CONVERGENCE_COLUMNS)))
        save_checkpoint(ckpt_path, state, conv)

    gen = int(state.generation)
    t_loop = time.perf_counter()
    gens_done_here = 0
    while gen < opt.generations:
        n = min(opt.checkpoint_every, opt.generations - gen)
        t0 = time.perf_counter()
        state, metrics = ga.run_chunk(state, params, n)
        jax.block_until_ready(state.population)
        dt = time.perf_counter() - t0
        conv = np.concatenate([conv, _convergence_rows(gen, metrics)])
        gen = int(state.generation)
        gens_done_here += n
        save_checkpoint(ckpt_path, state, conv)
        _write_convergence(out_dir / "convergence.csv", conv)
        best = float(np.min(np.asarray(metrics.best_feasible)[-1]))
        share = float(np.mean(np.asarray(metrics.feasible_share)[-1]))
        rate = n * per_gen / dt
        left = (opt.generations - gen) * per_gen / rate
        log.info("generation %d/%d | best feasible awakenings %s | feasible share %.0f%% | "
                 "%.0f evals/s | %s left", gen, opt.generations,
                 f"{best:.1f}" if math.isfinite(best) else "none yet", 100 * share, rate,
                 _duration(left))
    ga_seconds = time.perf_counter() - t_loop

    # Each restart's best, then the polish.
    idx = np.asarray(best_of(state))
    pop_arr = np.asarray(state.population)
    best_p = pop_arr[np.arange(opt.restarts), idx]                     # (R, D)
    best_j = np.asarray(state.awakenings)[np.arange(opt.restarts), idx]
    best_v = np.asarray(state.violation)[np.arange(opt.restarts), idx]
    polish_gain = np.zeros(opt.restarts)
    polish_evals = 0
    if opt.polish.enabled and opt.polish.steps > 0:
        from jaxarrival.polish import make_polisher

        polish = make_polisher(order, nodes, as_observers(pop), model, steps=opt.polish.steps,
                               learning_rate=opt.polish.learning_rate, penalty=opt.polish.penalty,
                               evaluator=ev, observer_tile=opt.observer_tile)
        p_new, j_new, v_new, gain = (np.asarray(a) for a in polish(jnp.asarray(best_p)))
        polish_gain = gain
        best_p, best_j, best_v = p_new, j_new, v_new
        polish_evals = opt.restarts * opt.polish.steps
        log.info("polish gained %s awakenings per restart", np.round(gain, 2).tolist())

    # Final numbers in float64.
    finalists = _reevaluate_float64(best_p, order, nodes, pop, model)
    order_idx = sorted(range(opt.restarts),
                       key=lambda r: (not finalists[r]["feasible"],
                                      finalists[r]["max_violation"] if not finalists[r]["feasible"] else 0.0,
                                      finalists[r]["awakenings"]))
    best_r = order_idx[0]
    rep = finalists[best_r]["report"]
    evals = (gen + 1) * per_gen + polish_evals
    wall = time.perf_counter() - t_start
    feas_j = [f["awakenings"] for f in finalists if f["feasible"]]
    result = _result_dict(typed, config_dict, model, pop, rep, best_p[best_r], finalists, best_r,
                          feas_j, polish_gain, evals, wall, ga_seconds, gens_done_here, per_gen,
                          float(np.asarray(best_j)[best_r]))
    _write_trajectory_csv(out_dir / "trajectory.csv", rep, model)
    _write_observers_csv(out_dir / "observers.csv", rep, pop, model)
    atomic_write_json(out_dir / "result.json", result)
    if typed.figures:
        from jaxarrival.plots import save_run_figures

        save_run_figures(out_dir)
    log.info("best: %.1f awakenings, %.1f s, feasible %s (restart %d); wrote %s",
             rep.awakenings, rep.flight_time_s, rep.feasible, best_r, out_dir)
    return result


def _duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    m, s = divmod(int(round(seconds)), 60)
    return f"{m}m{s:02d}s" if m else f"{s}s"


def _reevaluate_float64(best_p, order, nodes, pop, model) -> list[dict]:
    import jax
    import jax.numpy as jnp

    from jaxarrival.evaluate import (
        as_observers, control_points_from_normalised, evaluate_trajectory, make_trajectory_evaluator,
    )

    out = []
    with jax.enable_x64(True):
        obs = as_observers(pop, jnp.float64)
        run = make_trajectory_evaluator(order, nodes, obs, model, jnp.float64)
        for p in best_p:
            cp = np.asarray(control_points_from_normalised(jnp.asarray(p, jnp.float64), model, order))
            rep = evaluate_trajectory(cp, obs, model, nodes=nodes, dtype=jnp.float64, evaluator=run)
            out.append(dict(report=rep, awakenings=rep.awakenings, feasible=rep.feasible,
                            max_violation=rep.max_violation, flight_time_s=rep.flight_time_s,
                            p=np.asarray(p, np.float64)))
    return out


def _margins(rep) -> dict:
    """Largest signed violation per kind (negative: the margin left to the nearer bound)."""
    out = {}
    for kind in rep.violations._fields:
        v = float(np.max(np.asarray(getattr(rep.violations, kind))))
        out[kind] = None if v == -math.inf else v
    return out


def _result_dict(typed, config_dict, model, pop, rep, p_best, finalists, best_r, feas_j,
                 polish_gain, evals, wall, ga_seconds, gens_here, per_gen, search_j) -> dict:
    import jax

    import jaxarrival

    cp = rep.control_points_m
    restarts_j = [f["awakenings"] for f in finalists]
    stats = {}
    if feas_j:
        stats = {"best": float(np.min(feas_j)), "median": float(np.median(feas_j)),
                 "worst": float(np.max(feas_j))}
    return {
        "awakenings": rep.awakenings,
        "flight_time_s": rep.flight_time_s,
        "feasible": rep.feasible,
        "max_violation": rep.max_violation,
        "constraint_report": _margins(rep),
        "control_points_m": {k: cp[i].tolist() for i, k in enumerate(("x_m", "y_m", "h_m"))},
        "control_points_normalised": np.asarray(p_best, float).tolist(),
        "restarts": {
            "best_restart": best_r,
            "awakenings": restarts_j,
            "feasible": [f["feasible"] for f in finalists],
            "flight_time_s": [f["flight_time_s"] for f in finalists],
            "max_violation": [f["max_violation"] for f in finalists],
            "feasible_stats": stats,
        },
        "polish_gain": np.asarray(polish_gain, float).tolist(),
        "search_awakenings_float32": search_j,
        "evaluations": int(evals),
        "wall_time_s": wall,
        "ga_time_s": ga_seconds,
        "evals_per_s": (gens_here * per_gen / ga_seconds) if ga_seconds > 0 and gens_here else None,
        "population": {
            "name": pop.name, "path": typed.population.path,
            "observers": int(len(pop.x_m)), "residents": float(np.sum(pop.residents)),
            "grid_shape": list(pop.grid_shape) if pop.grid_shape else None,
            "cell_dx_m": getattr(typed.population, "cell_dx_m", None),
            "cell_dy_m": getattr(typed.population, "cell_dy_m", None),
            "extent_m": list(pop.extent_m),
        },
        "scenario": {
            "initial": dict(zip(("x_m", "y_m", "h_m"), model.end_points_m[:, 0].tolist())),
            "final": dict(zip(("x_m", "y_m", "h_m"), model.end_points_m[:, 1].tolist())),
        },
        "configuration_names": list(model.configuration_names),
        "versions": {"jaxarrival": jaxarrival.__version__, "jax": jax.__version__,
                     "backend": jax.default_backend(), "devices": len(jax.devices())},
        "seed": typed.optimizer.seed,
        "config": config_dict,
    }


def _write_trajectory_csv(path: Path, rep, model) -> None:
    from jaxarrival.report import TRAJECTORY_COLUMNS, trajectory_columns

    cols = trajectory_columns(rep, model)
    text = {"configuration", "configuration_index"}
    rows = [[str(cols[c][k]) if c in text else _fmt(cols[c][k]) for c in TRAJECTORY_COLUMNS]
            for k in range(len(cols["t_s"]))]
    atomic_write_text(path, _csv_text(TRAJECTORY_COLUMNS, rows))


def _write_observers_csv(path: Path, rep, pop, model) -> None:
    from jaxarrival.report import OBSERVER_COLUMNS, observer_columns

    cols = observer_columns(rep, pop, model)
    rows = [[_fmt(v) for v in r] for r in zip(*(cols[c] for c in OBSERVER_COLUMNS))]
    atomic_write_text(path, _csv_text(OBSERVER_COLUMNS, rows))


# --------------------------------------------------------------------------------------------
# Entry points
# --------------------------------------------------------------------------------------------

def _is_multirun() -> bool:
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    return HydraConfig.get().mode == RunMode.MULTIRUN


def run_job(cfg) -> dict | None:
    """The Hydra task: validate, optimise, write. Bad input: one line, exit status 2.

    In a multirun sweep a job with bad input fails alone: its error goes to ``error.txt`` in its
    directory and the log, and the other jobs go on. Any other exception is also written to
    ``error.txt`` (type and message) before Hydra reports it. File paths in the config
    (``population.path``, ``resume``) are taken from the directory the command was started in,
    also with ``hydra.job.chdir=true``.
    """
    import dataclasses

    from hydra.core.hydra_config import HydraConfig
    from hydra.utils import to_absolute_path
    from omegaconf import OmegaConf

    from jaxarrival.config import OptimizeConfig, check_model_config, check_optimizer_config, typed_config

    out_dir = Path(HydraConfig.get().runtime.output_dir)
    try:
        typed = typed_config(cfg, OptimizeConfig)
        check_model_config(typed)
        check_optimizer_config(typed.optimizer)
        if typed.population.path is not None:
            # the typed copy (read, compared on resume, result.json's population.path);
            # result.json's config keeps the path as given
            typed.population = dataclasses.replace(
                typed.population, path=to_absolute_path(str(typed.population.path)))
        resume_dir = None
        if typed.resume:
            resume_dir = Path(to_absolute_path(str(typed.resume)))
            if not resume_dir.is_dir():
                raise InputError(f"resume: {typed.resume} is not a directory")
        config_dict = OmegaConf.to_container(cfg, resolve=True)
        return optimize(typed, resume_dir or out_dir, config_dict, resume_dir=resume_dir)
    except InputError as err:
        if _is_multirun():
            log.error("job failed: %s", err)
            atomic_write_text(out_dir / "error.txt", f"{err}\n")
            return None
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    except Exception as err:
        if _is_multirun():
            message = " ".join(f"{type(err).__name__}: {err}".split())
            log.error("job failed: %s", message)
            atomic_write_text(out_dir / "error.txt", f"{message}\n")
        raise


class SweepStatus(Callback):
    """Hydra callback (``hydra.callbacks.sweep_status`` in conf/config.yaml): a sweep in which a
    job failed ends with one line naming the failed jobs and exit status 2, after every other job
    has finished (with any launcher: it reads the jobs' ``error.txt`` in the sweep directory)."""

    def on_multirun_start(self, config, **kwargs) -> None:
        self._started = time.time()

    def on_multirun_end(self, config, **kwargs) -> None:
        sweep = Path(str(config.hydra.sweep.dir))
        started = getattr(self, "_started", 0.0) - 1.0
        failed = sorted((p.parent.name for p in sweep.glob("*/error.txt")
                         if p.stat().st_mtime >= started), key=lambda n: (len(n), n))
        if failed:
            first = (sweep / failed[0] / "error.txt").read_text().strip()
            print(f"error: {len(failed)} job(s) of the sweep failed ({', '.join(failed)}); "
                  f"{failed[0]}: {first}", file=sys.stderr)
            sys.exit(2)


def _overrides_to_check(argv: list[str]) -> list[list[str]]:
    """Override lists that cover every value of every sweep (the others at their first value)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    plain = [a for a in argv if not a.startswith("-")
             and not a.lstrip("+~").startswith("hydra.") and not a.lstrip("+~").startswith("hydra/")]
    try:
        parsed = OverridesParser.create().parse_overrides(plain)
    except HydraException as err:
        raise InputError(" ".join(str(err).split())) from None
    choices = []
    for text, ov in zip(plain, parsed):
        if ov.is_sweep_override():
            values = [f"{ov.get_key_element()}={v}" for v in ov.sweep_string_iterator()]
            choices.append(values or [None])
        else:
            choices.append([text])
    firsts = [c[0] for c in choices]
    lists = [[o for o in firsts if o is not None]]
    for i, values in enumerate(choices):
        for v in values[1:]:
            lists.append([o for o in firsts[:i] + [v] + firsts[i + 1:] if o is not None])
    return lists


def precheck_output_dir(argv: list[str]) -> None:
    """Fail before Hydra starts if the run (or sweep) directory cannot be created or written.

    Raises:
        InputError: naming the setting (hydra.run.dir / hydra.sweep.dir) and the path.
    """
    multirun = any(a in ("-m", "--multirun") for a in argv)
    key = "hydra.sweep.dir" if multirun else "hydra.run.dir"
    value = "multirun" if multirun else "outputs"
    for a in argv:
        if a.startswith(key + "="):
            value = a.split("=", 1)[1]
    path = Path(value.split("${", 1)[0] or ".")
    if not path.is_absolute():
        path = Path.cwd() / path
    probe = path
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir() or not os.access(probe, os.W_OK | os.X_OK):
        raise InputError(f"{key}: cannot write to {value} ({probe} is not a writable directory)")


def main() -> None:
    """Console entry point (``jaxarrival-optimize``, ``python -m jaxarrival.optimize``)."""
    import hydra

    argv = sys.argv[1:]
    try:
        precheck_output_dir(argv)
    except InputError as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    try:
        # Check the overrides ourselves first, so that a typo is one line and exit status 2
        # (every value of a sweep over a config group: Hydra would stop the whole sweep on it).
        for overrides in _overrides_to_check(argv):
            compose_config("config", overrides)
    except InputError as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    logging.getLogger("jax").setLevel(logging.WARNING)
    import warnings

    warnings.formatwarning = lambda message, category, *args, **kwargs: f"warning: {message}\n"
    task = hydra.main(config_path=CONF_DIR, config_name="config", version_base="1.3")(run_job)
    try:
        task()
    except SystemExit as ex:
        # Hydra reports its own configuration errors with status 1: bad input is status 2 here.
        sys.exit(2 if ex.code == 1 else ex.code)


if __name__ == "__main__":
    main()
