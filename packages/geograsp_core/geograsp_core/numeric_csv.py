"""Numeric CSV tables with a header row (the calibration data files).

Read named columns, write rows.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np


def read_columns(path: Path, columns: list[str], error: type[Exception]) -> np.ndarray:
    """Floats of the named columns of ``path``, in that order.

    Raises ``error`` naming the file and row for a missing column, a non-number, NaN or inf, or no
    data.
    """
    try:
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
    except OSError as exc:
        raise error(f"{path}: cannot read: {exc}") from exc
    if not rows:
        raise error(f"{path}: empty file (needs a header row {','.join(columns)})")
    header = [h.strip() for h in rows[0]]
    missing = [c for c in columns if c not in header]
    if missing:
        raise error(f"{path}: header lacks column(s) {', '.join(missing)}")
    idx = [header.index(c) for c in columns]
    data = []
    for n, row in enumerate(rows[1:], start=2):
        if not row or all(not cell.strip() for cell in row):
            continue
        try:
            values = [float(row[i]) for i in idx]
        except (IndexError, ValueError) as exc:
            raise error(f"{path}: row {n}: not a number in {row!r}") from exc
        if not all(math.isfinite(v) for v in values):
            raise error(f"{path}: row {n}: NaN or inf")
        data.append(values)
    if not data:
        raise error(f"{path}: no data rows")
    return np.array(data)


def write_columns(path: Path, columns: list[str], rows, formats: list[str]) -> None:
    """Write ``rows`` under the header ``columns``; ``formats[k]`` formats column k.

    E.g. ``"{:.6f}"``.
    """
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(columns)
        for row in rows:
            w.writerow([fmt.format(float(v)) for fmt, v in zip(formats, row)])
