"""The spatial geometric controller.

Conditions 1-3 (property tests), singular quintic, surfaces, errors.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from geograsp_controller.geometric import (
    GeometricController,
    GeometricControllerError,
    InvalidInitialState,
    KinematicState,
    PlaneCubicStep,
    orientation_cubic,
    orientation_desired,
)
from geograsp_controller.replanning import predict_intercept
from geograsp_core.surfaces import PlaneSurface, parse_surface

finite = st.floats(min_value=-2.0, max_value=2.0, allow_nan=False)
vec = st.tuples(finite, finite, finite)


TOLERANCE = 1e-8  # relative error of the map's conditions on random trajectories


def _rel(a, b) -> float:
    a, b = np.asarray(a), np.asarray(b)
    return float(np.max(np.abs(a - b)) / max(1.0, float(np.max(np.abs(b)))))


@st.composite
def crossing_trajectories(draw):
    """Return a smooth object trajectory that crosses a random plane, and a robot start below it.

    A smooth (constant-jerk) object trajectory that starts 0.1-1 m above a random plane and crosses
    it while approaching, plus a random robot start state below it.
    """
    normal = np.array(draw(vec))
    assume(np.linalg.norm(normal) > 0.3)
    n = normal / np.linalg.norm(normal)
    offset = draw(st.floats(-0.5, 0.5))
    s0 = draw(st.floats(0.1, 1.0))
    tangent = np.array(draw(vec))
    p0 = n * (offset + s0) + tangent - (tangent @ n) * n
    v0 = np.array(draw(vec)) * 0.5 - n * draw(st.floats(0.3, 2.0))  # approaching
    a0 = np.array(draw(vec))
    j = np.array(draw(vec))
    robot = KinematicState.of(
        p0 - n * draw(st.floats(0.05, 1.0)) + np.array(draw(vec)) * 0.2,
        np.array(draw(vec)),
        np.array(draw(vec)),
    )
    return n, offset, p0, v0, a0, j, robot


def _state(p0, v0, a0, j, t):
    return KinematicState.of(
        p0 + v0 * t + a0 * t * t / 2 + j * t**3 / 6, v0 + a0 * t + j * t * t / 2, a0 + j * t
    )


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(crossing_trajectories(), st.sampled_from(["cubic", "quintic"]))
def test_conditions_1_and_3_on_random_smooth_trajectories(traj, order):
    """Conditions 1 and 3 on random smooth trajectories.

    Pass: at t0 the desired state equals the robot's (position for the cubic; position, velocity
    and acceleration for the quintic) and at the crossing of the surface it equals the object's in
    position, velocity and acceleration, to 1e-8 relative error (a crossing seconds away, tens of
    metres off, leaves about 1e-9 of the polynomials' round-off).
    """
    n, offset, p0, v0, a0, j, robot = traj
    surface = PlaneSurface(n, float(offset))
    obj0 = KinematicState.of(p0, v0, a0)
    controller = GeometricController(surface, order)
    gains = controller.initialize(obj0, robot)
    assume(gains.method != "quintic-least-norm")
    d0 = controller.desired(obj0)
    assert _rel(d0.position, robot.position) < TOLERANCE
    if order == "quintic":
        assert _rel(d0.velocity, robot.velocity) < TOLERANCE
        assert _rel(d0.acceleration, robot.acceleration) < TOLERANCE
    # crossing time of the constant-jerk path: bisection on s(t)

    def s(t):
        return surface.approach(_state(p0, v0, a0, j, t).position, np.zeros(3), np.zeros(3))[0]

    hi = next((t for t in np.linspace(0.01, 5.0, 500) if s(t) < 0), None)
    assume(hi is not None)
    lo = hi - 0.01
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if s(mid) > 0 else (lo, mid)
    obj_c = _state(p0, v0, a0, j, 0.5 * (lo + hi))
    dc = controller.desired(obj_c)
    sc = surface.approach(obj_c.position, obj_c.velocity, obj_c.acceleration)[0]
    assert abs(sc) < 1e-12
    assert _rel(dc.position, obj_c.position) < TOLERANCE
    assert _rel(dc.velocity, obj_c.velocity) < TOLERANCE
    assert _rel(dc.acceleration, obj_c.acceleration) < TOLERANCE


@settings(max_examples=200, deadline=None)
@given(crossing_trajectories())
def test_condition_2_holds_for_the_cubic_iff_kappa3_negative(traj):
    """Condition 2 holds for the cubic iff kappa3 negative.

    Pass: the cubic's Condition 2 verdict is kappa_3 < 0 (normal component), and when it holds the
    hand's approach coordinate stays below the object's at every s in (0, s0].
    """
    n, offset, p0, v0, a0, j, robot = traj
    surface = PlaneSurface(n, float(offset))
    controller = GeometricController(surface, "cubic")
    gains = controller.initialize(KinematicState.of(p0, v0, a0), robot)
    kappa3 = float(gains.gains[0] @ surface.normal)
    assert gains.condition2_holds == (kappa3 < 0)
    for t in np.linspace(0, 2, 50):
        obj = _state(p0, v0, a0, j, t)
        s = surface.approach(obj.position, obj.velocity, obj.acceleration)[0]
        if not 0 < s <= gains.s0:
            continue
        d = controller.desired(obj)
        s_hand = surface.approach(d.position, d.velocity, d.acceleration)[0]
        assert (s_hand < s) == gains.condition2_holds


def test_quintic_condition_2_is_checked_not_assumed():
    """Quintic condition 2 is checked not assumed.

    Pass: a quintic whose robot starts below the object but moving fast towards it can violate
    Condition 2, and the result says so (the cubic from the same position does not).
    """
    surface = parse_surface("plane:0,0,1,0")
    obj = KinematicState.of([0, 0, 0.5], [0, 0, -1.0], [0, 0, 0])
    robot = KinematicState.of([0, 0, 0.3], [0, 0, 6.0], [0, 0, 0])
    quintic = GeometricController(surface, "quintic").initialize(obj, robot)
    cubic = GeometricController(surface, "cubic").initialize(obj, robot)
    assert not quintic.condition2_holds and quintic.condition2_margin < 0
    assert cubic.condition2_holds and cubic.condition2_margin == pytest.approx(0.2)


def test_ball_released_from_rest_uses_the_least_norm_quintic():
    """Ball released from rest uses the least norm quintic.

    Pass: zero initial approach speed (B singular) gives method quintic-least-norm with finite
    gains that still match position and acceleration at t0 (and velocity, both being at rest), and
    Condition 1.
    """
    surface = parse_surface("plane:0,0,1,0.3")
    obj = KinematicState.of([0.5, 0.1, 0.8], [0, 0, 0], [0, 0, -9.81])
    robot = KinematicState.of([0.45, 0.15, 0.25])
    c = GeometricController(surface, "quintic")
    gains = c.initialize(obj, robot)
    assert gains.method == "quintic-least-norm" and np.all(np.isfinite(gains.gains))
    assert gains.initial_velocity_residual == pytest.approx(0.0, abs=1e-12)
    d0 = c.desired(obj)
    assert np.allclose(d0.position, robot.position, atol=1e-12)
    assert np.allclose(d0.acceleration, robot.acceleration, atol=1e-9)
    t = math.sqrt(2 * 0.5 / 9.81)
    contact = KinematicState.of([0.5, 0.1, 0.3], [0, 0, -9.81 * t], [0, 0, -9.81])
    dc = c.desired(contact)
    assert np.allclose(dc.position, contact.position) and np.allclose(
        dc.velocity, contact.velocity
    )


def test_sphere_surface_in_spherical_coordinates():
    """Sphere surface in spherical coordinates.

    Pass: on a sphere the controller (2.24-2.31) meets Conditions 1 and 3 for an object on a
    constant-acceleration path crossing it.
    """
    surface = parse_surface("sphere:0,0,0.16,0.5")
    p0, v0, a0 = (
        np.array([0.6, 0.4, 0.9]),
        np.array([-0.3, -0.1, -0.4]),
        np.array([0.0, 0.0, -1.0]),
    )
    robot = KinematicState.of([0.3, 0.2, 0.4], [0.1, 0, 0], [0, 0, 0.5])
    c = GeometricController(surface, "quintic")
    gains = c.initialize(KinematicState.of(p0, v0, a0), robot)
    assert gains.coordinates == "spherical"
    d0 = c.desired(KinematicState.of(p0, v0, a0))
    assert _rel(d0.position, robot.position) < 1e-9 and _rel(d0.velocity, robot.velocity) < 1e-9
    assert _rel(d0.acceleration, robot.acceleration) < 1e-9
    hit = predict_intercept(surface, KinematicState.of(p0, v0, a0), "ca")
    dc = c.desired(hit.state)
    assert _rel(dc.position, hit.state.position) < 1e-9
    assert _rel(dc.velocity, hit.state.velocity) < 1e-9
    assert _rel(dc.acceleration, hit.state.acceleration) < 1e-9


def test_fast_cubic_step_equals_the_general_one():
    surface = parse_surface("plane:0.2,0.1,1,0.3")
    obj = KinematicState.of([0.5, 0.1, 1.0], [0.2, 0, -0.5], [0, 0, -9.81])
    c = GeometricController(surface, "cubic")
    c.initialize(obj, KinematicState.of([0.3, 0.2, 0.1]))
    fast = PlaneCubicStep(c)
    later = KinematicState.of([0.55, 0.1, 0.7], [0.2, 0, -1.5], [0, 0, -9.81])
    slow = c.desired(later)
    p, v, a = fast.step(tuple(later.position), tuple(later.velocity), tuple(later.acceleration))
    assert (
        np.allclose(p, slow.position)
        and np.allclose(v, slow.velocity)
        and np.allclose(a, slow.acceleration)
    )


def test_orientation_matching_2_32_to_2_35():
    """Orientation matching 2 32 to 2 35.

    Pass: the hand's Euler angles start at the robot's and equal the object's (with rates and
    accelerations) at s = 0.
    """
    kappa = orientation_cubic([0.3, -0.1, 3.0], [0.0, 0.0, -3.0], 0.5)
    r0, _, _ = orientation_desired(kappa, [0.3, -0.1, 3.0], [0, 0, 0], [0, 0, 0], 0.5, -1.0, 0.0)
    assert np.allclose(np.arctan2(np.sin(r0), np.cos(r0)), [0.0, 0.0, -3.0])
    r, rd, rdd = orientation_desired(
        kappa, [0.1, 0.2, 0.3], [1, 2, 3], [4, 5, 6], 0.0, -1.0, -9.81
    )
    assert (
        np.allclose(r, [0.1, 0.2, 0.3])
        and np.allclose(rd, [1, 2, 3])
        and np.allclose(rdd, [4, 5, 6])
    )


@pytest.mark.parametrize(
    "obj, robot, message",
    [
        (KinematicState.of([0, 0, 0.2]), KinematicState.of([0, 0, 0]), "on or behind"),
        (KinematicState.of([0, 0, 0.3]), KinematicState.of([0, 0, 0]), "on or behind"),
        (KinematicState.of([0, 0, math.nan]), KinematicState.of([0, 0, 0]), "NaN or inf"),
        (KinematicState.of([0, 0, 1.0]), KinematicState.of([0, math.inf, 0]), "NaN or inf"),
    ],
)
def test_invalid_initial_states_are_typed_errors(obj, robot, message):
    c = GeometricController(parse_surface("plane:0,0,1,0.3"), "quintic")
    with pytest.raises(InvalidInitialState, match=message):
        c.initialize(obj, robot)


def test_desired_before_initialize_and_bad_order():
    with pytest.raises(GeometricControllerError, match="initialize"):
        GeometricController(parse_surface("plane:0,0,1,0")).desired(KinematicState.of([0, 0, 1]))
    with pytest.raises(GeometricControllerError, match="order"):
        GeometricController(parse_surface("plane:0,0,1,0"), "septic")


def _just_released_with_lateral_noise():
    """Return a ball 30 ms after release with sideways noise: the drop family's start.

    A ball 30 ms after release (approach speed 0.3 m/s, 0.28 m up) whose estimate carries 2-3 cm/s
    and 0.6-0.8 m/s^2 of sideways noise, the hand at rest 1.3 cm to the side: the drop family's
    start.
    """
    surface = parse_surface("plane:0,0,1,0.3")
    obj = KinematicState.of([0.541, 0.143, 0.58], [-0.02, 0.03, -0.3], [0.8, -0.6, -9.81])
    robot = KinematicState.of([0.551, 0.152, 0.301])
    return surface, obj, robot


def _sideways_offsets(controller, obj, surface, steps=200):
    """|tangential hand - object offset| (m) along the object's free fall to the surface."""
    out = []
    t_c = 0.0
    while (
        _state(obj.position, obj.velocity, obj.acceleration, np.zeros(3), t_c).position[2]
        > surface.offset
    ):
        t_c += 1e-4
    for t in np.linspace(0.0, t_c, steps):
        b = _state(obj.position, obj.velocity, obj.acceleration, np.zeros(3), t)
        out.append(float(np.linalg.norm((controller.desired(b).position - b.position)[:2])))
    return out


