"""The run directory: every file a run writes, each writer beside its reader.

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
traceback. While a run writes into a directory it holds an OS-level lock on it
(:func:`lock_run_dir`). Nothing here imports JAX at module level.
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
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from jaxarrival.errors import InputError
from jaxarrival.io.atomic import (
    atomic_write_bytes,
    atomic_write_json,
    atomic_write_text,
)
from jaxarrival.io.report import (
    OBSERVER_COLUMNS,
    TRAJECTORY_COLUMNS,
    observer_columns,
    trajectory_columns,
)
from jaxarrival.parsing import parses_as_float
from jaxarrival.search.base import CONVERGENCE_COLUMNS

CHECKPOINT = "checkpoint.npz"
CONFIG_JSON = "config.json"
RESULT_JSON = "result.json"
TRAJECTORY_CSV = "trajectory.csv"
OBSERVERS_CSV = "observers.csv"
CONVERGENCE_CSV = "convergence.csv"
TRAJECTORY_GEOJSON = "trajectory.geojson"
CONTOURS_GEOJSON = "contours.geojson"
ROUTE_KML = "route.kml"
MAP_HTML = "map.html"
PARETO_CSV = "pareto.csv"
PARETO_DIR = "pareto"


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


CHECKPOINT_FORMAT = 3
"""Version of the checkpoint layout (3: format 2 plus ``checksum``, a SHA-256 over every array's
name, dtype, shape and bytes, and ``config_sha256``, the digest of the run config it belongs to;
2: strategy state fields as ``state.<name>``, the carried key, the strategy's name; 1, before the
strategy interface, held the GA's fields bare). Other formats are refused in one line."""

def arrays_sha256(arrays: dict[str, np.ndarray]) -> str:
    """SHA-256 (hex) over each array's name, dtype, shape and bytes, in name order."""
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}|{a.dtype.str}|{a.shape}|".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def config_sha256(cfg: dict) -> str:
    """SHA-256 (hex) of a run config's canonical JSON (sorted keys): what a checkpoint belongs to."""
    text = json.dumps(cfg, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()


def save_checkpoint(path: Path, strategy: str, state, key, conv: np.ndarray,
                    config_digest: str = "") -> None:
    """A search's carry (strategy state + key) and convergence rows as an .npz, atomically.

    No pickle: every entry is a plain array (the strategy's name, the digests unicode scalars).

    Args:
        config_digest: :func:`config_sha256` of the run config (config.json) the state belongs to.
    """
    arrays = {f"state.{name}": np.asarray(getattr(state, name)) for name in state._fields}
    arrays.update(key=np.asarray(key), convergence=np.asarray(conv, np.float64),
                  format=np.asarray(CHECKPOINT_FORMAT), strategy=np.asarray(strategy),
                  config_sha256=np.asarray(config_digest))
    arrays["checksum"] = np.asarray(arrays_sha256(arrays))
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    atomic_write_bytes(path, buf.getvalue())


def load_checkpoint(path: Path, strategy: str, state_type, config_digest: str | None = None):
    """Read and verify a checkpoint written by :func:`save_checkpoint` (``allow_pickle=False``).

    Args:
        path: the checkpoint.
        strategy: the strategy the config asks for.
        state_type: its state's NamedTuple.
        config_digest: :func:`config_sha256` of the run config; a checkpoint of another is refused.

    Returns:
        (state, key, convergence) as NumPy arrays (the driver places them on the devices).

    Raises:
        InputError: unreadable, cut short or damaged (checksum), of another format, strategy or
            run, or lacking a field: one line naming the file.
    """
    where = f"resume: {path}"
    try:
        with open(path, "rb") as fh:
            magic = fh.read(4)
    except FileNotFoundError:
        raise InputError(f"{where}: no such file") from None
    except OSError as err:
        raise InputError(f"{where}: cannot read ({err.strerror or err})") from None
    if magic != b"PK\x03\x04":
        raise InputError(f"{where}: damaged or not a checkpoint (not an .npz archive)")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: np.array(data[name]) for name in data.files}
    except FileNotFoundError:
        raise InputError(f"{where}: no such file") from None
    except Exception as err:  # noqa: BLE001  (zipfile, zlib, numpy format errors: all mean damage)
        message = " ".join(str(err).split()) or type(err).__name__
        raise InputError(f"{where}: damaged or not a checkpoint ({message})") from None
    try:
        fmt = int(arrays["format"]) if "format" in arrays else 1
    except (TypeError, ValueError):
        raise InputError(f"{where}: damaged or not a checkpoint (format {arrays['format']!r})") from None
    if fmt != CHECKPOINT_FORMAT:
        raise InputError(f"{where} is a checkpoint of format {fmt}, this version reads format "
                         f"{CHECKPOINT_FORMAT}: start the run afresh")
    names = ["checksum", "strategy", "key", "convergence", "config_sha256",
             *(f"state.{name}" for name in state_type._fields)]
    missing = [n for n in names if n not in arrays]
    if missing:
        raise InputError(f"{where}: damaged or not a checkpoint (no {missing[0]!r})")
    stored = arrays.pop("checksum")
    if stored.shape != () or stored.dtype.kind != "U" or str(stored) != arrays_sha256(arrays):
        raise InputError(f"{where}: damaged (its arrays do not match the checksum it was written with)")
    saved = str(arrays["strategy"])
    if saved != strategy:
        raise InputError(f"{where} holds a {saved} search, the config asks for {strategy}")
    if config_digest is not None and str(arrays["config_sha256"]) != config_digest:
        raise InputError(f"{where} belongs to another run (it was written for another config.json)")
    conv = arrays["convergence"]
    # a front run's rows (strategy "<name>+pareto") carry a 7th column, the hypervolume
    columns = len(CONVERGENCE_COLUMNS) + int(strategy.endswith("+pareto"))
    if conv.ndim != 2 or conv.shape[1] != columns or arrays["key"].shape != (2,):
        raise InputError(f"{where}: damaged or not a checkpoint (convergence {conv.shape}, key "
                         f"{arrays['key'].shape})")
    state = state_type(**{name: arrays[f"state.{name}"] for name in state_type._fields})
    return state, arrays["key"], conv


