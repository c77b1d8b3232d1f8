"""The OPTOTRAK model: marker geometry, noise, ball-centre estimate and occlusion by the arm."""

from __future__ import annotations

import numpy as np
import pytest

from geograsp_core import kinematics as k
from geograsp_core.arm_model import load_arm_model
from optotrak_bridge.arm_geometry import (
    arm_capsules,
    blocked_sight_lines,
    hand_segments,
    segment_distances,
)
from optotrak_bridge.tracker_model import OptotrakModel, TrackerConfig

ARM = load_arm_model()
IDENTITY = (0.0, 0.0, 0.0, 1.0)


def test_centre_from_two_visible_markers_within_noise():
    """Centre from two visible markers within noise.

    Pass: with 0.1 mm marker noise, the ball centre estimate is within 2 mm over 1000 samples (the
    stick lever amplifies the noise to 0.29 mm per axis) and its scatter matches the reported
    covariance (anisotropic: along and across the stick) to 20 %.
    """
    model = OptotrakModel(TrackerConfig(occlusion=False), ARM, np.random.default_rng(0))
    centre = np.array([0.5, 0.1, 0.6])
    estimates = np.array([model.sample(centre, IDENTITY, None).centre for _ in range(1000)])
    assert np.max(np.linalg.norm(estimates - centre, axis=1)) < 2e-3
    empirical = np.cov(estimates.T)
    reported = model.sample(centre, IDENTITY, None).covariance
    assert np.allclose(np.diag(empirical), np.diag(reported), rtol=0.2)
    assert np.max(np.abs(empirical - reported)) < 0.1 * np.max(np.diag(reported))


def test_marker_blocked_by_the_arm_is_flagged_never_zero():
    """Marker blocked by the arm is flagged never zero.

    Pass (constructed case): a marker placed just behind the forearm, on the line to every
    receiver, is invisible: its position is NaN (never 0 or invented), and the sample is invalid.
    """
    q = ARM.home
    shoulder, elbow, wrist = k.arm_points(q, model=ARM)
    config = TrackerConfig(occlusion=True, marker_distances=(0.15, 0.25))
    model = OptotrakModel(config, ARM, np.random.default_rng(1))
    mid_forearm = 0.5 * (elbow + wrist)
    # put the object so that the near marker sits on the far side of the forearm from the camera
    # bar
    bar_centre = np.mean(np.array(config.receivers), axis=0)
    direction = (mid_forearm - bar_centre) / np.linalg.norm(mid_forearm - bar_centre)
    marker = mid_forearm + 0.08 * direction
    centre = marker - np.array([0.0, 0.0, config.marker_distances[0]])
    sample = model.sample(centre, IDENTITY, q)
    assert not sample.visible[0]
    assert np.all(np.isnan(sample.positions[0]))
    assert not sample.valid and np.all(np.isnan(sample.centre))


def test_marker_in_free_space_is_visible():
    model = OptotrakModel(TrackerConfig(occlusion=True), ARM, np.random.default_rng(2))
    sample = model.sample(np.array([0.9, -0.5, 1.2]), IDENTITY, ARM.home)
    assert sample.visible.all() and sample.valid


def test_segment_distances_match_dense_sampling():
    rng = np.random.default_rng(3)
    for _ in range(100):
        P, Q = rng.normal(size=(2, 3)), rng.normal(size=(2, 3))
        d = segment_distances(P[:1], P[1:], Q[:1], Q[1:])[0, 0]
        s = np.linspace(0, 1, 600)
        A = P[0] + np.outer(s, P[1] - P[0])
        B = Q[0] + np.outer(s, Q[1] - Q[0])
        brute = np.min(np.linalg.norm(A[:, None] - B[None], axis=-1))
        assert d <= brute + 1e-12 and brute - d < 5e-3


def test_capsules_cover_the_arm():
    caps = arm_capsules(ARM.home, ARM)
    shoulder, elbow, wrist = k.arm_points(ARM.home, model=ARM)
    assert (
        np.allclose(caps[1][0], shoulder)
        and np.allclose(caps[1][1], elbow)
        and np.allclose(caps[2][1], wrist)
    )
    assert blocked_sight_lines(
        np.array([elbow + [0, 0, 0.3]]), np.array([elbow - [0, 0, 0.3]]), caps
    )[0]


def test_invalid_marker_configuration_is_refused():
    with pytest.raises(ValueError, match="two markers"):
        OptotrakModel(TrackerConfig(marker_distances=(0.2,)), ARM, np.random.default_rng(0))


