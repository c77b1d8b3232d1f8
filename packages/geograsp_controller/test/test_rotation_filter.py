"""The rotation filter: consistent on its own model, and tracking a slowly tumbling bottle."""

import math

import numpy as np
from scipy.spatial.transform import Rotation

from geograsp_controller.rotation_filter import RotationFilter, RotationFilterConfig
from geograsp_core.rotations import exp, log

DT = 0.01  # s: 100 Hz pose samples
SIGMA = math.radians(0.3)  # rad: the pose fit's rotation noise per axis


def _noisy(rng, R):
    return exp(rng.normal(0.0, SIGMA, 3)) @ R


def test_the_rotation_filter_is_consistent_on_its_own_model():
    """The rotation filter is consistent on its own model.

    Pass: on 1500 samples of a rotation driven by the filter's own process model (white angular
    jerk, 0.1 rad/s^3 per step) and measured with 0.3 deg noise, the mean NIS of the accepted
    samples after the first second is 3 within 10 % (3-dof innovations), the rotation error's mean
    NEES under the filter's covariance is 3 within 15 %, and at most 5 samples are refused (the
    0.999 gate expects 1.5).
    """
    rng = np.random.default_rng(0)
    config = RotationFilterConfig(jerk_sigma=0.1)
    f = RotationFilter(config)
    R = Rotation.random(random_state=rng).as_matrix()
    w, a = rng.normal(0, 1.0, 3), np.zeros(3)
    nis, nees = [], []
    for k in range(1500):
        t = k * DT
        f.update(t, _noisy(rng, R), np.eye(3) * SIGMA**2)
        if k > 100:
            nis.append(f.mean_nis)
            e = log(R @ f.rotation.T)
            nees.append(e @ np.linalg.solve(f.covariance[:3, :3], e))
        n = rng.normal(0.0, config.jerk_sigma, 3)
        R = exp(w * DT + 0.5 * a * DT * DT + 0.5 * DT * DT * n) @ R
        w, a = w + a * DT + DT * n, a + n
    assert f.rejected <= 5
    assert abs(np.mean(nis) - 3.0) < 0.3, np.mean(nis)
    assert abs(np.mean(nees) - 3.0) < 0.45, np.mean(nees)


def test_a_slowly_tumbling_bottle_is_tracked_and_a_flipped_sample_refused():
    """A slowly tumbling bottle is tracked and a flipped sample refused.

    Pass: a body tumbling at 0.8 rev/s about a tilted axis, measured at 100 Hz with 0.3 deg noise:
    after 1 s the angular velocity estimate is within 0.1 rad/s of the truth and the rotation
    within 0.5 deg; a sample turned 90 deg away (a swapped marker) is refused and counted.
    """
    rng = np.random.default_rng(1)
    f = RotationFilter()
    axis = np.array([0.3, 0.2, 0.93]) / np.linalg.norm([0.3, 0.2, 0.93])
    w = axis * 2.0 * math.pi * 0.8
    R0 = Rotation.random(random_state=rng).as_matrix()
    for k in range(100):
        t = k * DT
        f.update(t, _noisy(rng, exp(w * t) @ R0), np.eye(3) * SIGMA**2)
    t = 99 * DT
    assert np.linalg.norm(f.angular_velocity - w) < 0.1
    assert np.linalg.norm(log(exp(w * t) @ R0 @ f.rotation.T)) < math.radians(0.5)
    t = 100 * DT
    flipped = exp(np.array([math.pi / 2, 0.0, 0.0])) @ exp(w * t) @ R0
    assert not f.update(t, flipped, np.eye(3) * SIGMA**2)
    assert f.rejected == 1


def test_the_filter_predicts_without_changing_and_restarts_when_the_motion_changes():
    """The filter predicts without changing, and restarts when the motion changes.

    Pass: after 2 s of a body spinning at 2 rad/s, ``state_at`` 0.1 s ahead is the spin carried
    forward (2 deg, 0.3 rad/s) and leaves the filter as it was; the angular velocity sigma has
    fallen below 0.1 rad/s. When the body stops dead (caught), the first samples are refused, and
    after ``restart_after_rejections`` of them the filter restarts on the new motion (counted)
    instead of refusing it for ever.
    """
    rng = np.random.default_rng(5)
    spin = np.array([0.0, 0.0, 2.0])
    f = RotationFilter()
    assert math.isinf(f.angular_velocity_sigma)
    for k in range(201):
        f.update(k * DT, _noisy(rng, exp(spin * k * DT)), np.eye(3) * SIGMA**2)
    assert f.angular_velocity_sigma < 0.1
    before = (f.rotation.copy(), f.angular_velocity.copy(), f.time)
    R, w, _ = f.state_at(2.1)
    assert math.degrees(np.linalg.norm(log(R @ exp(spin * 2.1).T))) < 2.0
    assert np.linalg.norm(w - spin) < 0.3
    assert np.array_equal(f.rotation, before[0]) and f.time == before[2]
    held = exp(spin * 2.0)
    accepted = [
        f.update(2.0 + k * DT, _noisy(rng, held), np.eye(3) * SIGMA**2) for k in range(1, 60)
    ]
    assert not accepted[0] and f.restarts == 1
    restarted = f.config.restart_after_rejections
    assert all(accepted[restarted:])


