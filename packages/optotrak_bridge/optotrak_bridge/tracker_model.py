"""The simulated OPTOTRAK (thesis 3.3).

Markers on the ball's stick, seen by a three-receiver camera bar.

- Markers sit on the stick at known distances from the ball centre, along the object's +z axis
  (the stick points up out of the ball; the hand grasps from below).
- A marker is visible when its line of sight to every receiver of the camera bar is clear of the
  arm (capsule model, :mod:`optotrak_bridge.arm_geometry`).
- Each visible marker's position gets zero-mean Gaussian noise (default sigma 0.1 mm per axis).
- The ball centre is located from two visible markers: c = m_near - d_near (m_far - m_near)/|m_far
  - m_near|; with fewer than two visible markers no centre is reported (the sample is flagged
  invalid).
- A body can carry more markers (``body_markers``, in the object frame). With three or more
  visible markers not on one line the sample is a rigid body's pose: the stick's and the body's
  markers fitted to their model (:func:`geograsp_core.rigid_body.fit_pose`, compiled here with
  the markers' sampling: :func:`~optotrak_bridge.tracker_kernels.sample_body`), with its 6x6
  covariance; otherwise the orientation is reported as not determined, never guessed.
Lengths in m, in the base frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from geograsp_core.arm_model import ArmModel
from geograsp_core.transforms import quaternion_to_matrix

from . import tracker_kernels as kernels
from .arm_geometry import hand_segments


@dataclass(frozen=True)
class TrackerConfig:
    marker_distances: tuple[float, ...] = (0.15, 0.25)  # m from the ball centre along the stick
    receivers: tuple[tuple[float, float, float], ...] = (
        (1.6, -0.45, 1.2),
        (1.6, 0.0, 1.2),
        (1.6, 0.45, 1.2),
    )
    noise_sigma: float = 1e-4  # m per axis
    occlusion: bool = True
    body_markers: tuple[tuple[float, float, float], ...] = ()  # object frame, m, besides the stick


@dataclass(frozen=True)
class TrackerSample:
    positions: np.ndarray  # (n_markers, 3); NaN rows where invisible
    visible: np.ndarray  # (n_markers,) bool
    centre: np.ndarray  # (3,) NaN when not valid
    valid: bool
    covariance: np.ndarray  # (3, 3) m^2
    orientation: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))
    orientation_valid: bool = False  # three or more visible markers, not on one line
    # (6, 6): x, y, z (m), rx, ry, rz (rad, base frame); NaN unless orientation_valid
    pose_covariance: np.ndarray = field(default_factory=lambda: np.full((6, 6), np.nan))


# what a sample without a fitted pose carries (shared, read-only: one per sample cost 4 us)
_NO_ORIENTATION = np.array([0.0, 0.0, 0.0, 1.0])
_NO_POSE_COVARIANCE = np.full((6, 6), np.nan)
_NO_ORIENTATION.flags.writeable = _NO_POSE_COVARIANCE.flags.writeable = False


def _unoriented(markers, visible, centre, valid, covariance) -> TrackerSample:
    """Return a sample without an orientation: a ball's, or a body's too poorly seen to fit."""
    return TrackerSample(
        markers,
        visible,
        centre,
        bool(valid),
        covariance,
        _NO_ORIENTATION,
        False,
        _NO_POSE_COVARIANCE,
    )


class OptotrakModel:
    def __init__(self, config: TrackerConfig, arm: ArmModel, rng: np.random.Generator) -> None:
        if len(config.marker_distances) < 2:
            raise ValueError(
                "the tracker needs at least two markers on the stick to locate the ball centre"
            )
        if (
            sorted(config.marker_distances) != list(config.marker_distances)
            or config.marker_distances[0] <= 0
        ):
            raise ValueError(
                "marker distances must be positive and increasing (nearest marker first)"
            )
        self.config = config
        self.arm = arm
        self.rng = rng
        self.receivers = np.array(config.receivers, dtype=float)
        d_near, d_far = config.marker_distances[0], config.marker_distances[1]
        # c = m_near - d_near u with u from two noisy markers a baseline L apart: across the stick
        # the direction error is amplified by the lever d_near / L; along the stick only m_near's
        # noise counts.
        lever = d_near / (d_far - d_near)
        self._var_across = config.noise_sigma**2 * ((1 + lever) ** 2 + lever**2)
        self._var_along = config.noise_sigma**2
        self._distances = np.array(config.marker_distances, dtype=float)
        self._body = np.array(config.body_markers, dtype=float).reshape(-1, 3)
        self.model = np.vstack(
            [np.column_stack([np.zeros((len(self._distances), 2)), self._distances]), self._body]
        )  # every marker in the object frame: the stick's along +z, then the body's
        self._hand_segments, self._capsule_radii = hand_segments(arm)

    def centre_covariance(self, axis: np.ndarray) -> np.ndarray:
        """Covariance (m^2) of the centre estimate for a stick along the unit vector ``axis``."""
        along = np.outer(axis, axis)
        return self._var_along * along + self._var_across * (np.eye(3) - along)

    def marker_positions(self, centre: np.ndarray, orientation_xyzw) -> np.ndarray:
        """Return the true positions (n, 3) of every marker: the stick's, then the body's."""
        R = quaternion_to_matrix(*orientation_xyzw)
        return np.asarray(centre, dtype=float) + self.model @ R.T

    def visibility(self, centre: np.ndarray, orientation_xyzw, q) -> np.ndarray:
        """Return True where a marker's line of sight to every receiver is clear of the arm.

        One flag per marker, (n_markers,), from the compiled
        :func:`~optotrak_bridge.tracker_kernels.hidden`: the arm's capsules of
        :func:`~optotrak_bridge.arm_geometry.arm_capsules` and the sight lines in one call.
        """
        true_markers = self.marker_positions(centre, orientation_xyzw)
        if not self.config.occlusion or q is None:
            return np.ones(len(true_markers), dtype=bool)
        hidden = np.empty(len(true_markers), dtype=np.bool_)
        kernels.hidden(
            true_markers,
            self.receivers,
            np.asarray(q, dtype=float),
            self.arm.dh_array,
            self._hand_segments,
            self._capsule_radii,
            hidden,
        )
        return ~hidden

    def sample(
        self,
        centre: np.ndarray,
        orientation_xyzw,
        q,
        visible: np.ndarray | None = None,
        rng: np.random.Generator | None = None,
    ) -> TrackerSample:
        """One measurement of the markers for the true object pose and arm configuration q.

        ``visible``: a visibility mask computed earlier by :meth:`visibility` (the line-of-sight
        test is the costly part; the node refreshes it at ``occlusion_rate``); computed here when
        None. ``rng``: the generator of this sample's noise (the sampler's per-step one); default
        the model's own.
        """
        n = len(self.config.marker_distances)
        if visible is None:
            visible = self.visibility(centre, orientation_xyzw, q)
        visible = np.asarray(visible, dtype=np.bool_)
        noise = (rng or self.rng).normal(0.0, self.config.noise_sigma, size=(len(self.model), 3))
        positions, centre_est, covariance = np.empty((n, 3)), np.empty(3), np.empty((3, 3))
        valid = kernels.sample(
            np.asarray(centre, dtype=float),
            np.asarray(orientation_xyzw, dtype=float),
            self._distances,
            noise[:n],
            visible[:n],
            self._var_along,
            self._var_across,
            positions,
            centre_est,
            covariance,
        )
        if not len(self._body):
            return _unoriented(positions, visible, centre_est, valid, covariance)
        # the body: every marker seen and fitted in one compiled call (at the tracker's 1 kHz)
        markers, position, quaternion = np.empty((len(self.model), 3)), np.empty(3), np.empty(4)
        pose_covariance = np.empty((6, 6))
        if not kernels.sample_body(
            np.asarray(centre, dtype=float),
            np.asarray(orientation_xyzw, dtype=float),
            self.model,
            noise,
            visible,
            max(self.config.noise_sigma, 1e-9),
            markers,
            position,
            quaternion,
            pose_covariance,
        ):  # too few markers seen, or on one line: the orientation is not determined
            return _unoriented(markers, visible, centre_est, valid, covariance)
        return TrackerSample(
            markers,
            visible,
            position,
            True,
            pose_covariance[:3, :3].copy(),
            quaternion,
            True,
            pose_covariance,
        )
