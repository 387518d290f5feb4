"""``python -m jaxarrival.procedure RUN_DIR [pbn.KEY=VALUE ...]``: the best trajectory of a run
directory as a PBN procedure (docs/procedures.md), written into ``RUN_DIR/procedure/``.

The run's own configuration (``config.json``) gives the model, the population and the nodes;
only the ``pbn.*`` settings may be changed on the command line (``pbn.tolerance_nm=0.05``).
Every optimisation already writes ``procedure/`` unless ``pbn.enabled=false``; this command
writes it for such a run, for a run made before procedures existed, or with other settings.
Bad input: one line on stderr, exit status 2; nothing in the run directory is changed but
``procedure/``.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

from jaxarrival.cli.common import one_line_warnings, run_cli
from jaxarrival.cli.xla_cache import use_compilation_cache
from jaxarrival.config import OptimizeConfig, compose_config, config_from_record
from jaxarrival.errors import InputError
from jaxarrival.limits import Limits

log = logging.getLogger("jaxarrival.procedure")

HELP = __doc__


def _read_json(path: Path, what: str) -> dict:
    if not path.is_file():
        raise InputError(f"{path}: no such file (RUN_DIR must be a run directory: it holds {what})")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise InputError(f"{path}: not valid JSON ({getattr(err, 'msg', err)})") from None
    except OSError as err:
        raise InputError(f"{path}: cannot read ({err.strerror or err})") from None
    if not isinstance(data, dict):
        raise InputError(f"{path}: expected a JSON object")
    return data


def run_config(run_dir: Path, overrides: list[str]):
    """The typed config of a run directory with ``pbn.*`` overrides (the settings its record
    leaves out, and those the run's config predates, take today's defaults)."""
    saved = _read_json(run_dir / "config.json", "config.json and result.json")
    for o in overrides:
        key = o.split("=", 1)[0]
        if "=" not in o or not key.startswith("pbn."):
            raise InputError(f"{o}: only pbn.KEY=VALUE settings may be given (the model is the run's)")
    if overrides:  # the procedure's settings as given now: today's defaults and these
        from omegaconf import OmegaConf
        saved = {**saved, "pbn": OmegaConf.to_container(compose_config("config", list(overrides)).pbn,
                                                        resolve=True)}
    try:
        return config_from_record(saved, OptimizeConfig)
    except InputError as err:
        raise InputError(f"{run_dir / 'config.json'}: {err}") from None


def procedure_of_run(run_dir, overrides=(), *, figures: bool = True):
    """(Procedure, files written) of a run directory (module docstring)."""
    import jax
    import numpy as np

    from jaxarrival.evaluate import as_observers
    from jaxarrival.model import build_model
    from jaxarrival.populations import load_population
    from jaxarrival.procedure.design import design_procedure
    from jaxarrival.procedure.export import write_procedure

    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise InputError(f"{run_dir}: no such run directory")
    typed = run_config(run_dir, list(overrides))
    if typed.traffic:
        raise InputError(f"{run_dir}: a night's run (traffic=); a procedure is made of one route's run")
    result = _read_json(run_dir / "result.json", "config.json and result.json")
    try:
        cp = np.array([result["control_points_m"][k] for k in ("x_m", "y_m", "h_m")], dtype=np.float64)
    except (KeyError, TypeError, ValueError):
        raise InputError(f"{run_dir / 'result.json'}: control_points_m must hold x_m, y_m, h_m lists of numbers") from None
    if cp.ndim != 2 or cp.shape[1] < 3 or not np.all(np.isfinite(cp)):
        raise InputError(f"{run_dir / 'result.json'}: control_points_m must be three equal lists of at least 3 finite numbers")
    with jax.enable_x64(True):
        model = build_model(typed)
        pop = load_population(typed.population, model.frame, Limits.from_config(typed.limits))
        obs = as_observers(pop, jax.numpy.float64)
        try:
            proc = design_procedure(cp, model, int(typed.parameterization.nodes), obs, typed.pbn)
        except ValueError as err:
            raise InputError(f"{run_dir}: {err}") from None
        written = write_procedure(run_dir, proc, model, observers={"x_m": pop.x_m, "y_m": pop.y_m,
                                                                   "residents": pop.residents},
                                  figures=figures, map_html=bool(typed.geo_outputs.map_html),
                                  paper_at=typed.pbn.paper_frame)
    return proc, written


def write_run_procedure(out_dir, typed, model, pop, rep, *, figures: bool) -> dict:
    """An optimisation's ``procedure/`` (``pbn.enabled``): the summary result.json keeps, or
    {"error": why} where no procedure could be made (the run itself stands)."""
    import jax

    from jaxarrival.evaluate import as_observers
    from jaxarrival.procedure.design import design_procedure
    from jaxarrival.procedure.export import write_procedure
    with jax.enable_x64(True):
        try:
            proc = design_procedure(rep.control_points_m, model, int(typed.parameterization.nodes),
                                    as_observers(pop, jax.numpy.float64), typed.pbn, optimum_report=rep)
        except ValueError as err:
            log.warning("no procedure: %s", err)
            return {"error": str(err)}
        written = write_procedure(out_dir, proc, model,
                                  observers={"x_m": pop.x_m, "y_m": pop.y_m, "residents": pop.residents},
                                  figures=figures, map_html=bool(typed.geo_outputs.map_html),
                                  paper_at=typed.pbn.paper_frame)
    s = proc.summary
    log.info("procedure: %d legs, deviation %.3f NM, re-flown %.1f awakenings (optimum %.1f), feasible %s; wrote %s",
             s["legs"], s["deviation_nm"], s["procedure"]["awakenings"], s["optimum"]["awakenings"],
             s["procedure"]["feasible"], ", ".join(written))
    # result.json holds what the run's result determines: no timings (procedure.json has them)
    return {k: v for k, v in s.items() if k not in ("tried", "time_s")}


def main(argv: list[str]) -> int:
    if not argv or argv[0] in ("-h", "--help"):
        print(HELP)
        return 0 if argv else 2
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    with one_line_warnings():
        proc, written = procedure_of_run(argv[0], argv[1:])
    s = proc.summary
    p, o = s["procedure"], s["optimum"]
    print(f"{s['legs']} legs ({s['turns']} RF), deviation {s['deviation_nm']:.3f} NM "
          f"(tolerance {s['tolerance_nm']} NM), criteria {'met' if s['criteria_met'] else 'NOT met'}")
    print(f"re-flown: {p['awakenings']:.1f} awakenings, fuel {p['fuel_kg']} kg, feasible {p['feasible']}; "
          f"optimum: {o['awakenings']:.1f} awakenings, feasible {o['feasible']}")
    print("wrote " + ", ".join(str(Path(argv[0]) / w) for w in written))
    return 0


def entry() -> None:
    use_compilation_cache()
    run_cli(main)