def test_a_wide_tangential_quintic_takes_the_cubics_tangential_rows():
    """A wide tangential quintic takes the cubics tangential rows.

    Pass: the pure quintic (thesis) swings the hand more than 5 mm beyond its initial sideways
    offset on a just-released ball with sideways estimate noise (reported as tangential_swing);
    with max_tangential_swing = 5 mm the same start gives method quintic-tangential-cubic: the
    sideways offset then only shrinks, the normal row is the quintic's (initial velocity and
    acceleration along the normal matched) and the contact still matches position, velocity and
    acceleration (Condition 1).
    """
    surface, obj, robot = _just_released_with_lateral_noise()
    pure = GeometricController(surface, "quintic")
    pure_gains = pure.initialize(obj, robot)
    assert pure_gains.method == "quintic" and pure_gains.tangential_swing > 0.005
    initial = float(np.linalg.norm((robot.position - obj.position)[:2]))
    assert max(_sideways_offsets(pure, obj, surface)) > initial + 0.005
    limited = GeometricController(surface, "quintic", max_tangential_swing=0.005)
    gains = limited.initialize(obj, robot)
    assert gains.method == "quintic-tangential-cubic"
    offsets = _sideways_offsets(limited, obj, surface)
    assert offsets[0] == pytest.approx(initial, abs=1e-12)
    assert all(b <= a + 1e-12 for a, b in zip(offsets, offsets[1:])) and offsets[-1] < 1e-9
    assert np.allclose(gains.gains[:, 2], pure_gains.gains[:, 2], rtol=1e-12)
    d0 = limited.desired(obj)
    assert d0.velocity[2] == pytest.approx(0.0, abs=1e-9) and d0.acceleration[2] == pytest.approx(
        0.0, abs=1e-7
    )
    vz = obj.velocity[2]
    t = (vz + math.sqrt(vz * vz + 2 * 9.81 * 0.28)) / 9.81
    contact = _state(obj.position, obj.velocity, obj.acceleration, np.zeros(3), t)
    dc = limited.desired(contact)
    for got, want in (
        (dc.position, contact.position),
        (dc.velocity, contact.velocity),
        (dc.acceleration, contact.acceleration),
    ):
        assert _rel(got, want) < 1e-6


