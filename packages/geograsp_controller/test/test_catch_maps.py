"""1-dof catch maps (thesis 2.5-2.16): derivatives, matching at contact, Conditions 2 and 3."""

from __future__ import annotations

import math

import pytest

from geograsp_controller.catch_maps import (
    MAPS,
    CatchMapError,
    fit_gain,
    property_table,
    properties,
)

# What the maps do as printed (the table in the README states the same, from these tests): name:
# (velocity matched at b = 0, acceleration matched at b = 0, Condition 2 on (0, 0.3 m] at gain 1)
EXPECTED = {
    "atan": (True, True, True),
    "exp-difference": (
        False,
        True,
        False,
    ),  # printed k1 k2 = 1 gives slope 2 (k1 k2 = 1/2 would match)
    "exp-minus-one": (True, False, False),
    "tanh": (False, True, False),  # printed k1 k2 = 2 gives slope 2 (k1 k2 = 1 would match)
    "log": (True, False, True),
    "log-ratio": (False, True, True),  # slope -2: the printed ratio is inverted
    "asinh": (True, True, True),
    "power": (True, False, False),
    "sine": (True, True, True),
    "rational": (True, True, False),  # at kappa1 = 1 it degenerates to r = b
    "lorentzian": (True, True, True),
}


@pytest.mark.parametrize("name", sorted(MAPS))
def test_analytic_derivatives_match_finite_differences(name):
    cmap = MAPS[name]
    for b in (0.05, 0.13, 0.27):
        h = 1e-6
        num1 = (cmap.f(b + h, 0.7) - cmap.f(b - h, 0.7)) / (2 * h)
        num2 = (cmap.f(b + h, 0.7) - 2 * cmap.f(b, 0.7) + cmap.f(b - h, 0.7)) / (h * h)
        assert cmap.df(b, 0.7) == pytest.approx(num1, rel=1e-6, abs=1e-8)
        assert cmap.ddf(b, 0.7) == pytest.approx(num2, rel=1e-3, abs=1e-4)


@pytest.mark.parametrize("name", sorted(MAPS))
def test_matching_at_contact_and_condition_2(name):
    """Matching at contact and condition 2.

    Pass: each map's position/velocity/acceleration match at b = 0 and Condition 2 are as
    tabulated.
    """
    p = properties(name, b0=0.3, r0=0.1, gain=1.0)
    assert p.position_match
    assert (p.velocity_match, p.acceleration_match, p.condition2) == EXPECTED[name]


def test_no_catch_map_can_meet_condition_3():
    """No catch map can meet condition 3.

    Pass: with at most one free gain, no map matches the initial velocity and acceleration too (the
    reason for the polynomial controller); most can match the initial position.
    """
    table = property_table()
    assert not any(p.condition3_full for p in table)
    atan_gain = fit_gain("atan", 0.3, 0.1)
    assert atan_gain is not None and MAPS["atan"].f(0.3, atan_gain) == pytest.approx(
        0.1, abs=1e-12
    )


def test_atan_chain_rule_matches_velocity_and_acceleration_at_contact():
    r, rd, rdd = MAPS["atan"].evaluate(0.0, -1.3, -9.81, 0.4)
    assert (r, rd, rdd) == pytest.approx((0.0, -1.3, -9.81))


def test_bad_inputs_are_typed_errors():
    with pytest.raises(CatchMapError):
        MAPS["atan"].evaluate(math.nan, 0, 0, 1.0)
    with pytest.raises(CatchMapError, match="domain"):
        MAPS["log-ratio"].evaluate(2.0, 0, 0, 1.0)