def test_the_line_of_sight_kernel_equals_the_vectorised_reference():
    """The line of sight kernel equals the vectorised reference.

    Pass: for 300 random arm poses and marker positions around the arm, the compiled sight-line
    test hides exactly the markers the vectorised numpy reference hides, the compiled capsules are
    arm_capsules' to 1e-12 m, and the compiled test that builds them itself hides the same markers.
    """
    from optotrak_bridge import tracker_kernels

    rng = np.random.default_rng(7)
    receivers = np.array(TrackerConfig().receivers)
    hidden_seen = 0
    for _ in range(300):
        q = rng.uniform(ARM.lower, ARM.upper)
        caps = arm_capsules(q, ARM)
        points = rng.uniform([0.0, -0.6, 0.0], [1.0, 0.6, 1.2], size=(8, 3))
        out = np.empty(8, dtype=np.bool_)
        tracker_kernels.blocked(
            points,
            receivers,
            np.array([c[0] for c in caps]),
            np.array([c[1] for c in caps]),
            np.array([c[2] for c in caps]),
            out,
        )
        expected = blocked_sight_lines(points, receivers, caps)
        assert list(out) == list(expected)
        segments, radii = hand_segments(ARM)
        starts, ends = np.empty((len(caps), 3)), np.empty((len(caps), 3))
        tracker_kernels.capsules(q, ARM.dh_array, radii, segments, starts, ends)
        for index, (start, end, radius) in enumerate(caps):
            assert np.allclose(starts[index], start, atol=1e-12)
            assert np.allclose(ends[index], end, atol=1e-12)
            assert radii[index] == pytest.approx(radius)
        tracker_kernels.hidden(points, receivers, q, ARM.dh_array, segments, radii, out)
        assert list(out) == list(expected)
        hidden_seen += int(expected.sum())
    assert hidden_seen > 20  # the poses do hide some markers


BODY = ((0.04, 0.0, 0.02), (0.0, 0.03, -0.03))  # a box's markers besides the stick's, object frame


def test_a_rigid_body_is_seen_with_its_orientation_and_a_consistent_covariance():
    """A rigid body is seen with its orientation and a consistent covariance.

    Pass: a body with two markers besides the stick's, in 300 random orientations with 0.1 mm
    noise, is reported with orientation_valid, its rotation within 1 deg and centre within 1 mm of
    the truth, and the errors' mean NEES under the reported 6x6 covariance is 6 within 15 %; with
    only the stick's two markers visible the orientation is not determined (not guessed) while the
    centre still is; a ball without body markers is sampled exactly as before (same noise draws).
    """
    from scipy.spatial.transform import Rotation

    from geograsp_core.rotations import log
    from geograsp_core.transforms import quaternion_to_matrix

    rng = np.random.default_rng(3)
    model = OptotrakModel(
        TrackerConfig(occlusion=False, body_markers=BODY), ARM, np.random.default_rng(0)
    )
    centre = np.array([0.5, 0.1, 0.6])
    nees = []
    for _ in range(300):
        R = Rotation.random(random_state=rng)
        s = model.sample(centre, R.as_quat(), None, rng=rng)
        assert s.valid and s.orientation_valid and s.positions.shape == (4, 3)
        e = np.concatenate(
            [s.centre - centre, log(quaternion_to_matrix(*s.orientation) @ R.as_matrix().T)]
        )
        assert np.linalg.norm(e[:3]) < 1e-3 and np.linalg.norm(e[3:]) < np.radians(1.0)
        nees.append(e @ np.linalg.solve(s.pose_covariance, e))
    assert abs(np.mean(nees) - 6.0) < 0.9, np.mean(nees)
    stick_only = model.sample(centre, IDENTITY, None, visible=np.array([True, True, False, False]))
    assert stick_only.valid and not stick_only.orientation_valid
    assert np.all(np.isnan(stick_only.pose_covariance))
    ball = OptotrakModel(TrackerConfig(occlusion=False), ARM, np.random.default_rng(0))
    a = ball.sample(centre, IDENTITY, None, rng=np.random.default_rng(7))
    b = model.sample(centre, IDENTITY, None, rng=np.random.default_rng(7),
                     visible=np.array([True, True, False, False]))  # fmt: skip
    assert np.array_equal(a.centre, b.centre) and not a.orientation_valid


def test_the_compiled_body_sample_gives_the_numpy_markers_and_fit():
    """The compiled body sample gives the numpy markers and fit.

    Pass: for 200 random body orientations, noise draws and visibility masks, the markers, the
    fitted pose (position, quaternion) and its 6x6 covariance of OptotrakModel.sample equal those
    of the numpy composition (markers R m + c + noise, fit_pose_reference, matrix_to_quaternion) to
    1e-12 (covariance 1e-9 relative), and it refuses the same masks.
    """
    from scipy.spatial.transform import Rotation

    from geograsp_core.rigid_body import PoseNotDetermined, fit_pose_reference
    from geograsp_core.transforms import matrix_to_quaternion, quaternion_to_matrix

    model = OptotrakModel(
        TrackerConfig(occlusion=False, body_markers=BODY), ARM, np.random.default_rng(0)
    )
    rng = np.random.default_rng(9)
    fitted = 0
    for _ in range(200):
        quat = Rotation.random(random_state=rng).as_quat()
        visible = rng.random(4) > 0.2
        centre = rng.uniform(0.3, 0.7, 3)
        seed = int(rng.integers(1 << 30))
        sample = model.sample(centre, quat, None, visible, rng=np.random.default_rng(seed))
        noise = np.random.default_rng(seed).normal(0.0, 1e-4, size=(4, 3))
        markers = centre + model.model @ quaternion_to_matrix(*quat).T + noise
        markers[~visible] = np.nan
        assert np.allclose(sample.positions, markers, atol=1e-12, equal_nan=True)
        try:
            fit = fit_pose_reference(model.model, markers, 1e-4)
        except PoseNotDetermined:
            assert not sample.orientation_valid
            continue
        assert sample.orientation_valid
        assert np.allclose(sample.centre, fit.position, atol=1e-12)
        assert np.allclose(sample.orientation, matrix_to_quaternion(fit.rotation), atol=1e-12)
        assert np.allclose(sample.pose_covariance, fit.covariance, rtol=1e-9, atol=1e-20)
        fitted += 1
    assert fitted > 100
