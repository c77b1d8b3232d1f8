"""IR sensor physics and ray geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ir_proximity.ray_geometry import MISS, ray_box, ray_cylinder, ray_sphere
from ir_proximity.sensor_physics import IrSensorModel

MODEL = IrSensorModel()


def test_voltage_falls_monotonically_over_the_working_range():
    """Voltage falls monotonically over the working range.

    Pass: over 5-100 mm the voltage strictly decreases with distance and with incidence angle (0-60
    deg), stays inside the electrical range, and follows the inverse-square law at long range
    (within 5 %).
    """
    d = np.linspace(0.005, 0.100, 200)
    for alpha in np.radians([0, 15, 33, 60]):
        v = np.array([MODEL.ideal_voltage(x, alpha) for x in d])
        assert np.all(np.diff(v) < 0)
        assert np.all((v > 0) & (v < 5.0))
    v_a = [MODEL.ideal_voltage(0.02, a) for a in np.radians([0, 10, 20, 40, 60])]
    assert np.all(np.diff(v_a) < 0)
    p = MODEL.params

    def signal(x):
        return MODEL.ideal_voltage(x, 0.0) - p.ambient

    ratio = signal(0.05) / signal(0.1)
    assert ratio == pytest.approx(((0.1 + p.lens_offset) / (0.05 + p.lens_offset)) ** 2, rel=0.05)


def test_albedo_scales_the_signal_and_range_is_flagged():
    rng = np.random.default_rng(0)
    dark = MODEL.ideal_voltage(0.05, 0.0, albedo=0.5) - MODEL.params.ambient
    white = MODEL.ideal_voltage(0.05, 0.0, albedo=1.0) - MODEL.params.ambient
    assert dark == pytest.approx(0.5 * white, rel=0.01)
    assert MODEL.measure(0.05, 0.0, 1.0, rng)[1]
    assert not MODEL.measure(0.003, 0.0, 1.0, rng)[1]
    assert not MODEL.measure(0.15, 0.0, 1.0, rng)[1]
    assert not MODEL.measure(math.inf, math.nan, 1.0, rng)[1]


def test_ray_sphere_distance_and_incidence():
    d, a = ray_sphere(np.zeros(3), np.array([1.0, 0, 0]), np.array([0.1, 0, 0]), 0.05)
    assert d == pytest.approx(0.05) and a == pytest.approx(0.0)
    d, a = ray_sphere(np.zeros(3), np.array([1.0, 0, 0]), np.array([0.1, 0.03, 0]), 0.05)
    assert d == pytest.approx(0.1 - 0.04) and a == pytest.approx(math.asin(0.03 / 0.05))
    assert ray_sphere(np.zeros(3), np.array([-1.0, 0, 0]), np.array([0.1, 0, 0]), 0.05) == MISS


def test_ray_box_and_cylinder():
    R = np.eye(3)
    d, a = ray_box(
        np.zeros(3), np.array([1.0, 0, 0]), np.array([0.1, 0, 0]), R, (0.04, 0.04, 0.04)
    )
    assert d == pytest.approx(0.08) and a == pytest.approx(0.0)
    d, a = ray_cylinder(np.zeros(3), np.array([1.0, 0, 0]), np.array([0.1, 0, 0]), R, 0.02, 0.1)
    assert d == pytest.approx(0.08) and a == pytest.approx(0.0)
    d, _ = ray_cylinder(
        np.array([0.1, 0, 0.2]), np.array([0, 0, -1.0]), np.array([0.1, 0, 0]), R, 0.02, 0.1
    )
    assert d == pytest.approx(0.15)
