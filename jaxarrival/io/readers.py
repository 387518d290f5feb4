"""The run directory's readers: every file a run writes, read back and checked, without JAX.

The figures, the notebooks and ``resume`` read a run directory through these; the writers are
in :mod:`jaxarrival.io.rundir` (which also offers every reader here, so that a file's writer
and its reader are found in one place). A damaged or foreign file is one :class:`InputError`
line naming the file, never a traceback. Nothing here imports JAX (the figures need none).
"""

from __future__ import annotations

import csv
import io
import json
import os
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from jaxarrival.errors import InputError
from jaxarrival.parsing import parses_as_float, read_text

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




def read_json_object(path: Path, what: str) -> dict[str, Any]:
    """A JSON object from a file (UTF-8, a byte-order mark allowed), or one InputError line.

    Raises:
        InputError: unreadable, not UTF-8, not JSON (cut short or damaged) or not an object.
    """
    text = read_text(path, what)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise InputError(f"{what} {path}: not valid JSON, cut short or damaged ({err.msg}, line "
                         f"{err.lineno})") from None
    except RecursionError:
        raise InputError(f"{what} {path}: not valid JSON (nested too deeply)") from None
    except ValueError as err:  # an integer of more digits than Python converts (4300)
        raise InputError(f"{what} {path}: not valid JSON ({err})") from None
    if not isinstance(data, dict):
        raise InputError(f"{what} {path}: expected a JSON object, got {type(data).__name__}")
    return data


def chosen_trajectory_path(out_dir: Path, point: int) -> Path:
    """Where a chosen front point's trajectory.csv goes: ``pareto/point_<i>_trajectory.csv``."""
    return Path(out_dir) / PARETO_DIR / f"point_{int(point)}_trajectory.csv"


def read_pareto_csv(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read a front run's ``pareto.csv`` (the file or its run directory): {column: (F,) array},
    point int64, feasible / knee / chosen bool, the rest float64."""
    path = Path(path)
    if path.is_dir():
        path = path / PARETO_CSV
    cols = read_csv_columns(path, ("point", "max_violation"), "pareto")
    for key in ("feasible", "knee", "chosen"):
        if key in cols and len(cols[key]):
            bad = [v for v in cols[key] if v not in ("true", "false")]
            if bad:
                raise InputError(f"pareto {path}: column {key}: expected true or false, got {bad[0]!r}")
            cols[key] = np.asarray(cols[key]) == "true"
    cols["point"] = np.asarray(cols["point"], float).astype(np.int64)
    return cols


def read_geojson(path: str | os.PathLike) -> dict[str, Any]:
    """Read ``trajectory.geojson`` or ``contours.geojson`` (the file) as a dict."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as err:
        raise InputError(f"GeoJSON {path}: cannot read ({err.strerror or err})") from None
    except json.JSONDecodeError as err:
        raise InputError(f"GeoJSON {path}: not valid JSON ({err.msg}, line {err.lineno})") from None
    except UnicodeDecodeError as err:
        raise InputError(f"GeoJSON {path}: damaged, not UTF-8 text (byte {err.start})") from None
    except RecursionError:
        raise InputError(f"GeoJSON {path}: not valid JSON (nested too deeply)") from None
    except ValueError as err:  # an integer of more digits than Python converts (4300)
        raise InputError(f"GeoJSON {path}: not valid JSON ({err})") from None
    if not isinstance(data, dict) or data.get("type") != "FeatureCollection":
        raise InputError(f"GeoJSON {path}: expected a FeatureCollection")
    return data


def read_route_kml(path: str | os.PathLike) -> np.ndarray:
    """The (K, 3) lon, lat, altitude (m MSL) of the LineString in a run's ``route.kml``."""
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


INT_COLUMNS = frozenset({"configuration_index", "generation", "restart"})
TRAJECTORY_REQUIRED = ("x_m", "y_m", "h_m")
OBSERVERS_REQUIRED = ("x_m", "y_m", "residents")
CONVERGENCE_REQUIRED = ("generation", "restart", "best_feasible")


# --------------------------------------------------------------------------------------------
# Readers


def read_csv_columns(path: str | os.PathLike, required: Sequence[str], what: str) -> dict[str, np.ndarray]:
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
            if name in INT_COLUMNS or name in required:
                bad = next(c for c in cells if not parses_as_float(c))
                raise InputError(f"{what} {path}: column {name} holds a non-number {bad!r}") from None
            out[name] = np.array(cells, dtype=str)
            continue
        if name in INT_COLUMNS:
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
    traj = read_csv_columns(path, TRAJECTORY_REQUIRED, "trajectory")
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
    return read_csv_columns(path, OBSERVERS_REQUIRED, "observers")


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
    return read_csv_columns(path, CONVERGENCE_REQUIRED, "convergence")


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
