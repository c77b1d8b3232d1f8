"""The compiled kernels give what the plain-Python reference code gives.

Kinematics, statics, IK.
"""

import math

import numpy as np
import pytest

from geograsp_core import dynamics, ik_kernels, kinematics
from geograsp_core.arm_model import load_arm_model

ARM = load_arm_model()


def _configurations(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(ARM.lower + 0.05, ARM.upper - 0.05, size=(n, 7))


def test_frames_kernel_equals_the_plain_float_forward_kinematics():
    """Frames kernel equals the plain float forward kinematics.

    Pass: over 300 configurations every DH frame's rotation and origin from the kernel equals the
    plain-float forward kinematics to 1e-12.
    """
    for q in _configurations(300, 1):
        R, o = kinematics.frame_arrays(q, ARM)
        for i, (Rp, op) in enumerate(kinematics.frame_axes(q, ARM)):
            np.testing.assert_allclose(R[i], np.array(Rp), atol=1e-12)
            np.testing.assert_allclose(o[i], np.array(op), atol=1e-12)


@pytest.mark.parametrize("payload", [0.0, 0.3])
def test_gravity_kernel_equals_the_newton_euler_reference(payload):
    """Gravity kernel equals the newton euler reference.

    Pass: over 300 configurations the compiled gravity torques equal the plain-float recursion to
    1e-10 N m, with and without a payload in the hand.
    """
    for q in _configurations(300, 2):
        np.testing.assert_allclose(
            dynamics.gravity_torques(q, ARM, payload_mass=payload),
            dynamics.gravity_torques_reference(q, ARM, payload_mass=payload),
            atol=1e-10,
        )


def test_ik_kernel_equals_the_python_closed_form_on_every_branch():
    """Ik kernel equals the python closed form on every branch.

    Pass: for 200 reachable poses, at the configuration's own elbow angle, every branch's kernel
    solution (or its status: singular, out of limits) matches the Python closed form, to 1e-12 rad.
    """
    checked = 0
    for q in _configurations(200, 3):
        T = kinematics.fk(q, ARM)
        psi = kinematics.arm_angle(q, ARM)
        status, psi_k = ik_kernels.arm_angle(q, ARM.dh_array)
        assert status == ik_kernels.OK and psi_k == pytest.approx(psi, abs=1e-12)
        circles = kinematics._elbow_circles(T, ARM)
        for branch in kinematics.ALL_BRANCHES:
            out = np.empty(7)
            status = ik_kernels.solve(
                T,
                ARM.ik_array,
                psi,
                branch.elbow,
                branch.shoulder,
                branch.wrist,
                ARM.lower,
                ARM.upper,
                out,
            )
            expected = kinematics._branch_ok(
                kinematics._circle_of(circles, branch), psi, branch, ARM
            )
            if expected is None:
                assert status != ik_kernels.OK
            else:
                assert status == ik_kernels.OK
                np.testing.assert_allclose(out, expected, atol=1e-12)
                checked += 1
    assert checked >= 200  # at least the configuration's own branch every time


def test_joint_rates_along_a_translation_match_the_jacobian():
    """Joint rates along a translation match the jacobian.

    Pass: the joint velocity the kernel differentiates out of the closed form (central differences
    over 10 us) moves the flange at the commanded velocity (J qd = v, 1e-6 m/s) while its
    orientation stays still (|w| < 1e-6 rad/s).
    """
    rng = np.random.default_rng(4)
    checked = 0
    for q in _configurations(80, 5):
        J = kinematics.jacobian(q, None, model=ARM)
        if np.linalg.svd(J, compute_uv=False)[-1] < 0.05:
            continue  # near a singularity the differences are not a test
        T = kinematics.fk(q, ARM)
        v = rng.normal(size=3) * 0.2
        try:
            qd, _ = kinematics.joint_rates_along(
                T,
                v,
                np.zeros(3),
                kinematics.arm_angle(q, ARM),
                kinematics.Branch.of(q),
                h=1e-5,
                model=ARM,
            )
        except kinematics.KinematicsError:
            continue  # the motion leaves the workspace within the differences
        twist = J @ qd
        np.testing.assert_allclose(twist[:3], v, atol=1e-6)
        assert np.linalg.norm(twist[3:]) < 1e-6
        checked += 1
    assert checked >= 30


def test_a_malformed_pose_is_refused_with_the_typed_error():
    """A malformed pose is refused with the typed error.

    Pass: a pose with NaN, a non-rotation and a reflection are refused by the kernel's check as
    InvalidInput naming what is wrong.
    """
    T = kinematics.fk(ARM.home, ARM)
    for bad, words in (
        (np.where(np.eye(4) > 0, math.nan, T), "non-finite"),
        (T * 2.0, "rotation"),
        (T @ np.diag([1.0, 1.0, -1.0, 1.0]), "rotation"),
    ):
        with pytest.raises(kinematics.InvalidInput, match=words):
            kinematics.ik_nearest(bad, ARM.home, ARM)


def test_joint_rates_along_a_turning_target_give_its_twist():
    """The joint rates of a turning target give the target's twist.

    Pass: for a grasp point 0.16 m out on the hand moving at v while the hand turns at w, the
    joint velocity from the kernel gives J qd = (v, w) at that point within 1e-6.
    """
    rng = np.random.default_rng(8)
    point = ARM.hand.grasp_point[:3, 3]
    checked = 0
    for q in _configurations(80, 9):
        J = kinematics.jacobian(q, point, model=ARM)
        if np.linalg.svd(J, compute_uv=False)[-1] < 0.05:
            continue
        v, w = rng.normal(size=3) * 0.2, rng.normal(size=3) * 1.0
        try:
            qd, _ = kinematics.joint_rates_along(
                kinematics.fk(q, ARM),
                v,
                np.zeros(3),
                kinematics.arm_angle(q, ARM),
                kinematics.Branch.of(q),
                h=1e-5,
                model=ARM,
                angular_velocity=w,
                point=point,
            )
        except kinematics.KinematicsError:
            continue
        twist = J @ qd
        np.testing.assert_allclose(twist[:3], v, atol=1e-6)
        np.testing.assert_allclose(twist[3:], w, atol=1e-6)
        checked += 1
    assert checked >= 30
