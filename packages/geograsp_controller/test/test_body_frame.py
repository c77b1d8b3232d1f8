"""The grasped body's grasp point and frame on their own, without a task or an estimator."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from geograsp_controller.body_frame import BodyFrame, contact_time
from geograsp_controller.geometric import KinematicState
from geograsp_controller.grasp_task import TaskConfig
from geograsp_core import rotations
from geograsp_core.surfaces import PlaneSurface

SURFACE = PlaneSurface(normal=np.array([0.0, 0.0, 1.0]), offset=0.30)
OFFSET = np.array([0.0, 0.05, 0.0])  # m: the grasp point off the centre, object frame


def _frame(symmetry: int = 1) -> BodyFrame:
    grasp_frame = np.eye(4)
    grasp_frame[:3, 3] = OFFSET
    return BodyFrame(grasp_frame, symmetry, SURFACE, TaskConfig())


def _centre() -> KinematicState:
    return KinematicState(np.array([0.5, 0.0, 0.6]), np.array([0.1, 0.0, -0.4]), np.zeros(3))


def test_the_grasp_point_moves_with_the_body_as_a_rigid_point():
    """The grasp point moves with the body as a point of a rigid body.

    Pass: for a body spinning at 2 rad/s about z with its centre moving, the grasp point is the
    centre plus R r, its velocity v + w x r and its acceleration w x (w x r) (a centripetal 0.2
    m/s^2 towards the axis); the same point found by differencing the body predicted 1 ms either
    side agrees to 1e-6 m/s; the hand's frame is R times the grasp frame's rotation.
    """
    body_frame = _frame()
    w = np.array([0.0, 0.0, 2.0])
    R = rotations.exp(np.array([0.0, 0.0, 0.3]))
    body = body_frame.rigid(_centre(), (R, w, np.zeros(3)))
    r = R @ OFFSET
    assert np.allclose(body.grasp.position, _centre().position + r)
    assert np.allclose(body.grasp.velocity, _centre().velocity + np.cross(w, r))
    assert np.allclose(body.grasp.acceleration, np.cross(w, np.cross(w, r)))
    assert math.isclose(np.linalg.norm(body.grasp.acceleration), 4.0 * 0.05)
    h = 1e-3
    ahead = body_frame.predicted(body, h, np.zeros(3)).grasp.position
    behind = body_frame.predicted(body, -h, np.zeros(3)).grasp.position
    assert np.allclose((ahead - behind) / (2 * h), body.grasp.velocity, atol=1e-6)
    assert np.allclose(body.frame.rotation, R)


def test_a_ball_is_met_at_its_centre_and_needs_no_orientation():
    """A ball is met at its centre and needs no orientation.

    Pass: without a grasp frame the point to meet is the centre, predicted ahead at constant
    acceleration; the rotation counts as known and nothing is missing.
    """
    body_frame = BodyFrame(None, 1, SURFACE, TaskConfig())
    estimator = SimpleNamespace(state_at=lambda now, smooth_velocity=False: (_centre(), None))
    body = body_frame.at(0.0, estimator)
    assert body.grasp is body.centre and body.frame is None
    ahead = body_frame.predicted(body, 0.5, np.array([0.0, 0.0, -9.81]))
    assert np.allclose(ahead.grasp.position, [0.55, 0.0, 0.6 - 0.2 - 0.5 * 9.81 * 0.25])
    assert body_frame.rotation_known() and body_frame.orientation_missing(1.0) is None


def test_a_symmetric_body_is_met_in_the_copy_nearest_the_hand():
    """A symmetric body is met in the copy of its grasp frame nearest the hand.

    Pass: a body with four-fold symmetry about the frame's z, at rest 40 deg from the hand's
    rotation, is met in its copy at +50 deg (-40 + 90), 40 deg from the hand where the frame is 50;
    the copy is kept for the grasp (the next rigid state uses it); without symmetry the frame
    stays, 50 deg off.
    """
    R = rotations.exp(np.array([0.0, 0.0, math.radians(-40.0)]))
    rest = (R, np.zeros(3), np.zeros(3))
    hand = rotations.exp(np.array([0.0, 0.0, math.radians(10.0)]))
    for symmetry, expected in ((4, 40.0), (1, 50.0)):
        body_frame = _frame(symmetry)
        body = body_frame.nearest_copy(body_frame.rigid(_centre(), rest), hand)
        off = math.degrees(rotations.angle_between(body.frame.rotation, hand))
        assert math.isclose(off, expected, abs_tol=1e-6)
        again = body_frame.rigid(_centre(), rest)
        assert np.allclose(again.frame.rotation, body.frame.rotation)


def test_contact_time_takes_the_first_crossing_or_the_current_speed_short_of_it():
    """The time to contact is the first crossing, or at the current speed short of it.

    Pass: 0.3 m away at -0.6 m/s: 0.5 s; falling with gravity from 0.3 m at rest: sqrt(0.6 / 9.81)
    s; decelerating short of the surface: at the current speed; moving away: None.
    """
    assert math.isclose(contact_time(0.3, -0.6, 0.0), 0.5)
    assert math.isclose(contact_time(0.3, 0.0, -9.81), math.sqrt(0.6 / 9.81))
    assert math.isclose(contact_time(0.3, -0.1, 1.0), 3.0)
    assert contact_time(0.3, 0.2, 0.0) is None
