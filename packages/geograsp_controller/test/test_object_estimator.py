"""The object estimator: its Kalman filter against filterpy's, tracking, gating."""

import numpy as np
import pytest
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import KalmanFilter

from geograsp_controller.object_estimator import (
    FAST,
    STEADY,
    ObjectEstimator,
    PositionKalmanBank,
    _transition,
)


def test_filter_bank_equals_filterpys_kalman_filters():
    """Filter bank equals filterpys kalman filters.

    Pass: 200 predict/update steps with random time steps, measurements and full measurement
    covariances give, for each of two filters with different process noise, the same innovation,
    state and covariance as filterpy's KalmanFilter (H selecting x, y, z), to 1e-10 relative.
    """
    rng = np.random.default_rng(4)
    bank = PositionKalmanBank(2)
    refs = []
    x0, P0 = rng.normal(size=9), np.diag(rng.uniform(0.1, 2.0, size=9))
    bank.x[:], bank.P[:] = x0, P0
    for _ in range(2):
        ref = KalmanFilter(dim_x=9, dim_z=3)
        ref.H = np.zeros((3, 9))
        ref.H[0, 0] = ref.H[1, 3] = ref.H[2, 6] = 1.0
        ref.x, ref.P = x0.reshape(9, 1).copy(), P0.copy()
        refs.append(ref)
    for _ in range(200):
        dt = rng.uniform(1e-4, 5e-3)
        F = _transition(dt)
        Q = np.stack(
            [Q_discrete_white_noise(dim=3, dt=dt, var=var, block_size=3) for var in (25.0, 0.01)]
        )
        bank.predict(F, Q)
        A = rng.normal(size=(3, 3)) * 1e-4
        R = A @ A.T + np.eye(3) * 1e-8
        z = rng.normal(size=3)
        y, SI = bank.innovation(z, R)
        accepted, _, _ = bank.gate_and_update(z, R, 0, np.inf)
        assert accepted
        for k, ref in enumerate(refs):
            ref.F, ref.Q = F, Q[k]
            ref.predict()
            ref.update(z, R=R)
            np.testing.assert_allclose(y[k], ref.y[:, 0], rtol=1e-10, atol=1e-14)
            np.testing.assert_allclose(SI[k], ref.SI, rtol=1e-10)
            np.testing.assert_allclose(
                bank.nis[k], float(ref.y[:, 0] @ ref.SI @ ref.y[:, 0]), rtol=1e-9
            )
    for k, ref in enumerate(refs):
        np.testing.assert_allclose(bank.x[k], ref.x[:, 0], rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(bank.P[k], ref.P, rtol=1e-10, atol=1e-16)


def test_a_throw_is_tracked_and_an_outlier_gated_out():
    """A throw is tracked and an outlier gated out.

    Pass: 1 kHz samples (0.1 mm noise) of a throw: after 0.5 s the position is within 0.2 mm, the
    velocity within 3 cm/s and the acceleration within 0.3 m/s^2 (the smooth filter, consistent);
    one sample 5 cm off is rejected, counted, and leaves the estimate at its prediction.
    """
    rng = np.random.default_rng(1)
    est = ObjectEstimator()
    p0, v0, a = np.array([0.5, 0.1, 0.8]), np.array([0.2, -0.1, 0.4]), np.array([0.0, 0.0, -9.81])
    cov = np.eye(3) * 1e-8
    for k in range(500):
        t = k * 1e-3
        est.update(t, p0 + v0 * t + 0.5 * a * t * t + rng.normal(0.0, 1e-4, size=3), cov)
    t = 0.499
    state, _ = est.state_at(t)
    assert est.smooth_consistent
    assert np.linalg.norm(state.position - (p0 + v0 * t + 0.5 * a * t * t)) < 2e-4
    assert np.linalg.norm(state.velocity - (v0 + a * t)) < 0.03  # the fast filter: ~1 cm/s sigma
    assert np.linalg.norm(state.acceleration - a) < 0.3
    predicted, rejected = est.state_at(0.5)[0], est.rejected
    assert not est.update(0.500, p0 + v0 * 0.5 + 0.5 * a * 0.25 + np.array([0.05, 0.0, 0.0]), cov)
    assert est.rejected == rejected + 1
    np.testing.assert_allclose(
        est.state_at(0.5)[0].position, predicted.position, atol=1e-5
    )  # 5 cm off: not pulled
    assert est.time_since_measurement(0.5) > 0.0


def test_an_object_that_really_moved_restarts_the_filter_there():
    """An object that really moved restarts the filter there.

    Pass: a still object that jumps 5 cm (knocked; beyond reinit_distance) is gated out for
    reinit_after_rejections samples, then the filter restarts at the new place (counted), is not
    ready until its velocity is known again, and is within 0.5 mm of the new place 50 ms later.
    """
    rng = np.random.default_rng(2)
    est = ObjectEstimator()
    cov = np.eye(3) * 1e-8
    here, there = np.array([0.5, 0.1, 0.4]), np.array([0.55, 0.1, 0.4])
    for k in range(300):
        est.update(k * 1e-3, here + rng.normal(0.0, 1e-4, size=3), cov)
    assert est.ready()
    n = est.config.reinit_after_rejections
    results = [
        est.update((300 + k) * 1e-3, there + rng.normal(0.0, 1e-4, size=3), cov) for k in range(n)
    ]
    assert results[:-1] == [False] * (n - 1) and results[-1] and est.reinitialized == 1
    assert not est.ready()
    for k in range(50):
        est.update((300 + n + k) * 1e-3, there + rng.normal(0.0, 1e-4, size=3), cov)
    assert np.linalg.norm(est.state_at((300 + n + 49) * 1e-3)[0].position - there) < 5e-4


def test_the_smooth_velocity_is_reported_on_request_while_it_is_current():
    """The smooth velocity is reported on request while it is current.

    Pass: on a throw (1 kHz, 0.1 mm noise) the velocity asked for with smooth_velocity=True is
    within 1 cm/s of the truth after 0.5 s (median) and at most half the fast filter's error; right
    after the object is caught (stops: gated out, then the filters restart), the smooth filter is
    not current and the fast filter's velocity is reported instead.
    """
    rng = np.random.default_rng(7)
    est = ObjectEstimator()
    cov = np.eye(3) * 1e-8
    p0, v0, a = np.array([0.5, 0.1, 0.8]), np.array([0.2, -0.1, 0.4]), np.array([0.0, 0.0, -9.81])
    errors, fast_errors = [], []
    for k in range(700):
        t = k * 1e-3
        est.update(t, p0 + v0 * t + 0.5 * a * t * t + rng.normal(0.0, 1e-4, size=3), cov)
        if k >= 500:
            errors.append(
                np.linalg.norm(est.state_at(t, smooth_velocity=True)[0].velocity - (v0 + a * t))
            )
            fast_errors.append(np.linalg.norm(est.state_at(t)[0].velocity - (v0 + a * t)))
    assert (
        est.smooth_current
        and np.median(errors) < 0.5 * np.median(fast_errors)
        and np.median(errors) < 0.01
    )
    caught = p0 + v0 * 0.699 + 0.5 * a * 0.699**2
    for k in range(700, 712):  # held still from here: gated out, then a restart
        est.update(k * 1e-3, caught + rng.normal(0.0, 1e-4, size=3), cov)
    assert est.reinitialized == 1 and not est.smooth_current
    t = 0.711
    fast, _ = est.state_at(t)
    assert np.array_equal(est.state_at(t, smooth_velocity=True)[0].velocity, fast.velocity)


def _weave(
    t: float, amplitude: float = 0.015, frequency: float = 4.0
) -> tuple[np.ndarray, np.ndarray]:
    """Position and acceleration of a ball weaving sideways (x) while it comes down at 0.3 m/s."""
    w = 2.0 * np.pi * frequency
    return (
        np.array([0.5 + amplitude * np.sin(w * t), 0.1, 0.8 - 0.3 * t]),
        np.array([-amplitude * w * w * np.sin(w * t), 0.0, 0.0]),
    )


def test_a_fast_weave_is_reported_by_the_steady_filter_with_less_acceleration_error():
    """A fast weave is reported by the steady filter with less acceleration error.

    Pass: on a 4 Hz, 15 mm weave (1 kHz, 0.1 mm noise) the steady filter's model fits throughout
    (after 0.3 s), and the reported acceleration is off by at most 0.7x the fast filter's rms error
    (its white jerk of 5 m/s^3 lets the noise through; measured 3.8 against 6.4 m/s^2). The weave
    fit is off here: it would report its own acceleration (test_weave_fit.py).
    """
    from geograsp_controller.object_estimator import EstimatorConfig

    rng = np.random.default_rng(3)
    est = ObjectEstimator(EstimatorConfig(weave_window=0.0))
    cov = np.eye(3) * 1e-8
    reported, fast, current = [], [], []
    for k in range(1000):
        t = k * 1e-3
        p, a = _weave(t)
        est.update(t, p + rng.normal(0.0, 1e-4, size=3), cov)
        if k >= 300:
            reported.append(est.state_at(t)[0].acceleration - a)
            fast.append(est.filters.x[FAST, 2::3] - a)
            current.append(est.reporting_filter == STEADY)
    rms = lambda e: float(np.sqrt(np.mean(np.sum(np.square(e), axis=1))))  # noqa: E731
    assert all(current)
    assert rms(reported) <= 0.7 * rms(fast)


def test_a_knock_hands_the_report_back_to_the_fast_filter_within_ten_samples():
    """A knock hands the report back to the fast filter within ten samples.

    Pass: a still ball knocked to 0.6 m/s along y (no jump in position) breaks the steady filter's
    model: within 10 samples the fast filter is reported again, and 40 samples later the reported
    velocity is within 0.1 m/s of the new one.
    """
    rng = np.random.default_rng(5)
    est = ObjectEstimator()
    cov = np.eye(3) * 1e-8
    p, v = np.array([0.5, 0.1, 0.4]), np.zeros(3)
    for k in range(550):
        if k == 500:
            v = np.array([0.0, 0.6, 0.0])
        p = p + v * 1e-3
        est.update(k * 1e-3, p + rng.normal(0.0, 1e-4, size=3), cov)
        if k == 499:
            assert est.reporting_filter == STEADY
        if k == 510:
            assert est.reporting_filter == FAST
    assert np.linalg.norm(est.state_at(0.549)[0].velocity - v) < 0.1


def test_a_configuration_that_cannot_work_is_refused_with_its_reason():
    """A configuration that cannot work is refused with its reason.

    Pass: a zero or NaN jerk and an empty NIS window raise EstimatorError naming the field (an
    empty window used to divide by zero on the first consistency check).
    """
    import math

    import pytest

    from geograsp_controller.object_estimator import EstimatorConfig, EstimatorError

    for field, value in (
        ("steady_jerk_sigma", 0.0),
        ("jerk_sigma", math.nan),
        ("steady_nis_window", 0),
        ("weave_window", math.nan),
        ("weave_window", 0.01),
    ):
        with pytest.raises(EstimatorError, match=field):
            EstimatorConfig(**{field: value})


@pytest.mark.parametrize("dt", [1e-3, 4e-3, 0.2, 1.7])
@pytest.mark.parametrize("axes", [1, 3])
def test_the_process_noise_is_filterpys_white_noise_model(dt, axes):
    """The process noise is filterpy's white-noise model.

    Pass: white_jerk(dt, var, axes) equals filterpy's Q_discrete_white_noise(dim=3, dt, var,
    block_size=axes) exactly.
    """
    from geograsp_controller.process_noise import white_jerk

    for variance in (0.01, 25.0):
        expected = Q_discrete_white_noise(dim=3, dt=dt, var=variance, block_size=axes)
        assert np.array_equal(white_jerk(dt, variance, axes), expected)


def test_a_just_released_balls_acceleration_is_not_taken_as_known():
    """A just-released ball's acceleration is not taken as known.

    Pass: a ball held still for 1 s (250 Hz samples, 0.1 mm noise) has a known acceleration
    (``acceleration_known(0.75)``) in at least 90 % of its last 0.5 s at rest; once released it
    falls at g, and from its fourth sample on (16 ms) the acceleration is not known for the next
    0.1 s,
    while the smooth filter still fits its long window (the case that the start gate missed); a
    ball thrown at g from its first sample has its acceleration known after 0.6 s.
    """
    rng = np.random.default_rng(3)
    cov, dt, g = np.eye(3) * 1e-8, 0.004, np.array([0.0, 0.0, -9.81])
    rest = np.array([0.56, 0.14, 0.60])
    est = ObjectEstimator()
    known_at_rest = []
    for k in range(250):
        est.update(k * dt, rest + rng.normal(0.0, 1e-4, size=3), cov)
        if k >= 125:
            known_at_rest.append(est.acceleration_known(0.75))
    assert np.mean(known_at_rest) >= 0.9
    release = 250 * dt - dt / 2
    after = []
    for k in range(250, 290):
        t = k * dt
        est.update(t, rest + 0.5 * g * (t - release) ** 2 + rng.normal(0.0, 1e-4, size=3), cov)
        after.append((est.acceleration_known(0.75), est.smooth_consistent))
    assert not any(known for known, _ in after[3:28])
    assert after[3][1]  # the smooth filter still fits its long window there
    thrown = ObjectEstimator()
    v0 = np.array([0.1, -0.2, 1.5])
    for k in range(150):
        t = k * dt
        thrown.update(t, rest + v0 * t + 0.5 * g * t * t + rng.normal(0.0, 1e-4, size=3), cov)
    assert thrown.acceleration_known(0.75)
