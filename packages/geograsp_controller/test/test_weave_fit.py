"""The weave fit: constant acceleration plus one sinusoid over a sliding window of samples."""

import math

import numpy as np
import pytest

from geograsp_controller.object_estimator import EstimatorConfig, ObjectEstimator
from geograsp_controller.weave_fit import WeaveFit, WeaveFitConfig

NOISE = 1e-4  # m per axis
COVARIANCE = np.eye(3) * NOISE**2


def _weave(t: float, frequency: float = 4.0, amplitude: float = 0.015):
    """Position, velocity and acceleration of a ball weaving along x while it comes down."""
    w = 2.0 * math.pi * frequency
    return (
        np.array([0.5 + amplitude * math.sin(w * t), 0.1, 0.8 - 0.3 * t]),
        np.array([amplitude * w * math.cos(w * t), 0.0, -0.3]),
        np.array([-amplitude * w * w * math.sin(w * t), 0.0, 0.0]),
    )


def _rms(errors) -> float:
    return float(np.sqrt(np.mean(np.sum(np.square(errors), axis=1))))


@pytest.mark.parametrize("frequency, tolerance", [(2.5, 0.05), (4.0, 0.01), (10.0, 0.01)])
def test_a_weave_is_fitted_with_its_frequency_and_acceleration(frequency, tolerance):
    """A weave is fitted with its frequency and acceleration.

    Pass: on a weave at 2.5, 4 and 10 Hz (1 kHz samples, 0.1 mm noise), once the window is full the
    fit is consistent on every cycle, finds the frequency within 1 % (5 % at 2.5 Hz: 0.75 periods
    in the window, partly taken up by the polynomial), and its acceleration is off by at most 5 %
    of the weave's peak acceleration (rms over 0.7 s).
    """
    rng = np.random.default_rng(11)
    fit = WeaveFit()
    errors, peak = [], 0.015 * (2 * math.pi * frequency) ** 2
    for k in range(1000):
        t = k * 1e-3
        p, _, a = _weave(t, frequency)
        fit.add(t, p + rng.normal(0.0, NOISE, 3), COVARIANCE)
        if k >= 300 and k % 4 == 0:
            estimate = fit.estimate()
            assert estimate.consistent, (t, estimate.chi2_ratio, estimate.recent_chi2_ratio)
            assert abs(estimate.frequency - frequency) <= tolerance * frequency
            errors.append(estimate.at(t)[2] - a)
    assert _rms(errors) <= 0.05 * peak


def test_a_throw_is_fitted_by_the_polynomial_alone():
    """A throw is fitted by the polynomial alone.

    Pass: a parabola (no sinusoid) gives frequency 0, a consistent fit and the acceleration within
    0.1 m/s^2, the velocity within 5 mm/s.
    """
    rng = np.random.default_rng(12)
    fit = WeaveFit()
    g = np.array([0.0, 0.0, -9.81])
    for k in range(400):
        t = k * 1e-3
        fit.add(
            t,
            np.array([0.4, 0.1 + 0.05 * t, 0.7 + 0.3 * t])
            + 0.5 * g * t * t
            + rng.normal(0.0, NOISE, 3),
            COVARIANCE,
        )
    estimate = fit.estimate()
    assert estimate.frequency == 0.0 and estimate.consistent
    assert np.linalg.norm(estimate.acceleration - g) < 0.1
    assert np.linalg.norm(estimate.velocity - (np.array([0.0, 0.05, 0.3]) + g * 0.399)) < 5e-3


def test_a_release_inside_the_window_breaks_the_fit_within_a_few_samples():
    """A release inside the window breaks the fit within a few samples.

    Pass: a ball held still, then released to fall: the fit of the still ball is consistent; from
    30 samples (30 ms, 4 mm of fall) after the release to 250 ms it is not (measured: from 14 ms).
    """
    rng = np.random.default_rng(13)
    fit = WeaveFit()
    release = 0.4
    for k in range(600):
        t = k * 1e-3
        fall = max(0.0, t - release)
        fit.add(
            t,
            np.array([0.5, 0.1, 0.6 - 4.905 * fall * fall]) + rng.normal(0.0, NOISE, 3),
            COVARIANCE,
        )
        if k == 399:
            assert fit.estimate().consistent
        if release + 0.030 <= t < release + 0.25:
            assert not fit.estimate().consistent, t


def test_too_few_samples_give_no_fit_and_a_cleared_window_starts_again():
    fit = WeaveFit()
    for k in range(100):
        fit.add(k * 1e-3, np.zeros(3), COVARIANCE)
    assert fit.estimate() is None
    for k in range(100, 400):
        fit.add(k * 1e-3, np.zeros(3), COVARIANCE)
    assert fit.estimate() is not None
    fit.clear()
    fit.add(0.5, np.zeros(3), COVARIANCE)
    assert fit.estimate() is None


def test_a_configuration_that_cannot_work_is_refused():
    with pytest.raises(ValueError, match="window"):
        WeaveFitConfig(window=0.0)
    with pytest.raises(ValueError, match="max_frequency"):
        WeaveFitConfig(window=0.1, min_cycles=2.0, max_frequency=10.0)


