"""Sarcos kinematics: fk-ik round trips, elbow angle, limits, continuity, Jacobians."""

from __future__ import annotations

import math

import numpy as np
import pytest

from geograsp_core import kinematics as k
from geograsp_core.arm_model import load_arm_model
from geograsp_core.transforms import make_transform, rot_x, rot_z

ARM = load_arm_model()
RNG = np.random.default_rng(1234)
CONFIGS = [RNG.uniform(ARM.lower + 0.02, ARM.upper - 0.02) for _ in range(300)]


def _pose_error(A, B) -> float:
    return float(max(np.max(np.abs(A[:3, 3] - B[:3, 3])), np.max(np.abs(A[:3, :3] - B[:3, :3]))))


def test_fk_matches_the_dh_product_of_the_thesis():
    """Pass: fk equals A_1 ...

    A_7 built from the DH table (3.1-3.3) term by term, and q = 0 points straight up.
    """
    from geograsp_core.transforms import dh_transform

    for q in CONFIGS[:20]:
        T = np.eye(4)
        for i in range(7):
            T = T @ dh_transform(q[i], ARM.d[i], ARM.a[i], ARM.alpha[i])
        assert _pose_error(T, k.fk(q, model=ARM)) < 1e-12
    up = k.fk(np.zeros(7), model=ARM)
    assert np.allclose(up[:3, 3], [0, 0, ARM.d[0] + ARM.d[2] + ARM.d[4]])


def test_round_trip_fk_ik_fk():
    """Round trip fk ik fk.

    Pass: for 300 random in-limit q, ik(fk(q), arm_angle(q)) contains q, and every returned
    solution reproduces the pose to 1e-10 and has the requested elbow angle to 1e-9.
    """
    for q in CONFIGS:
        T = k.fk(q, model=ARM)
        psi = k.arm_angle(q, model=ARM)
        solutions = k.ik(T, psi, model=ARM)
        assert solutions, "no in-limit solution for a pose made from an in-limit configuration"
        assert min(np.max(np.abs(s - q)) for s in solutions) < 1e-8
        for s in solutions:
            assert _pose_error(k.fk(s, model=ARM), T) < 1e-10
            assert abs(k._wrap(k.arm_angle(s, model=ARM) - psi)) < 1e-9
            assert ARM.within_limits(s, margin=-1e-12)


def test_all_branches_without_limits():
    """All branches without limits.

    Pass: without limits, a generic pose has 8 solutions with distinct sign patterns of theta_2,
    theta_4, theta_6.
    """
    T = k.fk(CONFIGS[0], model=ARM)
    sols = k.ik(T, 0.4, within_limits=False, model=ARM)
    assert len(sols) == 8
    assert len({k.Branch.of(s) for s in sols}) == 8
    for s in sols:
        assert _pose_error(k.fk(s, model=ARM), T) < 1e-10


def test_psi_zero_is_theta3_zero_with_the_elbow_up():
    """Psi zero is theta3 zero with the elbow up.

    Pass: psi = 0 and psi = pi give theta_3 = 0 (mod pi); at psi = 0 the elbow is above the
    shoulder-wrist line.
    """
    for q in CONFIGS[:50]:
        T = k.fk(q, model=ARM)
        for psi in (0.0, math.pi):
            for s in k.ik(T, psi, within_limits=False, model=ARM):
                assert abs(math.sin(s[2])) < 1e-9
                shoulder, elbow, wrist = k.arm_points(s, model=ARM)
                n = (wrist - shoulder) / np.linalg.norm(wrist - shoulder)
                off_line = (elbow - shoulder) - ((elbow - shoulder) @ n) * n
                up = np.array([0, 0, 1.0]) - n[2] * n
                assert (off_line @ up > 0) == (psi == 0.0)


def test_elbows_at_different_psi_are_rotations_about_the_shoulder_wrist_line():
    """Elbows at different psi are rotations about the shoulder wrist line.

    Pass: elbow(psi2) = Rot(n, psi2 - psi1) elbow(psi1) about the shoulder, right-handed about n.
    """
    T = k.fk(CONFIGS[3], model=ARM)
    s1 = k.ik(T, 0.3, within_limits=False, model=ARM)[0]
    s2 = k.ik(T, 1.1, within_limits=False, model=ARM)[0]
    shoulder, e1, wrist = k.arm_points(s1, model=ARM)
    _, e2, _ = k.arm_points(s2, model=ARM)
    n = (wrist - shoulder) / np.linalg.norm(wrist - shoulder)
    angle = 0.8
    K = np.array([[0, -n[2], n[1]], [n[2], 0, -n[0]], [-n[1], n[0], 0]])
    R = np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K
    assert np.allclose(R @ (e1 - shoulder), e2 - shoulder, atol=1e-10)


