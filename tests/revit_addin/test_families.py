# -*- coding: utf-8 -*-
from __future__ import division, print_function, unicode_literals

from image2bim_revit.families import choose_type, new_type_name

DOORS = [{"name": "0864 x 2032mm", "width": 0.864, "height": 2.032},
         {"name": "0915 x 2134mm", "width": 0.915, "height": 2.134},
         {"name": "1830 x 2134mm", "width": 1.830, "height": 2.134}]


def test_closest_loaded_type_within_tolerance_is_used():
    chosen = choose_type(DOORS, 0.90, 2.10, 0.05)
    assert chosen == {"action": "use", "name": "0915 x 2134mm", "width": 0.915, "height": 2.134,
                      "base_type": None}
    assert choose_type(DOORS, 0.87, 2.04, 0.05)["name"] == "0864 x 2032mm"


def test_no_type_within_tolerance_makes_a_new_one_from_the_closest():
    chosen = choose_type(DOORS, 1.20, 2.10, 0.05)
    assert chosen == {"action": "create", "name": "image2bim 1200 x 2100 mm", "width": 1.20,
                      "height": 2.10, "base_type": "0915 x 2134mm"}
    # Width fits, height is 0.06 m off: still a new type (each size must be within tolerance).
    assert choose_type(DOORS, 0.915, 2.194, 0.05)["action"] == "create"


def test_no_types_at_all():
    assert choose_type([], 0.9, 2.1, 0.05) == {"action": "create", "name": "image2bim 900 x 2100 mm",
                                               "width": 0.9, "height": 2.1, "base_type": None}


def test_new_type_name_rounds_to_millimetres():
    assert new_type_name(0.9004, 2.0996) == "image2bim 900 x 2100 mm"
