"""The run directory: every file a run writes, each writer beside its reader.

(About 540 lines, over the house's 500: the writers of every run file stay in one module, so
that the directory's layout reads in one place; the readers, which the figures use without
JAX, are in :mod:`jaxarrival.io.readers`, the checkpoint in :mod:`jaxarrival.io.checkpoint`.)

A run directory (written by ``python -m jaxarrival.optimize``, read by the figures, the notebooks
and ``resume``) holds:

* ``config.json``: the resolved configuration (population.path absolute) and ``inputs``, the
  SHA-256 of every input file (:func:`input_paths`), compared on resume.
* ``checkpoint.npz``: the search state and the convergence rows after every chunk (no pickle),
  with its format, a SHA-256 over its arrays and the digest of the config it belongs to.
* ``convergence.csv``: generation, restart, best_feasible, median_feasible, feasible_share,
  best_violation.
* ``result.json``: awakenings, flight time, feasibility, the constraint report, the control
  points, the population's name and geometry (``grid_shape`` [rows, cols] or null, ``cell_dx_m``,
  ``cell_dy_m``, ``extent_m``), the scenario's end points, ``configuration_names`` (clean to
  landing), per-restart results, versions and seed.
* ``trajectory.csv``: one row per node (:data:`jaxarrival.io.report.TRAJECTORY_COLUMNS`).
* ``observers.csv``: one row per observer (x_m, y_m, residents, sel_db, lamax_db,
  percent_awakened, awakenings), row-major map order with the first row northernmost.
* A runway scenario's run (:mod:`jaxarrival.geo`) also: ``trajectory.geojson`` (the route as a
  3-D LineString, lon/lat/altitude MSL, and one Point per node with its time, altitude, speeds,
  angles, thrust, configuration and any fuel column), ``contours.geojson`` (SEL and LAmax
  MultiPolygons at ``geo_outputs`` levels), ``route.kml`` (3-D, absolute altitude) and
  ``map.html`` (folium: population, route by flap configuration, contours; Leaflet inlined).

Every file is written atomically (:mod:`jaxarrival.io.atomic`); every reader checks what it reads
and answers a damaged or foreign file with one :class:`InputError` line naming the file, never a
traceback; the readers (:mod:`jaxarrival.io.readers`, no JAX) are offered here too. While a run
writes into a directory it holds an OS-level lock on it (:func:`lock_run_dir`).
"""

from __future__ import annotations

import contextlib
import csv
import errno
import hashlib
import io
import json
import math
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jax
import numpy as np

import jaxarrival
from jaxarrival.errors import InputError
from jaxarrival.parsing import file_sha256  # noqa: F401  (the run directory's input digests; re-exported)
from jaxarrival.units import NM_TO_M
from jaxarrival.geo.scenario import runway_report
from jaxarrival.populations.extent import footprint, outside_data
from jaxarrival.geo.export import contours_geojson, route_kml, trajectory_geojson
from jaxarrival.geo.webmap import make_map
from jaxarrival.io.atomic import (
    WRITE_ERRNOS,
    atomic_write_json,
    atomic_write_text,
)
from jaxarrival.io.checkpoint import (  # noqa: F401  (the run directory's checkpoint)
    CHECKPOINT_FORMAT,
    arrays_sha256,
    load_checkpoint,
    save_checkpoint,
)
from jaxarrival.io.readers import (  # noqa: F401  (each file's reader, offered beside its writer)
    CHECKPOINT,
    CONFIG_JSON,
    CONTOURS_GEOJSON,
    CONVERGENCE_CSV,
    CONVERGENCE_REQUIRED,
    INT_COLUMNS,
    MAP_HTML,
    OBSERVERS_CSV,
    OBSERVERS_REQUIRED,
    PARETO_CSV,
    PARETO_DIR,
    RESULT_JSON,
    RESULT_REQUIRED,
    ROUTE_KML,
    TRAJECTORY_CSV,
    TRAJECTORY_GEOJSON,
    TRAJECTORY_REQUIRED,
    chosen_trajectory_path,
    read_convergence_csv,
    read_csv_columns,
    read_geojson,
    read_json_object,
    read_observers_csv,
    read_pareto_csv,
    read_result,
    read_route_kml,
    read_trajectory_csv,
)
from jaxarrival.io.report import (
    OBSERVER_COLUMNS,
    TRAJECTORY_COLUMNS,
    observer_columns,
    reported_config,
    trajectory_columns,
    used_settings,
)
from jaxarrival.model.feasibility import worst_by_kind
from jaxarrival.search.base import CONVERGENCE_COLUMNS

