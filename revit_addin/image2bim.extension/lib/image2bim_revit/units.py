# -*- coding: utf-8 -*-
"""Metres (bim.json, the engine) to feet (Revit's internal length unit), converted once, here.

Revit's API takes every length in decimal feet, whatever the project's display units. The plan
(``plan.build_plan``) is the boundary: everything before it is metres, everything in it is feet.
"""
from __future__ import division, print_function, unicode_literals

#: The international foot, exactly (the paper rounds it to 3.28084 ft per metre).
METRES_PER_FOOT = 0.3048


def metres_to_feet(value_m):
    """A length in metres -> feet (exactly 0.3048 m per foot)."""
    return value_m / METRES_PER_FOOT


def feet_to_metres(value_ft):
    """A length in feet (a Revit level's elevation, a wall type's width) -> metres."""
    return value_ft * METRES_PER_FOOT
