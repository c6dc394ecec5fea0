# -*- coding: utf-8 -*-
from __future__ import division, print_function, unicode_literals

from image2bim_revit.units import METRES_PER_FOOT, feet_to_metres, metres_to_feet


def test_a_foot_is_exactly_0_3048_m():
    assert METRES_PER_FOOT == 0.3048
    assert metres_to_feet(0.3048) == 1.0
    assert metres_to_feet(3.048) == 10.0
    assert abs(metres_to_feet(1.0) - 3.280839895013123) < 1e-15


def test_round_trip_and_sign():
    for value in (0.0, 2.7, -12.5, 1e5):
        assert abs(feet_to_metres(metres_to_feet(value)) - value) <= 1e-12 * max(1.0, abs(value))
    assert metres_to_feet(-0.3048) == -1.0
