"""Synthetic buildings: the project's own test and bench data (issue 3, section 1).

``render_scene(kind, out_dir, seed=0, images=None, size=(640, 480), mask_format="ids")`` writes a
scene folder (images, label masks, depth, true poses, the true bim.json, scene.json; see
``render.py``); ``build_building(kind, seed)`` gives the building itself (mesh with a label per
triangle, the true bim.json document, the camera path). ``KINDS`` lists the scene kinds
(``buildings.py`` describes each). The same seed always gives the same bytes.
"""

from .buildings import DEFAULT_IMAGES, KINDS, Building, build_building
from .render import MASK_FORMATS, SceneResult, intrinsics_for, render_scene

__all__ = ["KINDS", "DEFAULT_IMAGES", "MASK_FORMATS", "Building", "SceneResult", "build_building",
           "intrinsics_for", "render_scene"]