def test_vertical_shoulder_wrist_line_is_a_typed_singularity():
    """Vertical shoulder wrist line is a typed singularity.

    Pass: psi of a configuration with the wrist straight above the shoulder raises
    SingularConfiguration.
    """
    T = make_transform(np.eye(3), [0.0, 0.0, ARM.d[0] + 0.5])
    with pytest.raises(k.SingularConfiguration, match="vertical"):
        k.ik(T, 0.0, model=ARM)


def test_out_of_reach_is_a_typed_error():
    with pytest.raises(k.UnreachablePose, match="reachable range"):
        k.ik(make_transform(np.eye(3), [2.0, 0.0, 0.5]), 0.0, model=ARM)
    with pytest.raises(k.InvalidInput):
        k.ik(np.full((4, 4), np.nan), 0.0, model=ARM)


def test_feasible_psi_intervals_are_exact():
    """Feasible psi intervals are exact.

    Pass: inside each reported interval the solution is in limits; just outside an end point it is
    not (checked at 1e-6 rad beyond each end that is not the full circle).
    """
    for q in CONFIGS[:40]:
        T = k.fk(q, model=ARM)
        circles = k._elbow_circles(T, ARM)
        for branch, intervals in k.feasible_psi_intervals(T, model=ARM).items():
            c = k._circle_of(circles, branch)
            for lo, hi in intervals:
                for psi in np.linspace(lo + 1e-7, hi - 1e-7, 9):
                    assert k._branch_ok(c, k._wrap(psi), branch, ARM) is not None
                if hi - lo < 2 * math.pi - 1e-9:
                    assert k._branch_ok(c, k._wrap(lo - 1e-6), branch, ARM) is None
                    assert k._branch_ok(c, k._wrap(hi + 1e-6), branch, ARM) is None
        ref = k.Branch.of(q)
        psi = k.arm_angle(q, model=ARM)
        assert any(
            lo - 1e-9 <= psi + s <= hi + 1e-9
            for lo, hi in k.feasible_psi_intervals(T, model=ARM)[ref]
            for s in (-2 * math.pi, 0, 2 * math.pi)
        )


def test_ik_nearest_along_a_continuous_path_never_jumps():
    """Ik nearest along a continuous path never jumps.

    Pass: following a 1 mm / 0.5 deg step path, consecutive ik_nearest solutions differ by < 0.05
    rad and no branch change is reported.
    """
    q = ARM.home.copy()
    T0 = k.fk(q, model=ARM)
    for step in range(200):
        s = step / 200.0
        T = T0 @ make_transform(rot_z(0.3 * s) @ rot_x(0.2 * s), [0.0, 0.1 * s, 0.05 * s])
        result = k.ik_nearest(T, q, model=ARM)
        assert not result.branch_changed
        assert np.max(np.abs(result.q - q)) < 0.05
        assert _pose_error(k.fk(result.q, model=ARM), T) < 1e-10
        q = result.q


def test_ik_nearest_clamps_psi_into_the_limits():
    """Ik nearest clamps psi into the limits.

    Pass: a reference whose elbow angle is infeasible for the target gets an in-limit solution at
    the boundary of the feasible psi set, reaching the pose.
    """
    q = CONFIGS[7]
    T = k.fk(q, model=ARM)
    intervals = k.feasible_psi_intervals(T, model=ARM)[k.Branch.of(q)]
    lo, hi = intervals[0]
    if hi - lo > 2 * math.pi - 1e-6:
        pytest.skip("this pose is feasible for every psi")
    ref = k.ik(T, k._wrap(hi + 0.3), within_limits=False, model=ARM)
    ref = [r for r in ref if k.Branch.of(r) == k.Branch.of(q)][0]
    result = k.ik_nearest(T, ref, model=ARM)
    assert ARM.within_limits(result.q, margin=-1e-12)
    assert _pose_error(k.fk(result.q, model=ARM), T) < 1e-10


def test_jacobian_matches_finite_differences():
    """Jacobian matches finite differences.

    Pass: J(q) dq equals the finite-difference pose change (linear and angular) to 1e-6, for a tool
    point.
    """
    point = ARM.hand.grasp_point[:3, 3]
    for q in CONFIGS[:20]:
        J = k.jacobian(q, point, model=ARM)
        h = 1e-6
        for i in range(7):
            dq = np.zeros(7)
            dq[i] = h
            Tp, Tm = k.fk(q + dq, model=ARM), k.fk(q - dq, model=ARM)
            pp = (Tp @ np.append(point, 1))[:3]
            pm = (Tm @ np.append(point, 1))[:3]
            assert np.allclose((pp - pm) / (2 * h), J[:3, i], atol=1e-6)
            dR = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ k.fk(q, model=ARM)[:3, :3].T
            w = np.array([dR[2, 1], dR[0, 2], dR[1, 0]])
            assert np.allclose(w, J[3:, i], atol=1e-6)


