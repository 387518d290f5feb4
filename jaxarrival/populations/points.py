"""CSV observer lists: a header ``x_m,y_m,residents`` (any order), one observer per row."""

from __future__ import annotations

import array
import csv
import os

import numpy as np

from jaxarrival.errors import InputError
from jaxarrival.limits import Limits, check_file_size, check_observers
from jaxarrival.populations.base import (
    Population,
    check_total,
    count_file_rows,
    count_rows,
    finite_fields,
    iter_lines,
    newlines_over,
    read_text,
)
from jaxarrival.populations.registry import (
    PopulationRequest,
    register_reader,
    reject_crs,
    reject_runway,
    require_path,
)

CSV_COLUMNS: tuple[str, ...] = ("x_m", "y_m", "residents")
"""The header a CSV of observers must have (any order, no other columns)."""


# --------------------------------------------------------------------------------------------
# CSV


def read_csv(path: str | os.PathLike, limits: Limits = Limits()) -> Population:
    """Observers from a CSV file with the header ``x_m,y_m,residents``.

    The header must name exactly these three columns, each once, in any order. Each following
    row is one observer: x and y in the runway frame (metres) and its residents (>= 0, need not
    be whole). Blank lines are skipped; fields may have surrounding spaces; a UTF-8 BOM is fine.

    Args:
        path: the CSV file; a relative path is taken from the working directory.
        limits: a file over ``limits.max_input_file_mb`` is refused before it is read, one of
            more than ``limits.max_observers`` rows before its numbers are stored.

    Returns:
        Population with one observer per row in file order; ``extent_m`` the observers'
        bounding box; ``name`` the path as given; ``grid_shape`` None.

    Raises:
        InputError: missing, unreadable or empty file; missing, duplicate or unknown header
            column; a row with the wrong number of fields; a non-numeric or non-finite field;
            negative residents; no observers; zero residents in total; a file over a size
            limit. The message names the file, and the line and column where there is one.
    """
    shown = os.fspath(path)
    check_file_size(path, "population CSV", limits)
    if newlines_over(path, limits.max_observers, "population CSV"):  # before the text is read
        check_observers(count_file_rows(path, "population CSV") - 1, shown, limits)
    text = read_text(path, "population CSV")
    if not text or text.isspace():  # text.strip() == "" without a copy of the text
        raise InputError(f"{shown}: empty file (expected a header {','.join(CSV_COLUMNS)})")
    if text.count("\n") > limits.max_observers:  # perhaps too many rows: count them, parse none
        check_observers(count_rows(text) - 1, shown, limits)
    reader = csv.reader(iter_lines(text))
    header: list[str] | None = None
    columns: dict[str, int] = {}
    # the numbers as they are read, 8 bytes each (not a list of tuples of floats)
    rows = tuple(array.array("d") for _ in CSV_COLUMNS)
    for fields in reader:
        line = reader.line_num
        if not fields or all(field.strip() == "" for field in fields):
            continue
        if header is None:
            header = [field.strip() for field in fields]
            for index, column in enumerate(header):
                if column in columns:
                    raise InputError(f"{shown} line {line}: duplicate column {column!r} in the header")
                if column not in CSV_COLUMNS:
                    raise InputError(
                        f"{shown} line {line}: unknown column {column!r} in the header "
                        f"(expected exactly {', '.join(CSV_COLUMNS)})"
                    )
                columns[column] = index
            for column in CSV_COLUMNS:
                if column not in columns:
                    raise InputError(
                        f"{shown} line {line}: missing column {column!r} in the header "
                        f"(expected exactly {', '.join(CSV_COLUMNS)})"
                    )
            continue
        if len(rows[0]) == limits.max_observers:  # one row too many (lines not ended by \n)
            check_observers(count_rows(text) - 1, shown, limits)
        if len(fields) != len(header):
            raise InputError(
                f"{shown} line {line}: expected {len(header)} fields ({','.join(header)}), got {len(fields)}"
            )
        values = finite_fields(fields, columns, CSV_COLUMNS, shown, line)
        if values[2] < 0.0:
            raise InputError(f"{shown} line {line}, column residents: {values[2]!r} is negative")
        for column, value in zip(rows, values):
            column.append(value)
    if not rows[0]:
        raise InputError(f"{shown}: no observers (only a header)")
    x_m, y_m, residents = (np.array(column, dtype=np.float64) for column in rows)
    del rows
    check_total(residents, shown)
    return Population(
        x_m=x_m,
        y_m=y_m,
        residents=residents,
        extent_m=(float(x_m.min()), float(x_m.max()), float(y_m.min()), float(y_m.max())),
        name=shown,
        grid_shape=None,
    )


def _read_config(req: PopulationRequest) -> Population:
    """``kind: csv``: the runway-frame observer CSV at ``path``."""
    reject_runway(req)
    path = require_path(req)
    reject_crs(req)
    return read_csv(path, req.limits)


register_reader("csv", _read_config, ("path",))