def csv_text(header, rows) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    return buf.getvalue()


def fmt(x) -> str:
    if isinstance(x, str):
        return x
    x = float(x)
    if math.isnan(x):
        return "nan"  # a quantity the model does not have (alpha of an ANP type, fuel without a model)
    return repr(x) if math.isfinite(x) else ("inf" if x > 0 else "-inf")


def config_sha256(cfg: dict) -> str:
    """SHA-256 (hex) of a run config's canonical JSON (sorted keys): what a checkpoint belongs to."""
    text = json.dumps(cfg, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()


def config_for_compare(cfg: dict) -> dict:
    """The config less what does not make the run: hydra, resume and the input size limits
    (a resume may raise a limit; a run of older code, without them, resumes)."""
    out = {k: v for k, v in cfg.items() if k not in ("hydra", "resume", "limits")}
    return json.loads(json.dumps(out))


def first_difference(a, b, prefix="") -> str | None:
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            d = first_difference(a.get(k), b.get(k), f"{prefix}.{k}" if prefix else str(k))
            if d:
                return d
        return None
    return None if a == b else f"{prefix} ({b!r} in the run, {a!r} now)"


def input_paths(typed) -> dict[str, Path]:
    """Every input file a config reads, by the setting that names it: what the run is pinned to.

    ``population.path`` (kinds csv, map, raster, points; an ESRI grid's ``.prj`` beside it when
    it gives the CRS), ``scenario.runway.runways_csv``, ``traffic`` (a night's traffic file) and
    ``trajectory`` (the evaluate CLI). A new input
    file (e.g. the ANP tables of an aircraft) is one more entry here; config.json, result.json and
    the resume check follow.

    Args:
        typed: a typed config (:class:`jaxarrival.config.OptimizeConfig` or ``EvaluateConfig``)
            with its paths already absolute or relative to the current directory.

    Returns:
        {setting: absolute path}, in a fixed order.
    """
    out: dict[str, Path] = {}
    pop = getattr(typed, "population", None)
    if pop is not None and getattr(pop, "kind", None) in ("csv", "map", "raster", "points"):
        path = getattr(pop, "path", None)
        if path not in (None, "???"):
            out["population.path"] = Path(os.path.abspath(str(path)))
            prj = os.path.splitext(out["population.path"])[0] + ".prj"  # an ESRI grid's CRS
            if pop.kind == "raster" and not getattr(pop, "crs", None) and os.path.isfile(prj):
                out["population.path (.prj)"] = Path(prj)
    runway = getattr(getattr(typed, "scenario", None), "runway", None)
    if runway is not None and getattr(runway, "runways_csv", None):
        out["scenario.runway.runways_csv"] = Path(os.path.abspath(str(runway.runways_csv)))
    traffic = getattr(typed, "traffic", None)
    if traffic:
        out["traffic"] = Path(os.path.abspath(str(traffic)))
    trajectory = getattr(typed, "trajectory", None)
    if trajectory:
        out["trajectory"] = Path(os.path.abspath(str(trajectory)))
    return out


def input_digests(typed) -> dict[str, dict[str, str]]:
    """{setting: {"path": absolute path, "sha256": hex}} of every input file (:func:`input_paths`)."""
    return {setting: {"path": str(path), "sha256": file_sha256(path, setting)}
            for setting, path in input_paths(typed).items()}


def run_config(config_dict: dict, population_path: str | None,
               inputs: dict[str, dict[str, str]] | None = None, runway: dict | None = None) -> dict:
    """What ``config.json`` records and ``resume`` compares: the config less hydra, resume and
    limits (:func:`config_for_compare`), and less the settings the run does not read
    (:func:`jaxarrival.io.report.used_settings`: a single-objective run's ``pareto``, a flight's
    ``night``, ...), so that changing one of those neither shows in the record nor stops a resume.

    The population file is recorded by its absolute path, not the path as given: a resume from
    another working directory with the same relative path must not read another file unnoticed.
    ``inputs`` (:func:`input_digests`) pins every input file by its content; ``runway``
    (:meth:`jaxarrival.geo.RunwayFrame.record`) records the threshold that was read.
    """
    cfg = used_settings(config_for_compare(config_dict))
    if population_path is not None and isinstance(cfg.get("population"), dict):
        cfg["population"]["path"] = str(population_path)
    if inputs is not None:
        cfg["inputs"] = inputs
    if runway is not None:
        cfg["runway"] = runway
    return cfg


def write_config(out_dir: Path, cfg: dict) -> None:
    """Write ``config.json`` (see :func:`run_config`)."""
    atomic_write_json(out_dir / CONFIG_JSON, cfg)


def check_inputs(saved: Any, now: dict[str, dict[str, str]], where: str) -> None:
    """Refuse, in one line, when an input file's content differs from the one a run recorded.

    Args:
        saved: config.json's ``inputs``.
        now: :func:`input_digests` of the current config.
        where: the start of the message (e.g. ``resume: /runs/a``).
    """
    if not isinstance(saved, dict):
        raise InputError(f"{where}: {CONFIG_JSON} records no input digests (written by another "
                         f"version?): start the run afresh")
    for setting in sorted(set(saved) | set(now)):
        a, b = saved.get(setting), now.get(setting)
        if not isinstance(a, dict) or b is None:
            continue  # another input altogether: first_difference names the setting
        if a.get("path") == b["path"] and a.get("sha256") != b["sha256"]:
            raise InputError(
                f"{where}: {setting} {b['path']} has changed since the run started (SHA-256 "
                f"{str(a.get('sha256'))[:12]}... then, {b['sha256'][:12]}... now): restore it or "
                f"start a new run")


def check_resume(resume_dir: Path, cfg: dict, checkpoint: str | None = CHECKPOINT) -> None:
    """Refuse, in one line, to resume a directory that holds no run, a damaged config.json or a
    run of another config or of other input files. Reads only; changes nothing.

    Args:
        checkpoint: the file a resumable run of this kind always holds besides config.json (None:
            config.json alone; a night designed in rounds keeps what it finished in rounds.npz,
            written after its first route search).

    Raises:
        InputError: naming the directory or file and the first setting or input that differs.
    """
    saved_path = resume_dir / CONFIG_JSON
    if (checkpoint is not None and not (resume_dir / checkpoint).is_file()) or not saved_path.is_file():
        what = f"no {checkpoint} and {CONFIG_JSON}" if checkpoint else f"no {CONFIG_JSON}"
        raise InputError(f"resume: {resume_dir} holds no run ({what})")
    saved = read_json_object(saved_path, "resume:")
    if "inputs" in cfg:
        check_inputs(saved.get("inputs"), cfg["inputs"], f"resume: {resume_dir}")
    diff = first_difference(cfg, saved)
    if diff:
        raise InputError(f"resume: {resume_dir} holds a run of another config: {diff}")


LOCK_FILE = ".lock"
"""The lock file, used only where a directory itself cannot be locked (some network filesystems)."""


@contextlib.contextmanager
def lock_run_dir(out_dir: Path):
    """Hold an exclusive OS-level lock (``flock``) on a run directory while a run writes into it.

    The lock is on the directory itself, so it leaves no file behind; where the filesystem cannot
    lock a directory, on a ``.lock`` file in it; where it cannot lock at all, the run goes on
    unlocked with a warning. The kernel releases the lock when the process ends, however it ends
    (a SIGKILL included), so a killed run never leaves a stale lock.

    Raises:
        InputError: another process holds the lock (one line naming the directory).
    """
    import fcntl  # POSIX only: imported where a lock is taken, so rundir imports anywhere

    fd = None
    try:
        for target, flags in ((out_dir, os.O_RDONLY), (out_dir / LOCK_FILE, os.O_RDWR | os.O_CREAT)):
            try:
                fd = os.open(target, flags, 0o666)
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except OSError as err:
                if fd is not None:
                    os.close(fd)
                    fd = None
                if err.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                    raise InputError(
                        f"run directory {out_dir}: another run is writing into it (locked); wait "
                        f"for it to end or choose another hydra.run.dir") from None
                last = err
        else:
            warnings.warn(f"run directory {out_dir}: cannot be locked ({last.strerror or last}); "
                          f"running without a lock", stacklevel=3)
        yield
    finally:
        if fd is not None:
            os.close(fd)  # releases the lock


def remove_stale_temporaries(out_dir: Path) -> None:
    """Delete the temporary files (``.<name>*.tmp``) that a killed run left behind, also in
    ``.hydra/`` (Hydra's own files go through the atomic writer, :mod:`jaxarrival.cli.common`)."""
    for tmp in [*out_dir.glob(".*.tmp"), *out_dir.glob(".hydra/.*.tmp")]:
        if tmp.is_file():
            tmp.unlink(missing_ok=True)


def check_writable(out_dir: Path) -> None:
    """Fail before the long run if the output directory cannot be written."""
    probe = out_dir / ".write-test.tmp"
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        probe.write_text("ok")
    except OSError as err:  # the same words as a failed write later (io.atomic.WRITE_ERRNOS)
        reason = WRITE_ERRNOS.get(err.errno) or err.strerror or str(err)
        raise InputError(f"output directory {out_dir}: cannot be written ({reason})") from None
    finally:  # a full disk creates the file, then refuses its bytes
        with contextlib.suppress(OSError):
            probe.unlink()


def _convergence_header(conv: np.ndarray) -> tuple:
    return CONVERGENCE_COLUMNS + (("hypervolume",) if conv.ndim == 2 and conv.shape[1] > 6 else ())


def _convergence_rows(conv: np.ndarray) -> list:
    return [[str(int(r[0])), str(int(r[1]))] + [fmt(v) for v in r[2:]] for r in conv]


def write_convergence(path: Path, conv: np.ndarray) -> None:
    """convergence.csv; a front run's rows have a 7th column, the front's hypervolume after the
    chunk (on the chunk's last generation, 'nan' on the others)."""
    conv = np.asarray(conv)
    atomic_write_text(path, csv_text(_convergence_header(conv), _convergence_rows(conv)))


class ConvergenceWriter:
    """convergence.csv after every chunk of a run: the bytes of :func:`write_convergence`, with
    only the rows new since the last write formatted (a run's rows only grow), so that a run's
    writes cost time in proportion to its length, not to its square (a run of 1.2 million
    evaluations has 78 000 rows, rewritten after each of its 390 chunks)."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self._text: list[str] = []  # the header's and the rows' CSV text so far
        self._rows = 0
        self._last = None           # the last row written, to tell a continuation from a new table

    def write(self, conv: np.ndarray) -> None:
        conv = np.asarray(conv, np.float64)
        n = self._rows
        same = (0 < n <= len(conv) and conv.shape[1] == self._last.shape[0]
                and np.array_equal(conv[n - 1], self._last, equal_nan=True))
        if not same:  # a first write, or rows that do not continue the last ones: all afresh
            self._text, n = [csv_text(_convergence_header(conv), [])], 0
        self._text.append(csv_text((), _convergence_rows(conv[n:]))[1:])  # less the empty header's newline
        self._rows, self._last = len(conv), (conv[-1].copy() if len(conv) else None)
        atomic_write_text(self.path, "".join(self._text))


def pareto_columns(objectives, n_free: int) -> list[str]:
    """pareto.csv's header: point, the objectives, max_violation, feasible, knee, chosen,
    flight_time_s and fuel_kg (always), then the normalised free control points p0 .. p{D-1}."""
    extra = [c for c in ("awakenings", "fuel_kg", "flight_time_s") if c not in objectives]
    return (["point", *objectives, *extra, "max_violation", "feasible", "knee", "chosen"]
            + [f"p{i}" for i in range(n_free)])


def write_pareto_csv(path: Path, search) -> None:
    """pareto.csv: one row per non-dominated point (float64 re-evaluation), first objective
    ascending, with the normalised control points (``control_points_from_normalised`` gives
    metres; result.json lists them in metres too)."""
    fr = search.front
    names = fr["objectives"]
    cols = pareto_columns(names, search.points.shape[1])
    rows = []
    for i, f in enumerate(search.finalists if len(fr["values"]) else []):
        rep = f["report"]
        vals = {"awakenings": rep.awakenings, "flight_time_s": rep.flight_time_s,
                "fuel_kg": rep.fuel_kg if rep.fuel_kg is not None else math.nan,
                **{n: fr["values"][i, j] for j, n in enumerate(names)
                   if n not in ("awakenings", "flight_time_s", "fuel_kg")}}
        rows.append([str(i)] + [fmt(vals[c]) for c in cols[1:len(cols) - search.points.shape[1] - 4]]
                    + [fmt(rep.max_violation), str(bool(rep.feasible)).lower(),
                       str(i == fr["knee"]).lower(), str(i in fr["chosen"]).lower()]
                    + [fmt(v) for v in search.points[i]])
    atomic_write_text(path, csv_text(cols, rows))


def write_chosen_trajectories(out_dir: Path, search, model) -> list[Path]:
    """The chosen front points' node histories (trajectory.csv columns), one file each."""
    paths = []
    (Path(out_dir) / PARETO_DIR).mkdir(exist_ok=True)
    for i in search.front["chosen"]:
        path = chosen_trajectory_path(out_dir, i)
        write_trajectory_csv(path, search.finalists[i]["report"], model)
        paths.append(path)
    return paths


def front_dict(search, model) -> dict:
    """result.json's ``pareto`` entry of a front run: the front, float64, first objective ascending."""
    fr = search.front
    pts = []
    for i, f in enumerate(search.finalists if len(fr["values"]) else []):  # else: none feasible
        rep = f["report"]
        cp = rep.control_points_m
        pts.append({"awakenings": rep.awakenings, "fuel_kg": rep.fuel_kg,
                    "flight_time_s": rep.flight_time_s, "max_violation": rep.max_violation,
                    "feasible": rep.feasible,
                    "control_points_m": {k: cp[j].tolist() for j, k in enumerate(("x_m", "y_m", "h_m"))},
                    "control_points_normalised": np.asarray(search.points[i], float).tolist()})
        for j, name in enumerate(fr["objectives"]):  # a registered objective beyond the three
            pts[-1].setdefault(name, float(fr["values"][i, j]))
    ends = {}
    if len(fr["values"]):
        for j, name in enumerate(fr["objectives"]):
            ends[name] = int(np.argmin(fr["values"][:, j]))
    return {
        "objectives": list(fr["objectives"]),
        "points": pts,
        "knee": fr["knee"],
        "chosen": list(fr["chosen"]),
        "best_of_each_objective": ends,
        "hypervolume": fr["hypervolume"],
        "hypervolume_reference": np.asarray(fr["reference"], float).tolist(),
        "straight_line": dict(zip(fr["objectives"], fr["straight_line"])),
        "archive_points": fr["archive_points"],
        "slots": {"best_objective": fr["slot_objective"].tolist(),
                  "best_violation": fr["slot_violation"].tolist(),
                  "caps": fr["caps"].tolist()},
    }


@dataclass(frozen=True)
class RunRecord:
    """One finished run, as result.json records it: what was searched, on what, with what."""

    search: Any               # the finalised jaxarrival.search.finalise.SearchResult
    model: Any                # the jaxarrival.model.Model searched
    population: Any           # the jaxarrival.populations.Population read
    population_settings: Any  # the ``population`` settings it was read with (path, cell sizes)
    seed: int                 # optimizer.seed
    inputs: dict              # input_digests of the run (as config.json records them)
    config: dict              # the resolved configuration as given
    wall_time_s: float        # wall time of the whole run, s


def result_dict(record: RunRecord) -> dict:
    """The content of ``result.json`` of a :class:`RunRecord`."""
    search, model, pop = record.search, record.model, record.population
    finalists, best_r = search.finalists, search.best_restart
    rep = finalists[best_r]["report"]
    feas_j = [f["awakenings"] for f in finalists if f["feasible"]]
    cp = rep.control_points_m
    restarts_j = [f["awakenings"] for f in finalists]
    stats = {}
    if feas_j:
        stats = {"best": float(np.min(feas_j)), "median": float(np.median(feas_j)),
                 "worst": float(np.max(feas_j))}
    out = {
        "awakenings": rep.awakenings,
        "flight_time_s": rep.flight_time_s,
        "fuel_kg": rep.fuel_kg,
        "fuel_note": model.fuel_note,
        "feasible": rep.feasible,
        "max_violation": rep.max_violation,
        "constraint_report": worst_by_kind(rep.violations),
        "control_points_m": {k: cp[i].tolist() for i, k in enumerate(("x_m", "y_m", "h_m"))},
        "control_points_normalised": np.asarray(search.points[best_r], float).tolist(),
        "restarts": {
            "best_restart": best_r,
            "awakenings": restarts_j,
            "feasible": [f["feasible"] for f in finalists],
            "flight_time_s": [f["flight_time_s"] for f in finalists],
            "fuel_kg": [f["report"].fuel_kg for f in finalists],
            "max_violation": [f["max_violation"] for f in finalists],
            "feasible_stats": stats,
            "within_1pct_of_best": (int(sum(j <= min(feas_j) * 1.01 for j in feas_j))
                                    if feas_j else 0),
        },
        "polish_gain": np.asarray(search.polish_gain, float).tolist(),
        "search_awakenings_float32": search.search_objective,
        "search_fuel_kg_float32": getattr(search, "search_fuel_kg", None),
        "evaluations": int(search.evaluations),
        "wall_time_s": record.wall_time_s,
        "search_time_s": search.search_seconds,
        "strategy": search.strategy,
        "stop_reason": search.stop_reason,
        "evals_per_s": (search.generations_here * search.per_generation / search.search_seconds
                        if search.search_seconds > 0 and search.generations_here else None),
        "population": {
            "name": pop.name, "path": record.population_settings.path,
            "observers": int(len(pop.x_m)), "residents": float(np.sum(pop.residents)),
            "grid_shape": list(pop.grid_shape) if pop.grid_shape else None,
            "cell_dx_m": getattr(record.population_settings, "cell_dx_m", None),
            "cell_dy_m": getattr(record.population_settings, "cell_dy_m", None),
            "extent_m": list(pop.extent_m),
            "footprint_m": footprint(pop).tolist(),
        },
        "search_box_m": search_box_dict(model),
        "outside_population_data": outside_data(pop, rep.states.t_s, rep.states.x_m, rep.states.y_m),
        "scenario": {
            "initial": dict(zip(("x_m", "y_m", "h_m"), model.end_points_m[:, 0].tolist())),
            "final": dict(zip(("x_m", "y_m", "h_m"), model.end_points_m[:, 1].tolist())),
        },
        **({"runway": runway_report(model.frame, model.end_points_m)} if model.frame is not None else {}),
        "configuration_names": list(model.configuration_names),
        "aircraft": dict(model.aircraft_info),
        **({"operation": dict(model.operation_info)} if model.operation_info else {}),
        "versions": {"jaxarrival": jaxarrival.__version__, "jax": jax.__version__,
                     "backend": jax.default_backend(), "devices": len(jax.devices())},
        "seed": record.seed,
        "inputs": record.inputs,
        "config": reported_config(record.config, model),
    }
    if getattr(search, "reference", None) is not None:
        out["detour"] = detour_dict(rep, search.reference["report"])
    if getattr(search, "refinement", None) is not None:
        out["refinement"] = search.refinement
    if getattr(search, "front", None) is not None:
        # a front run: the top-level trajectory is the knee point; the front replaces restarts
        out.pop("restarts")
        out["point"] = "knee of the front" if search.finalists and search.front["values"].size else None
        out["pareto"] = front_dict(search, model)
    return out


def track_length_m(states) -> float:
    """The ground track's length, metres (the node path's horizontal segments summed)."""
    return float(np.sum(np.hypot(np.diff(np.asarray(states.x_m, float)), np.diff(np.asarray(states.y_m, float)))))


def detour_dict(rep, straight) -> dict:
    """What the route costs against the straight line between the end points: flight time,
    track miles and fuel (``detour`` of result.json).

    Args:
        rep: the route's float64 report. straight: the straight line's (a TrajectoryReport).
    """
    def row(r):
        return {"flight_time_s": r.flight_time_s, "track_nm": track_length_m(r.states) / NM_TO_M,
                "fuel_kg": r.fuel_kg, "awakenings": r.awakenings}

    route, line = row(rep), row(straight)
    extra = {k: (None if route[k] is None or line[k] is None else route[k] - line[k])
             for k in ("flight_time_s", "track_nm", "fuel_kg")}
    return {"reference": "the straight line between the scenario's end points, flown with the model's "
                         "speed law (the search's seed; flyable: " + str(bool(straight.feasible)).lower() + ")",
            "route": route, "straight_line": {**line, "feasible": bool(straight.feasible)},
            "extra": extra, "awakenings_saved": line["awakenings"] - route["awakenings"],
            "bound_it": "constraints.flight_time_max_s=SECONDS (a constraint on the flight time)",
            "trade_it": "objectives=[awakenings,flight_time_s] or [awakenings,fuel_kg] (a Pareto front)"}


def detour_words(detour: dict) -> str:
    """One line: the detour's cost in time, track miles and fuel against the straight line."""
    r, e = detour["route"], detour["extra"]
    fuel = "" if e["fuel_kg"] is None else f", {r['fuel_kg']:.0f} kg fuel ({e['fuel_kg']:+.0f} kg)"
    saved = detour["awakenings_saved"]
    return (f"the route takes {r['flight_time_s']:.0f} s ({e['flight_time_s']:+.0f} s), {r['track_nm']:.1f} NM "
            f"({e['track_nm']:+.1f} NM){fuel} against the straight line"
            f"{'' if detour['straight_line']['feasible'] else ' (not flyable)'}, for {abs(saved):.0f} "
            f"{'fewer' if saved >= 0 else 'more'} awakenings; bound it with constraints.flight_time_max_s "
            "or trade it with objectives=[awakenings,flight_time_s]")


def search_box_dict(model) -> dict:
    """The search box the model searched in (after ``population.clip_box``), metres."""
    lo, hi = np.asarray(model.box.lo, float), np.asarray(model.box.hi, float)
    return {f"{a}_{end}_m": float(v[i]) for i, a in enumerate("xyh") for end, v in (("min", lo), ("max", hi))}


def write_result(out_dir: Path, result: dict) -> None:
    """Write ``result.json`` (non-finite floats as Infinity, which Python's json reads back)."""
    atomic_write_json(out_dir / RESULT_JSON, result)


def write_trajectory_csv(path: Path, rep, model) -> None:
    cols = trajectory_columns(rep, model)
    text = {"configuration", "configuration_index"}
    rows = [[str(cols[c][k]) if c in text else fmt(cols[c][k]) for c in TRAJECTORY_COLUMNS]
            for k in range(len(cols["t_s"]))]
    atomic_write_text(path, csv_text(TRAJECTORY_COLUMNS, rows))


def write_observers_csv(path: Path, rep, pop, model) -> None:
    cols = observer_columns(rep, pop, model)
    rows = [[fmt(v) for v in r] for r in zip(*(cols[c] for c in OBSERVER_COLUMNS))]
    atomic_write_text(path, csv_text(OBSERVER_COLUMNS, rows))


MAP_OBSERVERS_MAX = 20000
"""map.html draws at most this many observers (the most populous): a browser page stays light."""


def write_geographic(out_dir: Path, frame, columns: dict, pop, grid_x_m, grid_y_m, sel_grid, lamax_grid,
                     geo_outputs, properties: dict, *, extent_lonlat=None,
                     outside_note: str | None = None) -> list[str]:
    """Write ``trajectory.geojson``, ``contours.geojson``, ``route.kml`` and (if asked) ``map.html``.

    Args:
        out_dir: the run directory.
        frame: the run's :class:`jaxarrival.geo.RunwayFrame`.
        columns: the node columns (:func:`jaxarrival.io.report.trajectory_columns`).
        pop: the Population (runway frame).
        grid_x_m, grid_y_m: (nx,), (ny,) contour grid, runway frame, metres.
        sel_grid, lamax_grid: (ny, nx) outdoor SEL and LAmax on the grid, dB(A).
        geo_outputs: the ``geo_outputs`` settings (levels, map_html).
        properties: route properties (awakenings, flight time, feasible ...).
        extent_lonlat: (M, 2) ring of (lon, lat): where the population data ends, drawn on the map;
            None draws nothing.
        outside_note: one sentence for the map's key (how far the route flies outside the data).

    Returns:
        The names of the files written.
    """
    atomic_write_json(out_dir / TRAJECTORY_GEOJSON, trajectory_geojson(frame, columns, properties=properties))
    contours = contours_geojson(frame, np.asarray(grid_x_m), np.asarray(grid_y_m),
                                {"sel_db": (np.asarray(sel_grid), list(geo_outputs.sel_levels_db)),
                                 "lamax_db": (np.asarray(lamax_grid), list(geo_outputs.lamax_levels_db))})
    atomic_write_json(out_dir / CONTOURS_GEOJSON, contours)
    atomic_write_text(out_dir / ROUTE_KML, route_kml(frame, columns))
    written = [TRAJECTORY_GEOJSON, CONTOURS_GEOJSON, ROUTE_KML]
    if geo_outputs.map_html:
        res = np.asarray(pop.residents, np.float64)
        keep = np.argsort(-res, kind="stable")[:MAP_OBSERVERS_MAX]
        observers = {"x_m": np.asarray(pop.x_m)[keep], "y_m": np.asarray(pop.y_m)[keep], "residents": res[keep]}
        title = (f"{frame.name}: {properties.get('awakenings', float('nan')):.0f} awakenings, "
                 f"{properties.get('flight_time_s', float('nan')):.0f} s")
        page = make_map(frame, columns, observers, contours, title=title, extent_lonlat=extent_lonlat,
                        outside_note=outside_note)
        atomic_write_text(out_dir / MAP_HTML, page)
        written.append(MAP_HTML)
    return written