def config_for_compare(cfg: dict) -> dict:
    out = {k: v for k, v in cfg.items() if k not in ("hydra", "resume")}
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
    it gives the CRS), ``scenario.runway.runways_csv`` and ``trajectory`` (the evaluate CLI). A new input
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
    trajectory = getattr(typed, "trajectory", None)
    if trajectory:
        out["trajectory"] = Path(os.path.abspath(str(trajectory)))
    return out


def file_sha256(path: str | os.PathLike, setting: str) -> str:
    """SHA-256 (hex) of a file's bytes, read in blocks.

    Raises:
        InputError: the file cannot be read, naming the setting.
    """
    h = hashlib.sha256()
    try:
        with open(path, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    except OSError as err:
        raise InputError(f"{setting}: cannot read {path} ({err.strerror or err})") from None
    return h.hexdigest()


def input_digests(typed) -> dict[str, dict[str, str]]:
    """{setting: {"path": absolute path, "sha256": hex}} of every input file (:func:`input_paths`)."""
    return {setting: {"path": str(path), "sha256": file_sha256(path, setting)}
            for setting, path in input_paths(typed).items()}


def run_config(config_dict: dict, population_path: str | None,
               inputs: dict[str, dict[str, str]] | None = None) -> dict:
    """What ``config.json`` records and ``resume`` compares: the config less hydra and resume.

    The population file is recorded by its absolute path, not the path as given: a resume from
    another working directory with the same relative path must not read another file unnoticed.
    ``inputs`` (:func:`input_digests`) pins every input file by its content.
    """
    cfg = config_for_compare(config_dict)
    if population_path is not None and isinstance(cfg.get("population"), dict):
        cfg["population"]["path"] = str(population_path)
    if inputs is not None:
        cfg["inputs"] = inputs
    return cfg


def write_config(out_dir: Path, cfg: dict) -> None:
    """Write ``config.json`` (see :func:`run_config`)."""
    atomic_write_json(out_dir / CONFIG_JSON, cfg)


def read_json_object(path: Path, what: str) -> dict[str, Any]:
    """A JSON object from a file (UTF-8, a byte-order mark allowed), or one InputError line.

    Raises:
        InputError: unreadable, not UTF-8, not JSON (cut short or damaged) or not an object.
    """
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as err:
        raise InputError(f"{what} {path}: damaged, not UTF-8 text (byte {err.start})") from None
    except OSError as err:
        raise InputError(f"{what} {path}: cannot read ({err.strerror or err})") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise InputError(f"{what} {path}: not valid JSON, cut short or damaged ({err.msg}, line "
                         f"{err.lineno})") from None
    except RecursionError:
        raise InputError(f"{what} {path}: not valid JSON (nested too deeply)") from None
    if not isinstance(data, dict):
        raise InputError(f"{what} {path}: expected a JSON object, got {type(data).__name__}")
    return data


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


def check_resume(resume_dir: Path, cfg: dict) -> None:
    """Refuse, in one line, to resume a directory that holds no run, a damaged config.json or a
    run of another config or of other input files. Reads only; changes nothing.

    Raises:
        InputError: naming the directory or file and the first setting or input that differs.
    """
    saved_path = resume_dir / CONFIG_JSON
    if not (resume_dir / CHECKPOINT).is_file() or not saved_path.is_file():
        raise InputError(f"resume: {resume_dir} holds no run (no {CHECKPOINT} and {CONFIG_JSON})")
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
    import fcntl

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


def write_convergence(path: Path, conv: np.ndarray) -> None:
    """convergence.csv; a front run's rows have a 7th column, the front's hypervolume after the
    chunk (on the chunk's last generation, 'nan' on the others)."""
    conv = np.asarray(conv)
    header = CONVERGENCE_COLUMNS + (("hypervolume",) if conv.ndim == 2 and conv.shape[1] > 6 else ())
    rows = [[str(int(r[0])), str(int(r[1]))] + [fmt(v) for v in r[2:]] for r in conv]
    atomic_write_text(path, csv_text(header, rows))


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
                "fuel_kg": rep.fuel_kg if rep.fuel_kg is not None else math.nan}
        rows.append([str(i)] + [fmt(vals[c]) for c in cols[1:len(cols) - search.points.shape[1] - 4]]
                    + [fmt(rep.max_violation), str(bool(rep.feasible)).lower(),
                       str(i == fr["knee"]).lower(), str(i in fr["chosen"]).lower()]
                    + [fmt(v) for v in search.points[i]])
    atomic_write_text(path, csv_text(cols, rows))


