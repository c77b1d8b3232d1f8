"""Input checks of the controller: each kind of garbage is refused with its reason and counted."""

import math

import numpy as np
import pytest

from geograsp_core.input_validation import OPTOTRAK_MISSING, InputValidator

NAMES = [f"j{i}" for i in range(7)]
GOOD_COV = np.eye(3).ravel() * 1e-8


@pytest.mark.parametrize(
    "stamp, position, cov, now, reason",
    [
        (1.0, (OPTOTRAK_MISSING,) * 3, GOOD_COV, 1.0, "pose: missing-marker value"),
        (1.0, (math.nan, 0, 0), GOOD_COV, 1.0, "pose: NaN or inf position"),
        (1.0, (0, -math.inf, 0), GOOD_COV, 1.0, "pose: NaN or inf position"),
        (1.0, (50.0, 0, 0), GOOD_COV, 1.0, "pose: position out of range"),
        (1.0, (0.5, 0, 0), [math.nan] * 9, 1.0, "pose: covariance not finite"),
        (
            1.0,
            (0.5, 0, 0),
            -GOOD_COV,
            1.0,
            "pose: covariance not symmetric positive semi-definite",
        ),
        (1.0, (0.5, 0, 0), GOOD_COV, 2.0, "pose: stale stamp"),
        (3.0, (0.5, 0, 0), GOOD_COV, 2.0, "pose: stamp in the future"),
        (math.nan, (0.5, 0, 0), GOOD_COV, 2.0, "pose: stamp not finite"),
    ],
)
def test_bad_pose_samples_are_refused_with_their_reason(stamp, position, cov, now, reason):
    v = InputValidator()
    assert v.pose_sample(stamp, position, cov, now) == reason
    assert v.rejected[reason] == 1 and v.total_rejected == 1


def test_good_inputs_pass_and_other_kinds_are_checked():
    v = InputValidator()
    assert v.pose_sample(1.0, (0.5, 0.1, 0.3), GOOD_COV, 1.01) is None
    assert v.pose_sample(1.0, (0.5, 0.1, 0.3), None, None) is None
    assert v.quaternion((0, 0, 0, 1)) is None
    assert v.quaternion((0, 0, 0, 2)) == "orientation: quaternion not unit"
    assert v.quaternion((0, 0, math.nan, 1)) == "orientation: NaN or inf"
    assert v.ir_sample([0.1, 2.0, 4.9]) is None
    assert v.ir_sample([0.1, math.nan]) == "ir: NaN or inf voltage"
    assert v.ir_sample([-0.5]) == "ir: voltage outside the electrical range"
    assert v.ir_sample([]) == "ir: no voltages"
    checked = v.joint_state(NAMES[::-1] + ["finger"], list(range(8)), [], NAMES)
    assert (
        checked.accepted
        and list(checked.position) == [6, 5, 4, 3, 2, 1, 0]
        and not checked.velocity.any()
    )
    assert (
        v.joint_state(NAMES, [0.0] * 6, [], NAMES).reason
        == "joint_state: array lengths do not match the names"
    )
    assert (
        v.joint_state(NAMES[:6] + ["x"], [0.0] * 7, [], NAMES).reason
        == "joint_state: names do not cover the arm's joints"
    )
    refused = v.joint_state(NAMES, [0.0] * 6 + [math.inf], [], NAMES)
    assert (
        not refused.accepted
        and refused.reason == "joint_state: NaN or inf"
        and refused.position is None
    )
    assert v.total_rejected == 8


def test_a_sample_orientation_is_checked_before_the_rotation_filter_sees_it():
    """A sample's orientation is checked before the rotation filter sees it.

    Pass: a unit quaternion with a finite symmetric positive semi-definite rotation block passes;
    a non-unit or NaN quaternion, a NaN covariance, an asymmetric block and a negative-definite one
    are refused with their reasons and counted.
    """
    v = InputValidator()
    cov = np.diag([1e-8] * 3 + [1e-5] * 3)
    assert v.pose_orientation((0.0, 0.0, 0.0, 1.0), cov.ravel()) is None
    bad = cov.copy()
    bad[3, 4] = 1e-6
    negative = cov.copy()
    negative[5, 5] = -1e-5
    cases = [
        ((0.0, 0.0, 0.0, 2.0), cov, "quaternion not unit"),
        ((math.nan, 0.0, 0.0, 1.0), cov, "NaN"),
        ((0.0, 0.0, 0.0, 1.0), np.full((6, 6), math.nan), "covariance not finite"),
        ((0.0, 0.0, 0.0, 1.0), bad, "not symmetric positive semi-definite"),
        ((0.0, 0.0, 0.0, 1.0), negative, "not symmetric positive semi-definite"),
    ]
    for quaternion, covariance, reason in cases:
        assert reason in v.pose_orientation(quaternion, covariance.ravel())
    assert v.total_rejected == len(cases)
