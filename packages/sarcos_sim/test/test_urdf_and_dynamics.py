"""The generated URDF in PyBullet agrees with the DH kinematics and gravity model."""

from __future__ import annotations

import numpy as np
import pybullet
import pytest

from geograsp_core import kinematics as k
from geograsp_core.arm_model import load_arm_model
from geograsp_core.dynamics import gravity_regressor, gravity_torques, mass_parameter_vector
from sarcos_sim.urdf import build_urdf, write_urdf

ARM = load_arm_model()
# PyBullet's pip build reports link frames in single precision (a 0.1 m offset comes back as
# 0.10000000149); 1e-6 m / 1e-6 is the float32 resolution at the arm's 0.83 m scale.
PYBULLET_FLOAT32_TOLERANCE = 1e-6


@pytest.fixture(scope="module")
def robot(tmp_path_factory):
    client = pybullet.connect(pybullet.DIRECT)
    pybullet.setGravity(0, 0, -9.81, physicsClientId=client)
    path = write_urdf(tmp_path_factory.mktemp("urdf") / "sarcos.urdf", model=ARM)
    body = pybullet.loadURDF(
        str(path),
        useFixedBase=True,
        flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
        physicsClientId=client,
    )
    joints = {
        pybullet.getJointInfo(body, j, physicsClientId=client)[1].decode(): j
        for j in range(pybullet.getNumJoints(body, physicsClientId=client))
    }
    links = {
        pybullet.getJointInfo(body, j, physicsClientId=client)[12].decode(): j
        for j in range(pybullet.getNumJoints(body, physicsClientId=client))
    }
    yield client, body, joints, links
    pybullet.disconnect(client)


def _set(robot, q):
    client, body, joints, _ = robot
    for name, value in zip(ARM.joint_names, q):
        pybullet.resetJointState(body, joints[name], float(value), physicsClientId=client)


def _link_pose(robot, link) -> np.ndarray:
    client, body, _, links = robot
    s = pybullet.getLinkState(
        body, links[link], computeForwardKinematics=True, physicsClientId=client
    )
    T = np.eye(4)
    T[:3, :3] = np.array(pybullet.getMatrixFromQuaternion(s[5])).reshape(3, 3)
    T[:3, 3] = s[4]
    return T


def test_urdf_is_generated_from_the_config():
    """Urdf is generated from the config.

    Pass: the URDF's joint limits are the config's (one source of truth), and the hand frames
    exist.
    """
    text = build_urdf(ARM)
    for i, name in enumerate(ARM.joint_names):
        assert f'<joint name="{name}" type="revolute">' in text
        assert f'lower="{ARM.lower[i]:.12g}" upper="{ARM.upper[i]:.12g}"' in text
    for frame in ("palm", "grasp_point", "finger1_pad_ir", "finger2_pad_ir", "finger3_pad_ir"):
        assert f'<link name="{frame}">' in text


def test_pybullet_link_frames_equal_the_dh_forward_kinematics(robot):
    """Pybullet link frames equal the dh forward kinematics.

    Pass: over 200 random configurations, PyBullet's dh_frame_1..7 and hand frames equal our fk
    to PyBullet's single-precision resolution (1e-6).
    """
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(200):
        q = rng.uniform(ARM.lower, ARM.upper)
        _set(robot, q)
        frames = k.frames(q, ARM)
        for i in range(1, 8):
            T = _link_pose(robot, f"dh_frame_{i}")
            worst = max(worst, np.max(np.abs(T - frames[i])))
        grasp = _link_pose(robot, "grasp_point")
        worst = max(worst, np.max(np.abs(grasp - frames[7] @ ARM.hand.grasp_point)))
        for sensor in ARM.hand.ir_sensors:
            T = _link_pose(robot, f"{sensor.sensor_id}_ir")
            worst = max(worst, np.max(np.abs(T - frames[7] @ sensor.transform)))
    assert worst < PYBULLET_FLOAT32_TOLERANCE, worst


def test_gravity_model_matches_pybullet_inverse_dynamics(robot):
    """Gravity model matches pybullet inverse dynamics.

    Pass: our static Newton-Euler gravity torques equal PyBullet's inverse dynamics at rest within
    0.01 N m (the URDF's massless frame links carry 0.1 g each), over 50 configurations.
    """
    client, body, joints, _ = robot
    movable = [
        j
        for j in range(pybullet.getNumJoints(body, physicsClientId=client))
        if pybullet.getJointInfo(body, j, physicsClientId=client)[2] != pybullet.JOINT_FIXED
    ]
    arm_idx = [joints[n] for n in ARM.joint_names]
    rng = np.random.default_rng(3)
    for _ in range(50):
        q = rng.uniform(ARM.lower, ARM.upper)
        _set(robot, q)
        full = [float(q[arm_idx.index(j)]) if j in arm_idx else 0.0 for j in movable]
        tau = pybullet.calculateInverseDynamics(
            body, full, [0.0] * len(movable), [0.0] * len(movable), physicsClientId=client
        )
        ours = gravity_torques(q, model=ARM)
        theirs = np.array([tau[movable.index(j)] for j in arm_idx])
        assert np.max(np.abs(ours - theirs)) < 0.01


def test_gravity_is_linear_in_the_mass_parameters():
    """Pass: tau = K(q) Phi (thesis 3.72) reproduces gravity_torques to 1e-12."""
    rng = np.random.default_rng(5)
    for _ in range(20):
        q = rng.uniform(ARM.lower, ARM.upper)
        assert np.allclose(
            gravity_regressor(q, model=ARM) @ mass_parameter_vector(model=ARM),
            gravity_torques(q, model=ARM),
            atol=1e-12,
        )
