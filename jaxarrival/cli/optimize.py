"""``python -m jaxarrival.optimize [overrides]``: the Hydra app of the optimiser (thin).

Parse and check the overrides, validate the config, run :func:`jaxarrival.search.driver.run_search`
and write the run directory (:mod:`jaxarrival.io.rundir`). Sweeps are Hydra multiruns::

    python -m jaxarrival.optimize -m population=baseline,case1,case2 optimizer=cmaes parameterization.order=4,6,8

Each run writes into its Hydra output directory, every file atomically: ``config.json``,
``checkpoint.npz`` and ``convergence.csv`` after every chunk of ``optimizer.checkpoint_every``
generations, then ``result.json``, ``trajectory.csv``, ``observers.csv`` and the figures.
``resume=<run dir>`` continues an interrupted run in that directory, bit-identically to an
uninterrupted one. Bad input, a damaged or foreign file of the run directory, an input file that
changed since the run started, a run directory another run holds locked: one line on stderr, exit
status 2, nothing in the directory changed. A disk that refuses a file mid-run (full, a file-size
limit, read-only): one line naming the file, exit status 2, every file already there intact, and
``resume=`` finishes the run once there is room. SIGINT / SIGTERM: the chunk being computed is
finished and checkpointed, one line gives the command that resumes, exit status 130 / 143.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import logging
import shlex
import sys
import time
from pathlib import Path

import hydra
import jax
import jax.numpy as jnp
import numpy as np
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from hydra.utils import get_original_cwd, to_absolute_path
from omegaconf import OmegaConf

from jaxarrival.cli.common import (
    atomic_hydra_files,
    one_line_warnings,
    quiet_log_write_errors,
    write_error_line,
)
from jaxarrival.cli.interrupt import InterruptGuard, Interrupted
from jaxarrival.cli.xla_cache import use_compilation_cache
from jaxarrival.cli.precheck import precheck
from jaxarrival.cli.progress import search_progress
from jaxarrival.config import CONF_PATH, OptimizeConfig, check_config, typed_config
from jaxarrival.errors import InputError
from jaxarrival.evaluate import as_observers, evaluate_trajectory
from jaxarrival.geo.export import contour_grid
from jaxarrival.io import rundir
from jaxarrival.io.atomic import atomic_write_text, is_write_error
from jaxarrival.io.report import trajectory_columns
from jaxarrival.limits import Limits
from jaxarrival.model import build_model
from jaxarrival.populations import load_population, warn_if_box_uncovered
from jaxarrival.populations.extent import clip_box, footprint, outside_words, warn_if_outside
from jaxarrival.search.assemble import plan_search, run_plan
from jaxarrival.search.driver import Carry, generations_done
from jaxarrival.search.evidence import evidence_for, evidence_words, load_evidence
from jaxarrival.viz import save_front_figures, save_run_figures

log = logging.getLogger("jaxarrival.optimize")


def optimize(typed, out_dir: Path, config_dict: dict, resume_dir: Path | None = None,
             guard: InterruptGuard | None = None) -> dict:
    """Run the whole optimisation and write every output file into ``out_dir``.

    Args:
        typed: the validated :class:`jaxarrival.config.OptimizeConfig`.
        out_dir: where the files go (the resumed run's directory when resuming).
        config_dict: the resolved configuration, recorded in config.json and result.json.
        resume_dir: continue the run saved there.
        guard: the :class:`jaxarrival.cli.interrupt.InterruptGuard` to defer signals to (default:
            the installed one, the Hydra task's); a signal during a chunk of the search stops the
            run after that chunk's checkpoint.

    Returns:
        The result dictionary written to result.json.

    Raises:
        InputError: bad input, a damaged or foreign file, changed input files, a locked
            directory: before anything in ``out_dir`` is changed.
        Interrupted: SIGINT / SIGTERM; ``generation`` and ``out_dir`` say what can be resumed.
    """
    guard = guard or InterruptGuard.installed() or InterruptGuard()
    saved = {"generation": None}
    try:
        return run_directory(typed, out_dir, config_dict, resume_dir, guard, saved)
    except Interrupted as err:
        err.generation, err.out_dir = saved["generation"], out_dir
        raise


def read_inputs(typed):
    """(typed, model, population, input digests): the inputs read once, their digests of what
    was read; with ``population.clip_box`` the config and model of the search box clipped to
    the population data (:func:`jaxarrival.populations.extent.clip_box`).

    Raises:
        InputError: bad input, or a population file that changed while it was being read.
    """
    model = build_model(typed)
    try:
        before = rundir.input_digests(typed)
    except InputError:
        before = None  # unreadable: load_population says what is wrong with it
    pop = load_population(typed.population, model.frame, Limits.from_config(typed.limits))
    inputs = rundir.input_digests(typed)
    if before is not None and before != inputs:  # the digests must be of the content read
        raise InputError(f"population.path: {typed.population.path} changed while it was being read")
    if typed.population.clip_box:
        typed, model = clipped_to_data(typed, model, pop)
    box = {k: getattr(typed.parameterization.box, k) for k in ("x_min_m", "x_max_m", "y_min_m", "y_max_m")}
    warn_if_box_uncovered(pop, box, typed.population.margin_m, model.frame)
    return typed, model, pop, inputs


def clipped_to_data(typed, model, pop):
    """(typed, model) with the search box shrunk to lie inside the population data with
    ``population.margin_m`` to spare (``population.clip_box``), checked and rebuilt."""
    par = typed.parameterization
    box = dataclasses.asdict(par.box)
    clipped = clip_box(pop, box, float(typed.population.margin_m), model.end_points_m[:2])
    typed = dataclasses.replace(typed, parameterization=dataclasses.replace(
        par, box=dataclasses.replace(par.box, **{k: clipped[k] for k in ("x_min_m", "x_max_m", "y_min_m", "y_max_m")})))
    check_config(typed)
    log.info("population.clip_box: search box x [%.1f, %.1f] km, y [%.1f, %.1f] km (inside the data, "
             "%.1f km margin)", *(clipped[k] / 1000 for k in ("x_min_m", "x_max_m", "y_min_m", "y_max_m")),
             typed.population.margin_m / 1000)
    return typed, build_model(typed)


def run_directory(typed, out_dir, config_dict, resume_dir, guard, saved) -> dict:
    """:func:`optimize`'s work: inputs, lock, checkpoints, search, finalisation, output files."""
    t_start = time.perf_counter()
    typed, model, pop, inputs = read_inputs(typed)
    rundir.check_writable(out_dir)
    ckpt_path = out_dir / rundir.CHECKPOINT
    cfg = rundir.run_config(config_dict, typed.population.path, inputs,
                            None if model.frame is None else model.frame.record())
    digest = rundir.config_sha256(cfg)
    plan = plan_search(typed, pop, model)
    # how far a one-objective route may be from the best: the shipped benchmark runs, read
    # before the search so that a damaged file stops the run at once
    evidence = load_evidence() if list(typed.objectives) == ["awakenings"] else None
    name, state_type = plan.strategy.name, plan.strategy.state_type
    with rundir.lock_run_dir(out_dir):
        carry = conv = None
        if resume_dir is not None:
            # read-only checks: a refusal leaves the directory as it was
            rundir.check_resume(resume_dir, cfg)
            state, key, conv = rundir.load_checkpoint(ckpt_path, name, state_type, digest)
            saved["generation"] = generations_done(conv)
            carry = Carry(state, key)
            rundir.remove_stale_temporaries(out_dir)
            # a run killed between checkpoint.npz and convergence.csv: the checkpoint's rows rule
            rundir.write_convergence(out_dir / rundir.CONVERGENCE_CSV, conv)
            log.info("resuming %s", resume_dir)
        else:
            rundir.remove_stale_temporaries(out_dir)
            rundir.write_config(out_dir, cfg)

        convergence_csv = rundir.ConvergenceWriter(out_dir / rundir.CONVERGENCE_CSV)

        def on_chunk(c, rows):
            rundir.save_checkpoint(ckpt_path, name, c.state, c.key, rows, digest)
            saved["generation"] = generations_done(rows)
            if len(rows):
                convergence_csv.write(rows)
            guard.check()

        def on_search_end():
            guard.deferring = False
            guard.check()

        # the search: a first signal lets the chunk being computed finish and checkpoint (the
        # initial state's checkpoint on a fresh start), then stops
        guard.deferring = True
        with search_progress() as progress:  # a bar in a terminal; the log lines elsewhere
            run = run_plan(plan, carry=carry, convergence=conv, on_chunk=on_chunk,
                           on_search_end=on_search_end, progress=progress)
        guard.deferring = False
        guard.check()
        search = plan.finalise(run)
        wall = time.perf_counter() - t_start
        record = rundir.RunRecord(search=search, model=model, population=pop,
                                  population_settings=typed.population, seed=typed.optimizer.seed,
                                  inputs=inputs, config=config_dict, wall_time_s=wall)
        result = rundir.result_dict(record)
        if evidence is not None:
            result["evidence"] = evidence_for(typed, inputs, result["awakenings"], evidence)
            log.info("evidence: %s", evidence_words(result["evidence"]))
        rep = search.finalists[search.best_restart]["report"]
        warn_if_outside(pop, result["outside_population_data"])
        rundir.write_trajectory_csv(out_dir / rundir.TRAJECTORY_CSV, rep, model)
        rundir.write_observers_csv(out_dir / rundir.OBSERVERS_CSV, rep, pop, model)
        if search.front is not None:
            rundir.write_pareto_csv(out_dir / rundir.PARETO_CSV, search)
            rundir.write_chosen_trajectories(out_dir, search, model)
        if model.frame is not None:
            write_geographic_outputs(out_dir, typed, model, pop, rep, result["outside_population_data"])
        rundir.write_result(out_dir, result)
        if typed.pbn.enabled:  # the best route as a PBN procedure (docs/procedures.md); the run is
            # complete before it (an interrupt here loses only the procedure)
            from jaxarrival.cli.procedure import write_run_procedure
            result["procedure"] = write_run_procedure(out_dir, typed, model, pop, rep, figures=typed.figures)
            rundir.write_result(out_dir, result)
        if typed.figures:
            save_run_figures(out_dir, view=typed.geo_outputs.figure_view)
            if search.front is not None and search.front["chosen"]:
                save_front_figures(out_dir, view=typed.geo_outputs.figure_view)
    log.info("best: %.1f awakenings, %.1f s, feasible %s (restart %d); wrote %s",
             rep.awakenings, rep.flight_time_s, rep.feasible, search.best_restart, out_dir)
    if "detour" in result:
        log.info("%s", rundir.detour_words(result["detour"]))
    return result


def resume_command(out_dir: Path) -> str:
    """The shell command that resumes this Hydra job's run in ``out_dir`` (its overrides, from the
    directory the command was started in, ``resume=`` the run directory)."""
    task = [o for o in HydraConfig.get().overrides.task if not o.split("=", 1)[0].lstrip("+~") == "resume"]
    args = [*task, f"resume={out_dir}"]
    return (f"cd {shlex.quote(get_original_cwd())} && {shlex.quote(sys.executable)} -m "
            f"jaxarrival.optimize {' '.join(shlex.quote(a) for a in args)}")


def interrupted_line(err: Interrupted, command: str | None) -> str:
    """The one line an interrupted run prints: what was kept and how to resume."""
    if err.generation is None:
        return f"interrupted by {err.name} before the first checkpoint: nothing to resume, run it again"
    return (f"interrupted by {err.name}; {err.out_dir} holds a checkpoint after generation "
            f"{err.generation}; resume with: {command}")


def contour_levels(box, step_m: float, control_points_m, model, nodes: int):
    """The route's outdoor SEL and LAmax on the contour grid, in float64 (the report's precision).

    Args:
        box: ``parameterization.box`` (the grid covers it plus 5 km, :func:`contour_grid`).
        step_m: grid spacing, metres. control_points_m: (3, n+1) the route, metres.
        model: the model. nodes: K.

    Returns:
        (gx (nx,), gy (ny,), sel_db (ny, nx), lamax_db (ny, nx)), float64, dB(A).
    """
    gx, gy = contour_grid(box, float(step_m))
    grid_x, grid_y = np.meshgrid(gx, gy)
    with jax.enable_x64(True):  # thread-local: the search's float32 elsewhere is untouched
        observers = as_observers(np.column_stack([grid_x.ravel(), grid_y.ravel(), np.ones(grid_x.size)]),
                                 jnp.float64)
        grid = evaluate_trajectory(control_points_m, observers, model, nodes=nodes, dtype=jnp.float64)
    return gx, gy, grid.sel_db.reshape(grid_x.shape), grid.lamax_db.reshape(grid_x.shape)


def write_geographic_outputs(out_dir: Path, cfg, model, pop, rep, outside: dict) -> list[str]:
    """A runway scenario's geographic files (:func:`jaxarrival.io.rundir.write_geographic`).

    The contours come from the best trajectory re-evaluated in float64 (:func:`contour_levels`)
    on a grid of observers (``geo_outputs.contour_step_m``) over the search box plus 5 km;
    ``outside`` is result.json's ``outside_population_data`` (the map's sentence about it).
    """
    gx, gy, sel, lamax = contour_levels(cfg.parameterization.box, cfg.geo_outputs.contour_step_m,
                                        rep.control_points_m, model, cfg.parameterization.nodes)
    props = {"awakenings": rep.awakenings, "flight_time_s": rep.flight_time_s, "feasible": rep.feasible,
             "max_violation": rep.max_violation}
    ring = footprint(pop)
    note = outside_words(outside)
    written = rundir.write_geographic(out_dir, model.frame, trajectory_columns(rep, model), pop, gx, gy,
                                      sel, lamax, cfg.geo_outputs, props,
                                      extent_lonlat=np.column_stack(model.frame.to_lonlat(ring[:, 0], ring[:, 1])),
                                      outside_note=(note[0].upper() + note[1:] + ".") if note else None)
    log.info("wrote %s", ", ".join(written))
    return written


def is_multirun() -> bool:
    """Whether the Hydra job running now is one of a sweep (``-m``)."""
    return HydraConfig.get().mode == RunMode.MULTIRUN


def with_absolute_paths(typed):
    """The config with its file paths taken from the directory the command was started in
    (``population.path``, ``scenario.runway.runways_csv``, ``traffic``), also with
    ``hydra.job.chdir=true``.

    A new object: the config as given (result.json's ``config``) keeps the paths as given.
    """
    pop, sc = typed.population, typed.scenario
    if getattr(typed, "traffic", None):
        typed = dataclasses.replace(typed, traffic=to_absolute_path(str(typed.traffic)))
    if pop.path is not None:
        typed = dataclasses.replace(typed, population=dataclasses.replace(
            pop, path=to_absolute_path(str(pop.path))))
    if sc.runway is not None and sc.runway.runways_csv is not None:
        runway = dataclasses.replace(sc.runway, runways_csv=to_absolute_path(str(sc.runway.runways_csv)))
        typed = dataclasses.replace(typed, scenario=dataclasses.replace(sc, runway=runway))
    return typed


def require_folium() -> None:
    """Raise the one-line InputError of a runway run asking for map.html without folium."""
    if importlib.util.find_spec("folium") is None:  # the optional extra 'map'
        raise InputError("geo_outputs.map_html: map.html needs folium, which is not installed "
                         "(pip install 'jaxarrival[map]'), or set geo_outputs.map_html=false")


def checked_config(cfg, overrides):
    """(cfg, typed): a composed optimize config typed and checked, a night's through its own
    config (:func:`jaxarrival.traffic.run.traffic_run_config`), paths absolute, folium there when
    a runway scenario asks for map.html. Raises InputError (one line)."""
    if cfg.get("traffic"):  # a night's traffic: its own optimiser unless the overrides name one
        from jaxarrival.traffic.run import traffic_run_config
        cfg, typed = traffic_run_config(cfg, list(overrides))
    else:
        typed = typed_config(cfg, OptimizeConfig)
        check_config(typed)
    typed = with_absolute_paths(typed)
    if typed.scenario.runway is not None and typed.geo_outputs.map_html:
        require_folium()
    return cfg, typed


def writes_into(err: OSError, *folders: Path) -> bool:
    """Whether ``err`` is about a file in one of ``folders`` (the run's own files), not, say, an
    input file that cannot be read."""
    if not err.filename:
        return True
    path = Path(err.filename).resolve()
    return any(path.is_relative_to(Path(f).resolve()) for f in folders)


def run_job(cfg) -> dict | None:
    """The Hydra task: validate, optimise, write. Bad input: one line, exit status 2; so is a
    disk that refuses a file (full, a file-size limit, read-only: :func:`write_error_line`),
    every file already in the run directory intact, resumable once there is room.

    In a multirun sweep a job with bad input fails alone: its error goes to ``error.txt`` in its
    directory and the log, and the other jobs go on. Any other exception is also written to
    ``error.txt`` (type and message) before Hydra reports it. File paths in the config
    (``population.path``, ``resume``) are taken from the directory the command was started in,
    also with ``hydra.job.chdir=true``.
    """
    out_dir = Path(HydraConfig.get().runtime.output_dir)
    run_dir = out_dir  # where the run's files go: the resumed run's directory when resuming
    quiet_log_write_errors()
    use_compilation_cache()  # here, not in main: a launcher's job runs in its own process
    try:
        task = list(HydraConfig.get().overrides.task)
        cfg, typed = checked_config(cfg, task)
        resume_dir = None
        if typed.resume:
            resume_dir = Path(to_absolute_path(str(typed.resume)))
            if not resume_dir.is_dir():
                raise InputError(f"resume: {typed.resume} is not a directory")
            run_dir = resume_dir
        config_dict = OmegaConf.to_container(cfg, resolve=True)
        on_first = lambda sig: log.warning(  # noqa: E731
            "%s: stopping after the current chunk's checkpoint (again: stop at once)", sig)
        with InterruptGuard(on_first) as guard:
            if typed.traffic:
                from jaxarrival.traffic.run import optimize_night
                return optimize_night(typed, resume_dir or out_dir, config_dict, task,
                                      resume_dir=resume_dir, guard=guard)
            return optimize(typed, resume_dir or out_dir, config_dict, resume_dir=resume_dir)
    except Interrupted as err:
        # also in a sweep: the whole sweep stops (Ctrl-C means stop), this job's line says how
        # to resume it
        err.generation = getattr(err, "generation", None)
        err.out_dir = getattr(err, "out_dir", out_dir)
        command = resume_command(Path(err.out_dir).resolve()) if err.generation is not None else None
        print(interrupted_line(err, command), file=sys.stderr)
        sys.exit(err.exit_status)
    except InputError as err:
        if is_multirun():
            log.error("job failed: %s", err)
            atomic_write_text(out_dir / "error.txt", f"{err}\n")
            return None
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    except Exception as err:
        if is_write_error(err) and writes_into(err, run_dir, out_dir):
            # a full disk, a file-size limit, a read-only folder: one line
            line = write_error_line(err, run_dir)
            log.error("run failed: %s", line)
            if is_multirun():
                try:  # the job fails alone, as bad input does, if its error.txt can be written
                    atomic_write_text(out_dir / "error.txt", f"{line}\n")
                    return None
                except OSError:  # the same disk refuses that too: nothing can record it, stop
                    pass
            print(f"error: {line}", file=sys.stderr)
            sys.exit(2)
        if is_multirun():
            message = " ".join(f"{type(err).__name__}: {err}".split())
            log.error("job failed: %s", message)
            atomic_write_text(out_dir / "error.txt", f"{message}\n")
        raise


def main() -> None:
    """Console entry point (``jaxarrival-optimize``, ``python -m jaxarrival.optimize``)."""
    argv = sys.argv[1:]
    try:
        precheck(argv)
    except InputError as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    task = hydra.main(config_path=CONF_PATH, config_name="config", version_base="1.3")(run_job)
    with one_line_warnings(), atomic_hydra_files():
        try:
            task()
        except KeyboardInterrupt:  # Ctrl-C before the run started (run_job handles it from there)
            print("interrupted by SIGINT during start-up: nothing was written", file=sys.stderr)
            sys.exit(130)
        except SystemExit as ex:
            # Hydra reports its own configuration errors with status 1: bad input is status 2 here.
            sys.exit(2 if ex.code == 1 else ex.code)


if __name__ == "__main__":
    main()