def test_the_estimator_reports_the_weave_fits_acceleration_and_keeps_ir_fixes_out_of_it():
    """The estimator reports the weave fits acceleration and keeps ir fixes out of it.

    Pass: on a 4 Hz, 15 mm weave the estimator's reported acceleration is off by at most 0.25x the
    acceleration of its Kalman filters alone (weave_window = 0; measured 0.5 against 3.8 m/s^2).
    IR-like fixes (1 m sigma along one axis, 0.2 m off along it) fused every 5th sample leave it
    so.
    """
    rng = np.random.default_rng(14)
    with_fit, filters_only = ObjectEstimator(), ObjectEstimator(EstimatorConfig(weave_window=0.0))
    ir_covariance = np.diag([1e-6, 1e-6, 1.0])
    errors = {id(with_fit): [], id(filters_only): []}
    for k in range(1000):
        t = k * 1e-3
        p, _, a = _weave(t)
        z = p + rng.normal(0.0, NOISE, 3)
        for est in (with_fit, filters_only):
            est.update(t, z, COVARIANCE)
            if k % 5 == 0:
                est.update(t, p + np.array([0.0, 0.0, 0.2]), ir_covariance)
            if k >= 300:
                errors[id(est)].append(est.state_at(t)[0].acceleration - a)
    assert with_fit.weave_estimate(0.999) is not None
    assert _rms(errors[id(with_fit)]) <= 0.25 * _rms(errors[id(filters_only)])


def test_the_frequency_grid_is_searched_only_every_fifty_fits_with_or_without_a_sinusoid():
    """The frequency grid is searched only every fifty fits with or without a sinusoid.

    Pass: over 1 s of a throw (no sinusoid is kept) and of a 4 Hz weave, refitted every 8 ms (125
    fits), the full search over the frequency grid (about 30 fits' cost) runs at most 3 times: the
    best frequency is tracked between searches even while the polynomial alone is kept. (It once
    ran on every fit of a conveyor ball, 7 ms control cycles in the graph.)
    """
    for weave in (False, True):
        fit = WeaveFit()
        for k in range(1300):
            t = k * 1e-3
            p = (
                _weave(t)[0]
                if weave
                else np.array([0.4, 0.1 + 0.05 * t, 0.7 + 0.3 * t - 4.905 * t * t])
            )
            fit.add(t, p, COVARIANCE)
            if k >= 300:
                estimate = fit.estimate()
                assert (estimate.frequency > 0) == weave
        assert 1 <= fit.grid_searches <= 3


def test_a_walks_corner_fitted_as_a_weak_sinusoid_leaves_the_smooth_filters_acceleration():
    """A walk's corner fitted as a weak sinusoid leaves the smooth filter's acceleration reported.

    Pass: on a walk at 150 mm/s in a horizontal plane (50 mm lines, 10 mm corner radius, turns of
    60-120 deg; 1 kHz samples, 0.1 mm noise) the weave fit often keeps a sinusoid of a few mm
    that a corner makes (on at least 500 cycles). There, with ``weave_min_acceleration_sigmas`` at
    its default, such a sinusoid is weaker than the smooth filter's acceleration sigma allows, and
    the reported acceleration is off by at most 0.8x the rms it is off by when every consistent fit
    counts (0; measured 0.9 against 2.0 m/s^2). On the 4 Hz, 15 mm weave the default still reports
    the weave fit on every cycle after the window fills.
    """
    from geograsp_core.object_motion import motion_from_config

    points, heading, p = [[0.5, 0.1, 0.45]], 0.3, np.array([0.5, 0.1, 0.45])
    for turn in (1.2, -1.8, 1.5, -1.1, 2.0, -1.4, 1.7, -2.1, 1.3, -1.6):
        p = p + 0.05 * np.array([math.cos(heading), math.sin(heading), 0.0])
        points.append(p.tolist())
        heading += turn
    walk = motion_from_config(
        {"kind": "waypoints", "points": points, "corner_radius": 0.01, "speed": 0.15}, None
    )
    rng = np.random.default_rng(21)
    default, every_fit = ObjectEstimator(), ObjectEstimator(
        EstimatorConfig(weave_min_acceleration_sigmas=0.0)
    )
    errors = {id(default): [], id(every_fit): []}
    for k in range(int(walk.length / 0.15 * 1000)):
        t = k * 1e-3
        state = walk.state(t)
        z = state.position + rng.normal(0.0, NOISE, 3)
        for est in (default, every_fit):
            est.update(t, z, COVARIANCE)
        fitted = every_fit.weave_estimate(t)
        if fitted is not None and fitted.frequency > 0.0:  # a sinusoid kept
            for est in (default, every_fit):
                errors[id(est)].append(est.state_at(t)[0].acceleration - state.acceleration)
    assert len(errors[id(default)]) >= 500
    assert _rms(errors[id(default)]) <= 0.8 * _rms(errors[id(every_fit)])
    weave = ObjectEstimator()
    for k in range(1000):
        weave.update(k * 1e-3, _weave(k * 1e-3)[0] + rng.normal(0.0, NOISE, 3), COVARIANCE)
        if k >= 300:
            assert weave.weave_estimate(k * 1e-3) is not None