class _FilterpyRotationFilter:
    """The rotation filter's error state on filterpy's KalmanFilter, step by step: the oracle."""

    def __init__(self, config: RotationFilterConfig) -> None:
        from filterpy.kalman import KalmanFilter

        self.config = config
        self.kf = KalmanFilter(dim_x=9, dim_z=3)
        self.kf.H = np.hstack([np.eye(3), np.zeros((3, 6))])
        self.rotation = None

    def update(self, t, Z, R) -> bool:
        from filterpy.common import Q_discrete_white_noise

        c = self.config
        if self.rotation is None:
            self.rotation, self.w, self.a, self.time = Z.copy(), np.zeros(3), np.zeros(3), t
            P = np.zeros((9, 9))
            P[:3, :3] = R
            P[3:6, 3:6] = np.eye(3) * c.initial_rate_sigma**2
            P[6:, 6:] = np.eye(3) * c.initial_acceleration_sigma**2
            self.kf.P = P
            return True
        dt = t - self.time
        increment = exp(self.w * dt + 0.5 * self.a * dt * dt)
        F = np.eye(9)
        F[:3, :3] = increment
        F[:3, 3:6] = np.eye(3) * dt
        F[:3, 6:] = np.eye(3) * 0.5 * dt * dt
        F[3:6, 6:] = np.eye(3) * dt
        per_axis = Q_discrete_white_noise(dim=3, dt=dt, var=c.jerk_sigma**2)
        Q = np.zeros((9, 9))
        for i in range(3):
            idx = [i, 3 + i, 6 + i]
            Q[np.ix_(idx, idx)] = per_axis
        self.kf.x = np.zeros((9, 1))
        self.kf.predict(F=F, Q=Q)
        self.rotation, self.w, self.time = increment @ self.rotation, self.w + self.a * dt, t
        innovation = log(Z @ self.rotation.T)
        S = self.kf.P[:3, :3] + R
        if float(innovation @ np.linalg.solve(S, innovation)) > c.gate:
            return False
        self.kf.x = np.zeros((9, 1))
        self.kf.update(innovation.reshape(3, 1), R=R)
        delta = self.kf.x.ravel()
        self.rotation = exp(delta[:3]) @ self.rotation
        self.w, self.a = self.w + delta[3:6], self.a + delta[6:]
        return True


def test_the_compiled_filter_steps_are_filterpys():
    """The compiled filter steps are filterpy's.

    Pass: fed 400 noisy rotation samples of a body turning with a changing rate (and a few
    outliers), the compiled RotationFilter and the same error-state filter on filterpy's
    KalmanFilter accept and refuse the same samples and hold the same rotation (1e-9 rad), angular
    velocity and acceleration (1e-7 relative) and covariance (1e-7 relative) after every sample.
    """
    config = RotationFilterConfig(jerk_sigma=0.1)
    compiled, oracle = RotationFilter(config), _FilterpyRotationFilter(config)
    rng = np.random.default_rng(4)
    R = np.diag([0.1, 0.1, 0.1]) ** 2 * 1e-2
    refused = 0
    for k in range(400):
        t = 0.001 * k
        true = exp(np.array([0.3 * t * t, 1.5 * t, -0.5]))
        Z = exp(rng.normal(0.0, 0.01, 3)) @ true
        if k % 97 == 50:
            Z = exp(np.array([0.5, 0.0, 0.0])) @ Z  # an outlier the gate refuses
        accepted = compiled.update(t, Z, R)
        assert accepted == oracle.update(t, Z, R)
        refused += not accepted
        assert np.linalg.norm(log(compiled.rotation.T @ oracle.rotation)) < 1e-9
        assert np.allclose(compiled.angular_velocity, oracle.w, rtol=1e-7, atol=1e-9)
        assert np.allclose(compiled.angular_acceleration, oracle.a, rtol=1e-7, atol=1e-8)
        assert np.allclose(compiled.covariance, oracle.kf.P, rtol=1e-7, atol=1e-14)
    assert refused >= 3