def test_jacobian_derivative_matches_finite_differences():
    for q in CONFIGS[:10]:
        qd = RNG.normal(size=7)
        h = 1e-6
        numeric = (k.jacobian(q + h * qd, model=ARM) - k.jacobian(q - h * qd, model=ARM)) / (2 * h)
        assert np.allclose(k.jacobian_derivative(q, qd, model=ARM), numeric, atol=1e-6)


def test_joint_rates_realise_the_twist_and_hold_psi():
    """Pass: J qd = twist and dpsi/dq .

    qd = 0; qdd realises the twist derivative (checked by finite differences).
    """
    q = ARM.home
    twist = np.array([0.1, -0.05, 0.2, 0.0, 0.1, -0.2])
    twist_dot = np.array([0.5, 0.0, -0.3, 0.1, 0.0, 0.0])
    qd, qdd = k.joint_rates(q, twist, twist_dot, model=ARM)
    assert np.allclose(k.jacobian(q, model=ARM) @ qd, twist, atol=1e-9)
    assert abs(k.arm_angle_gradient(q, model=ARM) @ qd) < 1e-7
    acc = k.jacobian(q, model=ARM) @ qdd + k.jacobian_derivative(q, qd, model=ARM) @ qd
    assert np.allclose(acc, twist_dot, atol=1e-5)


def test_ik_nearest_says_so_when_the_limits_force_a_branch_change():
    """Ik nearest says so when the limits force a branch change.

    Pass: for a reference on a branch the joint limits exclude for the target (no feasible psi at
    all), ik_nearest returns an in-limit solution on another branch that reaches the pose, with
    branch_changed set and a reason naming both branches.
    """
    found = 0
    for q in CONFIGS:
        T = k.fk(q, model=ARM)
        intervals = k.feasible_psi_intervals(T, model=ARM)
        flipped = q.copy()
        flipped[3] = -q[3]  # same shoulder and wrist signs, other elbow sign
        ref_branch = k.Branch.of(flipped)
        if intervals[ref_branch]:
            continue
        result = k.ik_nearest(T, flipped, model=ARM)
        assert result.branch_changed
        assert result.branch != ref_branch
        assert str(ref_branch) in result.reason and str(result.branch) in result.reason
        assert ARM.within_limits(result.q, margin=-1e-12)
        assert _pose_error(k.fk(result.q, model=ARM), T) < 1e-10
        found += 1
    assert (
        found >= 5
    ), "too few poses whose flipped elbow branch is infeasible to test the branch change"


def test_tool_helpers_turn_a_grasp_point_target_into_a_frame_7_target():
    """Tool helpers turn a grasp point target into a frame 7 target.

    Pass: flange_target(tool_pose(q, tool), tool) is fk(q), and IK on the flange target reaches the
    grasp-point target.
    """
    tool = ARM.hand.grasp_point
    for q in CONFIGS[:20]:
        grasp_target = k.tool_pose(q, tool, model=ARM)
        assert np.allclose(grasp_target, k.fk(q, model=ARM) @ tool, atol=1e-14)
        flange = k.flange_target(grasp_target, tool)
        assert _pose_error(flange, k.fk(q, model=ARM)) < 1e-12
        result = k.ik_nearest(flange, q, model=ARM)
        assert _pose_error(k.tool_pose(result.q, tool, model=ARM), grasp_target) < 1e-10


@pytest.mark.parametrize("refine_iterations", [0, 2])
def test_the_compiled_nearest_search_gives_the_plain_python_search(refine_iterations):
    """The compiled nearest-solution search gives the plain Python search.

    Pass: for 300 poses, from the home pose (mostly an infeasible branch or elbow angle: the branch
    search) and from a configuration near the pose's own (the fast path), ik_nearest returns the
    branch, psi, joints and reason of ik_nearest_reference to 1e-12; an unreachable pose raises
    UnreachablePose, a NaN pose or an infinite reference InvalidInput.
    """
    rng = np.random.default_rng(7)
    for q in CONFIGS:
        T = k.fk(q, model=ARM)
        for ref in (ARM.home, q + rng.uniform(-0.05, 0.05, 7)):
            got = k.ik_nearest(T, ref, model=ARM, refine_iterations=refine_iterations)
            want = k.ik_nearest_reference(T, ref, model=ARM, refine_iterations=refine_iterations)
            assert got.branch == want.branch and got.branch_changed == want.branch_changed
            assert got.psi == pytest.approx(want.psi, abs=1e-12)
            assert np.allclose(got.q, want.q, atol=1e-12)
            assert got.reason == want.reason
    with pytest.raises(k.UnreachablePose):
        k.ik_nearest(make_transform(np.eye(3), [2.0, 0.0, 0.5]), ARM.home, model=ARM)
    with pytest.raises(k.InvalidInput):
        k.ik_nearest(np.full((4, 4), np.nan), ARM.home, model=ARM)
    with pytest.raises(k.InvalidInput):
        k.ik_nearest(k.fk(ARM.home, model=ARM), np.full(7, np.inf), model=ARM)
