"""Pure geometry shared by the stages, split by topic (cameras, planes, plan polygons).

Shapes and frames are in each docstring: ``(n, 3) float, metres, world frame, z up``.
"""
