"""The transform tree /tf carries.

The URDF's joints, composed, place every link where PyBullet has it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from geograsp_core.arm_model import load_arm_model
from geograsp_core.scenario import load_scenario
from sarcos_sim.cell import SarcosCell
from sarcos_sim.transform_tree import UrdfTreeError, compose, joint_transform, parse_tree
from sarcos_sim.urdf import build_urdf

SCENARIO = Path(__file__).resolve().parents[3] / "config" / "scenarios" / "parabola.yaml"
ARM = load_arm_model()


def test_composed_joint_transforms_equal_pybullets_link_frames():
    """Composed joint transforms equal pybullets link frames.

    Pass: over 50 random arm and finger configurations, every link's pose composed from base_link
    with joint_transform (double precision) equals PyBullet's link frame within 1e-6 m and 1e-6
    (rotation entries), and the tree reaches every link of the URDF.
    """
    scenario = load_scenario(SCENARIO)
    cell = SarcosCell(ARM, scenario.object, scenario.motion)
    rng = np.random.default_rng(3)
    worst = 0.0
    try:
        for _ in range(50):
            q = rng.uniform(ARM.lower, ARM.upper)
            fingers = rng.uniform(0.0, ARM.hand.finger_close_angle, 3)
            cell.place_joints(q, fingers)
            positions = cell.joint_positions()
            transforms = {
                j.child: joint_transform(j, positions.get(j.name, 0.0)) for j in cell.tree
            }
            poses = compose([(j.parent, j.child) for j in cell.tree], transforms, cell.base_link)
            frames = cell.link_frames()
            assert set(frames) == set(poses)
            for link, T in frames.items():
                worst = max(worst, float(np.max(np.abs(poses[link] - T))))
    finally:
        cell.close()
    assert worst <= 1e-6, worst


def test_the_urdf_tree_is_one_tree_from_base_link():
    """The urdf tree is one tree from base link.

    Pass: every joint's parent is base_link or another joint's child, and no link has two parents.
    """
    tree = parse_tree(build_urdf(ARM))
    children = [j.child for j in tree]
    assert len(children) == len(set(children))
    assert all(j.parent == "base_link" or j.parent in children for j in tree)


@pytest.mark.parametrize(
    "urdf, words",
    [
        ("<robot", "not an XML document"),
        (
            (
                '<robot><joint name="j" type="floating"><parent link="a"/><child'
                ' link="b"/></joint></robot>'
            ),
            "floating",
        ),
        (
            '<robot><joint name="j" type="revolute"><child link="b"/></joint></robot>',
            "parent and a child",
        ),
        (
            (
                '<robot><joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis'
                ' xyz="0 0 0"/></joint></robot>'
            ),
            "zero axis",
        ),
        (
            (
                '<robot><joint name="j" type="fixed"><parent link="a"/><child link="b"/><origin'
                ' xyz="1 nan 0"/></joint></robot>'
            ),
            "finite",
        ),
    ],
)
def test_a_malformed_urdf_names_the_joint_and_the_fault(urdf, words):
    """A malformed urdf names the joint and the fault.

    Pass: parse_tree raises UrdfTreeError saying what is wrong (not a crash, not a silent default).
    """
    with pytest.raises(UrdfTreeError, match=words):
        parse_tree(urdf)
