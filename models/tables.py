"""Numeric CSV tables given as a preset parameter: the path of a file, or the CSV text itself (a
text of several lines, as an SSP carries it). Every problem names the parameter and the row."""
from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from models.params import ParameterError


def csv_text(field: str, source: str) -> str:
    """The CSV text of ``source``: the text itself (several lines) or the file at that path."""
    if "\n" in source:
        return source
    path = Path(source)
    if not path.is_file():
        raise ParameterError(field, source, "no such file")
    try:
        return path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise ParameterError(field, source, f"cannot be read ({err})") from None


def read_table(field: str, source: str, columns: tuple[int, ...], what: str) -> tuple[list[str], np.ndarray]:
    """The header and the numbers of a CSV table with a header row, at least two rows, one of the
    column counts ``columns`` (``what`` says which columns, in errors), finite values and a first
    column that increases."""
    where = source if "\n" not in source else "CSV text"
    rows = [r for r in csv.reader(io.StringIO(csv_text(field, source))) if r and any(c.strip() for c in r)]
    if len(rows) < 3:
        raise ParameterError(field, where, f"needs a header row ({what}) and at least two rows")
    header, body = rows[0], rows[1:]
    if len(header) not in columns:
        raise ParameterError(field, ", ".join(header), f"needs {what}, got {len(header)} columns")
    for number, row in enumerate(body, start=2):
        if len(row) != len(header):
            raise ParameterError(field, where, f"row {number} has {len(row)} values; every row needs "
                                 f"{len(header)} (as the header: {', '.join(header)})")
    try:
        data = np.array([[float(c) for c in r] for r in body])
    except ValueError as err:
        raise ParameterError(field, where, f"not numbers: {err}") from None
    if not np.isfinite(data).all():
        raise ParameterError(field, where, "holds a value that is not finite")
    if not np.all(np.diff(data[:, 0]) > 0):
        raise ParameterError(field, where, f"its first column ({header[0]}) must increase")
    return header, data
