"""Object trajectory files.

CSV with a header row, columns ``t,x,y,z`` (s, m, base frame) and optionally ``vx,vy,vz`` (m/s) and
``ax,ay,az`` (m/s^2), and ``qx,qy,qz,qw`` (the object's rotation, a unit quaternion); other columns
are ignored. Used by scenario CSV replay, the OPTOTRAK bridge's
CSV source and ``geograsp plan``.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from .errors import GeograspError


class TrajectoryFileError(GeograspError):
    """A trajectory CSV is unreadable or malformed; the message names the file and the row."""


def read_trajectory_csv(
    path: Path,
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None]:
    """Read ``t,x,y,z[,vx,vy,vz,ax,ay,az]`` (header row; other columns ignored).

    Returns (t, p, v or None, a or None). Raises TrajectoryFileError naming the row on bad data.
    """
    try:
        handle = path.open(newline="")
    except OSError as exc:
        raise TrajectoryFileError(f"cannot read trajectory {path}: {exc.strerror or exc}") from exc
    with handle:
        reader = csv.DictReader(handle)
        header = [h.strip() for h in reader.fieldnames or []]
        missing = [c for c in ("t", "x", "y", "z") if c not in header]
        if missing:
            raise TrajectoryFileError(f"{path}: missing columns {missing} (need t,x,y,z)")
        has_v = all(c in header for c in ("vx", "vy", "vz"))
        has_a = all(c in header for c in ("ax", "ay", "az"))
        cols = (
            ["t", "x", "y", "z"]
            + (["vx", "vy", "vz"] if has_v else [])
            + (["ax", "ay", "az"] if has_a else [])
        )
        rows = []
        for row_number, row in enumerate(reader, start=2):
            row = {k.strip(): v for k, v in row.items() if k is not None}
            try:
                values = [float(row[c]) for c in cols]
            except (TypeError, ValueError) as exc:
                raise TrajectoryFileError(
                    f"{path}: row {row_number}: not a number in {cols}"
                ) from exc
            if not all(math.isfinite(v) for v in values):
                raise TrajectoryFileError(f"{path}: row {row_number}: NaN or inf")
            if rows and values[0] <= rows[-1][0]:
                raise TrajectoryFileError(
                    f"{path}: row {row_number}: t = {values[0]} does not increase"
                )
            rows.append(values)
    if len(rows) < 2:
        raise TrajectoryFileError(f"{path}: needs at least two data rows, has {len(rows)}")
    data = np.array(rows)
    t, p = data[:, 0], data[:, 1:4]
    v = data[:, 4:7] if has_v else None
    a = data[:, 4 + 3 * has_v:7 + 3 * has_v] if has_a else None
    return t, p, v, a


def read_trajectory_quaternions(path: Path) -> np.ndarray | None:
    """Read the ``qx,qy,qz,qw`` columns of a trajectory CSV: (n, 4) unit quaternions, or None.

    Each row is normalised and its sign chosen to continue the previous row's (q and -q are one
    rotation). Raises TrajectoryFileError naming the row of a missing, non-finite or zero one.
    """
    columns = ("qx", "qy", "qz", "qw")
    with path.open(newline="") as handle:
        reader = csv.DictReader(handle)
        header = [h.strip() for h in reader.fieldnames or []]
        if not any(c in header for c in columns):
            return None
        missing = [c for c in columns if c not in header]
        if missing:
            raise TrajectoryFileError(f"{path}: missing columns {missing} (need qx,qy,qz,qw)")
        out = []
        for row_number, row in enumerate(reader, start=2):
            row = {k.strip(): v for k, v in row.items() if k is not None}
            try:
                q = np.array([float(row[c]) for c in columns])
            except (TypeError, ValueError) as exc:
                raise TrajectoryFileError(
                    f"{path}: row {row_number}: not a number in qx,qy,qz,qw"
                ) from exc
            norm = float(np.linalg.norm(q))
            if not (np.all(np.isfinite(q)) and norm > 1e-6):
                raise TrajectoryFileError(
                    f"{path}: row {row_number}: qx,qy,qz,qw is not a rotation (zero or not finite)"
                )
            q /= norm
            if out and q @ out[-1] < 0:
                q = -q
            out.append(q)
    return np.array(out)


def finite_difference(t: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Time derivative of sampled values (second-order accurate, non-uniform spacing allowed)."""
    if len(t) < 3:
        d = (values[1] - values[0]) / (t[1] - t[0])
        return np.tile(d, (len(t), 1))
    return np.gradient(values, t, axis=0, edge_order=2)