def chosen_trajectory_path(out_dir: Path, point: int) -> Path:
    """Where a chosen front point's trajectory.csv goes: ``pareto/point_<i>_trajectory.csv``."""
    return Path(out_dir) / PARETO_DIR / f"point_{int(point)}_trajectory.csv"


def write_chosen_trajectories(out_dir: Path, search, model) -> list[Path]:
    """The chosen front points' node histories (trajectory.csv columns), one file each."""
    paths = []
    (Path(out_dir) / PARETO_DIR).mkdir(exist_ok=True)
    for i in search.front["chosen"]:
        path = chosen_trajectory_path(out_dir, i)
        write_trajectory_csv(path, search.finalists[i]["report"], model)
        paths.append(path)
    return paths


def read_pareto_csv(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read a front run's ``pareto.csv`` (the file or its run directory): {column: (F,) array},
    point int64, feasible / knee / chosen bool, the rest float64."""
    path = Path(path)
    if path.is_dir():
        path = path / PARETO_CSV
    cols = _read_csv_columns(path, ("point", "max_violation"), "pareto")
    for key in ("feasible", "knee", "chosen"):
        if key in cols and len(cols[key]):
            bad = [v for v in cols[key] if v not in ("true", "false")]
            if bad:
                raise InputError(f"pareto {path}: column {key}: expected true or false, got {bad[0]!r}")
            cols[key] = np.asarray(cols[key]) == "true"
    cols["point"] = np.asarray(cols["point"], float).astype(np.int64)
    return cols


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


def result_dict(typed, config_dict: dict, model, pop, search, wall_s: float,
                inputs: dict | None = None) -> dict:
    """The content of ``result.json``.

    Args:
        typed: the validated :class:`jaxarrival.config.OptimizeConfig`.
        config_dict: the resolved configuration as given (recorded as ``config``).
        model: the :class:`jaxarrival.model.Model`.
        pop: the :class:`jaxarrival.populations.Population`.
        search: the :class:`jaxarrival.search.driver.SearchResult`.
        wall_s: wall time of the whole run, s.
        inputs: :func:`input_digests` of the run (as config.json records them).
    """
    import jax

    import jaxarrival
    from jaxarrival.model.feasibility import worst_by_kind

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
        "wall_time_s": wall_s,
        "search_time_s": search.search_seconds,
        "strategy": search.strategy,
        "stop_reason": search.stop_reason,
        "evals_per_s": (search.generations_here * search.per_generation / search.search_seconds
                        if search.search_seconds > 0 and search.generations_here else None),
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
        "aircraft": dict(model.aircraft_info),
        "versions": {"jaxarrival": jaxarrival.__version__, "jax": jax.__version__,
                     "backend": jax.default_backend(), "devices": len(jax.devices())},
        "seed": typed.optimizer.seed,
        "inputs": inputs if inputs is not None else input_digests(typed),
        "config": config_dict,
    }
    if getattr(search, "front", None) is not None:
        # a front run: the top-level trajectory is the knee point; the front replaces restarts
        out.pop("restarts")
        out["point"] = "knee of the front" if search.finalists and search.front["values"].size else None
        out["pareto"] = front_dict(search, model)
    return out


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
                     geo_outputs, properties: dict) -> list[str]:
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

    Returns:
        The names of the files written.
    """
    from jaxarrival.geo.export import contours_geojson, route_kml, trajectory_geojson

    atomic_write_json(out_dir / TRAJECTORY_GEOJSON, trajectory_geojson(frame, columns, properties=properties))
    contours = contours_geojson(frame, np.asarray(grid_x_m), np.asarray(grid_y_m),
                                {"sel_db": (np.asarray(sel_grid), list(geo_outputs.sel_levels_db)),
                                 "lamax_db": (np.asarray(lamax_grid), list(geo_outputs.lamax_levels_db))})
    atomic_write_json(out_dir / CONTOURS_GEOJSON, contours)
    atomic_write_text(out_dir / ROUTE_KML, route_kml(frame, columns))
    written = [TRAJECTORY_GEOJSON, CONTOURS_GEOJSON, ROUTE_KML]
    if geo_outputs.map_html:
        from jaxarrival.geo.webmap import make_map

        res = np.asarray(pop.residents, np.float64)
        keep = np.argsort(-res, kind="stable")[:MAP_OBSERVERS_MAX]
        observers = {"x_m": np.asarray(pop.x_m)[keep], "y_m": np.asarray(pop.y_m)[keep], "residents": res[keep]}
        title = (f"{frame.name}: {properties.get('awakenings', float('nan')):.0f} awakenings, "
                 f"{properties.get('flight_time_s', float('nan')):.0f} s")
        atomic_write_text(out_dir / MAP_HTML, make_map(frame, columns, observers, contours, title=title))
        written.append(MAP_HTML)
    return written


def read_geojson(path: str | os.PathLike) -> dict[str, Any]:
    """Read ``trajectory.geojson`` or ``contours.geojson`` (the file) as a dict."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as err:
        raise InputError(f"GeoJSON {path}: cannot read ({err.strerror or err})") from None
    except json.JSONDecodeError as err:
        raise InputError(f"GeoJSON {path}: not valid JSON ({err.msg}, line {err.lineno})") from None
    if not isinstance(data, dict) or data.get("type") != "FeatureCollection":
        raise InputError(f"GeoJSON {path}: expected a FeatureCollection")
    return data


def read_route_kml(path: str | os.PathLike) -> np.ndarray:
    """The (K, 3) lon, lat, altitude (m MSL) of the LineString in a run's ``route.kml``."""
    import xml.etree.ElementTree as ET

    path = Path(path)
    if path.is_dir():
        path = path / ROUTE_KML
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as err:
        raise InputError(f"KML {path}: cannot read ({err})") from None
    ns = {"kml": "http://www.opengis.net/kml/2.2"}
    node = root.find(".//kml:LineString/kml:coordinates", ns)
    if node is None or not (node.text or "").strip():
        raise InputError(f"KML {path}: no LineString coordinates")
    try:
        return np.array([[float(v) for v in t.split(",")] for t in node.text.split()], dtype=np.float64)
    except ValueError:
        raise InputError(f"KML {path}: a coordinate is not lon,lat,alt numbers") from None


_INT_COLUMNS = frozenset({"configuration_index", "generation", "restart"})
TRAJECTORY_REQUIRED = ("x_m", "y_m", "h_m")
_OBSERVERS_REQUIRED = ("x_m", "y_m", "residents")
CONVERGENCE_REQUIRED = ("generation", "restart", "best_feasible")


# --------------------------------------------------------------------------------------------
# Readers


def _read_csv_columns(path: str | os.PathLike, required: Sequence[str], what: str) -> dict[str, np.ndarray]:
    """A CSV with a header row -> {column: array}.

    A column whose every value parses as a float becomes a float64 array ('inf', '-inf' and 'nan'
    included); the integer columns (configuration_index, generation, restart) become int64; any
    other column stays a str array. A UTF-8 byte-order mark and CRLF line ends (a file saved by a
    spreadsheet) are read as plain UTF-8 and LF; a file that does not end with a line break was
    cut short (every writer here ends with one) and is refused.
    """
    path = Path(path)
    try:
        with path.open(newline="", encoding="utf-8-sig") as fh:
            text = fh.read()
        rows = list(csv.reader(io.StringIO(text)))
    except UnicodeDecodeError as err:
        raise InputError(f"{what} {path}: damaged, not UTF-8 text (byte {err.start})") from None
    except OSError as err:
        raise InputError(f"{what} {path}: cannot read ({err.strerror or err})") from None
    except csv.Error as err:
        raise InputError(f"{what} {path}: damaged, not CSV ({err})") from None
    if not rows or not rows[0]:
        raise InputError(f"{what} {path}: empty file, expected a header row")
    if not text.endswith(("\n", "\r")):
        raise InputError(f"{what} {path}: ends in the middle of a line (cut short?)")
    header = [h.strip() for h in rows[0]]
    if len(set(header)) != len(header):
        raise InputError(f"{what} {path}: repeated column in header {header}")
    missing = [c for c in required if c not in header]
    if missing:
        raise InputError(f"{what} {path}: missing column(s) {missing} (header: {header})")
    body = [r for r in rows[1:] if r and any(cell.strip() for cell in r)]
    for i, r in enumerate(body):
        if len(r) != len(header):
            raise InputError(f"{what} {path}: data row {i + 1} has {len(r)} values, header has {len(header)}")
    out: dict[str, np.ndarray] = {}
    for j, name in enumerate(header):
        cells = [r[j].strip() for r in body]
        try:
            values = np.array([float(c) for c in cells], dtype=np.float64)
        except ValueError:
            if name in _INT_COLUMNS or name in required:
                bad = next(c for c in cells if not parses_as_float(c))
                raise InputError(f"{what} {path}: column {name} holds a non-number {bad!r}") from None
            out[name] = np.array(cells, dtype=str)
            continue
        if name in _INT_COLUMNS:
            if not np.all(np.isfinite(values)) or np.any(values != np.round(values)):
                raise InputError(f"{what} {path}: column {name} must hold integers")
            values = values.astype(np.int64)
        out[name] = values
    return out




def read_trajectory_csv(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read a run's ``trajectory.csv``.

    Args:
        path: the file, or a run directory holding it.

    Returns:
        {column: (K,) array}: float64 for the numeric columns, int64 ``configuration_index``,
        str ``configuration``.

    Raises:
        InputError: unreadable file, missing x_m / y_m / h_m, ragged rows.
    """
    path = Path(path)
    if path.is_dir():
        path = path / TRAJECTORY_CSV
    traj = _read_csv_columns(path, TRAJECTORY_REQUIRED, "trajectory")
    if "configuration" in traj:
        traj["configuration"] = traj["configuration"].astype(str)
    return traj


def read_observers_csv(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read a run's ``observers.csv``.

    Args:
        path: the file, or a run directory holding it.

    Returns:
        {column: (N,) float64 array}: x_m, y_m, residents, and sel_db, lamax_db,
        percent_awakened, awakenings where present; rows in the file's (row-major map) order.
    """
    path = Path(path)
    if path.is_dir():
        path = path / OBSERVERS_CSV
    return _read_csv_columns(path, _OBSERVERS_REQUIRED, "observers")


def read_convergence_csv(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read a run's ``convergence.csv``.

    Args:
        path: the file, or a run directory holding it.

    Returns:
        {column: (G*R,) array}: int64 generation and restart, float64 best_feasible ('inf' while a
        restart has no feasible individual), median_feasible, feasible_share, best_violation.
    """
    path = Path(path)
    if path.is_dir():
        path = path / CONVERGENCE_CSV
    return _read_csv_columns(path, CONVERGENCE_REQUIRED, "convergence")


RESULT_REQUIRED = ("awakenings", "feasible")


def read_result(path: str | os.PathLike) -> dict[str, Any]:
    """Read a run's ``result.json`` (the file, or a run directory holding it) as a dict.

    Raises:
        InputError: unreadable, not JSON (cut short or damaged), not an object, or not a result
            (lacking awakenings or feasible): one line naming the file.
    """
    path = Path(path)
    if path.is_dir():
        path = path / RESULT_JSON
    data = read_json_object(path, "result")
    missing = [k for k in RESULT_REQUIRED if k not in data]
    if missing:
        raise InputError(f"result {path}: not a jaxarrival result (no {missing[0]!r})")
    return data
