"""The pose of a rigid body from its markers: least-squares fit to the body's marker model.

A body carries n >= 3 markers at known positions m_i in its own frame (its marker model). A tracker
measures z_i = R m_i + t + noise for the markers it sees (NaN rows for the hidden ones). The fit is
Kabsch's (equivalently Horn's): the rotation from the SVD of the centred cross-covariance, the
translation from the centroids. Its covariance, 6x6 over (x, y, z, rx, ry, rz) as
geometry_msgs/PoseWithCovariance orders it (the rotation as a small rotation vector in the fixed
frame), is sigma^2 (J^T J)^-1 of the linearised residuals. Fewer than three visible markers, or
visible markers on one line, do not fix a pose: :class:`PoseNotDetermined` says which, and nothing
is guessed. Units: m, rad. Without ROS.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import rigid_body_kernels as kernels
from .errors import GeograspError
from .rotations import skew


class PoseNotDetermined(GeograspError):
    """The visible markers do not fix the body's pose (too few, or all on one line)."""

    def __init__(self, message: str, visible: int) -> None:
        super().__init__(message)
        self.visible = visible


@dataclass(frozen=True)
class PoseFit:
    """A fitted pose: the body frame in the tracker frame, its 6x6 covariance, its residuals."""

    rotation: np.ndarray  # (3, 3)
    position: np.ndarray  # (3,) m: the body frame's origin
    covariance: np.ndarray  # (6, 6): x, y, z (m), rx, ry, rz (rad, fixed frame)
    visible: int  # markers used
    rms: float  # m, residual distance RMS of the visible markers


def _checked(model, measured, noise_sigma: float) -> tuple[np.ndarray, np.ndarray]:
    model = np.asarray(model, dtype=float)
    measured = np.asarray(measured, dtype=float)
    if model.ndim != 2 or model.shape[1] != 3 or measured.shape != model.shape:
        raise ValueError(
            f"need (n, 3) model and measurements, got {model.shape} and {measured.shape}"
        )
    if not (np.isfinite(noise_sigma) and noise_sigma > 0):
        raise ValueError(f"noise_sigma must be a positive number of m, got {noise_sigma}")
    return model, measured


def fit_pose(
    model: np.ndarray, measured: np.ndarray, noise_sigma: float, collinear_tolerance: float = 1e-3
) -> PoseFit:
    """Fit the pose of the body whose marker model is ``model`` (n, 3) to ``measured`` (n, 3).

    Rows of ``measured`` with a NaN are hidden markers. ``noise_sigma``: the tracker's noise per
    axis (m), for the covariance. Raises :class:`PoseNotDetermined` when fewer than three markers
    are visible, or when they lie within ``collinear_tolerance`` m of one line. Runs compiled
    (:func:`geograsp_core.rigid_body_kernels.fit`); :func:`fit_pose_reference` is the same fit in
    numpy.
    """
    model, measured = _checked(model, measured, noise_sigma)
    R, t, covariance = np.empty((3, 3)), np.empty(3), np.empty((6, 6))
    status, count, rms = kernels.fit(
        np.ascontiguousarray(model),
        np.ascontiguousarray(measured),
        float(noise_sigma),
        float(collinear_tolerance),
        R,
        t,
        covariance,
    )
    if status == kernels.TOO_FEW:
        raise PoseNotDetermined(
            f"{count} of {len(model)} markers visible: a pose needs at least 3", count
        )
    if status == kernels.COLLINEAR:
        raise PoseNotDetermined(
            f"the {count} visible markers lie on one line: the rotation about it is not seen",
            count,
        )
    return PoseFit(R, t, covariance, count, rms)


def fit_pose_reference(
    model: np.ndarray, measured: np.ndarray, noise_sigma: float, collinear_tolerance: float = 1e-3
) -> PoseFit:
    """:func:`fit_pose` in numpy: the reference its compiled kernel is tested against."""
    model, measured = _checked(model, measured, noise_sigma)
    seen = np.all(np.isfinite(measured), axis=1)
    count = int(seen.sum())
    if count < 3:
        raise PoseNotDetermined(
            f"{count} of {len(model)} markers visible: a pose needs at least 3", count
        )
    m, z = model[seen], measured[seen]
    mc, zc = m.mean(axis=0), z.mean(axis=0)
    spread = np.linalg.svd(m - mc, compute_uv=False)
    if spread[1] < collinear_tolerance:
        raise PoseNotDetermined(
            f"the {count} visible markers lie on one line: the rotation about it is not seen",
            count,
        )
    U, _, Vt = np.linalg.svd((m - mc).T @ (z - zc))
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
    R = Vt.T @ D @ U.T
    t = zc - R @ mc
    residual = z - (m @ R.T + t)
    # residual r_i = R m_i + t - z_i; d r_i / d t = I, d r_i / d (fixed-frame rotation) = -[p_i]x
    # with p_i = R m_i, so J^T J = [[n I, -[P]x], [[P]x, sum(|p_i|^2 I - p_i p_i^T)]], P = sum p_i
    p = m @ R.T
    P = skew(p.sum(axis=0))
    JTJ = np.empty((6, 6))
    JTJ[:3, :3] = np.eye(3) * count
    JTJ[:3, 3:] = -P
    JTJ[3:, :3] = P
    JTJ[3:, 3:] = np.eye(3) * float(np.sum(p * p)) - p.T @ p
    covariance = noise_sigma**2 * np.linalg.inv(JTJ)
    rms = float(np.sqrt(np.mean(np.sum(residual**2, axis=1))))
    return PoseFit(R, t, covariance, count, rms)