def test_a_narrow_tangential_quintic_is_kept_and_the_swing_limit_is_checked():
    """A narrow tangential quintic is kept and the swing limit is checked.

    Pass: an object coasting straight down onto the hand's axis has no tangential swing, so the
    limit leaves the quintic as it is; a negative or NaN limit is refused with
    GeometricControllerError.
    """
    surface = parse_surface("plane:0,0,1,0.3")
    obj = KinematicState.of([0.5, 0.1, 0.8], [0, 0, -1.0], [0, 0, 0])
    robot = KinematicState.of([0.5, 0.1, 0.25])
    gains = GeometricController(surface, "quintic", max_tangential_swing=0.005).initialize(
        obj, robot
    )
    assert gains.method == "quintic" and gains.tangential_swing == pytest.approx(0.0, abs=1e-12)
    for bad in (-0.001, math.nan, math.inf):
        with pytest.raises(GeometricControllerError, match="max_tangential_swing"):
            GeometricController(surface, "quintic", max_tangential_swing=bad)


def test_a_quintic_offset_that_turns_across_the_objects_line_is_caught():
    """A quintic offset that turns across the objects line is caught.

    Pass: a start (from a drop trial) whose quintic sideways offset keeps about its length (2.6 cm)
    but turns from +y to +x, sweeping the hand 3.7 cm across the ball's line, counts as a swing:
    with the 5 mm limit the cubic's tangential rows are taken.
    """
    surface = parse_surface("plane:0,0,1,0.3")
    obj = KinematicState.of([0.555, 0.126, 0.594], [0.057, -0.054, -0.143], [-0.18, 0.06, -1.28])
    robot = KinematicState.of([0.551, 0.152, 0.301])
    pure = GeometricController(surface, "quintic")
    pure.initialize(obj, robot)
    sigma = np.linspace(0.0, 1.0, 101)
    offsets = np.array([sum(pure._G[i, :2] * x ** (3 + i) for i in range(3)) for x in sigma])
    initial = offsets[-1]
    assert (
        np.max(np.linalg.norm(offsets, axis=1)) < np.linalg.norm(initial) + 0.005
    )  # length kept ...
    assert np.max(np.linalg.norm(offsets - initial, axis=1)) > 0.03  # ... direction not
    gains = GeometricController(surface, "quintic", max_tangential_swing=0.005).initialize(
        obj, robot
    )
    assert gains.method == "quintic-tangential-cubic" and gains.tangential_swing > 0.02


def test_a_rising_grasp_plane_meets_a_walk_that_never_crosses_it(tmp_path):
    """A rising grasp plane meets a walk that never crosses it.

    Pass: a ball walking at 150 mm/s in a horizontal plane 0.15 m above the hand (it never moves
    along the normal) is met by the quintic map of its state and the plane's, the plane rising
    from the hand at 0.15 m/s: contact when the plane reaches the ball (1.0 s), with position,
    velocity and acceleration matched to 1e-6 in the base frame; the figure is written.
    """
    from geograsp_controller import approach_figure

    metrics = approach_figure.run(tmp_path)
    assert metrics["method"] == "quintic"
    rise = 0.15 / approach_figure.APPROACH_SPEED  # s for the plane to climb 0.15 m
    assert metrics["contact_time_s"] == pytest.approx(rise, abs=2e-3)
    assert metrics["position_mismatch_m"] < 1e-6 and metrics["velocity_mismatch_mps"] < 1e-6
    assert metrics["acceleration_mismatch_mps2"] < 1e-6
    assert (tmp_path / "approach_walk.png").stat().st_size > 10_000
